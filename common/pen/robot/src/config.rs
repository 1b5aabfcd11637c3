//! The pen run's configuration as data: the robot's drive and the physics the simulator
//! models ([`PhysicsConfig`]), the sensor sampling ([`SensorConfig`]), the tile monitor's
//! polling ([`MonitorConfig`]) and the motor driver ([`MotorConfig`]), together
//! [`SimConfig`] (the `sim` section of an experiment, `sim.physics.dt_ns` and so on), with
//! the checks a run needs before it starts ([`SimConfig::check`]) and [`RigError`].
//!
//! Data only. The models that read these (the world, the LDR and tile models, the rig) are
//! the simulator's, `lcsbot-arena-sim`; they live here so that the learner, the graph's
//! services and the hardware side read a whole experiment without linking the simulator.
//! The robot side uses the drive part ([`learner_protocol`]: the action set is the robot's
//! wheels) and the sampling period; the physics part describes the simulated pen and is
//! documented, field by field, with its model in `arena::world`.
use crate::geom::LAMP_XY;
use crate::learner::{LearnerError, ProtocolConfig};
use crate::motor::MotorConfig;
use msgs::Tile;
use serde::{Deserialize, Serialize};

/// Luminous intensity of the lamps toward the pen, cd (= lx·m²): two 500 W R7s linear
/// halogen lamps of 9,500 lm each, each spreading into the front half-space (2π sr). See
/// the module docs.
pub const LAMP_INTENSITY_CD: f64 = 2.0 * 9500.0 / std::f64::consts::TAU;

/// Where the ratio of [`PhysicsConfig::lamp_ratio_at_home`] is taken: the home tile's
/// centre, m.
pub const HOME_CENTRE_XY: (f64, f64) = (1.35, 0.27);

/// How the learner's left and right actions drive the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Turn {
    /// Both wheels forward, the inner one slower (`turn_outer_mps`, `turn_inner_mps`):
    /// arena.md's default.
    #[default]
    Arc,
    /// On the spot at `turn_radps` (wheels at ± [`PhysicsConfig::turn_wheel_mps`]): the
    /// option for comparison, and the behaviour before arcs.
    Spin,
}

impl Turn {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Turn::Arc => "arc",
            Turn::Spin => "spin",
        }
    }
}

/// Parameters of the physics (defaults: arena.md plus the documented model choices).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Physics step, nanoseconds.
    pub dt_ns: u64,
    /// Forward speed, m/s.
    pub forward_mps: f64,
    /// Turning rate on the spot, rad/s (the calibration turn, the orientation, the
    /// wander's spins, and the learner's turns when `turn = "spin"`).
    pub turn_radps: f64,
    /// The learner's left/right actions: `"arc"` (default) or `"spin"`.
    pub turn: Turn,
    /// Outer wheel speed of an arc turn, m/s.
    pub turn_outer_mps: f64,
    /// Inner wheel speed of an arc turn, m/s (at most the outer one).
    pub turn_inner_mps: f64,
    /// Distance between the wheels, m.
    pub wheel_base_m: f64,
    /// Motor lag time constant, s.
    pub motor_tau_s: f64,
    /// Standard deviation of the relative wheel slip.
    pub slip_sd: f64,
    /// Correlation time of the slip, s.
    pub slip_tau_s: f64,
    /// IR range beyond the rim, m.
    pub ir_range_m: f64,
    /// Lamp intensity toward the pen, lx·m² (= cd).
    pub lamp_intensity: f64,
    /// Exponent of the cosine lobe of an LDR.
    pub lobe_power: i32,
    /// Mean ambient illuminance, lx.
    pub ambient_lux: f64,
    /// Slow ambient drift on.
    pub ambient_drift: bool,
    /// Stationary standard deviation of the drift, as a fraction of `ambient_lux`.
    pub ambient_drift_rel_sd: f64,
    /// Relaxation time of the drift, s.
    pub ambient_tau_s: f64,
    /// Rare ambient jumps on.
    pub ambient_jumps: bool,
    /// Mean time between jumps, s.
    pub ambient_jump_mean_s: f64,
    /// Smallest and largest jump size, as fractions of `ambient_lux` (the sign is random).
    pub ambient_jump_rel: [f64; 2],
    /// Bounds of the ambient level, as fractions of `ambient_lux`.
    pub ambient_bounds_rel: [f64; 2],
    /// LDR constant R0 in `R = R0 E^-gamma`, Ω·lx^gamma.
    pub ldr_r0: f64,
    /// LDR exponent gamma.
    pub ldr_gamma: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt_ns: 10_000_000,
            forward_mps: 0.30,
            turn_radps: 1.5,
            turn: Turn::Arc,
            turn_outer_mps: 0.30,
            turn_inner_mps: 0.10,
            wheel_base_m: 0.26,
            motor_tau_s: 0.1,
            slip_sd: 0.03,
            slip_tau_s: 0.5,
            ir_range_m: 0.10,
            lamp_intensity: LAMP_INTENSITY_CD,
            lobe_power: 3,
            ambient_lux: 100.0,
            ambient_drift: true,
            ambient_drift_rel_sd: 0.1,
            ambient_tau_s: 300.0,
            ambient_jumps: true,
            ambient_jump_mean_s: 300.0,
            ambient_jump_rel: [0.1, 0.3],
            ambient_bounds_rel: [0.4, 2.0],
            ldr_r0: 1.0e5,
            ldr_gamma: 0.7,
        }
    }
}

