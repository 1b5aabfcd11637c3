//! Seeded random streams: one generator per component, derived from the run seed.
//!
//! Each component (wheel slip, ambient light, LDR noise, monitor jitter, start poses,
//! energy schedule, wander, learner) draws from its own stream whose seed is a hash of the
//! run seed and the stream's name. Adding a component, or drawing more numbers in one,
//! therefore never shifts the numbers another component sees.
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The generator every component uses (small, fast, serialisable).
pub type StreamRng = Pcg64Mcg;

/// SplitMix64 finaliser: a well-mixed 64-bit hash step.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of the named stream of a run: FNV-1a of the name mixed with the run seed.
pub fn stream_seed(run_seed: u64, stream: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in stream.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    splitmix64(splitmix64(run_seed) ^ h)
}

/// The generator of the named stream of a run.
pub fn stream(run_seed: u64, name: &str) -> StreamRng {
    StreamRng::seed_from_u64(stream_seed(run_seed, name))
}

/// Standard normal deviates by the Box–Muller transform, caching the second deviate.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Gauss {
    rng: StreamRng,
    spare: Option<f64>,
}

impl Gauss {
    /// Normal deviates drawn from `rng`.
    pub fn new(rng: StreamRng) -> Self {
        Self { rng, spare: None }
    }
    /// One standard normal deviate.
    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
    /// The underlying uniform generator (for uniform draws on the same stream).
    pub fn rng(&mut self) -> &mut StreamRng {
        &mut self.rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_name_and_seed() {
        assert_ne!(stream_seed(1, "slip"), stream_seed(1, "ambient"));
        assert_ne!(stream_seed(1, "slip"), stream_seed(2, "slip"));
    }

    #[test]
    fn stream_seeds_are_the_documented_hash() {
        // FNV-1a 64 of the name xor SplitMix64 of the run seed, finalised by SplitMix64,
        // computed apart from this code (a short Python script). Every recorded run depends
        // on these: a change to the derivation must show here, not only in shifted results.
        assert_eq!(stream_seed(7, "slip"), 0xa6f2_2b35_572d_4427);
        assert_eq!(stream_seed(0, ""), 0x5b21_f68f_fa77_f14c);
        assert_eq!(stream_seed(42, "sensors.ldr_noise"), 0x8164_17cf_3812_ec8e);
    }

    #[test]
    fn gauss_has_unit_moments() {
        let mut g = Gauss::new(stream(3, "t"));
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| g.sample()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }
}
