"""The paper's two learners: centralised PPO and distributed MAPPO (CTDE).

One training loop (:mod:`softarm.rl.train`), one rollout buffer and GAE
(:mod:`softarm.rl.rollout`), one clipped-surrogate update (:mod:`softarm.rl.ppo`); the two
architectures differ only in their modules (:mod:`softarm.rl.networks`) and in which reward
they receive. Checkpoints and the evaluator's loader live in :mod:`softarm.rl.checkpoint`.
"""
