//! Batches of worlds for the vector environments of `lcsbot.vector`: K grid worlds
//! ([`GridVec`]) or K pens ([`PenVec`]) stepped in one call from a numpy array of actions,
//! the results written into numpy arrays the batch owns (made once, filled in place by every
//! call; the Python side hands out copies unless asked not to).
//!
//! Each world is the same core a single environment steps (`worlds::GridCore`, `PenEnv`), so
//! a world of a batch and a single environment with the same seed give the same stream. The
//! autoreset rules are Gymnasium 1.x's (`gymnasium.vector.AutoresetMode`), applied world by
//! world as `gymnasium.vector.SyncVectorEnv` applies them:
//! - `NextStep` (Gymnasium's default): a world whose trial ended on the previous call is
//!   reset by this one — its action is ignored, its reward is 0, it is neither terminated
//!   nor truncated, and its info is the reset's;
//! - `SameStep`: a world whose trial ends is reset in the same call; the observation and
//!   info of the step that ended it are kept as its final ones;
//! - `Disabled`: the caller resets ended worlds (`reset` with a mask); stepping one is an
//!   error.
use crate::args;
use crate::worlds::{check_grid_action, grid_problem, pen_config, pen_err, GridCore};
use arena::{PenEnv, PenError, RigExperiment, StepInfo};
use numpy::{Element, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;

/// When an ended world starts its next trial (Gymnasium's `AutoresetMode` values).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Autoreset {
    NextStep,
    SameStep,
    Disabled,
}

impl Autoreset {
    fn parse(v: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        match args::opt(v, "autoreset_mode", args::text)?.as_deref() {
            None | Some("NextStep") => Ok(Self::NextStep),
            Some("SameStep") => Ok(Self::SameStep),
            Some("Disabled") => Ok(Self::Disabled),
            Some(other) => Err(PyValueError::new_err(format!(
                "autoreset_mode = {other:?}: expected \"NextStep\", \"SameStep\" or \"Disabled\""
            ))),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::NextStep => "NextStep",
            Self::SameStep => "SameStep",
            Self::Disabled => "Disabled",
        }
    }
}

/// One world of a batch.
trait World: Send {
    /// An observation's element.
    type Obs: Element + Copy + Send;
    /// What a step reports besides observation, reward and ending.
    type Info: Copy + Default + Send;
    /// Checks an action before any world moves.
    fn check_action(action: i64) -> PyResult<()>;
    /// Starts a trial (the world anew from `seed` when given) and writes its observation;
    /// returns the reset's info, `None` when the single environment's is empty.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [Self::Obs]) -> PyResult<Option<Self::Info>>;
    /// Starts a step: a world that runs on a thread of its own (the pen) goes on with
    /// `action` while the batch starts the others; the rest do nothing here.
    fn send(&mut self, _action: i64) -> PyResult<()> {
        Ok(())
    }
    /// Completes a step (begun by `send`): writes the observation; returns reward,
    /// terminated, truncated, info.
    fn step(&mut self, action: i64, obs: &mut [Self::Obs]) -> PyResult<(f64, bool, bool, Self::Info)>;
}

/// The numpy side of a batch: made once, written by every call.
struct Arrays<O: Element> {
    obs: Py<PyArray2<O>>,
    final_obs: Py<PyArray2<O>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
}

impl<O: Element> Arrays<O> {
    fn new(py: Python<'_>, n: usize, dim: usize) -> Self {
        Self {
            obs: PyArray2::zeros(py, [n, dim], false).unbind(),
            final_obs: PyArray2::zeros(py, [n, dim], false).unbind(),
            rewards: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::zeros(py, n, false).unbind(),
            truncated: PyArray1::zeros(py, n, false).unbind(),
        }
    }

    /// The arrays as a dict for the Python side (the same objects every time).
    fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("observations", self.obs.bind(py))?;
        d.set_item("final_observations", self.final_obs.bind(py))?;
        d.set_item("rewards", self.rewards.bind(py))?;
        d.set_item("terminated", self.terminated.bind(py))?;
        d.set_item("truncated", self.truncated.bind(py))?;
        Ok(d)
    }
}

