"""XCS as a scikit-learn classifier.

::

    from lcsbot.sklearn import XCSClassifier
    clf = XCSClassifier(n=800, n_trials=30_000, random_state=0).fit(X, y)
    clf.score(X_test, y_test), clf.rules_

:class:`XCSClassifier` runs XCS single-step, as Wilson (1995) ran it on the multiplexer:
each training trial is one explore decision on one sample, rewarded 1000 when the action is
the sample's class and 0 otherwise (``reward`` sets the 1000; eps0 = 10 is 0.01 of it). The
classes are the actions. Features that are all 0/1 at the first fit give ternary conditions
over the bits; any other features give interval conditions over the values scaled to
[0, 1] by the minimum and maximum of each feature at the first fit (later values are
clipped to that range). ``condition="ternary"`` or ``"interval"`` forces one.

Every XCS parameter is an estimator parameter, with the name of ``lcsbot lab run --set`` and
the default of :class:`lcsbot.Xcs` (docs/lcs.md, "Parameter keys"): ``n``, ``beta``,
``p_hash``, ``theta_ga``, ``explore`` ... They are checked when fitting, where a bad one
raises ``ValueError`` naming it. The estimator's own: ``n_trials`` (training trials of
``fit``, each on a sample drawn uniformly with replacement), ``reward``, ``condition`` and
``random_state``.

``predict`` takes, for each sample, the action with the highest prediction among the
classifiers matching it (no covering; the population is left as it is); a sample no
classifier matches gets the most frequent training class. ``predict_proba`` is the
prediction array clipped at 0 and normalised (a sample no classifier matches: the training
classes' frequencies); its argmax is ``predict``'s answer. It is a ranking of the classes
by expected reward, not a calibrated probability.

``partial_fit(X, y, classes=...)`` runs one trial on each sample in the order given
(online learning); ``rules_`` is the population as a table (a dict of columns, one row a
macroclassifier: ``condition``, ``action``, ``prediction``, ``error``, ``fitness``,
``numerosity``, ``experience``); ``pandas.DataFrame(clf.rules_)`` shows it.
"""

from __future__ import annotations

import inspect
from typing import Any, Dict, Optional

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from lcsbot import _lcsbot


def _python_value(text: str) -> Any:
    """A config value's text as the Python value it reads as."""
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


#: Every XCS parameter with its default, as the Rust side has it.
XCS_DEFAULTS: Dict[str, Any] = {k: _python_value(v) for k, v in _lcsbot.Xcs(2, 1).config.items()}

#: The estimator's own parameters and their defaults.
OWN_DEFAULTS: Dict[str, Any] = {
    "n_trials": 10_000,
    "reward": 1000.0,
    "condition": "auto",
    "random_state": None,
}


