//! Simulation of the robot pen: physics, sensors, tile monitor, and the learner's trial logic.
//!
//! The pen of arena.md (a 2.70 m square of 5 × 5 tiles with a lamp on the north wall and
//! three power-monitored tiles) and its robot (a 0.30 m differential-drive disc with three
//! LDRs, three IR beams and two bumpers), simulated on fixed steps of simulated time, plus
//! the learner's trial protocol driving TCS, X-TCS or a tabular Q-learning baseline through
//! the drop-decision cycle. Every service of services.md is a plain type that consumes and
//! produces `msgs` types ([`World`] → [`SensorSim`] → [`TrialProtocol`] → [`MotorDriver`] →
//! [`World`], and [`World`] → [`TileMonitorSim`] → [`TrialProtocol`]), so the same logic runs in
//! one process ([`Rig`]) or as separate processes; [`rig`] documents the message order a
//! lockstep graph must keep to reproduce a run exactly.
//!
//! Every random draw comes from a per-component stream derived from the run seed by name
//! ([`rng`]); no component reads a clock other than simulated time and message stamps.
//!
//! ```
//! // Ten trials of the one-objective X-TCS experiment, teleporting home to save time.
//! let mut cfg = arena::preset("xtcs-one").unwrap();
//! cfg.trials = 10;
//! cfg.teleport_home = true;
//! let r = arena::run(&cfg, 42).unwrap();
//! assert_eq!(r.trials.len(), 10);
//! let (lo, hi) = arena::optimal_band(&cfg.sim);
//! assert!(lo < hi);
//! let svg = arena::pen_svg("xtcs-one, seed 42", &r.trajectories, &[]);
//! assert!(svg.contains("<polyline"));
//! ```
//!
//! # Layout
//! - [`geom`]: pen, tiles, lamp, robot size.
//! - [`world`]: the physics ([`World`], [`PhysicsConfig`]): drive (arc or spin turns,
//!   [`Turn`]), lag, slip, walls, bumpers, IR, light field (the lamp's stated source, the
//!   ambient level and their ratio at home) with ambient drift and jumps, LDR model.
//! - [`sensors`]: [`SensorSim`], the world → [`msgs::SensorSample`] sampler with LDR noise.
//! - [`monitor`]: [`TileMonitorSim`], pose → [`msgs::TileReport`] with the supplies' polling
//!   latency; [`latency_bounds`].
//! - [`motor`]: [`MotorDriver`], [`msgs::MotorCommand`] → wheel targets with a watchdog.
//! - [`calib`]: [`Calibration`], bright/dark ends → [0.2, 0.8].
//! - [`schedule`]: explore/exploit and energy of every trial.
//! - [`agent`]: the [`CycleAgent`] step API and the [`QLearner`] baseline.
//! - [`lcs_agent`]: TCS and X-TCS of `lcs` as [`CycleAgent`]s.
//! - [`learner`]: [`TrialProtocol`], the trial protocol (calibration, orient, trials, rewards,
//!   timeout, wander home).
//! - [`rig`]: [`Rig`], everything in one deterministic loop; [`ArenaTrial`], [`TrialLog`],
//!   [`Trajectory`]; the message-order contract.
//! - [`experiment`]: [`RigExperiment`] config, presets, [`run`] → [`RunResult`].
//! - [`keys`]: `KEY=VALUE` overrides of an experiment (the lab's `--set`, a graph's `[run]`).
//! - [`optimal`]: the optimal band of time to goal.
//! - [`svg`]: [`pen_svg`], the pen with the robot's paths.
//! - [`pen_env`]: [`PenEnv`], the pen as a step environment for an outside agent (Gymnasium).
//! - [`rng`]: seeded per-component streams.
#![deny(missing_docs)]

pub mod agent;
pub mod calib;
pub mod experiment;
pub mod geom;
pub mod keys;
pub mod lcs_agent;
pub mod learner;
pub mod monitor;
pub mod motor;
pub mod optimal;
pub mod pen_env;
pub mod rig;
pub mod rng;
pub mod schedule;
pub mod sensors;
pub mod svg;
pub mod world;

pub use agent::{AgentEnd, AgentError, AgentStats, CycleAgent, Offer, OfferNote, QConfig, QLearner};
pub use calib::{Calibration, CalibrationError};
pub use experiment::{
    build_rig, preset, run, ArenaSystem, ExperimentError, FinishedRun, RigExperiment, RunResult, PRESETS,
};
pub use lcs_agent::LcsAgent;
pub use learner::{ActionEnds, BumperReading, BumperSource, LearnerError, ProtocolConfig, TrialProtocol, WanderConfig};
pub use monitor::{latency_bounds, MonitorConfig, TileMonitorSim};
pub use motor::{MotorConfig, MotorDriver, WheelTargets};
pub use optimal::{optimal_band, optimal_band_for};
pub use pen_env::{PenEnv, PenError, PenStep, StepInfo};
pub use rig::{ArenaTrial, Rig, RigError, SimConfig, Trajectory, TrialLog};
pub use schedule::{plan, Alternation, Task, TrialPlan};
pub use sensors::{SensorConfig, SensorSim};
pub use svg::pen_svg;
pub use world::{PhysicsConfig, PhysicsError, Pose, Turn, World, LAMP_INTENSITY_CD};
