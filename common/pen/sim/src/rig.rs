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
use crate::learner::{ProtocolConfig, TrialProtocol};
use crate::monitor::TileMonitorSim;
use crate::motor::MotorDriver;
use crate::rng::{stream, StreamRng};
use crate::schedule::TrialPlan;
use crate::sensors::SensorSim;
use crate::world::{Pose, World};
use msgs::{Tile, TrialEvent, TrialEventKind};
use rand::Rng;

pub use robot::config::{learner_protocol, RigError, SimConfig};
pub use robot::trial::{ArenaTrial, PosePoint, Trajectory, TrialLog};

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
        sim.check()?;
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

#[cfg(test)]
mod tests {
    use serde::{de::DeserializeOwned, Serialize};

    fn bytes<T: Serialize>(v: &T) -> Vec<u8> {
        postcard::to_stdvec(v).expect("encode")
    }
    fn back<T: DeserializeOwned>(b: &[u8]) -> T {
        postcard::from_bytes(b).expect("decode")
    }

    /// A group checkpoint's promise, in one process: every component's state taken at a
    /// trial boundary, through bytes (postcard, as `service::checkpoint` writes them), into a
    /// rig built afresh from the same configuration, continues exactly as the original.
    #[test]
    fn every_component_restored_from_its_bytes_continues_exactly() {
        for teleport in [false, true] {
            restored_continues_exactly(teleport);
        }
    }

    fn restored_continues_exactly(teleport: bool) {
        let mut cfg = robot::preset("xtcs-two").expect("preset");
        robot::keys::set_trials(&mut cfg, 8).expect("trials");
        cfg.teleport_home = teleport;
        let mut a = crate::experiment::build_rig(&cfg, 11).expect("rig");
        a.run_trials(4).expect("first half");
        // On to the barrier of the graph's checkpoints: the robot home after trial 3.
        while a.learner.trial_index() < 4 {
            a.tick().expect("tick");
        }
        let saved = (
            bytes(&a.world),
            bytes(&a.sensors),
            bytes(&a.monitor),
            bytes(&a.driver),
            bytes(&a.learner.save_state().expect("learner state")),
            bytes(&(&a.teleport_rng, a.teleport_pending, &a.log)),
        );
        let mut b = crate::experiment::build_rig(&cfg, 11).expect("rig");
        b.world = back(&saved.0);
        b.sensors = back(&saved.1);
        b.monitor = back(&saved.2);
        b.driver = back(&saved.3);
        b.learner.restore_state(back(&saved.4)).expect("restore");
        (b.teleport_rng, b.teleport_pending, b.log) = back(&saved.5);
        let rest_a = a.run_trials(4).expect("second half");
        let rest_b = b.run_trials(4).expect("second half, restored");
        // A rig that ignored the restored state would run trials 0..3 again.
        assert_eq!(rest_a.iter().map(|r| r.trial).collect::<Vec<_>>(), vec![4, 5, 6, 7]);
        assert_eq!(rest_a, rest_b);
        assert_eq!(a.records(), b.records());
        assert_eq!((a.world.pose(), a.world.time_ns()), (b.world.pose(), b.world.time_ns()));
        assert_eq!(a.learner.save_state().expect("a"), b.learner.save_state().expect("b"));
    }
}
