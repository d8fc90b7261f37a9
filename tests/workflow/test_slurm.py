"""The smoke workflow on a real one-node Slurm (workflow/cluster/slurm-up.sh) through
workflow/profiles/slurm, logging to an MLflow server on PostgreSQL (mlflow-server-up.sh),
compared with the n = 2 cells of the suite's shared local run (tests/workflow/conftest.py); one
training's Slurm job gets SIGTERM mid-run (what a time limit or preemption sends) and resumes
under the profile's retries; and an MLflow server that is down during a training.

Needs root and Debian's apt (the scripts install slurm-wlm, munge and postgresql when missing).
"""

import json
import os
import re
import shutil
import socket
import subprocess
import time
from pathlib import Path

import polars as pl
import pytest
import yaml

from softarm.rl.train import DETERMINISTIC_COLUMNS
from tests.workflow.workflow_helpers import (
    BIN,
    REPO,
    SHARED_EVERY,
    SHARED_RUN,
    SHARED_UPDATES,
    copy_workflow,
    snakemake,
)

# The shared run (where this module is the first to use it) and the Slurm run in one test's
# fixtures: past the suite's 900 s per-test limit on a busy machine.
pytestmark = [pytest.mark.slow, pytest.mark.timeout(3000)]

CLUSTER = REPO / "workflow" / "cluster"
# The shared run's archs, scenarios, baselines and budget at one n: the whole DAG, and each job
# the same as the shared run's job of its cell. 40 updates (0.05-0.4 s each, by machine and load)
# so that a training can be caught mid-run, between its scheduled checkpoints at 20 and 40 (the
# learning curves' points): 19 updates of room for the signal to land in, where CI once saw one
# sent 0.5 s after update 10's save arrive in update 20 and coincide with a scheduled checkpoint.
UPDATES, EVERY = SHARED_UPDATES, SHARED_EVERY
N = 2
GRID = {**SHARED_RUN, "grid": {**SHARED_RUN["grid"], "n": [N]}}
INTERRUPTED = "results/runs/ppo/n2/seed0"  # its Slurm job gets SIGTERM mid-run
# Without an accounting daemon (slurmdbd) sacct knows no jobs: job state comes from squeue.
NO_ACCOUNTING = (
    "--slurm-no-account",
    "--slurm-status-command",
    "squeue",
    "--slurm-init-seconds-before-status-checks",
    "5",
)
SLURM = ("--workflow-profile", "workflow/profiles/slurm", *NO_ACCOUNTING, "--slurm-keep-successful-logs")
DB = "softarm_test"
TABLES = [f"{stem}.{ext}" for stem in ("scenario1", "scenario2_3") for ext in ("md", "tex", "csv")] + [
    "mappo_vs_ppo.md",
    "mappo_vs_ppo.csv",
    "mappo_vs_ppo.json",
]


