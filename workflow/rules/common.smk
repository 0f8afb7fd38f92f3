# Shared set-up of every rule file: config validation before any job runs,
# the Python interpreter the rules call, and the list of final targets.
import sys
from pathlib import Path

from snakemake.utils import validate

REPO = Path(workflow.basedir)
sys.path.insert(0, str(REPO))

validate(config, str(REPO / "workflow" / "schemas" / "config.schema.yaml"))

# The interpreter running snakemake has the pinned packages; rules call the
# same one so a job sees exactly what the DAG was built with.
PYTHON = sys.executable
RESULTS = config.get("results_dir", "results")
FINAL_TARGETS = []  # `snakemake` (rule all)
PAPER_TARGETS = []  # `snakemake paper`: adds the M = 1000 runs and the paper's sweeps
