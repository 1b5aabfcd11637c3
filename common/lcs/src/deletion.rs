//! Deletion's roulette over the whole population (Butz & Wilson 2001), drawn exactly as the
//! plain computation draws it, in a fraction of its time.
//!
//! The plain computation ([`exact`]) sums the fitnesses in population order, makes every
//! vote from the mean, sums the votes in order and walks the wheel subtracting them: three
//! chains of dependent additions, each as long as the population, which bound its speed
//! whatever the processor. [`pick`] first computes the same figures in an order that runs in
//! parallel (several accumulators, blocks of votes) and bounds, with the standard error bound
//! of floating-point summation, how far each may lie from the plain computation's. When the
//! draw lands farther than that bound from every edge of a wheel slot (and no classifier's
//! low-fitness test lies within its bound of the limit), the plain computation would land on
//! the same classifier: that is the answer. Otherwise it runs the plain computation with the
//! same random draw: for a draw within a few roundings of a slot edge (by the bound's size,
//! of the order of n² × 10⁻¹⁵ of the draws for n classifiers, a few in 10⁸ at 5,000), or before
//! the draw when a sum or a low-fitness test is in doubt. Either way the classifier and the
//! random draws are exactly those of the plain computation; the tests compare them draw by
//! draw on random and adversarial wheels and on draws placed on a slot edge.

use rand::Rng as _;

use crate::condition::Rng;
use crate::select::{roulette_walk, roulette_with_total};

/// What the deletion votes are made of, one entry per classifier in population order.
pub(crate) struct VoteParts<'a> {
    /// F.
    pub f: &'a [f64],
    /// as x n: the vote before the low-fitness term.
    pub base: &'a [f64],
    /// F / n.
    pub micro_f: &'a [f64],
    /// base / (F / n), what the low-fitness term multiplies by the mean (fast path only).
    pub ratio: &'a [f64],
    /// exp > theta_del.
    pub experienced: &'a [bool],
}

/// The deletion vote from its parts: `base` = as x n, the micro fitness, whether the
/// classifier is experienced, the mean micro fitness and delta x that mean.
#[inline]
pub(crate) fn vote_of(base: f64, micro_f: f64, experienced: bool, mean_f: f64, limit: f64) -> f64 {
    if experienced && micro_f < limit {
        base * mean_f / micro_f
    } else {
        base
    }
}

/// The classifier deletion removes a micro-classifier from; `micro` is the summed numerosity
/// and `delta` the low-fitness fraction. `votes` and `blocks` are scratch.
pub(crate) fn pick(
    rng: &mut Rng,
    p: &VoteParts<'_>,
    micro: u64,
    delta: f64,
    votes: &mut Vec<f64>,
    blocks: &mut Vec<f64>,
) -> usize {
    let draw = match fast(rng, p, micro, delta, votes, blocks) {
        Fast::Picked(k) => return k,
        Fast::Drawn(r) => Some(r),
        Fast::Undecided => None,
    };
    exact(rng, p, micro, delta, votes, draw)
}

/// The plain computation: fitness sum, votes and their total in population order, then the
/// wheel. `draw` is the uniform draw when the fast path has already taken it from `rng`.
pub(crate) fn exact(
    rng: &mut Rng,
    p: &VoteParts<'_>,
    micro: u64,
    delta: f64,
    votes: &mut Vec<f64>,
    draw: Option<f64>,
) -> usize {
    let mut sum_f = 0.0;
    for &f in p.f {
        sum_f += f;
    }
    let mean_f = sum_f / micro as f64;
    let limit = delta * mean_f;
    votes.clear();
    votes.resize(p.base.len(), 0.0);
    let mut total = 0.0;
    for (i, v) in votes.iter_mut().enumerate() {
        *v = vote_of(p.base[i], p.micro_f[i], p.experienced[i], mean_f, limit);
        total += v.max(0.0);
    }
    match draw {
        // The fast path drew only after making sure the total is positive and finite.
        Some(r) => roulette_walk(r * total, votes.iter().copied()),
        None => roulette_with_total(rng, votes, total),
    }
}

