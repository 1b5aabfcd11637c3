//! The simulated pen: physics, sensors, tile monitor, and the whole rig in one process.
//!
//! The pen of arena.md (a 2.70 m square of 5 × 5 tiles with a lamp on the north wall and
//! three power-monitored tiles) and its robot (a 0.30 m differential-drive disc with three
//! LDRs, three IR beams and two bumpers), simulated on fixed steps of simulated time. The
//! robot side — the learner's trial protocol driving TCS, X-TCS or a tabular Q-learning
//! baseline through the drop-decision cycle, the calibration, the motor driver, the
//! experiment as data with its presets and keys — is `lcsbot-robot`, re-exported here whole
//! (its modules and items keep their `arena::` paths). Every service of services.md is a
//! plain type that consumes and produces `msgs` types ([`World`] → [`SensorSim`] →
//! [`TrialProtocol`] → [`MotorDriver`] → [`World`], and [`World`] → [`TileMonitorSim`] →
//! [`TrialProtocol`]), so the same logic runs in one process ([`Rig`]) or as separate
//! processes; [`rig`] documents the message order a lockstep graph must keep to reproduce
//! a run exactly.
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
//! - [`world`]: the physics ([`World`]; its parameters [`PhysicsConfig`] are robot-side
//!   data): drive (arc or spin turns, [`Turn`]), lag, slip, walls, bumpers, IR, light field
//!   (the lamp's stated source, the ambient level and their ratio at home) with ambient
//!   drift and jumps, LDR model.
//! - [`sensors`]: [`SensorSim`], the world → [`msgs::SensorSample`] sampler with LDR noise.
//! - [`monitor`]: [`TileMonitorSim`], pose → [`msgs::TileReport`] with the supplies' polling
//!   latency; [`latency_bounds`].
//! - [`rig`]: [`Rig`], everything in one deterministic loop; the message-order contract.
//! - [`experiment`]: [`build_rig`], [`run`] → [`RunResult`] (with the robot side's
//!   [`RigExperiment`], presets and learner re-exported).
//! - [`svg`]: [`pen_svg`], the pen with the robot's paths.
//! - [`pen_env`]: [`PenEnv`], the pen as a step environment for an outside agent (Gymnasium).
//! - From `lcsbot-robot`: [`geom`], [`config`], [`motor`], [`calib`], [`schedule`], [`agent`],
//!   [`lcs_agent`], [`learner`], [`trial`], [`keys`], [`optimal`], [`rng`].
#![deny(missing_docs)]

pub mod experiment;
pub mod monitor;
pub mod pen_env;
pub mod rig;
pub mod sensors;
pub mod svg;
pub mod world;

pub use robot::*;
pub use robot::{agent, calib, config, geom, keys, lcs_agent, learner, motor, optimal, rng, schedule, trial};

pub use experiment::{build_rig, run};
pub use monitor::TileMonitorSim;
pub use pen_env::{PenEnv, PenError, PenStep, StepInfo};
pub use rig::Rig;
pub use sensors::SensorSim;
pub use svg::pen_svg;
pub use world::{Pose, World};
