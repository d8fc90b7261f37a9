import signal
import subprocess
import time

import polars as pl

from softarm.rl.train import resolve_spec, train

from tests.rl.rl_helpers import ROOT, run_train, train_command, write_config

BUDGET = {"updates": 12, "rollout_steps": 512, "num_arms": 8, "checkpoint_every": 3}
DETERMINISTIC = ["update", "env_steps", "mean_return", "success_rate", "episode_length", "entropy", "policy_loss",
                 "value_loss", "approx_kl", "clip_fraction", "explained_variance"]


def test_sigkill_then_resume_is_bit_identical(tmp_path):
    config = write_config(tmp_path / "c.yaml", budget=BUDGET)
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    victim = subprocess.Popen(train_command(killed, config, arch="mappo", n=3), cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # Kill mid-run: just after the first checkpoint, well before the end.
    deadline = time.monotonic() + 120
    while not (killed / "checkpoints" / "update_00003.pt").exists():
        assert victim.poll() is None and time.monotonic() < deadline, "victim ended before it could be killed"
        time.sleep(0.005)
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    assert not (killed / "checkpoints" / "update_00012.pt").exists()
    reference = run_train(straight, config, arch="mappo", n=3)
    assert reference.returncode == 0, reference.stderr
    resumed = run_train(killed, config, arch="mappo", n=3)
    assert resumed.returncode == 0, resumed.stderr

    final = "checkpoints/update_00012.pt"
    assert (straight / final).read_bytes() == (killed / final).read_bytes()
    a = pl.read_parquet(straight / "metrics.parquet")
    b = pl.read_parquet(killed / "metrics.parquet")
    assert a.height == b.height == 12
    assert a.select(DETERMINISTIC).equals(b.select(DETERMINISTIC))
    assert sorted(p.name for p in (killed / "checkpoints").iterdir()) == [
        "update_00003.pt", "update_00006.pt", "update_00009.pt", "update_00012.pt"]


def test_resume_skips_a_damaged_newest_checkpoint(tmp_path, capsys):
    config = write_config(tmp_path / "c.yaml", budget={**BUDGET, "updates": 4, "checkpoint_every": 2})
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    reference, out = tmp_path / "reference", tmp_path / "run"
    train(spec, reference, progress=False)
    train(spec, out, progress=False)
    (out / "checkpoints" / "update_00004.pt").write_bytes(b"broken")
    summary = train(spec, out, progress=False)
    err = capsys.readouterr().err
    assert "skipping checkpoint" in err and "update_00004.pt" in err
    assert summary["updates"] == 4
    final = "checkpoints/update_00004.pt"
    assert (reference / final).read_bytes() == (out / final).read_bytes()