def _script(name, *args, timeout=900):
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    proc = subprocess.run(
        ["bash", str(CLUSTER / name), *map(str, args)], env=env, capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, f"{name}: {proc.stderr[-3000:]}"
    return proc.stdout.strip()


def _require_root_and_apt():
    if os.geteuid() != 0:
        pytest.skip("needs root: workflow/cluster/*.sh install Debian packages and start Slurm and PostgreSQL")
    if shutil.which("apt-get") is None and shutil.which("slurmctld") is None:
        pytest.skip("needs Debian's apt-get to install slurm-wlm, munge and postgresql")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pg_online():
    proc = (
        subprocess.run(["pg_lsclusters", "-h"], capture_output=True, text=True)
        if shutil.which("pg_lsclusters")
        else None
    )
    return proc is not None and any(
        line.split()[1:2] == ["softarm"] and "online" in line for line in proc.stdout.splitlines()
    )


@pytest.fixture(scope="module")
def slurm():
    _require_root_and_apt()
    was_up = shutil.which("sinfo") is not None and subprocess.run(["sinfo", "-h"], capture_output=True).returncode == 0
    _script("slurm-up.sh")
    yield
    if not was_up:
        _script("slurm-down.sh")


@pytest.fixture(scope="module")
def mlflow_server():
    _require_root_and_apt()
    pg_was_up = _pg_online()
    port = _free_port()
    url = _script("mlflow-server-up.sh", port, DB)
    yield url, port
    _script("mlflow-server-down.sh", port)
    _script("postgres-down.sh", *(["--drop", DB] if not pg_was_up else []))
    if pg_was_up:
        subprocess.run(
            [
                "su",
                "postgres",
                "-c",
                f"psql -p {os.environ.get('SOFTARM_PG_PORT', '5433')} -qc 'DROP DATABASE IF EXISTS {DB} WITH (FORCE)'",
            ],
            capture_output=True,
        )


def _run_sigterm_mid_training(workdir, config):
    """The workflow on Slurm; 0.2 s after the interrupted training has saved update EVERY (so it
    is in a later update), `scancel --signal=TERM` its job: a SIGTERM to the job's steps,
    what the profile's `--signal=TERM@300` sends before a time limit. (Not `--full`: measured,
    the batch shell dies of it, the job ends and its step is killed within 0.2 s, before the
    trainer can save; the retry then goes on from update EVERY.) Returns (seconds, job id)."""
    (workdir / "override.yaml").write_text(yaml.safe_dump(config))
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    start = time.monotonic()
    with open(workdir / "snakemake.out", "w") as out:
        proc = subprocess.Popen(
            [str(BIN / "snakemake"), *SLURM, "--configfile", "config.yaml", "override.yaml"],
            cwd=workdir,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
        )
        signalled = None
        saved = workdir / INTERRUPTED / f"resume/update_{EVERY:05d}.pt"  # linked last, after the checkpoint
        try:
            while proc.poll() is None:
                assert time.monotonic() - start < 1800, "workflow on Slurm still running after 1800 s"
                if signalled is None and saved.is_file():
                    time.sleep(0.2)  # past the save of update EVERY (and its metrics' flush to the store)
                    [signalled] = _slurm_job_ids(workdir, "ppo_2_0")["train"]
                    subprocess.run(["scancel", "--signal=TERM", str(signalled)], check=True)
                time.sleep(0.1)
        finally:
            if proc.poll() is None:
                proc.kill()
    log = (workdir / "snakemake.out").read_text()
    assert proc.returncode == 0, log[-5000:]
    assert signalled is not None, "the training finished before it could be signalled"
    return time.monotonic() - start, signalled


def _n2_tables(local, dest):
    """The TABLES of ``local``'s n = N cells alone, remade by the same rules: the run published,
    every partition and run folder of another n deleted, then the tables regenerated from the lake."""
    published = dest / "published"
    result = subprocess.run(
        [str(BIN / "softarm"), "workflow", "publish", "--from", str(local), "--out", str(published)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    others = {name for n in SHARED_RUN["grid"]["n"] if n != N for name in (f"n={n}", f"n{n}")}  # lake, run folder
    for folder in [p for p in (published / "results").rglob("*") if p.is_dir() and p.name in others]:
        shutil.rmtree(folder)
    assert not any(p.name in others for p in published.rglob("*"))
    shutil.rmtree(published / "results/tables")
    (dest / "workflow").mkdir()
    workflow = copy_workflow(dest / "workflow")
    config = {**GRID, "from_lake": True}
    result = snakemake(
        workflow,
        "--cores",
        "2",
        "--directory",
        str(published),
        *(f"results/tables/{t}" for t in TABLES),
        overrides=config,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return published / "results/tables"


@pytest.fixture(scope="module")
def runs(tmp_path_factory, slurm, mlflow_server, workflow_run):  # a skip comes before the shared run
    """The shared local run, the Slurm run of its n = N cells, the store's URL, the signalled
    Slurm job, and the local run's tables of its n = N cells alone."""
    url, _ = mlflow_server
    on_slurm = copy_workflow(tmp_path_factory.mktemp("slurm"))
    slurm_s, signalled = _run_sigterm_mid_training(on_slurm, {**GRID, "tracking": {"uri": url}})
    print(f"shared grid's n = {N} on Slurm: {slurm_s:.0f} s")
    return workflow_run, on_slurm, url, signalled, _n2_tables(workflow_run, tmp_path_factory.mktemp("reference"))


def _slurm_job_ids(workdir, wildcards=None):
    """rule -> the Slurm job ids of its jobs (of ``wildcards`` only, e.g. "ppo_2_0"), from the
    plugin's per-job logs .snakemake/slurm_logs/rule_RULE/WILDCARDS/JOBID.log (kept on success)."""
    ids = {}
    for log in (workdir / ".snakemake" / "slurm_logs").rglob("*.log"):
        parts = log.relative_to(workdir / ".snakemake" / "slurm_logs").parts
        if wildcards is None or parts[1:-1] == (wildcards,):
            ids.setdefault(parts[0].removeprefix("rule_"), set()).add(int(log.stem))
    return ids


def _ends_in_slurmctld():
    """Slurm job id -> how slurmctld logged its end: "WEXITSTATUS 0", "WTERMSIG 15", ..."""
    config = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True, check=True).stdout
    logfile = re.search(r"^SlurmctldLogFile\s*=\s*(\S+)", config, re.M).group(1)
    return dict(
        (int(job), end)
        for job, end in re.findall(
            r"_job_complete: JobId=(\d+) (W(?:EXITSTATUS|TERMSIG) \d+)", Path(logfile).read_text()
        )
    )


def test_every_training_and_evaluation_job_ran_through_sbatch(runs):
    _, on_slurm, _, signalled, _ = runs
    ids = _slurm_job_ids(on_slurm)
    # train: ppo and mappo, and the retry of the signalled ppo job.
    expected = {"train": 3, "evaluate": 6, "evaluate_curve": 2, "evaluate_baseline": 6, "render": 2}
    # and nothing else: the set-up, ingest and report rules are local rules.
    assert {rule: len(group) for rule, group in ids.items()} == expected
    every = [i for group in ids.values() for i in group]
    assert len(every) == len(set(every))  # one Slurm job per Snakemake job attempt
    ends = _ends_in_slurmctld()  # slurmctld ran each to exit status 0, but the signalled one
    assert {i: ends.get(i) for i in every} == {i: "WEXITSTATUS 0" for i in every} | {signalled: ends.get(signalled)}
    assert ends.get(signalled, "WEXITSTATUS 0") != "WEXITSTATUS 0"


def test_a_training_signalled_mid_run_resumed_in_a_second_slurm_job(runs):
    local, on_slurm, _, signalled, _ = runs
    first, _second = sorted(_slurm_job_ids(on_slurm, "ppo_2_0")["train"])
    assert first == signalled
    # The first attempt failed, and the second went on from an update past the scheduled checkpoint
    # EVERY, not a multiple of it: one that only the trainer's SIGTERM checkpoint saves
    # (checkpoint_minutes is 10).
    assert "Error in rule train" in (on_slurm / f".snakemake/slurm_logs/rule_train/ppo_2_0/{first}.log").read_text()
    resumed = re.search(
        rf"resuming {INTERRUPTED} from update (\d+)", (on_slurm / "logs/train/ppo_n2_seed0.log").read_text()
    )
    assert resumed and EVERY < int(resumed.group(1)) < UPDATES and int(resumed.group(1)) % EVERY, resumed
    final = f"{INTERRUPTED}/checkpoints/update_{UPDATES:05d}.pt"
    assert (on_slurm / final).read_bytes() == (local / final).read_bytes()
    columns = ["update", "env_steps", *DETERMINISTIC_COLUMNS]  # the timing columns are wall-clock
    a, b = (pl.read_parquet(root / INTERRUPTED / "metrics.parquet", columns=columns) for root in (local, on_slurm))
    assert a.height == UPDATES and a.equals(b)


def _frames(root, table):
    """The part files of ``table`` in the lake ``root`` at n = N (relative paths), and their frames."""
    files = sorted(p.relative_to(root) for p in (root / table).rglob("*.parquet") if f"n={N}" in p.parts)
    return files, [pl.read_parquet(root / table / f.relative_to(table)) for f in files]


def test_outputs_equal_the_local_run(runs):
    local, on_slurm, _, _, local_tables = runs
    for lake, table in (("results/lake", "episodes"), ("results/lake", "steps"), ("results/curves", "episodes")):
        names_a, frames_a = _frames(local / lake, table)
        names_b, frames_b = _frames(on_slurm / lake, table)
        assert names_a == names_b and names_a
        # every part file of the Slurm run is compared: none is at another n
        assert len(names_b) == len(list((on_slurm / lake / table).rglob("*.parquet")))
        for name, a, b in zip(names_a, frames_a, frames_b):
            assert a.equals(b), f"{lake}/{name} differs"
    for name in TABLES:
        assert (local_tables / name).read_bytes() == (on_slurm / "results/tables" / name).read_bytes(), name


def test_trainings_and_nested_evaluations_are_in_the_postgresql_store(runs):
    from mlflow.tracking import MlflowClient

    _, on_slurm, url, _, _ = runs
    client = MlflowClient(url)
    experiment = client.get_experiment_by_name("softarm")
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    for arch in ("ppo", "mappo"):
        summary = json.loads((on_slurm / f"results/runs/{arch}/n2/seed0/train_summary.json").read_text())
        run = client.get_run(summary["mlflow_run_id"])
        assert run.info.status == "FINISHED" and run.data.tags["arch"] == arch and run.data.tags["n"] == "2"
        assert len(client.get_metric_history(run.info.run_id, "entropy")) == summary["updates"]
        nested = client.search_runs([experiment.experiment_id], f"tags.`mlflow.parentRunId` = '{run.info.run_id}'")
        partitions = {r.data.tags["softarm.lake_partition"] for r in nested}
        for scenario in GRID["grid"]["scenarios"]:
            assert any(
                str(on_slurm / "results/lake/episodes") in p and f"scenario={scenario}" in p for p in partitions
            ), (arch, scenario, partitions)
        assert any(str(on_slurm / "results/curves") in p for p in partitions)


def test_a_store_down_during_the_run_is_filled_by_log_mlflow(tmp_path, mlflow_server):
    from mlflow.tracking import MlflowClient

    from tests.rl.rl_helpers import run_train, write_config

    url, port = mlflow_server
    _script("mlflow-server-down.sh", port)
    run = tmp_path / "runs" / "ppo" / "n2" / "seed0"
    config = write_config(
        tmp_path / "c.yaml", budget={"updates": 3, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}
    )
    try:
        trained = run_train(run, config, env={"MLFLOW_TRACKING_URI": url})
        assert trained.returncode == 0, trained.stderr
        assert trained.stderr.count("warning: MLflow store") == 1
        softarm = str(BIN / "softarm")
        evaluated = subprocess.run(
            [
                softarm,
                "evaluate",
                "--checkpoint",
                str(run / "checkpoints/update_00003.pt"),
                "--scenario",
                "nominal",
                "--episodes",
                "4",
                "--eval-seed",
                "0",
                "--no-mlflow",
                "--config",
                str(config),
                "--budget",
                "smoke",
                "--out",
                str(tmp_path / "lake"),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert evaluated.returncode == 0, evaluated.stderr
    finally:
        _script("mlflow-server-up.sh", port, DB)  # the store is back
    assert json.loads((run / "train_summary.json").read_text())["mlflow_run_id"] is None

    def log_mlflow(out):
        return subprocess.run(
            [
                softarm,
                "lake",
                "log-mlflow",
                "--lake",
                str(tmp_path / "lake"),
                "--runs",
                str(tmp_path / "runs/{arch}/n{n}/seed{seed}"),
                "--out",
                str(tmp_path / out),
            ],
            env={**os.environ, "MLFLOW_TRACKING_URI": url},
            capture_output=True,
            text=True,
            timeout=300,
        )

    logged = log_mlflow("x.json")
    assert logged.returncode == 0 and "warning" not in logged.stderr, logged.stderr
    [evaluation] = json.loads((tmp_path / "x.json").read_text())
    client = MlflowClient(url)
    training = client.get_run(evaluation["parent_run_id"])
    assert training.info.status == "FINISHED" and training.data.tags["arch"] == "ppo"
    assert client.get_run(evaluation["run_id"]).data.tags["mlflow.parentRunId"] == training.info.run_id
    metrics = pl.read_parquet(run / "metrics.parquet")
    history = sorted((m.step, m.value) for m in client.get_metric_history(training.info.run_id, "entropy"))
    assert history == list(zip(metrics["update"].to_list(), metrics["entropy"].to_list()))
    again = log_mlflow("y.json")
    assert again.returncode == 0
    assert (
        json.loads((tmp_path / "y.json").read_text())[0]["parent_run_id"] == training.info.run_id
    )  # found, not doubled
