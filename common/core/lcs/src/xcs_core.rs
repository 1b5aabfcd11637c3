//! The accuracy-based core shared by XCS and X-TCS (Butz & Wilson 2001):
//! macroclassifiers, covering, prediction array, update, GA, subsumption
//! and deletion. The drivers ([`crate::Xcs`], [`crate::Xtcs`]) decide when
//! each runs.

use std::fmt::Write as _;

use rand::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::api::{Mode, PopStats, StepRecord};
use crate::checks::{check_args, check_theta_mna};
use crate::condition::{Condition, CrossoverKind, OperatorParams, Rng};
use crate::config::{ConfigError, Explore, Mutation, OffspringInit, Selection, XcsConfig, XtcsConfig};
use crate::deletion::{vote_of, VoteParts, Wheel};
use crate::memo::MatchMemo;
use crate::select::{choose, policy, roulette};
use crate::sets::{remove_at, Set, Sets};
use crate::system::{core_parts, Core};

/// An XCS macroclassifier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct XClassifier<C: Condition> {
    /// Condition.
    pub cond: C,
    /// Action.
    pub action: u32,
    /// Prediction p.
    pub p: f64,
    /// Prediction error eps.
    pub eps: f64,
    /// Fitness F (of the whole macroclassifier).
    pub f: f64,
    /// Experience.
    pub exp: u64,
    /// GA time stamp.
    pub ts: u64,
    /// Action-set-size estimate.
    pub as_size: f64,
    /// Numerosity.
    pub n: u32,
}

/// The XCS parameters a core uses, taken from [`XcsConfig`] or [`XtcsConfig`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct XcsParams {
    pub n: usize,
    pub beta: f64,
    pub gamma: f64,
    pub theta_ga: u64,
    pub eps0: f64,
    pub alpha: f64,
    pub nu: f64,
    pub chi: f64,
    pub theta_del: u64,
    pub delta: f64,
    pub p_i: f64,
    pub eps_i: f64,
    pub f_i: f64,
    pub theta_sub: u64,
    pub theta_mna: usize,
    pub ga_subsumption: bool,
    pub as_subsumption: bool,
    pub offspring_fitness_factor: f64,
    pub offspring_error_factor: f64,
    pub offspring_init: OffspringInit,
    pub offspring_micro_fitness: bool,
    pub distinct_parents: bool,
    pub mutation: Mutation,
    pub gradient: bool,
    pub selection: Selection,
    pub tournament_size: f64,
    pub explore: Explore,
    /// `p_explore` (ε-greedy); left out of saved states at its default, as before the option.
    #[serde(default = "crate::config::p_explore_default", skip_serializing_if = "crate::config::is_p_explore_default")]
    pub p_explore: f64,
    pub ops: OperatorParams,
    pub crossover: CrossoverKind,
}

impl XcsParams {
    pub fn from_xcs(c: &XcsConfig, n_actions: usize) -> Self {
        XcsParams {
            n: c.n,
            beta: c.beta,
            gamma: c.gamma,
            theta_ga: c.theta_ga as u64,
            eps0: c.eps0,
            alpha: c.alpha,
            nu: c.nu,
            chi: c.chi,
            theta_del: c.theta_del as u64,
            delta: c.delta,
            p_i: c.p_i,
            eps_i: c.eps_i,
            f_i: c.f_i,
            theta_sub: c.theta_sub as u64,
            theta_mna: if c.theta_mna == 0 { n_actions } else { c.theta_mna },
            ga_subsumption: c.ga_subsumption,
            as_subsumption: c.as_subsumption,
            offspring_fitness_factor: c.offspring_fitness_factor,
            offspring_error_factor: c.offspring_error_factor,
            offspring_init: c.offspring_init,
            offspring_micro_fitness: c.offspring_micro_fitness,
            distinct_parents: c.distinct_parents,
            mutation: c.mutation,
            gradient: c.gradient,
            selection: c.selection,
            tournament_size: c.tournament_size,
            explore: c.explore,
            p_explore: c.p_explore,
            ops: OperatorParams { p_hash: c.p_hash, c_max: c.c_max, mu: c.mu, mutation_step: c.mutation_step },
            crossover: CrossoverKind::TwoPoint,
        }
    }
    pub fn from_xtcs(c: &XtcsConfig, n_actions: usize) -> Self {
        XcsParams {
            n: c.n,
            beta: c.beta,
            gamma: 0.0,
            theta_ga: c.theta_ga as u64,
            eps0: c.eps0,
            alpha: c.alpha,
            nu: c.nu,
            chi: c.chi,
            theta_del: c.theta_del as u64,
            delta: c.delta,
            p_i: c.p_i,
            eps_i: c.eps_i,
            f_i: c.f_i,
            theta_sub: c.theta_sub as u64,
            theta_mna: if c.theta_mna == 0 { n_actions } else { c.theta_mna },
            ga_subsumption: c.ga_subsumption,
            as_subsumption: c.as_subsumption,
            offspring_fitness_factor: c.offspring_fitness_factor,
            offspring_error_factor: c.offspring_error_factor,
            offspring_init: OffspringInit::Parents,
            offspring_micro_fitness: false,
            distinct_parents: false,
            mutation: c.mutation,
            gradient: c.gradient,
            selection: c.selection,
            tournament_size: c.tournament_size,
            explore: c.explore,
            p_explore: c.p_explore,
            ops: OperatorParams { p_hash: c.p_hash, c_max: c.c_max, mu: c.mu, mutation_step: c.mutation_step },
            // lcs.md: real-valued crossover is one point over all alleles.
            crossover: CrossoverKind::OnePoint,
        }
    }
}

