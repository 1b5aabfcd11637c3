//! Deletion's roulette over the whole population (Butz & Wilson 2001), drawn exactly as the
//! plain computation draws it, in a fraction of its time.
//!
//! The plain computation ([`exact`]) sums the fitnesses in population order, makes every
//! vote from the mean, sums the votes in order and walks the wheel subtracting them: three
//! chains of dependent additions, each as long as the population. [`pick`] first computes
//! the same figures from a [`Wheel`] of per-block figures kept beside the vote parts (blocks
//! of [`BLOCK`] classifiers: the sum of F, and the vote sums split into the part that does
//! not depend on the mean and the low-fitness part that the mean multiplies, valid while
//! the limit stays inside a window of the block's micro fitnesses), remaking only the
//! blocks that changed since the last deletion or whose window the limit left, and bounds,
//! with the standard error bound of floating-point summation, how far each figure may lie
//! from the plain computation's. It walks the block totals, then the votes of the one block
//! the draw lands in. When the draw lands farther than that bound from every edge of a
//! wheel slot (and no classifier's low-fitness test lies within its bound of the limit),
//! the plain computation would land on the same classifier: that is the answer. Otherwise
//! it runs the plain computation with the same random draw: for a draw within a few
//! roundings of a slot edge (by the bound's size, of the order of n² × 10⁻¹⁵ of the draws
//! for n classifiers, a few in 10⁸ at 5,000), or before the draw when a sum or a
//! low-fitness test is in doubt. Either way the classifier and the random draws are exactly
//! those of the plain computation; the tests compare them draw by draw on random and
//! adversarial wheels, on draws placed on a slot edge, and on one wheel kept across
//! changes of the population (checking every fresh block figure against a remake).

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
/// and `delta` the low-fitness fraction. `wheel` holds figures of blocks of `p` (kept in step
/// by [`Wheel::touched`]); `votes` is scratch.
pub(crate) fn pick(
    rng: &mut Rng,
    p: &VoteParts<'_>,
    micro: u64,
    delta: f64,
    wheel: &mut Wheel,
    votes: &mut Vec<f64>,
) -> usize {
    let draw = match fast(rng, p, micro, delta, wheel) {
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
/// Classifiers per block of the wheel.
const BLOCK: usize = 16;

/// What the fast path keeps of one block of [`BLOCK`] classifiers, in population order.
#[derive(Clone, Debug, Default)]
struct Block {
    /// Whether `f` and `f_abs` are those of the block's classifiers now.
    fresh: bool,
    /// The sum and the sum of magnitudes of F, four accumulators.
    f: f64,
    f_abs: f64,
    /// Whether the vote figures below are those of the block's classifiers now.
    votes_fresh: bool,
    /// The experienced classifiers' micro fitnesses: the largest below the limit the vote
    /// figures were made for (-inf if none), the smallest at or above it (+inf if none). For
    /// any limit strictly between, the same classifiers are of low fitness.
    lo: f64,
    hi: f64,
    /// The sum of as x n over the classifiers not of low fitness, the sum and the largest of
    /// the ratio (as x n) / (F / n) over those of low fitness: the block's votes sum to
    /// `base + ratio x mean`.
    base: f64,
    ratio: f64,
    ratio_max: f64,
    /// Some vote not surely in [0, HUGE): the fast path stands down while it holds.
    bad: bool,
}

impl Block {
    /// The block's vote total for the mean micro fitness `mean`.
    #[inline]
    fn total(&self, mean: f64) -> f64 {
        self.base + self.ratio * mean
    }

    /// Whether the vote figures hold for `limit`, no low-fitness test being within `tau`
    /// of it.
    #[inline]
    fn holds(&self, limit: f64, tau: f64) -> bool {
        self.votes_fresh & (self.lo < limit - tau) & (self.hi > limit + tau)
    }

    /// Makes the vote figures for `limit` from classifiers `from..to` of `p`; false (the
    /// figures left stale) if one of their low-fitness tests lies within `tau` of the limit.
    fn make_votes(&mut self, p: &VoteParts<'_>, from: usize, to: usize, limit: f64, tau: f64) -> bool {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut base, mut ratio, mut ratio_max) = (0.0, 0.0, 0.0f64);
        let mut bad = false;
        for i in from..to {
            let (m, experienced) = (p.micro_f[i], p.experienced[i]);
            if experienced && (m - limit).abs() <= tau {
                return false;
            }
            if experienced && m < limit {
                lo = lo.max(m);
                ratio += p.ratio[i];
                ratio_max = ratio_max.max(p.ratio[i]);
                bad |= !(0.0..).contains(&p.ratio[i]);
            } else {
                // A micro fitness that is not a number is never below the limit.
                if experienced && m >= limit {
                    hi = hi.min(m);
                }
                base += p.base[i];
                bad |= !((p.base[i] >= 0.0) & (p.base[i] < HUGE));
            }
        }
        (self.lo, self.hi, self.base, self.ratio, self.ratio_max, self.bad) = (lo, hi, base, ratio, ratio_max, bad);
        self.votes_fresh = true;
        true
    }
}

/// The fast path's figures of blocks of the population (sums of F, of the votes' parts),
/// kept beside the vote parts: [`Wheel::touched`] marks the block of a classifier whose parts
/// changed (or that came or went), and [`pick`] remakes a marked block's figures before it
/// reads them, so a deletion reads the figures of every block but the classifiers of only
/// the blocks that changed and the block its draw lands in. Never part of equality.
#[derive(Clone, Debug, Default)]
pub(crate) struct Wheel {
    blocks: Vec<Block>,
}

impl Wheel {
    /// Classifier `i`'s vote parts changed, or it came or went (an index past the blocks
    /// needs no mark: its block is made fresh when it first exists).
    #[inline]
    pub(crate) fn touched(&mut self, i: usize) {
        if let Some(b) = self.blocks.get_mut(i / BLOCK) {
            b.fresh = false;
            b.votes_fresh = false;
        }
    }

    /// Forgets every figure.
    pub(crate) fn clear(&mut self) {
        self.blocks.clear();
    }

    /// Whether every fresh figure is, bit for bit, what remaking it from `p` gives.
    #[cfg(test)]
    pub(crate) fn agrees(&self, p: &VoteParts<'_>) -> bool {
        let n = p.f.len();
        self.blocks.iter().enumerate().all(|(j, b)| {
            let (from, to) = (j * BLOCK, ((j + 1) * BLOCK).min(n));
            if from >= n {
                return !b.fresh && !b.votes_fresh;
            }
            let (f, f_abs) = sum_abs(&p.f[from..to]);
            let f_ok = !b.fresh || (f.to_bits() == b.f.to_bits() && f_abs.to_bits() == b.f_abs.to_bits());
            // Every experienced micro fitness lies outside the window, and the sums are those
            // of the classification it makes, in order.
            let votes_ok = !b.votes_fresh || {
                let (mut base, mut ratio, mut ratio_max, mut bad) = (0.0, 0.0, 0.0f64, false);
                let mut outside = true;
                for i in from..to {
                    let (m, experienced) = (p.micro_f[i], p.experienced[i]);
                    if experienced && m <= b.lo {
                        ratio += p.ratio[i];
                        ratio_max = ratio_max.max(p.ratio[i]);
                        bad |= !(0.0..).contains(&p.ratio[i]);
                    } else {
                        outside &= !(experienced && m < b.hi);
                        base += p.base[i];
                        bad |= !((p.base[i] >= 0.0) & (p.base[i] < HUGE));
                    }
                }
                outside
                    && (base.to_bits(), ratio.to_bits(), ratio_max.to_bits(), bad)
                        == (b.base.to_bits(), b.ratio.to_bits(), b.ratio_max.to_bits(), b.bad)
            };
            f_ok && votes_ok
        })
    }
}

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

/// The fast path (see the module docs). Any summation order of n terms lies within
/// gamma_n = n u / (1 - n u) times the sum of magnitudes of the exact sum (Higham, Accuracy
/// and Stability of Numerical Algorithms, 4.2), so the plain and the fast sums lie within
/// twice that of each other; the bounds below add each rounding of the figures built on them,
/// then double the whole. The fast figures are sums over blocks of sums within a block
/// (and a product by the mean per block, and a vote's product in the block walked): no term
/// passes through more than n + 2 x BLOCK + 8 roundings.
fn fast(rng: &mut Rng, p: &VoteParts<'_>, micro: u64, delta: f64, wheel: &mut Wheel) -> Fast {
    let n = p.f.len();
    if n == 0 || micro == 0 {
        return Fast::Undecided;
    }
    let blocks = &mut wheel.blocks;
    // New blocks start stale; blocks past the end went with their classifiers.
    blocks.resize(n.div_ceil(BLOCK), Block::default());
    let nu = (n + 2 * BLOCK + 8) as f64 * U;
    let gamma = nu / (1.0 - nu);
    // Fitness sum: |plain - fast| <= eps_s.
    let (mut s, mut a) = (0.0, 0.0);
    for (j, b) in blocks.iter_mut().enumerate() {
        if !b.fresh {
            (b.f, b.f_abs) = sum_abs(&p.f[j * BLOCK..((j + 1) * BLOCK).min(n)]);
            b.fresh = true;
        }
        s += b.f;
        a += b.f_abs;
    }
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
    // A block's low-fitness votes are ratio x mean, each below HUGE when the largest ratio
    // is below this (its largest ratio is never a NaN: f64::max passes them by, and a NaN
    // ratio marks the block bad).
    let ratio_cap = HUGE / 2.0 / mean;
    let mut t = 0.0;
    for (j, b) in blocks.iter_mut().enumerate() {
        if !b.holds(limit, tau) && !b.make_votes(p, j * BLOCK, ((j + 1) * BLOCK).min(n), limit, tau) {
            return Fast::Undecided;
        }
        if b.bad || b.ratio_max >= ratio_cap {
            return Fast::Undecided;
        }
        t += b.total(mean);
    }
    // |plain vote / fast vote - 1| <= rho_v; |plain total - fast total| <= eps_t.
    let rho_v = 1.01 * (rho_m + 5.0 * U);
    let eps_t = 1.02 * (2.0 * gamma + rho_v) * t;
    if !(t > 4.0 * eps_t && t > TINY && t < HUGE) {
        return Fast::Undecided;
    }
    // The total is surely positive and finite: the plain roulette draws this.
    let r = rng.random::<f64>();
    let c = r * t;
    // How far the plain computation's draw point, its walk (one rounding per subtraction)
    // and its slot edges may lie from the fast ones.
    let e = 2.0 * (eps_t + 3.0 * U * t + 1.02 * n as f64 * U * t + 1.02 * (gamma + rho_v) * t);
    let mut acc = 0.0;
    for (j, b) in blocks.iter().enumerate() {
        let next = acc + b.total(mean);
        if c < next {
            // The block's votes, classified as its figures were (they hold for this limit).
            let mut w = acc;
            let from = j * BLOCK;
            let to = (from + BLOCK).min(n);
            for i in from..to {
                let v = if p.experienced[i] & (p.micro_f[i] < limit) { p.ratio[i] * mean } else { p.base[i] };
                let prev = w;
                w += v;
                if c < w {
                    return if c - prev > e && w - c > e { Fast::Picked(i) } else { Fast::Drawn(r) };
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
        let mut votes = Vec::new();
        let (mut decided, mut draws) = (0, 0);
        for case in 0..400 {
            let n = [1, 2, 7, 8, 9, 100, 1000, 5000][case % 8];
            let (f, base, micro_f, ratio, experienced, micro) = parts(&mut gen, n);
            let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
            let mut wheel = Wheel::default();
            let delta = [0.1, 0.0, 1.0][case % 3];
            let (mut a, mut b) = (Rng::seed_from_u64(case as u64), Rng::seed_from_u64(case as u64));
            for _ in 0..20 {
                let mut probe = a.clone();
                // One classifier with delta = 1 is its own mean: a true tie, left to the plain path.
                if n > 1 {
                    let got = fast(&mut probe, &p, micro, delta, &mut wheel);
                    decided += matches!(got, Fast::Picked(_)) as u32;
                    draws += 1;
                }
                let fast = pick(&mut a, &p, micro, delta, &mut wheel, &mut votes);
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
        let mut votes = Vec::new();
        // All fitness 0: every experienced classifier's vote is infinite or not a number.
        let f = vec![0.0; 5];
        let base = vec![1.0; 5];
        let ratio = vec![f64::INFINITY; 5];
        let experienced = vec![true; 5];
        let p = VoteParts { f: &f, base: &base, micro_f: &f, ratio: &ratio, experienced: &experienced };
        let mut wheel = Wheel::default();
        for seed in 0..50 {
            let (mut a, mut b) = (Rng::seed_from_u64(seed), Rng::seed_from_u64(seed));
            assert_eq!(pick(&mut a, &p, 5, 0.1, &mut wheel, &mut votes), exact(&mut b, &p, 5, 0.1, &mut votes, None));
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        // A micro fitness exactly at the limit: the low-fitness test is in doubt.
        let f = vec![1.0, 1.0, 0.1, 1.0];
        let micro_f = f.clone();
        let base = vec![2.0; 4];
        let ratio: Vec<f64> = base.iter().zip(&micro_f).map(|(b, m)| b / m).collect();
        let experienced = vec![true; 4];
        let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
        let mut wheel = Wheel::default();
        // mean = 3.1 / 4 = 0.775; delta chosen so that delta x mean = 0.1 within rounding.
        let delta = 0.1 / (3.1 / 4.0);
        for seed in 0..50 {
            let (mut a, mut b) = (Rng::seed_from_u64(seed), Rng::seed_from_u64(seed));
            assert_eq!(
                pick(&mut a, &p, 4, delta, &mut wheel, &mut votes),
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
        let mut votes = Vec::new();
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
            let mut wheel = Wheel::default();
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
                let fast = pick(&mut a, &p, micro, delta, &mut wheel, &mut votes);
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
        let mut votes = Vec::new();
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
            let mut wheel = Wheel::default();
            let mut probe = Rng::seed_from_u64(seed);
            match super::fast(&mut probe, &p, micro, 0.1, &mut wheel) {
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
            let fast = pick(&mut a, &p, micro, 0.1, &mut wheel, &mut votes);
            let plain = exact(&mut b, &p, micro, 0.1, &mut votes, None);
            assert_eq!(fast, plain, "seed {seed}");
            assert_eq!(a, b, "seed {seed}: the draws differ");
        }
        assert!(undecided > 1000, "{undecided} edge draws");
    }

    /// A random row (fitness, action set size, numerosity, experienced), a share of them of
    /// low fitness.
    fn row(rng: &mut Rng) -> (f64, f64, u32, bool) {
        let fit = if rng.random::<f64>() < 0.3 { rng.random::<f64>() * 1e-3 } else { rng.random::<f64>() };
        (fit, 1.0 + rng.random::<f64>() * 30.0, rng.random_range(1..20u32), rng.random::<f64>() < 0.7)
    }

    /// Row `i` leaves as the key cache's swap removal takes it, the wheel told of both
    /// indices that change.
    fn swap_remove(rows: &mut Vec<(f64, f64, u32, bool)>, wheel: &mut Wheel, i: usize) {
        wheel.touched(i);
        wheel.touched(rows.len() - 1);
        rows.swap_remove(i);
    }

    /// One wheel kept across changes of the vote parts as the key cache makes them (a
    /// classifier's parts rewritten, classifiers appended and swap-removed, the deleted
    /// classifier's numerosity lowered), the fitnesses drifting so that the limit moves
    /// across micro fitnesses: draw by draw, the pick and the generator's state are the plain
    /// computation's, and every fresh block figure is what remaking it gives. The fast path
    /// decides nearly every draw by itself.
    #[test]
    fn a_wheel_kept_across_changes_picks_as_the_plain_computation() {
        let mut gen = Rng::seed_from_u64(23);
        let mut votes = Vec::new();
        let (mut decided, mut draws) = (0, 0);
        for case in 0..48 {
            let n0 = [5, 40, 300, 2000][case % 4];
            let mut rows: Vec<(f64, f64, u32, bool)> = (0..n0).map(|_| row(&mut gen)).collect();
            let mut wheel = Wheel::default();
            let delta = [0.1, 1.0, 0.5][case % 3];
            let (mut a, mut b) = (Rng::seed_from_u64(case as u64), Rng::seed_from_u64(case as u64));
            for draw in 0..300 {
                for _ in 0..gen.random_range(0..4) {
                    let n = rows.len();
                    match gen.random_range(0..5) {
                        0..=2 if n > 0 => {
                            let i = gen.random_range(0..n);
                            let r = &mut rows[i];
                            r.0 *= 0.5 + gen.random::<f64>();
                            r.1 = (r.1 + gen.random::<f64>() - 0.5).max(1.0);
                            r.3 |= gen.random::<f64>() < 0.3;
                            wheel.touched(i);
                        }
                        3 => {
                            wheel.touched(n);
                            rows.push(row(&mut gen));
                        }
                        _ if n > 1 => swap_remove(&mut rows, &mut wheel, gen.random_range(0..n)),
                        _ => {}
                    }
                }
                let (f, base, micro_f, ratio, experienced, micro) = build(&rows);
                let p = VoteParts { f: &f, base: &base, micro_f: &micro_f, ratio: &ratio, experienced: &experienced };
                let mut probe = a.clone();
                decided += matches!(fast(&mut probe, &p, micro, delta, &mut wheel), Fast::Picked(_)) as u32;
                draws += 1;
                assert!(wheel.agrees(&p), "case {case}, draw {draw}: a block's figures are stale");
                let fast = pick(&mut a, &p, micro, delta, &mut wheel, &mut votes);
                let plain = exact(&mut b, &p, micro, delta, &mut votes, None);
                assert_eq!(fast, plain, "case {case} (n {}), draw {draw}", rows.len());
                assert_eq!(a, b, "case {case}, draw {draw}: the draws differ");
                if rows[fast].2 > 1 {
                    rows[fast].2 -= 1;
                    wheel.touched(fast);
                } else if rows.len() > 1 {
                    swap_remove(&mut rows, &mut wheel, fast);
                }
            }
        }
        assert!(decided * 100 >= draws * 97, "{decided} of {draws} draws decided fast");
    }
}
