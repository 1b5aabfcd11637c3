//! The four classifier systems as Python classes.
//!
//! Each class holds one system over ternary or interval conditions (chosen at construction:
//! `condition="ternary"` for bit inputs, `"interval"` for reals in [0, 1]). Configs come
//! from keyword arguments with the names and validation of `--set` (`params=NAME` applied
//! first, as the lab does).
use crate::args;
use lcs::{
    BitInput, Condition, ConfigError, Decision, EndReason, Event, Interval, LcsError, Learner, Mode, Persist,
    StepLearner, SystemConfig, TemporalLearner, Ternary, TrialRecord,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyList, PyString};

/// An `LcsError` as the Python exception a caller expects: bad values → `ValueError`,
/// calls out of the step protocol's order → `RuntimeError`.
pub fn lcs_err(e: LcsError) -> PyErr {
    match e {
        LcsError::InputLength { .. } | LcsError::BadInput(_) | LcsError::NotFinite(_) | LcsError::BadArgument(_) => {
            PyValueError::new_err(e.to_string())
        }
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

fn cfg_err(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A Python value as the text `--set` would take: booleans as `true`/`false`, everything
/// else as `str()` gives it.
pub fn value_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(if b.is_true() { "true" } else { "false" }.to_string());
    }
    Ok(v.str()?.to_string())
}

/// A config from keyword arguments through the settings engine
/// ([`SystemConfig::from_items`]): `params` first, then every other key in order, then
/// validation. A bad key or value raises `ValueError` naming it.
pub fn config_from<C: SystemConfig>(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<C> {
    let mut items: Vec<(String, String)> = Vec::new();
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            items.push((k.extract()?, value_text(&v)?));
        }
    }
    C::from_items(&items).map_err(cfg_err)
}

/// The config as a dict of text values, key by key.
fn config_dict<'py, C: SystemConfig>(py: Python<'py>, cfg: &C) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for k in C::keys() {
        d.set_item(*k, cfg.get_key(k).unwrap_or_default())?;
    }
    Ok(d)
}

/// A bit input from a string of 0/1, bytes of 0/1 (as `GridWorld` returns them) or a
/// sequence of 0/1 (ints, bools, numpy scalars).
pub fn bit_input(x: &Bound<'_, PyAny>) -> PyResult<BitInput> {
    if let Ok(s) = x.cast::<PyString>() {
        let s = s.to_cow()?;
        return BitInput::parse(&s).map_err(|e| PyValueError::new_err(format!("state: {e}")));
    }
    if let Ok(b) = x.cast::<PyBytes>() {
        let mut bits = Vec::with_capacity(b.as_bytes().len());
        for (i, &v) in b.as_bytes().iter().enumerate() {
            match v {
                0 | 1 => bits.push(v == 1),
                _ => return Err(PyValueError::new_err(format!("state[{i}] = {v}: a bit input takes 0 or 1"))),
            }
        }
        return Ok(BitInput::from_bools(&bits));
    }
    // numpy arrays of one-byte items (int8, uint8, bool): their bytes, without a Python call
    // per element.
    if let Ok(dtype) = x.getattr("dtype") {
        let one_byte = dtype.getattr("itemsize").and_then(|s| s.extract::<usize>()).is_ok_and(|s| s == 1);
        let integral = dtype
            .getattr("kind")
            .and_then(|k| k.extract::<String>())
            .is_ok_and(|k| matches!(k.as_str(), "i" | "u" | "b"));
        if one_byte && integral {
            if let Ok(b) = x.call_method0("tobytes") {
                return bit_input(&b);
            }
        }
    }
    let n = x.len().map_err(|_| PyValueError::new_err("state: expected a string of 0/1 or a sequence of 0/1"))?;
    let mut bits = Vec::with_capacity(n);
    for (i, item) in x.try_iter()?.enumerate() {
        let item = item?;
        let b = match item.extract::<i64>() {
            Ok(0) => false,
            Ok(1) => true,
            Ok(v) => return Err(PyValueError::new_err(format!("state[{i}] = {v}: a bit input takes 0 or 1"))),
            Err(_) => match (item.extract::<bool>(), item.extract::<f64>()) {
                (Ok(b), _) => b,
                (_, Ok(0.0)) => false,
                (_, Ok(1.0)) => true,
                _ => return Err(PyValueError::new_err(format!("state[{i}]: not 0, 1 or a bool"))),
            },
        };
        bits.push(b);
    }
    Ok(BitInput::from_bools(&bits))
}

