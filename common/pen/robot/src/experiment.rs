//! Rig experiments as data: a serde config, named presets (experiments.md's arena rows),
//! the learner of an experiment ([`build_learner`]), its checks ([`RigExperiment::validate`])
//! and what a run produced ([`RunResult`], [`FinishedRun`]). The simulator's
//! `arena::experiment` runs one (`arena::run`).
//!
//! Preset choices where experiments.md is silent: X-TCS's `eps0` is 0.01 × the task's
//! reward range (10 for one objective, 100 for two: lcs.md); Q-learning takes the task's
//! sigma and eta of the matching TCS/X-TCS row; each preset captures the paths of the
//! first, middle and last trial.
use crate::agent::{AgentStats, CycleAgent, QConfig, QLearner};
use crate::calib::Calibration;
use crate::config::{learner_protocol, RigError, SimConfig};
use crate::lcs_agent::LcsAgent;
use crate::learner::ProtocolConfig;
use crate::rng::stream_seed;
use crate::schedule::{plan, Alternation, Task};
use crate::trial::{ArenaTrial, Trajectory};
use lcs::{Tcs, TcsConfig, Xtcs, XtcsConfig};
use serde::{Deserialize, Serialize};

/// The learning system of a rig experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArenaSystem {
    /// TCS (strength-based, on-line trials only).
    Tcs,
    /// X-TCS (accuracy-based, explore/exploit alternation).
    Xtcs,
    /// Tabular Q-learning on a fixed grid (`qlearn.k` bins per LDR).
    Qlearn,
}

impl ArenaSystem {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ArenaSystem::Tcs => "tcs",
            ArenaSystem::Xtcs => "xtcs",
            ArenaSystem::Qlearn => "qlearn",
        }
    }
}

/// One rig experiment: everything a run needs except the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigExperiment {
    /// One or two objectives.
    pub task: Task,
    /// Learning system.
    pub system: ArenaSystem,
    /// Number of trials (X-TCS and Q-learning: explore + exploit together).
    pub trials: usize,
    /// Teleport the robot home after a trial instead of the wander (simulation only).
    pub teleport_home: bool,
    /// Trials whose path is kept (an empty list keeps none).
    pub capture: Vec<u32>,
    /// TCS parameters (used when `system = "tcs"`).
    pub tcs: TcsConfig,
    /// X-TCS parameters (used when `system = "xtcs"`).
    pub xtcs: XtcsConfig,
    /// Q-learning parameters (used when `system = "qlearn"`).
    pub qlearn: QConfig,
    /// Trial protocol (its `task` and `teleport_home` are taken from above).
    pub protocol: ProtocolConfig,
    /// Simulated components.
    pub sim: SimConfig,
}

impl Default for RigExperiment {
    fn default() -> Self {
        preset("xtcs-two").unwrap_or_else(|| RigExperiment {
            task: Task::Two,
            system: ArenaSystem::Xtcs,
            trials: 200,
            teleport_home: false,
            capture: Vec::new(),
            tcs: TcsConfig::default(),
            xtcs: XtcsConfig::default(),
            qlearn: QConfig::default(),
            protocol: ProtocolConfig::default(),
            sim: SimConfig::default(),
        })
    }
}

/// Names of the presets.
pub const PRESETS: &[&str] = &[
    "tcs-one",
    "tcs-two",
    "tcs-two-long",
    "xtcs-one",
    "xtcs-two",
    "qlearn-grid-3-one",
    "qlearn-grid-5-one",
    "qlearn-grid-9-one",
    "qlearn-grid-3-two",
    "qlearn-grid-5-two",
    "qlearn-grid-9-two",
];

