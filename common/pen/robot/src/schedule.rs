//! The trial schedule: explore/exploit and the internal energy level of every trial.
//!
//! - **Two objectives, alternating systems (X-TCS, Q-learning)**: blocks of four trials in
//!   the order explore-low, exploit-low, explore-high, exploit-high (arena.md). "Low" draws
//!   the energy uniformly from [0, 0.5), "high" from [0.5, 1).
//! - **Two objectives, TCS** (spec silent; TCS has no exploit trials): every trial is an
//!   on-line (explore) trial and the energy follows the same low, low, high, high block
//!   pattern, so the energy sequence per trial index is the same as X-TCS's on the same
//!   seed and the two systems meet the same task.
//! - **One objective**: energy 0.5 in the record (it is not an input); alternating systems
//!   alternate explore, exploit; TCS has only explore trials.
use crate::rng::StreamRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Which task the trials pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    /// Only the black tile is a goal.
    One,
    /// Black below energy 0.5, white above.
    Two,
}

/// How trials are split between explore and exploit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Alternation {
    /// Explore and exploit trials alternate (X-TCS, Q-learning).
    Alternate,
    /// Every trial is an on-line explore trial (TCS).
    OnlineOnly,
}

/// The plan of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrialPlan {
    /// Explore (learning, stochastic policy) or exploit (deterministic, no learning).
    pub explore: bool,
    /// Internal energy level in [0, 1].
    pub energy: f64,
}

/// The plan of `n` trials; energies are drawn from `rng` (one draw per trial in the
/// two-objective task, none in the one-objective task).
pub fn plan(task: Task, alternation: Alternation, n: usize, rng: &mut StreamRng) -> Vec<TrialPlan> {
    (0..n)
        .map(|i| {
            let explore = match (alternation, task) {
                (Alternation::OnlineOnly, _) => true,
                (Alternation::Alternate, Task::One) => i % 2 == 0,
                (Alternation::Alternate, Task::Two) => (i % 4) % 2 == 0,
            };
            let energy = match task {
                Task::One => 0.5,
                Task::Two => {
                    let u: f64 = rng.random::<f64>() * 0.5;
                    if i % 4 < 2 {
                        u
                    } else {
                        0.5 + u
                    }
                }
            };
            TrialPlan { explore, energy }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn two_objective_blocks_alternate_halves_and_modes() {
        let p = plan(Task::Two, Alternation::Alternate, 400, &mut stream(5, "s"));
        for (i, t) in p.iter().enumerate() {
            let (explore, low) = match i % 4 {
                0 => (true, true),
                1 => (false, true),
                2 => (true, false),
                _ => (false, false),
            };
            assert_eq!(t.explore, explore, "trial {i}");
            assert_eq!(t.energy < 0.5, low, "trial {i}: energy {}", t.energy);
            assert!((0.0..1.0).contains(&t.energy));
        }
        // Uniform within each half: the mean of each half is near its middle.
        let lows: Vec<f64> = p.iter().filter(|t| t.energy < 0.5).map(|t| t.energy).collect();
        let highs: Vec<f64> = p.iter().filter(|t| t.energy >= 0.5).map(|t| t.energy).collect();
        assert_eq!(lows.len(), 200);
        assert_eq!(highs.len(), 200);
        let m = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!((m(&lows) - 0.25).abs() < 0.03 && (m(&highs) - 0.75).abs() < 0.03);
    }

    #[test]
    fn tcs_is_online_only_with_the_same_energies() {
        let a = plan(Task::Two, Alternation::Alternate, 40, &mut stream(5, "s"));
        let t = plan(Task::Two, Alternation::OnlineOnly, 40, &mut stream(5, "s"));
        assert!(t.iter().all(|p| p.explore));
        assert!(a.iter().zip(&t).all(|(x, y)| x.energy == y.energy));
        let one = plan(Task::One, Alternation::Alternate, 4, &mut stream(5, "s"));
        assert_eq!(one.iter().map(|p| p.explore).collect::<Vec<_>>(), [true, false, true, false]);
        assert!(one.iter().all(|p| p.energy == 0.5));
    }
}
