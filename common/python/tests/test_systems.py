"""The four systems through Python: construction, configs, step protocols, populations,
save/load, and errors for bad input."""

import math

import numpy as np
import pytest

import lcsbot


def run_woods1(xcs, env, trials, seed):
    """Alternating explore/exploit trials, as the lab's grid engine runs XCS; returns the
    steps of every exploit trial."""
    exploit_steps = []
    obs = None
    for t in range(trials):
        explore = t % 2 == 0
        obs = env.reset(seed if t == 0 else None)
        xcs.start_trial()
        steps = 0
        while True:
            a = xcs.decide(obs, explore)
            obs, r, terminated, truncated, _ = env.step(a)
            steps += 1
            if terminated:
                xcs.reward(r, True)
                break
            if truncated:
                xcs.end_trial(r)
                break
            xcs.reward(r, False)
        if not explore:
            exploit_steps.append(steps)
    return exploit_steps


def test_xcs_reaches_the_optimum_on_woods1():
    env = lcsbot.GridWorld("woods1")
    opt = env.optimum()["steps_mean"]
    assert opt == pytest.approx(27 / 16)
    xcs = lcsbot.Xcs(8, env.perception_len, seed=3, n=800, explore="random")
    steps = run_woods1(xcs, env, 4000, seed=3)
    last = float(np.mean(steps[-200:]))
    # The lab's xcs-woods1 reaches 1.72 against 1.69; allow a little for 200 trials' noise.
    assert last <= opt * 1.1, (last, opt)
    st = xcs.stats()
    assert 0 < st["micro_size"] <= 800
    assert xcs.time > 0


def test_same_seed_same_run_and_save_load_round_trip(tmp_path):
    env = lcsbot.GridWorld("woods1")
    a = lcsbot.Xcs(8, env.perception_len, seed=5, n=400)
    b = lcsbot.Xcs(8, env.perception_len, seed=5, n=400)
    sa = run_woods1(a, lcsbot.GridWorld("woods1"), 300, seed=1)
    sb = run_woods1(b, lcsbot.GridWorld("woods1"), 300, seed=1)
    assert sa == sb
    assert a.population() == b.population()

    path = tmp_path / "xcs.state"
    a.save(str(path))
    c = lcsbot.Xcs.load(str(path))
    assert c.population() == a.population()
    assert c.config == a.config
    # Both go on identically.
    assert run_woods1(a, lcsbot.GridWorld("woods1"), 50, seed=9) == run_woods1(
        c, lcsbot.GridWorld("woods1"), 50, seed=9
    )


def test_corrupt_and_missing_state_files_raise_naming_the_file(tmp_path):
    p = tmp_path / "bad.state"
    p.write_bytes(b"not a state")
    with pytest.raises(ValueError, match="bad.state"):
        lcsbot.Xcs.load(str(p))
    with pytest.raises(OSError, match="missing.state"):
        lcsbot.Xcs.load(str(tmp_path / "missing.state"))
    x = lcsbot.Xcs(2, 3, seed=0, n=50)
    good = tmp_path / "good.state"
    x.save(str(good))
    data = good.read_bytes()
    good.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="good.state"):
        lcsbot.Xcs.load(str(good))


def test_bad_keys_values_types_and_shapes_raise_value_error():
    with pytest.raises(ValueError, match="no_such_key"):
        lcsbot.Xcs(2, 3, no_such_key=1)
    with pytest.raises(ValueError, match="beta"):
        lcsbot.Xcs(2, 3, beta=7.0)
    with pytest.raises(ValueError, match="beta"):
        lcsbot.Xcs(2, 3, beta="fast")
    with pytest.raises(ValueError, match="no-such-set"):
        lcsbot.Xcs(2, 3, params="no-such-set")
    with pytest.raises(ValueError, match="condition"):
        lcsbot.Xcs(2, 3, condition="fuzzy")
    x = lcsbot.Xcs(2, 3, seed=0, n=50)
    with pytest.raises(ValueError, match="3"):
        x.decide([0, 1], True)
    with pytest.raises(ValueError, match=r"state\[1\]"):
        x.decide([0, 5, 1], True)
    with pytest.raises(ValueError):
        x.decide("01x", True)
    with pytest.raises(ValueError, match="mode"):
        x.decide("010", True, mode="sideways")
    with pytest.raises(RuntimeError, match="reward"):
        x.reward(1.0, True)
    t = lcsbot.Xtcs(3, 2, seed=0)
    with pytest.raises(ValueError):
        t.start_trial(0.0)
        t.start_action([0.5, 1.5], 0.0)
    with pytest.raises(ValueError, match="string"):
        t.start_action("0.5", 0.0)


def test_params_set_and_keyword_values_as_set_takes_them():
    x = lcsbot.Xcs(8, 16, params="thesis-table", nu=5, gradient=True)
    assert x.config["params"] == "thesis-table"
    assert float(x.config["nu"]) == 5.0
    assert x.config["gradient"] == "true"
    # The set's own values hold where no key overrides them.
    assert float(lcsbot.Xcs(8, 16, params="thesis-table").config["nu"]) == 0.1


def test_zcs_steps_and_population_arrays():
    env = lcsbot.GridWorld("woods1")
    L = env.perception_len
    z = lcsbot.Zcs(8, L, seed=2, n=400)
    obs = env.reset(1)
    z.start_trial()
    for _ in range(20):
        a = z.decide(obs, True)
        obs, r, term, trunc, _ = env.step(a)
        rec = z.reward(r, term or trunc)
        if term or trunc:
            assert rec is not None and rec["steps"] >= 1
            obs = env.reset()
            z.start_trial()
    arr = z.population_arrays()
    n = len(z.population())
    assert arr["condition"].shape == (n, L) and arr["condition"].dtype == np.int8
    assert set(np.unique(arr["condition"])) <= {-1, 0, 1}
    assert arr["strength"].shape == (n,) and arr["action"].dtype == np.int64
    assert z.population()[0]["condition"].count("#") == int((arr["condition"][0] == -1).sum())


