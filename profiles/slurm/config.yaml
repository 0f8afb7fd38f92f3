# Snakemake profile for a SLURM cluster (docs/slurm.md):
#   snakemake --profile profiles/slurm
# Every rule declares threads, mem_mb and runtime (minutes); the executor plugin
# (snakemake-executor-plugin-slurm, pinned in requirements.txt) turns them into
# sbatch --cpus-per-task / --mem / -t. A DEM run of dem.threads > 1 is an MPI job:
# --ntasks=<threads> on one node (workflow/rules/dem.smk).
# Partition and account come from the environment, so the file needs no edit per cluster:
#   HETMILL_SLURM_PARTITION=<partition>  (unset: the cluster's default partition)
#   HETMILL_SLURM_ACCOUNT=<account>      (unset: the plugin asks SLURM for the user's account)
__use_yte__: true   # YTE template: the ?if / ?... lines below are Python
__definitions__:
  - import os

executor: slurm
jobs: 50                 # SLURM jobs queued or running at once
latency-wait: 60         # s to wait for outputs to appear on the shared file system
rerun-incomplete: true   # a job killed by the scheduler (time limit, preemption) is redone
printshellcmds: true
# First job status query this many seconds after a submission (plugin default 40).
slurm-init-seconds-before-status-checks: 20

default-resources:       # only for rules that do not declare their own
  mem_mb: 2000
  runtime: 60            # minutes
  ?if "HETMILL_SLURM_PARTITION" in os.environ:
    slurm_partition: ?os.environ["HETMILL_SLURM_PARTITION"]
  ?if "HETMILL_SLURM_ACCOUNT" in os.environ:
    slurm_account: ?os.environ["HETMILL_SLURM_ACCOUNT"]
