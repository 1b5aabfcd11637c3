"""The multi-objective problems as MO-Gymnasium environments, registered on import.

MO-Gymnasium's convention: a Gymnasium environment with a ``reward_space`` (a ``Box``) whose
``step`` returns the reward as a vector, one component per objective; its ``LinearReward``
wrapper turns it back into a scalar by a dot product with a weight vector. These classes
need nothing from ``mo_gymnasium`` itself (they are plain Gymnasium environments), so the
package does not depend on it.

The objectives are the study's goals (thesis 2.6-2.11, 3.4.2, 5.4.2; spec gridworlds.md and
arena.md), in this order:

- ``lcsbot/KeyDoor-mo-v0``, ``lcsbot/CarryFlag-mo-v0`` (sequential: the key, then the goal):
  ``[food, key]``. ``food`` is what entering F pays (1000; carry-flag: 1000 with the key, 1
  without); ``key`` is 1 on the step the animat enters K and the key bit turns on. The study
  pays nothing for the key itself — its reward is the ``food`` component alone — so
  ``LinearReward(env, weight=np.array([1.0, 0.0]))`` gives the scalar reward of
  ``lcsbot/KeyDoor-v0``; the ``key`` component makes the first objective visible.
- ``lcsbot/Woods1e-type1-mo-v0`` ... ``-type3``: ``[food, energy]``, what entering F or E pays.
- ``lcsbot/Woods1em-type1-mo-v0``, ``-type2``, ``lcsbot/Maze5em-mo-v0``:
  ``[food, energy, maintenance]``, what entering F, E or M pays.
- ``lcsbot/Pen-two-mo-v0``: ``[black, white]``, the time-discounted reward of reaching the
  black or the white goal tile (10000 e^{-sigma t'} at the right one, 10 e^{-sigma t'} at the
  wrong one).

A trial ends at one goal, so at most one goal component is non-zero on a step, and for every
problem but the two key ones ``LinearReward`` with weights of ones gives back exactly the
scalar reward of the single-objective id (``SCALAR_WEIGHTS`` holds the weights per id).
Observations, actions, terminations, truncations and infos are those of the single-objective
id, step for step.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np
from gymnasium import spaces

from lcsbot.envs import GRID_IDS, GridEnv, PenEnv, register_ids
from lcsbot.vector import AutoresetMode, GridVectorEnv, PenVectorEnv

# The objectives of each multi-objective grid problem, by problem name.
GRID_OBJECTIVES: Dict[str, Tuple[str, ...]] = {
    "key-door": ("food", "key"),
    "carry-flag": ("food", "key"),
    "woods1e-type1": ("food", "energy"),
    "woods1e-type2": ("food", "energy"),
    "woods1e-type3": ("food", "energy"),
    "woods1em-type1": ("food", "energy", "maintenance"),
    "woods1em-type2": ("food", "energy", "maintenance"),
    "maze5em-type1": ("food", "energy", "maintenance"),
}
PEN_OBJECTIVES: Tuple[str, ...] = ("black", "white")


def _mo_id(single_id: str) -> str:
    return single_id[: -len("-v0")] + "-mo-v0"


MO_GRID_IDS: Dict[str, str] = {_mo_id(i): p for i, p in GRID_IDS.items() if p in GRID_OBJECTIVES}
MO_PEN_IDS: Dict[str, str] = {"lcsbot/Pen-two-mo-v0": "xtcs-two"}


def _scalar_weights(objectives: Tuple[str, ...]) -> np.ndarray:
    """The weights that give the study's scalar reward: 1 per goal, 0 for the key."""
    return np.array([0.0 if o == "key" else 1.0 for o in objectives])


# The LinearReward weights that give back each id's single-objective reward.
SCALAR_WEIGHTS: Dict[str, np.ndarray] = {
    **{i: _scalar_weights(GRID_OBJECTIVES[p]) for i, p in MO_GRID_IDS.items()},
    **{i: _scalar_weights(PEN_OBJECTIVES) for i in MO_PEN_IDS},
}


