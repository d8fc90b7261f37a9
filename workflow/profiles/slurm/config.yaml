# snakemake --workflow-profile workflow/profiles/slurm  (needs snakemake-executor-plugin-slurm)
# Each rule's threads, mem_mb and runtime become the job's SLURM request.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
# Site settings go on the command line, e.g. --default-resources slurm_account=ACC slurm_partition=PART
