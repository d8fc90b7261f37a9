"""A regeneration from the lake (``from_lake``) refuses a folder that lacks a source its grid names
(softarm.regeneration): Snakemake would keep the old table and exit 0."""

from pathlib import Path

import pytest

from softarm.regeneration import check_sources, sources

GRID = {
    "archs": ["ppo", "mappo"],
    "n": [4, 2],
    "seeds": [0],
    "scenarios": ["nominal", "disturbance"],
    "baselines": ["scripted"],
}


def config(**study) -> dict:
    return {"grid": GRID, "env": {}, "from_lake": True, "study": study}


def plant(root: Path, config: dict) -> None:
    for path in sources(config, root):
        if path.suffix in (".json", ".yaml"):
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("{}\n")
        else:
            (path / "update=3").mkdir(parents=True, exist_ok=True)
            (path / "update=3" / "part-0.parquet").touch()


def refusal(root: Path, config: dict) -> str:
    with pytest.raises(ValueError) as error:
        check_sources(config, root)
    assert "\n" not in str(error.value)
    return str(error.value)


def test_the_sources_are_every_cell_the_rules_read():
    paths = [str(path) for path in sources(config())]
    cells = 2 * 2 * 1 * 2  # arch, n, seed, scenario
    assert len(paths) == 2 * cells + 2 * 1 * 2 + 3 * 4 + 1  # episodes and mean action, scripted, per training, env
    for expected in (
        "results/lake/episodes/arch=ppo/n=2/seed=0/scenario=nominal",
        "results/mean_action/episodes/arch=mappo/n=4/seed=0/scenario=disturbance",
        "results/lake/episodes/arch=scripted/n=4/seed=0/scenario=disturbance",
        "results/curves/episodes/arch=mappo/n=2/seed=0/scenario=nominal",
        "results/lake/training/arch=ppo/n=4/seed=0",
        "results/runs/mappo/n4/seed0/train_summary.json",
        "results/config/env.yaml",  # the settling-time figure reads it
    ):
        assert expected in paths
    assert not [path for path in paths if "provenance" in path]  # folders published before it lack it
    assert paths[0] == "results/lake/episodes/arch=ppo/n=2/seed=0/scenario=nominal"  # n in order


def test_a_complete_folder_passes(tmp_path):
    plant(tmp_path, config())
    check_sources(config(), tmp_path)


@pytest.mark.parametrize(
    "source",
    [
        "results/lake/episodes/arch=mappo/n=4/seed=0/scenario=disturbance",
        "results/lake/episodes/arch=scripted/n=2/seed=0/scenario=nominal",
        "results/mean_action/episodes/arch=ppo/n=2/seed=0/scenario=nominal",
        "results/curves/episodes/arch=ppo/n=4/seed=0/scenario=nominal",
        "results/lake/training/arch=mappo/n=2/seed=0",
        "results/runs/ppo/n2/seed0/train_summary.json",
        "results/config/env.yaml",
    ],
)
def test_a_missing_source_is_named(tmp_path, source):
    plant(tmp_path, config())
    path = tmp_path / source
    if path.is_dir():
        for part in path.rglob("*.parquet"):  # an empty partition folder counts no cell
            part.unlink()
    else:
        path.unlink()
    message = refusal(tmp_path, config())
    assert message.startswith(f"from_lake: {source} is missing in {tmp_path.resolve()} (missing: 1 of the 33 ")


def test_the_first_missing_source_is_named_with_the_count(tmp_path):
    message = refusal(tmp_path, config())
    assert message.startswith("from_lake: results/lake/episodes/arch=ppo/n=2/seed=0/scenario=nominal is missing")
    assert "(missing: 33 of the 33 partitions and files the grid names)" in message


def test_a_study_folder_that_is_missing_is_named(tmp_path):
    compare = config(compare={"label": "grid", "workdir": "../base"})
    plant(tmp_path / "here", config())
    message = refusal(tmp_path / "here", compare)
    assert message.startswith(f"study.compare.workdir: ../base is not a folder (seen from {tmp_path.resolve()}/here)")

    settings = {
        **config(settings={"k0": ".", "k1": "../k1", "k0_neighbours": None}),
        "grid": {**GRID, "archs": ["mappo"]},
    }
    assert refusal(tmp_path / "here", settings).startswith("study.settings.k1: ../k1 is not a folder")


def test_the_base_and_the_settings_cells_are_sources(tmp_path):
    here = tmp_path / "ablation" / "remedies" / "stagger"
    compare = config(compare={"label": "grid", "workdir": "../.."})
    plant(here, compare)
    check_sources(compare, here)
    assert (tmp_path / "ablation/results/lake/episodes/arch=ppo/n=2/seed=0/scenario=actuator_failure").is_dir()
    for part in (tmp_path / "ablation/results/curves").rglob("*.parquet"):
        part.unlink()
    message = refusal(here, compare)
    curve = "../../results/curves/episodes/arch=ppo/n=2/seed=0/scenario=nominal"
    assert message.startswith(f"from_lake: {curve} is missing")

    grid = {**GRID, "archs": ["mappo"]}
    settings = {**config(settings={"k0": ".", "k1": "../k1", "full": None}), "grid": grid}
    k0 = tmp_path / "k0"
    plant(k0, settings)
    check_sources(settings, k0)
    assert {path.name for path in (tmp_path / "k1/results/lake/episodes").iterdir()} == {
        "arch=mappo",
        "arch=mappo_nomsg",
        "arch=ippo",
    }  # the archs the study compares in that setting


def test_a_setting_the_study_does_not_know_is_named_before_any_folder(tmp_path):
    assert refusal(tmp_path, config(settings={"k7": "../k7"})).startswith("study.settings: unknown setting 'k7'")
    ppo_only = {**config(settings={"k0": "."}), "grid": {**GRID, "archs": ["ppo"]}}
    assert refusal(tmp_path, ppo_only).startswith("study.settings: k0 is this directory, whose grid.archs run none of")
