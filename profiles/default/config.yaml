# Snakemake loads this profile by itself (profiles/default beside the Snakefile) unless another
# --workflow-profile is given. After a kill or a power loss, `snakemake --unlock` and then the same
# command continue the workflow: jobs that were cut short are run again (their outputs may be
# partial), and a training among them resumes from its newest checkpoint (README "Interrupted runs").
rerun-incomplete: true
