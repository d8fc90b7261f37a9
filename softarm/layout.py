"""The workflow directory: the only code that knows its layout.

::

    <root>/
      results/
        lake/                       final-checkpoint and baseline evaluations, training metrics
          episodes/arch=A/n=N/seed=S/scenario=C/update=U/*.parquet   one row per episode
          steps/arch=A/n=N/seed=S/scenario=C/update=U/*.parquet      one row per step (a few episodes)
          training/arch=A/n=N/seed=S/*.parquet                       one row per update
          provenance/arch=A/n=N/seed=S/*.parquet                     one row: what could confound it
        curves/episodes/...         every scheduled checkpoint's evaluation (learning curves): a lake
                                    of its own, so the last checkpoint's is not twice in one partition
        mean_action/episodes/...    the final cells by their mean action (the sampled episodes where the
                                    task is drawn, one episode where it is fixed): a lake of its own
        runs/A/nN/seedS/            a training's run folder (softarm.rl.rundir.RunDir draws it)
        config/train.yaml           the config sections the trainings read
        config/env.yaml             ... and the evaluations and figures read
        mlflow/experiment.json      the MLflow store and experiment, created once before any training
        mlflow/evaluations.json     the MLflow runs of the evaluations, logged by one job
        tables/NAME.{md,tex,csv,json}
        figures/NAME.{png,gif}
      logs/STAGE/NAME.log           one per job (stdout and stderr)
      benchmarks/STAGE/NAME.tsv     one per job (Snakemake's benchmark); benchmarks/train/ is read by
                                    the training-cost table, so a published folder keeps it
      manifest.json                 a published folder's provenance (softarm.publish.Manifest)
      .snakemake/                   Snakemake's own state, never published

Each lake is hive-partitioned (``softarm.lake.schema``: the tables and their partition keys); a
workflow job's output is one partition down to ``scenario=`` (the evaluations) or ``seed=``
(the training metrics), replaced whole when the job reruns. Snakemake writes a
``.snakemake_timestamp`` into each such folder: run debris that no reader counts and that a
published folder does not keep.

Every path is relative to ``root`` (``WorkflowDir()`` is the working directory, as the rules
see it). An argument left at its default stays a wildcard such as ``{arch}``, so the same
methods give the Snakemake rules their patterns and a command its concrete path.
"""

from __future__ import annotations

from pathlib import Path

from softarm.rl.rundir import RunDir

RUNS = "results/runs/{arch}/n{n}/seed{seed}"
"""The run folder of each (arch, n, seed), relative to the workflow directory."""
OUTPUT_ROOTS = ("results", "logs", "benchmarks")
"""The folders the jobs write into: none may be a symbolic link out of the workflow directory."""
DEBRIS = (".snakemake", ".snakemake_timestamp")
"""Names Snakemake leaves in a workflow directory that are state, not results: never published."""


