//! The robot-arena experiments of experiments.md, run by name in the lab.
//!
//! One [`ArenaExperiment`] per preset of [`arena::PRESETS`] (the rows of experiments.md's
//! arena table), plus [`compare::CompareExperiment`] (`arena-compare`: X-TCS against TCS on
//! the same seeds, and explore against exploit for X-TCS). Seeds `0..R` run over the cores
//! with [`crate::runner::run_indexed`]; [`write_run_folder`] turns the results into a run
//! folder, and [`report_section`] turns run folders into the arena part of
//! `docs/reproduction.md`.
//!
//! ```
//! use lab::arena_exp::ArenaExperiment;
//! // xtcs-two with N = 500 and 8 trials (`--set n=500 --set trials=8` on the CLI):
//! let e = ArenaExperiment::new("xtcs-two").unwrap();
//! let cfg = e.configured(&["n=500".parse().unwrap(), "trials=8".parse().unwrap()]).unwrap();
//! assert_eq!((cfg.xtcs.n, cfg.trials, e.default_runs()), (500, 8, 5));
//! ```
//!
//! # Layout
//! - [`keys`]: `--set` overrides (the lcs parameter names of the system, plus experiment
//!   keys and dotted paths into the rig configuration), re-exported from `arena::keys`.
//! - [`metrics`]: the series (all, explore, exploit), the figures of a window of trials,
//!   curves averaged over runs.
//! - [`folder`]: [`write_run_folder`], the run folder of an arena experiment.
//! - [`compare`]: Welch t-tests between experiments and series, and `arena-compare`.
//! - [`report`]: [`report_section`], Markdown for `docs/reproduction.md`.
//! - [`sensitivity`]: `arena-sensitivity`, the robot results across the modelling choices.
//! - [`summary`]: the pen's `summary.json` documents as typed structs.
//! - [`timecourse`]: trials to the optimum, learning time, time to the optimum (`time_course`).
//!
//! Default number of runs (experiments.md): tcs-one 5, tcs-two 10, tcs-two-long 5,
//! xtcs-one 5, xtcs-two 5, every qlearn-grid row 5.

pub mod compare;
pub mod folder;
pub mod metrics;
pub mod report;
pub mod sensitivity;
pub mod summary;
pub mod timecourse;

pub use arena::keys;
pub use arena::FinishedRun;
pub use compare::{comparisons, CompareExperiment};
pub use folder::{summary_markdown, write_finished_run, write_run_folder};
pub use report::{render, report_section, report_section_from_summaries, report_sections};
pub use sensitivity::SensitivityExperiment;
pub use summary::GroupRecoveries;

use crate::experiment::{Experiment, LabError, Override, RunOptions, RunReport};
use arena::{ArenaSystem, RigExperiment, RunResult, Task};

/// The default number of runs of an arena preset (experiments.md's arena table).
pub fn default_runs(name: &str) -> usize {
    match name {
        "tcs-two" => 10,
        _ => 5,
    }
}

/// One arena preset as a lab experiment.
#[derive(Debug, Clone)]
pub struct ArenaExperiment {
    name: String,
    runs: usize,
    cfg: RigExperiment,
}

impl ArenaExperiment {
    /// The preset `name` of [`arena::PRESETS`], if it exists.
    pub fn new(name: &str) -> Option<Self> {
        let cfg = arena::preset(name)?;
        Some(Self { name: name.to_string(), runs: default_runs(name), cfg })
    }

    /// The preset's configuration (before overrides).
    pub fn config(&self) -> &RigExperiment {
        &self.cfg
    }

    /// The preset's default number of runs.
    pub fn default_runs(&self) -> usize {
        self.runs
    }

    /// The configuration with `overrides` applied in order (see [`keys`]), a named parameter
    /// set (`params`) first.
    pub fn configured(&self, overrides: &[Override]) -> Result<RigExperiment, LabError> {
        let mut cfg = self.cfg.clone();
        for o in &crate::experiment::params_first(overrides) {
            keys::apply(&self.name, &mut cfg, &o.key, &o.value)?;
        }
        Ok(cfg)
    }
}

