//! The whole simulated rig in one process: arena, sensors, tile monitor, motor driver and
//! learner wired in one deterministic loop.
//!
//! # The message-order contract (one tick)
//!
//! Tick `k` takes simulated time from `t_k = k·dt` to `t_{k+1}`. Every message carries the
//! stamp of the time at which it is produced. In this order:
//!
//! 1. **arena → arena (teleport)**: if the learner emitted `Ended` or `Calibrated` during
//!    tick `k-1` and `teleport_home` is on, the arena puts the robot, at rest, at a seeded
//!    uniform pose on the reachable part of the home tile (stream `"rig.teleport"`).
//! 2. **motor-driver**: takes the newest [`msgs::MotorCommand`] it has received (the one the
//!    learner emitted in tick `k-1`, stamped `t_k`), runs its watchdog against `t_k`, and
//!    hands wheel targets to the arena.
//! 3. **arena**: steps the physics by `dt` to `t_{k+1}` and publishes the
//!    [`msgs::RobotPose`] stamped `t_{k+1}` — on *every* tick, not only on sample ticks.
//! 4. **tile-monitor**: receives that pose and publishes zero or one
//!    [`msgs::TileReport`] stamped `t_{k+1}` (it needs every tick's pose, in order: its
//!    query timing falls on ticks).
//! 5. **sensors**: when `t_{k+1}` is a multiple of the sensor period, sample the arena and
//!    publish one [`msgs::SensorSample`] stamped `t_{k+1}`. [`crate::SensorSim`] reads the
//!    [`crate::World`] itself (the light field is not on the wire), so in a graph the
//!    sensors `sim` back-end runs inside the arena process, after the step, with its own
//!    stream `"sensors.ldr_noise"`.
//! 6. **learner**: receives the tile report of step 4 (if any) *before* the sample of step 5
//!    (if any), handles the sample and publishes exactly one [`msgs::MotorCommand`]
//!    stamped `t_{k+1}` per sample, plus any [`msgs::TrialEvent`]s, which the motor driver
//!    and the arena use from tick `k+1` on (steps 1 and 2).
//!
//! A multi-process lockstep graph that delivers the same messages in this order gives an
//! identical trial log: every service's output depends only on its inputs' contents and
//! order, each random stream is private to one service and derived from the run seed by
//! name ([`crate::rng::stream`]), and no service reads a clock other than message stamps.
//! The learner needs only that each tile report stamped at or before a sample reaches it
//! before that sample; the motor driver and arena need the tick-`k` command and events
//! before tick `k+1`'s step.
//!
//! Sequence numbers: each publisher counts its own messages from 0 (poses per tick, reports
//! per completed query, samples per sample, commands per sample, events per event).
//!
//! Initial state: the robot next to the lamp facing it for the calibration, at
//! (1.35, 2.70 − 0.15 − 0.05) heading north; the monitor's first query starts at the
//! first pose (t_1).
use crate::agent::CycleAgent;
use crate::geom::{reachable_rect, LAMP_XY, ROBOT_RADIUS_M};
use crate::learner::{LearnerError, ProtocolConfig, TrialProtocol};
use crate::monitor::{MonitorConfig, TileMonitorSim};
use crate::motor::{MotorConfig, MotorDriver};
use crate::rng::{stream, StreamRng};
use crate::schedule::TrialPlan;
use crate::sensors::{SensorConfig, SensorSim};
use crate::world::{PhysicsConfig, PhysicsError, Pose, World};
use msgs::{Tile, TrialEvent, TrialEventKind};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The record of one trial, built from the learner's [`TrialEvent`]s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArenaTrial {
    /// Trial index, from 0.
    pub trial: u32,
    /// Explore (true) or exploit trial.
    pub explore: bool,
    /// Internal energy level.
    pub energy: f64,
    /// Goal tile reached (`None` on timeout).
    pub goal: Option<Tile>,
    /// Reached the correct goal.
    pub success: bool,
    /// Time from the learner's start to the monitor's goal report, s (`None` on timeout).
    pub time_to_goal_s: Option<f64>,
    /// Actions (drop-decision cycles).
    pub actions: u32,
    /// Return-home time, s.
    pub return_home_s: f64,
    /// Discounted reward given (0 on timeout).
    pub reward: f64,
    /// Simulated time of the learner's start, s.
    pub start_s: f64,
}

