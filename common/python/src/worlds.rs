//! The grid worlds and the pen as step environments for the Gymnasium classes of the Python
//! package (`lcsbot.envs`).
use crate::args;
use arena::{PenEnv, PenError};
use gridworld::{optimum, Environment, Perception, Problem, ProblemKind, StepOutcome};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use std::sync::Mutex;

/// What a Gymnasium `step` returns: (observation, reward, terminated, truncated, info).
type Step<'py, O> = (O, f64, bool, bool, Bound<'py, PyDict>);

/// The grid problems by name, in the spec's order.
#[pyfunction]
pub fn grid_problems() -> Vec<&'static str> {
    ProblemKind::ALL.iter().map(|k| k.name()).collect()
}

/// The pen's presets (experiments.md's arena rows).
#[pyfunction]
pub fn pen_presets() -> Vec<&'static str> {
    arena::PRESETS.to_vec()
}

fn problem_kind(name: &str) -> PyResult<ProblemKind> {
    ProblemKind::ALL.iter().copied().find(|k| k.name() == name).ok_or_else(|| {
        PyValueError::new_err(format!("problem = {name:?}: expected one of {}", grid_problems().join(", ")))
    })
}

/// One grid problem: `reset(seed)` and `step(action)` with the problem's rewards and step
/// limit; observations are the perception bits as the systems see them.
#[pyclass(name = "GridWorld", module = "lcsbot._lcsbot")]
pub struct GridWorld {
    core: GridCore,
}

/// One grid world and its random stream: what a single environment and each world of a
/// batch (`vec::GridVec`) step.
#[derive(Clone, Debug)]
pub(crate) struct GridCore {
    env: Environment,
    rng: Pcg64Mcg,
    started: bool,
}

impl GridCore {
    pub(crate) fn new(problem: Problem, seed: u64) -> Self {
        Self { env: Environment::new(problem), rng: Pcg64Mcg::seed_from_u64(seed), started: false }
    }

    pub(crate) fn env(&self) -> &Environment {
        &self.env
    }

    /// Starts a trial (the world anew from `seed` when given).
    pub(crate) fn reset(&mut self, seed: Option<u64>) -> Perception {
        if let Some(s) = seed {
            // The world's own trial sequence (e.g. the maintenance problems' blocks of goal
            // needs) starts over too, so a seed fixes everything that follows.
            self.env = Environment::new(self.env.problem().clone());
            self.rng = Pcg64Mcg::seed_from_u64(s);
        }
        self.started = true;
        self.env.reset(&mut self.rng)
    }

    /// One move, the action checked first.
    pub(crate) fn step(&mut self, action: i64) -> PyResult<StepOutcome> {
        check_grid_action(action)?;
        if !self.started {
            return Err(PyRuntimeError::new_err("step before reset"));
        }
        self.env.step(action as usize).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
}

/// `action` is a move 0..7.
pub(crate) fn check_grid_action(action: i64) -> PyResult<()> {
    if (0..8).contains(&action) {
        return Ok(());
    }
    Err(PyValueError::new_err(format!("action = {action}: expected 0..7 (N, NE, E, SE, S, SW, W, NW)")))
}

/// The problem by name with an optional step limit, both read from Python arguments.
pub(crate) fn grid_problem(problem: &Bound<'_, PyAny>, step_limit: Option<&Bound<'_, PyAny>>) -> PyResult<Problem> {
    let p = Problem::new(problem_kind(&args::text(problem, "problem")?)?);
    let step_limit = args::opt(step_limit, "step_limit", args::count)?
        .map(|l| u32::try_from(l).map_err(|_| PyValueError::new_err(format!("step_limit = {l}: too large"))))
        .transpose()?;
    match step_limit {
        Some(limit) => p.with_step_limit(limit).map_err(|e| PyValueError::new_err(format!("step_limit: {e}"))),
        None => Ok(p),
    }
}

fn bits(p: Perception) -> Vec<u8> {
    p.iter().map(u8::from).collect()
}

#[pymethods]
impl GridWorld {
    /// The problem by name (see `grid_problems()`); `step_limit` overrides the problem's.
    #[new]
    #[pyo3(signature = (problem, step_limit = None, seed = None))]
    fn new(
        problem: &Bound<'_, PyAny>,
        step_limit: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let p = grid_problem(problem, step_limit)?;
        let seed = args::opt(seed, "seed", args::count)?.unwrap_or(0);
        Ok(Self { core: GridCore::new(p, seed) })
    }

    /// Length of a perception (bits).
    #[getter]
    fn perception_len(&self) -> usize {
        self.core.env().problem().perception_len()
    }

    /// The step limit of a trial.
    #[getter]
    fn step_limit(&self) -> u32 {
        self.core.env().problem().step_limit()
    }

    /// The problem's name.
    #[getter]
    fn problem(&self) -> &'static str {
        self.core.env().problem().kind().name()
    }

