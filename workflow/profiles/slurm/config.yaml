# snakemake --workflow-profile workflow/profiles/slurm  (needs snakemake-executor-plugin-slurm)
# Each rule's threads, mem_mb and runtime become the job's SLURM request.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
# Site settings go on the command line, e.g. --default-resources slurm_account=ACC slurm_partition=PART
# At a time limit Slurm sends SIGTERM and, KillWait seconds later (a site setting), SIGKILL. Ask
# for a SIGTERM to the job steps 5 min before the limit instead, so the trainer's checkpoint of
# the update in progress never races the kill; it exits 143 and the retry resumes from it.
set-resources:
  train:
    slurm_extra: "'--signal=TERM@300'"