/// A real input from a sequence of floats.
pub fn real_input(x: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if x.is_instance_of::<PyString>() {
        return Err(PyValueError::new_err("state: expected a sequence of floats, got a string"));
    }
    x.extract::<Vec<f64>>().map_err(|_| PyValueError::new_err("state: expected a sequence of floats in [0, 1]"))
}

fn mode_of(explore: bool, mode: Option<&str>) -> PyResult<Mode> {
    match mode {
        None => Ok(if explore { Mode::Explore } else { Mode::Exploit }),
        Some("explore") => Ok(Mode::Explore),
        Some("exploit") => Ok(Mode::Exploit),
        Some("deterministic") => Ok(Mode::Deterministic),
        Some(other) => Err(PyValueError::new_err(format!(
            "mode = {other:?}: expected \"explore\", \"exploit\" or \"deterministic\""
        ))),
    }
}

/// The mode of a decision from the `explore` flag (default True) and `mode` text.
fn mode_arg(explore: Option<&Bound<'_, PyAny>>, mode: Option<&Bound<'_, PyAny>>) -> PyResult<Mode> {
    let explore = args::opt(explore, "explore", args::flag)?.unwrap_or(true);
    let mode = args::opt(mode, "mode", args::text)?;
    mode_of(explore, mode.as_deref())
}

/// A trial's start time: finite.
fn finite_time(t: &Bound<'_, PyAny>) -> PyResult<f64> {
    let v = args::real(t, "t")?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("t = {v}: expected a finite time")))
    }
}

fn end_name(r: EndReason) -> &'static str {
    match r {
        EndReason::AllDropped => "all-dropped",
        EndReason::DropWon => "drop-won",
        EndReason::Bumper => "bumper",
        EndReason::Reward => "reward",
        EndReason::Timeout => "timeout",
        EndReason::ActionTimeout => "action-timeout",
    }
}

fn trial_dict<'py>(py: Python<'py>, t: &TrialRecord) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", t.index)?;
    d.set_item("mode", format!("{:?}", t.mode).to_ascii_lowercase())?;
    d.set_item("steps", t.steps)?;
    d.set_item("total_reward", t.total_reward)?;
    d.set_item("covers", t.covers)?;
    d.set_item("ga_runs", t.ga_runs)?;
    d.set_item("end", t.end.map(end_name))?;
    d.set_item("duration", t.duration)?;
    Ok(d)
}

fn stats_dict<'py>(py: Python<'py>, s: &lcs::PopStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("macro_size", s.macro_size)?;
    d.set_item("micro_size", s.micro_size)?;
    d.set_item("mean_specificity", s.mean_specificity)?;
    d.set_item("mean_error", s.mean_error)?;
    d.set_item("mean_prediction", s.mean_prediction)?;
    d.set_item("mean_fitness", s.mean_fitness)?;
    d.set_item("mean_experience", s.mean_experience)?;
    Ok(d)
}

/// A condition as plain Python values: a ternary one as a string (`0`, `1`, `#`) and a list
/// of ints (0, 1, -1 for `#`); an interval one as a list of `[lower, upper]` (each pair's
/// bounds sorted: the genome stores them unordered).
pub trait CondView: Condition {
    /// The condition's text, as the population dump prints it.
    fn text(&self) -> String;
    /// The row of the condition array: ints (ternary) or `[lower, upper]` pairs (interval).
    fn row<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>>;
}

impl CondView for Ternary {
    fn text(&self) -> String {
        self.to_string()
    }
    fn row<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<i8> = (0..self.len()).map(|i| self.get(i).map_or(-1, i8::from)).collect();
        Ok(PyList::new(py, v)?.into_any())
    }
}

