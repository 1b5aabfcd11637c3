//! The robot side of the pen: what runs against the real robot as well as the simulated one.
//!
//! The study's trial protocol ([`TrialProtocol`]: calibration, orientation, the
//! drop-decision cycle, rewards, time-out, the wander home) driving TCS, X-TCS or a tabular
//! Q-learning baseline ([`CycleAgent`]), the calibration of the light sensors
//! ([`Calibration`]), the motor driver's logic ([`MotorDriver`]), the trial schedule, the
//! pen's geometry, and a pen run as data: [`RigExperiment`] with its presets (experiments.md's
//! arena rows) and `KEY=VALUE` overrides ([`keys`]), what a run produced ([`RunResult`],
//! [`FinishedRun`], [`ArenaTrial`]).
//!
//! The simulator (the world, the lamp, the LDR and tile models, the in-process rig) is
//! `lcsbot-arena-sim`, which builds on this crate and re-exports it; the learner service,
//! the motor driver and the graph runtime depend on this crate only. A run's configuration
//! includes the simulated components' parameters ([`SimConfig`]) as plain data, so a
//! learner can read any experiment without linking the simulator.
//!
//! Every random draw comes from a per-component stream derived from the run seed by name
//! ([`rng`]); nothing here reads a clock other than message stamps.
//!
//! ```
//! let cfg = robot::preset("xtcs-one").unwrap();
//! assert_eq!(cfg.trials, 200);
//! cfg.validate().unwrap();
//! let learner = robot::experiment::build_learner(&cfg, 42).unwrap();
//! assert!(learner.calibration().is_none());
//! let (lo, hi) = robot::optimal_band(&cfg.sim);
//! assert!(lo < hi);
//! ```
//!
//! # Layout
//! - [`geom`]: pen, tiles, lamp, robot size.
//! - [`config`]: [`SimConfig`] and its parts (drive and physics, sensors, tile monitor,
//!   motor driver) as data, [`SimConfig::check`], [`RigError`], [`learner_protocol`].
//! - [`motor`]: [`MotorDriver`], [`msgs::MotorCommand`] → wheel targets with a watchdog.
//! - [`calib`]: [`Calibration`], bright/dark ends → [0.2, 0.8].
//! - [`schedule`]: explore/exploit and energy of every trial.
//! - [`agent`]: the [`CycleAgent`] step API and the [`QLearner`] baseline.
//! - [`lcs_agent`]: TCS and X-TCS of `lcs` as [`CycleAgent`]s.
//! - [`learner`]: [`TrialProtocol`], the trial protocol.
//! - [`trial`]: [`ArenaTrial`], [`TrialLog`], [`Trajectory`].
//! - [`experiment`]: [`RigExperiment`] config, presets, the learner of an experiment
//!   ([`experiment::build_learner`]), [`RunResult`], [`FinishedRun`].
//! - [`keys`]: `KEY=VALUE` overrides of an experiment (the lab's `--set`, a graph's `[run]`).
//! - [`optimal`]: the optimal band of time to goal.
//! - [`rng`]: seeded per-component streams.
#![deny(missing_docs)]

pub mod agent;
pub mod calib;
pub mod config;
pub mod experiment;
pub mod geom;
pub mod keys;
pub mod lcs_agent;
pub mod learner;
pub mod motor;
pub mod optimal;
pub mod rng;
pub mod schedule;
pub mod trial;

pub use agent::{AgentEnd, AgentError, AgentStats, CycleAgent, Offer, OfferNote, QConfig, QLearner};
pub use calib::{Calibration, CalibrationError};
pub use config::{
    latency_bounds, learner_protocol, MonitorConfig, PhysicsConfig, PhysicsError, RigError, SensorConfig, SimConfig,
    Turn, LAMP_INTENSITY_CD,
};
pub use experiment::{preset, ArenaSystem, ExperimentError, FinishedRun, RigExperiment, RunResult, PRESETS};
pub use lcs_agent::LcsAgent;
pub use learner::{
    ActionEnds, BumperReading, BumperSource, LearnerError, ProtocolConfig, ProtocolState, TrialProtocol, WanderConfig,
};
pub use motor::{MotorConfig, MotorDriver, WheelTargets};
pub use optimal::{optimal_band, optimal_band_for};
pub use schedule::{plan, Alternation, Task, TrialPlan};
pub use trial::{ArenaTrial, PosePoint, Trajectory, TrialLog};