class WorkflowDir:
    """The paths of one workflow directory (module docstring).

    :param root: the workflow directory; the default ``"."`` gives the relative paths the rules use.
    """

    def __init__(self, root: str | Path = ".") -> None:
        self.root = Path(root)

    def __repr__(self) -> str:
        return f"WorkflowDir({str(self.root)!r})"

    # results/: the lakes
    @property
    def results(self) -> Path:
        return self.root / "results"

    @property
    def lake(self) -> Path:
        """The results lake: final-checkpoint and baseline evaluations, training metrics."""
        return self.results / "lake"

    @property
    def curves(self) -> Path:
        """The lake of every scheduled checkpoint's evaluation (the learning curves)."""
        return self.results / "curves"

    @property
    def mean_action(self) -> Path:
        """The lake of every final cell by its mean action (rule evaluate, ``--mean-action-out``)."""
        return self.results / "mean_action"

    def cell(
        self,
        lake: str | Path | None = None,
        table: str = "episodes",
        arch: object = "{arch}",
        n: object = "{n}",
        seed: object = "{seed}",
        scenario: object = "{scenario}",
    ) -> Path:
        """One evaluated cell's partition of ``table`` (episodes or steps) in ``lake`` (default
        :attr:`lake`): what one evaluation job writes, replaced whole when it reruns."""
        lake = self.lake if lake is None else Path(lake)
        return lake / table / f"arch={arch}" / f"n={n}" / f"seed={seed}" / f"scenario={scenario}"

    def training(self, arch: object = "{arch}", n: object = "{n}", seed: object = "{seed}") -> Path:
        """One training's partition of the lake's ``training`` table (its metrics, one row per update)."""
        return self.lake / "training" / f"arch={arch}" / f"n={n}" / f"seed={seed}"

    def provenance(self, arch: object = "{arch}", n: object = "{n}", seed: object = "{seed}") -> Path:
        """One training's partition of the lake's ``provenance`` table (what could confound it, one row)."""
        return self.lake / "provenance" / f"arch={arch}" / f"n={n}" / f"seed={seed}"

    # results/: runs, config, tracking
    @property
    def runs_pattern(self) -> Path:
        """:data:`RUNS` under ``root``: the run folders as a pattern of arch, n and seed."""
        return self.root / RUNS

    def run(self, arch: object = "{arch}", n: object = "{n}", seed: object = "{seed}") -> RunDir:
        """The run folder of the training (arch, n, seed)."""
        return RunDir(str(self.runs_pattern).format(arch=arch, n=n, seed=seed))

    @property
    def config_dir(self) -> Path:
        return self.results / "config"

    @property
    def train_config(self) -> Path:
        """The config sections a training reads (rewritten when they change: every training reruns)."""
        return self.config_dir / "train.yaml"

    @property
    def env_config(self) -> Path:
        """The env section, as the evaluations and the figures read it."""
        return self.config_dir / "env.yaml"

    @property
    def mlflow_dir(self) -> Path:
        return self.results / "mlflow"

    @property
    def tracking(self) -> Path:
        """The record of the MLflow store and experiment that ``softarm workflow init-tracking`` made."""
        return self.mlflow_dir / "experiment.json"

    @property
    def mlflow_evaluations(self) -> Path:
        """The record of the evaluations' MLflow runs (``softarm lake log-mlflow``)."""
        return self.mlflow_dir / "evaluations.json"

    # results/: reports
    @property
    def tables(self) -> Path:
        return self.results / "tables"

    @property
    def figures(self) -> Path:
        return self.results / "figures"

    def table(self, name: str, ext: str = "md") -> Path:
        return self.tables / f"{name}.{ext}"

    def figure(self, name: str, ext: str = "png") -> Path:
        return self.figures / f"{name}.{ext}"

    # logs/, benchmarks/
    @property
    def logs(self) -> Path:
        return self.root / "logs"

    @property
    def benchmarks(self) -> Path:
        return self.root / "benchmarks"

    def log(self, name: str) -> Path:
        """A job's log, ``logs/NAME.log``; ``name`` may hold a stage folder and wildcards."""
        return self.logs / f"{name}.log"

    def benchmark(self, name: str) -> Path:
        """A job's Snakemake benchmark, ``benchmarks/NAME.tsv``."""
        return self.benchmarks / f"{name}.tsv"

    def train_benchmark(self, arch: object = "{arch}", n: object = "{n}", seed: object = "{seed}") -> Path:
        """The training job's benchmark: its wall time and memory, read by the training-cost table."""
        return self.benchmark(f"train/{arch}_n{n}_seed{seed}")

    # the folder as a whole
    @property
    def manifest(self) -> Path:
        """A published folder's provenance (``softarm.publish``)."""
        return self.root / "manifest.json"

    @property
    def snakemake_state(self) -> Path:
        """Snakemake's own folder: written before the Snakefile is read, never published."""
        return self.root / ".snakemake"

    def output_roots(self) -> list[Path]:
        """The folders the jobs write into (:data:`OUTPUT_ROOTS`)."""
        return [self.root / name for name in OUTPUT_ROOTS]