/// The experiment of experiments.md's arena table by name (see [`PRESETS`]).
pub fn preset(name: &str) -> Option<RigExperiment> {
    let base = |task, system, trials: usize| RigExperiment {
        task,
        system,
        trials,
        teleport_home: false,
        capture: crate::keys::first_middle_last(trials),
        tcs: TcsConfig::default(),
        xtcs: XtcsConfig::default(),
        qlearn: QConfig::default(),
        protocol: ProtocolConfig::default(),
        sim: SimConfig::default(),
    };
    let tcs_one = TcsConfig {
        n: 600,
        s0: 10.0,
        beta: 0.2,
        sigma: 0.1,
        eta: 0.7,
        tau: 0.1,
        chi: 0.5,
        mu: 0.05,
        ..TcsConfig::default()
    };
    let e = match name {
        "tcs-one" => RigExperiment { tcs: tcs_one, ..base(Task::One, ArenaSystem::Tcs, 200) },
        "tcs-two" => RigExperiment { tcs: TcsConfig { n: 1200, ..tcs_one }, ..base(Task::Two, ArenaSystem::Tcs, 200) },
        "tcs-two-long" => RigExperiment {
            tcs: TcsConfig { n: 2000, sigma: 0.05, eta: 0.1, ..tcs_one },
            ..base(Task::Two, ArenaSystem::Tcs, 1000)
        },
        "xtcs-one" => RigExperiment {
            xtcs: XtcsConfig { n: 600, sigma: 0.1, eta: 0.7, ..XtcsConfig::for_reward_range(1000.0) },
            ..base(Task::One, ArenaSystem::Xtcs, 200)
        },
        "xtcs-two" => RigExperiment {
            xtcs: XtcsConfig { n: 2000, sigma: 0.05, eta: 0.1, ..XtcsConfig::for_reward_range(10000.0) },
            ..base(Task::Two, ArenaSystem::Xtcs, 200)
        },
        _ => {
            let rest = name.strip_prefix("qlearn-grid-")?;
            let (k, task) = rest.split_once('-')?;
            let k: usize = k.parse().ok()?;
            let (task, sigma, eta) = match task {
                "one" => (Task::One, 0.1, 0.7),
                "two" => (Task::Two, 0.05, 0.1),
                _ => return None,
            };
            RigExperiment {
                qlearn: QConfig { k, sigma, eta, ..QConfig::default() },
                ..base(task, ArenaSystem::Qlearn, 200)
            }
        }
    };
    Some(e)
}

/// What one run produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's seed.
    pub seed: u64,
    /// Experiment name of the system (`tcs`, `xtcs`, `qlearn`).
    pub system: ArenaSystem,
    /// Task.
    pub task: Task,
    /// Every trial's record, in order.
    pub trials: Vec<ArenaTrial>,
    /// Paths of the captured trials.
    pub trajectories: Vec<Trajectory>,
    /// Simulated time of the whole run, s.
    pub sim_time_s: f64,
    /// The learner's calibration.
    pub calibration: Option<Calibration>,
    /// The learning system's statistics at the end.
    pub stats: AgentStats,
    /// The computed optimal band of time to goal, s (one-objective geometry; see
    /// [`crate::optimal`]).
    pub optimal_band_s: [f64; 2],
    /// Why the actions of each finished trial ended, one record per trial
    /// ([`crate::TrialProtocol::action_ends`]; empty in a run written before they were
    /// counted).
    #[serde(default)]
    pub action_ends: Vec<crate::learner::ActionEnds>,
}

/// A run of a process graph as its learner finished it: what the run folder is written from
/// (`lcsbot run` writes the folder, with the plots, from the learner's `run.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinishedRun {
    /// The experiment's name (`[run] experiment`).
    pub experiment: String,
    /// The experiment with every override of `[run]` applied.
    pub cfg: RigExperiment,
    /// The run.
    pub result: RunResult,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// In lockstep, the rounds that went on without every answer (0: the trials are the ones
    /// the in-process run gives); `None` outside lockstep.
    pub lockstep_skips: Option<u64>,
    /// Trials abandoned mid-flight because the learner missed samples (run again, not
    /// counted; a learner restarted from its checkpoint abandons the trial in flight too,
    /// not counted here).
    #[serde(default)]
    pub abandoned_trials: u64,
}

impl FinishedRun {
    /// The file in the run folder that holds it.
    pub const FILE: &'static str = "run.json";
}

