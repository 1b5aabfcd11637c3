"""The multi-objective environments: registered, one reward component per objective inside
the reward space, and MO-Gymnasium's LinearReward with the study's weights gives back exactly
the scalar reward of the single-objective id, step for step, with random actions."""

import gymnasium as gym
import mo_gymnasium
import numpy as np
import pytest
from mo_gymnasium.wrappers import LinearReward

import lcsbot
import lcsbot.mo
from lcsbot.envs import GRID_IDS

MO_GRID = sorted(lcsbot.mo.MO_GRID_IDS)
MO_ALL = MO_GRID + sorted(lcsbot.mo.MO_PEN_IDS)


def single_id(mo_id):
    return mo_id.replace("-mo-v0", "-v0")


def test_the_multi_objective_problems_are_registered():
    assert len(MO_GRID) == 8
    assert {"lcsbot/KeyDoor-mo-v0", "lcsbot/Maze5em-mo-v0", "lcsbot/Woods1e-type3-mo-v0", "lcsbot/Pen-two-mo-v0"} <= set(
        gym.registry
    )
    env = mo_gymnasium.make("lcsbot/Woods1em-type1-mo-v0")
    assert env.unwrapped.objectives == ("food", "energy", "maintenance")
    assert env.unwrapped.reward_space.shape == (3,)
    with pytest.raises(ValueError, match="multi-objective"):
        lcsbot.mo.GridMOEnv("woods1")


def run(env, actions, seed, reset_seed_every=None):
    out = []
    obs, _ = env.reset(seed=seed)
    out.append(obs)
    for t, a in enumerate(actions):
        obs, r, term, trunc, info = env.step(int(a))
        out.append((obs.tobytes(), r, term, trunc, info.get("goal")))
        if term or trunc:
            obs, _ = env.reset()
    return out


@pytest.mark.parametrize("mo_id", MO_ALL)
def test_linear_reward_gives_back_the_scalar_reward(mo_id):
    pen = "Pen" in mo_id
    kw = {"teleport_home": True} if pen else {"step_limit": 25}
    steps = 3000 if pen else 4000
    actions = np.random.default_rng(8).integers(0, 3 if pen else 8, size=steps)
    mo_env = mo_gymnasium.make(mo_id, **kw)
    scalar = LinearReward(mo_env, weight=lcsbot.mo.SCALAR_WEIGHTS[mo_id])
    a = run(scalar, actions, seed=17)
    b = run(gym.make(single_id(mo_id), **kw).unwrapped, actions, seed=17)
    assert np.array_equal(a[0], b[0])
    assert [x[:1] + (float(x[1]),) + x[2:] for x in a[1:]] == [x[:1] + (float(x[1]),) + x[2:] for x in b[1:]]
    goals = [x for x in b[1:] if x[4] is not None]
    assert len(goals) >= 3, "the random walk should reach some goals"
    mo_env.close()


@pytest.mark.parametrize("mo_id", MO_ALL)
def test_one_component_per_objective(mo_id):
    pen = "Pen" in mo_id
    kw = {"teleport_home": True} if pen else {"step_limit": 25}
    env = gym.make(mo_id, disable_env_checker=True, **kw).unwrapped
    objectives = env.objectives
    rng = np.random.default_rng(3)
    env.reset(seed=2)
    seen = set()
    keys_this_trial = 0
    for _ in range(2500):
        obs, vec, term, trunc, info = env.step(int(rng.integers(0, 3 if pen else 8)))
        assert vec.shape == (len(objectives),) and env.reward_space.contains(vec)
        goal_part = {o: v for o, v in zip(objectives, vec) if o != "key"}
        nonzero = [o for o, v in goal_part.items() if v != 0]
        assert len(nonzero) <= 1
        if info["goal"] is not None and info["goal"] in goal_part and goal_part[info["goal"]] > 0:
            seen.add(info["goal"])
        assert all(o == info["goal"] for o in nonzero)
        if "key" in objectives:
            keys_this_trial += int(vec[objectives.index("key")])
            assert keys_this_trial <= 1
            assert (vec[objectives.index("key")] == 1) <= bool(obs[-1])
        if term or trunc:
            env.reset()
            keys_this_trial = 0
    # A random walk reaches every goal of these small maps (the pen: both tiles) and pays.
    want = {o for o in objectives if o != "key"}
    assert seen == want or (mo_id == "lcsbot/Maze5em-mo-v0" and len(seen) >= 2)


