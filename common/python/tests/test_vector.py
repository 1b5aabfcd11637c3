"""The native vector environments: registered for make_vec, and step for step the same as K
single environments with the same seeds and as gymnasium's SyncVectorEnv over the single
env — observations, rewards, terminations, truncations and infos, through many autoresets."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import lcsbot
import lcsbot.envs
from lcsbot.vector import GridVectorEnv, PenVectorEnv

GRID = sorted(lcsbot.envs.GRID_IDS)
PEN = sorted(lcsbot.envs.PEN_IDS)


def native(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def sync(env_id, n, mode=AutoresetMode.NEXT_STEP, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw)


def same(a, b):
    """Deep equality of observations / info values (dicts, arrays, object arrays)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) and a.dtype == object:
        return b.dtype == object and a.shape == b.shape and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def trace(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for a in actions:
        out.append(env.step(a))
    return out


def assert_same_traces(x, y):
    assert len(x) == len(y)
    for t, (a, b) in enumerate(zip(x, y)):
        assert len(a) == len(b)
        for part, (u, v) in enumerate(zip(a, b)):
            assert same(u, v), f"call {t}, part {part}: {u!r} != {v!r}"


def random_actions(n_envs, n_actions, steps, seed=0):
    return np.random.default_rng(seed).integers(0, n_actions, size=(steps, n_envs))


def test_every_id_makes_a_native_vector_env():
    for env_id in GRID:
        env = native(env_id, 3)
        assert isinstance(env.unwrapped, GridVectorEnv)
        assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        assert env.observation_space.shape == (3, env.single_observation_space.n)
        assert env.action_space == gym.spaces.MultiDiscrete([8, 8, 8])
    for env_id in PEN:
        env = native(env_id, 2)
        assert isinstance(env.unwrapped, PenVectorEnv)
        assert env.action_space == gym.spaces.MultiDiscrete([3, 3])
        env.close()


@pytest.mark.parametrize("env_id", GRID)
def test_grid_equals_sync_vector_env_next_step(env_id):
    # A short step limit makes truncations as well as goals; 600 calls give many autoresets.
    acts = random_actions(5, 8, 600, seed=1)
    a = trace(native(env_id, 5, step_limit=12), acts, seed=40)
    b = trace(sync(env_id, 5, step_limit=12), acts, seed=40)
    ends = sum(int(np.sum(t[2] | t[3])) for t in a[1:])
    assert ends > 50 and any(np.any(t[2]) for t in a[1:]) and any(np.any(t[3]) for t in a[1:])
    assert_same_traces(a, b)


@pytest.mark.parametrize("env_id", GRID)
def test_grid_world_i_is_a_single_env_seeded_s_plus_i(env_id):
    n, steps, seed = 4, 400, 9
    acts = random_actions(n, 8, steps, seed=2)
    vec = trace(native(env_id, n), acts, seed=seed)
    for i in range(n):
        env = gym.make(env_id).unwrapped
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(vec[0][0][i], obs)
        reset_next = False
        for t in range(steps):
            o, r, te, tr, _ = vec[t + 1][:5]
            if reset_next:  # next-step autoreset: this call started the world's next trial
                obs, _ = env.reset()
                want = (obs, 0.0, False, False)
            else:
                obs, rew, term, trunc, _ = env.step(int(acts[t, i]))
                want = (obs, rew, term, trunc)
            assert np.array_equal(o[i], want[0]) and (r[i], te[i], tr[i]) == want[1:], (env_id, i, t)
            reset_next = bool(te[i] or tr[i])


@pytest.mark.parametrize("env_id", ["lcsbot/Woods1-v0", "lcsbot/Woods1em-type2-v0", "lcsbot/CarryFlag-v0"])
def test_grid_same_step_mode_equals_sync_vector_env(env_id):
    acts = random_actions(4, 8, 500, seed=3)
    a = trace(native(env_id, 4, step_limit=9, autoreset_mode=AutoresetMode.SAME_STEP), acts, seed=5)
    b = trace(sync(env_id, 4, AutoresetMode.SAME_STEP, step_limit=9), acts, seed=5)
    assert any("final_obs" in t[4] for t in a[1:])
    assert_same_traces(a, b)


def test_grid_seed_list_and_unseeded_resets_go_on():
    acts = random_actions(3, 8, 200, seed=4)
    seeds = [7, None, 123]
    env = native("lcsbot/Maze5-v0", 3)
    b = sync("lcsbot/Maze5-v0", 3)
    env.reset(seed=[1, 2, 3])
    b.reset(seed=[1, 2, 3])
    assert_same_traces(trace(env, acts, seeds), trace(b, acts, seeds))
    # reset() without a seed goes on with each world's stream, as the single envs do.
    assert_same_traces([env.reset()], [b.reset()])
    with pytest.raises(ValueError, match="length must match"):
        env.reset(seed=[1, 2])


def test_grid_disabled_autoreset_needs_a_masked_reset():
    env = native("lcsbot/Woods1-v0", 3, step_limit=2, autoreset_mode=AutoresetMode.DISABLED)
    ref = sync("lcsbot/Woods1-v0", 3, AutoresetMode.DISABLED, step_limit=2)
    acts = np.array([0, 0, 0])
    x = [env.reset(seed=0), env.step(acts)]
    y = [ref.reset(seed=0), ref.step(acts)]
    done = x[1][2] | x[1][3]
    assert not done.all()
    x.append(env.step(acts))
    y.append(ref.step(acts))
    assert (x[2][2] | x[2][3]).all()
    with pytest.raises(RuntimeError, match="sub-environment 0"):
        env.step(acts)
    mask = np.array([True, False, True])
    x.append(env.reset(options={"reset_mask": mask}))
    y.append(ref.reset(options={"reset_mask": mask}))
    assert_same_traces(x, y)
    with pytest.raises(RuntimeError, match="sub-environment 1"):
        env.step(acts)
    with pytest.raises(TypeError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, True, True]})