impl CondView for Interval {
    fn text(&self) -> String {
        self.to_string()
    }
    fn row<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<[f64; 2]> = (0..self.len())
            .map(|i| {
                let (a, b) = self.pair(i);
                [a.min(b), a.max(b)]
            })
            .collect();
        Ok(PyList::new(py, v)?.into_any())
    }
}

/// One classifier as a dict, and its columns for the numpy view.
pub trait ClassifierView {
    /// The classifier as a dict.
    fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>>;
    /// Column names of the numpy view, after `condition` and `action`.
    const COLUMNS: &'static [&'static str];
    /// Values of those columns, in order.
    fn values(&self) -> Vec<f64>;
    /// Condition row and action.
    fn cond_row<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, u32)>;
}

impl<C: CondView> ClassifierView for lcs::XClassifier<C> {
    fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("condition", self.cond.text())?;
        d.set_item("bounds", self.cond.row(py)?)?;
        d.set_item("action", self.action)?;
        d.set_item("p", self.p)?;
        d.set_item("eps", self.eps)?;
        d.set_item("F", self.f)?;
        d.set_item("exp", self.exp)?;
        d.set_item("n", self.n)?;
        d.set_item("ts", self.ts)?;
        d.set_item("as", self.as_size)?;
        Ok(d)
    }
    const COLUMNS: &'static [&'static str] = &["p", "eps", "F", "exp", "n", "ts", "as"];
    fn values(&self) -> Vec<f64> {
        vec![self.p, self.eps, self.f, self.exp as f64, f64::from(self.n), self.ts as f64, self.as_size]
    }
    fn cond_row<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, u32)> {
        Ok((self.cond.row(py)?, self.action))
    }
}

impl<C: CondView> ClassifierView for lcs::ZClassifier<C> {
    fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("condition", self.cond.text())?;
        d.set_item("bounds", self.cond.row(py)?)?;
        d.set_item("action", self.action)?;
        d.set_item("strength", self.s)?;
        Ok(d)
    }
    const COLUMNS: &'static [&'static str] = &["strength"];
    fn values(&self) -> Vec<f64> {
        vec![self.s]
    }
    fn cond_row<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, u32)> {
        Ok((self.cond.row(py)?, self.action))
    }
}

fn population_list<'py, K: ClassifierView>(py: Python<'py>, pop: &[K]) -> PyResult<Bound<'py, PyList>> {
    let l = PyList::empty(py);
    for c in pop {
        l.append(c.dict(py)?)?;
    }
    Ok(l)
}

/// Columns of the population: `condition` (rows), `action`, then the classifier's figures,
/// each a list; the Python package turns them into numpy arrays.
fn population_columns<'py, K: ClassifierView>(py: Python<'py>, pop: &[K]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let conds = PyList::empty(py);
    let mut actions = Vec::with_capacity(pop.len());
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(pop.len()); K::COLUMNS.len()];
    for c in pop {
        let (row, a) = c.cond_row(py)?;
        conds.append(row)?;
        actions.push(a);
        for (col, v) in cols.iter_mut().zip(c.values()) {
            col.push(v);
        }
    }
    d.set_item("condition", conds)?;
    d.set_item("action", actions)?;
    for (name, col) in K::COLUMNS.iter().zip(cols) {
        d.set_item(*name, col)?;
    }
    Ok(d)
}

/// The columns as numpy arrays (numpy imported on first use).
fn numpy_columns<'py>(py: Python<'py>, cols: &Bound<'py, PyDict>, ternary: bool) -> PyResult<Bound<'py, PyDict>> {
    let np = py.import("numpy")?;
    let out = PyDict::new(py);
    for (k, v) in cols.iter() {
        let name: String = k.extract()?;
        let dtype = match name.as_str() {
            "condition" if ternary => "int8",
            "action" => "int64",
            _ => "float64",
        };
        let kw = PyDict::new(py);
        kw.set_item("dtype", dtype)?;
        out.set_item(k, np.call_method("asarray", (v,), Some(&kw))?)?;
    }
    Ok(out)
}