/// Why a physics configuration is unusable.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PhysicsError {
    /// A parameter is out of its range.
    #[error("physics parameter {name} = {value} is out of range ({why})")]
    Param {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What is required.
        why: &'static str,
    },
}

impl PhysicsConfig {
    /// Checks the ranges the model needs.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let pos = |name, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(PhysicsError::Param { name, value: v, why: "must be > 0" })
            }
        };
        let nonneg = |name, v: f64| {
            if v >= 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(PhysicsError::Param { name, value: v, why: "must be >= 0" })
            }
        };
        if self.dt_ns == 0 || self.dt_ns > 100_000_000 {
            return Err(PhysicsError::Param { name: "dt_ns", value: self.dt_ns as f64, why: "must be in 1..=100 ms" });
        }
        pos("forward_mps", self.forward_mps)?;
        pos("turn_radps", self.turn_radps)?;
        pos("turn_outer_mps", self.turn_outer_mps)?;
        if !(self.turn_inner_mps.is_finite() && self.turn_inner_mps.abs() <= self.turn_outer_mps) {
            return Err(PhysicsError::Param {
                name: "turn_inner_mps",
                value: self.turn_inner_mps,
                why: "must be at most turn_outer_mps (and at least -turn_outer_mps)",
            });
        }
        pos("wheel_base_m", self.wheel_base_m)?;
        pos("motor_tau_s", self.motor_tau_s)?;
        nonneg("slip_sd", self.slip_sd)?;
        pos("slip_tau_s", self.slip_tau_s)?;
        nonneg("ir_range_m", self.ir_range_m)?;
        pos("lamp_intensity", self.lamp_intensity)?;
        pos("ambient_lux", self.ambient_lux)?;
        nonneg("ambient_drift_rel_sd", self.ambient_drift_rel_sd)?;
        pos("ambient_tau_s", self.ambient_tau_s)?;
        pos("ambient_jump_mean_s", self.ambient_jump_mean_s)?;
        pos("ambient_bounds_rel[0]", self.ambient_bounds_rel[0])?;
        if !(self.ambient_bounds_rel[1] >= self.ambient_bounds_rel[0] && self.ambient_bounds_rel[1].is_finite()) {
            return Err(PhysicsError::Param {
                name: "ambient_bounds_rel[1]",
                value: self.ambient_bounds_rel[1],
                why: "must be >= the lower bound",
            });
        }
        nonneg("ambient_jump_rel[0]", self.ambient_jump_rel[0])?;
        nonneg("ambient_jump_rel[1]", self.ambient_jump_rel[1] - self.ambient_jump_rel[0])?;
        if !(0..=16).contains(&self.lobe_power) {
            return Err(PhysicsError::Param {
                name: "lobe_power",
                value: f64::from(self.lobe_power),
                why: "must be in 0..=16",
            });
        }
        pos("ldr_r0", self.ldr_r0)?;
        pos("ldr_gamma", self.ldr_gamma)
    }
    /// Wheel speed (m/s) that turns the robot on the spot at `turn_radps`.
    pub fn turn_wheel_mps(&self) -> f64 {
        self.turn_radps * self.wheel_base_m * 0.5
    }
    /// Stationary standard deviation of the ambient drift, lx.
    pub fn ambient_drift_sd_lux(&self) -> f64 {
        self.ambient_drift_rel_sd * self.ambient_lux
    }
    /// Smallest and largest ambient jump, lx.
    pub fn ambient_jump_lux(&self) -> [f64; 2] {
        self.ambient_jump_rel.map(|f| f * self.ambient_lux)
    }
    /// Bounds of the ambient level, lx.
    pub fn ambient_bounds_lux(&self) -> [f64; 2] {
        self.ambient_bounds_rel.map(|f| f * self.ambient_lux)
    }
    /// The lamp's illuminance, lx, on an LDR at the home tile's centre
    /// ([`HOME_CENTRE_XY`]) facing the lamp.
    pub fn lamp_lux_at_home(&self) -> f64 {
        let d2 = (LAMP_XY.0 - HOME_CENTRE_XY.0).powi(2) + (LAMP_XY.1 - HOME_CENTRE_XY.1).powi(2);
        self.lamp_intensity / d2.max(0.05 * 0.05)
    }
    /// The lamp-to-ambient ratio at home: [`PhysicsConfig::lamp_lux_at_home`] over the mean
    /// ambient `ambient_lux`.
    pub fn lamp_ratio_at_home(&self) -> f64 {
        self.lamp_lux_at_home() / self.ambient_lux
    }
    /// Sets `ambient_lux` so that [`PhysicsConfig::lamp_ratio_at_home`] is `ratio` (the
    /// lamp is kept; the drift, jumps and bounds follow as fractions of the ambient).
    pub fn set_lamp_ratio_at_home(&mut self, ratio: f64) {
        self.ambient_lux = self.lamp_lux_at_home() / ratio;
    }
}