/// Deletion vote: as x n, times mean_f / (F/n) for an experienced
/// classifier whose micro fitness is below delta x mean_f.
pub(crate) fn deletion_vote<C: Condition>(p: &XcsParams, cl: &XClassifier<C>, mean_f: f64) -> f64 {
    vote_of(cl.as_size * cl.n as f64, cl.f / cl.n as f64, cl.exp > p.theta_del, mean_f, p.delta * mean_f)
}

/// Calls `each` with the index of every element of `xs` for which `test` holds, in order,
/// until `each` returns false. The tests run 64 at a time into a mask, without a branch on
/// their outcome (which is data, and would be mispredicted often) and without a store, so
/// they do not wait on each other; the indices are then taken from the mask.
#[inline]
fn for_each_hit<T>(xs: &[T], test: impl Fn(usize, &T) -> bool, mut each: impl FnMut(usize) -> bool) {
    for (c, chunk) in xs.chunks(64).enumerate() {
        let mut bits = 0u64;
        for (j, x) in chunk.iter().enumerate() {
            bits |= (test(c * 64 + j, x) as u64) << j;
        }
        if !for_each_bit(c * 64, bits, &mut each) {
            return;
        }
    }
}

/// The first index `i` with `xs[i] == d` and `confirm(i)`. Blocks of 64 with no `d` are
/// passed over by a test that compares several entries at a time (an `or` of equalities,
/// without a branch), so only a block holding `d` is read entry by entry.
#[inline]
fn first_equal(xs: &[u32], d: u32, confirm: impl Fn(usize) -> bool) -> Option<usize> {
    for (c, chunk) in xs.chunks(64).enumerate() {
        if chunk.iter().fold(false, |any, &e| any | (e == d)) {
            let found = chunk.iter().enumerate().find(|&(j, &e)| e == d && confirm(c * 64 + j));
            if let Some((j, _)) = found {
                return Some(c * 64 + j);
            }
        }
    }
    None
}

/// Calls `each` with `base + j` for every set bit `j` of `bits`, in order, until it returns
/// false (then returns false).
#[inline]
fn for_each_bit(base: usize, mut bits: u64, mut each: impl FnMut(usize) -> bool) -> bool {
    while bits != 0 {
        if !each(base + bits.trailing_zeros() as usize) {
            return false;
        }
        bits &= bits - 1;
    }
    true
}

