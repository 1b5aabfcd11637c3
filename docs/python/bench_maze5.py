"""Decide+reward steps per second through Python on Maze5: lcsbot's XCS beside xcsf's.

A bench script, not a test. One run of this script measures both systems on the same
maze, the same perception bits, the same number of trials and the same protocol, one
after the other in the same process:

    .venv/bin/python docs/python/bench_maze5.py             # 2000 exploit trials each
    .venv/bin/python docs/python/bench_maze5.py --trials 500 --seed 3
    .venv/bin/python docs/python/bench_maze5.py --world woods1 --n 800 --trials 4000
    .venv/bin/python docs/python/bench_maze5.py --world maze5em-type1 --n 6400 --trials 1000

(the last two: the other XCS cases of `cargo bench -p lcsbot-lab --bench grid`, with its
trial counts; Gymnasium's row is Maze5's only).

Protocol (as the lab's grid engine runs XCS, and as `cargo bench -p lcsbot-lab --bench
grid` times it): explore and exploit trials alternate, explore first; explore trials pick a
random action (lcsbot `explore = random`, xcsf `p_explore = 1`), exploit trials the best
one; a trial ends at a goal or is cut off after 50 steps (XCS's TELETRANSPORTATION, the
lab's XCS step limit; `--step-limit problem` uses Maze5's own limit instead). Both systems
drive the same world, `lcsbot.GridWorld("maze5")` (24 perception bits: 8 neighbours x 3
bits), so the environment's cost is the same on both sides.

What is timed: CPU seconds of this process (`time.process_time`, so the two Rust builds
that may share the machine do not count) and wall seconds over each whole run: the
learner's calls, the world's `reset`/`step`, and the Python loop. Besides the two runs:
the same lcsbot run through `gymnasium.make("lcsbot/Maze5-v0")` (numpy observations and
Gymnasium's wrappers; the same seed gives the same trials), a walk of the same world with
random actions and no learner (the world and loop alone), the cost of one call into the
extension that does no work, and of decide+reward on one state passed as bytes, str, list
and numpy array. xcsf runs with `omp_num_threads = 1`.

The Python overhead is set against a Rust figure of `cargo bench -p lcsbot-lab --bench
grid` (XCS maze5 N=1000 nu=5, the same protocol): docs/lcs.md's by default, or a fresh one
given with `--rust-steps-per-s`.

Settings. lcsbot: `lcsbot.Xcs` defaults (lcs.md) with `n = 1000`. xcsf: its ternary
condition (`bits = 1`, so each perception bit is one allele), integer actions, constant
prediction, and each shared parameter set to lcsbot's value:

    lcsbot          xcsf                    value
    n               pop_size                1000
    beta            beta                    0.2
    gamma           gamma                   0.71
    alpha           alpha                   0.1
    eps0            e0                      10
    nu              nu                      5
    theta_ga        ea.theta_ea             25
    chi             ea.p_crossover          0.8
    theta_del       theta_del               20
    delta           delta                   0.1
    p_hash          condition.p_dontcare    0.33
    eps_i           init_error              0
    f_i             init_fitness            0.01
    theta_sub       theta_sub               20
    ga_subsumption  ea.subsumption          true
    as_subsumption  set_subsumption         false
    offspring_fitness_factor  ea.fit_reduc  0.1
    offspring_error_factor    ea.err_reduc  0.25
    selection       ea.select_type          roulette
    explore=random  p_explore               1.0
    step limit      teletransportation      50 (we enforce it; xcsf's own loop is not used)

Could not be matched (xcsf has no such setting, or a different mechanism):

- `mu` = 0.01: xcsf's ternary mutation rate is self-adaptive (log-normal, per classifier);
  its integer action mutation likewise. There is no fixed per-allele rate to set.
- `p_i` = 10: xcsf's constant prediction starts at 0 and cannot be set.
- `theta_mna` = 0 (cover until every action is in [M]): xcsf always covers every missing
  action, which is the same rule; no parameter.
- `exploit_learns` = true (exploit trials update [A]-1, no GA): xcsf's `update` does the
  same on exploit steps (no EA); no parameter.
- `cutoff` = drop (the last [A] of a cut-off trial is not updated): xcsf updates [A]-1 one
  step late, so ending the trial without `done` leaves the last [A] un-updated too.
- `m_probation` (xcsf only: delete classifiers that matched nothing for that many trials):
  set to its maximum so it never fires, as lcsbot has no such rule.
- `mutation = free`, `offspring_init = parents`, `distinct_parents`, the random streams:
  lcsbot-specific or implementation-specific; no xcsf counterpart.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import subprocess
import sys
import time
from typing import Any, Callable, List, Optional, Tuple

import numpy as np

import lcsbot

# Rust figure for the overhead comparison, from docs/lcs.md ("On the new defaults
# (2026-12-17 ...)" table of `cargo bench -p lcsbot-lab --bench grid`): XCS maze5 N=1000,
# nu=5, env steps per CPU second. Used unless --rust-steps-per-s gives a fresh one.
RUST_DOC_STEPS_PER_CPU_S = 308_000.0
RUST_DOC_SOURCE = "docs/lcs.md, cargo bench -p lcsbot-lab --bench grid, XCS maze5 N=1000 nu=5"

STEP_LIMIT = 50  # XCS's TELETRANSPORTATION, the lab's XCS step limit


class Result:
    """One timed run."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.steps = 0
        self.trials = 0
        self.cpu_s = 0.0
        self.wall_s = 0.0
        self.exploit_steps: List[int] = []
        self.exploit_goal: List[bool] = []
        self.pop_macro: Optional[int] = None

    def record(self, steps: int, explore: bool, reached: bool) -> None:
        """Counts one trial of `steps` steps; an exploit trial's length and outcome are kept."""
        self.steps += steps
        self.trials += 1
        if not explore:
            self.exploit_steps.append(steps)
            self.exploit_goal.append(reached)