def test_the_key_component_marks_the_key():
    env = lcsbot.mo.GridMOEnv("key-door", step_limit=50)
    rng = np.random.default_rng(0)
    got_key = rewards = 0
    for trial in range(60):
        obs, _ = env.reset(seed=trial)
        had = bool(obs[-1])
        while True:
            obs, vec, term, trunc, info = env.step(int(rng.integers(0, 8)))
            if vec[1] == 1:
                assert not had and obs[-1] == 1
                got_key += 1
                had = True
            if vec[0] > 0:
                assert had and info["goal"] == "food"  # the door opens only with the key
                rewards += 1
            if term or trunc:
                break
    assert got_key > 5 and rewards > 0
    assert set(GRID_IDS.values()) >= set(lcsbot.mo.GRID_OBJECTIVES)


def mo_trace(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r.astype(np.float32), term, trunc))
    return out


@pytest.mark.parametrize("mo_id", MO_ALL)
def test_mo_vector_env_equals_mo_sync_vector_env(mo_id):
    # MO-Gymnasium's own vector env over the single MO env (next-step autoreset, float32
    # rewards) against the native one; and the native one's same-step mode against the
    # single MO envs run by hand.
    from mo_gymnasium.wrappers.vector import MOSyncVectorEnv

    pen = "Pen" in mo_id
    kw = {"teleport_home": True} if pen else {"step_limit": 20}
    n, steps = 3, (1200 if pen else 600)
    actions = np.random.default_rng(4).integers(0, 3 if pen else 8, size=(steps, n))
    native = gym.make_vec(mo_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    ref = MOSyncVectorEnv([lambda: gym.make(mo_id, disable_env_checker=True, **kw) for _ in range(n)])
    a, b = mo_trace(native, actions, 12), mo_trace(ref, actions, 12)
    assert native.unwrapped.reward_space == ref.reward_space
    assert np.array_equal(a[0], b[0])
    for t, (x, y) in enumerate(zip(a[1:], b[1:])):
        assert all(np.array_equal(u, v) for u, v in zip(x, y)), (mo_id, t, x, y)
    assert sum(int(np.count_nonzero(x[1])) for x in a[1:]) >= 3
    native.close()
    ref.close()


@pytest.mark.parametrize("mo_id", ["lcsbot/CarryFlag-mo-v0", "lcsbot/Woods1em-type2-mo-v0", "lcsbot/Pen-two-mo-v0"])
def test_mo_vector_env_same_step(mo_id):
    from gymnasium.vector import AutoresetMode

    pen = "Pen" in mo_id
    kw = {"teleport_home": True} if pen else {"step_limit": 20}
    n, steps = 2, (1200 if pen else 500)
    actions = np.random.default_rng(5).integers(0, 3 if pen else 8, size=(steps, n))
    vec = gym.make_vec(mo_id, num_envs=n, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    vec.reset(seed=30)
    singles = [gym.make(mo_id, disable_env_checker=True, **kw).unwrapped for _ in range(n)]
    for i, env in enumerate(singles):
        env.reset(seed=30 + i)
    paid = 0
    for t in range(steps):
        obs, r, term, trunc, _ = vec.step(actions[t])
        for i, env in enumerate(singles):
            o, ri, te, tr, _ = env.step(int(actions[t, i]))
            if te or tr:
                o, _ = env.reset()
            assert np.array_equal(obs[i], o) and np.array_equal(r[i], ri) and (term[i], trunc[i]) == (te, tr), (t, i)
            paid += int(np.count_nonzero(ri))
    assert paid >= 3
    vec.close()