/// Borrowed slices of [`Arrays`] for one call.
struct Out<'a, O> {
    obs: &'a mut [O],
    final_obs: &'a mut [O],
    rewards: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
}

fn slice_err(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("a vector environment's buffer is in use elsewhere: {e}"))
}

/// Runs `f` over writable slices of `arrays` (numpy's borrow checking: an array borrowed
/// elsewhere in Rust is an error, not a race).
fn with_out<O: Element, R>(
    py: Python<'_>,
    arrays: &Arrays<O>,
    f: impl FnOnce(Out<'_, O>) -> PyResult<R>,
) -> PyResult<R> {
    let mut obs = arrays.obs.bind(py).try_readwrite().map_err(slice_err)?;
    let mut final_obs = arrays.final_obs.bind(py).try_readwrite().map_err(slice_err)?;
    let mut rewards = arrays.rewards.bind(py).try_readwrite().map_err(slice_err)?;
    let mut terminated = arrays.terminated.bind(py).try_readwrite().map_err(slice_err)?;
    let mut truncated = arrays.truncated.bind(py).try_readwrite().map_err(slice_err)?;
    f(Out {
        obs: obs.as_slice_mut().map_err(slice_err)?,
        final_obs: final_obs.as_slice_mut().map_err(slice_err)?,
        rewards: rewards.as_slice_mut().map_err(slice_err)?,
        terminated: terminated.as_slice_mut().map_err(slice_err)?,
        truncated: truncated.as_slice_mut().map_err(slice_err)?,
    })
}

/// K worlds and what the last call reported besides the arrays.
struct Batch<W: World> {
    worlds: Vec<W>,
    dim: usize,
    mode: Autoreset,
    /// The world has been reset at least once.
    started: Vec<bool>,
    /// A world's trial ended on the last call (next-step: this call resets it).
    autoreset: Vec<bool>,
    info: Vec<W::Info>,
    /// The world has an info entry from the last call (Gymnasium's `_key` masks).
    has_info: Vec<bool>,
    /// Same-step: the world's trial ended on the last call; `final_info` and the final
    /// observations hold its last step.
    ended: Vec<bool>,
    final_info: Vec<W::Info>,
}

impl<W: World> Batch<W> {
    fn new(worlds: Vec<W>, dim: usize, mode: Autoreset) -> Self {
        let n = worlds.len();
        Self {
            worlds,
            dim,
            mode,
            started: vec![false; n],
            autoreset: vec![false; n],
            info: vec![W::Info::default(); n],
            has_info: vec![false; n],
            ended: vec![false; n],
            final_info: vec![W::Info::default(); n],
        }
    }

    fn set_reset_info(&mut self, i: usize, info: Option<W::Info>) {
        self.has_info[i] = info.is_some();
        self.info[i] = info.unwrap_or_default();
    }

    /// Resets the worlds of `mask` (all without one), world i from `seeds[i]`.
    fn reset(&mut self, seeds: &[Option<u64>], mask: Option<&[bool]>, out: Out<'_, W::Obs>) -> PyResult<()> {
        let dim = self.dim;
        for i in 0..self.worlds.len() {
            self.ended[i] = false;
            if mask.is_some_and(|m| !m[i]) {
                self.has_info[i] = false;
                continue;
            }
            let info = self.worlds[i].reset(seeds[i], &mut out.obs[i * dim..(i + 1) * dim])?;
            self.set_reset_info(i, info);
            out.terminated[i] = false;
            out.truncated[i] = false;
            self.autoreset[i] = false;
            self.started[i] = true;
        }
        Ok(())
    }

    /// Checks a call's actions before any world moves.
    fn check(&self, actions: &[i64]) -> PyResult<()> {
        if actions.len() != self.worlds.len() {
            return Err(PyValueError::new_err(format!(
                "actions: {} given for {} environments",
                actions.len(),
                self.worlds.len()
            )));
        }
        for (i, &a) in actions.iter().enumerate() {
            if !self.started[i] {
                return Err(PyRuntimeError::new_err(format!("sub-environment {i}: step before reset")));
            }
            let resets = self.mode == Autoreset::NextStep && self.autoreset[i];
            if self.mode == Autoreset::Disabled && self.autoreset[i] {
                return Err(PyRuntimeError::new_err(format!(
                    "sub-environment {i}: its trial is over and autoreset is disabled; reset it \
                     (reset(options={{\"reset_mask\": mask}}))"
                )));
            }
            if !resets {
                W::check_action(a).map_err(|e| PyValueError::new_err(format!("actions[{i}]: {e}")))?;
            }
        }
        Ok(())
    }

    /// One call: every world steps (or, next-step, resets) once. Every step is sent before
    /// any is completed, so worlds on threads of their own run side by side.
    fn step(&mut self, actions: &[i64], out: Out<'_, W::Obs>) -> PyResult<()> {
        let dim = self.dim;
        for (i, &action) in actions.iter().enumerate() {
            if !(self.mode == Autoreset::NextStep && self.autoreset[i]) {
                self.worlds[i].send(action)?;
            }
        }
        for (i, &action) in actions.iter().enumerate() {
            let obs = &mut out.obs[i * dim..(i + 1) * dim];
            self.ended[i] = false;
            if self.mode == Autoreset::NextStep && self.autoreset[i] {
                let info = self.worlds[i].reset(None, obs)?;
                self.set_reset_info(i, info);
                (out.rewards[i], out.terminated[i], out.truncated[i]) = (0.0, false, false);
            } else {
                let (r, te, tr, info) = self.worlds[i].step(action, obs)?;
                (out.rewards[i], out.terminated[i], out.truncated[i]) = (r, te, tr);
                (self.info[i], self.has_info[i]) = (info, true);
                if self.mode == Autoreset::SameStep && (te || tr) {
                    out.final_obs[i * dim..(i + 1) * dim].copy_from_slice(obs);
                    (self.final_info[i], self.ended[i]) = (info, true);
                    let info = self.worlds[i].reset(None, obs)?;
                    self.set_reset_info(i, info);
                }
            }
            self.autoreset[i] = out.terminated[i] || out.truncated[i];
        }
        Ok(())
    }
}

/// What a call reports besides the arrays: `(info, has_info, final_info, ended)` — the
/// info columns as numpy arrays and the masks of the worlds that have them (`final_info` is
/// `None` unless some world ended in same-step mode).
type Report<'py> =
    (Bound<'py, PyDict>, Bound<'py, PyArray1<bool>>, Option<Bound<'py, PyDict>>, Bound<'py, PyArray1<bool>>);

/// Writes a batch's info columns into a dict of numpy arrays.
type Columns<'py, I> = fn(Python<'py>, &[I]) -> PyResult<Bound<'py, PyDict>>;

