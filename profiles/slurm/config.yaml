# A SLURM cluster: `snakemake --workflow-profile profiles/slurm` (the executor plugin is
# snakemake-executor-plugin-slurm, in requirements.lock). Each job is one sbatch with the
# rule's threads (--cpus-per-task), mem_mb (--mem) and runtime (--time, minutes).
executor: slurm
# At most this many jobs queued or running at once.
jobs: 50
# The largest threads a job may get (without it, threads are capped at the submit host's
# core count).
cores: 64
# Rules that declare nothing get these.
default-resources:
  mem_mb: 1000
  runtime: 30
# Put `slurm_account: <account>` in default-resources instead, where the cluster bills one.
slurm-no-account: true
# Without an accounting database (slurmdbd) sacct knows no job: ask squeue, which sees a
# finished job for MinJobAge seconds (keep it at least 3x the initial delay below).
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 20
# Outputs written on a compute node may reach the submit host's filesystem late.
latency-wait: 60
max-checksum-file-size: 1GB
printshellcmds: true
keep-going: true