impl ArenaTrial {
    /// Column names of [`ArenaTrial::csv_row`].
    pub const CSV_HEADER: &'static str =
        "trial,explore,energy,goal,success,time_to_goal_s,actions,return_home_s,reward,start_s";

    /// How the trial ended, for a log line: `success at black in 12.3 s`, `failure: wrong
    /// goal white in 8.5 s`, or `failure: timed out after 30 s` (`timeout_s`, the
    /// protocol's timeout: a timed-out record has no time to goal).
    pub fn outcome(&self, timeout_s: f64) -> String {
        match (self.goal, self.time_to_goal_s) {
            (Some(g), Some(t)) if self.success => format!("success at {} in {t:.1} s", g.name()),
            (Some(g), Some(t)) => format!("failure: wrong goal {} in {t:.1} s", g.name()),
            (Some(g), None) => format!("failure: {}", g.name()),
            (None, _) => format!("failure: timed out after {timeout_s} s"),
        }
    }

    /// One CSV line (no newline): the goal as `black`/`white`/`none`, booleans as 0/1, an
    /// empty `time_to_goal_s` on timeout.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:.6},{},{},{},{},{:.3},{:.6},{:.3}",
            self.trial,
            u8::from(self.explore),
            self.energy,
            self.goal.unwrap_or(Tile::None).name(),
            u8::from(self.success),
            self.time_to_goal_s.map(|t| format!("{t:.3}")).unwrap_or_default(),
            self.actions,
            self.return_home_s,
            self.reward,
            self.start_s
        )
    }
}

/// Builds [`ArenaTrial`]s from a stream of [`TrialEvent`]s (the same in one process or
/// from the `trial` topic of a process graph).
#[derive(Debug, Clone, Default)]
pub struct TrialLog {
    records: Vec<ArenaTrial>,
    open: Option<ArenaTrial>,
    started_s: f64,
}

impl TrialLog {
    /// An empty log.
    pub fn new() -> Self {
        Self::default()
    }
    /// Takes one event; returns the record completed by it (on `Home`).
    pub fn push(&mut self, e: &TrialEvent) -> Option<&ArenaTrial> {
        match e.kind() {
            TrialEventKind::Started => self.started_s = e.header.stamp_s(),
            TrialEventKind::Ended => {
                let goal = Tile::from_code(e.goal).filter(|&t| t != Tile::None);
                self.open = Some(ArenaTrial {
                    trial: e.trial,
                    explore: e.explore != 0,
                    energy: f64::from(e.energy),
                    goal,
                    success: e.success != 0,
                    time_to_goal_s: goal.map(|_| f64::from(e.time_to_goal_s)),
                    actions: e.actions,
                    return_home_s: 0.0,
                    reward: f64::from(e.reward),
                    start_s: self.started_s,
                });
            }
            TrialEventKind::Home => {
                if let Some(mut r) = self.open.take() {
                    r.return_home_s = f64::from(e.return_home_s);
                    self.records.push(r);
                    return self.records.last();
                }
            }
            _ => {}
        }
        None
    }
    /// The completed records.
    pub fn records(&self) -> &[ArenaTrial] {
        &self.records
    }
    /// Takes the completed records out.
    pub fn into_records(self) -> Vec<ArenaTrial> {
        self.records
    }
}

/// Where the robot was, for drawings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PosePoint {
    /// Simulated time since the trial's start, s.
    pub t_s: f64,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
}

/// The path of one trial, from the learner's start to the goal report or timeout, one
/// point per sensor sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Trial index.
    pub trial: u32,
    /// Points in time order.
    pub points: Vec<PosePoint>,
}

/// Parameters of the simulated components.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Physics.
    pub physics: PhysicsConfig,
    /// Sensor sampler.
    pub sensors: SensorConfig,
    /// Tile monitor.
    pub monitor: MonitorConfig,
    /// Motor driver.
    pub motor: MotorConfig,
}

