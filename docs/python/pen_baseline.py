"""X-TCS against stable-baselines3's DQN (or PPO) on the simulated pen, same seeds.

An example, not a test (torch is large). Needs stable-baselines3 in the environment:

    .venv/bin/pip install stable-baselines3          # pulls torch
    .venv/bin/python docs/python/pen_baseline.py                 # 3 seeds, 200 trials, DQN
    .venv/bin/python docs/python/pen_baseline.py --algo ppo --runs 1 --trials 100
    .venv/bin/python docs/python/pen_baseline.py --runs 2 --trials 1000   # longer runs
    .venv/bin/python docs/python/pen_baseline.py --algo ppo --envs 8      # 8 pens batched

The task is the two-objective pen, `lcsbot/Pen-two-v0`, with the robot teleported home
between trials (`teleport_home=True`) so every trial starts from the same place and the
run is quicker; the wander home is part of the study's protocol but no agent acts in it.

- X-TCS: the lab's `xtcs-two` experiment, `lcsbot.lab.run("xtcs-two", runs=R,
  set={"teleport_home": True, "trials": T})`: seeds 0..R-1, explore and exploit trials
  alternating in blocks of four (two low-energy, two high-energy), the study's settings.
  Its per-trial CSV gives each trial's success.
- DQN/PPO: one fresh model per seed s on `lcsbot.sb3.LcsbotVecEnv` (the pens batched in
  Rust, SB3's VecEnv conventions; `--envs K` pens, 1 by default). SB3 seeds it with `s`,
  so pen i is `reset(seed=s + i)`: with one pen, the same pen and the same energy schedule
  as X-TCS's run s. Trained on-line until T episodes (trials, over all pens) have finished
  (`--sb3-trials` sets another number). Rewards are divided by
  10,000 (the correct goal's undiscounted reward) for the network; this scales, it does
  not reshape. Every other setting is the library's default except where noted in
  `make_model`; torch runs on one thread.

Success = the trial reached the correct goal (black below energy 0.5, white from 0.5 on;
10,000 against 10 for the wrong one, both discounted by time). Printed per seed and over
seeds: the share of successes in the last `--window` trials (50 by default) — for X-TCS
all trials of the window (explore and exploit) and, beside it, its exploit trials alone;
for DQN/PPO the last training episodes (DQN still at its final epsilon of 0.05) and,
beside it, `--eval` further greedy episodes (`deterministic=True`) on the same pen,
learning off.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from typing import Dict, List, Optional

import numpy as np

import lcsbot
import lcsbot.envs  # noqa: F401  (registers the environments)
from lcsbot.sb3 import LcsbotVecEnv

ENV_ID = "lcsbot/Pen-two-v0"
REWARD_SCALE = 1e-4
MAX_STEPS_PER_TRIAL = 600  # 30 s timeout / 50 ms sensor period


def xtcs_runs(runs: int, trials: int, threads: Optional[int]) -> Dict[int, List[dict]]:
    """Seed -> its trials (dicts of the lab's trials.csv), in order."""
    with tempfile.TemporaryDirectory(prefix="pen-baseline-") as tmp:
        out = os.path.join(tmp, "xtcs-two")
        t0 = time.perf_counter()
        summary = lcsbot.lab.run(
            "xtcs-two", runs=runs, set={"teleport_home": True, "trials": trials}, out=out, threads=threads
        )
        print(f"X-TCS: lab.run('xtcs-two', runs={runs}, trials={trials}, teleport_home) "
              f"{time.perf_counter() - t0:.0f} s wall")
        by_seed: Dict[int, List[dict]] = {}
        with open(os.path.join(out, "trials.csv"), newline="") as f:
            for row in csv.DictReader(f):
                by_seed.setdefault(int(row["seed"]), []).append(row)
        _ = summary
        return by_seed


class EpisodeLog:
    """Per-episode success of a SB3 run, from the Monitor-free info dicts."""

    def __init__(self) -> None:
        self.success: List[bool] = []
        self.goal: List[Optional[str]] = []


def scaled(venv):
    """`venv` with its rewards times REWARD_SCALE (an SB3 VecEnvWrapper; scales, no
    running statistics as VecNormalize would have)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ScaleReward(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            return obs, rewards * REWARD_SCALE, dones, infos

    return ScaleReward(venv)


def make_model(algo: str, env, seed: int):
    if algo == "dqn":
        from stable_baselines3 import DQN

        # Defaults but for: a target network updated every 1000 steps (the default 10,000
        # is longer than most of these runs) and learning from step 1000.
        return DQN("MlpPolicy", env, seed=seed, learning_starts=1000, target_update_interval=1000, verbose=0)
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", env, seed=seed, verbose=0)


def sb3_run(algo: str, seed: int, trials: int, eval_episodes: int, n_envs: int = 1) -> dict:
    from stable_baselines3.common.callbacks import BaseCallback

    log = EpisodeLog()

    class StopAfterTrials(BaseCallback):
        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"]):
                if done:
                    log.success.append(bool(info.get("success", False)))
                    log.goal.append(info.get("goal"))
            return len(log.success) < trials

    env = scaled(LcsbotVecEnv(ENV_ID, num_envs=n_envs, teleport_home=True))
    model = make_model(algo, env, seed)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=trials * MAX_STEPS_PER_TRIAL, callback=StopAfterTrials())
    train_wall, train_cpu = time.perf_counter() - t0, time.process_time() - c0

    # Greedy episodes on the same pens, going on from where training stopped.
    venv = model.get_env()
    evals: List[bool] = []
    obs = venv.reset()
    while len(evals) < eval_episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(action)
        evals.extend(bool(info.get("success", False)) for done, info in zip(dones, infos) if done)
    return {
        "train": log.success,
        "eval": evals,
        "steps": model.num_timesteps,
        "wall_s": train_wall,
        "cpu_s": train_cpu,
    }


def pct(xs: List[bool]) -> float:
    return 100.0 * float(np.mean(xs)) if xs else float("nan")


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="seeds 0..runs-1")
    ap.add_argument("--trials", type=int, default=200, help="trials (episodes) per run")
    ap.add_argument("--sb3-trials", type=int, default=None, help="episodes per DQN/PPO run (default: --trials)")
    ap.add_argument("--window", type=int, default=50)
    ap.add_argument("--eval", type=int, default=50, help="greedy episodes after training (DQN/PPO)")
    ap.add_argument("--algo", choices=["dqn", "ppo"], default="dqn")
    ap.add_argument("--envs", type=int, default=1, help="pens batched for DQN/PPO (lcsbot.sb3)")
    ap.add_argument("--threads", type=int, default=None, help="threads of the X-TCS runs")
    ap.add_argument("--skip-xtcs", action="store_true")
    ap.add_argument("--skip-sb3", action="store_true")
    args = ap.parse_args(argv)
    w = args.window
    print(f"{ENV_ID}, teleport_home; seeds 0..{args.runs - 1}; {args.trials} trials per run; "
          f"success over the last {w}; {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")

    rows = []
    if not args.skip_xtcs:
        by_seed = xtcs_runs(args.runs, args.trials, args.threads)
        for seed in sorted(by_seed):
            last = by_seed[seed][-w:]
            all_s = [r["success"] == "1" for r in last]
            exp_s = [r["success"] == "1" for r in last if r["mode"] == "exploit"]
            rows.append(("X-TCS", seed, pct(all_s), pct(exp_s), len(by_seed[seed]), ""))
    if not args.skip_sb3:
        try:
            import stable_baselines3
        except ImportError:
            print("stable-baselines3 is not installed: pip install stable-baselines3")
            return 2
        import torch

        torch.set_num_threads(1)
        print(f"stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__}, 1 torch thread")
        for seed in range(args.runs):
            r = sb3_run(args.algo, seed, args.sb3_trials or args.trials, args.eval, args.envs)
            note = f"{r['steps']} steps, {r['wall_s']:.0f} s wall, {r['cpu_s']:.0f} s CPU"
            rows.append((args.algo.upper(), seed, pct(r["train"][-w:]), pct(r["eval"]), len(r["train"]), note))
            print(f"  {args.algo} seed {seed}: {note}", flush=True)

    print()
    print(f"{'system':<7} {'seed':>4} {'trials':>6} {'success % last ' + str(w):>20} {'exploit/greedy %':>17}  notes")
    for name, seed, a, b, n, note in rows:
        print(f"{name:<7} {seed:>4} {n:>6} {a:>20.0f} {b:>17.0f}  {note}")
    for name in dict.fromkeys(r[0] for r in rows):
        a = [r[2] for r in rows if r[0] == name]
        b = [r[3] for r in rows if r[0] == name]
        print(f"{name:<7} mean {'':>6} {np.mean(a):>20.1f} {np.nanmean(b):>17.1f}")
    print("exploit/greedy: X-TCS's exploit trials among the last trials; DQN/PPO's greedy "
          "episodes after training")
    return 0


if __name__ == "__main__":
    sys.exit(main())
