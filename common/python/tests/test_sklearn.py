"""lcsbot.sklearn.XCSClassifier: scikit-learn's estimator checks, the multiplexers, real
features, GridSearchCV and Pipeline, partial_fit, the rules table, pickling, parameters."""

import itertools
import pickle

import numpy as np
import pytest

pytest.importorskip("sklearn")

from sklearn.datasets import load_iris  # noqa: E402
from sklearn.model_selection import GridSearchCV, train_test_split  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from sklearn.utils.estimator_checks import check_estimator  # noqa: E402

import lcsbot  # noqa: E402
from lcsbot.sklearn import XCS_DEFAULTS, XCSClassifier  # noqa: E402


def multiplexer(k):
    X = np.array(list(itertools.product([0, 1], repeat=k + 2**k)))
    address = X[:, :k].dot(1 << np.arange(k - 1, -1, -1))
    return X, X[np.arange(len(X)), k + address]


def test_check_estimator_passes_every_check():
    results = check_estimator(XCSClassifier(n=200, n_trials=3000, random_state=0), on_skip=None)
    failed = [r["check_name"] for r in results if r["status"] == "failed"]
    assert not failed
    assert sum(r["status"] == "passed" for r in results) >= 50


def test_the_6_and_11_multiplexers_are_learnt_exactly():
    X, y = multiplexer(2)
    clf = XCSClassifier(n=400, n_trials=10_000, random_state=0).fit(X, y)
    assert clf.ternary_ and clf.score(X, y) == 1.0
    X, y = multiplexer(3)
    clf = XCSClassifier(n=800, n_trials=30_000, random_state=0).fit(X, y)
    assert clf.score(X, y) == 1.0
    proba = clf.predict_proba(X)
    assert np.allclose(proba.sum(axis=1), 1.0) and np.array_equal(clf.classes_[proba.argmax(axis=1)], clf.predict(X))


def test_rules_are_a_table_most_numerous_first():
    X, y = multiplexer(2)
    clf = XCSClassifier(n=400, n_trials=10_000, random_state=0).fit(X, y)
    rules = clf.rules_
    assert list(rules) == ["condition", "action", "prediction", "error", "fitness", "numerosity", "experience"]
    assert len({len(v) for v in rules.values()}) == 1
    assert list(rules["numerosity"]) == sorted(rules["numerosity"], reverse=True)
    assert rules["numerosity"].sum() <= 400
    # The most numerous rules are the multiplexer's maximally general, accurate ones: two
    # address bits, the one data bit they select, five '#'s in all ... and all right.
    top = rules["condition"][0]
    assert top.count("#") == 3 and rules["error"][0] < 10
    assert rules["prediction"][0] in (pytest.approx(0, abs=50), pytest.approx(1000, abs=50))


def test_real_features_use_interval_conditions_in_a_pipeline_and_gridsearch():
    X, y = load_iris(return_X_y=True)
    Xtr, Xte, ytr, yte = train_test_split(X, y, test_size=0.3, random_state=0, stratify=y)
    clf = XCSClassifier(n=1000, n_trials=50_000, random_state=0).fit(Xtr, ytr)
    assert not clf.ternary_ and clf.score(Xte, yte) > 0.85
    assert all(".." in c or "*" in c for c in clf.rules_["condition"][:5])
    pipe = make_pipeline(StandardScaler(), XCSClassifier(n=1000, n_trials=50_000, random_state=0))
    assert pipe.fit(Xtr, ytr).score(Xte, yte) > 0.85
    X6, y6 = multiplexer(2)
    search = GridSearchCV(XCSClassifier(n_trials=4000, random_state=0), {"n": [20, 400]}, cv=2).fit(X6, y6)
    assert search.best_params_ == {"n": 400}
    assert search.cv_results_["mean_test_score"][0] < search.cv_results_["mean_test_score"][1]


def test_partial_fit_learns_online():
    X, y = multiplexer(2)
    rng = np.random.default_rng(0)
    clf = XCSClassifier(n=400, random_state=0)
    with pytest.raises(ValueError, match="classes"):
        clf.partial_fit(X[:10], y[:10])
    scores = []
    for _ in range(40):
        i = rng.integers(0, len(X), size=250)
        clf.partial_fit(X[i], y[i], classes=[0, 1])
        scores.append(clf.score(X, y))
    assert clf.n_trials_ == 10_000 and scores[-1] == 1.0 and scores[0] < 1.0
    with pytest.raises(ValueError, match="features"):
        clf.partial_fit(X[:, :5], y)


def test_pickling_keeps_the_population():
    X, y = multiplexer(2)
    clf = XCSClassifier(n=400, n_trials=5000, random_state=0).fit(X, y)
    back = pickle.loads(pickle.dumps(clf))
    assert back._xcs.population() == clf._xcs.population()
    assert np.array_equal(back.predict_proba(X), clf.predict_proba(X))


def test_parameters_are_the_xcs_keys_with_their_defaults_checked_at_fit():
    params = XCSClassifier().get_params()
    assert set(XCS_DEFAULTS) <= set(params)
    cfg = lcsbot.Xcs(2, 1).config
    for k, v in XCS_DEFAULTS.items():
        text = ("true" if v else "false") if isinstance(v, bool) else str(v)
        assert text == cfg[k] or float(text) == float(cfg[k]), k
    X, y = multiplexer(2)
    clf = XCSClassifier(n_trials=100).set_params(n=123, beta=0.3, params="thesis-table").fit(X, y)
    assert (clf._xcs.config["n"], clf._xcs.config["beta"], clf._xcs.config["nu"]) == ("123", "0.3", "0.1")
    with pytest.raises(ValueError, match="beta"):
        XCSClassifier(beta=7, n_trials=10).fit(X, y)
    with pytest.raises(ValueError, match="n_trials"):
        XCSClassifier(n_trials=0).fit(X, y)
    with pytest.raises(TypeError, match="bogus"):
        XCSClassifier(bogus=1)