def one_trial(obs: Any, explore: bool, decide: Callable, reward: Callable, end_trial: Callable, step: Callable):
    """One trial of lcsbot's XCS step API from `obs` to a goal (`terminated`) or the step limit
    (`truncated`): (steps taken, whether the goal was reached)."""
    steps = 0
    while True:
        a = decide(obs, explore)
        obs, r, terminated, truncated, _ = step(a)
        steps += 1
        if terminated:
            reward(r, True)
            return steps, True
        if truncated:
            end_trial(r)
            return steps, False
        reward(r, False)


def timed(name: str, body: Callable[[Result], None]) -> Result:
    res = Result(name)
    c0, w0 = time.process_time(), time.perf_counter()
    body(res)
    res.cpu_s = time.process_time() - c0
    res.wall_s = time.perf_counter() - w0
    return res


def run_lcsbot(trials: int, seed: int, step_limit: Optional[int], world: str = "maze5", n: int = 1000) -> Result:
    env = lcsbot.GridWorld(world, step_limit=step_limit, seed=seed)
    xcs = lcsbot.Xcs(8, env.perception_len, seed=seed, n=n)

    def body(res: Result) -> None:
        decide, reward, end_trial, step = xcs.decide, xcs.reward, xcs.end_trial, env.step
        for t in range(2 * trials):
            explore = t % 2 == 0
            obs = env.reset()
            xcs.start_trial()
            steps, terminated = one_trial(obs, explore, decide, reward, end_trial, step)
            res.record(steps, explore, terminated)

    res = timed("lcsbot.Xcs", body)
    res.pop_macro = int(xcs.stats()["macro_size"])
    return res


def run_lcsbot_gym(trials: int, seed: int, step_limit: Optional[int]) -> Result:
    """The same loop through `gymnasium.make("lcsbot/Maze5-v0")`: numpy observations, the
    Gymnasium wrappers (order enforcing, passive checker) on every call."""
    import gymnasium as gym

    import lcsbot.envs  # noqa: F401

    kw = {} if step_limit is None else {"step_limit": step_limit}
    env = gym.make("lcsbot/Maze5-v0", **kw)
    n = env.observation_space.n
    xcs = lcsbot.Xcs(8, n, seed=seed, n=1000)

    def body(res: Result) -> None:
        decide, reward, end_trial, step = xcs.decide, xcs.reward, xcs.end_trial, env.step
        obs, _ = env.reset(seed=seed)
        for t in range(2 * trials):
            explore = t % 2 == 0
            if t:
                obs, _ = env.reset()
            xcs.start_trial()
            steps, terminated = one_trial(obs, explore, decide, reward, end_trial, step)
            res.record(steps, explore, terminated)

    res = timed("lcsbot+gym", body)
    res.pop_macro = int(xcs.stats()["macro_size"])
    return res