class XCSClassifier(ClassifierMixin, BaseEstimator):
    """XCS single-step as a scikit-learn classifier (see the module's doc). Parameters:
    ``n_trials``, ``reward``, ``condition`` (``"auto"``, ``"ternary"``, ``"interval"``),
    ``random_state``, and every XCS key (``lcsbot.sklearn.XCS_DEFAULTS``)."""

    def __init__(self, **params: Any):
        unknown = sorted(set(params) - set(_DEFAULTS))
        if unknown:
            raise TypeError(f"XCSClassifier got unexpected keyword arguments {unknown}")
        for k, default in _DEFAULTS.items():
            setattr(self, k, params.get(k, default))

    # -- fitting -----------------------------------------------------------------------
    def _new_system(self, n_features: int, ternary: bool, seed: int) -> Any:
        # Only the keys set away from the default, so a named set (`params`) is not undone.
        cfg = {k: getattr(self, k) for k, d in XCS_DEFAULTS.items() if getattr(self, k) != d}
        cond = "ternary" if ternary else "interval"
        return _lcsbot.Xcs(len(self.classes_), n_features, seed=seed, condition=cond, **cfg)

    def _start(self, X: np.ndarray, y: np.ndarray, classes: Any) -> None:
        """Fixes the classes, the condition kind, the scaling and a new system."""
        self.classes_ = np.unique(classes)
        if self.condition not in ("auto", "ternary", "interval"):
            raise ValueError(f"condition = {self.condition!r}: expected \"auto\", \"ternary\" or \"interval\"")
        binary = bool(np.isin(X, (0, 1)).all())
        if self.condition == "ternary" and not binary:
            raise ValueError("condition = \"ternary\": every feature must be 0 or 1")
        self.ternary_ = self.condition == "ternary" or (self.condition == "auto" and binary)
        self.feature_min_ = X.min(axis=0).astype(np.float64)
        self.feature_max_ = X.max(axis=0).astype(np.float64)
        seed = int(check_random_state(self.random_state).randint(0, 2**31 - 1))
        self._rng = np.random.default_rng(seed)
        self._xcs = self._new_system(X.shape[1], self.ternary_, seed)
        self.class_count_ = np.zeros(len(self.classes_), dtype=np.int64)
        self.n_trials_ = 0

    def _inputs(self, X: np.ndarray) -> Any:
        """The rows of ``X`` as the system's inputs."""
        if self.ternary_:
            if not np.isin(X, (0, 1)).all():
                raise ValueError("X: every feature must be 0 or 1 (fitted with ternary conditions)")
            return [row.tobytes() for row in np.asarray(X, dtype=np.uint8)]
        span = self.feature_max_ - self.feature_min_
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(span > 0, (X - self.feature_min_) / span, 0.5)
        return np.clip(unit, 0.0, 1.0).tolist()

    def _labels(self, y: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(self.classes_, y)
        idx = np.clip(idx, 0, len(self.classes_) - 1)
        if not np.array_equal(self.classes_[idx], y):
            unseen = sorted(set(np.asarray(y).tolist()) - set(self.classes_.tolist()))
            raise ValueError(f"y has classes {unseen} not in classes {self.classes_.tolist()}")
        return idx

    def _train(self, X: np.ndarray, y: np.ndarray, order: np.ndarray) -> None:
        labels = self._labels(y)
        self.class_count_ += np.bincount(labels, minlength=len(self.classes_))
        self._xcs.single_step(self._inputs(X), labels.tolist(), order.tolist(), reward=float(self.reward), explore=True)
        self.n_trials_ += len(order)

    def fit(self, X: Any, y: Any) -> "XCSClassifier":
        """Learns from ``n_trials`` trials on samples of ``(X, y)`` drawn uniformly with
        replacement, starting from an empty population."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self._check_trials()
        self._start(X, y, y)
        order = self._rng.integers(0, len(X), size=int(self.n_trials))
        self._train(X, y, order)
        return self

    def partial_fit(self, X: Any, y: Any, classes: Any = None) -> "XCSClassifier":
        """One trial on each sample of ``(X, y)``, in order. The first call needs
        ``classes`` (every class there will be) and fixes the condition kind and the
        scaling; later calls go on learning."""
        first = not hasattr(self, "_xcs")
        X, y = validate_data(self, X, y, dtype=np.float64, reset=first)
        check_classification_targets(y)
        if first:
            if classes is None:
                raise ValueError("classes must be passed on the first call to partial_fit")
            self._start(X, y, classes)
        elif classes is not None and not np.array_equal(np.unique(classes), self.classes_):
            raise ValueError(f"classes = {classes!r} differ from the first call's {self.classes_.tolist()}")
        self._train(X, y, np.arange(len(X)))
        return self

    def _check_trials(self) -> None:
        n = self.n_trials
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_trials = {n!r}: expected a whole number >= 1")

    # -- predicting --------------------------------------------------------------------
    def predict_proba(self, X: Any) -> np.ndarray:
        """Per sample and class: the prediction array clipped at 0 and normalised (the
        training classes' frequencies where no classifier matches)."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        k = len(self.classes_)
        values = np.zeros((len(X), k))
        for i, d in enumerate(self._xcs.action_values_many(self._inputs(X))):
            for a, v in d.items():
                values[i, a] = max(v, 0.0)
        total = values.sum(axis=1, keepdims=True)
        prior = (self.class_count_ + 1e-12) / (self.class_count_ + 1e-12).sum()
        return np.where(total > 0, values / np.where(total > 0, total, 1.0), prior)

    def predict(self, X: Any) -> np.ndarray:
        """The class of the highest prediction for each sample (``predict_proba``'s argmax)."""
        proba = self.predict_proba(X)
        return self.classes_[np.argmax(proba, axis=1)]

    # -- the rules ---------------------------------------------------------------------
    @property
    def rules_(self) -> Dict[str, Any]:
        """The population, one row a macroclassifier, most numerous first: ``condition``
        (text: ternary ``01#`` over the features; interval: ``lo..hi`` per feature in the
        features' own units, ``*`` where it spans the whole range), ``action`` (the class),
        ``prediction``, ``error``, ``fitness``, ``numerosity``, ``experience``."""
        check_is_fitted(self)
        pop = self._xcs.population()
        pop.sort(key=lambda c: (-c["n"], -c["F"]))
        return {
            "condition": [self._condition_text(c) for c in pop],
            "action": np.asarray([self.classes_[c["action"]] for c in pop]),
            "prediction": np.asarray([c["p"] for c in pop]),
            "error": np.asarray([c["eps"] for c in pop]),
            "fitness": np.asarray([c["F"] for c in pop]),
            "numerosity": np.asarray([c["n"] for c in pop], dtype=np.int64),
            "experience": np.asarray([c["exp"] for c in pop], dtype=np.int64),
        }

    def _condition_text(self, c: Dict[str, Any]) -> str:
        if self.ternary_:
            return c["condition"]
        parts = []
        for j, (lo, hi) in enumerate(c["bounds"]):
            if lo <= 0.0 and hi >= 1.0:
                parts.append("*")
                continue
            span = self.feature_max_[j] - self.feature_min_[j]
            a = self.feature_min_[j] + max(lo, 0.0) * span
            b = self.feature_min_[j] + min(hi, 1.0) * span
            parts.append(f"{a:.4g}..{b:.4g}")
        return " ".join(parts)

    # -- pickling: the system through its saved state ------------------------------------
    def __getstate__(self) -> Dict[str, Any]:
        state = self.__dict__.copy()
        if "_xcs" in state:
            state["_xcs"] = state["_xcs"].to_bytes()
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        if "_xcs" in state:
            state = dict(state, _xcs=_lcsbot.Xcs.from_bytes(state["_xcs"]))
        self.__dict__.update(state)


_DEFAULTS: Dict[str, Any] = {**OWN_DEFAULTS, **XCS_DEFAULTS}

# scikit-learn reads an estimator's parameters from its __init__ signature: every key above,
# keyword-only, with its default.
XCSClassifier.__init__.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    + [inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=v) for k, v in _DEFAULTS.items()]
)

__all__ = ["XCSClassifier", "XCS_DEFAULTS", "OWN_DEFAULTS"]