fn save_state<S: Persist>(s: &S, path: &std::path::Path) -> PyResult<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let write = || -> Result<(), String> {
        let mut f = std::fs::File::create(&tmp).map_err(|e| e.to_string())?;
        s.save(&mut f).map_err(|e| e.to_string())?;
        f.sync_all().map_err(|e| e.to_string())?;
        std::fs::rename(&tmp, path).map_err(|e| e.to_string())
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        PyOSError::new_err(format!("cannot save to {}: {e}", path.display()))
    })
}

/// Loads `path` as the ternary or the interval form of a system.
fn load_either<T: Persist, I: Persist>(path: &std::path::Path) -> PyResult<Inner<T, I>> {
    if !path.exists() {
        return Err(PyOSError::new_err(format!("cannot load {}: no such file", path.display())));
    }
    let data = std::fs::read(path).map_err(|e| PyOSError::new_err(format!("cannot load {}: {e}", path.display())))?;
    load_either_bytes(&data, &path.display().to_string())
}

/// Reads a saved state (`what` names where it came from in errors) as the ternary or the
/// interval form of a system.
fn load_either_bytes<T: Persist, I: Persist>(data: &[u8], what: &str) -> PyResult<Inner<T, I>> {
    match T::load(&mut &data[..]) {
        Ok(t) => Ok(Inner::Ternary(t)),
        Err(et) => match I::load(&mut &data[..]) {
            Ok(i) => Ok(Inner::Interval(i)),
            Err(ei) => Err(PyValueError::new_err(format!(
                "cannot load {what}: as ternary conditions: {et}; as interval conditions: {ei}"
            ))),
        },
    }
}

/// What a classifier adds to its action's value in the classifiers matching a state: the
/// accuracy-based systems' fitness-weighted mean prediction (the prediction array), the
/// strength-based systems' summed strength (what their roulette weighs).
pub trait ActionVote {
    /// The condition.
    type Cond: Condition;
    /// The condition and the action.
    fn cond_action(&self) -> (&Self::Cond, usize);
    /// (weight, weighted value) this classifier adds to its action's sums.
    fn vote(&self) -> (f64, f64);
    /// The action's value from its sums.
    fn value(weight: f64, weighted: f64) -> f64;
}

impl<C: Condition> ActionVote for lcs::XClassifier<C> {
    type Cond = C;
    fn cond_action(&self) -> (&C, usize) {
        (&self.cond, self.action as usize)
    }
    fn vote(&self) -> (f64, f64) {
        (self.f, self.p * self.f)
    }
    fn value(weight: f64, weighted: f64) -> f64 {
        if weight > 0.0 {
            weighted / weight
        } else {
            0.0
        }
    }
}

impl<C: Condition> ActionVote for lcs::ZClassifier<C> {
    type Cond = C;
    fn cond_action(&self) -> (&C, usize) {
        (&self.cond, self.action as usize)
    }
    fn vote(&self) -> (f64, f64) {
        (1.0, self.s)
    }
    fn value(_: f64, weighted: f64) -> f64 {
        weighted
    }
}

/// The value of each action advocated by the classifiers of `pop` matching `x`, without
/// covering or touching the system: action → value.
fn action_values_of<'py, K: ActionVote>(
    py: Python<'py>,
    pop: &[K],
    x: &<K::Cond as Condition>::Input,
) -> PyResult<Bound<'py, PyDict>> {
    let mut sums: std::collections::BTreeMap<usize, (f64, f64)> = Default::default();
    for cl in pop {
        let (cond, a) = cl.cond_action();
        if cond.matches(x) {
            let (w, wv) = cl.vote();
            let e = sums.entry(a).or_insert((0.0, 0.0));
            e.0 += w;
            e.1 += wv;
        }
    }
    let d = PyDict::new(py);
    for (a, (w, wv)) in sums {
        d.set_item(a, K::value(w, wv))?;
    }
    Ok(d)
}