def test_bad_actions_are_named_and_leave_the_worlds_alone():
    env = native("lcsbot/Woods1-v0", 3)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[1\].*0\.\.7"):
        env.step(np.array([0, 8, 0]))
    core = lcsbot.GridVec("woods1", 2)
    with pytest.raises(RuntimeError, match="sub-environment 0: step before reset"):
        core.step(np.zeros(2, dtype=np.int64))
    core.reset([0, None], np.array([True, False]))
    with pytest.raises(RuntimeError, match="sub-environment 1: step before reset"):
        core.step(np.zeros(2, dtype=np.int64))
    core.reset([0, 1])
    with pytest.raises(ValueError, match="3 given for 2"):
        core.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="2 given for 3"):
        env.step(np.array([0, 1]))
    ref = gym.make("lcsbot/Woods1-v0").unwrapped
    ref.reset(seed=0)
    # A strided view of actions and numpy seeds are taken as they are.
    assert np.array_equal(env.step(np.array([[2, 0], [2, 0], [2, 0]])[:, 0])[0][0], ref.step(2)[0])
    assert np.array_equal(env.reset(seed=np.int64(4))[0][1], gym.make("lcsbot/Woods1-v0").unwrapped.reset(seed=5)[0])
    with pytest.raises(ValueError, match="num_envs = 0"):
        GridVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        GridVectorEnv(2, autoreset_mode="Sometimes")


def test_copy_false_hands_out_the_buffers_filled_in_place():
    env = GridVectorEnv(2, "maze5", copy=False)
    obs, _ = env.reset(seed=0)
    obs2, *_ = env.step(np.array([1, 2]))
    assert obs2 is obs  # the same numpy buffer, written by Rust on every call
    copied = GridVectorEnv(2, "maze5")
    o1, _ = copied.reset(seed=0)
    o2, *_ = copied.step(np.array([1, 2]))
    assert o1 is not o2 and np.array_equal(o2, obs2)


@pytest.mark.parametrize("env_id", PEN)
def test_pen_equals_sync_vector_env(env_id):
    acts = random_actions(2, 3, 1500, seed=6)
    a_env = native(env_id, 2, teleport_home=True)
    b_env = sync(env_id, 2, teleport_home=True)
    a = trace(a_env, acts, seed=21)
    b = trace(b_env, acts, seed=21)
    assert sum(int(np.sum(t[2] | t[3])) for t in a[1:]) >= 4
    assert_same_traces(a, b)
    a_env.close()
    b_env.close()


def test_pen_same_step_mode_equals_sync_vector_env():
    acts = random_actions(2, 3, 1200, seed=7)
    a_env = native("lcsbot/Pen-two-v0", 2, autoreset_mode=AutoresetMode.SAME_STEP)
    b_env = sync("lcsbot/Pen-two-v0", 2, AutoresetMode.SAME_STEP)
    a = trace(a_env, acts, seed=3)
    b = trace(b_env, acts, seed=3)
    assert any("final_obs" in t[4] for t in a[1:])
    assert_same_traces(a, b)
    with pytest.raises(ValueError, match=r"actions\[0\].*0\.\.=2"):
        a_env.step(np.array([3, 0]))
    a_env.close()
    b_env.close()
