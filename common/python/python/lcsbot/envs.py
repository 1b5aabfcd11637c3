"""Gymnasium environments over the grid worlds and the simulated pen, registered on import.

Grid problems (``lcsbot/Woods1-v0``, ``lcsbot/Maze5-v0``, ``lcsbot/KeyDoor-v0``,
``lcsbot/CarryFlag-v0``, ``lcsbot/Woods1e-type1-v0`` ... ``lcsbot/Woods1em-type2-v0``,
``lcsbot/Maze5em-v0``): ``MultiBinary`` observations, the perception bits exactly as the
classifier systems see them (8 neighbours, 2 or 3 bits each, then the internal-state bits);
``Discrete(8)`` actions, clockwise from North; the problem's rewards; a trial that enters a
goal *terminates*, one cut off at the problem's step limit is *truncated*.

The pen (``lcsbot/Pen-one-v0``, ``lcsbot/Pen-two-v0``): a ``Box`` of the learner's input —
the three scaled LDRs in [0.2, 0.8], plus the energy level mapped to [0.2, 0.8] in the
two-objective task — one step per sensor period (50 ms) while the learner is in control;
``Discrete(3)`` actions (0 left, 1 forward, 2 right); reward 0 except on reaching a goal,
where it is the study's time-discounted reward ``r exp(-sigma t')``. An episode is one
trial: calibration, orientation and the return home run inside ``reset``. Reaching a goal
(right or wrong) terminates; the 30 s trial timeout truncates.

Seeding follows Gymnasium: ``reset(seed=s)`` starts the world's random streams from ``s``
(the pen: a new pen); ``reset()`` goes on with the current streams.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lcsbot import _lcsbot

_SEED_BOUND = 2**63 - 1


def _core_seed(env: Any, seed: Optional[int]) -> Optional[int]:
    """The seed for the Rust core's reset, Gymnasium's way: an explicit `seed` reseeds; the
    first reset without one draws from `env.np_random` (seeded by `super().reset`); later
    resets without one go on with the core's own stream (`None`)."""
    if seed is not None:
        core_seed: Optional[int] = int(seed) & _SEED_BOUND
    elif not env._seeded:
        core_seed = int(env.np_random.integers(0, _SEED_BOUND))
    else:
        core_seed = None
    env._seeded = True
    return core_seed


def _grid_id(problem: str) -> str:
    special = {
        "woods1": "Woods1",
        "maze5": "Maze5",
        "key-door": "KeyDoor",
        "carry-flag": "CarryFlag",
        "maze5em-type1": "Maze5em",
    }
    if problem in special:
        return special[problem]
    return problem[0].upper() + problem[1:]


GRID_IDS: Dict[str, str] = {
    f"lcsbot/{_grid_id(p)}-v0": p for p in _lcsbot.grid_problems()
}
PEN_IDS: Dict[str, str] = {"lcsbot/Pen-one-v0": "xtcs-one", "lcsbot/Pen-two-v0": "xtcs-two"}


class GridEnv(gym.Env):
    """One grid problem of the study as a Gymnasium environment."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, problem: str = "woods1", step_limit: Optional[int] = None):
        self._core = _lcsbot.GridWorld(problem, step_limit)
        self.problem = problem
        self.observation_space = spaces.MultiBinary(self._core.perception_len)
        self.action_space = spaces.Discrete(8)
        self._seeded = False

    def optimum(self) -> Dict[str, float]:
        """The computed optimum: mean steps to a goal and mean reward over the trial mix."""
        return self._core.optimum()

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._core.reset(_core_seed(self, seed))
        return np.frombuffer(obs, dtype=np.int8).copy(), {}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        obs, reward, terminated, truncated, info = self._core.step(int(action))
        return np.frombuffer(obs, dtype=np.int8).copy(), float(reward), terminated, truncated, info


class PenEnv(gym.Env):
    """The simulated robot pen of the study as a Gymnasium environment."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, preset: str = "xtcs-two", teleport_home: bool = False):
        self._preset = preset
        self._teleport = bool(teleport_home)
        self._core = _lcsbot.Pen(preset, 0, self._teleport)
        n = self._core.observation_len
        self.observation_space = spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float64)
        self.action_space = spaces.Discrete(3)
        self.sigma = self._core.sigma
        self.period_s = self._core.period_s
        self._seeded = False

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        obs, info = self._core.reset(_core_seed(self, seed))
        return np.asarray(obs, dtype=np.float64), info

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        obs, reward, terminated, truncated, info = self._core.step(int(action))
        return np.asarray(obs, dtype=np.float64), float(reward), terminated, truncated, info


def register_ids(ids: Dict[str, str], kwarg: str, entry_point: str, vector_entry_point: str, **spec: Any) -> None:
    """Registers each `id -> value` of `ids` with Gymnasium as `entry_point(kwarg=value)`,
    its native vector env `vector_entry_point`, further `gym.register` arguments `spec`;
    ids already registered are left alone."""
    for env_id, value in ids.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=vector_entry_point,
                kwargs={kwarg: value},
                **spec,
            )


def register() -> None:
    """Registers every environment with Gymnasium (done on import; repeated calls are no-ops).

    Each id has a native vector env too (:mod:`lcsbot.vector`): ``gym.make_vec(id,
    num_envs=K, vectorization_mode="vector_entry_point")``; the multi-objective ids
    (``lcsbot/<name>-mo-v0``) come from :mod:`lcsbot.mo`."""
    register_ids(GRID_IDS, "problem", "lcsbot.envs:GridEnv", "lcsbot.vector:GridVectorEnv")
    register_ids(PEN_IDS, "preset", "lcsbot.envs:PenEnv", "lcsbot.vector:PenVectorEnv")

register()

__all__ = ["GridEnv", "PenEnv", "GRID_IDS", "PEN_IDS", "register"]
