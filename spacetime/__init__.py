"""Motion learning with Spacetime Bounds (thesis §3.2, §4.4.1, §5.7.3).

- :mod:`spacetime.ppo`       PPO, readable top to bottom (config -> storage -> GAE -> losses -> learner -> batches)
- :mod:`spacetime.training`  a training run in named stages (plan, collect, fit, evaluate, record, save)
- :mod:`spacetime.networks`  Keras actor/critic MLPs, the numpy inference copy, observation normaliser
- :mod:`spacetime.workers`   rollout workers in subprocesses (a vectorised env)
- :mod:`spacetime.checkpoints`  atomic checkpoint save/resume (.keras + .npz + JSON, no pickle)
- :mod:`spacetime.env`       the humanoid3d Spacetime Bounds gymnasium environment
- :mod:`spacetime.bounds`    bounds and contact files
- :mod:`spacetime.runner`    loading a trained policy from a run file and playing it
- :mod:`spacetime.character` a trained policy as a stepping character (the app, per-frame emotion edits)
- :mod:`spacetime.policy_format` the run files' ``spacetime_ppo`` format, registered with :mod:`eemc.sim.policy_run`

Nothing here imports TensorFlow at module top level: TF is imported inside the
functions that build or train networks, so simulation workers and unrelated
commands start fast.
"""
