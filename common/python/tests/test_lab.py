"""The lab from Python: listing, a short run returning its summary, bad input."""

import json

import pytest

import lcsbot


def test_list_names_every_experiment():
    names = {e["name"] for e in lcsbot.lab.list()}
    assert {"xcs-woods1", "xtcs-two", "zcs-woods1e-t1"} <= names
    assert all(e["system"] and e["description"] for e in lcsbot.lab.list())


def test_run_returns_the_summary_and_writes_the_folder(tmp_path):
    out = tmp_path / "w1"
    s = lcsbot.lab.run("xcs-woods1", runs=1, set={"trials": 200, "n": 400}, out=out, threads=1)
    on_disk = json.loads((out / "summary.json").read_text())
    assert s == on_disk
    assert (out / "params.json").exists()
    # Without a folder: a temporary one, the same summary for the same request.
    s2 = lcsbot.lab.run("xcs-woods1", runs=1, set={"trials": 200, "n": 400}, threads=1)
    drop = lambda d: {k: v for k, v in d.items() if "wall" not in k and "per_s" not in k}
    assert drop(s2.get("final", {})) == drop(s.get("final", {}))


def test_bad_name_key_and_value_raise_value_error():
    with pytest.raises(ValueError, match="no-such"):
        lcsbot.lab.run("no-such-experiment")
    with pytest.raises(ValueError, match="bogus"):
        lcsbot.lab.run("xcs-woods1", runs=1, set={"bogus": 1})
    with pytest.raises(ValueError, match="runs"):
        lcsbot.lab.run("xcs-woods1", runs=0)