def xcsf_params(x_dim: int, seed: int, n: int = 1000) -> dict:
    return dict(
        x_dim=x_dim,
        y_dim=1,
        n_actions=8,
        omp_num_threads=1,
        random_state=seed,
        pop_size=n,
        loss_func="mae",
        beta=0.2,
        gamma=0.71,
        alpha=0.1,
        e0=10.0,
        nu=5.0,
        theta_del=20,
        delta=0.1,
        init_fitness=0.01,
        init_error=0.0,
        theta_sub=20,
        set_subsumption=False,
        m_probation=2**31 - 1,
        p_explore=1.0,
        teletransportation=STEP_LIMIT,
        ea={
            "select_type": "roulette",
            "theta_ea": 25,
            "lambda": 2,
            "p_crossover": 0.8,
            "err_reduc": 0.25,
            "fit_reduc": 0.1,
            "subsumption": True,
            "pred_reset": False,
        },
        condition={"type": "ternary", "args": {"bits": 1, "p_dontcare": 0.33}},
        prediction={"type": "constant"},
        action={"type": "integer"},
    )


def run_xcsf(trials: int, seed: int, step_limit: Optional[int], world: str = "maze5", n: int = 1000) -> Result:
    import xcsf

    env = lcsbot.GridWorld(world, step_limit=step_limit, seed=seed)
    x = xcsf.XCS(**xcsf_params(env.perception_len, seed, n))

    def body(res: Result) -> None:
        decision, update, init_step, end_step = x.decision, x.update, x.init_step, x.end_step
        step = env.step
        for t in range(2 * trials):
            explore = t % 2 == 0
            obs = env.reset()
            x.init_trial()
            steps = 0
            while True:
                # xcsf keeps a pointer into this array until end_step: keep it alive.
                state = np.frombuffer(obs, dtype=np.uint8).astype(np.float64)
                init_step()
                a = decision(state, explore)
                obs, r, terminated, truncated, _ = step(a)
                update(r, terminated)
                end_step()
                steps += 1
                if terminated or truncated:
                    break
            x.end_trial()
            res.steps += steps
            res.trials += 1
            if not explore:
                res.exploit_steps.append(steps)
                res.exploit_goal.append(terminated)

    res = timed("xcsf.XCS", body)
    res.pop_macro = int(x.pset_size())
    return res


def run_world_only(steps_wanted: int, seed: int, step_limit: Optional[int], world: str = "maze5") -> Result:
    """The same world and the same loop shape, random actions, no learner."""
    env = lcsbot.GridWorld(world, step_limit=step_limit, seed=seed)
    rng = random.Random(seed)
    actions = [rng.randrange(8) for _ in range(4096)]

    def body(res: Result) -> None:
        step = env.step
        i = 0
        while res.steps < steps_wanted:
            obs = env.reset()
            while True:
                a = actions[i & 4095]
                i += 1
                obs, r, terminated, truncated, _ = step(a)
                res.steps += 1
                if terminated or truncated:
                    break
            res.trials += 1

    return timed("world only", body)


def rust_builds_running() -> bool:
    try:
        out = subprocess.run(["pgrep", "-a", "rustc"], capture_output=True, text=True, check=False)
        return bool(out.stdout.strip())
    except OSError:
        return False