/// Unit roundoff of f64.
const U: f64 = f64::EPSILON / 2.0;
/// Magnitudes the relative bounds are trusted between (far from subnormals and overflow).
const TINY: f64 = 1e-250;
const HUGE: f64 = 1e250;
/// Votes per block of the fast wheel.
const BLOCK: usize = 8;

enum Fast {
    /// The plain computation lands here.
    Picked(usize),
    /// Too close to call after the draw was taken: the plain computation with this draw.
    Drawn(f64),
    /// Too close to call before the draw: the plain computation.
    Undecided,
}

/// The sum and the sum of magnitudes of `xs`, four accumulators each.
fn sum_abs(xs: &[f64]) -> (f64, f64) {
    let (mut s, mut a) = ([0.0f64; 4], [0.0f64; 4]);
    let mut chunks = xs.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            s[k] += c[k];
            a[k] += c[k].abs();
        }
    }
    for &x in chunks.remainder() {
        s[0] += x;
        a[0] += x.abs();
    }
    ((s[0] + s[1]) + (s[2] + s[3]), (a[0] + a[1]) + (a[2] + a[3]))
}

/// The sum of `xs`, four accumulators.
fn sum4(xs: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let mut chunks = xs.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            s[k] += c[k];
        }
    }
    for &x in chunks.remainder() {
        s[0] += x;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// The fast path (see the module docs). Any summation order of n terms lies within
/// gamma_n = n u / (1 - n u) times the sum of magnitudes of the exact sum (Higham, Accuracy
/// and Stability of Numerical Algorithms, 4.2), so the plain and the fast sums lie within
/// twice that of each other; the bounds below add each rounding of the figures built on them,
/// then double the whole.
fn fast(rng: &mut Rng, p: &VoteParts<'_>, micro: u64, delta: f64, votes: &mut Vec<f64>, blocks: &mut Vec<f64>) -> Fast {
    let n = p.f.len();
    if n == 0 || micro == 0 {
        return Fast::Undecided;
    }
    let nu = (n + BLOCK + 8) as f64 * U;
    let gamma = nu / (1.0 - nu);
    // Fitness sum: |plain - fast| <= eps_s.
    let (s, a) = sum_abs(p.f);
    let eps_s = 2.0 * gamma * a / (1.0 - gamma);
    if !(s > 4.0 * eps_s && s > TINY && s < HUGE) {
        return Fast::Undecided;
    }
    let mean = s / micro as f64;
    // |plain mean / fast mean - 1| <= rho_m (the sums' bound and both divisions' roundings).
    let rho_m = 1.01 * eps_s / (s - eps_s) + 4.0 * U;
    let limit = delta * mean;
    if limit != 0.0 && !(limit.abs() > TINY && limit.abs() < HUGE) {
        return Fast::Undecided;
    }
    // A low-fitness test within tau of the limit might go the other way in the plain
    // computation.
    let tau = 2.0 * (rho_m + 4.0 * U) * limit.abs();
    // A plain loop: `doubt` stays in a register (captured by a closure it went through memory
    // on every classifier).
    let mut doubt = false;
    // Every vote is written below: only a change of length needs filling. The slices are
    // zipped (no bounds checks) and the tests are non-short-circuit (no branch on them): a
    // tenth off an XCS run against the indexed loop. The loop stays scalar (no SIMD; an
    // unrolled version by fours measured no faster).
    votes.resize(n, 0.0);
    let parts = p.micro_f.iter().zip(p.experienced).zip(p.ratio.iter().zip(p.base));
    for (v, ((&micro_f, &experienced), (&ratio, &base))) in votes.iter_mut().zip(parts) {
        doubt |= experienced & ((micro_f - limit).abs() <= tau);
        *v = if experienced & (micro_f < limit) { ratio * mean } else { base };
        doubt |= !((*v >= 0.0) & (*v < HUGE));
    }
    blocks.clear();
    blocks.extend(votes.chunks(BLOCK).map(|b| b.iter().sum::<f64>()));
    let t = sum4(blocks);
    // |plain vote / fast vote - 1| <= rho_v; |plain total - fast total| <= eps_t.
    let rho_v = 1.01 * (rho_m + 5.0 * U);
    let eps_t = 1.02 * (2.0 * gamma + rho_v) * t;
    if doubt || !(t > 4.0 * eps_t && t > TINY && t < HUGE) {
        return Fast::Undecided;
    }
    // The total is surely positive and finite: the plain roulette draws this.
    let r = rng.random::<f64>();
    let c = r * t;
    // How far the plain computation's draw point, its walk (one rounding per subtraction)
    // and its slot edges may lie from the fast ones.
    let e = 2.0 * (eps_t + 3.0 * U * t + 1.02 * n as f64 * U * t + 1.02 * (gamma + rho_v) * t);
    let mut acc = 0.0;
    for (j, &b) in blocks.iter().enumerate() {
        let next = acc + b;
        if c < next {
            let mut w = acc;
            let from = j * BLOCK;
            for (i, &v) in votes[from..(from + BLOCK).min(n)].iter().enumerate() {
                let prev = w;
                w += v;
                if c < w {
                    return if c - prev > e && w - c > e { Fast::Picked(from + i) } else { Fast::Drawn(r) };
                }
            }
            return Fast::Drawn(r);
        }
        acc = next;
    }
    Fast::Drawn(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Owned vote parts: F, as x n, F/n, their ratio, experienced, and the summed numerosity.
    type Owned = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>, u64);

    /// Random vote parts of `n` classifiers, a share of them experienced and of low fitness.
    fn parts(rng: &mut Rng, n: usize) -> Owned {
        let (mut f, mut base, mut micro_f, mut ratio, mut exp) = (vec![], vec![], vec![], vec![], vec![]);
        let mut micro = 0;
        for _ in 0..n {
            let num = rng.random_range(1..20u32);
            let fit = if rng.random::<f64>() < 0.3 { rng.random::<f64>() * 1e-3 } else { rng.random::<f64>() };
            let as_size = 1.0 + rng.random::<f64>() * 30.0;
            let b = as_size * num as f64;
            f.push(fit);
            base.push(b);
            micro_f.push(fit / num as f64);
            ratio.push(b / (fit / num as f64));
            exp.push(rng.random::<f64>() < 0.7);
            micro += num as u64;
        }
        (f, base, micro_f, ratio, exp, micro)
    }

    #[test]
    fn the_fast_pick_is_the_plain_one_with_the_same_draws() {
        let mut gen = Rng::seed_from_u64(7);
        let (mut votes, mut blocks) = (vec![], vec![]);
        let (mut decided, mut draws) = (0, 0);
        for case in 0..400 {
            let n = [1, 2, 7, 8, 9, 100, 1000, 5000][case % 8];
            let (f, base, micro_f, ratio, experienced, micro) = parts(&mut gen, n);
            let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
            let delta = [0.1, 0.0, 1.0][case % 3];
            let (mut a, mut b) = (Rng::seed_from_u64(case as u64), Rng::seed_from_u64(case as u64));
            for _ in 0..20 {
                let mut probe = a.clone();
                // One classifier with delta = 1 is its own mean: a true tie, left to the plain path.
                if n > 1 {
                    let got = fast(&mut probe, &p, micro, delta, &mut votes, &mut blocks);
                    decided += matches!(got, Fast::Picked(_)) as u32;
                    draws += 1;
                }
                let fast = pick(&mut a, &p, micro, delta, &mut votes, &mut blocks);
                let plain = exact(&mut b, &p, micro, delta, &mut votes, None);
                assert_eq!(fast, plain, "case {case}, n {n}");
            }
            // The same draws were taken: the generators are in the same state.
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        // The fast path decides nearly every draw by itself (the plain one is the rare case).
        assert!(decided * 100 >= draws * 99, "{decided} of {draws} draws decided fast");
    }

    #[test]
    fn ties_and_degenerate_wheels_fall_back_to_the_plain_computation() {
        let (mut votes, mut blocks) = (vec![], vec![]);
        // All fitness 0: every experienced classifier's vote is infinite or not a number.
        let f = vec![0.0; 5];
        let base = vec![1.0; 5];
        let ratio = vec![f64::INFINITY; 5];
        let experienced = vec![true; 5];
        let p = VoteParts { f: &f, base: &base, micro_f: &f, ratio: &ratio, experienced: &experienced };
        for seed in 0..50 {
            let (mut a, mut b) = (Rng::seed_from_u64(seed), Rng::seed_from_u64(seed));
            assert_eq!(pick(&mut a, &p, 5, 0.1, &mut votes, &mut blocks), exact(&mut b, &p, 5, 0.1, &mut votes, None));
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        // A micro fitness exactly at the limit: the low-fitness test is in doubt.
        let f = vec![1.0, 1.0, 0.1, 1.0];
        let micro_f = f.clone();
        let base = vec![2.0; 4];
        let ratio: Vec<f64> = base.iter().zip(&micro_f).map(|(b, m)| b / m).collect();
        let experienced = vec![true; 4];
        let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
        // mean = 3.1 / 4 = 0.775; delta chosen so that delta x mean = 0.1 within rounding.
        let delta = 0.1 / (3.1 / 4.0);
        for seed in 0..50 {
            let (mut a, mut b) = (Rng::seed_from_u64(seed), Rng::seed_from_u64(seed));
            assert_eq!(
                pick(&mut a, &p, 4, delta, &mut votes, &mut blocks),
                exact(&mut b, &p, 4, delta, &mut votes, None)
            );
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
    }

    /// The plain computation's figures for `p`: its mean micro fitness.
    fn plain_mean(p: &VoteParts<'_>, micro: u64) -> f64 {
        let mut s = 0.0;
        for &f in p.f {
            s += f;
        }
        s / micro as f64
    }

    /// Vote parts built from fitness, action set size, numerosity and experience, as the
    /// key cache computes them.
    fn build(rows: &[(f64, f64, u32, bool)]) -> Owned {
        let (mut f, mut base, mut micro_f, mut ratio, mut exp) = (vec![], vec![], vec![], vec![], vec![]);
        let mut micro = 0;
        for &(fit, as_size, num, experienced) in rows {
            let b = as_size * num as f64;
            f.push(fit);
            base.push(b);
            micro_f.push(fit / num as f64);
            ratio.push(b / (fit / num as f64));
            exp.push(experienced);
            micro += num as u64;
        }
        (f, base, micro_f, ratio, exp, micro)
    }

    /// Populations made hard for the bounds: magnitudes over 24 orders, a few distinct
    /// classifiers repeated (tied votes) with delta set so that the limit is one of their
    /// micro fitnesses, one vote that dwarfs the rest (the plain sums round the small ones
    /// away), zero fitness and zero action set sizes, numerosities up to 1000, nobody
    /// experienced. Draw by draw, the pick and the generator's state must be the plain
    /// computation's.
    #[test]
    fn hard_wheels_pick_as_the_plain_computation_draw_by_draw() {
        let mut gen = Rng::seed_from_u64(11);
        let (mut votes, mut blocks) = (vec![], vec![]);
        for case in 0..720 {
            let n = [1, 2, 3, 8, 9, 16, 17, 63, 64, 65, 500, 3000][case % 12];
            let kind = (case / 12) % 6;
            let rows: Vec<(f64, f64, u32, bool)> = (0..n)
                .map(|i| {
                    let experienced = kind != 5 && gen.random::<f64>() < 0.8;
                    let num = if kind == 4 { gen.random_range(1..1000u32) } else { gen.random_range(1..20u32) };
                    let (fit, as_size) = match kind {
                        0 => (10f64.powf(gen.random_range(-12.0..12.0)), 10f64.powf(gen.random_range(-12.0..12.0))),
                        1 => ([0.5, 0.25, 1e-3][i % 3], [3.0, 7.0][i % 2]),
                        2 => (gen.random::<f64>(), if i == n / 2 { 1e17 } else { 1.0 }),
                        3 => (
                            if gen.random::<bool>() { 0.0 } else { gen.random::<f64>() },
                            if gen.random::<f64>() < 0.2 { 0.0 } else { 1.0 + gen.random::<f64>() * 30.0 },
                        ),
                        _ => (gen.random::<f64>(), 1.0 + gen.random::<f64>() * 30.0),
                    };
                    // Tied classifiers are alike in numerosity and experience too.
                    if kind == 1 {
                        (fit, as_size, 1 + (i % 3) as u32, true)
                    } else {
                        (fit, as_size, num, experienced)
                    }
                })
                .collect();
            let (f, base, micro_f, ratio, experienced, micro) = build(&rows);
            let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
            let mean = plain_mean(&p, micro);
            let delta = match case % 4 {
                0 => 0.1,
                1 => 0.0,
                2 => 1.0,
                // The limit at (or an ulp from) a classifier's micro fitness.
                _ => micro_f[n / 2] / mean,
            };
            let (mut a, mut b) = (Rng::seed_from_u64(case as u64), Rng::seed_from_u64(case as u64));
            for draw in 0..30 {
                let fast = pick(&mut a, &p, micro, delta, &mut votes, &mut blocks);
                let plain = exact(&mut b, &p, micro, delta, &mut votes, None);
                assert_eq!(fast, plain, "case {case} (kind {kind}, n {n}), draw {draw}");
                assert_eq!(a, b, "case {case} (kind {kind}, n {n}), draw {draw}: the draws differ");
            }
        }
    }

    /// Draws that land on a slot edge (to within rounding) of a wheel with 50 slots: the
    /// fast path must not decide them; with the draw it has taken, the plain computation
    /// lands where it lands with its own draw.
    #[test]
    fn draws_on_a_slot_edge_go_to_the_plain_computation_with_the_same_draw() {
        let (mut votes, mut blocks) = (vec![], vec![]);
        let mut undecided = 0;
        for seed in 0..2000u64 {
            let r = Rng::seed_from_u64(seed).random::<f64>();
            if r > 0.9 {
                continue;
            }
            // Votes x, 1, 1, ... (49 ones, nobody experienced): r x total = x + m, the end of
            // slot m, when x = (49 r - m) / (1 - r) with m = floor(49 r).
            let m = (49.0 * r).floor();
            let x = (49.0 * r - m) / (1.0 - r);
            if x <= 0.0 {
                continue;
            }
            let rows: Vec<(f64, f64, u32, bool)> =
                (0..50).map(|i| (0.5, if i == 0 { x } else { 1.0 }, 1, false)).collect();
            let (f, base, micro_f, ratio, experienced, micro) = build(&rows);
            let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
            let mut probe = Rng::seed_from_u64(seed);
            match super::fast(&mut probe, &p, micro, 0.1, &mut votes, &mut blocks) {
                Fast::Drawn(d) => {
                    assert_eq!(d, r);
                    undecided += 1;
                }
                Fast::Undecided => panic!("seed {seed}: a plain wheel left undecided before the draw"),
                Fast::Picked(k) => {
                    // Allowed only well inside a slot: the edge at m + 1 votes lies within a
                    // few roundings of the draw point, so a pick there is wrong.
                    panic!("seed {seed}: picked {k} for a draw on the edge after slot {m}")
                }
            }
            let (mut a, mut b) = (Rng::seed_from_u64(seed), Rng::seed_from_u64(seed));
            let fast = pick(&mut a, &p, micro, 0.1, &mut votes, &mut blocks);
            let plain = exact(&mut b, &p, micro, 0.1, &mut votes, None);
            assert_eq!(fast, plain, "seed {seed}");
            assert_eq!(a, b, "seed {seed}: the draws differ");
        }
        assert!(undecided > 1000, "{undecided} edge draws");
    }
}
