"""train.precision: validated, resolved for the CPU (auto), bf16 only inside the update's forward
passes, and resumable bit for bit."""

import dataclasses

import numpy as np
import pytest
import torch

from softarm.config import EnvConfig, TaskParams
from softarm.envs.core import ArmBatch
from softarm.envs.observations import state_dim
from softarm.rl import precision
from softarm.rl.checkpoint import save_checkpoint
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import build_agent
from softarm.rl.ppo import make_batch
from softarm.rl.rollout import RunningNorm, collect_rollout, gae
from softarm.rl.rundir import RunDir
from softarm.rl.train import Learner, resolve_spec, train
from tests.rl.rl_helpers import needs_native_bf16, write_config


@pytest.mark.parametrize("bad", ["fp16", "BF16", "", 16])
def test_precision_is_validated_by_name(bad):
    with pytest.raises(ValueError, match="train.precision must be one of auto, fp32, bf16"):
        Hyperparams(precision=bad)


def test_bad_precision_in_config_is_rejected_before_training(tmp_path):
    config = write_config(tmp_path / "c.yaml", train={"precision": "half"})
    with pytest.raises(ValueError, match="train.precision"):
        resolve_spec("ppo", 2, 0, "smoke", config)


@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_bf16_forward_is_close_to_fp32_and_keeps_fp32_parameters(arch):
    torch.manual_seed(0)
    agent = build_agent(arch, 4, Hyperparams())
    s = torch.randn(64, state_dim(4))
    with torch.no_grad():
        exact = agent.mean(s), agent.value(s)
        with precision.forward_precision("bf16"):
            low = agent.mean(s), agent.value(s)
    assert low[0].dtype == torch.bfloat16  # the autocast really ran the matmuls in bf16
    for a, b in zip(exact, low):
        assert not torch.equal(a, b.float())
        torch.testing.assert_close(b.float(), a, atol=0.05 * a.abs().max().item() + 1e-3, rtol=0.05)
    assert all(p.dtype == torch.float32 for p in agent.parameters())


def test_next_values_reused_from_the_following_step_equal_a_direct_evaluation():
    env = EnvConfig(task=TaskParams(horizon=7))  # several episode ends inside one rollout
    arms = ArmBatch(2, 4, "nominal", env)
    hp = Hyperparams()
    torch.manual_seed(0)
    agent = build_agent("ppo", 2, hp)
    rollout, _, stats = collect_rollout(
        arms,
        agent,
        RunningNorm(state_dim(2)),
        torch.Generator().manual_seed(0),
        arms.reset(),
        {"return": np.zeros(4)},
        20,
        "paper",
    )
    assert stats.episodes >= 8
    with torch.no_grad():
        value, next_value = agent.value(rollout.obs), agent.value(rollout.final_obs)
    adv, _ = gae(rollout.reward, value, next_value, rollout.terminated, rollout.done, hp.gamma, hp.gae_lambda)
    torch.testing.assert_close(make_batch(agent, rollout, hp).advantage, adv.reshape(-1, 1), rtol=0, atol=1e-6)


@needs_native_bf16
@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_bf16_resume_is_bit_identical(tmp_path, arch):
    budget = {"updates": 4, "rollout_steps": 256, "num_arms": 8, "checkpoint_every": 4}
    config = write_config(tmp_path / "c.yaml", budget=budget, train={"precision": "bf16"})
    spec = resolve_spec(arch, 3, 0, "smoke", config)
    assert spec.hparams.precision == "bf16"
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train(spec, straight, progress=False)
    # A run stopped after update 2 (its checkpoint written by hand), then resumed by train().
    learner = Learner(spec)
    for _ in range(2):
        learner.step()
    save_checkpoint(RunDir(resumed).checkpoint(2), learner.payload())
    train(spec, resumed, progress=False)
    final = "checkpoints/update_00004.pt"
    assert (straight / final).read_bytes() == (resumed / final).read_bytes()


