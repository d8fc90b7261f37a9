"""softarm.publish: what a published results folder holds, and that it appears whole or not at all."""

import shutil

import pytest

from softarm.cli import main
from softarm.publish import publish

RUN = "results/runs/mappo/n2/seed0"
KEPT = [
    "results/lake/episodes/arch=mappo/n=2/seed=0/scenario=nominal/update=4/part.parquet",
    "results/lake/training/arch=mappo/n=2/seed=0/part.parquet",
    "results/curves/episodes/arch=mappo/n=2/seed=0/scenario=nominal/update=2/part.parquet",
    "results/config/env.yaml",
    "results/tables/scenario1.md",
    "results/figures/snapshots.png",
    f"{RUN}/train_summary.json",
    "benchmarks/train/mappo_n2_seed0.tsv",
]
LEFT_OUT = [
    f"{RUN}/checkpoints/update_00004.pt",
    f"{RUN}/resume/update_00004.pt",
    f"{RUN}/metrics.parquet",
    "results/lake/steps/arch=mappo/n=2/seed=0/scenario=nominal/update=4/part.parquet",
    "results/lake/episodes/arch=mappo/n=2/seed=0/scenario=nominal/update=4/.part.parquet.vm-1.x.tmp",
    "results/lake/.tmp/half-written.parquet",
    "mlflow.db",
    "logs/train/mappo_n2_seed0.log",
    "benchmarks/tables/scenario1.tsv",
]


@pytest.fixture
def workdir(tmp_path):
    root = tmp_path / "workflow"
    for i, name in enumerate(KEPT + LEFT_OUT):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(bytes([i]) * (i + 1))
    return root


def test_publishes_what_the_reports_read_and_nothing_else(workdir, tmp_path):
    out = tmp_path / "published"
    sizes = publish(workdir, out)
    for name in KEPT:
        assert (out / name).read_bytes() == (workdir / name).read_bytes(), name
    for name in LEFT_OUT:
        assert not (out / name).exists(), name
    assert sum(sizes.values()) == sum((workdir / name).stat().st_size for name in KEPT)
    assert ".snakemake/" in (out / ".gitignore").read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name != "workflow"] == ["published"]  # no staging left


def test_an_existing_folder_is_refused_and_kept(workdir, tmp_path, capsys):
    out = tmp_path / "published"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["workflow", "publish", "--from", str(workdir), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "exists" in err and len(err.strip().splitlines()) == 1
    assert [p.name for p in out.iterdir()] == ["mine.txt"]


def test_a_folder_without_a_lake_is_refused(tmp_path, capsys):
    assert main(["workflow", "publish", "--from", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "--from" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_failed_copy_leaves_no_folder(workdir, tmp_path, monkeypatch):
    def disk_full(src, dst, *args, **kwargs):
        if str(src).endswith(".tsv"):
            raise OSError("No space left on device")
        return real_copy2(src, dst, *args, **kwargs)

    real_copy2 = shutil.copy2
    monkeypatch.setattr(shutil, "copy2", disk_full)
    with pytest.raises(OSError):
        publish(workdir, tmp_path / "published")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["workflow"]


def test_add_merges_new_seeds_into_a_published_folder(workdir, tmp_path, capsys):
    out = tmp_path / "published"
    publish(workdir, out)
    seeds = tmp_path / "seeds"
    new = [name.replace("seed=0", "seed=1").replace("seed0", "seed1") for name in KEPT if "results/tables" not in name]
    for i, name in enumerate(new):
        (seeds / name).parent.mkdir(parents=True, exist_ok=True)
        (seeds / name).write_bytes(bytes([100 + i]) * (i + 1))
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert main(["workflow", "publish", "--from", str(seeds), "--add", "--out", str(out)]) == 0
    for name in new:
        if name.startswith(("results/lake", "results/curves", "results/runs", "benchmarks/train")):
            assert (out / name).read_bytes() == (seeds / name).read_bytes(), name
    assert (out / "results/config/added/seeds/env.yaml").read_bytes() == (
        seeds / "results/config/env.yaml"
    ).read_bytes()
    assert (
        not (out / "results/figures/snapshots.png").read_bytes()
        == (seeds / "results/figures/snapshots.png").read_bytes()
    )
    assert all(path.read_bytes() == data for path, data in before.items())  # what was there is untouched
    assert main(["workflow", "publish", "--from", str(seeds), "--add", "--out", str(out)]) == 0  # idempotent
    capsys.readouterr()
    clash = seeds / KEPT[0].replace("seed=0", "seed=1")
    clash.write_bytes(b"other")
    snapshot = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert main(["workflow", "publish", "--from", str(seeds), "--add", "--out", str(out)]) == 2
    assert "exists with other content" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == snapshot  # nothing copied
    assert main(["workflow", "publish", "--from", str(seeds), "--add", "--out", str(tmp_path / "none")]) == 2
    assert "is not a published folder" in capsys.readouterr().err
