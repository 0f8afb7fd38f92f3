import sys

from hetmill.cli import main

sys.exit(main())