def _reward_space(objectives: Tuple[str, ...]) -> spaces.Box:
    # Goal components are a goal's payoff (>= 0, unbounded above as far as the space says:
    # the pen's and woods1e-type3's payoffs are continuous); the key component is 0 or 1.
    high = np.array([1.0 if o == "key" else np.inf for o in objectives])
    return spaces.Box(low=np.zeros(len(objectives)), high=high, dtype=np.float64)


class GridMOEnv(GridEnv):
    """A multi-objective grid problem with a vector reward (see the module docs)."""

    def __init__(self, problem: str = "woods1e-type1", step_limit: Optional[int] = None):
        if problem not in GRID_OBJECTIVES:
            raise ValueError(f"problem = {problem!r}: expected a multi-objective one, {', '.join(GRID_OBJECTIVES)}")
        super().__init__(problem, step_limit)
        self.objectives = GRID_OBJECTIVES[problem]
        self.reward_space = _reward_space(self.objectives)
        self.reward_dim = len(self.objectives)
        self._index = {o: i for i, o in enumerate(self.objectives)}
        self._key = "key" in self._index
        self._had_key = False

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        # In the key problems the key bit is the last perception bit (no energy or need bits).
        self._had_key = bool(self._key and obs[-1])
        return obs, info

    def step(self, action: Any) -> Tuple[np.ndarray, np.ndarray, bool, bool, Dict[str, Any]]:  # type: ignore[override]
        obs, reward, terminated, truncated, info = super().step(action)
        vec = np.zeros(self.reward_dim)
        if info["goal"] is not None:
            vec[self._index[info["goal"]]] = reward
        if self._key and obs[-1] and not self._had_key:
            vec[self._index["key"]] = 1.0
            self._had_key = True
        return obs, vec, terminated, truncated, info


class PenMOEnv(PenEnv):
    """The two-objective pen with a vector reward ``[black, white]`` (see the module docs)."""

    def __init__(self, preset: str = "xtcs-two", teleport_home: bool = False):
        super().__init__(preset, teleport_home)
        if self.observation_space.shape != (4,):
            raise ValueError(f"preset = {preset!r}: the multi-objective pen needs a two-objective preset")
        self.objectives = PEN_OBJECTIVES
        self.reward_space = _reward_space(self.objectives)
        self.reward_dim = len(self.objectives)

    def step(self, action: Any) -> Tuple[np.ndarray, np.ndarray, bool, bool, Dict[str, Any]]:  # type: ignore[override]
        obs, reward, terminated, truncated, info = super().step(action)
        vec = np.zeros(self.reward_dim)
        if info["goal"] in self.objectives:
            vec[self.objectives.index(info["goal"])] = reward
        return obs, vec, terminated, truncated, info


def _goal_rewards(rewards: np.ndarray, goals: Any, objectives: Tuple[str, ...]) -> np.ndarray:
    """The (K, objectives) reward of a vector step: world i's reward in the column of the
    goal it entered (`goals`: the info's object array of goal names, or None)."""
    out = np.zeros((len(rewards), len(objectives)))
    if goals is None:
        return out
    for j, name in enumerate(objectives):
        hit = goals == name
        out[hit, j] = rewards[hit]
    return out


