"""Native vector environments: K grid worlds or K pens stepped in Rust per call.

``gym.make_vec("lcsbot/<id>", num_envs=K, vectorization_mode="vector_entry_point")`` returns a
:class:`GridVectorEnv` (every grid id) or a :class:`PenVectorEnv` (``lcsbot/Pen-one-v0``,
``lcsbot/Pen-two-v0``): a :class:`gymnasium.vector.VectorEnv` whose K worlds live in one Rust
object. A step takes the K actions as one numpy array, steps every world in Rust and writes
observations, rewards, terminations and truncations into numpy arrays made once (no Python
loop over the worlds); ``step`` hands out copies of them (``copy=False``: the arrays
themselves, overwritten by the next call, as ``SyncVectorEnv(copy=False)``).

Each world is the core a single environment (:mod:`lcsbot.envs`) steps, and the vector env
follows ``gymnasium.vector.SyncVectorEnv`` over the single env to the letter:

- ``reset(seed=s)`` seeds world i with ``s + i``, ``reset(seed=[s0, s1, ...])`` world i with
  ``s_i``; ``None`` (for all, or for one entry) leaves a world's stream running (a world never
  seeded draws its seed from the vector env's ``np_random``, as a single env draws from its
  own). So world i of ``reset(seed=s)`` repeats a single env after ``reset(seed=s + i)``.
- Autoreset: ``metadata["autoreset_mode"]`` is the mode in force, Gymnasium's default
  ``AutoresetMode.NEXT_STEP`` unless ``autoreset_mode=`` says otherwise. Next-step: the call
  after a world's trial ends resets that world (its action ignored, reward 0, neither
  terminated nor truncated). Same-step: the world is reset in the call that ends its trial,
  the ending step's observation and info in ``info["final_obs"]`` / ``info["final_info"]``.
  Disabled: ``reset(options={"reset_mask": mask})`` resets the ended worlds; stepping one
  raises ``RuntimeError``.
- ``info`` is Gymnasium's vector form: one numpy array per key of the single env's info
  (``steps``, ``goal``, ``moved`` for a grid; ``trial``, ``t``, ``bump``, ``goal``,
  ``success``, ``energy`` for the pen), each with its ``_key`` mask of the worlds that
  reported it (a grid world's reset reports nothing, as the single env's ``{}``).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from lcsbot import _lcsbot

try:
    from gymnasium.vector import AutoresetMode
except ImportError as e:  # pragma: no cover - gymnasium before 1.1
    raise ImportError("lcsbot.vector needs gymnasium >= 1.1 (gymnasium.vector.AutoresetMode)") from e

_SEED_BOUND = 2**63 - 1

Seeds = Union[None, int, Sequence[Optional[int]]]


class _NativeVectorEnv(gym.vector.VectorEnv):
    """What the grid and pen vector envs share: seeding, autoreset, the info dicts."""

    metadata: Dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def _setup(self, core: Any, single_obs: spaces.Space, n_actions: int, mode: AutoresetMode, copy: bool) -> None:
        self._core = core
        self.num_envs = core.num_envs
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.single_observation_space = single_obs
        self.single_action_space = spaces.Discrete(n_actions)
        self.observation_space = batch_space(single_obs, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.copy = bool(copy)
        arrays = core.arrays()
        self._obs = arrays["observations"]
        self._final_obs = arrays["final_observations"]
        self._rewards = arrays["rewards"]
        self._terminated = arrays["terminated"]
        self._truncated = arrays["truncated"]
        self._seeded = [False] * self.num_envs
        self._goal_names = np.array([None] + list(core.goal_names()), dtype=object)

    def _core_seeds(self, seed: Seeds, mask: Optional[np.ndarray]) -> List[Optional[int]]:
        """Each world's seed for the Rust core, as each single env's `reset` would take it."""
        n = self.num_envs
        if seed is None:
            seeds: List[Optional[int]] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"If seeds are passed as a list the length must match num_envs={n} but got length={len(seeds)}."
                )
        out: List[Optional[int]] = []
        for i, s in enumerate(seeds):
            if mask is not None and not mask[i]:
                out.append(None)
                continue
            if s is not None:
                out.append(int(s) & _SEED_BOUND)
            elif not self._seeded[i]:
                out.append(int(self.np_random.integers(0, _SEED_BOUND)))
            else:
                out.append(None)
            self._seeded[i] = True
        return out

    def reset(
        self, *, seed: Seeds = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=int(seed) if isinstance(seed, (int, np.integer)) else None)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            _check_mask(mask, self.num_envs)
        report = self._core.reset(self._core_seeds(seed, mask), mask)
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._infos(report)

    def step(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        report = self._core.step(np.ascontiguousarray(actions, dtype=np.int64).ravel())
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._rewards.copy(), self._terminated.copy(), self._truncated.copy(), self._infos(report)

    def _columns(self, columns: Dict[str, np.ndarray], has: np.ndarray) -> Dict[str, Any]:
        """The Rust info columns as SyncVectorEnv builds them: one array per key (goal names
        as an object array, as for single envs' str/None), zero/None where a world has none,
        and the `_key` masks."""
        out: Dict[str, Any] = {}
        if not has.any():
            return out
        every = bool(has.all())
        for key, col in columns.items():
            if key == "goal":
                col = self._goal_names[col.astype(np.intp) + 1]
            if not every:
                col[~has] = None if col.dtype == object else 0
            out[key] = col
            out[f"_{key}"] = has.copy()
        return out

    def _infos(self, report: Tuple[Any, ...]) -> Dict[str, Any]:
        columns, has, final_columns, ended = report
        infos = self._columns(columns, has)
        if final_columns is not None:
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = self._final_obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, ended.copy()
            infos["final_info"], infos["_final_info"] = self._columns(final_columns, ended), ended.copy()
        return infos

    def close_extras(self, **kwargs: Any) -> None:
        self._core = None


def _check_mask(mask: Any, n: int) -> None:
    """`options["reset_mask"]` as SyncVectorEnv checks it."""
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
    if mask.shape != (n,):
        raise ValueError(f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}")
    if mask.dtype != np.bool_:
        raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
    if not np.any(mask):
        raise ValueError(
            f"`options['reset_mask']` must contain a boolean array with at least one True value, got reset_mask={mask}"
        )


def _mode(autoreset_mode: Union[AutoresetMode, str]) -> AutoresetMode:
    if isinstance(autoreset_mode, AutoresetMode):
        return autoreset_mode
    try:
        return AutoresetMode(autoreset_mode)
    except ValueError:
        names = ", ".join(m.value for m in AutoresetMode)
        raise ValueError(f"autoreset_mode = {autoreset_mode!r}: expected an AutoresetMode or one of {names}") from None


class GridVectorEnv(_NativeVectorEnv):
    """K worlds of one grid problem (see the module docs); world i is `lcsbot.envs.GridEnv`."""

    def __init__(
        self,
        num_envs: int = 1,
        problem: str = "woods1",
        step_limit: Optional[int] = None,
        autoreset_mode: Union[AutoresetMode, str] = AutoresetMode.NEXT_STEP,
        copy: bool = True,
    ):
        mode = _mode(autoreset_mode)
        core = _lcsbot.GridVec(problem, num_envs, step_limit, mode.value)
        self.problem = problem
        self._setup(core, spaces.MultiBinary(core.perception_len), 8, mode, copy)

    @property
    def step_limit(self) -> int:
        """The step limit of a trial."""
        return self._core.step_limit

    def optimum(self) -> Dict[str, float]:
        """The computed optimum of the problem (every world's): mean steps to a goal and mean
        reward over the trial mix, as `lcsbot.envs.GridEnv.optimum`."""
        return _lcsbot.GridWorld(self.problem, self._core.step_limit).optimum()


class PenVectorEnv(_NativeVectorEnv):
    """K simulated pens (see the module docs); pen i is `lcsbot.envs.PenEnv`. The pens run on
    their own threads; a step hands every pen its action with the GIL released."""

    def __init__(
        self,
        num_envs: int = 1,
        preset: str = "xtcs-two",
        teleport_home: bool = False,
        autoreset_mode: Union[AutoresetMode, str] = AutoresetMode.NEXT_STEP,
        copy: bool = True,
    ):
        mode = _mode(autoreset_mode)
        core = _lcsbot.PenVec(num_envs, preset, bool(teleport_home), mode.value)
        self.preset = preset
        self.sigma = core.sigma
        self.period_s = core.period_s
        single = spaces.Box(0.0, 1.0, shape=(core.observation_len,), dtype=np.float64)
        self._setup(core, single, 3, mode, copy)


__all__ = ["GridVectorEnv", "PenVectorEnv", "AutoresetMode"]