def drive_temporal(sys, trials, seed):
    """A toy continuous task: the sample drifts; reward when it passes 0.9."""
    rng = np.random.default_rng(seed)
    ends = []
    for trial in range(trials):
        t = 0.0
        sys.start_trial(t)
        x = [0.3, float(rng.uniform(0.2, 0.4))]
        a = sys.start_action(x, t, explore=trial % 2 == 0)
        while True:
            t += 0.05
            x = [min(1.0, x[0] + (0.02 if a == 1 else 0.005)), x[1]]
            if x[0] >= 0.9 or t > 10:
                kind = "reward" if x[0] >= 0.9 else "timeout"
                ends.append(sys.event(kind, t, 1000.0 if kind == "reward" else None))
                break
            d = sys.offer(x, t)
            if d != "continue":
                a = sys.start_action(x, t, explore=trial % 2 == 0)
    return ends


@pytest.mark.parametrize("cls", [lcsbot.Tcs, lcsbot.Xtcs])
def test_temporal_systems_run_the_drop_decision_cycle(cls, tmp_path):
    s = cls(3, 2, seed=4)
    assert s.condition == "interval"
    ends = drive_temporal(s, 30, seed=1)
    assert set(ends) <= {"reward", "timeout"}
    assert "reward" in ends
    assert not s.action_running
    rec = s.last_trial()
    assert rec is not None and rec["end"] in ("reward", "timeout") and rec["duration"] > 0
    arr = s.population_arrays()
    n = len(s.population())
    assert arr["condition"].shape == (n, 2, 2)
    assert np.all(arr["condition"][:, :, 0] <= arr["condition"][:, :, 1])
    p = tmp_path / "t.state"
    s.save(str(p))
    r = cls.load(str(p))
    assert r.population() == s.population()
    assert drive_temporal(r, 5, seed=2) == drive_temporal(s, 5, seed=2)
    with pytest.raises(ValueError, match="kind"):
        s.event("earthquake", 100.0)
    with pytest.raises(ValueError, match="needs r"):
        s.event("reward", 100.0)


def test_xtcs_population_dicts_carry_the_accuracy_figures():
    s = lcsbot.Xtcs(3, 2, seed=4)
    drive_temporal(s, 5, seed=3)
    c = s.population()[0]
    assert set(c) >= {"condition", "bounds", "action", "p", "eps", "F", "exp", "n"}
    assert all(len(b) == 2 and b[0] <= b[1] for b in c["bounds"])
    assert math.isfinite(c["p"])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: lcsbot.Xcs(-1, 3), "n_actions"),
        (lambda: lcsbot.Xcs(2, "three"), "input_len"),
        (lambda: lcsbot.Xcs(2, 3, seed=-5), "seed"),
        (lambda: lcsbot.Xcs(2, 3, seed=True), "seed"),
        (lambda: lcsbot.Xcs(2, 3, condition=7), "condition"),
        (lambda: lcsbot.Xcs(2, 3).decide([0, 1, 0], "yes"), "explore"),
        (lambda: lcsbot.Xcs(2, 3).decide([0, 1, 0], True, mode=3), "mode"),
        (lambda: lcsbot.Xtcs(3, 2).start_trial("now"), "t"),
        (lambda: lcsbot.Xtcs(3, 2).start_trial(float("nan")), "t"),
        (lambda: lcsbot.GridWorld("woods1", step_limit=-1), "step_limit"),
        (lambda: lcsbot.GridWorld("woods1").step("N"), "action"),
        (lambda: lcsbot.Pen("xtcs-one", seed=-1), "seed"),
    ],
)
def test_a_wrong_type_or_range_names_the_parameter(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()


def test_protocol_misuse_is_a_runtime_error_not_a_crash():
    x = lcsbot.Xcs(2, 3)
    x.decide("010", True)
    with pytest.raises(RuntimeError):
        x.decide("010", True)
    with pytest.raises(ValueError, match="non-finite"):
        x.reward(float("nan"), True)
    t = lcsbot.Xtcs(3, 2)
    with pytest.raises(RuntimeError, match="no trial"):
        t.start_action([0.5, 0.5], 0.0)
    t.start_trial(0.0)
    t.start_action([0.5, 0.5], 0.0)
    with pytest.raises(RuntimeError, match="before"):
        t.offer([0.5, 0.5], -1.0)


def test_paths_floats_and_numpy_inputs_are_accepted(tmp_path):
    x = lcsbot.Xcs(2, 3, seed=1, n=50)
    a = x.decide(np.array([0, 1, 0], dtype=np.int8), True)
    x.reward(0.0, True)
    b = x.decide([0.0, 1.0, 0.0], True)
    x.reward(0.0, True)
    assert a in (0, 1) and b in (0, 1)
    with pytest.raises(ValueError, match=r"state\[1\]"):
        x.decide([0.0, 0.5, 1.0], True)
    with pytest.raises(ValueError, match="bit input"):
        x.decide(np.array([0, 2, 1], dtype=np.uint8), True)
    p = tmp_path / "x.state"  # a pathlib.Path
    x.save(p)
    assert lcsbot.Xcs.load(p).population() == x.population()
    with pytest.raises(ValueError, match="runs"):
        lcsbot.lab.run("xcs-woods1", runs=-1)
    with pytest.raises(ValueError, match="threads"):
        lcsbot.lab.run("xcs-woods1", runs=1, threads=0)