/// The states of a sequence, each as `convert` reads one, naming the row of a bad one.
fn rows<T>(states: &Bound<'_, PyAny>, convert: fn(&Bound<'_, PyAny>) -> PyResult<T>) -> PyResult<Vec<T>> {
    let mut out = Vec::new();
    for (i, row) in states.try_iter()?.enumerate() {
        out.push(convert(&row?).map_err(|e| PyValueError::new_err(format!("states[{i}]: {e}")))?);
    }
    Ok(out)
}

/// Single-step trials (classification): for each index `i` of `order`, one trial of one
/// decision on `xs[i]` in mode `m`, rewarded `r` when the action is `labels[i]`, else 0.
/// Returns how many decisions were correct.
fn single_step_run<L, X>(s: &mut L, xs: &[X], labels: &[usize], order: &[usize], r: f64, m: Mode) -> PyResult<usize>
where
    L: StepLearner,
    X: std::borrow::Borrow<<L::Cond as Condition>::Input>,
{
    if labels.len() != xs.len() {
        return Err(PyValueError::new_err(format!("labels: {} of them for {} states", labels.len(), xs.len())));
    }
    if let Some(&bad) = order.iter().find(|&&i| i >= xs.len()) {
        return Err(PyValueError::new_err(format!("order: index {bad} out of range for {} states", xs.len())));
    }
    let mut correct = 0;
    for &i in order {
        s.start_trial();
        let a = s.decide(xs[i].borrow(), m).map_err(lcs_err)?;
        let hit = a == labels[i];
        correct += usize::from(hit);
        s.reward(if hit { r } else { 0.0 }, true).map_err(lcs_err)?;
    }
    Ok(correct)
}

/// One system over either condition kind.
pub enum Inner<T, I> {
    /// Ternary conditions over bit inputs.
    Ternary(T),
    /// Interval conditions over reals.
    Interval(I),
}

/// Runs `$body` with `$s` bound to the system whichever its condition kind.
macro_rules! with_sys {
    ($inner:expr, $s:ident => $body:expr) => {
        match $inner {
            Inner::Ternary($s) => $body,
            Inner::Interval($s) => $body,
        }
    };
}

/// Runs `$t` on a ternary system with the input converted from `$x` as bits, `$i` on an
/// interval one with it converted as reals.
macro_rules! with_input {
    ($inner:expr, $x:expr, $s:ident, $xi:ident => $body:expr) => {
        match $inner {
            Inner::Ternary($s) => {
                let $xi = bit_input($x)?;
                let $xi = &$xi;
                $body
            }
            Inner::Interval($s) => {
                let $xi = real_input($x)?;
                let $xi = $xi.as_slice();
                $body
            }
        }
    };
}

fn condition_kind(condition: &str) -> PyResult<bool> {
    match condition {
        "ternary" => Ok(true),
        "interval" => Ok(false),
        other => Err(PyValueError::new_err(format!("condition = {other:?}: expected \"ternary\" or \"interval\""))),
    }
}

