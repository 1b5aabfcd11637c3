"""The four classifier systems as agents for any Gymnasium task with discrete actions.

::

    import gymnasium as gym
    from lcsbot.agents import Xcs

    env = gym.make("FrozenLake-v1")
    agent = Xcs(seed=0, n=400).learn(env, total_steps=50_000)
    print(agent.evaluate(env, episodes=100))

Each agent (:class:`Zcs`, :class:`Xcs`, :class:`Tcs`, :class:`Xtcs`) holds one system of
:mod:`lcsbot` and drives it through Gymnasium's ``reset``/``step``:

- ``learn(env, total_steps, explore=...)`` runs trials (episodes) until ``total_steps``
  environment steps have been taken; ``act(obs)`` is the greedy action; ``evaluate(env,
  episodes)`` runs greedy episodes without learning; ``save(path)`` / ``load(path)``.
- Actions: ``Discrete(n, start)`` only (the system's action ``a`` is ``start + a``).
- Observations: ``MultiBinary`` (any shape, flattened) → ternary conditions over its bits;
  ``Discrete(n, start)`` → ternary conditions over the binary code of ``obs - start``
  (``max(1, ceil(log2 n))`` bits, most significant first); ``Box`` → interval conditions
  over the values scaled from the space's bounds to ``box_range`` (``(0, 1)``, or the
  study's ``(0.2, 0.8)``: the range its LDR readings and energy level are mapped to). A
  ``Box`` with an infinite bound needs ``box_bounds=(low, high)``; values outside the bounds
  are clipped.
- Config keywords are those of the systems (``lcsbot lab run --set`` names), e.g.
  ``Xcs(n=1000, explore="epsilon", p_explore=0.5)``.

The end of a trial, as the lab's grid loop treats it. ZCS and XCS: a *terminated* step
gives its reward as the trial's last (``reward(r, terminal=True)``: the last [A] is updated
toward ``r``); a *truncated* step, or the step on which ``learn``'s step budget runs out, cuts
the trial off (``end_trial(r)``): XCS's ``cutoff`` says whether the last [A] is updated
(``drop``, the default: not; ``terminal``: as at a goal); ZCS updates it as at any end.

TCS and X-TCS run their drop-decision cycle over timestamped samples: the observation after
``k`` steps of an episode has the timestamp ``k * period``, where ``period`` is the
environment's ``period_s`` (the pen's sensor period, 0.05 s) and 1 for any other
environment, so sigma and eta are per step there. The first observation starts the trial and
an action at time 0; each later one is offered to the running action (``offer``), and a new
action starts when the system drops it (or, on the pen, when ``info["bump"]`` reports a
bumper). A terminated step is the trial's reward event (``event("reward", t, r)``; the
system discounts ``r`` by ``exp(-sigma t)`` itself; the pen's reward, already discounted by
the environment, is undiscounted first with the pen's ``sigma``); a truncated step (or the
end of the budget) is the trial's timeout (``event("timeout", t)``: no update, as the
study's timed-out trials). Rewards of non-terminal steps are not seen by TCS and X-TCS,
whose trials end at their one reward.

Explore and exploit trials: ``explore=True`` makes every trial an explore trial (the
config's ``explore`` policy, learning and the GA), ``False`` every trial an exploit trial
(the best action; XCS and X-TCS still learn unless ``exploit_learns=False``), ``"alternate"``
alternates them, explore first, as the lab runs XCS. The default is ``"alternate"`` for
:class:`Xcs` and :class:`Xtcs` and ``True`` for :class:`Zcs` and :class:`Tcs` (the lab's
ZCS learns on-line; TCS has on-line trials only).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from gymnasium import spaces

from lcsbot import _lcsbot
from lcsbot.envs import PenEnv

Explore = Union[bool, str]
_MAGIC = b"lcsbot-agent 1\n"


class ObservationCoder:
    """An observation space's values as a system's input: ``kind`` is ``"ternary"`` or
    ``"interval"``, ``length`` the input length; calling it converts one observation."""

    def __init__(
        self,
        space: spaces.Space,
        box_range: Tuple[float, float] = (0.0, 1.0),
        box_bounds: Optional[Tuple[Any, Any]] = None,
    ):
        self.spec = _coder_spec(space, box_range, box_bounds)
        self._set_up()

    @classmethod
    def from_spec(cls, spec: Dict[str, Any]) -> "ObservationCoder":
        """A coder from its ``spec`` (as ``save`` stores it)."""
        coder = cls.__new__(cls)
        coder.spec = spec
        coder._set_up()
        return coder

    def _set_up(self) -> None:
        s = self.spec
        self.kind = "interval" if s["type"] == "box" else "ternary"
        if s["type"] == "multibinary":
            self.length = int(s["n"])
        elif s["type"] == "discrete":
            self.length = int(s["bits"])
            self._weights = 1 << np.arange(self.length - 1, -1, -1)
        else:
            self._low = np.asarray(s["low"], dtype=np.float64)
            self._span = np.asarray(s["high"], dtype=np.float64) - self._low
            self._lo, self._hi = float(s["range"][0]), float(s["range"][1])
            self.length = len(self._low)

    def __call__(self, obs: Any) -> Union[bytes, List[float]]:
        s = self.spec
        if s["type"] == "multibinary":
            if isinstance(obs, np.ndarray) and obs.dtype.itemsize == 1 and obs.dtype.kind in "iub":
                return obs.tobytes()  # one byte a bit already (the grid envs' int8)
            return np.asarray(obs, dtype=np.int8).tobytes()
        if s["type"] == "discrete":
            v = int(obs) - int(s["start"])
            return ((v & self._weights) != 0).astype(np.int8).tobytes()
        x = np.asarray(obs, dtype=np.float64).ravel()
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(self._span > 0, (x - self._low) / self._span, 0.5)
        unit = np.clip(unit, 0.0, 1.0)
        return (self._lo + (self._hi - self._lo) * unit).tolist()


def _coder_spec(space: spaces.Space, box_range: Tuple[float, float], box_bounds: Any) -> Dict[str, Any]:
    if isinstance(space, spaces.MultiBinary):
        return {"type": "multibinary", "n": int(np.prod(space.shape))}
    if isinstance(space, spaces.Discrete):
        n = int(space.n)
        return {"type": "discrete", "n": n, "start": int(space.start), "bits": max(1, math.ceil(math.log2(n)))}
    if isinstance(space, spaces.Box):
        lo, hi = (float(box_range[0]), float(box_range[1]))
        if not (0.0 <= lo < hi <= 1.0):
            raise ValueError(f"box_range = {box_range!r}: expected (lo, hi) with 0 <= lo < hi <= 1")
        shape = space.shape
        low, high = (space.low, space.high) if box_bounds is None else box_bounds
        low = np.broadcast_to(np.asarray(low, dtype=np.float64), shape).ravel()
        high = np.broadcast_to(np.asarray(high, dtype=np.float64), shape).ravel()
        for i in range(len(low)):
            if not (np.isfinite(low[i]) and np.isfinite(high[i])):
                raise ValueError(
                    f"observation space {space}: dimension {i} has bounds [{low[i]}, {high[i]}]; "
                    "interval conditions need finite bounds: pass box_bounds=(low, high)"
                )
            if high[i] < low[i]:
                raise ValueError(f"box_bounds: dimension {i} has high {high[i]} < low {low[i]}")
        return {"type": "box", "low": low.tolist(), "high": high.tolist(), "range": [lo, hi]}
    raise ValueError(
        f"observation space {space}: the agents take MultiBinary, Discrete or Box observations"
    )


def _action_spec(space: spaces.Space) -> Dict[str, int]:
    if not isinstance(space, spaces.Discrete):
        raise ValueError(f"action space {space}: the agents take Discrete actions only")
    return {"n": int(space.n), "start": int(space.start)}


class _Agent:
    """What the four agents share: the coder, the system, the loop around it."""

    _system: type = _lcsbot.Xcs
    _default_explore: Explore = "alternate"

    def __init__(
        self,
        env: Any = None,
        *,
        seed: int = 0,
        box_range: Tuple[float, float] = (0.0, 1.0),
        box_bounds: Optional[Tuple[Any, Any]] = None,
        **config: Any,
    ):
        self.seed = seed
        self.box_range = tuple(box_range)
        self.box_bounds = box_bounds
        self.config = dict(config)
        self.system: Any = None
        self.coder: Optional[ObservationCoder] = None
        self.actions: Optional[Dict[str, int]] = None
        self.episodes = 0
        self.steps = 0
        self.history: List[Dict[str, Any]] = []
        self._env_seeded = False
        self._rng = np.random.default_rng(seed)
        if env is not None:
            self._build(env)

    # -- construction ------------------------------------------------------------------
    def _build(self, env: Any) -> None:
        coder = ObservationCoder(env.observation_space, self.box_range, self.box_bounds)
        actions = _action_spec(env.action_space)
        if self.system is None:
            self.system = self._system(
                actions["n"], coder.length, seed=self.seed, condition=coder.kind, **self.config
            )
            self.coder, self.actions = coder, actions
        elif coder.spec != self.coder.spec or actions != self.actions:
            raise ValueError(
                f"env: observation/action spaces {env.observation_space}, {env.action_space} "
                f"differ from the ones this agent was built for ({self.coder.spec}, {self.actions})"
            )

    def _require(self) -> None:
        if self.system is None:
            raise RuntimeError("the agent has no system yet: call learn(env, ...) or pass env= first")

    # -- the greedy policy -------------------------------------------------------------
    def action_values(self, obs: Any) -> Dict[int, float]:
        """The system's value of each action advocated for ``obs`` ({action: value}; XCS and
        X-TCS: the prediction array; ZCS and TCS: summed strengths), without learning."""
        self._require()
        return self.system.action_values(self.coder(obs))

    def act(self, obs: Any) -> int:
        """The greedy action for ``obs``: the highest value among the advocated actions (the
        lowest such action on a tie); a random action when no classifier matches. Learns
        nothing and leaves the system as it was (the random stream is the agent's own)."""
        values = self.action_values(obs)
        if values:
            best = max(values.values())
            a = min(k for k, v in values.items() if v == best)
        else:
            a = int(self._rng.integers(self.actions["n"]))
        return a + self.actions["start"]

    def evaluate(self, env: Any, episodes: int = 10, seed: Optional[int] = None, max_steps: int = 10_000) -> Dict[str, float]:
        """Runs ``episodes`` greedy episodes (``act``; no learning): the mean total reward,
        the mean number of steps, the share that terminated (reached a goal) rather than
        being truncated or stopped at ``max_steps``, and where the last step's ``info`` has
        ``success`` (the pen: the correct goal), the share of successes. ``seed`` seeds the
        first reset."""
        self._require()
        self._build(env)
        rewards, lengths, ends, wins = [], [], [], []
        for e in range(episodes):
            obs, _ = env.reset(seed=seed if e == 0 else None)
            total, k, terminated, info = 0.0, 0, False, {}
            while k < max_steps:
                obs, r, terminated, truncated, info = env.step(self.act(obs))
                total += float(r)
                k += 1
                if terminated or truncated:
                    break
            rewards.append(total)
            lengths.append(k)
            ends.append(bool(terminated))
            if "success" in info:
                wins.append(bool(info["success"]))
        out = {
            "mean_reward": float(np.mean(rewards)),
            "mean_steps": float(np.mean(lengths)),
            "terminated": float(np.mean(ends)),
            "episodes": float(episodes),
        }
        if wins:
            out["success"] = float(np.mean(wins))
        return out

    # -- learning ----------------------------------------------------------------------
    def _mode(self, explore: Explore) -> str:
        if explore is True:
            return "explore"
        if explore is False:
            return "exploit"
        if explore == "alternate":
            return "explore" if self.episodes % 2 == 0 else "exploit"
        raise ValueError(f"explore = {explore!r}: expected True, False or \"alternate\"")

    def learn(self, env: Any, total_steps: int, explore: Optional[Explore] = None) -> "_Agent":
        """Learns on ``env`` for ``total_steps`` environment steps, trial after trial (one
        episode a trial); ``explore`` picks each trial's mode (see the module's doc). The
        first call resets ``env`` with the agent's ``seed``; later resets go on with the
        environment's streams. A trial still running when the budget ends is cut off (ZCS,
        XCS) or timed out (TCS, X-TCS). Each trial's figures are appended to ``history``:
        ``mode``, ``steps``, ``reward`` (the sum), ``terminated``, and ``success`` where the
        last step's ``info`` has it (the pen). Returns the agent."""
        if isinstance(total_steps, bool) or int(total_steps) != total_steps or total_steps < 1:
            raise ValueError(f"total_steps = {total_steps!r}: expected a whole number >= 1")
        explore = self._default_explore if explore is None else explore
        self._mode(explore)  # checks it before any step
        self._build(env)
        left = int(total_steps)
        while left > 0:
            obs, info = env.reset(seed=None if self._env_seeded else self.seed)
            self._env_seeded = True
            mode = self._mode(explore)
            steps, total, terminated, info = self._trial(env, obs, mode, left)
            left -= steps
            self.steps += steps
            record = {"mode": mode, "steps": steps, "reward": total, "terminated": terminated}
            if "success" in info:
                record["success"] = bool(info["success"])
            self.history.append(record)
            self.episodes += 1
        return self

    # -- saving ------------------------------------------------------------------------
    def save(self, path: Union[str, os.PathLike]) -> None:
        """Writes the agent (its coder, counters and the system's whole state) to ``path``."""
        self._require()
        head = {
            "agent": type(self).__name__,
            "seed": self.seed,
            "coder": self.coder.spec,
            "actions": self.actions,
            "episodes": self.episodes,
            "steps": self.steps,
            "env_seeded": self._env_seeded,
            "box_range": list(self.box_range),
            "rng": self._rng.bit_generator.state,
        }
        tmp = os.fspath(path) + ".tmp"
        with open(tmp, "wb") as f:
            f.write(_MAGIC + json.dumps(head).encode() + b"\n" + self.system.to_bytes())
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "_Agent":
        """Reads an agent written by ``save`` (of this class); it goes on as the saved one
        would have (its ``history`` is not kept)."""
        with open(path, "rb") as f:
            data = f.read()
        if not data.startswith(_MAGIC):
            raise ValueError(f"cannot load {os.fspath(path)}: not an lcsbot agent file")
        head_end = data.index(b"\n", len(_MAGIC))
        head = json.loads(data[len(_MAGIC) : head_end])
        if head["agent"] != cls.__name__:
            raise ValueError(f"cannot load {os.fspath(path)}: a {head['agent']} agent, not {cls.__name__}")
        agent = cls(seed=head["seed"], box_range=tuple(head["box_range"]))
        agent.system = cls._system.from_bytes(data[head_end + 1 :])
        agent.config = dict(agent.system.config)
        agent.coder = ObservationCoder.from_spec(head["coder"])
        if head["coder"]["type"] == "box":  # the bounds it was built with, given or the space's
            agent.box_bounds = (head["coder"]["low"], head["coder"]["high"])
        agent.actions = head["actions"]
        agent.episodes, agent.steps = head["episodes"], head["steps"]
        agent._env_seeded = head["env_seeded"]
        agent._rng.bit_generator.state = head["rng"]
        return agent

    def __repr__(self) -> str:
        return f"{type(self).__name__}(system={self.system!r}, episodes={self.episodes}, steps={self.steps})"


class _StepAgent(_Agent):
    """ZCS and XCS: one decision a step."""

    def _trial(self, env: Any, obs: Any, mode: str, budget: int) -> Tuple[int, float, bool, Dict[str, Any]]:
        sys, code, start = self.system, self.coder, self.actions["start"]
        sys.start_trial()
        k, total = 0, 0.0
        while True:
            a = sys.decide(code(obs), mode=mode)
            obs, r, terminated, truncated, info = env.step(a + start)
            k += 1
            total += float(r)
            if terminated:
                sys.reward(float(r), True)
                return k, total, True, info
            if truncated or k >= budget:
                sys.end_trial(float(r))
                return k, total, False, info
            sys.reward(float(r), False)


class _TemporalAgent(_Agent):
    """TCS and X-TCS: the drop-decision cycle, a timestamp a step."""

    def _trial(self, env: Any, obs: Any, mode: str, budget: int) -> Tuple[int, float, bool, Dict[str, Any]]:
        sys, code, start = self.system, self.coder, self.actions["start"]
        unwrapped = getattr(env, "unwrapped", env)
        period = float(getattr(unwrapped, "period_s", 1.0))
        # The pen discounts its reward itself (r exp(-sigma t), t = info["t"]); the system
        # applies its own discount, so the pen's is undone first.
        pen_sigma = float(unwrapped.sigma) if isinstance(unwrapped, PenEnv) else 0.0
        sys.start_trial(0.0)
        a = sys.start_action(code(obs), 0.0, mode=mode)
        k, total = 0, 0.0
        while True:
            obs, r, terminated, truncated, info = env.step(a + start)
            k += 1
            t = k * period
            total += float(r)
            if terminated:
                r_env = float(r) * math.exp(pen_sigma * float(info.get("t", t))) if pen_sigma else float(r)
                sys.event("reward", t, r_env)
                return k, total, True, info
            if truncated or k >= budget:
                sys.event("timeout", t)
                return k, total, False, info
            x = code(obs)
            if info.get("bump"):
                sys.event("bumper", t)
                a = sys.start_action(x, t, mode=mode)
            elif sys.offer(x, t) != "continue":
                a = sys.start_action(x, t, mode=mode)


class Zcs(_StepAgent):
    """ZCS (Wilson 1994) as a Gymnasium agent; ``explore`` defaults to ``True``."""

    _system = _lcsbot.Zcs
    _default_explore: Explore = True


class Xcs(_StepAgent):
    """XCS (Wilson 1995, Butz & Wilson 2001) as a Gymnasium agent; explore and exploit
    trials alternate by default."""

    _system = _lcsbot.Xcs


class Tcs(_TemporalAgent):
    """TCS (strength-based, the drop-decision cycle) as a Gymnasium agent; ``explore``
    defaults to ``True``. A step's timestamp is its index in the episode times the env's
    ``period_s`` (1 when it has none)."""

    _system = _lcsbot.Tcs
    _default_explore: Explore = True


class Xtcs(_TemporalAgent):
    """X-TCS (accuracy-based, the drop-decision cycle) as a Gymnasium agent; explore and
    exploit trials alternate by default. A step's timestamp is its index in the episode times
    the env's ``period_s`` (1 when it has none)."""

    _system = _lcsbot.Xtcs


__all__ = ["Zcs", "Xcs", "Tcs", "Xtcs", "ObservationCoder"]
