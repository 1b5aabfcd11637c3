"""Steps per second of the native vector environments against gymnasium's SyncVectorEnv over
the single env, and the pen's vector env against its single env — random actions drawn by
numpy, one batch per call. Prints the figures (docs/python.md, "Benchmarks: vector envs").

    python docs/python/bench_vector.py [--worlds 256] [--seconds 3] [--problem maze5]

One process, one thread driving (the grid batch steps on the calling thread; the pens run on
threads of their own, one per pen, taking turns with the caller). CPU seconds are the
process's, so a figure can be read against a shared machine's wall clock.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import lcsbot  # registers the ids


def timed(step, seconds: float):
    """Calls `step()` until `seconds` of wall time have passed: (calls, wall s, cpu s)."""
    calls = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while True:
        for _ in range(16):
            step()
        calls += 16
        wall = time.perf_counter() - wall0
        if wall >= seconds:
            return calls, wall, time.process_time() - cpu0


def bench_vector(env, n_actions: int, seconds: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n = env.num_envs
    calls, wall, cpu = timed(lambda: env.step(rng.integers(0, n_actions, size=n)), seconds)
    return calls * n, wall, cpu


def bench_core(problem: str, n: int, seconds: float, seed: int = 0):
    """The raw batch: no Gymnasium wrapper, no info dict, no copies of the arrays."""
    rng = np.random.default_rng(seed)
    core = lcsbot.GridVec(problem, n)
    core.reset(list(range(seed, seed + n)))
    calls, wall, cpu = timed(lambda: core.step(rng.integers(0, 8, size=n)), seconds)
    return calls * n, wall, cpu


def bench_single(env, n_actions: int, seconds: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)

    def step():
        _, _, term, trunc, _ = env.step(int(rng.integers(0, n_actions)))
        if term or trunc:
            env.reset()

    calls, wall, cpu = timed(step, seconds)
    return calls, wall, cpu


def row(name: str, result) -> None:
    steps, wall, cpu = result
    print(f"{name:<58} {steps / wall:>14,.0f} {steps / max(cpu, 1e-9):>14,.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=256)
    ap.add_argument("--pens", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--problem", default="lcsbot/Maze5-v0")
    args = ap.parse_args()
    k, s, pid = args.worlds, args.seconds, args.problem
    print(f"{'env steps per second':<58} {'per wall s':>14} {'per CPU s':>14}")
    mk = dict(num_envs=k, vectorization_mode="vector_entry_point")
    row(f"{pid} native vector, {k} worlds", bench_vector(gym.make_vec(pid, **mk), 8, s))
    row(f"{pid} native vector, {k} worlds, copy=False", bench_vector(gym.make_vec(pid, copy=False, **mk), 8, s))
    row(f"{pid} the Rust batch alone (lcsbot.GridVec), {k} worlds", bench_core(gym.spec(pid).kwargs["problem"], k, s))
    row(f"{pid} SyncVectorEnv, {k} single envs", bench_vector(gym.make_vec(pid, num_envs=k, vectorization_mode="sync"), 8, s))
    row(f"{pid} one single env (unwrapped)", bench_single(gym.make(pid).unwrapped, 8, s))
    p, pen = args.pens, "lcsbot/Pen-two-v0"
    for teleport in (False, True):
        tag = ", teleport home" if teleport else ""
        env = gym.make_vec(pen, num_envs=p, vectorization_mode="vector_entry_point", teleport_home=teleport)
        row(f"{pen} native vector, {p} pens{tag}", bench_vector(env, 3, s))
        env.close()
        env = gym.make_vec(pen, num_envs=p, vectorization_mode="sync", teleport_home=teleport)
        row(f"{pen} SyncVectorEnv, {p} single envs{tag}", bench_vector(env, 3, s))
        env.close()
        env = gym.make(pen, teleport_home=teleport).unwrapped
        row(f"{pen} one single env{tag}", bench_single(env, 3, s))
        env.close()


if __name__ == "__main__":
    main()
