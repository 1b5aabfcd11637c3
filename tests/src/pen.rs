//! A simulated pen behind pseudo-terminals: the robot's sensor board, its motor board and the
//! tile monitor's three supplies as the serial back-ends see real ones, driven by the arena
//! simulation in real time. The hardware graph (`launch/graphs/pen.toml`) runs against it
//! unchanged but for its port paths, so the whole hardware path — serial drivers, the tile
//! calibration, the learner on the monotonic clock — is tried without hardware.
//!
//! Every physics step (`sim.physics.dt_ns`, 10 ms), on the wall clock: the newest wheel
//! command the motor board received sets the wheel targets ([`hw::pty::FakeMotorBoard`]
//! acknowledges it), the world steps, each supply's current is its idle level plus the
//! robot's load when the robot is on its tile ([`hw::pty::FakeSupply`], which answers
//! `MEAS:CURR?` with it), and at each sensor period the sensor board writes one framed line
//! of the simulated LDRs, IR sensors and bumpers — once [`Pen::power_robot`] has been called
//! (a board that streamed while nobody read its port would fill the pty's buffer and block).
use arena::geom::monitored_tile_at;
use arena::monitor::SUPPLIES;
use arena::{SensorSim, SimConfig, World};
use hw::pty::{FakeDevice, FakeMotorBoard, FakeSupply, TempDir};
use hw::sensors::{SensorFrame, MAX_LDR_OHM};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the pen has done so far.
#[derive(Debug, Default)]
pub struct PenCounts {
    /// Sensor lines written.
    pub frames: AtomicU64,
    /// Wheel commands received by the motor board.
    pub commands: AtomicU64,
    /// Physics steps that found the robot on the home, black and white tiles.
    pub steps_on: [AtomicU64; 3],
}

/// The running pen; stops (and closes its devices) when dropped.
pub struct Pen {
    /// Path of the sensor board's port.
    pub sensors: String,
    /// Paths of the supplies' ports: home, black, white.
    pub supplies: [String; 3],
    /// Path of the motor board's port.
    pub motor: String,
    counts: Arc<PenCounts>,
    powered: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    _dir: TempDir,
}

impl Pen {
    /// Starts the pen of `sim` (an experiment's `sim` section), the world seeded by `seed`,
    /// the robot next to the lamp as for a calibration.
    pub fn start(sim: &SimConfig, seed: u64) -> std::io::Result<Pen> {
        let dir = TempDir::new("pen")?;
        let mut board = FakeDevice::new(dir.path(), "sensors")?;
        let sensors = board.path_str();
        let idle = sim.monitor.idle_a;
        let supplies = [
            FakeSupply::start(dir.path(), "home", "FAKE PSU home", idle)?,
            FakeSupply::start(dir.path(), "black", "FAKE PSU black", idle)?,
            FakeSupply::start(dir.path(), "white", "FAKE PSU white", idle)?,
        ];
        let motors = FakeMotorBoard::start(dir.path(), "motors")?;
        let paths = [supplies[0].path().to_string(), supplies[1].path().to_string(), supplies[2].path().to_string()];
        let motor = motors.path().to_string();
        let mut world = World::new(sim.physics.clone(), seed, arena::rig::calibration_pose())
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let mut sampler = SensorSim::new(sim.sensors.clone(), seed);
        let (load, dt) = (sim.monitor.load_a, Duration::from_nanos(sim.physics.dt_ns));
        let counts = Arc::new(PenCounts::default());
        let stop = Arc::new(AtomicBool::new(false));
        let powered = Arc::new(AtomicBool::new(false));
        let (c, sp, on_power) = (counts.clone(), stop.clone(), powered.clone());
        let thread = std::thread::Builder::new().name("pen".into()).spawn(move || {
            let t0 = Instant::now();
            let mut k: u32 = 0;
            while !sp.load(Ordering::SeqCst) {
                while let Some((_, cmd)) = motors.next_command(Instant::now()) {
                    world.set_wheel_targets(f64::from(cmd.left_mm_s) / 1000.0, f64::from(cmd.right_mm_s) / 1000.0);
                    c.commands.fetch_add(1, Ordering::SeqCst);
                }
                world.step();
                let p = world.pose();
                let on = monitored_tile_at(p.x, p.y);
                for (i, tile) in SUPPLIES.iter().enumerate() {
                    let loaded = on == *tile;
                    supplies[i].set_current(if loaded { idle + load } else { idle });
                    if loaded {
                        c.steps_on[i].fetch_add(1, Ordering::SeqCst);
                    }
                }
                if sampler.due(world.time_ns()) && on_power.load(Ordering::SeqCst) {
                    let s = sampler.sample(&world);
                    let n = c.frames.fetch_add(1, Ordering::SeqCst);
                    let ohm = |r: f32| (f64::from(r).round() as i64).clamp(1, MAX_LDR_OHM) as u32;
                    let f = SensorFrame {
                        seq: (n % 65_536) as u16,
                        ldr_ohm: [ohm(s.ldr_ohm[0]), ohm(s.ldr_ohm[1]), ohm(s.ldr_ohm[2])],
                        ir: s.ir,
                        bumper: s.bumper,
                    };
                    // A write fails only while nobody has the port open: the board talks on.
                    let _ = board.write(hw::sensors::encode(&f).as_bytes());
                }
                k += 1;
                let next = t0 + dt * k;
                if let Some(wait) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
        })?;
        Ok(Pen { sensors, supplies: paths, motor, counts, powered, stop, thread: Some(thread), _dir: dir })
    }

    /// Switches the robot on: its sensor board starts streaming.
    pub fn power_robot(&self) {
        self.powered.store(true, Ordering::SeqCst);
    }

    /// Counts so far.
    pub fn counts(&self) -> &PenCounts {
        &self.counts
    }
}

impl Drop for Pen {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