/// Why the rig stopped.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RigError {
    /// Bad physics parameters.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// The learner failed.
    #[error(transparent)]
    TrialProtocol(#[from] LearnerError),
    /// The sensor period is not a positive multiple of the physics step.
    #[error(
        "sensor period sim.sensors.period_ns = {period_ns} ns is not a positive whole number of physics steps (sim.physics.dt_ns = {dt_ns} ns)"
    )]
    SensorPeriod {
        /// Sensor period.
        period_ns: u64,
        /// Physics step.
        dt_ns: u64,
    },
    /// The sensor period is longer than the motor watchdog, so the wheels would stop
    /// between two commands.
    #[error(
        "sensor period sim.sensors.period_ns = {period_ns} ns is longer than the motor watchdog sim.motor.watchdog_ns = {watchdog_ns} ns (the wheels would stop between samples)"
    )]
    SensorPeriodBeyondWatchdog {
        /// Sensor period.
        period_ns: u64,
        /// Motor watchdog.
        watchdog_ns: u64,
    },
    /// No trial finished within the simulated-time guard.
    #[error("trial {trial} did not finish within {limit_s} s of simulated time")]
    Stalled {
        /// The trial in flight.
        trial: usize,
        /// The guard, s.
        limit_s: f64,
    },
}

/// The in-process rig.
pub struct Rig {
    world: World,
    sensors: SensorSim,
    monitor: TileMonitorSim,
    driver: MotorDriver,
    learner: TrialProtocol,
    teleport: bool,
    teleport_pending: bool,
    teleport_rng: StreamRng,
    log: TrialLog,
    tick_events: Vec<TrialEvent>,
    all_events: Vec<TrialEvent>,
    capture: Vec<u32>,
    trajectories: Vec<Trajectory>,
    capturing: Option<(Trajectory, f64)>,
    stall_limit_ns: u64,
}

impl std::fmt::Debug for Rig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rig").field("time_ns", &self.world.time_ns()).field("learner", &self.learner).finish()
    }
}

/// The learner's protocol for a simulated robot: its action set is the robot's, so the wheel
/// speeds, the turning rate and the kind of turn (arc or spin, with its wheel speeds) come
/// from the physics. The in-process rig and the learner service
/// both build their learner through this.
pub fn learner_protocol(sim: &SimConfig, mut protocol: ProtocolConfig) -> ProtocolConfig {
    protocol.forward_mps = sim.physics.forward_mps as f32;
    protocol.turn_wheel_mps = sim.physics.turn_wheel_mps() as f32;
    protocol.turn_radps = sim.physics.turn_radps;
    protocol.turn = sim.physics.turn;
    protocol.turn_outer_mps = sim.physics.turn_outer_mps as f32;
    protocol.turn_inner_mps = sim.physics.turn_inner_mps as f32;
    protocol
}

/// Where the calibration starts: next to the lamp (5 cm from the wall), facing it.
pub fn calibration_pose() -> Pose {
    Pose { x: LAMP_XY.0, y: LAMP_XY.1 - ROBOT_RADIUS_M - 0.05, heading: std::f64::consts::FRAC_PI_2 }
}

/// A seeded uniform pose on the reachable part of the home tile, any heading.
pub fn random_home_pose(rng: &mut StreamRng) -> Pose {
    let r = reachable_rect(Tile::Home).unwrap_or(crate::geom::tile_rect(2, 0));
    Pose {
        x: r.x0 + (r.x1 - r.x0) * rng.random::<f64>(),
        y: r.y0 + (r.y1 - r.y0) * rng.random::<f64>(),
        heading: std::f64::consts::TAU * rng.random::<f64>() - std::f64::consts::PI,
    }
}

impl Rig {
    /// A rig for `plan` driven by `agent`, all streams derived from `run_seed`.
    /// `protocol.teleport_home` also switches the arena's teleport on.
    pub fn new(
        sim: SimConfig,
        mut protocol: ProtocolConfig,
        agent: Box<dyn CycleAgent>,
        plan: Vec<TrialPlan>,
        run_seed: u64,
    ) -> Result<Self, RigError> {
        let dt = sim.physics.dt_ns;
        let period = sim.sensors.period_ns;
        if dt == 0 || period == 0 || !period.is_multiple_of(dt) {
            return Err(RigError::SensorPeriod { period_ns: period, dt_ns: dt });
        }
        if period > sim.motor.watchdog_ns {
            return Err(RigError::SensorPeriodBeyondWatchdog { period_ns: period, watchdog_ns: sim.motor.watchdog_ns });
        }
        protocol = learner_protocol(&sim, protocol);
        let teleport = protocol.teleport_home;
        let stall_limit_ns = ((protocol.timeout_s + 3600.0) * 1e9) as u64;
        let world = World::new(sim.physics, run_seed, calibration_pose())?;
        let learner = TrialProtocol::new(protocol, agent, plan, stream(run_seed, "learner.wander"))?;
        Ok(Self {
            world,
            sensors: SensorSim::new(sim.sensors, run_seed),
            monitor: TileMonitorSim::new(sim.monitor, run_seed),
            driver: MotorDriver::new(sim.motor),
            learner,
            teleport,
            teleport_pending: false,
            teleport_rng: stream(run_seed, "rig.teleport"),
            log: TrialLog::new(),
            tick_events: Vec::with_capacity(4),
            all_events: Vec::new(),
            capture: Vec::new(),
            trajectories: Vec::new(),
            capturing: None,
            stall_limit_ns,
        })
    }

