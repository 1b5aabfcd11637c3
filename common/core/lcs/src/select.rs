//! Drawing from weights and values: the roulette wheel, argmax with random ties, uniform
//! choice, and the explore policies over them. Shared by every system.

use rand::Rng as _;

use crate::api::Mode;
use crate::condition::Rng;
use crate::config::Explore;

/// The policy of a decision in `mode`: the config's `explore` policy in explore mode, the best
/// action otherwise. ε-greedy is drawn here, once per decision: [`Explore::Random`] with
/// probability `p_explore`, else [`Explore::Deterministic`] (no draw for the other policies,
/// so their random streams are as they were before the option).
pub(crate) fn policy(rng: &mut Rng, mode: Mode, explore: Explore, p_explore: f64) -> Explore {
    match (mode, explore) {
        (Mode::Explore, Explore::Epsilon) => {
            if rng.random::<f64>() < p_explore {
                Explore::Random
            } else {
                Explore::Deterministic
            }
        }
        (Mode::Explore, e) => e,
        _ => Explore::Deterministic,
    }
}

/// An action among the `present` ones by `policy` over their `values` (summed strengths or
/// the prediction array); a roulette with no positive value is uniform.
pub(crate) fn choose(rng: &mut Rng, policy: Explore, values: &[f64], present: &[bool]) -> usize {
    match policy {
        Explore::Random => uniform_ok(rng, present),
        // ε-greedy reaches here only as drawn by `policy`; undrawn, it takes the best action.
        Explore::Deterministic | Explore::Epsilon => argmax_ties(rng, values, present),
        Explore::Roulette => {
            let total: f64 = values.iter().zip(present).filter(|(_, &ok)| ok).map(|(&v, _)| v.max(0.0)).sum();
            if total <= 0.0 {
                return uniform_ok(rng, present);
            }
            roulette(rng, values.iter().zip(present).map(|(&v, &ok)| if ok { v } else { 0.0 }))
        }
    }
}

/// Index of a roulette draw over `weights` (uniform if they sum to <= 0).
pub(crate) fn roulette(rng: &mut Rng, weights: impl Iterator<Item = f64> + Clone) -> usize {
    let total: f64 = weights.clone().map(|w| w.max(0.0)).sum();
    roulette_over(rng, weights, total)
}

/// [`roulette`] over a slice whose total (the sum of `w.max(0.0)` in order) is known.
pub(crate) fn roulette_with_total(rng: &mut Rng, weights: &[f64], total: f64) -> usize {
    roulette_over(rng, weights.iter().copied(), total)
}

fn roulette_over(rng: &mut Rng, weights: impl Iterator<Item = f64>, total: f64) -> usize {
    if total <= 0.0 || !total.is_finite() {
        let count = weights.count();
        return rng.random_range(0..count.max(1));
    }
    roulette_walk(rng.random::<f64>() * total, weights)
}

/// The wheel's walk: the first positive weight that `choice` (a draw times a positive, finite
/// total) falls below, subtracting the weights passed.
pub(crate) fn roulette_walk(mut choice: f64, weights: impl Iterator<Item = f64>) -> usize {
    let mut last_pos = 0;
    for (k, w) in weights.enumerate() {
        let w = w.max(0.0);
        if w > 0.0 {
            last_pos = k;
            if choice < w {
                return k;
            }
            choice -= w;
        }
    }
    last_pos // rounding: the last positive weight
}

/// Index of the largest of `values` among those with `ok`, ties at random.
pub(crate) fn argmax_ties(rng: &mut Rng, values: &[f64], ok: &[bool]) -> usize {
    let mut best = f64::NEG_INFINITY;
    let mut count = 0usize;
    for (k, &v) in values.iter().enumerate() {
        if !ok[k] {
            continue;
        }
        if v > best {
            best = v;
            count = 1;
        } else if v == best {
            count += 1;
        }
    }
    let mut pick = if count > 1 { rng.random_range(0..count) } else { 0 };
    for (k, &v) in values.iter().enumerate() {
        if ok[k] && v == best {
            if pick == 0 {
                return k;
            }
            pick -= 1;
        }
    }
    0
}

/// Index of the largest value, ties at random (no allocation).
pub(crate) fn argmax_iter(rng: &mut Rng, values: impl Iterator<Item = f64> + Clone) -> usize {
    let best = values.clone().fold(f64::NEG_INFINITY, f64::max);
    let count = values.clone().filter(|&v| v == best).count();
    let mut pick = if count > 1 { rng.random_range(0..count) } else { 0 };
    for (k, v) in values.enumerate() {
        if v == best {
            if pick == 0 {
                return k;
            }
            pick -= 1;
        }
    }
    0
}

/// Uniform among the `ok` entries.
pub(crate) fn uniform_ok(rng: &mut Rng, ok: &[bool]) -> usize {
    let count = ok.iter().filter(|&&b| b).count();
    let mut pick = rng.random_range(0..count.max(1));
    for (k, &b) in ok.iter().enumerate() {
        if b {
            if pick == 0 {
                return k;
            }
            pick -= 1;
        }
    }
    0
}
