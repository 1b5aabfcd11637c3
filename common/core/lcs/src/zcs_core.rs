//! The strength-based core shared by ZCS and TCS (Wilson 1994): covering by
//! phi, roulette on strength, bucket brigade, tax, panmictic GA with
//! inverse-strength replacement.

use std::fmt::Write as _;

use rand::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::api::{Mode, PopStats, StepRecord};
use crate::checks::check_args;
use crate::condition::{Condition, CrossoverKind, OperatorParams, Rng};
use crate::config::{ConfigError, DropChoice, Explore, Greedy, TcsConfig, ZcsConfig};
use crate::select::{argmax_ties, choose, policy, roulette};
use crate::sets::{remove_at, Set, Sets};
use crate::system::{core_parts, Core};

/// A ZCS classifier (no numerosity: ZCS and TCS keep every copy apart).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct ZClassifier<C: Condition> {
    /// Condition.
    pub cond: C,
    /// Action.
    pub action: u32,
    /// Strength S.
    pub s: f64,
}

/// Parameters of the strength core.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ZcsParams {
    pub n: usize,
    pub s0: f64,
    pub beta: f64,
    pub gamma: f64,
    pub tau: f64,
    pub chi: f64,
    pub rho: f64,
    pub phi: f64,
    pub explore: Explore,
    /// `p_explore` (ε-greedy); left out of saved states at its default, as before the option.
    #[serde(default = "crate::config::p_explore_default", skip_serializing_if = "crate::config::is_p_explore_default")]
    pub p_explore: f64,
    /// How a deterministic decision picks its action ([`Greedy`]; TCS: always the sum).
    /// States saved before the option existed load with the sum.
    #[serde(default)]
    pub greedy: Greedy,
    pub sigma: f64,
    pub eta: f64,
    pub drop_choice: DropChoice,
    pub ops: OperatorParams,
    pub crossover: CrossoverKind,
}

impl ZcsParams {
    pub fn from_zcs(c: &ZcsConfig) -> Self {
        ZcsParams {
            n: c.n,
            s0: c.s0,
            beta: c.beta,
            gamma: c.gamma,
            tau: c.tau,
            chi: c.chi,
            rho: c.rho,
            phi: c.phi,
            explore: c.explore,
            p_explore: c.p_explore,
            greedy: c.greedy,
            sigma: 0.0,
            eta: 0.0,
            drop_choice: DropChoice::Strongest,
            ops: OperatorParams { p_hash: c.p_hash, c_max: c.c_max, mu: c.mu, mutation_step: c.mutation_step },
            crossover: CrossoverKind::OnePoint,
        }
    }
    pub fn from_tcs(c: &TcsConfig) -> Self {
        ZcsParams {
            n: c.n,
            s0: c.s0,
            beta: c.beta,
            gamma: 0.0,
            tau: c.tau,
            chi: c.chi,
            rho: c.rho,
            phi: c.phi,
            explore: c.explore,
            p_explore: c.p_explore,
            greedy: Greedy::Sum,
            sigma: c.sigma,
            eta: c.eta,
            drop_choice: c.drop_choice,
            ops: OperatorParams { p_hash: c.p_hash, c_max: c.c_max, mu: c.mu, mutation_step: c.mutation_step },
            crossover: CrossoverKind::OnePoint,
        }
    }
}

/// Smallest strength used in the inverse-strength roulette (a zero-strength
/// classifier would otherwise have an infinite weight).
const MIN_STRENGTH: f64 = 1e-12;

/// The strength-based core.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct ZcsCore<C: Condition> {
    pub p: ZcsParams,
    pub n_actions: usize,
    pub input_len: usize,
    pub pop: Vec<ZClassifier<C>>,
    pub rng: Rng,
    pub time: u64,
    pub sets: Sets,
    pub sums: Vec<f64>,
    pub present: Vec<bool>,
    pub rec: StepRecord,
}