/// The digest of a key and action that [`KeyCache`] keeps per classifier: equal for equal
/// keys and actions, and 32 bits, so looking for an identical classifier compares 32 bits
/// per classifier (several at a time) before any key.
#[inline]
fn digest<C: Condition>(key: &C::Key, action: u32) -> u32 {
    let h = (C::key_digest(key) ^ action as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    (h >> 32) as u32
}

/// Dense copies of what the hot loops read of each classifier, in step with the population
/// (a structure of arrays beside it): the match key ([`Condition::key`]), the action and a
/// digest of both, which forming \[M\] and \[A\] and looking for an identical classifier
/// scan instead of the classifiers; p x F and F, which the prediction array adds up; n,
/// which the numerosity of \[M\] adds up; and what a deletion vote is made of (F, as x n,
/// F/n, experienced), which deletion reads instead of the classifiers. The parts are
/// refreshed wherever a classifier's p, F, n, as or experience changes, so these loops
/// read them without touching the classifiers.
/// It is a cache: not saved, rebuilt whenever it is out of step (after a load, or a test
/// hook that edits the population), and never part of equality.
#[derive(Clone, Debug)]
pub struct KeyCache<K> {
    keys: Vec<K>,
    /// The action of each classifier.
    actions: Vec<u32>,
    /// A 32-bit digest of each classifier's key and action ([`digest`]).
    digests: Vec<u32>,
    /// p x F and F of each classifier, side by side: what the prediction array adds up.
    pf: Vec<[f64; 2]>,
    /// F of each classifier.
    f: Vec<f64>,
    /// as x n of each classifier (the vote before the low-fitness term).
    base: Vec<f64>,
    /// F / n of each classifier.
    micro_f: Vec<f64>,
    /// (as x n) / (F / n) of each classifier.
    ratio: Vec<f64>,
    /// exp > theta_del for each classifier.
    experienced: Vec<bool>,
    /// n of each classifier.
    n: Vec<u32>,
    /// Per action, the sums of p x F and of F over the \[M\] of the last scan, in its order;
    /// fresh until a part or the population changes.
    sums: Vec<[f64; 2]>,
    sums_fresh: bool,
    /// Scratch: the accuracy of each member of the set being updated.
    acc: Vec<f64>,
    /// Deletion's figures of blocks of the vote parts, marked wherever a part changes.
    wheel: Wheel,
    /// Scratch: deletion's votes (the plain computation).
    votes: Vec<f64>,
    /// Set when the population may have been edited in place.
    stale: bool,
    /// Whether every key decides its matches alone (false may be pessimistic after removals).
    all_decide: bool,
}

impl<K> Default for KeyCache<K> {
    fn default() -> Self {
        Self {
            keys: Vec::new(),
            actions: Vec::new(),
            digests: Vec::new(),
            pf: Vec::new(),
            f: Vec::new(),
            base: Vec::new(),
            micro_f: Vec::new(),
            ratio: Vec::new(),
            experienced: Vec::new(),
            n: Vec::new(),
            sums: Vec::new(),
            sums_fresh: false,
            acc: Vec::new(),
            wheel: Wheel::default(),
            votes: Vec::new(),
            stale: false,
            all_decide: true,
        }
    }
}

impl<K> PartialEq for KeyCache<K> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<K> KeyCache<K> {
    /// The vote parts of `cl`, computed as [`deletion_vote`] does.
    #[inline]
    fn parts<C: Condition>(cl: &XClassifier<C>, theta_del: u64) -> (f64, f64, f64, f64, bool) {
        let n = cl.n as f64;
        let (base, micro_f) = (cl.as_size * n, cl.f / n);
        (cl.f, base, micro_f, base / micro_f, cl.exp > theta_del)
    }
    fn push_parts<C: Condition>(&mut self, cl: &XClassifier<C>, theta_del: u64) {
        let (f, base, micro_f, ratio, experienced) = Self::parts(cl, theta_del);
        self.wheel.touched(self.f.len());
        self.sums_fresh = false;
        self.pf.push([cl.p * cl.f, cl.f]);
        self.f.push(f);
        self.base.push(base);
        self.micro_f.push(micro_f);
        self.ratio.push(ratio);
        self.experienced.push(experienced);
        self.n.push(cl.n);
    }
    #[inline]
    fn set_parts<C: Condition>(&mut self, i: usize, cl: &XClassifier<C>, theta_del: u64) {
        let (f, base, micro_f, ratio, experienced) = Self::parts(cl, theta_del);
        self.wheel.touched(i);
        self.sums_fresh = false;
        self.pf[i] = [cl.p * cl.f, cl.f];
        self.f[i] = f;
        self.base[i] = base;
        self.micro_f[i] = micro_f;
        self.ratio[i] = ratio;
        self.experienced[i] = experienced;
        self.n[i] = cl.n;
    }
    fn swap_remove(&mut self, i: usize) {
        // The last classifier moves to i, and the last block loses one.
        self.sums_fresh = false;
        self.wheel.touched(i);
        self.wheel.touched(self.f.len() - 1);
        self.keys.swap_remove(i);
        self.actions.swap_remove(i);
        self.digests.swap_remove(i);
        self.pf.swap_remove(i);
        self.f.swap_remove(i);
        self.base.swap_remove(i);
        self.micro_f.swap_remove(i);
        self.ratio.swap_remove(i);
        self.experienced.swap_remove(i);
        self.n.swap_remove(i);
    }
    fn clear(&mut self) {
        self.sums_fresh = false;
        self.wheel.clear();
        self.keys.clear();
        self.actions.clear();
        self.digests.clear();
        self.pf.clear();
        self.f.clear();
        self.base.clear();
        self.micro_f.clear();
        self.ratio.clear();
        self.experienced.clear();
        self.n.clear();
    }
    /// The deletion votes' parts.
    fn vote_parts(&self) -> VoteParts<'_> {
        VoteParts {
            f: &self.f,
            base: &self.base,
            micro_f: &self.micro_f,
            ratio: &self.ratio,
            experienced: &self.experienced,
        }
    }
}

/// The accuracy-based core.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct XcsCore<C: Condition> {
    pub p: XcsParams,
    pub n_actions: usize,
    pub input_len: usize,
    pub pop: Vec<XClassifier<C>>,
    /// Summed numerosity of `pop`.
    pub micro: u64,
    pub rng: Rng,
    /// Learning time (steps).
    pub time: u64,
    pub sets: Sets,
    pub pa: Vec<f64>,
    pub pa_fit: Vec<f64>,
    pub present: Vec<bool>,
    pub rec: StepRecord,
    #[serde(skip)]
    keys: KeyCache<C::Key>,
    #[serde(skip)]
    memo: MatchMemo<C>,
}

impl<C: Condition> XcsCore<C> {
    pub fn new(p: XcsParams, n_actions: usize, input_len: usize, rng: Rng) -> Self {
        XcsCore {
            p,
            n_actions,
            input_len,
            pop: Vec::new(),
            micro: 0,
            rng,
            time: 0,
            sets: Sets::default(),
            pa: vec![0.0; n_actions],
            pa_fit: vec![0.0; n_actions],
            present: vec![false; n_actions],
            rec: StepRecord::default(),
            keys: KeyCache::default(),
            memo: MatchMemo::default(),
        }
    }

