//! The pen's physics: the robot's differential drive with motor lag and slip, wall
//! contacts, bumpers, IR proximity beams, and the light field (lamp + drifting ambient).
//!
//! [`World`] owns simulated time. It advances in fixed steps of `dt_ns` (10 ms default);
//! all times are integer nanoseconds so that schedules never drift.
//!
//! Modelling choices (arena.md marks them "model"; each is a field of [`PhysicsConfig`]):
//! - **Drive**: wheel base 0.26 m; forward is 0.30 m/s on both wheels. The learner's left
//!   and right actions are **arcs** by default (arena.md "The robot"): both wheels forward,
//!   the outer at `turn_outer_mps` = 0.30 m/s, the inner at `turn_inner_mps` = 0.10 m/s, so
//!   the robot turns at (0.30 − 0.10)/0.26 ≈ 0.77 rad/s while its centre moves at 0.20 m/s
//!   (radius 0.26 m). [`Turn::Spin`] keeps the old turn on the spot at `turn_radps`
//!   = 1.5 rad/s (wheel speeds ±0.195 m/s). The calibration's turn away from the lamp, the
//!   orientation before a trial and the return-home wander always spin or veer, whatever
//!   `turn` says. Each wheel follows its target through a first-order lag,
//!   `v += (target - v)(1 - exp(-dt/τ))`, τ = 0.1 s. Slip: each wheel's ground speed is
//!   `v (1 + s)`, `s` a per-wheel Gaussian process (exponentially correlated, time constant
//!   0.5 s, standard deviation 0.03), so slip makes the robot veer a little instead of
//!   averaging away tick by tick.
//! - **Integration**: exact arc of constant (v, ω) over one step.
//! - **Walls**: the disc's centre is clamped to `[r, L - r]` on each axis (no penetration; the
//!   tangential part of the motion is kept, so the robot slides along a wall it meets at an
//!   angle). A bumper is on when the tick's intended motion was stopped by a wall whose
//!   contact point lies on that front half (left half: contact bearing in [0°, 90°) from the
//!   heading, right half: (-90°, 0°]; straight ahead within ±10° presses both). Pushing
//!   into a wall therefore keeps the bumper on; turning on the spot against it does not.
//! - **IR**: beams from the centre at +30°, 0°, -30°; on when the wall is within 0.10 m of
//!   the robot's rim along the beam.
//! - **Light**: the lamp is at mast height, so the distance is planar (floored at 0.05 m).
//!   Illuminance on a sensor facing `u`: `I0 cos^n(θ) / d² + A` for θ < 90° (zero behind),
//!   θ the angle between `u` and the bearing to the lamp; n = 3.
//!   - **Lamp** `I0` ([`LAMP_INTENSITY_CD`] ≈ 3,024 cd, i.e. lx·m²): two 500 W linear
//!     halogen lamps (R7s, 118 mm), about 9,500 lm each as sold (the usual catalogue figure
//!     for a 500 W R7s tube; 19 lm/W), each in a floodlight reflector that sends its light
//!     into roughly the front half-space, so toward the pen the luminous intensity is about
//!     2 × 9,500 lm / 2π sr. Reflector losses (typically 20-40%) are left out: the figure
//!     is the upper end of a plausible range, and [`PhysicsConfig::lamp_ratio_at_home`]
//!     with the lab's `lamp_ratio` key varies the ratio that matters.
//!   - **Ambient** `A` (`ambient_lux`, 100 lx): a room lit by daylight, the pen away from
//!     the windows. Outdoor diffuse daylight under an overcast sky is on the order of
//!     10,000 lx, and the daylight factor inside a daylit room is about 1-5% (2% is the
//!     usual design minimum of a "daylit" room), so 100-500 lx; 100 lx is the low end,
//!     which favours the lamp the least among daylit rooms we would call dim.
//!   - **Ratio at home**: at the home tile's centre (1.35, 0.27), 2.43 m from the lamp,
//!     the centre LDR facing the lamp gets 3,024 / 2.43² ≈ 512 lx from the lamp against
//!     100 lx ambient, a lamp-to-ambient ratio of about 5.1 (the old model, 100 lx·m²
//!     against 20 lx, had 0.85: the lamp only matched the ambient at home).
//!   - The ambient is an Ornstein–Uhlenbeck walk around `ambient_lux` (time constant 300 s,
//!     stationary spread `ambient_drift_rel_sd` = 10% of the mean) plus rare jumps
//!     (Poisson, one per 300 s on average, ±10-30% of the mean, `ambient_jump_rel`, which
//!     then relax back through the same walk), clamped to 40-200% of the mean
//!     (`ambient_bounds_rel`). The spread, jumps and bounds are fractions of the mean so
//!     that varying the ambient (the ratio) scales them with it; at 20 lx they are exactly
//!     the old absolute figures (2 lx, 2-6 lx, 8-40 lx). Drift and jumps are switchable
//!     and seeded.
//! - **LDR**: `R = R0 E^-0.7`, R0 = 1e5 Ω·lx^0.7 (≈ 4 kΩ at 100 lx facing away from the
//!   lamp, ≈ 0.04 kΩ next to it); the 2% multiplicative noise is added by
//!   [`crate::SensorSim`].
use crate::geom::{wrap_angle, LAMP_XY, PEN_SIDE_M, ROBOT_RADIUS_M};
use crate::rng::{stream, Gauss};
use msgs::{Header, RobotPose};
use rand::Rng;
use serde::{Deserialize, Serialize};

