"""lcsbot.agents: the observation coding, the four agents on a grid id, the pen and a stock
Gymnasium task, the end of a trial as the lab treats it, timestamps, save and load."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import lcsbot
from lcsbot import agents
from lcsbot.agents import ObservationCoder


def test_discrete_observations_are_their_binary_code_most_significant_first():
    c = ObservationCoder(spaces.Discrete(5, start=2))
    assert (c.kind, c.length) == ("ternary", 3)
    assert [c(v) for v in (2, 3, 6)] == [b"\x00\x00\x00", b"\x00\x00\x01", b"\x01\x00\x00"]
    assert ObservationCoder(spaces.Discrete(1)).length == 1
    assert ObservationCoder(spaces.Discrete(16)).length == 4


def test_multibinary_is_flattened_and_box_is_scaled_from_its_bounds():
    c = ObservationCoder(spaces.MultiBinary((2, 3)))
    assert (c.kind, c.length) == ("ternary", 6)
    assert c(np.array([[1, 0, 1], [0, 0, 1]])) == bytes([1, 0, 1, 0, 0, 1])
    box = spaces.Box(low=np.array([-1.0, 0.0]), high=np.array([1.0, 10.0]), dtype=np.float64)
    c = ObservationCoder(box)
    assert (c.kind, c.length) == ("interval", 2)
    assert c(np.array([0.0, 10.0])) == pytest.approx([0.5, 1.0])
    assert c(np.array([-5.0, 2.5])) == pytest.approx([0.0, 0.25]), "clipped to the bounds"
    study = ObservationCoder(box, box_range=(0.2, 0.8))
    assert study(np.array([-1.0, 5.0])) == pytest.approx([0.2, 0.5])


def test_unsupported_spaces_and_infinite_bounds_raise_naming_them():
    with pytest.raises(ValueError, match="dimension 1 .*box_bounds"):
        ObservationCoder(spaces.Box(low=np.array([0.0, -np.inf]), high=np.array([1.0, np.inf]), dtype=np.float64))
    c = ObservationCoder(spaces.Box(-np.inf, np.inf, shape=(2,)), box_bounds=([0, 0], [2, 4]))
    assert c(np.array([1.0, 1.0])) == pytest.approx([0.5, 0.25])
    with pytest.raises(ValueError, match="MultiBinary, Discrete or Box"):
        ObservationCoder(spaces.Tuple((spaces.Discrete(2), spaces.Discrete(2))))
    with pytest.raises(ValueError, match="box_range"):
        ObservationCoder(spaces.Box(0, 1, shape=(1,)), box_range=(0.8, 0.2))
    env = gym.make("MountainCarContinuous-v0")
    with pytest.raises(ValueError, match="Discrete actions only"):
        agents.Xcs().learn(env, 10)
    with pytest.raises(ValueError, match="explore"):
        agents.Xcs().learn(gym.make("lcsbot/Woods1-v0"), 10, explore="sometimes")
    with pytest.raises(ValueError, match="total_steps"):
        agents.Xcs().learn(gym.make("lcsbot/Woods1-v0"), 0)
    with pytest.raises(RuntimeError, match="no system yet"):
        agents.Xcs().act(np.zeros(24, dtype=np.int8))


def test_xcs_agent_learns_woods1_and_the_same_seed_repeats():
    def run():
        env = gym.make("lcsbot/Woods1-v0", step_limit=50)
        agent = agents.Xcs(seed=3, n=800).learn(env, 12_000)
        return agent, env

    agent, env = run()
    again, _ = run()
    assert agent.history == again.history
    modes = [t["mode"] for t in agent.history[:4]]
    assert modes == ["explore", "exploit", "explore", "exploit"], "alternating, explore first"
    assert sum(t["steps"] for t in agent.history) == 12_000 == agent.steps
    ev = agent.evaluate(env, episodes=100, seed=1)
    optimum = env.unwrapped.optimum()["steps_mean"]
    assert ev["terminated"] == 1.0 and ev["mean_steps"] < optimum + 0.6, (ev, optimum)
    assert agent.system.config["n"] == "800"


def test_zcs_agent_learns_woods1():
    env = gym.make("lcsbot/Woods1-v0")
    agent = agents.Zcs(seed=1).learn(env, 30_000)
    assert all(t["mode"] == "explore" for t in agent.history)
    first = np.mean([t["steps"] for t in agent.history[:50]])
    last = np.mean([t["steps"] for t in agent.history[-200:]])
    assert last < first / 2, (first, last)


def test_xcs_agent_solves_frozenlake():
    env = gym.make("FrozenLake-v1", is_slippery=False)
    agent = agents.Xcs(seed=0, n=400, eps0=0.01).learn(env, 40_000)
    ev = agent.evaluate(env, episodes=20, seed=0)
    assert ev == {"mean_reward": 1.0, "mean_steps": 6.0, "terminated": 1.0, "episodes": 20.0}


class OneStep(gym.Env):
    """One observation, two actions; every episode is truncated after one step with reward
    500 for action 1, 0 for action 0 — or terminates there when `terminal`."""

    def __init__(self, terminal: bool = False):
        self.observation_space = spaces.Discrete(2)
        self.action_space = spaces.Discrete(2)
        self.terminal = terminal

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 1, {}

    def step(self, action):
        r = 500.0 * int(action)
        return 1, r, self.terminal, not self.terminal, {}


def test_a_cut_off_trial_leaves_the_last_action_set_as_xcs_cutoff_says():
    dropped = agents.Xcs(seed=0, n=100).learn(OneStep(), 400)
    assert dropped.action_values(1) == {0: 10.0, 1: 10.0}, "cutoff = drop: p stays at p_i"
    terminal = agents.Xcs(seed=0, n=100, cutoff="terminal").learn(OneStep(), 400)
    values = terminal.action_values(1)
    assert values[1] > 400 and values[0] < 5, values
    assert terminal.act(1) == 1
    reached = agents.Xcs(seed=0, n=100).learn(OneStep(terminal=True), 400)
    assert reached.action_values(1)[1] > 400, "a terminated step is the trial's last reward"
    # ZCS updates the last [A] at a cut-off like at any end of a trial.
    zcs = agents.Zcs(seed=0, n=50).learn(OneStep(), 400)
    assert zcs.act(1) == 1


def recording(system):
    """`system` (Tcs or Xtcs) recording the times and rewards the agent passes it."""

    class Recording(system):
        calls: list = []

        def start_action(self, sample, t, explore=None, mode=None):
            Recording.calls.append(("start_action", t))
            return super().start_action(sample, t, explore=explore, mode=mode)

        def offer(self, sample, t):
            Recording.calls.append(("offer", t))
            return super().offer(sample, t)

        def event(self, kind, t, r=None):
            Recording.calls.append((kind, t, r))
            return super().event(kind, t, r)

    return Recording


def check_timestamps(calls, period):
    """Each step of a trial is one offer, bumper, reward or timeout at k * period (k = 1,
    2, ...); an action starts at 0 or at the time of the step that ended the last one."""
    k = 0
    for c in calls:
        if c[0] == "start_action":
            assert c[1] == pytest.approx(k * period), (c, k)
            continue
        k += 1
        assert c[1] == pytest.approx(k * period), (c, k)
        if c[0] in ("reward", "timeout"):
            k = 0
    assert k == 0, "the last trial was closed"


def test_xtcs_agent_on_the_pen_stamps_steps_by_its_period_and_undoes_its_discount():
    class Agent(agents.Xtcs):
        _system = recording(lcsbot.Xtcs)

    env = gym.make("lcsbot/Pen-two-v0", teleport_home=True)
    agent = Agent(seed=0).learn(env, 3000)
    calls = Agent._system.calls
    check_timestamps(calls, env.unwrapped.period_s)
    rewards = [c[2] for c in calls if c[0] == "reward"]
    # The pen's goals pay 10,000 (correct) or 10 (wrong) before its discount exp(-sigma t).
    assert rewards and all(r == pytest.approx(10_000) or r == pytest.approx(10) for r in rewards), rewards
    assert len(rewards) == sum(t["terminated"] for t in agent.history)
    assert any(c[0] == "offer" for c in calls) and agent.steps == 3000


def test_tcs_agent_on_a_discrete_task_stamps_steps_by_one():
    class Agent(agents.Tcs):
        _system = recording(lcsbot.Tcs)

    env = gym.make("FrozenLake-v1", is_slippery=False)
    agent = Agent(seed=0, n=200).learn(env, 2000)
    assert agent.system.condition == "ternary" and agent.steps == 2000
    assert all(t["mode"] == "explore" for t in agent.history)
    check_timestamps(Agent._system.calls, 1.0)
    ends = [c[0] for c in Agent._system.calls if c[0] in ("reward", "timeout")]
    assert len(ends) == len(agent.history)


def test_save_and_load_keep_the_system_the_coder_and_the_counters(tmp_path):
    env = gym.make("lcsbot/Pen-one-v0", teleport_home=True)
    agent = agents.Xtcs(seed=2, box_range=(0.2, 0.8)).learn(env, 2000)
    path = tmp_path / "pen.agent"
    agent.save(path)
    back = agents.Xtcs.load(path)
    assert back.system.population() == agent.system.population()
    assert (back.episodes, back.steps, back.coder.spec) == (agent.episodes, agent.steps, agent.coder.spec)
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs = rng.uniform(0.2, 0.8, size=3)
        assert back.action_values(obs) == agent.action_values(obs)
    # act's own stream (for an observation nothing matches) goes on as the saved one's.
    assert back._rng.bit_generator.state == agent._rng.bit_generator.state
    back.learn(env, 200)
    with pytest.raises(ValueError, match="not Xcs"):
        agents.Xcs.load(path)
    (tmp_path / "junk").write_bytes(b"nothing")
    with pytest.raises(ValueError, match="not an lcsbot agent file"):
        agents.Xtcs.load(tmp_path / "junk")


def test_epsilon_greedy_is_a_config_of_every_system():
    for cls in (lcsbot.Zcs, lcsbot.Xcs, lcsbot.Tcs, lcsbot.Xtcs):
        s = cls(2, 3, explore="epsilon", p_explore=0.25)
        assert (s.config["explore"], s.config["p_explore"]) == ("epsilon", "0.25")
    assert lcsbot.Xcs(2, 3).config["p_explore"] == "0.9"
    with pytest.raises(ValueError, match="p_explore"):
        lcsbot.Xcs(2, 3, p_explore=2)
    # p_explore 0: an explore step is greedy, so two systems of one seed see the same values.
    env = gym.make("lcsbot/Woods1-v0")
    greedy = agents.Xcs(seed=5, n=400, explore="epsilon", p_explore=0.0).learn(env, 3000, explore=True)
    assert all(t["mode"] == "explore" for t in greedy.history)
    assert not math.isnan(greedy.evaluate(env, 5)["mean_steps"])


def test_a_box_with_infinite_bounds_learns_with_box_bounds_and_reloads(tmp_path):
    env = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="box_bounds"):
        agents.Xcs().learn(env, 10)
    bounds = ([-2.4, -3, -0.21, -3], [2.4, 3, 0.21, 3])
    agent = agents.Xcs(seed=0, n=200, box_bounds=bounds).learn(env, 500)
    assert agent.system.condition == "interval"
    agent.save(tmp_path / "cartpole.agent")
    back = agents.Xcs.load(tmp_path / "cartpole.agent")
    back.learn(env, 100)  # the loaded agent rebuilds its coder from the bounds it was saved with
    assert back.steps == 600