    /// [`Self::new`] for a system with `n_actions` actions over inputs of `input_len`
    /// positions, after checking them and theta_mna, with an RNG seeded by `seed`.
    pub fn seeded(p: XcsParams, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        check_args(n_actions, input_len)?;
        check_theta_mna(p.theta_mna, n_actions, p.n)?;
        Ok(Self::new(p, n_actions, input_len, Rng::seed_from_u64(seed)))
    }

    /// Whether the key cache is in step with the population.
    fn keys_in_step(&self) -> bool {
        !self.keys.stale && self.keys.keys.len() == self.pop.len()
    }

    /// Rebuilds the key cache if it is out of step.
    fn refresh_keys(&mut self) {
        if !self.keys_in_step() {
            let theta_del = self.p.theta_del;
            self.keys.clear();
            self.memo.clear();
            for c in &self.pop {
                self.keys.keys.push(c.cond.key());
                self.keys.actions.push(c.action);
                self.keys.digests.push(digest::<C>(&c.cond.key(), c.action));
                self.keys.push_parts(c, theta_del);
            }
            self.keys.stale = false;
            self.keys.all_decide = self.keys.keys.iter().all(C::key_decides);
        }
    }

    /// Whether the key cache, where it is in step, holds every classifier's key and vote
    /// parts as computed from the classifier now (bit for bit): what deletion relies on.
    #[cfg(test)]
    pub(crate) fn cache_agrees(&self) -> bool {
        if !self.keys_in_step() {
            return true;
        }
        let bits = |(f, base, micro_f, ratio, experienced): (f64, f64, f64, f64, bool)| {
            (f.to_bits(), base.to_bits(), micro_f.to_bits(), ratio.to_bits(), experienced)
        };
        let k = &self.keys;
        let sums_agree = !k.sums_fresh || {
            let mut sums = vec![[0.0f64; 2]; self.n_actions];
            for &i in &self.sets.m {
                let (s, [p_f, f]) = (&mut sums[k.actions[i as usize] as usize], k.pf[i as usize]);
                (s[0], s[1]) = (s[0] + p_f, s[1] + f);
            }
            let bits = |v: &[[f64; 2]]| v.iter().map(|s| s.map(f64::to_bits)).collect::<Vec<_>>();
            bits(&sums) == bits(&k.sums)
        };
        sums_agree
            && k.wheel.agrees(&k.vote_parts())
            && self.memo.agrees(&k.keys, k.all_decide)
            && self.pop.iter().enumerate().all(|(i, c)| {
                (k.keys[i], k.actions[i], k.digests[i])
                    == (c.cond.key(), c.action, digest::<C>(&c.cond.key(), c.action))
                    && k.pf[i].map(f64::to_bits) == [c.p * c.f, c.f].map(f64::to_bits)
                    && k.n[i] == c.n
                    && bits((k.f[i], k.base[i], k.micro_f[i], k.ratio[i], k.experienced[i]))
                        == bits(KeyCache::<C::Key>::parts(c, self.p.theta_del))
            })
    }

    /// How many inputs' match sets are remembered.
    #[cfg(test)]
    pub(crate) fn remembered_inputs(&self) -> usize {
        self.memo.len()
    }

    /// Marks the key cache out of step (the population was handed out mutably).
    pub fn population_edited(&mut self) {
        self.keys.stale = true;
    }

    /// Appends a classifier to the population (numerosity is the caller's to count).
    pub fn push(&mut self, cl: XClassifier<C>) {
        if self.keys_in_step() {
            let key = cl.cond.key();
            self.keys.all_decide &= C::key_decides(&key);
            if self.keys.all_decide {
                self.memo.pushed(self.keys.keys.len(), &key);
            } else {
                self.memo.clear();
            }
            self.keys.digests.push(digest::<C>(&key, cl.action));
            self.keys.keys.push(key);
            self.keys.actions.push(cl.action);
            self.keys.push_parts(&cl, self.p.theta_del);
        }
        self.pop.push(cl);
    }

    /// Removes classifier `i` (the last one takes its index; sets are patched).
    fn remove(&mut self, i: usize) {
        if self.keys_in_step() {
            self.memo.removed(i, self.pop.len() - 1);
            self.keys.swap_remove(i);
        }
        remove_at(&mut self.pop, &mut self.sets, i);
    }

    /// Refreshes the vote parts of classifier `i` after its F, n, as or experience changed.
    #[inline]
    fn touched(&mut self, i: usize) {
        if self.keys_in_step() {
            self.keys.set_parts(i, &self.pop[i], self.p.theta_del);
        }
    }

    /// [`Self::touched`] for every member of set `s`.
    fn touched_set(&mut self, s: Set) {
        if self.keys_in_step() {
            let theta_del = self.p.theta_del;
            for &i in self.sets.get(s) {
                self.keys.set_parts(i as usize, &self.pop[i as usize], theta_del);
            }
        }
    }

    fn could_subsume(&self, cl: &XClassifier<C>) -> bool {
        cl.exp > self.p.theta_sub && cl.eps < self.p.eps0
    }