pub use robot::config::{PhysicsConfig, PhysicsError, Turn, HOME_CENTRE_XY, LAMP_INTENSITY_CD};

/// Offsets of the three LDRs from the heading: left, centre, right (radians).
pub const LDR_OFFSETS_RAD: [f64; 3] = [std::f64::consts::FRAC_PI_4, 0.0, -std::f64::consts::FRAC_PI_4];
/// Offsets of the three IR beams from the heading: left, centre, right (radians).
pub const IR_OFFSETS_RAD: [f64; 3] = [std::f64::consts::FRAC_PI_6, 0.0, -std::f64::consts::FRAC_PI_6];

/// The robot's pose, metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad, in (-pi, pi].
    pub heading: f64,
}

/// The simulated pen with one robot in it (serialisable: its whole state, streams included,
/// for a group checkpoint).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct World {
    cfg: PhysicsConfig,
    dt_s: f64,
    lag_a: f64,
    slip_a: f64,
    slip_b: f64,
    amb_a: f64,
    amb_b: f64,
    jump_p: f64,
    tick: u64,
    time_ns: u64,
    pose: Pose,
    target: [f64; 2],
    wheel: [f64; 2],
    slip: [f64; 2],
    ambient: f64,
    bumper: [bool; 2],
    slip_gauss: Gauss,
    amb_gauss: Gauss,
    pose_seq: u64,
}