/// Every arena experiment: the presets in [`arena::PRESETS`] order, then `arena-compare`.
pub fn catalogue() -> Vec<Box<dyn Experiment>> {
    let mut v: Vec<Box<dyn Experiment>> = Vec::new();
    for name in arena::PRESETS {
        if let Some(e) = ArenaExperiment::new(name) {
            v.push(Box::new(e));
        }
    }
    if let Some(c) = CompareExperiment::new() {
        v.push(Box::new(c));
    }
    v.push(Box::new(SensitivityExperiment));
    v
}

/// Human name of a task.
pub fn task_name(t: Task) -> &'static str {
    match t {
        Task::One => "one objective",
        Task::Two => "two objectives",
    }
}

/// Human name of a system.
pub fn system_label(s: ArenaSystem) -> &'static str {
    match s {
        ArenaSystem::Tcs => "TCS",
        ArenaSystem::Xtcs => "X-TCS",
        ArenaSystem::Qlearn => "Q-learning",
    }
}

/// One line describing a configuration: system, task, main parameters, length, wander.
pub fn describe_config(cfg: &RigExperiment, runs: usize) -> String {
    let params = match cfg.system {
        ArenaSystem::Tcs => format!(
            "N={}, S0={}, beta={}, sigma={}, eta={}, tau={}, chi={}, mu={}",
            cfg.tcs.n, cfg.tcs.s0, cfg.tcs.beta, cfg.tcs.sigma, cfg.tcs.eta, cfg.tcs.tau, cfg.tcs.chi, cfg.tcs.mu
        ),
        ArenaSystem::Xtcs => {
            format!("N={}, sigma={}, eta={}, eps0={}", cfg.xtcs.n, cfg.xtcs.sigma, cfg.xtcs.eta, cfg.xtcs.eps0)
        }
        ArenaSystem::Qlearn => format!(
            "k={} bins per LDR, alpha={}, epsilon={}, sigma={}, eta={}",
            cfg.qlearn.k, cfg.qlearn.alpha, cfg.qlearn.epsilon, cfg.qlearn.sigma, cfg.qlearn.eta
        ),
    };
    let trials = match cfg.system {
        ArenaSystem::Tcs => format!("{} on-line trials", cfg.trials),
        _ => format!("{} trials (explore/exploit alternating)", cfg.trials),
    };
    let home = if cfg.teleport_home { "teleport home" } else { "faithful wander home" };
    format!("{} {}: {params}; {trials}; {home}; {runs} runs", system_label(cfg.system), task_name(cfg.task))
}

/// Runs seeds `0..runs` of `cfg` over `threads` threads; results in seed order.
pub fn run_seeds(
    cfg: &RigExperiment,
    runs: usize,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<RunResult>, LabError> {
    let out = crate::runner::run_indexed(runs, threads, |i| arena::run(cfg, i as u64), progress);
    out.into_iter()
        .enumerate()
        .map(|(i, r)| r.map_err(|e| LabError::Other(format!("arena run with seed {i}: {e}"))))
        .collect()
}

pub(crate) fn check_runs(runs: usize) -> Result<usize, LabError> {
    if runs == 0 || runs > 10_000 {
        return Err(LabError::Key(crate::KeyError::BadValue {
            key: "runs".into(),
            value: runs.to_string(),
            reason: "must be an integer in 1..=10000".into(),
        }));
    }
    Ok(runs)
}

impl Experiment for ArenaExperiment {
    fn name(&self) -> &str {
        &self.name
    }
    fn system(&self) -> &str {
        self.cfg.system.name()
    }
    fn results_version(&self) -> u32 {
        crate::report::PEN_RESULTS_VERSION
    }
    fn describe(&self) -> String {
        describe_config(&self.cfg, self.runs)
    }
    fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        let cfg = self.configured(&opts.overrides)?;
        let runs = check_runs(opts.runs.unwrap_or(self.runs))?;
        // Wall time is measured, never used in a decision.
        let t0 = std::time::Instant::now();
        let results = run_seeds(&cfg, runs, opts.threads, opts.progress)?;
        let wall_s = t0.elapsed().as_secs_f64();
        let summary = write_run_folder(&opts.out_dir, &self.name, &cfg, &results, wall_s)?;
        let summary_md = summary_markdown(&summary);
        Ok(RunReport {
            out_dir: opts.out_dir.clone(),
            summary_md,
            summary: crate::summary::Summary::Pen(Box::new(summary)),
        })
    }
}
