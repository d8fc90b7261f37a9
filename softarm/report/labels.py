"""How the report names and draws each learner, baseline and scenario, stated once."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Policy:
    name: str
    """The lake's ``arch`` (a learner of ``softarm.config.ARCHS`` or a baseline)."""
    paper: str
    """The ``policy`` column of the tables' CSVs: the paper's name for its two learners, else ``name``."""
    row: str
    """Row label of the tables."""
    legend: str
    """Legend label of the figures."""
    short: str
    """In a heading: P(MAPPO better)."""
    description: str
    """In a caption's prose."""
    colour: str


POLICIES = {
    p.name: p
    for p in (
        Policy("ppo", "centralised", "Centralised", "Centralised PPO", "PPO", "centralised PPO", "tab:blue"),
        Policy("mappo", "distributed", "Distributed", "Distributed MAPPO", "MAPPO", "distributed MAPPO", "tab:orange"),
        Policy(
            "ippo",
            "ippo",
            "IPPO",
            "IPPO (no messages, local critics)",
            "IPPO",
            "independent PPO (IPPO: local critics, no messages)",
            "tab:purple",
        ),
        Policy(
            "mappo_nomsg",
            "mappo_nomsg",
            "MAPPO, no msg",
            "MAPPO without messages",
            "MAPPO without messages",
            "MAPPO without messages",
            "tab:brown",
        ),
        Policy(
            "ppo_shaped",
            "ppo_shaped",
            "PPO, shaped r",
            "PPO on the shaped reward",
            "PPO on the shaped reward",
            "centralised PPO on the agents' shaped reward (mean of the r_i)",
            "tab:cyan",
        ),
        Policy(
            "mappo_team",
            "mappo_team",
            "MAPPO, team r",
            "MAPPO on the team reward",
            "MAPPO on the team reward",
            "distributed MAPPO on the team reward r",
            "tab:red",
        ),
        Policy("random", "random", "Random", "Random", "random", "the random policy", "tab:gray"),
        Policy(
            "scripted",
            "scripted",
            "Scripted (reference)",
            "Scripted",
            "scripted",
            "the scripted controller",
            "tab:green",
        ),
    )
}
"""Every arch of the lake. The tables' rows abbreviate the message-free ablation (``MAPPO, no msg``)
and the reward variants (``PPO, shaped r``) to fit a column; legends and prose spell them out. Each
variant's colour is a neighbour of its base's."""
REFERENCE = "scripted"
"""The controller every learner is ranked against: no training, no noise, one exact run per n."""
REFERENCE_LABEL = POLICIES[REFERENCE].row
"""Its label where a figure draws it as a reference line."""


def legend(arch: str) -> str:
    """The legend label of ``arch``, or the name itself for an arch the table does not know."""
    return POLICIES[arch].legend if arch in POLICIES else arch


def colour(arch: str) -> str | None:
    """The colour of ``arch``; None (matplotlib's next) for an arch the table does not know."""
    return POLICIES[arch].colour if arch in POLICIES else None


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    """Column heading of the tables: the paper's."""
    label: str
    """Panel title of the figures."""


SCENARIOS = {
    s.name: s
    for s in (
        Scenario("nominal", "Scenario 1", "S1 nominal"),
        Scenario("disturbance", "Scenario 2", "S2 disturbance"),
        Scenario("actuator_failure", "Scenario 3", "S3 actuator failure"),
    )
}