    /// Fills \[M\] with the classifiers matching `x` and `present` with their actions (no
    /// covering).
    pub fn scan(&mut self, x: &C::Input) {
        self.refresh_keys();
        // The actions present gather in a register mask (actions 0-63), not in memory; the
        // prediction array's sums are made on the way, in [M]'s order.
        let KeyCache { keys, actions, all_decide, pf, sums, .. } = &mut self.keys;
        let pop = &self.pop;
        let m = &mut self.sets.m;
        m.clear();
        sums.clear();
        sums.resize(self.n_actions, [0.0; 2]);
        let mut present = 0u64;
        let mut hit = |i: usize| {
            m.push(i as u32);
            let a = actions[i];
            present |= 1u64 << (a & 63);
            let (s, [p_f, f]) = (&mut sums[a as usize], pf[i]);
            s[0] += p_f;
            s[1] += f;
            true
        };
        let digest = if *all_decide { C::input_digest(x) } else { None };
        if let Some(bits) = digest.and_then(|d| self.memo.get(d)) {
            // An input seen before: its match set is remembered, in step with the keys.
            for (w, &word) in bits.iter().enumerate() {
                for_each_bit(w * 64, word, &mut hit);
            }
        } else if *all_decide {
            for_each_hit(keys, |_, key| C::key_may_match(key, x), &mut hit);
            if let Some(d) = digest {
                self.memo.remember(d, x, m, keys.len());
            }
        } else {
            let test =
                |i: usize, key: &C::Key| C::key_may_match(key, x) && (C::key_decides(key) || pop[i].cond.matches(x));
            for_each_hit(keys, test, &mut hit);
        }
        if self.n_actions <= 64 {
            for (a, p) in self.present.iter_mut().enumerate() {
                *p = present >> a & 1 == 1;
            }
        } else {
            self.present.iter_mut().for_each(|b| *b = false);
            for &i in m.iter() {
                self.present[actions[i as usize] as usize] = true;
            }
        }
        self.keys.sums_fresh = true;
    }

    /// Forms \[M\] for `x`, covering until `theta_mna` actions are present.
    pub fn match_set(&mut self, x: &C::Input) {
        loop {
            self.scan(x);
            let distinct = self.present.iter().filter(|&&b| b).count();
            if distinct >= self.p.theta_mna {
                return;
            }
            // One new classifier per missing action, the missing actions
            // taken in random order until theta_mna are present (Butz &
            // Wilson 2001 pick a random missing action per cover).
            let ops = self.p.ops;
            let mut have = distinct;
            while have < self.p.theta_mna {
                let missing = self.n_actions - have;
                let mut pick = self.rng.random_range(0..missing);
                let mut a = 0;
                for (k, &p) in self.present.iter().enumerate() {
                    if !p {
                        if pick == 0 {
                            a = k;
                            break;
                        }
                        pick -= 1;
                    }
                }
                let cond = C::cover(x, &ops, &mut self.rng);
                self.push(XClassifier {
                    cond,
                    action: a as u32,
                    p: self.p.p_i,
                    eps: self.p.eps_i,
                    f: self.p.f_i,
                    exp: 0,
                    ts: self.time,
                    as_size: 1.0,
                    n: 1,
                });
                self.present[a] = true;
                have += 1;
                self.micro += 1;
                self.rec.covers += 1;
            }
            self.enforce_size();
            // Rescan: deletion may have removed a fresh cover.
        }
    }

    /// Fills the prediction array from \[M\].
    pub fn prediction_array(&mut self) {
        // From the key cache's p x F, F and action (the classifiers' own, bit for bit), in the
        // order of \[M\].
        // The last scan's sums when nothing changed since (the same additions in the same
        // order), else made here.
        self.refresh_keys();
        let KeyCache { actions, pf, sums, sums_fresh, .. } = &self.keys;
        let (pa, pa_fit) = (&mut self.pa[..], &mut self.pa_fit[..]);
        if *sums_fresh {
            for (a, &[p_f, f]) in sums.iter().enumerate() {
                (pa[a], pa_fit[a]) = (p_f, f);
            }
        } else {
            pa.iter_mut().for_each(|v| *v = 0.0);
            pa_fit.iter_mut().for_each(|v| *v = 0.0);
            for &i in &self.sets.m {
                let (a, [p_f, f]) = (actions[i as usize] as usize, pf[i as usize]);
                pa[a] += p_f;
                pa_fit[a] += f;
            }
        }
        for a in 0..self.n_actions {
            if self.pa_fit[a] > 0.0 {
                self.pa[a] /= self.pa_fit[a];
            }
        }
    }

    /// The prediction array of the classifiers of \[P\] matching `x`, leaving \[M\], the
    /// stored array and the population as they are (no covering): entry `a` is the
    /// fitness-weighted mean prediction of the matching classifiers advocating `a` (0 when
    /// their fitness sums to 0), `None` when none does.
    pub fn prediction_array_of(&self, x: &C::Input) -> Vec<Option<f64>> {
        let mut pf = vec![0.0; self.n_actions];
        let mut f = vec![0.0; self.n_actions];
        let mut present = vec![false; self.n_actions];
        for cl in self.pop.iter().filter(|cl| cl.cond.matches(x)) {
            let a = cl.action as usize;
            pf[a] += cl.p * cl.f;
            f[a] += cl.f;
            present[a] = true;
        }
        (0..self.n_actions).map(|a| present[a].then(|| if f[a] > 0.0 { pf[a] / f[a] } else { 0.0 })).collect()
    }

