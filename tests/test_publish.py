"""softarm.publish: what a published results folder holds, and that it appears whole or not at all."""

import json
import shutil
from dataclasses import fields

import pytest
import torch

from softarm.cli import main
from softarm.publish import Manifest, publish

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
    "results/lake/episodes/arch=mappo/n=2/seed=0/scenario=nominal/.snakemake_timestamp",
    "results/tables/.snakemake_timestamp",
    ".snakemake/metadata/x",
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
    assert not list(out.rglob(".snakemake*"))  # Snakemake's state is run debris
    assert ".snakemake/" in (out / ".gitignore").read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name != "workflow"] == ["published"]  # no staging left
    assert ".snakemake_timestamp" in (out / ".gitignore").read_text()


def test_the_manifest_records_what_made_the_folder(workdir, tmp_path):
    summary = workdir / RUN / "train_summary.json"
    summary.write_text('{"git_commit": "abc1234", "config_hash": "8a0e137d05de2d50"}')
    out = tmp_path / "published"
    assert main(["workflow", "publish", "--from", str(workdir), "--out", str(out), "--command", "snakemake -c2",
                 "--wall-time", "61.5"]) == 0  # fmt: skip
    manifest = Manifest.read(out)
    assert (manifest.command, manifest.commit, manifest.config_hash) == ("snakemake -c2", "abc1234", "8a0e137d05de2d50")
    assert manifest.wall_time_s == 61.5 and manifest.regenerate is None
    assert manifest.cpu_capability == torch.backends.cpu.get_cpu_capability()
    assert sorted(json.loads((out / "manifest.json").read_text())) == sorted(f.name for f in fields(Manifest))


def test_the_manifest_leaves_unknowns_null(workdir, tmp_path):
    other = workdir / "results/runs/ppo/n2/seed0/train_summary.json"
    other.parent.mkdir(parents=True)
    other.write_text('{"git_commit": null, "config_hash": "0000000000000000"}')
    (workdir / RUN / "train_summary.json").write_text('{"git_commit": null, "config_hash": "1111111111111111"}')
    publish(workdir, tmp_path / "published")
    manifest = Manifest.read(tmp_path / "published")
    assert (manifest.command, manifest.commit, manifest.config_hash, manifest.wall_time_s) == (None,) * 4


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


def test_add_with_n_takes_only_those_cells(workdir, tmp_path, capsys):
    out = tmp_path / "published"
    publish(workdir, out)
    seeds = tmp_path / "seeds"
    for n in (2, 6):
        for name in KEPT:
            if name.startswith(("results/lake", "results/curves", "results/runs", "benchmarks/train")):
                name = name.replace("seed=0", "seed=1").replace("seed0", "seed1")
                name = name.replace("n=2", f"n={n}").replace("/n2/", f"/n{n}/").replace("_n2_", f"_n{n}_")
                (seeds / name).parent.mkdir(parents=True, exist_ok=True)
                (seeds / name).write_bytes(name.encode())
    assert main(["workflow", "publish", "--from", str(seeds), "--add", "--n", "6", "--out", str(out)]) == 0
    added = sorted(
        str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and ("seed1" in str(p) or "seed=1" in str(p))
    )
    assert added and all("n=6" in name or "/n6/" in name or "_n6_" in name for name in added), added
    assert len(added) == 5  # episodes, training, curves, the run summary, the benchmark
    capsys.readouterr()
    assert main(["workflow", "publish", "--from", str(seeds), "--n", "6", "--out", str(tmp_path / "new")]) == 2
    assert "--n: only with --add" in capsys.readouterr().err


LINKED = [
    "results/config/leak.yaml",
    "results/tables/leak.md",
    "results/lake/episodes/arch=mappo/n=2/seed=0/scenario=nominal/update=4/leak.parquet",
    "results/runs/mappo/n2",  # a linked folder on the way to a run summary
]


@pytest.mark.parametrize(
    ("adding", "linked"),
    [(False, name) for name in LINKED] + [(True, name) for name in LINKED if "tables" not in name],  # add: no tables
)
def test_a_symbolic_link_is_refused_naming_it_before_anything_is_written(workdir, tmp_path, capsys, linked, adding):
    """Followed, a link planted in a workflow directory would publish the contents of its target."""
    secret = tmp_path / "secret"
    (secret / "seed0").mkdir(parents=True)
    (secret / "seed0" / "train_summary.json").write_text('{"secret": 1}')
    (secret / "key").write_text("secret")
    out = tmp_path / "published"
    if adding:
        publish(workdir, out)
    link = workdir / linked
    if link.exists():
        shutil.rmtree(link)
    link.symlink_to(secret if linked.endswith("n2") else secret / "key")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file() and not p.is_symlink()}
    argv = ["workflow", "publish", "--from", str(workdir), "--out", str(out), *(["--add"] if adding else [])]
    assert main(argv) == 2
    nothing = "nothing copied" if adding else "nothing written"
    assert capsys.readouterr().err == (
        f"softarm workflow: error: --from: {link} is a symbolic link; a published folder holds its own files, "
        f"not links ({nothing})\n"
    )
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file() and not p.is_symlink()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["workflow", "secret", *(["published"] * adding)])
