"""Resume: after SIGKILL, SIGTERM, a finished run's outputs removed, or a changed configuration."""

import os
import random
import shutil
import signal
import subprocess
import time

import polars as pl
import pytest
import torch

from softarm.rl.checkpoint import load_checkpoint
from softarm.rl.resume import DETERMINISTIC_COLUMNS
from softarm.rl.rundir import RunDir
from softarm.rl.train import TrainingInterrupted, resolve_spec, train
from softarm.tracking import Tracker
from tests.rl.rl_helpers import ROOT, run_train, train_command, write_config

TINY = {"updates": 5, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}
DETERMINISTIC = ["update", "env_steps", *DETERMINISTIC_COLUMNS]


class Offline(Tracker):
    """No store (the tests here are about files); ``hook(step)`` runs where metrics are logged."""

    def __init__(self, hook=None) -> None:
        super().__init__()
        self.enabled = False
        self.hook = hook

    def log_metrics(self, metrics, step) -> None:
        if self.hook is not None:
            self.hook(step)


def listing(out):
    return {folder: sorted(p.name for p in (out / folder).iterdir()) for folder in ("checkpoints", "resume")}


def assert_same_state(a, b, where="payload"):
    """Tensor for tensor (dtype, shape and bytes, so NaN equals NaN), everything else by equality."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same_state(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_state(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert a.contiguous().numpy().tobytes() == b.contiguous().numpy().tobytes(), where
    else:
        assert a == b, where


@pytest.fixture
def tiny(tmp_path):
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    reference = tmp_path / "reference"
    train(spec, reference, progress=False, tracker=Offline())
    return spec, reference


def test_sigterm_checkpoints_the_last_completed_update(tiny, tmp_path):
    spec, reference = tiny
    out = tmp_path / "run"

    def terminate(step):  # the signal lands while update 3's metrics are logged, between two checkpoints
        if step == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    with pytest.raises(TrainingInterrupted) as stopped:
        train(spec, out, progress=False, tracker=Offline(terminate))
    assert stopped.value.update == 3 and stopped.value.signum == signal.SIGTERM
    assert listing(out) == {"checkpoints": ["update_00002.pt"], "resume": ["metrics.parquet", "update_00003.pt"]}
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # train() puts the handlers back

    # The state after update 3 of an uninterrupted run (checkpoint_every does not change training).
    every = write_config(tmp_path / "every.yaml", budget={**TINY, "checkpoint_every": 1})
    train(resolve_spec("ppo", 2, 0, "smoke", every), tmp_path / "every", progress=False, tracker=Offline())
    expected = load_checkpoint(tmp_path / "every" / "checkpoints" / "update_00003.pt")
    got = load_checkpoint(out / "resume" / "update_00003.pt")
    assert got.pop("config") != expected.pop("config")
    assert_same_state(got, expected)

    train(spec, out, progress=False, tracker=Offline())
    final = "checkpoints/update_00005.pt"
    assert (out / final).read_bytes() == (reference / final).read_bytes()
    assert listing(out) == listing(reference)
    a, b = pl.read_parquet(out / "metrics.parquet"), pl.read_parquet(reference / "metrics.parquet")
    assert a.select(DETERMINISTIC).equals(b.select(DETERMINISTIC)) and a.height == 5


@pytest.mark.parametrize("arch", ["mappo", "ippo", "mappo_nomsg"])
def test_every_per_agent_arch_resumes_bit_identically(arch, tmp_path):
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    spec = resolve_spec(arch, 3, 0, "smoke", config)
    final = _stopped_at_update_3_and_resumed(spec, tmp_path)
    assert load_checkpoint(final)["arch"] == arch


def _stopped_at_update_3_and_resumed(spec, tmp_path):
    """Train ``spec`` straight and once stopped by SIGTERM after update 3 and resumed; asserts the
    final checkpoints are the same bytes and returns the resumed one."""
    train(spec, tmp_path / "reference", progress=False, tracker=Offline())

    def terminate(step):
        if step == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    with pytest.raises(TrainingInterrupted):
        train(spec, tmp_path / "run", progress=False, tracker=Offline(terminate))
    train(spec, tmp_path / "run", progress=False, tracker=Offline())
    final = "checkpoints/update_00005.pt"
    assert (tmp_path / "run" / final).read_bytes() == (tmp_path / "reference" / final).read_bytes()
    return tmp_path / "run" / final


def test_a_second_sigterm_still_checkpoints_a_second_sigint_stops_at_once(tiny, tmp_path):
    """At a Slurm time limit the trainer gets SIGTERM from slurmd and again from srun (measured:
    15 ms apart); only Ctrl-C twice means "stop now"."""
    spec, _ = tiny

    def twice(signum):
        def hook(step):
            if step == 3:
                os.kill(os.getpid(), signum)
                os.kill(os.getpid(), signum)

        return hook

    with pytest.raises(TrainingInterrupted) as stopped:
        train(spec, tmp_path / "term", progress=False, tracker=Offline(twice(signal.SIGTERM)))
    assert stopped.value.update == 3 and "update_00003.pt" in listing(tmp_path / "term")["resume"]
    with pytest.raises(SystemExit) as stopped_now:
        train(spec, tmp_path / "int", progress=False, tracker=Offline(twice(signal.SIGINT)))
    assert stopped_now.value.code == 130 and "update_00003.pt" not in listing(tmp_path / "int")["resume"]


def test_wall_time_checkpoints_are_superseded_by_the_scheduled_ones(tiny, tmp_path):
    spec, reference = tiny
    out = tmp_path / "run"
    seen = {}
    train(
        spec,
        out,
        progress=False,
        checkpoint_minutes=1e-9,  # due after every update
        tracker=Offline(lambda step: seen.setdefault(step, sorted(p.name for p in (out / "resume").glob("*.pt")))),
    )
    assert seen[4] == ["update_00003.pt"]  # an extra checkpoint between the scheduled 2 and 4
    assert (
        listing(out)
        == listing(reference)
        == {
            "checkpoints": ["update_00002.pt", "update_00004.pt", "update_00005.pt"],
            "resume": ["metrics.parquet", "update_00005.pt"],
        }
    )
    final = "checkpoints/update_00005.pt"
    assert (out / final).read_bytes() == (reference / final).read_bytes()
    assert (out / final).stat().st_ino == (out / "resume" / "update_00005.pt").stat().st_ino  # a link, no copy


def test_rerun_of_a_finished_run_whose_outputs_were_removed_redoes_no_update(tiny, monkeypatch, capsys):
    spec, out = tiny
    before = {
        name: (out / name).read_bytes()
        for name in ("checkpoints/update_00005.pt", "metrics.parquet", "train_summary.json")
    }
    for name in before:  # what Snakemake does before it reruns a job
        (out / name).unlink()

    def no_update(self):
        raise AssertionError("a finished run was trained again")

    monkeypatch.setattr("softarm.rl.train.Learner.step", no_update)
    train(spec, out, progress=False, tracker=Offline())
    assert "resuming" in capsys.readouterr().err
    assert {name: (out / name).read_bytes() for name in before} == before  # timings too: kept in resume/


def test_changed_configuration_starts_fresh_and_says_so(tiny, tmp_path, capsys):
    _, old_run = tiny
    changed = write_config(tmp_path / "changed.yaml", budget=TINY, train={"ent_coef": 0.02})
    spec = resolve_spec("ppo", 2, 0, "smoke", changed)
    fresh = tmp_path / "fresh"
    train(spec, fresh, progress=False, tracker=Offline())
    old_final = (old_run / "checkpoints" / "update_00005.pt").read_bytes()
    capsys.readouterr()

    train(spec, old_run, progress=False, tracker=Offline())
    err = [line for line in capsys.readouterr().err.splitlines() if "another configuration" in line]
    assert len(err) == 1 and "train.ent_coef" in err[0] and "starting from update 0" in err[0]
    assert (old_run / "stale" / "checkpoints" / "update_00005.pt").read_bytes() == old_final  # moved, not lost
    final = "checkpoints/update_00005.pt"
    assert (old_run / final).read_bytes() == (fresh / final).read_bytes() != old_final
    assert listing(old_run) == listing(fresh)


def test_resume_skips_a_damaged_newest_checkpoint(tiny, tmp_path, capsys):
    spec, reference = tiny
    out = tmp_path / "run"
    train(spec, out, progress=False, tracker=Offline())
    (out / "checkpoints" / "update_00005.pt").write_bytes(b"broken")  # its resume/ link is the same file
    summary = train(spec, out, progress=False, tracker=Offline())
    err = capsys.readouterr().err
    assert "skipping checkpoint" in err and "update_00005.pt" in err and "resuming" in err
    assert summary["updates"] == 5
    final = "checkpoints/update_00005.pt"
    assert (reference / final).read_bytes() == (out / final).read_bytes()


@pytest.mark.parametrize("tracking", ["", "[1, 2]"])
def test_a_damaged_tracking_file_does_not_block_resuming(tiny, tmp_path, capsys, tracking):
    """tracking.json only names the MLflow run to reopen: empty or a list, it is named and read as absent."""
    spec, reference = tiny
    out = tmp_path / "resumed"
    shutil.copytree(reference / "checkpoints", out / "checkpoints")
    (out / "tracking.json").write_text(tracking)
    train(spec, out, progress=False, tracker=Offline())
    err = capsys.readouterr().err
    assert f"softarm: warning: {out / 'tracking.json'} is not a JSON mapping" in err and "resuming" in err
    assert (out / "checkpoints/update_00005.pt").read_bytes() == (
        reference / "checkpoints/update_00005.pt"
    ).read_bytes()


def test_a_second_training_into_a_folder_in_use_refuses_before_writing(tiny, tmp_path):
    """Two trainings into one folder would interleave their checkpoints: the second refuses."""
    spec, _ = tiny
    run = RunDir(tmp_path / "busy")
    with run.locked():
        with pytest.raises(ValueError, match=f"^run folder {run.root} in use by pid {os.getpid()}$"):
            train(spec, run.root, progress=False, tracker=Offline())
    assert sorted(p.name for p in run.root.iterdir()) == ["train.lock"]
    train(spec, run.root, progress=False, tracker=Offline())  # free again: it trains
    assert run.read_summary()["updates"] == TINY["updates"]


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume_is_bit_identical(tmp_path):
    """``softarm train`` killed (SIGKILL) twice at moments drawn by the test, with wall-time
    checkpoints on, then run to the end: the same files as an uninterrupted run."""
    budget = {**TINY, "updates": 12, "checkpoint_every": 5}
    config = write_config(tmp_path / "c.yaml", budget=budget)
    reference = tmp_path / "reference"
    train(resolve_spec("ppo", 2, 0, "smoke", config), reference, progress=False, tracker=Offline())
    out = tmp_path / "killed"
    command = [*train_command(out, config), "--checkpoint-minutes", "0.0001"]
    rng = random.Random(20261214)
    for _ in range(2):
        done = max((int(p.stem[7:]) for p in (out / "resume").glob("update_*.pt")), default=0)
        victim = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 240
        while max((int(p.stem[7:]) for p in (out / "resume").glob("update_*.pt")), default=0) <= done:
            assert victim.poll() is None and time.monotonic() < deadline, "victim ended before it could be killed"
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.5))
        victim.send_signal(signal.SIGKILL)
        victim.wait()
    assert not (out / "checkpoints" / "update_00012.pt").exists(), "the kills came too late to test anything"
    resumed = run_train(out, config, arch="ppo", n=2)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stderr
    final = "checkpoints/update_00012.pt"
    assert (reference / final).read_bytes() == (out / final).read_bytes()
    assert listing(out) == listing(reference)
    a, b = pl.read_parquet(reference / "metrics.parquet"), pl.read_parquet(out / "metrics.parquet")
    assert a.height == b.height == 12 and a.select(DETERMINISTIC).equals(b.select(DETERMINISTIC))


def test_a_checkpoint_from_before_a_new_hyperparameter_resumes(tiny, tmp_path, capsys):
    """A field added to Hyperparams later (absent from an older checkpoint's config) counts as its
    default; a field the checkpoint has with another value still starts the run over."""
    from softarm.rl.resume import same_configuration

    spec, _ = tiny
    wanted = spec.resolved()
    older = {**wanted, "train": {k: v for k, v in wanted["train"].items() if k not in ("entropy", "stagger_arms")}}
    assert same_configuration(older, wanted)
    assert not same_configuration({**older, "train": {**older["train"], "ent_coef": 0.5}}, wanted)
    assert not same_configuration(wanted, {**wanted, "train": {**wanted["train"], "entropy": "squashed"}})
    # an env setting added later, nested or not, counts as its default too
    task = {k: v for k, v in wanted["env"]["task"].items() if k != "horizon"}
    older_env = {**wanted, "env": {**{k: v for k, v in wanted["env"].items() if k != "failure"}, "task": task}}
    assert same_configuration(older_env, wanted)
    changed = {**wanted["env"], "task": {**wanted["env"]["task"], "horizon": 7}}
    assert not same_configuration({**wanted, "env": changed}, wanted)


def test_a_checkpoint_from_before_the_observation_and_message_options_resumes(tiny):
    """No env.observation (full) nor train.messages/message_rounds in an older checkpoint: the defaults."""
    from softarm.rl.resume import same_configuration

    spec, _ = tiny
    wanted = spec.resolved()
    assert wanted["env"]["observation"] == {"kind": "full", "neighbours": None}
    older = {
        **wanted,
        "env": {k: v for k, v in wanted["env"].items() if k != "observation"},
        "train": {k: v for k, v in wanted["train"].items() if k not in ("messages", "message_rounds")},
    }
    assert same_configuration(older, wanted)
    local = {**wanted, "env": {**wanted["env"], "observation": {"kind": "local", "neighbours": 0}}}
    assert not same_configuration(older, local) and not same_configuration(local, wanted)
    chain = {**wanted, "train": {**wanted["train"], "messages": "neighbours"}}
    assert not same_configuration(older, chain)


def test_a_local_observation_beyond_the_arm_is_refused_before_training(tmp_path):
    config = write_config(tmp_path / "c.yaml", budget=TINY, env={"observation": {"kind": "local", "neighbours": 3}})
    assert resolve_spec("mappo", 4, 0, "smoke", config).env.observation.neighbours == 3
    with pytest.raises(ValueError, match=r"^env\.observation\.neighbours must be in 0\.\.2 for n_sections=3, got 3$"):
        resolve_spec("mappo", 3, 0, "smoke", config)


def test_local_observation_and_neighbour_messages_resume_bit_identically(tmp_path):
    config = write_config(
        tmp_path / "c.yaml",
        budget=TINY,
        env={"observation": {"kind": "local", "neighbours": 1}},
        train={"messages": "neighbours", "message_rounds": 2},
    )
    spec = resolve_spec("mappo", 4, 0, "smoke", config)
    payload = load_checkpoint(_stopped_at_update_3_and_resumed(spec, tmp_path))
    assert payload["config"]["env"]["observation"] == {"kind": "local", "neighbours": 1}
    assert payload["model"]["encoder.0.weight"].shape[-2] == 9 + 14