class GridMOVectorEnv(GridVectorEnv):
    """K worlds of a multi-objective grid problem with (K, objectives) rewards: world i is
    :class:`GridMOEnv` as :class:`GridVectorEnv`'s world i is the single env (same seeds,
    same autoreset rules)."""

    def __init__(
        self,
        num_envs: int = 1,
        problem: str = "woods1e-type1",
        step_limit: Optional[int] = None,
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
        copy: bool = True,
    ):
        if problem not in GRID_OBJECTIVES:
            raise ValueError(f"problem = {problem!r}: expected a multi-objective one, {', '.join(GRID_OBJECTIVES)}")
        super().__init__(num_envs, problem, step_limit, autoreset_mode, copy)
        self.objectives = GRID_OBJECTIVES[problem]
        self.reward_space = _reward_space(self.objectives)
        self.reward_dim = len(self.objectives)
        self._key = self.objectives.index("key") if "key" in self.objectives else None
        self._had_key = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: Any = None, options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        mask = (options or {}).get("reset_mask")
        obs, info = super().reset(seed=seed, options=options)
        fresh = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        self._had_key[fresh] = self._obs[fresh, -1] == 1
        return obs, info

    def step(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        obs, rewards, terminated, truncated, info = super().step(actions)
        vec = _goal_rewards(rewards, info.get("final_info", {}).get("goal"), self.objectives)
        vec += _goal_rewards(rewards, info.get("goal"), self.objectives)
        if self._key is not None:
            # The key bit after the step: the final observation for a world reset in this
            # call (same-step), else the observation; a world reset without a step has none.
            stepped = info.get("_steps", np.zeros(self.num_envs, dtype=bool)).copy()
            last = self._obs[:, -1] == 1
            ended = info.get("_final_obs", np.zeros(self.num_envs, dtype=bool))
            for i in np.flatnonzero(ended):
                last[i], stepped[i] = info["final_obs"][i][-1] == 1, True
            vec[stepped & last & ~self._had_key, self._key] = 1.0
            self._had_key = self._obs[:, -1] == 1  # after this call: the running trials' key
        return obs, vec, terminated, truncated, info


class PenMOVectorEnv(PenVectorEnv):
    """K two-objective pens with (K, 2) rewards ``[black, white]``: pen i is
    :class:`PenMOEnv` as :class:`PenVectorEnv`'s pen i is the single env."""

    def __init__(
        self,
        num_envs: int = 1,
        preset: str = "xtcs-two",
        teleport_home: bool = False,
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
        copy: bool = True,
    ):
        super().__init__(num_envs, preset, teleport_home, autoreset_mode, copy)
        if self.single_observation_space.shape != (4,):
            raise ValueError(f"preset = {preset!r}: the multi-objective pen needs a two-objective preset")
        self.objectives = PEN_OBJECTIVES
        self.reward_space = _reward_space(self.objectives)
        self.reward_dim = len(self.objectives)

    def step(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        obs, rewards, terminated, truncated, info = super().step(actions)
        # Same-step: an ended pen's goal is in the final info (its info is the reset's).
        goals = info.get("goal")
        if "final_info" in info:
            goals = np.where(info["_final_info"], info["final_info"]["goal"], goals)
        return obs, _goal_rewards(rewards, goals, self.objectives), terminated, truncated, info


def register() -> None:
    """Registers the multi-objective ids with Gymnasium (done on import; repeats are no-ops),
    each with its native vector env (``gym.make_vec(id, num_envs=K,
    vectorization_mode="vector_entry_point")``: (K, objectives) rewards)."""
    # Gymnasium's passive checker wants a scalar reward: off for these, as mo_gymnasium.make
    # turns it off.
    off = {"disable_env_checker": True}
    register_ids(MO_GRID_IDS, "problem", "lcsbot.mo:GridMOEnv", "lcsbot.mo:GridMOVectorEnv", **off)
    register_ids(MO_PEN_IDS, "preset", "lcsbot.mo:PenMOEnv", "lcsbot.mo:PenMOVectorEnv", **off)

register()

__all__ = [
    "GridMOEnv",
    "PenMOEnv",
    "GridMOVectorEnv",
    "PenMOVectorEnv",
    "GRID_OBJECTIVES",
    "PEN_OBJECTIVES",
    "MO_GRID_IDS",
    "MO_PEN_IDS",
    "SCALAR_WEIGHTS",
    "register",
]