impl World {
    /// A world at time 0 with the robot at `pose`, wheels at rest. The slip and ambient
    /// streams are derived from `run_seed`.
    pub fn new(cfg: PhysicsConfig, run_seed: u64, pose: Pose) -> Result<Self, PhysicsError> {
        cfg.validate()?;
        let dt_s = cfg.dt_ns as f64 * 1e-9;
        let slip_a = (-dt_s / cfg.slip_tau_s).exp();
        let amb_a = (-dt_s / cfg.ambient_tau_s).exp();
        Ok(Self {
            dt_s,
            lag_a: 1.0 - (-dt_s / cfg.motor_tau_s).exp(),
            slip_a,
            slip_b: cfg.slip_sd * (1.0 - slip_a * slip_a).sqrt(),
            amb_a,
            amb_b: cfg.ambient_drift_sd_lux() * (1.0 - amb_a * amb_a).sqrt(),
            jump_p: 1.0 - (-dt_s / cfg.ambient_jump_mean_s).exp(),
            tick: 0,
            time_ns: 0,
            pose: Pose { heading: wrap_angle(pose.heading), ..pose },
            target: [0.0; 2],
            wheel: [0.0; 2],
            slip: [0.0; 2],
            ambient: cfg.ambient_lux,
            bumper: [false; 2],
            slip_gauss: Gauss::new(stream(run_seed, "world.slip")),
            amb_gauss: Gauss::new(stream(run_seed, "world.ambient")),
            pose_seq: 0,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PhysicsConfig {
        &self.cfg
    }
    /// Simulated time, ns.
    pub fn time_ns(&self) -> u64 {
        self.time_ns
    }
    /// Number of steps taken.
    pub fn tick(&self) -> u64 {
        self.tick
    }
    /// The robot's true pose.
    pub fn pose(&self) -> Pose {
        self.pose
    }
    /// Current ground-truth wheel speeds (after lag, before slip), m/s: left, right.
    pub fn wheel_speeds(&self) -> [f64; 2] {
        self.wheel
    }
    /// Current ambient illuminance, lx.
    pub fn ambient_lux(&self) -> f64 {
        self.ambient
    }
    /// Bumper flags of the last step: left, right.
    pub fn bumpers(&self) -> [bool; 2] {
        self.bumper
    }

    /// Sets the wheel targets, m/s (the motor driver's output).
    pub fn set_wheel_targets(&mut self, left_mps: f64, right_mps: f64) {
        self.target = [left_mps, right_mps];
    }

    /// Puts the robot at `pose` at rest (simulation only: calibration placement,
    /// teleport-home). The centre is clamped inside the pen.
    pub fn teleport(&mut self, pose: Pose) {
        let (lo, hi) = (ROBOT_RADIUS_M, PEN_SIDE_M - ROBOT_RADIUS_M);
        self.pose = Pose { x: pose.x.clamp(lo, hi), y: pose.y.clamp(lo, hi), heading: wrap_angle(pose.heading) };
        self.wheel = [0.0; 2];
        self.bumper = [false; 2];
    }

    /// Advances one step of `dt_ns`.
    pub fn step(&mut self) {
        let dt = self.dt_s;
        for i in 0..2 {
            self.wheel[i] += (self.target[i] - self.wheel[i]) * self.lag_a;
            if self.cfg.slip_sd > 0.0 {
                self.slip[i] = self.slip_a * self.slip[i] + self.slip_b * self.slip_gauss.sample();
            }
        }
        let vl = self.wheel[0] * (1.0 + self.slip[0]);
        let vr = self.wheel[1] * (1.0 + self.slip[1]);
        let v = 0.5 * (vl + vr);
        let w = (vr - vl) / self.cfg.wheel_base_m;
        let th = self.pose.heading;
        let dth = w * dt;
        // Exact arc for constant (v, w); the straight-line limit when w is tiny.
        let (dx, dy) = if dth.abs() < 1e-9 {
            (v * dt * th.cos(), v * dt * th.sin())
        } else {
            let r = v / w;
            (r * ((th + dth).sin() - th.sin()), -r * ((th + dth).cos() - th.cos()))
        };
        self.pose.heading = wrap_angle(th + dth);
        let (lo, hi) = (ROBOT_RADIUS_M, PEN_SIDE_M - ROBOT_RADIUS_M);
        let nx = self.pose.x + dx;
        let ny = self.pose.y + dy;
        let cx = nx.clamp(lo, hi);
        let cy = ny.clamp(lo, hi);
        self.bumper = [false; 2];
        // A wall stopped motion along an axis: press the bumper half facing it. Pushes
        // below 10 µm per step (the lag's exponential tail after a stop) do not count.
        const EPS: f64 = 1e-5;
        let hits = [
            (nx < lo - EPS, std::f64::consts::PI),
            (nx > hi + EPS, 0.0),
            (ny < lo - EPS, -std::f64::consts::FRAC_PI_2),
            (ny > hi + EPS, std::f64::consts::FRAC_PI_2),
        ];
        for (hit, normal) in hits {
            if hit {
                self.press(normal);
            }
        }
        self.pose.x = cx;
        self.pose.y = cy;
        self.step_ambient();
        self.tick += 1;
        self.time_ns += self.cfg.dt_ns;
    }

    fn press(&mut self, wall_dir: f64) {
        let rel = wrap_angle(wall_dir - self.pose.heading);
        let both = 10f64.to_radians();
        let half = std::f64::consts::FRAC_PI_2;
        if rel.abs() <= both {
            self.bumper = [true, true];
        } else if rel > 0.0 && rel < half {
            self.bumper[0] = true;
        } else if rel < 0.0 && rel > -half {
            self.bumper[1] = true;
        }
    }

    fn step_ambient(&mut self) {
        let base = self.cfg.ambient_lux;
        if self.cfg.ambient_drift {
            let dev = self.ambient - base;
            self.ambient = base + self.amb_a * dev + self.amb_b * self.amb_gauss.sample();
        }
        if self.cfg.ambient_jumps {
            let rng = self.amb_gauss.rng();
            if rng.random::<f64>() < self.jump_p {
                let [a, b] = self.cfg.ambient_jump_lux();
                let size = a + (b - a) * rng.random::<f64>();
                let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
                self.ambient += sign * size;
            }
        }
        let [lo, hi] = self.cfg.ambient_bounds_lux();
        self.ambient = self.ambient.clamp(lo, hi);
    }

    /// Illuminance at LDR `i` (0 left, 1 centre, 2 right), lx, noise-free.
    pub fn illuminance(&self, i: usize) -> f64 {
        let dir = self.pose.heading + LDR_OFFSETS_RAD[i];
        let dx = LAMP_XY.0 - self.pose.x;
        let dy = LAMP_XY.1 - self.pose.y;
        let d = (dx * dx + dy * dy).sqrt().max(0.05);
        let cos = (dir.cos() * dx + dir.sin() * dy) / d;
        let lamp = if cos > 0.0 { self.cfg.lamp_intensity * cos.powi(self.cfg.lobe_power) / (d * d) } else { 0.0 };
        lamp + self.ambient
    }

    /// Noise-free LDR resistance of sensor `i`, Ω.
    pub fn ldr_ohm(&self, i: usize) -> f64 {
        self.cfg.ldr_r0 * self.illuminance(i).powf(-self.cfg.ldr_gamma)
    }

    /// IR flags: left, centre, right (a wall within `ir_range_m` of the rim along the beam).
    pub fn ir(&self) -> [bool; 3] {
        let mut out = [false; 3];
        for (o, off) in out.iter_mut().zip(IR_OFFSETS_RAD) {
            *o = self.wall_distance(self.pose.heading + off) - ROBOT_RADIUS_M <= self.cfg.ir_range_m;
        }
        out
    }

    /// Distance from the robot's centre to the wall along direction `dir`, m.
    pub fn wall_distance(&self, dir: f64) -> f64 {
        let (c, s) = (dir.cos(), dir.sin());
        let mut t = f64::INFINITY;
        if c > 1e-12 {
            t = t.min((PEN_SIDE_M - self.pose.x) / c);
        } else if c < -1e-12 {
            t = t.min(-self.pose.x / c);
        }
        if s > 1e-12 {
            t = t.min((PEN_SIDE_M - self.pose.y) / s);
        } else if s < -1e-12 {
            t = t.min(-self.pose.y / s);
        }
        t
    }

    /// The pose as a wire message stamped with the current time (its own sequence).
    pub fn pose_msg(&mut self) -> RobotPose {
        let m = RobotPose {
            header: Header::new(self.pose_seq, self.time_ns),
            x_m: self.pose.x as f32,
            y_m: self.pose.y as f32,
            heading_rad: self.pose.heading as f32,
            _pad: 0,
        };
        self.pose_seq += 1;
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(x: f64, y: f64, heading: f64) -> World {
        World::new(PhysicsConfig::default(), 11, Pose { x, y, heading }).unwrap()
    }

    fn run(w: &mut World, secs: f64) {
        let n = (secs / (w.config().dt_ns as f64 * 1e-9)).round() as usize;
        for _ in 0..n {
            w.step();
        }
    }

    #[test]
    fn forward_one_second_from_rest_and_at_speed() {
        let mut w = world(0.8, 1.0, 0.0);
        let v = w.config().forward_mps;
        w.set_wheel_targets(v, v);
        run(&mut w, 1.0);
        // From rest a first-order lag loses v·τ(1 - e^{-1/τ}) = 0.30·0.1 = 0.03 m.
        let moved = w.pose().x - 0.8;
        assert!((moved - 0.27).abs() < 0.012, "from rest moved {moved}");
        assert!((w.pose().y - 1.0).abs() < 0.01, "drifted sideways");
        // At full speed 1 s moves 0.30 m along the heading (slip ±3% at most a few mm).
        let p0 = w.pose();
        run(&mut w, 1.0);
        let p1 = w.pose();
        let along = (p1.x - p0.x) * p0.heading.cos() + (p1.y - p0.y) * p0.heading.sin();
        assert!((along - 0.30).abs() < 0.012, "at speed moved {along}");
    }

    #[test]
    fn forward_follows_the_heading() {
        let h = 2.0_f64;
        let mut w = world(1.35, 1.0, h);
        let v = w.config().forward_mps;
        w.set_wheel_targets(v, v);
        run(&mut w, 1.0);
        let p = w.pose();
        let (dx, dy) = (p.x - 1.35, p.y - 1.0);
        let bearing = dy.atan2(dx);
        assert!((bearing - h).abs() < 0.05, "bearing {bearing}");
    }

    #[test]
    fn turning_moves_no_distance_and_turns_at_rate() {
        let mut w = world(1.35, 1.35, 0.0);
        let u = w.config().turn_wheel_mps();
        w.set_wheel_targets(-u, u);
        run(&mut w, 0.5);
        let h0 = w.pose().heading;
        run(&mut w, 1.0);
        let p = w.pose();
        let dist = ((p.x - 1.35).powi(2) + (p.y - 1.35).powi(2)).sqrt();
        assert!(dist < 0.01, "turn on the spot moved {dist}");
        let turned = wrap_angle(p.heading - h0);
        assert!((turned - 1.5).abs() < 0.08, "turned {turned}");
    }

    #[test]
    fn wall_stops_the_robot_and_presses_the_bumper() {
        let mut w = world(2.0, 1.35, 0.0);
        let v = w.config().forward_mps;
        w.set_wheel_targets(v, v);
        run(&mut w, 4.0);
        let p = w.pose();
        assert!((p.x - (PEN_SIDE_M - ROBOT_RADIUS_M)).abs() < 1e-9, "x {}", p.x);
        assert_eq!(w.bumpers(), [true, true], "pushing head-on presses both halves");
        assert!(w.ir()[1], "centre IR sees the wall");
        // Still pushing one more second: no penetration, bumper stays on.
        run(&mut w, 1.0);
        assert!(w.pose().x <= PEN_SIDE_M - ROBOT_RADIUS_M);
        assert_eq!(w.bumpers(), [true, true]);
        // Stop pushing: once the wheels have spun down, the bumper releases.
        w.set_wheel_targets(0.0, 0.0);
        run(&mut w, 2.0);
        assert_eq!(w.bumpers(), [false, false]);
    }

    #[test]
    fn oblique_contact_presses_one_half() {
        // Heading 30° left of the east wall's normal: the contact is on the right half.
        let mut w = world(2.3, 1.35, 30f64.to_radians());
        let v = w.config().forward_mps;
        w.set_wheel_targets(v, v);
        run(&mut w, 2.0);
        assert_eq!(w.bumpers(), [false, true]);
        assert!(w.pose().x <= PEN_SIDE_M - ROBOT_RADIUS_M);
    }

    #[test]
    fn ir_sees_walls_only_in_range() {
        let w = world(PEN_SIDE_M - ROBOT_RADIUS_M - 0.05, 1.35, 0.0);
        assert_eq!(w.ir(), [true, true, true]);
        let w = world(PEN_SIDE_M - ROBOT_RADIUS_M - 0.3, 1.35, 0.0);
        assert_eq!(w.ir(), [false, false, false]);
        // Facing away from the near wall: nothing.
        let w = world(PEN_SIDE_M - ROBOT_RADIUS_M - 0.05, 1.35, std::f64::consts::PI);
        assert_eq!(w.ir(), [false, false, false]);
    }

    #[test]
    fn light_rises_toward_the_lamp_and_falls_facing_away() {
        let north = std::f64::consts::FRAC_PI_2;
        let far = world(1.35, 0.4, north);
        let near = world(1.35, 2.0, north);
        let away = world(1.35, 2.0, -north);
        for i in 0..3 {
            assert!(near.illuminance(i) > far.illuminance(i));
            // Brighter light → lower resistance.
            assert!(near.ldr_ohm(i) < far.ldr_ohm(i));
            assert!(away.ldr_ohm(i) > near.ldr_ohm(i));
        }
        // Facing away every sensor sees only the ambient light.
        for i in 0..3 {
            assert!((away.illuminance(i) - away.ambient_lux()).abs() < 1e-12);
        }
        // Hand-computed: 0.7 m in front, centre sensor: I0/0.49 + A lx, I0 = 19000/2π cd.
        let (i0, a) = (19_000.0 / std::f64::consts::TAU, 100.0);
        let e = near.illuminance(1);
        assert!((e - (i0 / 0.49 + a)).abs() < 1e-9, "{e}");
        // Side sensors see the lamp at 45°: cos^3(45°) = 0.3536 of the centre's lamp term.
        let side = near.illuminance(0) - a;
        assert!((side - i0 / 0.49 * 0.5f64.sqrt().powi(3)).abs() < 1e-9);
    }

    #[test]
    fn ambient_drifts_within_bounds_and_is_seeded() {
        let mut a = world(1.0, 1.0, 0.0);
        let mut b = world(1.0, 1.0, 0.0);
        let mut moved = false;
        for _ in 0..100_000 {
            a.step();
            b.step();
            assert_eq!(a.ambient_lux(), b.ambient_lux());
            assert!((40.0..=200.0).contains(&a.ambient_lux()));
            moved |= (a.ambient_lux() - 100.0).abs() > 2.5;
        }
        assert!(moved, "the ambient level never drifted");
        let cfg = PhysicsConfig { ambient_drift: false, ambient_jumps: false, ..PhysicsConfig::default() };
        let mut c = World::new(cfg, 1, Pose { x: 1.0, y: 1.0, heading: 0.0 }).unwrap();
        for _ in 0..1000 {
            c.step();
        }
        assert_eq!(c.ambient_lux(), 100.0);
    }

    #[test]
    fn relative_ambient_figures_are_the_old_absolute_ones_at_20_lx() {
        // The model before the stated lamp: 20 lx, drift sd 2 lx, jumps 2-6 lx, bounds
        // 8-40 lx. The fractions must give exactly these floats, so old runs reproduce.
        let old = PhysicsConfig { ambient_lux: 20.0, ..PhysicsConfig::default() };
        assert_eq!(old.ambient_drift_sd_lux().to_bits(), 2.0f64.to_bits());
        assert_eq!(old.ambient_jump_lux().map(f64::to_bits), [2.0f64.to_bits(), 6.0f64.to_bits()]);
        assert_eq!(old.ambient_bounds_lux().map(f64::to_bits), [8.0f64.to_bits(), 40.0f64.to_bits()]);
        // And they scale with the mean.
        let d = PhysicsConfig::default();
        assert_eq!(
            (d.ambient_drift_sd_lux(), d.ambient_jump_lux(), d.ambient_bounds_lux()),
            (10.0, [10.0, 30.0], [40.0, 200.0])
        );
    }

    #[test]
    fn lamp_ratio_at_home_by_hand() {
        // Home centre (1.35, 0.27), lamp (1.35, 2.70): 2.43 m.
        let d = PhysicsConfig::default();
        let lamp = 2.0 * 9500.0 / (2.0 * std::f64::consts::PI) / (2.43 * 2.43);
        assert!((d.lamp_lux_at_home() - lamp).abs() < 1e-9, "{}", d.lamp_lux_at_home());
        assert!((d.lamp_ratio_at_home() - lamp / 100.0).abs() < 1e-12);
        assert!((d.lamp_ratio_at_home() - 5.1214).abs() < 1e-3);
        // The old pen: 100 lx·m² against 20 lx, the lamp below the ambient at home.
        let old = PhysicsConfig { lamp_intensity: 100.0, ambient_lux: 20.0, ..d.clone() };
        assert!((old.lamp_ratio_at_home() - 100.0 / 5.9049 / 20.0).abs() < 1e-12);
        // Setting the ratio sets the ambient, and the world agrees at the home centre.
        let mut c = d.clone();
        c.set_lamp_ratio_at_home(2.0);
        assert!((c.ambient_lux - lamp / 2.0).abs() < 1e-9 && (c.lamp_ratio_at_home() - 2.0).abs() < 1e-12);
        let w = World::new(c.clone(), 1, Pose { x: 1.35, y: 0.27, heading: std::f64::consts::FRAC_PI_2 }).unwrap();
        assert!((w.illuminance(1) - w.ambient_lux() - c.lamp_lux_at_home()).abs() < 1e-9);
    }

    #[test]
    fn an_arc_whose_inner_wheel_is_faster_is_rejected_by_name() {
        let cfg = PhysicsConfig { turn_inner_mps: 0.35, ..PhysicsConfig::default() };
        let e = cfg.validate().unwrap_err();
        assert!(matches!(e, PhysicsError::Param { name: "turn_inner_mps", .. }), "{e}");
        assert!(e.to_string().contains("turn_inner_mps"));
        let ok = PhysicsConfig { turn_inner_mps: 0.30, ..PhysicsConfig::default() };
        assert!(ok.validate().is_ok());
    }

    #[test]
    fn an_arc_moves_and_turns_at_its_rate() {
        // Outer 0.30, inner 0.10 m/s on a 0.26 m base: ω = 0.2/0.26 rad/s, v = 0.2 m/s.
        let mut w = world(1.35, 1.35, 0.0);
        let c = w.config().clone();
        w.set_wheel_targets(c.turn_inner_mps, c.turn_outer_mps);
        run(&mut w, 0.5);
        let (p0, h0) = (w.pose(), w.pose().heading);
        run(&mut w, 1.0);
        let p = w.pose();
        let turned = wrap_angle(p.heading - h0);
        assert!((turned - 0.2 / 0.26).abs() < 0.05, "turned {turned}");
        let moved = ((p.x - p0.x).powi(2) + (p.y - p0.y).powi(2)).sqrt();
        // The chord of a 0.2 m arc of radius 0.26 m.
        assert!((moved - 2.0 * 0.26 * (0.5 * 0.2 / 0.26f64).sin()).abs() < 0.01, "moved {moved}");
    }

    #[test]
    fn bad_config_is_an_error() {
        let cfg = PhysicsConfig { motor_tau_s: 0.0, ..PhysicsConfig::default() };
        assert!(matches!(
            World::new(cfg, 1, Pose { x: 1.0, y: 1.0, heading: 0.0 }),
            Err(PhysicsError::Param { name: "motor_tau_s", .. })
        ));
    }
}
