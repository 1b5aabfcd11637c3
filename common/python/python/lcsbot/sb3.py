"""Stable-Baselines3's ``VecEnv`` over the native vector environments.

    from lcsbot.sb3 import LcsbotVecEnv
    venv = LcsbotVecEnv("lcsbot/Pen-two-v0", num_envs=8, teleport_home=True)
    model = stable_baselines3.PPO("MlpPolicy", venv)   # an SB3 VecEnv: no DummyVecEnv

The K worlds step in Rust (:mod:`lcsbot.vector`, same-step autoreset); this class speaks
SB3's conventions over them, as SB3's ``DummyVecEnv`` does over K single environments:

- ``reset() -> obs``; the seeds of ``seed(s)`` (world i: ``s + i``) and the options of
  ``set_options`` apply to that next reset only, the infos of the reset are in
  ``reset_infos``;
- ``step_async(actions)`` / ``step_wait() -> (obs, rewards, dones, infos)``: rewards
  float32, ``dones = terminated | truncated``, ``infos`` a list of one dict per world — the
  single env's step info, ``"TimeLimit.truncated"`` (truncated and not terminated) and, for a
  world whose trial ended, ``"terminal_observation"`` (its last observation; ``obs`` already
  holds the next trial's first, the reset's info in ``reset_infos``);
- ``get_attr`` / ``set_attr`` / ``env_method`` reach the vector env: the worlds share one
  configuration, so each returns one entry per index; ``env_is_wrapped`` is False (the
  worlds are not Gymnasium wrappers' children).

Stable-Baselines3 is not a dependency: when it is installed, the class is a subclass of its
``VecEnv`` (SB3's algorithms take it as it is); without it, of a stand-in with the same
methods, so the adapter can be used and tested without torch.
"""

from __future__ import annotations

from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

import gymnasium as gym
import numpy as np

from lcsbot.vector import AutoresetMode, _NativeVectorEnv

try:
    from stable_baselines3.common.vec_env import VecEnv as _VecEnv

    HAVE_SB3 = True
except ImportError:  # SB3 (and torch) not installed
    HAVE_SB3 = False

    class _VecEnv:  # type: ignore[no-redef]
        """The part of SB3's VecEnv base class that SB3's algorithms and wrappers use."""

        def __init__(self, num_envs: int, observation_space: gym.Space, action_space: gym.Space):
            self.num_envs = num_envs
            self.observation_space = observation_space
            self.action_space = action_space
            self.reset_infos: List[Dict[str, Any]] = [{} for _ in range(num_envs)]
            self._seeds: List[Optional[int]] = [None] * num_envs
            self._options: List[Dict[str, Any]] = [{} for _ in range(num_envs)]
            self.render_mode = None
            self.metadata: Dict[str, Any] = {"render_modes": []}

        def step_async(self, actions: np.ndarray) -> None:
            raise NotImplementedError

        def step_wait(self) -> Any:
            raise NotImplementedError

        def get_attr(self, attr_name: str, indices: Any = None) -> List[Any]:
            raise NotImplementedError

        def _reset_seeds(self) -> None:
            self._seeds = [None] * self.num_envs

        def _reset_options(self) -> None:
            self._options = [{} for _ in range(self.num_envs)]

        def step(self, actions: np.ndarray):
            self.step_async(actions)
            return self.step_wait()

        def seed(self, seed: Optional[int] = None) -> Sequence[Optional[int]]:
            if seed is None:
                seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
            self._seeds = [seed + i for i in range(self.num_envs)]
            return self._seeds

        def set_options(self, options: Union[List[Dict[str, Any]], Dict[str, Any], None] = None) -> None:
            options = options or {}
            self._options = [dict(options) for _ in range(self.num_envs)] if isinstance(options, dict) else list(options)

        def has_attr(self, attr_name: str) -> bool:
            try:
                self.get_attr(attr_name)
                return True
            except AttributeError:
                return False

        def render(self, mode: Optional[str] = None) -> None:
            return None

        @property
        def unwrapped(self) -> "_VecEnv":
            return self

        def getattr_depth_check(self, name: str, already_found: bool) -> Optional[str]:
            if hasattr(self, name) and already_found:
                return f"{type(self).__module__}.{type(self).__name__}"
            return None

        def _get_indices(self, indices: Union[None, int, Iterable[int]]) -> Iterable[int]:
            if indices is None:
                return range(self.num_envs)
            return [indices] if isinstance(indices, int) else indices


class LcsbotVecEnv(_VecEnv):
    """An SB3 ``VecEnv`` over `num_envs` worlds of a registered lcsbot id, or over a native
    vector env made with ``autoreset_mode=AutoresetMode.SAME_STEP`` (see the module docs)."""

    def __init__(self, env: Union[str, _NativeVectorEnv], num_envs: int = 1, **kwargs: Any):
        made: Any = env
        if isinstance(env, str):
            made = gym.make_vec(
                env,
                num_envs=num_envs,
                vectorization_mode="vector_entry_point",
                autoreset_mode=AutoresetMode.SAME_STEP,
                **kwargs,
            )
        venv = made.unwrapped
        if not isinstance(venv, _NativeVectorEnv):
            raise TypeError(f"env: expected an lcsbot id or a native lcsbot vector env, got {type(venv).__name__}")
        if venv.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError(
                f"env: SB3 resets ended worlds in the step that ends them; make the vector env with "
                f"autoreset_mode=AutoresetMode.SAME_STEP (it has {venv.autoreset_mode})"
            )
        self.venv = venv
        self._actions: Optional[np.ndarray] = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> np.ndarray:
        for i, opts in enumerate(self._options):
            if opts:
                raise ValueError(f"options for world {i}: lcsbot environments take no reset options, got {opts}")
        obs, info = self.venv.reset(seed=list(self._seeds))
        self.reset_infos = _per_world(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait without step_async")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos = _per_world(info, self.num_envs)
        if "final_info" in info:
            finals = _per_world(info["final_info"], self.num_envs)
            for i in np.flatnonzero(info["_final_obs"]):
                self.reset_infos[i] = infos[i]
                infos[i] = finals[i]
                infos[i]["terminal_observation"] = info["final_obs"][i]
        for i, inf in enumerate(infos):
            inf["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> List[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        chosen = list(self._get_indices(indices))
        if sorted(chosen) != list(range(self.num_envs)):
            raise ValueError(f"set_attr({attr_name!r}): the worlds share one configuration; set it for all of them")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> List[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> List[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[Optional[np.ndarray]]:
        return [None for _ in range(self.num_envs)]


def _per_world(info: Dict[str, Any], n: int) -> List[Dict[str, Any]]:
    """A Gymnasium vector info (arrays and `_key` masks) as one dict per world, with the
    single env's Python values."""
    out: List[Dict[str, Any]] = [{} for _ in range(n)]
    for key, column in info.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = info[f"_{key}"]
        values = column.tolist()
        for i in np.flatnonzero(mask):
            out[i][key] = values[i]
    return out


__all__ = ["LcsbotVecEnv", "HAVE_SB3"]