    /// The computed optimum: mean steps to a goal over the trial mix, mean reward.
    fn optimum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = optimum(self.core.env().problem());
        let d = PyDict::new(py);
        d.set_item("steps_mean", o.steps_mean)?;
        d.set_item("reward_mean", o.reward_mean)?;
        Ok(d)
    }

    /// Starts a trial (the world anew from `seed` when given); returns the first perception
    /// as bytes of 0/1.
    #[pyo3(signature = (seed = None))]
    fn reset(&mut self, seed: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<u8>> {
        let seed = args::opt(seed, "seed", args::count)?;
        Ok(bits(self.core.reset(seed)))
    }

    /// One move (0..7 clockwise from North): (perception, reward, terminated, truncated,
    /// info). `terminated`: a goal ended the trial; `truncated`: the step limit did.
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Step<'py, Vec<u8>>> {
        let out = self.core.step(args::int(action, "action")?)?;
        let info = PyDict::new(py);
        info.set_item("steps", out.steps)?;
        info.set_item("goal", out.goal.map(|g| g.name()))?;
        info.set_item("moved", out.moved)?;
        Ok((bits(out.perception), out.reward, out.done && !out.cut_off, out.cut_off, info))
    }
}

pub(crate) fn pen_err(e: PenError) -> PyErr {
    match e {
        PenError::BadAction(_) | PenError::Config(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The simulated pen with an outside agent choosing every action (see `arena::pen_env`).
#[pyclass(name = "Pen", module = "lcsbot._lcsbot")]
pub struct Pen {
    cfg: arena::RigExperiment,
    env: Mutex<PenEnv>,
}

fn info_dict<'py>(py: Python<'py>, i: &arena::StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("trial", i.trial)?;
    d.set_item("t", i.t_s)?;
    d.set_item("bump", i.bump)?;
    d.set_item("goal", i.goal.map(|g| g.name()))?;
    d.set_item("success", i.success)?;
    d.set_item("energy", i.energy)?;
    Ok(d)
}

/// The pen's experiment from the Python arguments `preset` (default `xtcs-two`) and
/// `teleport_home` (default false).
pub(crate) fn pen_config(
    preset: Option<&Bound<'_, PyAny>>,
    teleport_home: Option<&Bound<'_, PyAny>>,
) -> PyResult<arena::RigExperiment> {
    let preset = args::opt(preset, "preset", args::text)?.unwrap_or_else(|| "xtcs-two".into());
    let preset = preset.as_str();
    let teleport_home = args::opt(teleport_home, "teleport_home", args::flag)?.unwrap_or(false);
    let mut cfg = arena::preset(preset).ok_or_else(|| {
        PyValueError::new_err(format!("preset = {preset:?}: expected one of {}", arena::PRESETS.join(", ")))
    })?;
    cfg.teleport_home = teleport_home;
    Ok(cfg)
}

impl Pen {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, PenEnv>> {
        self.env.lock().map_err(|_| PyRuntimeError::new_err("the pen failed earlier"))
    }
}

#[pymethods]
impl Pen {
    /// The pen of an arena preset (`pen_presets()`: its task and protocol; the learning
    /// system is the caller), every stream from `seed`. `teleport_home` moves the robot
    /// home between trials instead of the wander.
    #[new]
    #[pyo3(signature = (preset = None, seed = None, teleport_home = None))]
    fn new(
        preset: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        teleport_home: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cfg = pen_config(preset, teleport_home)?;
        let seed = args::opt(seed, "seed", args::count)?.unwrap_or(0);
        let env = PenEnv::new(&cfg, seed).map_err(pen_err)?;
        Ok(Self { cfg, env: Mutex::new(env) })
    }

    /// Length of an observation: 3 scaled LDRs, plus the energy level in the
    /// two-objective task.
    #[getter]
    fn observation_len(&self) -> PyResult<usize> {
        Ok(self.lock()?.observation_len())
    }

    /// Seconds between two steps (the sensor period).
    #[getter]
    fn period_s(&self) -> f64 {
        self.cfg.sim.sensors.period_ns as f64 * 1e-9
    }

    /// The discount rate sigma of the goal reward.
    #[getter]
    fn sigma(&self) -> f64 {
        self.cfg.xtcs.sigma
    }

    /// Runs to the next trial's first decision (a new pen from `seed` when given):
    /// (observation, info).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Vec<f64>, Bound<'py, PyDict>)> {
        let seed = args::opt(seed, "seed", args::count)?;
        let mut env = self.lock()?;
        if let Some(s) = seed {
            *env = PenEnv::new(&self.cfg, s).map_err(pen_err)?;
        }
        let pen: &mut PenEnv = &mut env;
        let (x, info) = py.detach(|| pen.reset()).map_err(pen_err)?;
        Ok((x, info_dict(py, &info)?))
    }

    /// Drives the wheels with `action` (0 left, 1 forward, 2 right) until the next
    /// decision: (observation, reward, terminated, truncated, info).
    fn step<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Step<'py, Vec<f64>>> {
        let action = args::int(action, "action")?;
        let mut env = self.lock()?;
        let pen: &mut PenEnv = &mut env;
        let s = py.detach(|| pen.step(action)).map_err(pen_err)?;
        Ok((s.observation, s.reward, s.terminated, s.truncated, info_dict(py, &s.info)?))
    }
}
