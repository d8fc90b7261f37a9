"""Atomic writes: the umask's mode, and which temporaries are provably stale."""

import os
import subprocess
import sys
import time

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