    /// max over present actions of the prediction array.
    pub fn max_pa(&self) -> f64 {
        let m = (0..self.n_actions).filter(|&a| self.present[a]).map(|a| self.pa[a]).fold(f64::NEG_INFINITY, f64::max);
        if m.is_finite() {
            m
        } else {
            0.0
        }
    }

    /// Chooses an action among those present in \[M\] by the policy of `mode` and forms
    /// \[A\].
    pub fn choose_action(&mut self, mode: Mode) -> usize {
        let pol = policy(&mut self.rng, mode, self.p.explore, self.p.p_explore);
        let a = choose(&mut self.rng, pol, &self.pa, &self.present);
        self.refresh_keys();
        let actions = &self.keys.actions;
        self.sets.form_action_set(|i| actions[i as usize] as usize == a);
        a
    }

    /// Adds a classifier as given, then deletes to keep N (test and seeding hook; sets are
    /// cleared, as indices would otherwise be stale).
    pub fn insert_as_given(&mut self, cl: XClassifier<C>) {
        self.micro += cl.n as u64;
        self.push(cl);
        self.sets = Sets::default();
        self.enforce_size();
    }

    /// Fitness-weighted mean prediction of a set (0 if its fitness is 0).
    pub fn set_prediction(&self, s: Set) -> f64 {
        let (mut pf, mut f) = (0.0, 0.0);
        for &i in self.sets.get(s) {
            let cl = &self.pop[i as usize];
            pf += cl.p * cl.f;
            f += cl.f;
        }
        if f > 0.0 {
            pf / f
        } else {
            0.0
        }
    }

    /// Raw accuracy k.
    pub fn accuracy(&self, eps: f64) -> f64 {
        if eps < self.p.eps0 {
            1.0
        } else {
            self.p.alpha * (eps / self.p.eps0).powf(-self.p.nu)
        }
    }

    /// Updates set `s` toward target `target`: exp, p, eps, as, fitness,
    /// then action-set subsumption when enabled.
    pub fn update(&mut self, s: Set, target: f64) {
        let set = self.sets.get(s);
        let sum_n: f64 = set.iter().map(|&i| self.pop[i as usize].n as f64).sum();
        let sum_f: f64 = set.iter().map(|&i| self.pop[i as usize].f).sum();
        let beta = self.p.beta;
        for k in 0..self.sets.get(s).len() {
            let i = self.sets.get(s)[k] as usize;
            let cl = &mut self.pop[i];
            cl.exp += 1;
            let mam = (cl.exp as f64) < 1.0 / beta;
            let rate = if mam { 1.0 / cl.exp as f64 } else { beta };
            // Gradient (XCSG): scale the Widrow-Hoff prediction step by the
            // member's share of the set's fitness.
            let p_rate = if self.p.gradient && !mam && sum_f > 0.0 { rate * cl.f / sum_f } else { rate };
            cl.p += p_rate * (target - cl.p);
            // Butz & Wilson 2001: the error uses the just-updated prediction.
            cl.eps += rate * ((target - cl.p).abs() - cl.eps);
            cl.as_size += rate * (sum_n - cl.as_size);
        }
        self.update_fitness(s);
        if self.p.as_subsumption {
            self.action_set_subsumption(s);
        }
    }

    /// F += beta (k' - F), k' = k n / sum(k n) over the set.
    pub fn update_fitness(&mut self, s: Set) {
        // Each member's accuracy (a powf) is computed once, for the sum and for its share.
        let mut acc = std::mem::take(&mut self.keys.acc);
        acc.clear();
        let mut acc_sum = 0.0;
        for &i in self.sets.get(s) {
            let cl = &self.pop[i as usize];
            let k = self.accuracy(cl.eps);
            acc.push(k);
            acc_sum += k * cl.n as f64;
        }
        if acc_sum > 0.0 {
            let beta = self.p.beta;
            for (&i, &k) in self.sets.get(s).iter().zip(&acc) {
                let cl = &mut self.pop[i as usize];
                let kn = k * cl.n as f64;
                cl.f += beta * (kn / acc_sum - cl.f);
            }
        }
        self.keys.acc = acc;
        // F here, and exp and as in [`Self::update`] before it, feed the deletion votes.
        self.touched_set(s);
    }

    fn action_set_subsumption(&mut self, s: Set) {
        let mut best: Option<usize> = None;
        for k in 0..self.sets.get(s).len() {
            let i = self.sets.get(s)[k] as usize;
            if !self.could_subsume(&self.pop[i]) {
                continue;
            }
            match best {
                None => best = Some(i),
                Some(b) => {
                    let (gi, gb) = (self.pop[i].cond.generality(), self.pop[b].cond.generality());
                    if gi > gb || (gi == gb && self.rng.random::<bool>()) {
                        best = Some(i);
                    }
                }
            }
        }
        let Some(b) = best else { return };
        self.sets.s1.clear();
        for k in 0..self.sets.get(s).len() {
            let i = self.sets.get(s)[k] as usize;
            if i != b && self.pop[b].cond.is_more_general(&self.pop[i].cond) {
                self.sets.s1.push(i as u32);
            }
        }
        self.sets.s2.clear();
        self.sets.s2.push(b as u32);
        while let Some(v) = self.sets.s1.pop() {
            let b = self.sets.s2[0] as usize;
            let n = self.pop[v as usize].n;
            self.pop[b].n += n;
            self.touched(b);
            self.rec.as_subsumed += n;
            // Numerosity moves to the subsumer: the micro count is unchanged.
            self.remove(v as usize);
        }
    }

