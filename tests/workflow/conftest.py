import time

import pytest

from tests.workflow.workflow_helpers import SHARED_RUN, copy_workflow, snakemake


@pytest.fixture
def workdir(tmp_path):
    return copy_workflow(tmp_path)


@pytest.fixture(scope="session")
def workflow_run(tmp_path_factory):
    """The workflow directory of one real run of SHARED_RUN, made once per test session: the
    smoke, publish, regeneration and Slurm-comparison tests read it (a test that changes a file
    in it puts it back)."""
    workdir = copy_workflow(tmp_path_factory.mktemp("workflow_run"))
    start = time.monotonic()
    result = snakemake(workdir, "--cores", "2", overrides=SHARED_RUN, timeout=2100)
    elapsed = time.monotonic() - start
    assert result.returncode == 0, result.stderr[-5000:]
    print(f"shared workflow run wall time: {elapsed:.0f} s")
    return workdir