    /// Record the paths of these trials.
    pub fn capture_trials(&mut self, trials: &[u32]) {
        self.capture = trials.to_vec();
    }
    /// The world (read-only).
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The learner (read-only).
    pub fn learner(&self) -> &TrialProtocol {
        &self.learner
    }
    /// Every trial event so far, in order.
    pub fn events(&self) -> &[TrialEvent] {
        &self.all_events
    }
    /// Completed trial records so far.
    pub fn records(&self) -> &[ArenaTrial] {
        self.log.records()
    }
    /// Captured trajectories so far.
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }
    /// Simulated time, s.
    pub fn sim_time_s(&self) -> f64 {
        self.world.time_ns() as f64 * 1e-9
    }

    /// One tick in the order of the module docs.
    pub fn tick(&mut self) -> Result<(), RigError> {
        if self.teleport_pending {
            let p = random_home_pose(&mut self.teleport_rng);
            self.world.teleport(p);
            self.teleport_pending = false;
        }
        let (targets, _state) = self.driver.update(self.world.time_ns());
        self.world.set_wheel_targets(f64::from(targets.left_mps), f64::from(targets.right_mps));
        self.world.step();
        let pose = self.world.pose_msg();
        if let Some(report) = self.monitor.poll(&pose) {
            self.learner.on_tile_report(&report);
        }
        if self.sensors.due(self.world.time_ns()) {
            let sample = self.sensors.sample(&self.world);
            self.tick_events.clear();
            let cmd = self.learner.on_sample(&sample, &mut self.tick_events)?;
            self.driver.on_command(&cmd);
            if let Some((traj, t0)) = self.capturing.as_mut() {
                let p = self.world.pose();
                traj.points.push(PosePoint { t_s: sample.header.stamp_s() - *t0, x: p.x, y: p.y, heading: p.heading });
            }
            for i in 0..self.tick_events.len() {
                let e = self.tick_events[i];
                self.handle_event(&e);
            }
        }
        Ok(())
    }

    fn handle_event(&mut self, e: &TrialEvent) {
        match e.kind() {
            TrialEventKind::Ended | TrialEventKind::Calibrated if self.teleport => {
                self.teleport_pending = true;
            }
            _ => {}
        }
        match e.kind() {
            TrialEventKind::Started if self.capture.contains(&e.trial) => {
                let p = self.world.pose();
                let t = Trajectory {
                    trial: e.trial,
                    points: vec![PosePoint { t_s: 0.0, x: p.x, y: p.y, heading: p.heading }],
                };
                self.capturing = Some((t, e.header.stamp_s()));
            }
            TrialEventKind::Ended => {
                if let Some((t, _)) = self.capturing.take() {
                    self.trajectories.push(t);
                }
            }
            _ => {}
        }
        self.log.push(e);
        self.all_events.push(*e);
    }

    /// Runs until `n` more trials have completed (robot back home) or the run is finished.
    pub fn run_trials(&mut self, n: usize) -> Result<Vec<ArenaTrial>, RigError> {
        let first = self.log.records().len();
        let target = first + n;
        let mut last_progress = self.world.time_ns();
        let mut seen = first;
        while self.log.records().len() < target && !self.learner.finished() {
            self.tick()?;
            if self.log.records().len() != seen {
                seen = self.log.records().len();
                last_progress = self.world.time_ns();
            }
            if self.world.time_ns() - last_progress > self.stall_limit_ns {
                return Err(RigError::Stalled {
                    trial: self.learner.trial_index(),
                    limit_s: self.stall_limit_ns as f64 * 1e-9,
                });
            }
        }
        Ok(self.log.records()[first..].to_vec())
    }
}