/// A Python class over one system of `lcs`: construction, config, population, save/load,
/// and the methods of its step protocol (`$extra`).
macro_rules! system_class {
    (
        $(#[doc = $doc:literal])+
        $py:ident, $pyname:literal, $sys:ident, $cfg:ty, $default_cond:literal, $methods:ident
    ) => {
        $(#[doc = $doc])+
        #[pyclass(name = $pyname, module = "lcsbot._lcsbot", subclass)]
        pub struct $py {
            inner: Inner<lcs::$sys<Ternary>, lcs::$sys<Interval>>,
        }

        #[pymethods]
        impl $py {
            #[new]
            #[pyo3(signature = (n_actions, input_len, seed = None, condition = None, **config))]
            fn new(
                n_actions: &Bound<'_, PyAny>,
                input_len: &Bound<'_, PyAny>,
                seed: Option<&Bound<'_, PyAny>>,
                condition: Option<&Bound<'_, PyAny>>,
                config: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                let n_actions = args::size(n_actions, "n_actions")?;
                let input_len = args::size(input_len, "input_len")?;
                let seed = args::opt(seed, "seed", args::count)?.unwrap_or(0);
                let condition = args::opt(condition, "condition", args::text)?;
                let cfg: $cfg = config_from(config)?;
                let inner = if condition_kind(condition.as_deref().unwrap_or($default_cond))? {
                    Inner::Ternary(lcs::$sys::<Ternary>::new(cfg, n_actions, input_len, seed).map_err(cfg_err)?)
                } else {
                    Inner::Interval(lcs::$sys::<Interval>::new(cfg, n_actions, input_len, seed).map_err(cfg_err)?)
                };
                Ok(Self { inner })
            }

            /// `"ternary"` or `"interval"`.
            #[getter]
            fn condition(&self) -> &'static str {
                match self.inner {
                    Inner::Ternary(_) => "ternary",
                    Inner::Interval(_) => "interval",
                }
            }

            /// The configuration, key → value as text (the form `--set` takes).
            #[getter]
            fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                with_sys!(&self.inner, s => config_dict(py, s.config()))
            }

            /// Learning-time counter.
            #[getter]
            fn time(&self) -> u64 {
                with_sys!(&self.inner, s => s.time())
            }

            /// Population statistics.
            fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                with_sys!(&self.inner, s => stats_dict(py, &s.stats()))
            }

            /// The last finished trial, or None.
            fn last_trial<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
                with_sys!(&self.inner, s => s.last_trial().map(|t| trial_dict(py, t)).transpose())
            }

            /// The population, one dict a classifier.
            fn population<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
                with_sys!(&self.inner, s => population_list(py, s.population()))
            }

            /// The population by columns (lists), for the numpy view.
            fn population_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                with_sys!(&self.inner, s => population_columns(py, s.population()))
            }

            /// The population as numpy arrays: `condition` (ternary: int8 rows of 0, 1 and
            /// -1 for `#`; interval: float rows of `[lower, upper]` pairs), `action`, and
            /// the classifier's figures (XCS family: p, eps, F, exp, n, ts, as; ZCS family:
            /// strength).
            fn population_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let cols = with_sys!(&self.inner, s => population_columns(py, s.population()))?;
                numpy_columns(py, &cols, self.condition() == "ternary")
            }

            /// The population as text, one classifier a line.
            fn dump(&self) -> String {
                with_sys!(&self.inner, s => s.dump())
            }

            /// Writes the whole state (population, counters, random stream) to `path`:
            /// a temporary file, fsync, rename.
            fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
                with_sys!(&self.inner, s => save_state(s, &path))
            }

            /// Reads a state written by `save`; the loaded system goes on exactly as the
            /// saved one would have.
            #[staticmethod]
            fn load(path: std::path::PathBuf) -> PyResult<Self> {
                Ok(Self { inner: load_either(&path)? })
            }

            /// The whole state as bytes (what `save` writes to a file).
            fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
                let mut v = Vec::new();
                with_sys!(&self.inner, s => s.save(&mut v))
                    .map_err(|e| PyRuntimeError::new_err(format!("cannot save the state: {e}")))?;
                Ok(PyBytes::new(py, &v))
            }

            /// A system from bytes written by `to_bytes`.
            #[staticmethod]
            fn from_bytes(data: &[u8]) -> PyResult<Self> {
                Ok(Self { inner: load_either_bytes(data, "the bytes")? })
            }

            /// The value of each action the classifiers matching `state` advocate (XCS,
            /// X-TCS: the prediction array's fitness-weighted mean prediction; ZCS, TCS:
            /// the summed strength), as {action: value}; actions no classifier advocates
            /// are absent. Reads the population only: no covering, no random draw.
            fn action_values<'py>(&self, py: Python<'py>, state: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
                with_input!(&self.inner, state, s, x => action_values_of(py, s.population(), x))
            }

            /// `action_values` of each state of a sequence, as a list of dicts.
            fn action_values_many<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
                let out = PyList::empty(py);
                match &self.inner {
                    Inner::Ternary(s) => {
                        for x in rows(states, bit_input)? {
                            out.append(action_values_of(py, s.population(), &x)?)?;
                        }
                    }
                    Inner::Interval(s) => {
                        for x in rows(states, real_input)? {
                            out.append(action_values_of(py, s.population(), &x[..])?)?;
                        }
                    }
                }
                Ok(out)
            }

            fn __repr__(&self) -> String {
                let (kind, st) = with_sys!(&self.inner, s => (self.condition(), s.stats()));
                format!("{}(condition={kind:?}, classifiers={}, numerosity={})", $pyname, st.macro_size, st.micro_size)
            }

        }

        $methods!($py);
    };
}

