"""Speed of the Gymnasium agents and of XCSClassifier, against their native counterparts.

A bench script, not a test; it prints the figures docs/python.md's "Benchmarks: agents and
classifier" records:

    .venv/bin/python docs/python/bench_agents.py                 # about 15 s of CPU
    .venv/bin/python docs/python/bench_agents.py --no-xcsf       # without xcsf

1. Agents against the lab's native loop. ``lcsbot.agents.Xcs`` learning on
   ``gym.make("lcsbot/Maze5-v0", step_limit=50)`` (explore and exploit trials alternating,
   explore first, random explore, N = 1000: the lab's XCS protocol) for the steps the lab
   takes in ``xcs-woods1`` with ``problem = maze5, n = 1000, trials = T`` (one run, one
   thread; the same protocol with the learner and the world in Rust). Both figures are
   environment steps per CPU second of this process (``time.process_time``).
2. XCSClassifier on the 11-multiplexer (2048 inputs, N = 800, random explore, the other
   XCS parameters lcsbot's defaults): ``fit`` for ``--trials`` single-step trials on inputs
   drawn uniformly, then the accuracy over all 2048 inputs; beside it the same trials
   through Python one call at a time (``start_trial``/``decide``/``reward``), and xcsf's
   Python package (``pip install xcsf``) on the same problem through its own single-step
   calls (``init_trial``, ``init_step``, ``decision``, ``update``, ``end_step``,
   ``end_trial``; ``p_explore = 1``, ternary conditions, constant prediction, the shared
   parameters set to lcsbot's values as docs/python/bench_maze5.py sets them). Accuracy:
   the share of the 2048 inputs whose greedy action is the right class.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import tempfile
import time
from importlib import metadata
from typing import Any, Callable, Dict, Tuple

import gymnasium as gym
import numpy as np

import lcsbot
import lcsbot.agents
from lcsbot.sklearn import XCSClassifier


def cpu(body: Callable[[], Any]) -> Tuple[Any, float]:
    t0 = time.process_time()
    out = body()
    return out, time.process_time() - t0


def lab_steps(trials: int, seed: int) -> Tuple[int, float]:
    """The lab's xcs-woods1 on maze5, N 1000: (environment steps, CPU seconds)."""
    with tempfile.TemporaryDirectory() as out:
        _, secs = cpu(
            lambda: lcsbot.lab.run(
                "xcs-woods1", runs=1, threads=1, out=out, set={"problem": "maze5", "n": 1000, "trials": trials}
            )
        )
        with open(os.path.join(out, "trials.csv")) as f:
            steps = sum(int(r["steps"]) for r in csv.DictReader(f))
    return steps, secs


def agent_steps(steps: int, seed: int) -> Tuple[Dict[str, Any], float]:
    env = gym.make("lcsbot/Maze5-v0", step_limit=50)
    agent = lcsbot.agents.Xcs(seed=seed, n=1000)
    _, secs = cpu(lambda: agent.learn(env, steps))
    exploit = [t["steps"] for t in agent.history if t["mode"] == "exploit"]
    return {"trials": len(agent.history), "exploit_last_100": float(np.mean(exploit[-100:]))}, secs


def multiplexer(k: int) -> Tuple[np.ndarray, np.ndarray]:
    X = np.array(list(itertools.product([0, 1], repeat=k + 2**k)), dtype=np.uint8)
    address = X[:, :k].astype(int).dot(1 << np.arange(k - 1, -1, -1))
    return X, X[np.arange(len(X)), k + address].astype(int)


def bench_classifier(trials: int, seed: int) -> Dict[str, Any]:
    X, y = multiplexer(3)
    clf = XCSClassifier(n=800, n_trials=trials, random_state=seed)
    _, secs = cpu(lambda: clf.fit(X, y))
    return {"secs": secs, "accuracy": clf.score(X, y), "rules": len(clf.rules_["condition"])}


