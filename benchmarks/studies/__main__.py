"""python -m benchmarks.studies NAME [options]: run one study (see benchmarks/studies/__init__.py)."""
from __future__ import annotations

import importlib
import sys

from benchmarks.studies import STUDIES


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in STUDIES:
        print("python -m benchmarks.studies NAME [options]   (NAME --help for its options)\n")
        for name, what in STUDIES.items():
            print(f"  {name:24s} {what}")
        return 0 if not argv else 2
    name, *options = argv
    sys.argv[0] = f"python -m benchmarks.studies {name}"  # argparse's program name in --help
    result = importlib.import_module(f"benchmarks.studies.{name}").main(options)
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
