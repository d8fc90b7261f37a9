"""The metrics of an episode, stated once: what the lake's summary, the tables, the figures and
the comparisons call each, where it comes from, its unit, and which way is better.

A metric's value in the lake is in the lake's unit (a rate, metres, steps, newtons); ``scale``
takes it to ``unit``, the unit every difference and run score is printed in (percentage points,
mm, steps). Tables I and II print a rate in percent and everything else in the lake's unit.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    name: str
    """The report's name: the summary's column stem and the ``metric`` value of the tables' CSVs."""
    column: str
    """The episodes column it is computed from (:data:`softarm.lake.schema.EPISODES`)."""
    label: str
    """Row label of Tables I and II (the paper's words)."""
    higher_is_better: bool
    unit: str
    """Unit of a difference or a run score: pp, mm, steps, N."""
    scale: float
    """Factor from the lake's unit to ``unit``."""
    unit_decimals: int
    """Digits of a run score or a difference in ``unit``."""
    decimals: int
    """Digits of Tables I and II (the paper's, where it prints the metric)."""
    tie: float = 0.0
    """Run scores at most this far apart (in the lake's unit, up to rounding:
    :func:`softarm.stats.within_tie`) count as ties: a success rate within 1 pp."""
    short: str = ""
    """Its name in our tables' headings and axes, lower case (e.g. ``final distance``)."""

    @property
    def heading(self) -> str:
        """A column heading of a run score or mean: ``short`` with the unit it is printed in
        (a rate in %, its differences in pp)."""
        return f"{self.short} ({'%' if self.unit == 'pp' else self.unit})"

    @property
    def sign(self) -> float:
        """+1 or -1: the factor that makes higher better (rliable assumes it)."""
        return 1.0 if self.higher_is_better else -1.0


SUCCESS_RATE = Metric("success_rate", "success", "Success Rate (%)", True, "pp", 100.0, 1, 2, tie=0.01, short="success")
FINAL_DISTANCE = Metric(
    "final_distance", "final_distance", "Mean Final Distance", False, "mm", 1000.0, 1, 4, short="final distance"
)
EPISODE_LENGTH = Metric(
    "episode_length", "episode_length", "Mean Episode Length", False, "steps", 1.0, 0, 1, short="length"
)
ACTION_MAGNITUDE = Metric(
    "action_magnitude", "mean_action_magnitude", "Mean Action Mag", False, "N", 1.0, 2, 2, short="action magnitude"
)
SATURATION = Metric("saturation", "saturation", "Force Saturation (%)", False, "pp", 100.0, 1, 1, short="saturation")
"""Ours (the paper reports none): the share of applied force components at the box's edge."""
SETTLING_TIME = Metric(
    "settling_time", "settling_time", "Settling Time", False, "steps", 1.0, 0, 1, short="settling time"
)
"""Steps from the impulse until the tip settles (Scenario 2; null for an episode that never does)."""
SETTLE_STEP = Metric("settle_step", "settle_step", "Settle Step", False, "steps", 1.0, 0, 1, short="settle step")
"""Ours (task family, ``hold`` success): the control step at which the tip entered the success ball
for the stay that succeeded; null for an episode that did not succeed."""
MEAN_DISTANCE = Metric(
    "mean_distance", "mean_distance", "Mean Distance", False, "mm", 1000.0, 1, 4, short="mean distance"
)
"""Ours: the tip-target distance averaged over the episode's steps."""
WITHIN_FRACTION = Metric(
    "within_fraction", "within_fraction", "Time Within Radius (%)", True, "pp", 100.0, 1, 1, short="within radius"
)
"""Ours: the share of the episode's steps that ended with the tip within the success radius."""

METRICS = {
    m.name: m
    for m in (
        ACTION_MAGNITUDE,
        FINAL_DISTANCE,
        EPISODE_LENGTH,
        SUCCESS_RATE,
        SATURATION,
        SETTLING_TIME,
        SETTLE_STEP,
        MEAN_DISTANCE,
        WITHIN_FRACTION,
    )
}
PAPER_METRICS = (ACTION_MAGNITUDE, FINAL_DISTANCE, EPISODE_LENGTH, SUCCESS_RATE)
"""The rows of the paper's Tables I and II, in order."""
RUN_SCORES = (SUCCESS_RATE, FINAL_DISTANCE, EPISODE_LENGTH)
"""What a run (a training in one scenario) or a checkpoint is scored by: the mean over its episodes."""
WORKSPACE_SCORES = (SUCCESS_RATE, SETTLE_STEP, MEAN_DISTANCE, WITHIN_FRACTION, FINAL_DISTANCE)
"""What a run on the task family is scored by (:mod:`softarm.report.workspace`): the mean over its
episodes, the settle step's over those that succeeded."""