/// The step protocol of ZCS and XCS, as a second `#[pymethods]` block of `$py`.
macro_rules! step_methods {
    ($py:ident) => {
        #[pymethods]
        impl $py {
        /// Begins a trial: forgets [A]-1 and any pending decision.
        fn start_trial(&mut self) {
            with_sys!(&mut self.inner, s => s.start_trial())
        }

        /// Forms [M] (covering as needed), chooses an action, forms [A] and reinforces
        /// [A]-1. `explore` picks the config's explore policy (learning, GA) or the best
        /// action (exploit); `mode` ("explore", "exploit", "deterministic") overrides it.
        #[pyo3(signature = (state, explore = None, mode = None))]
        fn decide(
            &mut self,
            state: &Bound<'_, PyAny>,
            explore: Option<&Bound<'_, PyAny>>,
            mode: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<usize> {
            let m = mode_arg(explore, mode)?;
            with_input!(&mut self.inner, state, s, x => s.decide(x, m).map_err(lcs_err))
        }

        /// The reward of the last decision; `terminal` closes the trial. Returns the
        /// finished trial's record (a dict) when it closes one, else None.
        #[pyo3(signature = (r, terminal = None))]
        fn reward<'py>(
            &mut self,
            py: Python<'py>,
            r: &Bound<'py, PyAny>,
            terminal: Option<&Bound<'py, PyAny>>,
        ) -> PyResult<Option<Bound<'py, PyDict>>> {
            let r = args::real(r, "r")?;
            let terminal = args::opt(terminal, "terminal", args::flag)?.unwrap_or(false);
            let out = with_sys!(&mut self.inner, s => s.reward(r, terminal).map_err(lcs_err)?);
            out.trial.map(|t| trial_dict(py, &t)).transpose()
        }

        /// Single-step trials over labelled states (classification, Wilson's multiplexer
        /// protocol): for each index `i` of `order`, a trial of one decision on
        /// `states[i]` (mode as in `decide`), rewarded `reward` (default 1000) when the
        /// action is `labels[i]`, else 0. Returns how many decisions were correct.
        #[pyo3(signature = (states, labels, order, reward = None, explore = None, mode = None))]
        fn single_step(
            &mut self,
            states: &Bound<'_, PyAny>,
            labels: &Bound<'_, PyAny>,
            order: &Bound<'_, PyAny>,
            reward: Option<&Bound<'_, PyAny>>,
            explore: Option<&Bound<'_, PyAny>>,
            mode: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<usize> {
            let m = mode_arg(explore, mode)?;
            let r = args::opt(reward, "reward", args::real)?.unwrap_or(1000.0);
            let labels: Vec<usize> = labels.extract().map_err(|_| PyValueError::new_err("labels: expected whole numbers >= 0"))?;
            let order: Vec<usize> = order.extract().map_err(|_| PyValueError::new_err("order: expected whole numbers >= 0"))?;
            match &mut self.inner {
                Inner::Ternary(s) => single_step_run(s, &rows(states, bit_input)?, &labels, &order, r, m),
                Inner::Interval(s) => single_step_run(s, &rows(states, real_input)?, &labels, &order, r, m),
            }
        }

        /// Closes a trial the environment cut off (step limit, no goal) with the last
        /// step's reward `r`, as the config's `cutoff` says; returns the trial's record.
        #[pyo3(signature = (r = None))]
        fn end_trial<'py>(&mut self, py: Python<'py>, r: Option<&Bound<'py, PyAny>>) -> PyResult<Option<Bound<'py, PyDict>>> {
            let r = args::opt(r, "r", args::real)?.unwrap_or(0.0);
            let out = with_sys!(&mut self.inner, s => s.cut_off(r).map_err(lcs_err)?);
            out.trial.map(|t| trial_dict(py, &t)).transpose()
        }
        }
    };
}