/// Parameters of the sensor sampler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Sampling period, ns (20 Hz default; the lab's `sample_hz` sets it). Must be a whole
    /// number of physics steps and no longer than the motor watchdog (checked by the rig).
    pub period_ns: u64,
    /// Relative standard deviation of the multiplicative LDR noise (2%).
    pub ldr_noise: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self { period_ns: 50_000_000, ldr_noise: 0.02 }
    }
}

/// Order in which the supplies are polled (and of `TileReport::current_a`).
pub const SUPPLIES: [Tile; 3] = [Tile::Home, Tile::Black, Tile::White];

/// Parameters of the monitor model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MonitorConfig {
    /// Shortest and longest query time, s.
    pub query_s: [f64; 2],
    /// Idle current, A.
    pub idle_a: f64,
    /// Load step with the robot on the tile, A.
    pub load_a: f64,
    /// Current noise standard deviation, A.
    pub noise_a: f64,
}

impl Default for MonitorConfig {
    fn default() -> Self {
        Self { query_s: [0.3, 0.4], idle_a: 0.05, load_a: 0.40, noise_a: 0.01 }
    }
}

/// Shortest and longest delay, seconds, between the robot's centre entering (or leaving) a
/// monitored tile and the monitor reporting it, excluding the physics tick's rounding.
pub fn latency_bounds(cfg: &MonitorConfig) -> (f64, f64) {
    let [lo, hi] = cfg.query_s;
    (0.5 * lo, 3.0 * hi + 0.5 * hi)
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

impl SimConfig {
    /// The checks of a run's set-up, in the order the rig makes them: the sensor period a
    /// positive whole number of physics steps, no longer than the motor watchdog, and the
    /// physics in range.
    pub fn check(&self) -> Result<(), RigError> {
        let dt = self.physics.dt_ns;
        let period = self.sensors.period_ns;
        if dt == 0 || period == 0 || !period.is_multiple_of(dt) {
            return Err(RigError::SensorPeriod { period_ns: period, dt_ns: dt });
        }
        if period > self.motor.watchdog_ns {
            return Err(RigError::SensorPeriodBeyondWatchdog {
                period_ns: period,
                watchdog_ns: self.motor.watchdog_ns,
            });
        }
        Ok(self.physics.validate()?)
    }
}