    /// One parent drawn from set `s` (roulette on fitness, or a tournament), never the
    /// classifier `exclude` when the set has another.
    pub(crate) fn select_parent(&mut self, s: Set, exclude: Option<usize>) -> usize {
        let set = self.sets.get(s);
        let exclude = exclude.filter(|_| set.len() > 1);
        let allowed = |i: u32| Some(i as usize) != exclude;
        match self.p.selection {
            Selection::Roulette => {
                let pop = &self.pop;
                let k = roulette(&mut self.rng, set.iter().map(|&i| if allowed(i) { pop[i as usize].f } else { 0.0 }));
                set[k] as usize
            }
            Selection::Tournament => {
                // Each micro-classifier joins with probability tournament_size;
                // the member with the best micro fitness F/n wins.
                let tau = self.p.tournament_size;
                loop {
                    let mut winner: Option<usize> = None;
                    for &i in set.iter().filter(|&&i| allowed(i)) {
                        let cl = &self.pop[i as usize];
                        let joins = 1.0 - (1.0 - tau).powi(cl.n as i32);
                        if self.rng.random::<f64>() < joins {
                            let better = match winner {
                                None => true,
                                Some(w) => {
                                    let wc = &self.pop[w];
                                    cl.f / cl.n as f64 > wc.f / wc.n as f64
                                }
                            };
                            if better {
                                winner = Some(i as usize);
                            }
                        }
                    }
                    if let Some(w) = winner {
                        return w;
                    }
                }
            }
        }
    }

    /// Runs the GA in set `s` when the numerosity-weighted mean time stamp is
    /// more than theta_GA old. `x` is the input the set matched (niche
    /// mutation); `reward` is what the children's prediction starts from under
    /// `offspring_init = reward`.
    pub fn ga(&mut self, s: Set, x: &C::Input, reward: f64) {
        let set = self.sets.get(s);
        if set.is_empty() {
            return;
        }
        let (mut sum_n, mut sum_ts, mut sum_eps) = (0.0, 0.0, 0.0);
        for &i in set {
            let cl = &self.pop[i as usize];
            sum_n += cl.n as f64;
            sum_ts += cl.ts as f64 * cl.n as f64;
            sum_eps += cl.eps * cl.n as f64;
        }
        if self.time as f64 - sum_ts / sum_n <= self.p.theta_ga as f64 {
            return;
        }
        self.rec.ga_runs += 1;
        for k in 0..self.sets.get(s).len() {
            let i = self.sets.get(s)[k] as usize;
            self.pop[i].ts = self.time;
        }
        let p1 = self.select_parent(s, None);
        let p2 = self.select_parent(s, self.p.distinct_parents.then_some(p1));
        let mut c1 = self.pop[p1].clone();
        let mut c2 = self.pop[p2].clone();
        for c in [&mut c1, &mut c2] {
            if self.p.offspring_micro_fitness {
                c.f /= c.n as f64;
            }
            c.n = 1;
            c.exp = 0;
        }
        if self.rng.random::<f64>() < self.p.chi {
            c1.cond.crossover(&mut c2.cond, self.p.crossover, &mut self.rng);
            let (pp, pe, pf) = ((c1.p + c2.p) / 2.0, (c1.eps + c2.eps) / 2.0, (c1.f + c2.f) / 2.0);
            for c in [&mut c1, &mut c2] {
                c.p = pp;
                c.eps = pe;
                c.f = pf;
            }
        }
        let ops = self.p.ops;
        let niche = (self.p.mutation == Mutation::Niche).then_some(x);
        for c in [&mut c1, &mut c2] {
            c.f *= self.p.offspring_fitness_factor;
            c.eps *= self.p.offspring_error_factor;
            if self.p.offspring_init == OffspringInit::Reward {
                c.p = reward;
                c.eps = sum_eps / sum_n;
            }
            c.cond.mutate(niche, &ops, &mut self.rng);
            if self.n_actions > 1 && self.rng.random::<f64>() < ops.mu {
                // A different action, uniformly.
                let r = self.rng.random_range(0..self.n_actions as u32 - 1);
                c.action = if r >= c.action { r + 1 } else { r };
            }
        }
        // Insert both children first so parent indices stay valid, then delete.
        for c in [c1, c2] {
            self.micro += 1;
            if self.p.ga_subsumption {
                let sub = [p1, p2].into_iter().find(|&p| {
                    let par = &self.pop[p];
                    par.action == c.action && self.could_subsume(par) && par.cond.is_more_general(&c.cond)
                });
                if let Some(p) = sub {
                    self.pop[p].n += 1;
                    self.touched(p);
                    self.rec.ga_subsumed += 1;
                    continue;
                }
            }
            self.rec.ga_children += 1;
            self.insert(c);
        }
        self.enforce_size();
    }

