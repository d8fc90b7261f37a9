"""The MLflow UI on the training runs (``softarm workflow ui``).

MLflow 3.18's UI has a GenAI / Model training switch in its sidebar, kept in the browser's local
storage (``mlflow.workflowType``) and GenAI by default; where the switch exists it, not the
experiment's ``mlflow.experimentKind`` tag, decides what an experiment opens on. So in a new
browser ``mlflow ui`` lands on the GenAI home, and ``#/experiments/<id>`` on the GenAI overview
("Send your first trace"). The URL's ``workflowType`` parameter overrides local storage, and
the sidebar's links keep it: :func:`runs_url` opens the runs table with the switch on Model training.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
import webbrowser

from softarm.tracking.client import Tracker
from softarm.tracking.opening import is_built, sqlite_path

RUNS_VIEW = "workflowType=machine_learning"
"""The query parameter that sets the UI's switch to Model training."""
STOP_SECONDS = 10.0
"""How long the server's processes get to end after SIGTERM before they are killed."""


def runs_url(server: str, experiment_id: str) -> str:
    """The page of the experiment's runs table on the MLflow server at ``server`` (a hash route)."""
    return f"{server.rstrip('/')}/#/experiments/{experiment_id}/runs?{RUNS_VIEW}"


def _healthy(server: str) -> bool:
    try:
        with urllib.request.urlopen(f"{server}/health", timeout=2) as answer:
            return answer.status == 200
    except (urllib.error.URLError, OSError):
        return False


def serve(uri: str, host: str, port: int, open_browser: bool) -> int:
    """Start ``mlflow ui`` on the store ``uri`` and print (or open) the page of the softarm runs,
    until the server ends (Ctrl-C); an HTTP store is a server already: only its page is printed."""
    path = sqlite_path(uri)
    if path is not None and not is_built(path):
        raise FileNotFoundError(f"no MLflow store {path}: the workflow creates it (rule mlflow_init), or give --uri")
    experiment_id = Tracker(uri, fallback="no page to open").open_experiment()
    if experiment_id is None:
        return 1
    if uri.split(":", 1)[0].lower() in ("http", "https"):
        print(runs_url(uri, experiment_id), flush=True)
        return 0
    server = f"http://{host}:{port}"
    # One worker and no GenAI job runners: a browser on the runs table needs no more (MLflow's
    # defaults start 4 workers and 8 job processes, minutes of start-up on a loaded machine).
    command = [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri, "--host", host, "--port", str(port)]
    env = {"MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false", **os.environ}
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))  # the server ends with it
    # Its own process group, so that _stop reaches uvicorn below mlflow's CLI too; its output
    # (access log, notices) goes to stderr, so that stdout carries the page line alone.
    proc = subprocess.Popen([*command, "--workers", "1"], env=env, stdout=sys.stderr, start_new_session=True)
    try:
        while not _healthy(server):
            if proc.poll() is not None:
                return proc.returncode
            time.sleep(0.2)
        url = runs_url(server, experiment_id)
        print(f"softarm workflow ui: the training runs are at {url} (Ctrl-C stops the server)", flush=True)
        if open_browser:
            webbrowser.open(url)
        return proc.wait()
    except KeyboardInterrupt:
        return 130
    finally:
        _stop(proc)


def _stop(server: subprocess.Popen) -> None:
    """End the server's process group: SIGTERM, then SIGKILL to whatever is left after
    :data:`STOP_SECONDS` (a uvicorn process can outlive mlflow's CLI, or hang in its exit)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(server.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        server.wait(STOP_SECONDS)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(server.pid, signal.SIGKILL)
    server.wait()
