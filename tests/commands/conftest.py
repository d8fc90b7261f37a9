"""The report commands run on the report tests' synthetic lake."""

from tests.report.conftest import synthetic_lake  # noqa: F401 (a fixture, found by name)