/// The drop-decision cycle of TCS and X-TCS, as a second `#[pymethods]` block of `$py`.
macro_rules! temporal_methods {
    ($py:ident) => {
        #[pymethods]
        impl $py {
        /// Begins a trial at time `t` (seconds of the caller's clock); forgets [A]-1.
        fn start_trial(&mut self, t: &Bound<'_, PyAny>) -> PyResult<()> {
            let t = finite_time(t)?;
            with_sys!(&mut self.inner, s => s.start_trial(t));
            Ok(())
        }

        /// Forms [M] for `sample` at time `t`, chooses an action and forms [A].
        #[pyo3(signature = (sample, t, explore = None, mode = None))]
        fn start_action(
            &mut self,
            sample: &Bound<'_, PyAny>,
            t: &Bound<'_, PyAny>,
            explore: Option<&Bound<'_, PyAny>>,
            mode: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<usize> {
            let t = args::real(t, "t")?;
            let m = mode_arg(explore, mode)?;
            with_input!(&mut self.inner, sample, s, x => s.start_action(x, t, m).map_err(lcs_err))
        }

        /// Offers the next sample to the running action (the drop decision): returns
        /// "continue", or why the action ended ("all-dropped", "drop-won",
        /// "action-timeout").
        fn offer(&mut self, sample: &Bound<'_, PyAny>, t: &Bound<'_, PyAny>) -> PyResult<&'static str> {
            let t = args::real(t, "t")?;
            let d = with_input!(&mut self.inner, sample, s, x => s.offer(x, t).map_err(lcs_err)?);
            Ok(match d {
                Decision::Continue => "continue",
                Decision::End(r) => end_name(r),
            })
        }

        /// An external event at time `t`: `"reward"` (with `r`; ends the trial),
        /// `"timeout"` (ends the trial, no update) or `"bumper"` (ends the action).
        /// Returns how the action ended.
        #[pyo3(signature = (kind, t, r = None))]
        fn event(
            &mut self,
            kind: &Bound<'_, PyAny>,
            t: &Bound<'_, PyAny>,
            r: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<&'static str> {
            let kind = args::text(kind, "kind")?;
            let kind = kind.as_str();
            let t = args::real(t, "t")?;
            let r = args::opt(r, "r", args::real)?;
            let ev = match (kind, r) {
                ("reward", Some(r)) => Event::Reward { r },
                ("reward", None) => return Err(PyValueError::new_err("event \"reward\" needs r")),
                ("timeout", None) => Event::Timeout,
                ("bumper", None) => Event::Bumper,
                ("timeout" | "bumper", Some(_)) => {
                    return Err(PyValueError::new_err(format!("event {kind:?} takes no r")))
                }
                (other, _) => {
                    return Err(PyValueError::new_err(format!(
                        "event kind = {other:?}: expected \"reward\", \"timeout\" or \"bumper\""
                    )))
                }
            };
            let end = with_sys!(&mut self.inner, s => s.event(ev, t).map_err(lcs_err)?);
            Ok(end_name(end))
        }

        /// Whether an action is running.
        #[getter]
        fn action_running(&self) -> bool {
            with_sys!(&self.inner, s => s.action_running())
        }
        }
    };
}

system_class! {
    /// ZCS (Wilson 1994): strength-based, discrete steps.
    Zcs, "Zcs", Zcs, lcs::ZcsConfig, "ternary", step_methods
}
system_class! {
    /// XCS (Wilson 1995, Butz & Wilson 2001): accuracy-based, discrete steps.
    Xcs, "Xcs", Xcs, lcs::XcsConfig, "ternary", step_methods
}
system_class! {
    /// TCS: ZCS's strength with the drop-decision cycle over timestamped samples.
    Tcs, "Tcs", Tcs, lcs::TcsConfig, "interval", temporal_methods
}
system_class! {
    /// X-TCS: XCS with TCS's drop-decision cycle and time-discounted rewards.
    Xtcs, "Xtcs", Xtcs, lcs::XtcsConfig, "interval", temporal_methods
}
