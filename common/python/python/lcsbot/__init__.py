"""lcsbot: learning classifier systems for multi-objective robot control, from Python.

The four systems of the study, the grid worlds and the simulated robot pen, and the lab's
experiments, backed by the Rust implementation:

- :class:`Zcs` and :class:`Xcs` drive discrete multistep problems:
  ``decide(state, explore) -> action``, ``reward(r, terminal)``, ``end_trial()``.
- :class:`Tcs` and :class:`Xtcs` run the drop-decision cycle over timestamped samples:
  ``start_trial(t)``, ``start_action(sample, t)``, ``offer(sample, t)``, ``event(kind, t)``.
- :mod:`lcsbot.envs` registers Gymnasium environments on import: every grid problem
  (``lcsbot/Woods1-v0`` ... ``lcsbot/Maze5em-v0``) and the pen (``lcsbot/Pen-one-v0``,
  ``lcsbot/Pen-two-v0``).
- :mod:`lcsbot.vector`: native vector environments (K worlds stepped in Rust per call) for
  every grid id and the pen, through ``gym.make_vec(id, num_envs=K,
  vectorization_mode="vector_entry_point")``; :mod:`lcsbot.sb3` adapts them to
  Stable-Baselines3's ``VecEnv``.
- :mod:`lcsbot.mo` registers the multi-objective problems as MO-Gymnasium environments
  (``lcsbot/<name>-mo-v0``: a ``reward_space`` and one reward component per objective).
- :mod:`lcsbot.lab` runs the study's experiments by name.
- :mod:`lcsbot.agents`: the four systems as agents for any Gymnasium task with discrete
  actions (``Xcs(n=800).learn(env, 50_000)``, ``act``, ``evaluate``, ``save``/``load``).
- :mod:`lcsbot.sklearn` (needs scikit-learn; not imported here): ``XCSClassifier``.

Configs are keyword arguments with the names and validation of ``lcsbot lab run --set``;
a bad key or value raises ``ValueError`` naming it::

    import lcsbot
    xcs = lcsbot.Xcs(n_actions=8, input_len=16, seed=1, n=800, nu=5)
    a = xcs.decide("0101000100000000", explore=True)
    xcs.reward(0.0, terminal=False)
"""

from lcsbot._lcsbot import (
    GridVec,
    GridWorld,
    Pen,
    PenVec,
    Tcs,
    Xcs,
    Xtcs,
    Zcs,
    __version__,
    grid_problems,
    pen_presets,
)
from lcsbot import agents, envs, lab, mo, vector

__all__ = [
    "Zcs",
    "Xcs",
    "Tcs",
    "Xtcs",
    "GridWorld",
    "Pen",
    "GridVec",
    "PenVec",
    "grid_problems",
    "pen_presets",
    "agents",
    "envs",
    "lab",
    "vector",
    "mo",
    "__version__",
]
