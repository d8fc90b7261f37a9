"""Fixtures shared by the test packages: a per-test MLflow store, small trainings whose
checkpoints they evaluate."""

import pytest

from softarm.rl.train import resolve_spec, train
from tests.rl.rl_helpers import write_config


@pytest.fixture(autouse=True)
def _tracking_in_tmp(tmp_path, monkeypatch):
    """Keep every test's MLflow store in its own temp folder (never an mlflow.db in the checkout)."""
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """Tiny PPO and MAPPO runs (n=3, 2 updates): their final checkpoints by arch."""
    out = tmp_path_factory.mktemp("run")
    config = write_config(
        out / "config.yaml", budget={"updates": 2, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 1}
    )
    paths = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{out / 'mlflow.db'}")
        for arch in ("ppo", "mappo"):
            train(resolve_spec(arch, 3, 0, "smoke", config), out / arch, progress=False)
            paths[arch] = out / arch / "checkpoints" / "update_00002.pt"
    return paths


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """A smoke MAPPO run (n=3, seed 1) with its checkpoints and its MLflow parent run."""
    import os

    out = tmp_path_factory.mktemp("run")
    saved = os.environ.get("MLFLOW_TRACKING_URI")
    os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{out / 'mlflow.db'}"
    try:
        train(resolve_spec("mappo", 3, 1, "smoke"), out / "mappo", progress=False)
    finally:
        if saved is None:
            os.environ.pop("MLFLOW_TRACKING_URI")
        else:
            os.environ["MLFLOW_TRACKING_URI"] = saved
    return out / "mappo"
