"""softarm.report.labels: every arch of the lake has its labels and colour."""

from softarm.config import ARCHS, BASELINES, PAPER_ARCHS
from softarm.report.labels import POLICIES, REFERENCE, SCENARIOS, colour, legend


def test_every_learner_and_baseline_is_labelled_once():
    assert list(POLICIES) == [*ARCHS, *BASELINES] and REFERENCE in BASELINES
    assert len({p.colour for p in POLICIES.values()}) == len(POLICIES)
    assert [POLICIES[a].paper for a in PAPER_ARCHS] == ["centralised", "distributed"]
    assert all(p.paper == p.name for p in POLICIES.values() if p.name not in PAPER_ARCHS)
    assert legend("other") == "other" and colour("other") is None  # an arch the table does not know
    assert [s.title for s in SCENARIOS.values()] == ["Scenario 1", "Scenario 2", "Scenario 3"]