def bench_python_loop(trials: int, seed: int) -> Dict[str, Any]:
    X, y = multiplexer(3)
    rows = [r.tobytes() for r in X]
    order = np.random.default_rng(seed).integers(0, len(X), size=trials).tolist()
    xcs = lcsbot.Xcs(2, 11, seed=seed, n=800)

    def body() -> None:
        start, decide, reward = xcs.start_trial, xcs.decide, xcs.reward
        for i in order:
            start()
            a = decide(rows[i], True)
            reward(1000.0 if a == y[i] else 0.0, True)

    _, secs = cpu(body)
    right = sum(max(v.items(), key=lambda kv: (kv[1], -kv[0]))[0] == y[i] for i, v in enumerate(xcs.action_values_many(rows)) if v)
    return {"secs": secs, "accuracy": right / len(X), "rules": len(xcs.population())}


def bench_xcsf(trials: int, seed: int) -> Dict[str, Any]:
    import xcsf

    X, y = multiplexer(3)
    Xf = X.astype(np.float64)
    x = xcsf.XCS(
        x_dim=11, y_dim=1, n_actions=2, omp_num_threads=1, random_state=seed, pop_size=800, loss_func="mae",
        beta=0.2, alpha=0.1, e0=10.0, nu=5.0, theta_del=20, delta=0.1, init_fitness=0.01, init_error=0.0,
        theta_sub=20, set_subsumption=False, m_probation=2**31 - 1, p_explore=1.0,
        ea={"select_type": "roulette", "theta_ea": 25, "lambda": 2, "p_crossover": 0.8, "err_reduc": 0.25,
            "fit_reduc": 0.1, "subsumption": True, "pred_reset": False},
        condition={"type": "ternary", "args": {"bits": 1, "p_dontcare": 0.33}},
        prediction={"type": "constant"}, action={"type": "integer"},
    )  # fmt: skip
    order = np.random.default_rng(seed).integers(0, len(X), size=trials)

    def body() -> None:
        for i in order:
            x.init_trial()
            x.init_step()
            a = x.decision(Xf[i], True)
            x.update(1000.0 if a == y[i] else 0.0, True)
            x.end_step()
            x.end_trial()

    _, secs = cpu(body)
    right = 0
    for i in range(len(X)):
        x.init_trial()
        x.init_step()
        right += int(x.decision(Xf[i], False) == y[i])
        x.end_step()
        x.end_trial()
    return {"secs": secs, "accuracy": right / len(X), "rules": int(x.pset_size()), "version": metadata.version("xcsf")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lab-trials", type=int, default=2000, help="exploit trials of the lab run (and as many explore)")
    ap.add_argument("--trials", type=int, default=100_000, help="single-step trials on the 11-multiplexer")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-xcsf", action="store_true")
    a = ap.parse_args()

    steps, lab_secs = lab_steps(a.lab_trials, a.seed)
    info, agent_secs = agent_steps(steps, a.seed)
    print(f"maze5 XCS N=1000, {steps} env steps")
    print(f"  lab (Rust loop)        {steps / lab_secs:12,.0f} steps/CPU s  ({lab_secs:.2f} s)")
    print(f"  lcsbot.agents.Xcs      {steps / agent_secs:12,.0f} steps/CPU s  ({agent_secs:.2f} s; "
          f"{info['trials']} trials, exploit steps last 100: {info['exploit_last_100']:.2f})")
    print(f"  Python overhead        {1e6 * (agent_secs - lab_secs) / steps:12.2f} us/step")

    print(f"11-multiplexer, N=800, {a.trials} single-step trials")
    rows = [("XCSClassifier.fit", bench_classifier(a.trials, a.seed)), ("lcsbot.Xcs, Python loop", bench_python_loop(a.trials, a.seed))]
    if not a.no_xcsf:
        rows.append(("xcsf.XCS, Python loop", bench_xcsf(a.trials, a.seed)))
    for name, r in rows:
        extra = f", xcsf {r['version']}" if "version" in r else ""
        print(f"  {name:24s} {a.trials / r['secs']:12,.0f} trials/CPU s  ({r['secs']:.2f} s)  "
              f"accuracy {r['accuracy']:.3f}  macroclassifiers {r['rules']}{extra}")


if __name__ == "__main__":
    main()