fn report<'py, W: World>(py: Python<'py>, b: &Batch<W>, columns: Columns<'py, W::Info>) -> PyResult<Report<'py>> {
    let finals = if b.ended.iter().any(|&e| e) { Some(columns(py, &b.final_info)?) } else { None };
    Ok((columns(py, &b.info)?, PyArray1::from_slice(py, &b.has_info), finals, PyArray1::from_slice(py, &b.ended)))
}

/// Per-world seeds from Python: a list of `None` or whole numbers, one per world.
fn read_seeds(seeds: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Option<u64>>> {
    let list: Vec<Bound<'_, PyAny>> =
        seeds.extract().map_err(|_| PyValueError::new_err("seeds: expected a list of None or whole numbers"))?;
    if list.len() != n {
        return Err(PyValueError::new_err(format!("seeds: {} given for {n} environments", list.len())));
    }
    list.iter().enumerate().map(|(i, s)| args::opt(Some(s), &format!("seeds[{i}]"), args::count)).collect()
}

/// A reset mask from Python: `None` or a bool array of one entry per world.
fn read_mask(mask: Option<PyReadonlyArray1<'_, bool>>, n: usize) -> PyResult<Option<Vec<bool>>> {
    let Some(m) = mask else { return Ok(None) };
    if m.len() != n {
        return Err(PyValueError::new_err(format!("reset_mask: {} entries for {n} environments", m.len())));
    }
    Ok(Some(m.as_array().iter().copied().collect()))
}

fn read_count(v: &Bound<'_, PyAny>) -> PyResult<usize> {
    let n = args::size(v, "num_envs")?;
    if n == 0 {
        return Err(PyValueError::new_err("num_envs = 0: expected at least 1"));
    }
    Ok(n)
}

impl World for GridCore {
    type Obs = i8;
    /// (steps, goal code (-1 none), moved).
    type Info = (u32, i8, bool);

    fn check_action(action: i64) -> PyResult<()> {
        check_grid_action(action)
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [i8]) -> PyResult<Option<Self::Info>> {
        write_bits(GridCore::reset(self, seed), obs);
        Ok(None)
    }

    fn step(&mut self, action: i64, obs: &mut [i8]) -> PyResult<(f64, bool, bool, Self::Info)> {
        let out = GridCore::step(self, action)?;
        write_bits(out.perception, obs);
        let goal = out.goal.map_or(-1, |g| GRID_GOALS.iter().position(|&x| x == g).unwrap_or(0) as i8);
        Ok((out.reward, out.done && !out.cut_off, out.cut_off, (out.steps, goal, out.moved)))
    }
}

/// The goals in the order of the grid batch's goal codes.
const GRID_GOALS: [gridworld::Goal; 3] = [gridworld::Goal::Food, gridworld::Goal::Energy, gridworld::Goal::Maintenance];

fn write_bits(p: gridworld::Perception, obs: &mut [i8]) {
    for (o, b) in obs.iter_mut().zip(p.iter()) {
        *o = i8::from(b);
    }
}

fn grid_columns<'py>(py: Python<'py>, infos: &[(u32, i8, bool)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("steps", PyArray1::from_iter(py, infos.iter().map(|i| i64::from(i.0))))?;
    d.set_item("goal", PyArray1::from_iter(py, infos.iter().map(|i| i.1)))?;
    d.set_item("moved", PyArray1::from_iter(py, infos.iter().map(|i| i.2)))?;
    Ok(d)
}

/// K worlds of one grid problem, stepped together (see the module docs).
#[pyclass(name = "GridVec", module = "lcsbot._lcsbot")]
pub struct GridVec {
    batch: Batch<GridCore>,
    arrays: Arrays<i8>,
}

#[pymethods]
impl GridVec {
    /// `num_envs` worlds of `problem` (see `grid_problems()`); `step_limit` overrides the
    /// problem's; `autoreset_mode` is `"NextStep"` (default), `"SameStep"` or `"Disabled"`.
    #[new]
    #[pyo3(signature = (problem, num_envs, step_limit = None, autoreset_mode = None))]
    fn new(
        py: Python<'_>,
        problem: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        step_limit: Option<&Bound<'_, PyAny>>,
        autoreset_mode: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let p = grid_problem(problem, step_limit)?;
        let n = read_count(num_envs)?;
        let mode = Autoreset::parse(autoreset_mode)?;
        let dim = p.perception_len();
        let worlds = (0..n).map(|_| GridCore::new(p.clone(), 0)).collect();
        Ok(Self { batch: Batch::new(worlds, dim, mode), arrays: Arrays::new(py, n, dim) })
    }

    /// Number of worlds.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.worlds.len()
    }

    /// Length of a perception (bits).
    #[getter]
    fn perception_len(&self) -> usize {
        self.batch.dim
    }

    /// The step limit of a trial.
    #[getter]
    fn step_limit(&self) -> u32 {
        self.batch.worlds[0].env().problem().step_limit()
    }

    /// The problem's name.
    #[getter]
    fn problem(&self) -> &'static str {
        self.batch.worlds[0].env().problem().kind().name()
    }

    /// The autoreset mode's name.
    #[getter]
    fn autoreset_mode(&self) -> &'static str {
        self.batch.mode.name()
    }

    /// The goal names in the order of the `goal` info codes (-1: no goal).
    #[staticmethod]
    fn goal_names() -> Vec<&'static str> {
        GRID_GOALS.iter().map(|g| g.name()).collect()
    }

    /// The batch's numpy arrays: observations (K x perception_len, int8), final_observations,
    /// rewards (float64), terminated, truncated (bool) — the same objects on every call.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.arrays.dict(py)
    }

    /// Resets the worlds of `mask` (every world without one), world i from `seeds[i]`
    /// (`None`: its stream goes on); fills the observations.
    #[pyo3(signature = (seeds, mask = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: &Bound<'py, PyAny>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Report<'py>> {
        let n = self.batch.worlds.len();
        let (seeds, mask) = (read_seeds(seeds, n)?, read_mask(mask, n)?);
        with_out(py, &self.arrays, |out| self.batch.reset(&seeds, mask.as_deref(), out))?;
        report(py, &self.batch, grid_columns)
    }

    /// One move per world (actions: int64 array of 0..7); fills the arrays.
    fn step<'py>(&mut self, py: Python<'py>, actions: PyReadonlyArray1<'py, i64>) -> PyResult<Report<'py>> {
        let actions = actions.as_slice().map_err(slice_err)?;
        self.batch.check(actions)?;
        with_out(py, &self.arrays, |out| self.batch.step(actions, out))?;
        report(py, &self.batch, grid_columns)
    }
}

