"""The MLflow UI a newcomer opens: ``softarm workflow ui`` lands on the training runs in a new browser.

MLflow 3.18 opens an experiment on its GenAI overview ("Send your first trace") in a browser
that never chose Model training (:mod:`softarm.tracking.ui`); this renders the page the command
prints in a headless Chromium with a fresh profile, on a store the project's Tracker wrote.
SIGTERM to the command ends its server too, within a bounded time, leaving no process behind.
"""

import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from softarm.tracking import Tracker, training_run, ui

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium on PATH (Debian: apt-get install chromium) to render the MLflow UI in"
)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def printed_url(proc: subprocess.Popen, seconds: float) -> str:
    """The page ``softarm workflow ui`` prints once its server answers: the first line of its
    stdout, read in a thread (``select`` on a buffered text pipe misses a line read ahead)."""
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: lines.put(proc.stdout.readline()), daemon=True).start()
    try:
        line = lines.get(timeout=seconds)
    except queue.Empty:
        raise AssertionError(f"softarm workflow ui printed no page within {seconds:.0f} s") from None
    assert line, f"softarm workflow ui ended ({proc.wait()}) before printing a page"
    assert line.startswith("softarm workflow ui: the training runs are at http://"), line
    return next(word for word in line.split() if word.startswith("http://"))


def store_with_two_runs(tmp_path: Path) -> tuple[str, list[str]]:
    """An MLflow store the project's Tracker wrote: two smoke trainings; its URI and run names."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = Tracker(uri)
    names = []
    for seed in (0, 1):
        name, tags = training_run("ppo", 2, seed, "smoke", "0123456789abcdef", None)
        assert tracker.start(name, params={"train": {"clip": 0.2}}, tags=tags) is not None
        tracker.log_metrics({"mean_return": float(seed)}, step=1)
        tracker.finish()
        names.append(name)
    return uri, names


def start_ui(tmp_path: Path, uri: str, port: int) -> subprocess.Popen:
    command = [str(Path(sys.executable).parent / "softarm"), "workflow", "ui", "--uri", uri, "--port", str(port)]
    return subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, text=True, start_new_session=True)


def answers(port: int) -> bool:
    with socket.socket() as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


def stop(proc: subprocess.Popen) -> int:
    """SIGTERM to ``softarm workflow ui`` alone, as a service manager sends it; its exit status.
    Its server is in a group of its own: ``softarm`` must end it."""
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("softarm workflow ui was still running 60 s after SIGTERM") from None


def test_sigterm_stops_the_server_with_the_command(tmp_path):
    uri, _ = store_with_two_runs(tmp_path)
    port = free_port()
    proc = start_ui(tmp_path, uri, port)
    try:
        printed_url(proc, 120)
        assert answers(port)
    finally:
        status = stop(proc)
    assert status == 128 + signal.SIGTERM
    deadline = time.monotonic() + 5
    while answers(port) and time.monotonic() < deadline:  # the kernel closes a killed listener at once
        time.sleep(0.1)
    assert not answers(port), "a server process outlived softarm workflow ui"


@needs_chromium
def test_softarm_workflow_ui_opens_the_training_runs_in_a_new_browser(tmp_path):
    uri, names = store_with_two_runs(tmp_path)
    proc = start_ui(tmp_path, uri, free_port())
    try:
        url = printed_url(proc, 120)
        assert "/#/experiments/" in url and "/runs?" in url, url
        page = subprocess.run(
            [
                CHROMIUM,
                "--headless=new",
                "--no-sandbox",  # as root (CI)
                "--disable-gpu",
                f"--user-data-dir={tmp_path / 'profile'}",  # a new browser: nothing in its local storage
                "--dump-dom",
                "--virtual-time-budget=15000",
                url,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        ).stdout
    finally:
        stop(proc)
    assert "first trace" not in page  # the GenAI overview
    assert "Run Name" in page  # the runs table's first column
    for name in names:
        assert name in page


def test_a_server_that_ignores_sigterm_is_killed_whole(monkeypatch):
    """The stop path bounds the wait: a server and its child that both ignore SIGTERM are gone
    a few seconds after :data:`softarm.tracking.ui.STOP_SECONDS`."""
    monkeypatch.setattr(ui, "STOP_SECONDS", 1.0)
    stubborn = "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(600)"
    parent = f"import subprocess, sys; subprocess.Popen([sys.executable, '-c', {stubborn!r}]); exec({stubborn!r})"
    server = subprocess.Popen([sys.executable, "-c", parent], start_new_session=True)
    time.sleep(1.0)  # both have set their handlers
    started = time.monotonic()
    ui._stop(server)
    assert time.monotonic() - started < 30
    assert server.returncode == -signal.SIGKILL
    assert not group_alive(server.pid, 10), "the server's child outlived it"


def group_alive(pgid: int, seconds: float) -> bool:
    """Whether a process of group ``pgid`` other than a zombie still runs after ``seconds``."""
    deadline = time.monotonic() + seconds
    while True:
        alive = [fields for fields in map(process_state, Path("/proc").glob("[0-9]*/stat")) if fields]
        alive = [fields for fields in alive if int(fields[2]) == pgid and fields[0] != "Z"]
        if not alive or time.monotonic() > deadline:
            return bool(alive)
        time.sleep(0.1)


def process_state(stat: Path) -> list[str]:
    """A /proc/<pid>/stat's fields after the command name (state, ppid, pgrp, ...); [] once it is gone."""
    try:
        return stat.read_text().rsplit(")", 1)[1].split()
    except OSError:
        return []
