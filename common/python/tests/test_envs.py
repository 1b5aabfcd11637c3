"""The Gymnasium environments: registered on import, the env checker passes on each,
seeding as Gymnasium specifies, the pen's rewards as the trial protocol computes them."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lcsbot
import lcsbot.envs

GRID = sorted(lcsbot.envs.GRID_IDS)
PEN = sorted(lcsbot.envs.PEN_IDS)


def test_every_problem_and_the_pen_are_registered():
    assert len(GRID) == 10
    for env_id in GRID + PEN + ["lcsbot/Woods1-v0", "lcsbot/Maze5em-v0", "lcsbot/Woods1e-type1-v0"]:
        assert env_id in gym.registry


@pytest.mark.parametrize("env_id", GRID + PEN)
def test_env_checker_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", GRID)
def test_grid_observations_are_the_perception_bits_and_seeding_repeats(env_id):
    env = gym.make(env_id).unwrapped
    n = env.observation_space.n
    assert n == lcsbot.GridWorld(lcsbot.envs.GRID_IDS[env_id]).perception_len
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    assert np.array_equal(a, b) and a.shape == (n,) and set(np.unique(a)) <= {0, 1}
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 8, size=300)

    def trace():
        env.reset(seed=4)
        out = []
        for act in actions:
            o, r, term, trunc, _ = env.step(int(act))
            out.append((o.tobytes(), r, term, trunc))
            if term or trunc:
                env.reset()
        return out

    assert trace() == trace()


def test_grid_step_limit_truncates():
    env = gym.make("lcsbot/Woods1-v0", step_limit=3).unwrapped
    env.reset(seed=0)
    done = False
    steps = 0
    while not done:
        # Walking into the same direction forever mostly hits rocks; the limit ends it.
        _, _, term, trunc, _ = env.step(0)
        steps += 1
        done = term or trunc
        if trunc:
            assert steps == 3
    assert steps <= 3


def test_pen_reward_is_discounted_and_seeding_repeats():
    env = gym.make("lcsbot/Pen-two-v0", teleport_home=True).unwrapped
    assert env.observation_space.shape == (4,)
    rng = np.random.default_rng(2)

    def episodes(n):
        env.reset(seed=7)
        out = []
        for _ in range(n):
            total, steps = 0.0, 0
            a = 1
            while True:
                if steps % 10 == 0:
                    a = int(rng.integers(0, 3))
                obs, r, term, trunc, info = env.step(a)
                assert env.observation_space.contains(obs)
                total += r
                steps += 1
                if term:
                    r0 = 10000.0 if info["success"] else 10.0
                    assert r == pytest.approx(r0 * np.exp(-env.sigma * info["t"]), rel=1e-3)
                if term or trunc:
                    assert trunc == (info["goal"] is None)
                    break
            out.append((steps, total))
            env.reset()
        return out

    rng = np.random.default_rng(2)
    first = episodes(8)
    rng = np.random.default_rng(2)
    assert episodes(8) == first
    assert any(t > 0 for _, t in first), "a random walk reached a goal in 8 trials"


def test_bad_actions_and_names_raise():
    env = gym.make("lcsbot/Woods1-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(9)
    with pytest.raises(ValueError, match="problem"):
        lcsbot.GridWorld("woods2")
    with pytest.raises(ValueError, match="preset"):
        lcsbot.Pen("xtcs-three")
    pen = lcsbot.Pen("xtcs-one", seed=0, teleport_home=True)
    with pytest.raises(RuntimeError, match="reset"):
        pen.step(1)
    pen.reset()
    with pytest.raises(ValueError, match="action"):
        pen.step(3)
