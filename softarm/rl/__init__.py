"""The paper's two learners: centralised PPO and distributed MAPPO (CTDE).

One training loop (:mod:`softarm.rl.train`), one rollout buffer and GAE
(:mod:`softarm.rl.rollout`), one clipped-surrogate update (:mod:`softarm.rl.ppo`) and one policy
distribution (:mod:`softarm.rl.distribution`); the architectures differ only in their modules
(:mod:`softarm.rl.networks`) and in which reward they receive. Around the loop:
:mod:`~softarm.rl.resume` (the newest checkpoint of the run's configuration),
:mod:`~softarm.rl.signals` (SIGTERM/SIGINT at an update's end), :mod:`~softarm.rl.records`
(commit, MLflow run, summary), :mod:`~softarm.rl.precision`, :mod:`~softarm.rl.hparams`, the run
folder (:mod:`~softarm.rl.rundir`) and the checkpoints with the evaluator's loader
(:mod:`~softarm.rl.checkpoint`).

Layering: this package imports the layers below it (``softarm.config``, ``softarm.configfile``,
``softarm.budgets``, ``softarm.envs``, ``softarm.lake.schema``, ``softarm.tracking``), and none of
them imports it; the evaluation, the workflow's config check (``softarm.configcheck``) and the
commands import it. Inside, :mod:`~softarm.rl.train` is the top: the modules around the loop name
its ``Learner`` and ``RunSpec`` in type hints only.
"""
