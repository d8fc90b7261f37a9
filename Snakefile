# softarm: centralised PPO vs distributed MAPPO on a PyElastica soft arm (arXiv 2511.02192).
# snakemake --cores 2 reproduces everything; snakemake --config budget=smoke is the quick check.
import os

from snakemake.utils import min_version, validate

from softarm.configfile import resolve_scalars

min_version("9.0")


# The repository's config.yaml, wherever --directory points: a config.yaml inside a published
# folder is neither read nor merged (Snakemake would evaluate its YTE expressions, even with -n).
configfile: os.path.join(workflow.basedir, "config.yaml")


# YAML 1.1 reads 2.0e6 as a string, --config 'env={...}' every nested value: numbers first.
config.update(resolve_scalars(config))
validate(config, schema="workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"


# A published folder holds the lake but no checkpoints: its lake partitions are then sources.
if not config["from_lake"]:

    include: "workflow/rules/train.smk"
    include: "workflow/rules/evaluate.smk"


include: "workflow/rules/tables.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/studies.smk"


rule all:
    default_target: True
    input:
        all_targets(),
    localrule: True
