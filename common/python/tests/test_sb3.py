"""The SB3 VecEnv adapter's contract, without SB3 (torch cannot be installed here): what SB3's
DummyVecEnv returns over K single envs — shapes, dtypes, dones, auto reset with
terminal_observation and TimeLimit.truncated, seeds used once, reset_infos — the adapter
returns over the native batch, step for step."""

import gymnasium as gym
import numpy as np
import pytest

import lcsbot
from lcsbot.sb3 import HAVE_SB3, LcsbotVecEnv
from lcsbot.vector import AutoresetMode, GridVectorEnv


class Reference:
    """SB3's DummyVecEnv semantics over single envs, written out for the comparison."""

    def __init__(self, env_id, n, **kw):
        self.envs = [gym.make(env_id, **kw).unwrapped for _ in range(n)]
        self.seeds = [None] * n
        self.reset_infos = [{} for _ in range(n)]

    def seed(self, s):
        self.seeds = [s + i for i in range(len(self.envs))]

    def reset(self):
        obs = []
        for i, env in enumerate(self.envs):
            o, self.reset_infos[i] = env.reset(seed=self.seeds[i])
            obs.append(o)
        self.seeds = [None] * len(self.envs)
        return np.stack(obs)

    def step(self, actions):
        obs, rews, dones, infos = [], [], [], []
        for i, env in enumerate(self.envs):
            o, r, term, trunc, info = env.step(int(actions[i]))
            info = dict(info)
            info["TimeLimit.truncated"] = trunc and not term
            if term or trunc:
                info["terminal_observation"] = o
                o, self.reset_infos[i] = env.reset()
            obs.append(o)
            rews.append(r)
            dones.append(term or trunc)
            infos.append(info)
        return np.stack(obs), np.array(rews, dtype=np.float32), np.array(dones), infos


def same_infos(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys(), (x, y)
        for k in x:
            if isinstance(x[k], np.ndarray):
                assert np.array_equal(x[k], y[k]) and x[k].dtype == y[k].dtype
            else:
                assert x[k] == y[k] and type(x[k]) is type(y[k]), (k, x[k], y[k])


@pytest.mark.parametrize(
    "env_id,kw,n_actions,steps",
    [
        ("lcsbot/Woods1e-type2-v0", {"step_limit": 15}, 8, 500),
        ("lcsbot/KeyDoor-v0", {}, 8, 400),
        ("lcsbot/Pen-two-v0", {"teleport_home": True}, 3, 1200),
    ],
)
def test_adapter_steps_as_dummy_vec_env(env_id, kw, n_actions, steps):
    n = 3
    venv = LcsbotVecEnv(env_id, num_envs=n, **kw)
    ref = Reference(env_id, n, **kw)
    assert venv.num_envs == n
    assert venv.observation_space == ref.envs[0].observation_space
    assert venv.action_space == ref.envs[0].action_space
    assert venv.seed(30) == [30, 31, 32]
    ref.seed(30)
    a, b = venv.reset(), ref.reset()
    assert np.array_equal(a, b) and a.shape == (n,) + venv.observation_space.shape
    assert venv.reset_infos == ref.reset_infos
    actions = np.random.default_rng(5).integers(0, n_actions, size=(steps, n))
    ended = 0
    for t in range(steps):
        venv.step_async(actions[t])
        obs, rews, dones, infos = venv.step_wait()
        robs, rrews, rdones, rinfos = ref.step(actions[t])
        assert obs.dtype == robs.dtype and obs.shape == robs.shape and np.array_equal(obs, robs), t
        assert rews.dtype == np.float32 and rews.shape == (n,) and np.array_equal(rews, rrews)
        assert dones.dtype == np.bool_ and np.array_equal(dones, rdones)
        same_infos(infos, rinfos)
        assert venv.reset_infos == ref.reset_infos
        assert all(("terminal_observation" in inf) == d for inf, d in zip(infos, dones))
        assert all(venv.observation_space.contains(o) for o in obs)
        ended += int(dones.sum())
    assert ended >= 5
    # A reset without seed() goes on with each world's stream; seeds are used once.
    assert np.array_equal(venv.reset(), ref.reset())
    venv.close()


def test_adapter_methods_and_misuse():
    venv = LcsbotVecEnv("lcsbot/Woods1-v0", num_envs=4)
    assert venv.get_attr("render_mode") == [None] * 4
    limit = lcsbot.GridWorld("woods1").step_limit
    assert venv.get_attr("step_limit", indices=[1, 2]) == [limit, limit]
    assert venv.env_method("optimum", indices=0) == [lcsbot.GridWorld("woods1").optimum()]
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    assert venv.has_attr("problem") and not venv.has_attr("no_such_attribute")
    with pytest.raises(ValueError, match="share one configuration"):
        venv.set_attr("copy", True, indices=[0])
    venv.set_attr("copy", True)
    with pytest.raises(RuntimeError, match="step_wait without step_async"):
        venv.step_wait()
    venv.set_options({"start": 3})
    with pytest.raises(ValueError, match="no reset options"):
        venv.reset()
    with pytest.raises(ValueError, match="SAME_STEP"):
        LcsbotVecEnv(GridVectorEnv(2))
    with pytest.raises(TypeError, match="native lcsbot vector env"):
        LcsbotVecEnv(gym.make_vec("lcsbot/Woods1-v0", num_envs=2, vectorization_mode="sync"))
    ok = LcsbotVecEnv(GridVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP))
    assert ok.reset().shape == (2, 24)


@pytest.mark.skipif(not HAVE_SB3, reason="stable-baselines3 is not installed")
def test_adapter_is_an_sb3_vec_env():
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor

    venv = LcsbotVecEnv("lcsbot/Maze5-v0", num_envs=2)
    assert isinstance(venv, VecEnv)
    monitored = VecMonitor(venv)
    monitored.reset()
    obs, rews, dones, infos = monitored.step(np.array([0, 1]))
    assert obs.shape == (2, lcsbot.GridWorld("maze5").perception_len)


@pytest.mark.skipif(not HAVE_SB3, reason="stable-baselines3 is not installed")
def test_ppo_takes_the_adapter_as_it_is():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize(LcsbotVecEnv("lcsbot/Pen-two-v0", num_envs=2, teleport_home=True), norm_obs=False)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    assert model.env.num_envs == 2  # no DummyVecEnv around it
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