impl<C: Condition> ZcsCore<C> {
    /// A core with `N` random classifiers of strength S0 (Wilson 1994; the
    /// TCS initial population of random pairs).
    pub fn new(p: ZcsParams, n_actions: usize, input_len: usize, mut rng: Rng) -> Self {
        let ops = p.ops;
        let pop = (0..p.n)
            .map(|_| ZClassifier {
                cond: C::random(input_len, &ops, &mut rng),
                action: rng.random_range(0..n_actions as u32),
                s: p.s0,
            })
            .collect();
        ZcsCore {
            p,
            n_actions,
            input_len,
            pop,
            rng,
            time: 0,
            sets: Sets::default(),
            sums: vec![0.0; n_actions],
            present: vec![false; n_actions],
            rec: StepRecord::default(),
        }
    }

    /// [`Self::new`] for a system with `n_actions` actions over inputs of `input_len`
    /// positions, after checking them, with an RNG seeded by `seed`.
    pub fn seeded(p: ZcsParams, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        check_args(n_actions, input_len)?;
        Ok(Self::new(p, n_actions, input_len, Rng::seed_from_u64(seed)))
    }

    /// Removes one classifier by roulette on inverse strength.
    fn replace_one(&mut self) {
        if self.pop.is_empty() {
            return;
        }
        let k = roulette(&mut self.rng, self.pop.iter().map(|c| 1.0 / c.s.max(MIN_STRENGTH)));
        remove_at(&mut self.pop, &mut self.sets, k);
        self.rec.deletions += 1;
    }

    /// Adds a classifier, replacing one when \[P\] is full.
    fn add(&mut self, cl: ZClassifier<C>) -> usize {
        while self.pop.len() >= self.p.n {
            self.replace_one();
        }
        self.pop.push(cl);
        self.pop.len() - 1
    }

    /// Forms \[M\]; covers when it is empty or its strength is below phi x the
    /// mean strength of \[P\].
    pub fn match_set(&mut self, x: &C::Input) {
        self.sets.m.clear();
        let (mut sum_m, mut sum_p) = (0.0, 0.0);
        for (i, cl) in self.pop.iter().enumerate() {
            sum_p += cl.s;
            if cl.cond.matches(x) {
                self.sets.m.push(i as u32);
                sum_m += cl.s;
            }
        }
        let mean_p = if self.pop.is_empty() { self.p.s0 } else { sum_p / self.pop.len() as f64 };
        if self.sets.m.is_empty() || sum_m < self.p.phi * mean_p {
            let cond = C::cover(x, &self.p.ops, &mut self.rng);
            let action = self.rng.random_range(0..self.n_actions as u32);
            let i = self.add(ZClassifier { cond, action, s: mean_p });
            self.sets.m.push(i as u32);
            self.rec.covers += 1;
        }
        self.present.iter_mut().for_each(|b| *b = false);
        self.sums.iter_mut().for_each(|v| *v = 0.0);
        for &i in &self.sets.m {
            let cl = &self.pop[i as usize];
            self.present[cl.action as usize] = true;
            self.sums[cl.action as usize] += cl.s;
        }
    }

    /// Chooses an action among those in \[M\] by the policy of `mode` and forms \[A\]. A
    /// deterministic decision takes the largest summed strength, or with
    /// [`Greedy::Strongest`] the action of the strongest member of \[M\].
    pub fn choose_action(&mut self, mode: Mode) -> usize {
        let pol = policy(&mut self.rng, mode, self.p.explore, self.p.p_explore);
        let a = if pol == Explore::Deterministic && self.p.greedy == Greedy::Strongest && !self.sets.m.is_empty() {
            let s: Vec<f64> = self.sets.m.iter().map(|&i| self.pop[i as usize].s).collect();
            let k = argmax_ties(&mut self.rng, &s, &vec![true; s.len()]);
            self.pop[self.sets.m[k] as usize].action as usize
        } else {
            choose(&mut self.rng, pol, &self.sums, &self.present)
        };
        let pop = &self.pop;
        self.sets.form_action_set(|i| pop[i as usize].action as usize == a);
        a
    }

    /// Replaces the population (test and seeding hook; sets are cleared).
    pub fn replace_population(&mut self, pop: Vec<ZClassifier<C>>) {
        self.pop = pop;
        self.sets = Sets::default();
    }

    /// Multiplies the strengths of \[M\] \ \[A\] by (1 - tau).
    pub fn tax(&mut self, a: usize) {
        for &i in &self.sets.m {
            let cl = &mut self.pop[i as usize];
            if cl.action as usize != a {
                cl.s *= 1.0 - self.p.tau;
            }
        }
    }