/// Why an experiment could not run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ExperimentError {
    /// A learning-system parameter is invalid.
    #[error("{system} config: {reason}")]
    Config {
        /// System name.
        system: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The rig failed.
    #[error(transparent)]
    Rig(#[from] RigError),
}

/// Builds the learning system of `cfg` (its own stream of `seed`).
pub fn build_agent(cfg: &RigExperiment, seed: u64) -> Result<Box<dyn CycleAgent>, ExperimentError> {
    let dims = match cfg.task {
        Task::One => 3,
        Task::Two => 4,
    };
    let agent_seed = stream_seed(seed, "agent");
    let bad = |system, e: String| ExperimentError::Config { system, reason: e };
    Ok(match cfg.system {
        ArenaSystem::Tcs => {
            let sys = Tcs::new(cfg.tcs.clone(), 3, dims, agent_seed).map_err(|e| bad("tcs", e.to_string()))?;
            Box::new(LcsAgent::new(sys, cfg.tcs.sigma))
        }
        ArenaSystem::Xtcs => {
            let sys = Xtcs::new(cfg.xtcs.clone(), 3, dims, agent_seed).map_err(|e| bad("xtcs", e.to_string()))?;
            Box::new(LcsAgent::new(sys, cfg.xtcs.sigma))
        }
        ArenaSystem::Qlearn => Box::new(
            QLearner::new(cfg.qlearn.clone(), dims, crate::rng::stream(seed, "agent"))
                .map_err(|e| bad("qlearn", e.0))?,
        ),
    })
}

/// The trial schedule of `cfg` for `seed`.
pub fn build_plan(cfg: &RigExperiment, seed: u64) -> Vec<crate::schedule::TrialPlan> {
    let alternation = match cfg.system {
        ArenaSystem::Tcs => Alternation::OnlineOnly,
        ArenaSystem::Xtcs | ArenaSystem::Qlearn => Alternation::Alternate,
    };
    plan(cfg.task, alternation, cfg.trials, &mut crate::rng::stream(seed, "schedule"))
}

/// The trial protocol of `cfg`: its `protocol` section with the experiment's task and
/// teleport.
pub fn protocol_of(cfg: &RigExperiment) -> ProtocolConfig {
    ProtocolConfig { task: cfg.task, teleport_home: cfg.teleport_home, ..cfg.protocol.clone() }
}

/// The learner (trial protocol + learning system) of `cfg` for `seed`, exactly as the
/// in-process rig builds it: the learner service runs this one.
pub fn build_learner(cfg: &RigExperiment, seed: u64) -> Result<crate::learner::TrialProtocol, ExperimentError> {
    protocol_with(cfg, build_agent(cfg, seed)?, seed)
        .map_err(|e| ExperimentError::Config { system: cfg.system.name(), reason: e.to_string() })
}

/// The trial protocol of `cfg` for `seed` driving `agent`: what [`build_learner`] and
/// [`RigExperiment::validate`] build.
fn protocol_with(
    cfg: &RigExperiment,
    agent: Box<dyn CycleAgent>,
    seed: u64,
) -> Result<crate::learner::TrialProtocol, crate::learner::LearnerError> {
    let protocol = learner_protocol(&cfg.sim, protocol_of(cfg));
    crate::learner::TrialProtocol::new(
        protocol,
        agent,
        build_plan(cfg, seed),
        crate::rng::stream(seed, "learner.wander"),
    )
}

impl RigExperiment {
    /// Every check a run of this experiment makes before its first tick, in the order the
    /// simulator's rig makes them (its learning system's parameters, the set-up of
    /// [`SimConfig::check`], the trial protocol's parameters), without building the pen:
    /// what an override is checked against.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let agent = build_agent(self, 0)?;
        self.sim.check()?;
        protocol_with(self, agent, 0).map_err(RigError::from)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_match_experiments_md() {
        for name in PRESETS {
            let p = preset(name).unwrap_or_else(|| panic!("{name}"));
            assert_eq!(p.capture, vec![0, (p.trials / 2) as u32, (p.trials - 1) as u32]);
        }
        let t = preset("tcs-two-long").unwrap();
        assert_eq!(
            (t.system, t.task, t.trials, t.tcs.n, t.tcs.sigma, t.tcs.eta),
            (ArenaSystem::Tcs, Task::Two, 1000, 2000, 0.05, 0.1)
        );
        let x = preset("xtcs-two").unwrap();
        assert_eq!((x.xtcs.n, x.xtcs.sigma, x.xtcs.eta, x.xtcs.eps0, x.trials), (2000, 0.05, 0.1, 100.0, 200));
        let x1 = preset("xtcs-one").unwrap();
        assert_eq!((x1.task, x1.xtcs.n, x1.xtcs.sigma, x1.xtcs.eta, x1.xtcs.eps0), (Task::One, 600, 0.1, 0.7, 10.0));
        let q = preset("qlearn-grid-9-two").unwrap();
        assert_eq!((q.system, q.qlearn.k, q.task), (ArenaSystem::Qlearn, 9, Task::Two));
        assert!(preset("qlearn-grid-x-two").is_none() && preset("nope").is_none());
    }

    #[test]
    fn config_round_trips_and_rejects_unknown_keys() {
        let cfg = preset("tcs-one").unwrap();
        let text = serde_json::to_string(&cfg).unwrap();
        let back: RigExperiment = serde_json::from_str(&text).unwrap();
        assert_eq!(back, cfg);
        let partial: RigExperiment =
            serde_json::from_str(r#"{"system": "qlearn", "trials": 3, "qlearn": {"k": 3}}"#).unwrap();
        assert_eq!((partial.system, partial.trials, partial.qlearn.k), (ArenaSystem::Qlearn, 3, 3));
        assert!(serde_json::from_str::<RigExperiment>(r#"{"trails": 3}"#).is_err());
    }

    #[test]
    fn bad_system_parameters_are_typed_errors() {
        let mut cfg = preset("qlearn-grid-3-one").unwrap();
        cfg.qlearn.k = 1;
        assert!(matches!(cfg.validate(), Err(ExperimentError::Config { system: "qlearn", .. })));
        let mut cfg = preset("xtcs-one").unwrap();
        cfg.xtcs.beta = 0.0;
        assert!(matches!(cfg.validate(), Err(ExperimentError::Config { system: "xtcs", .. })));
    }
}
