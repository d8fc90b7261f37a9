"""softarm: learning-based control of a PyElastica Cosserat-rod soft arm.

Importing the package registers the Gymnasium environment ``SoftArm-v0``.

Its layers, bottom to top (a module imports only layers below its own; tests/test_layering.py):
names, parameters and pure helpers (``atomic``, ``config``, ``streams``, ``metrics``, ``stats``,
``paper_data``); the simulator, the lake, the MLflow store and the config files (``sim``,
``lake``, ``tracking``, ``configfile``, ``budgets``); the environments (``envs``); the learners
(``rl``); the evaluation, the workflow directory's layout and the whole-config check
(``evaluation``, ``layout``, ``configcheck``); the analyses and tools (``report``, ``publish``,
``bench``, ``physics_study``); the command line (``commands``, ``cli``).
"""

import gymnasium

__version__ = "0.1.0"

if "SoftArm-v0" not in gymnasium.registry:
    gymnasium.register(
        id="SoftArm-v0",
        entry_point="softarm.envs.gym_env:SoftArmEnv",
        vector_entry_point="softarm.envs.gym_env:SoftArmVectorEnv",
        max_episode_steps=None,
        disable_env_checker=False,
    )