    /// Takes beta x S from every member of set `s`; returns the bucket.
    pub fn collect_bucket(&mut self, s: Set) -> f64 {
        let mut bucket = 0.0;
        for k in 0..self.sets.get(s).len() {
            let cl = &mut self.pop[self.sets.get(s)[k] as usize];
            let d = self.p.beta * cl.s;
            cl.s -= d;
            bucket += d;
        }
        bucket
    }

    /// Adds `amount / |s|` to each member of `s`.
    pub fn share(&mut self, s: Set, amount: f64) {
        let len = self.sets.get(s).len();
        if len == 0 {
            return;
        }
        let each = amount / len as f64;
        for k in 0..len {
            self.pop[self.sets.get(s)[k] as usize].s += each;
        }
    }

    /// The GA with probability rho: two parents by roulette on strength over
    /// \[P\], one-point crossover with probability chi, free mutation, halved
    /// strengths, inverse-strength replacement.
    pub fn maybe_ga(&mut self) {
        if self.pop.is_empty() || self.rng.random::<f64>() >= self.p.rho {
            return;
        }
        self.rec.ga_runs += 1;
        let p1 = roulette(&mut self.rng, self.pop.iter().map(|c| c.s));
        let p2 = roulette(&mut self.rng, self.pop.iter().map(|c| c.s));
        // Each parent gives half its strength to its child (sequentially, so
        // a parent drawn twice gives a half, then a half of the rest).
        self.pop[p1].s /= 2.0;
        let mut c1 = self.pop[p1].clone();
        self.pop[p2].s /= 2.0;
        let mut c2 = self.pop[p2].clone();
        if self.rng.random::<f64>() < self.p.chi {
            c1.cond.crossover(&mut c2.cond, self.p.crossover, &mut self.rng);
            let mean = (c1.s + c2.s) / 2.0;
            c1.s = mean;
            c2.s = mean;
        }
        let ops = self.p.ops;
        for c in [&mut c1, &mut c2] {
            c.cond.mutate(None, &ops, &mut self.rng);
            if self.n_actions > 1 && self.rng.random::<f64>() < ops.mu {
                let r = self.rng.random_range(0..self.n_actions as u32 - 1);
                c.action = if r >= c.action { r + 1 } else { r };
            }
        }
        for c in [c1, c2] {
            self.add(c);
            self.rec.ga_children += 1;
        }
    }
}

impl<C: Condition> Core for ZcsCore<C> {
    type Cond = C;
    type Classifier = ZClassifier<C>;
    core_parts!();

    fn is_valid(&self) -> bool {
        let na = self.n_actions;
        self.sums.len() == na
            && self.present.len() == na
            && self.sets.valid(self.pop.len())
            && self.pop.iter().all(|c| (c.action as usize) < na && c.cond.len() == self.input_len && c.cond.is_valid())
    }

    fn stats(&self) -> PopStats {
        let n = self.pop.len().max(1) as f64;
        let mut st = PopStats { macro_size: self.pop.len(), micro_size: self.pop.len() as u64, ..Default::default() };
        for c in &self.pop {
            st.mean_specificity += c.cond.specificity() / n;
            st.mean_prediction += c.s / n;
        }
        st
    }

    fn match_specificity(&self, x: &C::Input) -> Option<f64> {
        crate::condition::mean_specificity(
            self.pop.iter().filter(|c| c.cond.matches(x)).map(|c| (c.cond.specificity(), 1.0)),
        )
    }

    /// ZCS classifiers have no numerosity: the same as [`Core::match_specificity`].
    fn match_specificity_macro(&self, x: &C::Input) -> Option<f64> {
        self.match_specificity(x)
    }

    fn set_specificity(&self, set: &[u32]) -> Option<f64> {
        crate::condition::mean_specificity(
            set.iter().filter_map(|&i| self.pop.get(i as usize)).map(|c| (c.cond.specificity(), 1.0)),
        )
    }

    fn dump(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# {} classifiers; condition : action  S", self.pop.len());
        for c in &self.pop {
            let _ = writeln!(s, "{} : {}  S={:.4}", c.cond, c.action, c.s);
        }
        s
    }
}