    /// Adds a classifier (numerosity already counted in `micro`), merging
    /// into an identical one (same condition and action) if present.
    pub(crate) fn insert(&mut self, c: XClassifier<C>) {
        self.refresh_keys();
        let key = c.cond.key();
        let d = digest::<C>(&key, c.action);
        let KeyCache { keys, actions, digests, .. } = &self.keys;
        // Only the classifiers of an equal digest (next to none) have their keys, actions and
        // conditions compared.
        let same = first_equal(digests, d, |i| keys[i] == key && actions[i] == c.action && self.pop[i].cond == c.cond);
        match same {
            Some(i) => {
                self.pop[i].n += c.n;
                self.touched(i);
            }
            None => self.push(c),
        }
    }

    /// Deletion vote of one macroclassifier given mean micro fitness `mean_f`.
    pub fn deletion_vote(&self, cl: &XClassifier<C>, mean_f: f64) -> f64 {
        deletion_vote(&self.p, cl, mean_f)
    }

    /// Deletes until the summed numerosity is <= N.
    pub fn enforce_size(&mut self) {
        while self.micro > self.p.n as u64 {
            self.delete_one();
        }
    }

    fn delete_one(&mut self) {
        // The vote parts are kept in step with the population (no pass over the classifiers
        // here); [`crate::deletion::pick`] lands on the classifier the plain roulette of
        // [`deletion_vote`]s lands on, with the same draws.
        self.refresh_keys();
        let (mut wheel, mut votes) = (std::mem::take(&mut self.keys.wheel), std::mem::take(&mut self.keys.votes));
        let k = crate::deletion::pick(
            &mut self.rng,
            &self.keys.vote_parts(),
            self.micro,
            self.p.delta,
            &mut wheel,
            &mut votes,
        );
        (self.keys.wheel, self.keys.votes) = (wheel, votes);
        self.rec.deletions += 1;
        self.micro -= 1;
        if self.pop[k].n > 1 {
            self.pop[k].n -= 1;
            self.touched(k);
        } else {
            self.remove(k);
        }
    }

    /// Numerosity in set `s`.
    pub fn set_micro(&self, s: Set) -> u64 {
        let set = self.sets.get(s).iter();
        if self.keys_in_step() {
            set.map(|&i| self.keys.n[i as usize] as u64).sum()
        } else {
            set.map(|&i| self.pop[i as usize].n as u64).sum()
        }
    }
}

impl<C: Condition> Core for XcsCore<C> {
    type Cond = C;
    type Classifier = XClassifier<C>;
    core_parts!();

    fn is_valid(&self) -> bool {
        let na = self.n_actions;
        self.pa.len() == na
            && self.p.n >= self.p.theta_mna
            && self.pa_fit.len() == na
            && self.present.len() == na
            && self.sets.valid(self.pop.len())
            && self.micro == self.pop.iter().map(|c| c.n as u64).sum::<u64>()
            && self
                .pop
                .iter()
                .all(|c| (c.action as usize) < na && c.n > 0 && c.cond.len() == self.input_len && c.cond.is_valid())
    }

    fn stats(&self) -> PopStats {
        let micro = self.micro.max(1) as f64;
        let mut st = PopStats { macro_size: self.pop.len(), micro_size: self.micro, ..Default::default() };
        for c in &self.pop {
            let n = c.n as f64;
            st.mean_specificity += c.cond.specificity() * n / micro;
            st.mean_error += c.eps * n / micro;
            st.mean_prediction += c.p * n / micro;
            st.mean_fitness += c.f / micro;
            st.mean_experience += c.exp as f64 * n / micro;
        }
        st
    }

    fn match_specificity(&self, x: &C::Input) -> Option<f64> {
        crate::condition::mean_specificity(
            self.pop.iter().filter(|c| c.cond.matches(x)).map(|c| (c.cond.specificity(), c.n as f64)),
        )
    }

    fn match_specificity_macro(&self, x: &C::Input) -> Option<f64> {
        crate::condition::mean_specificity(
            self.pop.iter().filter(|c| c.cond.matches(x)).map(|c| (c.cond.specificity(), 1.0)),
        )
    }

    fn set_specificity(&self, set: &[u32]) -> Option<f64> {
        crate::condition::mean_specificity(
            set.iter().filter_map(|&i| self.pop.get(i as usize)).map(|c| (c.cond.specificity(), c.n as f64)),
        )
    }

    fn dump(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# {} macro, {} micro; condition : action  p  eps  F  exp  n  as  ts",
            self.pop.len(),
            self.micro
        );
        for c in &self.pop {
            let _ = writeln!(
                s,
                "{} : {}  p={:.3} eps={:.3} F={:.4} exp={} n={} as={:.2} ts={}",
                c.cond, c.action, c.p, c.eps, c.f, c.exp, c.n, c.as_size, c.ts
            );
        }
        s
    }
}