def loadavg() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=2000, help="exploit trials (as many explore trials alternate)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--window", type=int, default=100, help="last exploit trials for steps to goal")
    ap.add_argument("--step-limit", default=str(STEP_LIMIT), help="steps per trial, or 'problem' for Maze5's own")
    ap.add_argument("--rust-steps-per-s", type=float, default=None, help="a fresh Rust bench figure (steps/CPU s)")
    ap.add_argument("--skip-xcsf", action="store_true")
    ap.add_argument("--world", default="maze5", help="the grid world (lcsbot.GridWorld's names); Gymnasium's row is Maze5's only")
    ap.add_argument("--n", type=int, default=1000, help="population size N (xcsf's pop_size)")
    args = ap.parse_args(argv)
    world, n = args.world, args.n
    step_limit = None if args.step_limit == "problem" else int(args.step_limit)

    opt = lcsbot.GridWorld(world).optimum()["steps_mean"]
    print(f"date {time.strftime('%Y-%m-%d %H:%M:%S %Z')}; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores; python {platform.python_version()}; lcsbot {lcsbot.__version__}")
    print(f"load average before: {loadavg()}; rustc running: {rust_builds_running()}")
    print(f"{world}, 8 actions, {args.trials} explore + {args.trials} exploit trials, "
          f"step limit {step_limit or lcsbot.GridWorld(world).step_limit}, seed {args.seed}, N = {n}")

    results = [run_lcsbot(args.trials, args.seed, step_limit, world, n)]
    gym_res = run_lcsbot_gym(args.trials, args.seed, step_limit) if world == "maze5" else None
    if not args.skip_xcsf:
        import xcsf

        print(f"xcsf {getattr(xcsf, '__version__', '')}".strip())
        results.append(run_xcsf(args.trials, args.seed, step_limit, world, n))
    alone = run_world_only(results[0].steps, args.seed, step_limit, world)
    print(f"load average after: {loadavg()}")

    w = args.window
    print()
    print(f"{'system':<12} {'trials':>7} {'steps':>9} {'cpu s':>7} {'wall s':>7} {'steps/cpu-s':>12} "
          f"{'trials/cpu-s':>12} {'steps/wall-s':>12} {'us/step':>8} {'exploit steps':>14} {'goal %':>7} {'[P]':>5}")
    for r in results + ([gym_res] if gym_res else []):
        last = r.exploit_steps[-w:]
        goal = r.exploit_goal[-w:]
        print(f"{r.name:<12} {r.trials:>7} {r.steps:>9} {r.cpu_s:>7.2f} {r.wall_s:>7.2f} "
              f"{r.steps / r.cpu_s:>12,.0f} {r.trials / r.cpu_s:>12,.0f} {r.steps / r.wall_s:>12,.0f} "
              f"{1e6 * r.cpu_s / r.steps:>8.2f} {np.mean(last):>14.2f} {100 * np.mean(goal):>6.0f}% {r.pop_macro:>5}")
    print(f"{alone.name:<12} {alone.trials:>7} {alone.steps:>9} {alone.cpu_s:>7.2f} {alone.wall_s:>7.2f} "
          f"{alone.steps / alone.cpu_s:>12,.0f} {'':>12} {alone.steps / alone.wall_s:>12,.0f} "
          f"{1e6 * alone.cpu_s / alone.steps:>8.2f}")
    print(f"exploit steps to goal: mean of the last {w} exploit trials; computed optimum {opt:.2f}")

    world_us = 1e6 * alone.cpu_s / alone.steps
    print()
    for r in results:
        print(f"{r.name}: learner alone (run minus world-only loop) {1e6 * r.cpu_s / r.steps - world_us:.2f} us/step")
    if len(results) == 2:
        a, b = results
        print(f"lcsbot / xcsf through Python: {(a.steps / a.cpu_s) / (b.steps / b.cpu_s):.1f}x steps per CPU s, "
              f"{(a.trials / a.cpu_s) / (b.trials / b.cpu_s):.1f}x trials per CPU s")

    rust = args.rust_steps_per_s or RUST_DOC_STEPS_PER_CPU_S
    src = "given on the command line" if args.rust_steps_per_s else RUST_DOC_SOURCE
    rust_us = 1e6 / rust
    py_us = 1e6 * results[0].cpu_s / results[0].steps
    print(f"Rust bench: {rust:,.0f} steps/CPU-s = {rust_us:.2f} us/step ({src})")
    print(f"through Python: {py_us:.2f} us/step = {py_us - rust_us:.2f} us more per step "
          f"(decide + reward/end_trial + GridWorld.step + loop; world and loop alone {world_us:.2f} us)")
    # The floor of a call into the extension: a getter that does no work.
    probe = lcsbot.Xcs(8, 24, seed=0, n=1000)
    reps = 1_000_000
    c0 = time.process_time()
    for _ in range(reps):
        probe.time
    call_ns = 1e9 * (time.process_time() - c0) / reps
    print(f"one call into the extension that does no work (Xcs.time getter): {call_ns:.0f} ns")
    # What the form of the state costs: decide+reward on one Maze5 state, exploit mode.
    state = lcsbot.GridWorld("maze5", seed=args.seed).reset()
    forms = {
        "bytes": state,
        "str": "".join(str(b) for b in state),
        "list": list(state),
        "numpy int8": np.frombuffer(state, dtype=np.int8).copy(),
    }
    reps = 20_000
    cost = []
    for name, st in forms.items():
        probe.start_trial()
        c0 = time.process_time()
        for _ in range(reps):
            probe.decide(st, False)
            probe.reward(0.0)
        cost.append(f"{name} {1e6 * (time.process_time() - c0) / reps:.2f}")
    print("decide+reward on one state, by the state's form (us): " + ", ".join(cost))
    if gym_res:
        gym_us = 1e6 * gym_res.cpu_s / gym_res.steps
        print(f"through gymnasium.make('lcsbot/Maze5-v0') (numpy observations, wrappers): {gym_us:.2f} us/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