/// One pen of a batch: its experiment (to make it anew from a seed) and its environment.
struct PenWorld {
    cfg: RigExperiment,
    env: PenEnv,
}

/// A pen step's info: (trial, t, bump, goal tile code (-1 none), success, energy).
type PenInfo = (u32, f64, bool, i8, bool, f64);

fn pen_info(i: &StepInfo) -> PenInfo {
    (i.trial, i.t_s, i.bump, i.goal.map_or(-1, |g| g as i8), i.success, i.energy)
}

impl World for PenWorld {
    type Obs = f64;
    type Info = PenInfo;

    fn check_action(action: i64) -> PyResult<()> {
        if (0..3).contains(&action) {
            return Ok(());
        }
        Err(pen_err(PenError::BadAction(action)))
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> PyResult<Option<PenInfo>> {
        if let Some(s) = seed {
            self.env = PenEnv::new(&self.cfg, s).map_err(pen_err)?;
        }
        let (x, info) = self.env.reset().map_err(pen_err)?;
        obs.copy_from_slice(&x);
        Ok(Some(pen_info(&info)))
    }

    fn send(&mut self, action: i64) -> PyResult<()> {
        self.env.send(action).map_err(pen_err)
    }

    fn step(&mut self, _action: i64, obs: &mut [f64]) -> PyResult<(f64, bool, bool, PenInfo)> {
        let s = self.env.receive().map_err(pen_err)?;
        obs.copy_from_slice(&s.observation);
        Ok((s.reward, s.terminated, s.truncated, pen_info(&s.info)))
    }
}

fn pen_columns<'py>(py: Python<'py>, infos: &[PenInfo]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("trial", PyArray1::from_iter(py, infos.iter().map(|i| i64::from(i.0))))?;
    d.set_item("t", PyArray1::from_iter(py, infos.iter().map(|i| i.1)))?;
    d.set_item("bump", PyArray1::from_iter(py, infos.iter().map(|i| i.2)))?;
    d.set_item("goal", PyArray1::from_iter(py, infos.iter().map(|i| i.3)))?;
    d.set_item("success", PyArray1::from_iter(py, infos.iter().map(|i| i.4)))?;
    d.set_item("energy", PyArray1::from_iter(py, infos.iter().map(|i| i.5)))?;
    Ok(d)
}

