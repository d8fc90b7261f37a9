"""softarm: learning-based control of a PyElastica Cosserat-rod soft arm.

Importing the package registers the Gymnasium environment ``SoftArm-v0``.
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
