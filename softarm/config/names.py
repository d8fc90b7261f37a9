"""The names the config and the study choose among, and the limits of their values.

Each is stated here once; the parameter sets, the commands, the lake's schema, the workflow and
the reports import them (from :mod:`softarm.config`).
"""

N_ELEMENTS = 12
"""Elements of the paper's Cosserat rod (13 nodes): the default of ``physics.n_elements``."""

MAX_SECTIONS = N_ELEMENTS
"""Most sections (forcing points, agents) of an arm: one per element of the paper's rod."""
MAX_ELEMENTS = 1000
"""Most elements a rod may have (``physics.n_elements``)."""
TARGET_MODES = ("fixed", "sampled", "moving")
"""Where an episode's target comes from (``task.target_mode``): the paper's fixed point, a point
drawn per episode from the workspace family, or a point moving along a path in it."""
STARTS = ("rest", "perturbed")
"""How an episode starts (``task.start``): straight at rest (the paper's) or a random bent shape."""
SUCCESS_RULES = ("reach", "hold", "none")
"""What ends an episode as a success (``task.success``): the first step within the radius (the
paper's), ``task.hold_steps`` consecutive steps within it, or nothing (tracking)."""
SCENARIOS = ("nominal", "disturbance", "actuator_failure")
"""Scenario 1, 2 and 3 of the paper."""
ARCH_VARIANTS = {
    "ppo_shaped": ("ppo", {"reward": "shaped"}),
    "mappo_team": ("mappo", {"reward": "team"}),
}
"""The learners that are another's modules trained with other ``train`` settings, as (base arch,
settings): PPO on the agents' shaped reward (mean_i r_i) and MAPPO on the team reward r, the two
cells that, with ppo and mappo, cross architecture with reward (``train.reward``,
docs/interpretation.md). A grid holds them beside their bases in one workflow directory."""
ARCHS = ("ppo", "mappo", "ippo", "mappo_nomsg", *ARCH_VARIANTS)
"""The learners (softarm.rl.networks): centralised PPO and distributed MAPPO, the paper's two,
two ablations of MAPPO: IPPO (no messages, per-agent critics on o_i) and MAPPO without
messages (c_i = 0, the centralised critic kept), and the reward variants of ``ARCH_VARIANTS``."""
ARCH_PAIRS = (
    ("mappo", "ppo"),
    ("mappo_nomsg", "ppo"),
    ("mappo", "mappo_nomsg"),
    ("mappo_nomsg", "ippo"),
    ("mappo", "ippo"),
    ("mappo", "mappo_team"),
    ("ppo_shaped", "ppo"),
    ("mappo", "ppo_shaped"),
    ("mappo_team", "ppo"),
)
"""The (X, Y) whose P(X beats Y) the reports give when both are in the grid: the paper's comparison;
the decentralised actors on per-agent rewards (without messages); the message channel; the
centralised critic (docs/interpretation.md); messages and critic at once; then the reward with the
architecture held (MAPPO, then PPO, on the shaped reward against the team reward) and the
architecture with the reward held (shaped, then team)."""


def base_arch(arch: str) -> str:
    """The arch whose modules ``arch`` trains: its base where it is one of ``ARCH_VARIANTS``."""
    return ARCH_VARIANTS[arch][0] if arch in ARCH_VARIANTS else arch


PAPER_ARCHS = ("ppo", "mappo")
"""The paper's two learners: the default grid, and the learners the benchmarks project the paper's workflow for."""
BASELINES = ("random", "scripted")
"""The baseline policies (softarm.evaluation.policies)."""
OBSERVATIONS = ("full", "local")
"""What agent i of a per-agent learner observes (:class:`ObservationParams`, docs/interpretation.md)."""
SEED_MAX = 2**32 - 1
"""Largest seed of a training or an evaluation (what ``numpy.random.seed`` takes)."""
MAX_STEPS = 1_000_000
"""Largest episode horizon, and the last control step a disturbance or failure may start at."""
MAX_SUBSTEPS = 100_000
"""Largest number of integration steps per control step (``task.control_dt / physics.dt``)."""

PROVENANCE_KEYS = (
    "precision",
    "cpu_model",
    "cpu_capability",
    "torch_version",
    "code_hash",
    "config_hash",
    "commit",
    "budget",
    "observation",
    "messages",
    "reward",
)
"""What a training records of what could confound a comparison with another
(:mod:`softarm.rl.provenance`): the columns of the lake's ``provenance`` table, in the order the
reports list differences."""