/// K simulated pens, stepped together with the GIL released: every pen gets its action
/// before the batch waits for any, so the pens' threads run side by side (see the module docs).
#[pyclass(name = "PenVec", module = "lcsbot._lcsbot")]
pub struct PenVec {
    batch: Mutex<Batch<PenWorld>>,
    arrays: Arrays<f64>,
    period_s: f64,
    sigma: f64,
}

impl PenVec {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Batch<PenWorld>>> {
        self.batch.lock().map_err(|_| PyRuntimeError::new_err("the pens failed earlier"))
    }
}

#[pymethods]
impl PenVec {
    /// `num_envs` pens of an arena preset (`pen_presets()`), each as `Pen(preset, 0,
    /// teleport_home)`; `autoreset_mode` as for `GridVec`.
    #[new]
    #[pyo3(signature = (num_envs, preset = None, teleport_home = None, autoreset_mode = None))]
    fn new(
        py: Python<'_>,
        num_envs: &Bound<'_, PyAny>,
        preset: Option<&Bound<'_, PyAny>>,
        teleport_home: Option<&Bound<'_, PyAny>>,
        autoreset_mode: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let n = read_count(num_envs)?;
        let cfg = pen_config(preset, teleport_home)?;
        let mode = Autoreset::parse(autoreset_mode)?;
        let worlds = (0..n)
            .map(|_| PenEnv::new(&cfg, 0).map(|env| PenWorld { cfg: cfg.clone(), env }).map_err(pen_err))
            .collect::<PyResult<Vec<_>>>()?;
        let dim = worlds[0].env.observation_len();
        let (period_s, sigma) = (cfg.sim.sensors.period_ns as f64 * 1e-9, cfg.xtcs.sigma);
        Ok(Self { batch: Mutex::new(Batch::new(worlds, dim, mode)), arrays: Arrays::new(py, n, dim), period_s, sigma })
    }

