"""The script that made docs/results/ablation/remedies/long_ppo_n8 (a folder that predates the
workflow's studies) stops at its first error and writes nothing into docs/: it is run on a copy
laid out as in the repository, with a stand-in ``softarm`` on PATH that records its calls."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

FOLDER = "docs/results/ablation/remedies/long_ppo_n8"
ROOT = Path(__file__).resolve().parents[1]
FAKE = """#!/bin/sh
echo "$*" >> {calls}
case "$*" in *"{fail}"*) echo "softarm: error: stand-in failure" >&2; exit 1;; esac
"""


@pytest.fixture
def repo(tmp_path):
    """A copy of the folder's script and configs at its place under ``tmp_path/repo``."""
    folder = tmp_path / "repo" / FOLDER
    folder.mkdir(parents=True)
    for path in (ROOT / FOLDER).iterdir():
        if path.suffix in (".sh", ".yaml"):
            shutil.copy2(path, folder)
    return tmp_path / "repo"


def snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def run(repo: Path, *args: str, fail: str = "never", softarm: bool = True, cwd: Path | None = None):
    bin_dir = repo.parent / "bin"
    bin_dir.mkdir(exist_ok=True)
    calls = repo.parent / "calls.txt"
    (bin_dir / "softarm").unlink(missing_ok=True)
    if softarm:
        (bin_dir / "softarm").write_text(FAKE.format(calls=calls, fail=fail))
        (bin_dir / "softarm").chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}:/usr/bin:/bin"}
    script = repo / FOLDER / "run.sh"
    result = subprocess.run(
        ["bash", str(script), *args], cwd=cwd or repo / FOLDER, env=env, capture_output=True, text=True, timeout=60
    )
    return result, calls.read_text().splitlines() if calls.exists() else []


@pytest.mark.parametrize("workdir", ["docs/run", f"{FOLDER}/runs", "."])
def test_a_workdir_inside_docs_is_refused_before_anything_is_written(repo, workdir):
    before = snapshot(repo)
    result, calls = run(repo, workdir, cwd=repo if workdir.startswith("docs") else repo / FOLDER)
    assert result.returncode == 2 and calls == []
    assert result.stderr.startswith("run.sh: WORKDIR ") and "a published folder is data" in result.stderr
    assert snapshot(repo) == before


def test_without_a_workdir_or_softarm_nothing_runs(repo, tmp_path):
    before = snapshot(repo)
    assert run(repo)[0].returncode == 2
    result, _ = run(repo, str(tmp_path / "work"), softarm=False)
    assert result.returncode == 2 and "softarm is not on PATH" in result.stderr
    assert snapshot(repo) == before and not (tmp_path / "work").exists()


def test_the_first_error_stops_the_script(repo, tmp_path):
    before = snapshot(repo)
    result, calls = run(repo, str(tmp_path / "work"), fail="--out runs/log_std_max")
    assert result.returncode == 1 and "failed" in result.stderr
    assert not [call for call in calls if "entropy" in call]  # the second pair never starts
    times = (tmp_path / "work" / "times.txt").read_text()
    assert "log_std_max rc" not in times and "all wall_s" not in times
    assert snapshot(repo) == before


def test_a_run_writes_only_into_its_workdir(repo, tmp_path):
    before = snapshot(repo)
    result, calls = run(repo, str(tmp_path / "work"))
    assert result.returncode == 0, result.stderr
    here = (repo / FOLDER).resolve()
    assert f"train --arch ppo --n 8 --seed 0 --config {here}/base.yaml --out runs/base --no-progress" in calls
    assert len(calls) == 8  # four trainings, four curve evaluations
    times = (tmp_path / "work" / "times.txt").read_text().splitlines()
    assert len(times) == 6 and times[-1].startswith("all wall_s=")
    assert snapshot(repo) == before