def test_bench_precision_compares_every_update_tensor(tmp_path):
    import argparse

    import softarm.bench.precision as bench

    budget = {"updates": 2, "rollout_steps": 256, "num_arms": 8, "checkpoint_every": 2}
    spec = resolve_spec("mappo", 2, 0, "smoke", write_config(tmp_path / "c.yaml", budget=budget))
    train(spec, tmp_path / "run", progress=False)
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--checkpoint", str(tmp_path / "run/checkpoints/update_00002.pt")]))
    rows = {r["tensor"]: r for r in result["table"]}
    assert set(rows) == {"value", "advantage", "mean", "log_prob"}
    assert all(0 < float(r["mean_abs_diff"]) <= float(r["max_abs_diff"]) for r in rows.values())
    assert 0.5 < result["advantage_correlation"] <= 1.0


@pytest.mark.parametrize(("native", "effective"), [(True, "bf16"), (False, "fp32")])
def test_auto_takes_bf16_only_where_the_cpu_has_native_kernels(monkeypatch, native, effective):
    monkeypatch.setattr(precision, "native_bf16", lambda: native)
    assert precision.resolve_precision("auto").effective == effective
    assert precision.resolve_precision("fp32").effective == "fp32"
    assert precision.resolve_precision("bf16").effective == "bf16"
    learner = Learner(resolve_spec("ppo", 2, 0, "smoke", None))
    assert learner.hparams.precision == "fp32"  # the default config says fp32 on any CPU
    spec = dataclasses.replace(learner.spec, hparams=Hyperparams(precision="auto"))
    assert Learner(spec).hparams.precision == effective


def _auto_spec(tmp_path):
    budget = {"updates": 2, "rollout_steps": 128, "num_arms": 4, "checkpoint_every": 1}
    config = write_config(tmp_path / "c.yaml", budget=budget, train={"precision": "auto"})
    return resolve_spec("ppo", 2, 0, "smoke", config)


@pytest.mark.parametrize(("native", "effective"), [(True, "bf16"), (False, "fp32")])
def test_auto_is_recorded_in_the_summary_and_said_once_in_the_log(tmp_path, monkeypatch, capsys, native, effective):
    monkeypatch.setattr(precision, "native_bf16", lambda: native)
    summary = train(_auto_spec(tmp_path), tmp_path / "run", progress=False)
    assert summary["precision"] == "auto" and summary["precision_effective"] == effective
    native_text = "has native" if native else "has no native"
    assert native_text in summary["precision_reason"]
    said = [line for line in capsys.readouterr().err.splitlines() if "precision auto ->" in line]
    assert said == [f"softarm train: precision auto -> {effective} (auto: this CPU {native_text} bf16 kernels)"]


def test_a_run_resumed_on_another_cpu_keeps_the_precision_it_began_in(tmp_path, monkeypatch):
    spec = _auto_spec(tmp_path)
    monkeypatch.setattr(precision, "native_bf16", lambda: True)
    began = Learner(spec)
    began.step()
    assert began.payload()["precision"] == "bf16"
    save_checkpoint(RunDir(tmp_path / "run").checkpoint(1), began.payload())
    monkeypatch.setattr(precision, "native_bf16", lambda: False)  # resumed where auto means fp32
    summary = train(spec, tmp_path / "run", progress=False)
    assert summary["precision_effective"] == "bf16" and summary["precision_reason"].startswith("resumed")


@pytest.mark.parametrize(("native", "warned"), [(False, True), (True, False)])
def test_explicit_bf16_warns_once_where_it_is_emulated(monkeypatch, capsys, native, warned):
    monkeypatch.setattr(precision, "_warned", set())
    bf16 = precision.resolve_precision("bf16", native=native)
    for _ in range(3):
        precision.warn_if_emulated(bf16, native=native)
    lines = [line for line in capsys.readouterr().err.splitlines() if "emulated" in line]
    assert len(lines) == (1 if warned else 0)
    if warned:
        assert precision.EMULATED_BF16_PENALTY in lines[0]
    precision.warn_if_emulated(precision.resolve_precision("fp32", native=False), native=False)
    assert "emulated" not in capsys.readouterr().err