    /// Number of pens.
    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(self.lock()?.worlds.len())
    }

    /// Length of an observation: 3, or 4 in the two-objective task.
    #[getter]
    fn observation_len(&self) -> PyResult<usize> {
        Ok(self.lock()?.dim)
    }

    /// Seconds between two steps (the sensor period).
    #[getter]
    fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The discount rate sigma of the goal reward.
    #[getter]
    fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The autoreset mode's name.
    #[getter]
    fn autoreset_mode(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.mode.name())
    }

    /// The tile names in the order of the `goal` info codes (-1: no goal).
    #[staticmethod]
    fn goal_names() -> Vec<&'static str> {
        vec!["none", "home", "black", "white"]
    }

    /// The batch's numpy arrays, as `GridVec.arrays` (observations float64).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.arrays.dict(py)
    }

    /// Resets the pens of `mask` (every pen without one), pen i anew from `seeds[i]` when
    /// given; fills the observations.
    #[pyo3(signature = (seeds, mask = None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seeds: &Bound<'py, PyAny>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Report<'py>> {
        let mut batch = self.lock()?;
        let (seeds, mask) = (read_seeds(seeds, batch.worlds.len())?, read_mask(mask, batch.worlds.len())?);
        let b: &mut Batch<PenWorld> = &mut batch;
        with_out(py, &self.arrays, |out| py.detach(|| b.reset(&seeds, mask.as_deref(), out)))?;
        report(py, &batch, pen_columns)
    }

    /// One action per pen (int64 array: 0 left, 1 forward, 2 right); fills the arrays.
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray1<'py, i64>) -> PyResult<Report<'py>> {
        let actions = actions.as_slice().map_err(slice_err)?;
        let mut batch = self.lock()?;
        batch.check(actions)?;
        let b: &mut Batch<PenWorld> = &mut batch;
        with_out(py, &self.arrays, |out| py.detach(|| b.step(actions, out)))?;
        report(py, &batch, pen_columns)
    }
}
