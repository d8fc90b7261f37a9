import pytest

from tests.workflow.workflow_helpers import copy_workflow


@pytest.fixture
def workdir(tmp_path):
    return copy_workflow(tmp_path)
