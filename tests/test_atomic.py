"""Atomic writes: the umask's mode, and which temporaries are provably stale."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from softarm.atomic import HOST, STALE_AGE_S, atomic_write, temporary_is_stale, umask, write_text


@pytest.fixture
def set_umask():
    saved = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(saved)


@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600), (0o027, 0o640)])
def test_written_files_get_the_mode_of_the_umask(tmp_path, set_umask, mask, mode):
    set_umask(mask)
    assert umask() == mask
    path = write_text(tmp_path / "a.txt", "x")
    assert path.stat().st_mode & 0o777 == mode
    path = atomic_write(tmp_path / "sub" / "b.bin", lambda f: f.write(b"y"), temp_dir=tmp_path / ".tmp")
    assert path.stat().st_mode & 0o777 == mode and path.read_bytes() == b"y"
    assert list((tmp_path / ".tmp").iterdir()) == []


def dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_only_temporaries_of_gone_writers_are_stale(tmp_path):
    def temporary(name: str, age_s: float = 0.0):
        path = tmp_path / name
        path.write_bytes(b"part")
        os.utime(path, (time.time() - age_s, time.time() - age_s))
        return path

    assert temporary_is_stale(temporary(f".p.parquet.{HOST}-{dead_pid()}.ab12_x.tmp"))
    assert not temporary_is_stale(temporary(f".p.parquet.{HOST}-{os.getpid()}.ab12_x.tmp"))  # this process writes
    assert not temporary_is_stale(temporary(".p.parquet.otherhost-1.ab12_x.tmp"))  # cannot ask another host
    assert temporary_is_stale(temporary(".q.parquet.otherhost-1.ab12_x.tmp", age_s=STALE_AGE_S + 60))
    assert not temporary_is_stale(temporary(".old-style.abc.tmp", age_s=STALE_AGE_S - 60))
    assert temporary_is_stale(temporary(".old-style2.abc.tmp", age_s=STALE_AGE_S + 60))
    assert not temporary_is_stale(tmp_path / "gone.tmp")


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A working directory ``work`` and, beside it, a folder ``outside`` that nothing may reach."""
    (tmp_path / "work").mkdir()
    (tmp_path / "outside").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    return tmp_path / "work", tmp_path / "outside"


@pytest.mark.parametrize(
    ("link", "path", "temp_dir"),
    [
        ("results/tables", "results/tables/scenario1.md", None),  # a folder of the output's path
        ("results/tables", "results/tables/new/scenario1.md", None),  # a folder it would create there
        ("results", "results/tables/scenario1.md", None),  # a folder further up
        ("results/tables", "results/tables/../tables/scenario1.md", None),
        ("results/tables", "results/tables/../scenario1.md", None),  # lexically results/scenario1.md
        ("results/lake/.tmp", "results/lake/episodes/part-0.parquet", "results/lake/.tmp"),  # the temporary's
    ],
)
def test_a_write_is_refused_where_a_link_leads_out_of_the_working_directory(workdir, link, path, temp_dir):
    from softarm.atomic import OutsideWorkingDirectory

    work, outside = workdir
    (work / link).parent.mkdir(parents=True, exist_ok=True)
    (work / link).symlink_to(outside, target_is_directory=True)
    with pytest.raises(OutsideWorkingDirectory) as err:
        atomic_write(path, lambda f: f.write(b"x"), temp_dir=temp_dir)
    assert str(err.value) == (
        f"refusing to write {path}: {link} is a symbolic link out of the working directory {work}"
    )
    assert list(outside.iterdir()) == []  # nothing written, no folder made, no temporary left
    assert not (work / "results/lake/episodes").exists()


def test_links_that_stay_inside_and_paths_named_outside_are_written(workdir):
    work, outside = workdir
    (work / "elsewhere").mkdir()
    (work / "results").mkdir()
    (work / "results/tables").symlink_to(work / "elsewhere", target_is_directory=True)
    write_text("results/tables/a.md", "inside")
    assert (work / "elsewhere/a.md").read_text() == "inside"
    (work / "out").symlink_to(outside, target_is_directory=True)
    write_text(outside / "b.md", "named outside: the caller's choice")
    assert (outside / "b.md").is_file()


def test_symlinks_out_lists_the_links_leading_out_of_the_working_directory(workdir):
    from softarm.atomic import symlinks_out

    work, outside = workdir
    (work / "results/lake").mkdir(parents=True)
    (work / "results/tables").symlink_to(outside, target_is_directory=True)
    (work / "results/lake/inside").symlink_to(work / "results", target_is_directory=True)
    (work / "results/lake/part.parquet").symlink_to(outside / "x.parquet")
    (work / "logs").symlink_to("../outside", target_is_directory=True)
    (work / "loop").symlink_to("loop")
    found = symlinks_out(["results", "logs", "benchmarks", "loop"])
    assert found == [Path("results/lake/part.parquet"), Path("results/tables"), Path("logs")]
