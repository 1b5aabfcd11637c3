//! The sensors service's simulation back-end: [`World`] → [`SensorSample`] at a fixed rate.
use crate::rng::{stream, Gauss};
use crate::world::World;
use msgs::{Header, SensorSample, WorldState};

pub use robot::config::SensorConfig;

/// Samples the world's LDRs (with noise), IR beams and bumpers.
///
/// A sample is due at every world time that is a multiple of `period_ns` (after the world
/// has stepped to it); its stamp is that time and its sequence number counts samples.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SensorSim {
    cfg: SensorConfig,
    seq: u64,
    noise: Gauss,
}

impl SensorSim {
    /// A sampler whose noise stream is derived from `run_seed`.
    pub fn new(cfg: SensorConfig, run_seed: u64) -> Self {
        Self { cfg, seq: 0, noise: Gauss::new(stream(run_seed, "sensors.ldr_noise")) }
    }
    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }
    /// True when a sample is due at time `now_ns`.
    pub fn due(&self, now_ns: u64) -> bool {
        now_ns.is_multiple_of(self.cfg.period_ns)
    }
    /// Takes one sample of `world` at its current time.
    pub fn sample(&mut self, world: &World) -> SensorSample {
        self.sample_state(&Self::world_state(world))
    }
    /// The noiseless sensor state of `world` at its current time: what the arena process
    /// publishes for the sensors process (`world/state`).
    pub fn world_state(world: &World) -> WorldState {
        let ir = world.ir();
        let b = world.bumpers();
        WorldState {
            header: Header::new(0, world.time_ns()),
            ldr_ohm: [world.ldr_ohm(0), world.ldr_ohm(1), world.ldr_ohm(2)],
            ir: [u8::from(ir[0]), u8::from(ir[1]), u8::from(ir[2])],
            bumper: [u8::from(b[0]), u8::from(b[1])],
            _pad: [0; 3],
        }
    }
    /// Takes one sample from a noiseless world state (the sensors service's `sim` back-end):
    /// the same arithmetic and noise stream as [`SensorSim::sample`], so both give identical
    /// samples.
    pub fn sample_state(&mut self, w: &WorldState) -> SensorSample {
        let mut ldr = [0f32; 3];
        for (i, r) in ldr.iter_mut().enumerate() {
            let noise = 1.0 + self.cfg.ldr_noise * self.noise.sample();
            // Noise never flips the sign of a resistance.
            *r = (w.ldr_ohm[i] * noise.max(0.01)) as f32;
        }
        let s = SensorSample {
            header: Header::new(self.seq, w.header.stamp_ns),
            ldr_ohm: ldr,
            ir: w.ir,
            bumper: w.bumper,
            _pad: [0; 3],
        };
        self.seq += 1;
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{PhysicsConfig, Pose};

    fn state(stamp_ns: u64, ldr_ohm: [f64; 3]) -> WorldState {
        WorldState { header: Header::new(99, stamp_ns), ldr_ohm, ir: [1, 0, 1], bumper: [0, 1], _pad: [0; 3] }
    }

    #[test]
    fn due_at_every_multiple_of_the_period_only() {
        let s = SensorSim::new(SensorConfig::default(), 1);
        assert_eq!(s.config().period_ns, 50_000_000, "20 Hz by default");
        for t in [0, 50_000_000, 100_000_000, 30_000_000_000] {
            assert!(s.due(t), "{t}");
        }
        for t in [1, 10_000_000, 49_999_999, 50_000_001, 90_000_000] {
            assert!(!s.due(t), "{t}");
        }
        // 5 Hz: one sample in 200 ms; over one second of 10 ms physics steps, five samples.
        let s = SensorSim::new(SensorConfig { period_ns: 200_000_000, ..SensorConfig::default() }, 1);
        let due: Vec<u64> = (1..=100).map(|k| k * 10_000_000).filter(|&t| s.due(t)).collect();
        assert_eq!(due, [200_000_000, 400_000_000, 600_000_000, 800_000_000, 1_000_000_000]);
    }

    #[test]
    fn samples_count_from_zero_and_carry_the_state_stamp_and_flags() {
        let mut s = SensorSim::new(SensorConfig::default(), 1);
        for (k, t) in [50_000_000u64, 100_000_000, 250_000_000].into_iter().enumerate() {
            let out = s.sample_state(&state(t, [1e3; 3]));
            // The world state's own sequence number (99) is not the sample's.
            assert_eq!(out.header, Header::new(k as u64, t));
            assert_eq!((out.ir, out.bumper, out._pad), ([1, 0, 1], [0, 1], [0; 3]));
        }
    }

    #[test]
    fn ldr_noise_is_two_percent_multiplicative_from_its_own_stream() {
        assert_eq!(SensorConfig::default().ldr_noise, 0.02);
        let ohm = [1e3, 2.5e4, 3e5];
        // The first sample, by hand: R (1 + 0.02 z) for the first three deviates of the
        // stream "sensors.ldr_noise" of the run seed.
        let mut z = Gauss::new(stream(7, "sensors.ldr_noise"));
        let want: Vec<f32> = ohm.iter().map(|r| (r * (1.0 + 0.02 * z.sample())) as f32).collect();
        let mut s = SensorSim::new(SensorConfig::default(), 7);
        assert_eq!(s.sample_state(&state(0, ohm)).ldr_ohm[..], want[..]);
        // The relative deviation has mean 0 and sd 0.02 whatever the resistance.
        let n = 20_000;
        let mut dev = [[0.0; 2]; 3];
        for _ in 0..n {
            let out = s.sample_state(&state(0, ohm));
            for i in 0..3 {
                let d = f64::from(out.ldr_ohm[i]) / ohm[i] - 1.0;
                dev[i][0] += d / n as f64;
                dev[i][1] += d * d / n as f64;
            }
        }
        for (i, [mean, sq]) in dev.into_iter().enumerate() {
            let sd = (sq - mean * mean).sqrt();
            assert!(mean.abs() < 0.0005, "sensor {i}: mean {mean}");
            assert!((sd - 0.02).abs() < 0.0005, "sensor {i}: sd {sd}");
        }
        // No noise: the resistance itself (rounded to f32 on the wire).
        let mut quiet = SensorSim::new(SensorConfig { ldr_noise: 0.0, ..SensorConfig::default() }, 7);
        assert_eq!(quiet.sample_state(&state(0, ohm)).ldr_ohm, [1e3, 2.5e4, 3e5]);
    }

    #[test]
    fn noise_is_floored_at_one_percent_of_the_resistance() {
        // arena.md gives only the 2% noise; the floor is ours (a factor 1 + 0.02 z never
        // goes below 0.01 for |z| < 49, so it only shows at an absurd noise level): with
        // sd 1000%, about half the draws would make the resistance negative.
        let cfg = SensorConfig { ldr_noise: 10.0, ..SensorConfig::default() };
        let mut s = SensorSim::new(cfg, 3);
        let floor = (1e4 * 0.01) as f32;
        let mut floored = 0;
        for _ in 0..1000 {
            for r in s.sample_state(&state(0, [1e4; 3])).ldr_ohm {
                assert!(r >= floor, "{r}");
                floored += usize::from(r == floor);
            }
        }
        assert!((1300..1700).contains(&floored), "{floored} of 3000 at the floor");
    }

    #[test]
    fn sample_and_sample_state_over_the_wire_give_identical_samples() {
        // The in-process rig samples the world; the sensors service samples the world state
        // the arena publishes. Along a drive into the north wall (bumpers, IR), both give the
        // same samples bit for bit, the world state passing through the wire codec.
        let pose = Pose { x: 1.35, y: 2.0, heading: std::f64::consts::FRAC_PI_2 };
        let mut world = World::new(PhysicsConfig::default(), 5, pose).unwrap();
        let (mut direct, mut remote) =
            (SensorSim::new(SensorConfig::default(), 5), SensorSim::new(SensorConfig::default(), 5));
        world.set_wheel_targets(0.3, 0.3);
        let (mut n, mut bumped) = (0, false);
        for _ in 0..400 {
            world.step();
            if !direct.due(world.time_ns()) {
                continue;
            }
            let wire = msgs::encode(&SensorSim::world_state(&world)).unwrap();
            let got = remote.sample_state(&msgs::decode::<WorldState>(&wire).unwrap());
            let want = direct.sample(&world);
            assert_eq!(got, want, "sample {n}");
            assert_eq!(want.header.stamp_ns, world.time_ns());
            bumped |= want.bumped();
            n += 1;
        }
        assert_eq!(n, 80);
        assert!(bumped, "the drive never reached the wall");
    }
}
