//! XCS on discrete multistep problems (Wilson 1995, Butz & Wilson 2001): what XCS does in
//! [`Discrete`]'s two places, over the accuracy core.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::api::Mode;
use crate::book::TrialBook;
use crate::condition::{Condition, Ternary};
use crate::config::{ConfigError, CutOff, GaSet, XcsConfig};
use crate::discrete::Discrete;
use crate::sets::Set;
use crate::system::system;
use crate::xcs_core::{XClassifier, XcsCore, XcsParams};

/// An XCS learner over conditions `C` (ternary by default).
///
/// Per step: [`crate::StepLearner::decide`] forms \[M\] (covering until theta_mna
/// actions), the prediction array, chooses the action, forms \[A\], and
/// updates \[A\]-1 toward `r-1 + gamma max(PA)` then runs the GA there;
/// [`crate::StepLearner::reward`] either keeps \[A\] as \[A\]-1 or, at the end of the
/// trial, updates \[A\] toward `r` and runs the GA in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct Xcs<C: Condition = Ternary> {
    cfg: XcsConfig,
    core: XcsCore<C>,
    prev_reward: f64,
    prev_mode: Mode,
    prev_input: C::Owned,
    cur_input: C::Owned,
    pending: Option<Mode>,
    #[serde(flatten)]
    book: TrialBook,
}

impl<C: Condition> Xcs<C> {
    /// A new XCS with an empty population.
    pub fn new(cfg: XcsConfig, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let core = XcsCore::seeded(XcsParams::from_xcs(&cfg, n_actions), n_actions, input_len, seed)?;
        Ok(Xcs {
            cfg,
            core,
            prev_reward: 0.0,
            prev_mode: Mode::Explore,
            prev_input: C::Owned::default(),
            cur_input: C::Owned::default(),
            pending: None,
            book: TrialBook::default(),
        })
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.core.n_actions
    }
    /// The prediction array of the last decision (entries of actions absent
    /// from \[M\] are 0).
    pub fn prediction_array(&self) -> &[f64] {
        &self.core.pa
    }

    /// Test and seeding hook: adds a classifier as given (then deletes to
    /// keep N). Sets are cleared, as indices would otherwise be stale.
    #[doc(hidden)]
    pub fn insert_classifier(&mut self, cl: XClassifier<C>) {
        self.core.insert_as_given(cl);
    }
    /// Test hook: the population, mutable. Keep `n >= 1`; sets are cleared.
    #[doc(hidden)]
    pub fn population_mut(&mut self) -> &mut Vec<XClassifier<C>> {
        self.core.sets = Default::default();
        self.core.population_edited();
        &mut self.core.pop
    }
    /// Test hook: recount the summed numerosity after editing by hand.
    #[doc(hidden)]
    pub fn recount(&mut self) {
        self.core.micro = self.core.pop.iter().map(|c| c.n as u64).sum();
    }
    /// Test hook: sets the learning-time counter.
    #[doc(hidden)]
    pub fn set_time(&mut self, t: u64) {
        self.core.time = t;
    }
    /// Deletion vote of `cl` with mean micro fitness `mean_f` (exposed for tests).
    #[doc(hidden)]
    pub fn deletion_vote(&self, cl: &XClassifier<C>, mean_f: f64) -> f64 {
        self.core.deletion_vote(cl, mean_f)
    }

    /// Benchmark hook: forms \[M\] for `x` without covering; returns its size.
    #[doc(hidden)]
    pub fn match_only(&mut self, x: &C::Input) -> usize {
        self.core.scan(x);
        self.core.sets.m.len()
    }

    /// Whether a decision in `mode` updates sets: explore and deterministic always, exploit
    /// when `exploit_learns` (the default; Wilson 1995's exploit trials learn nothing).
    fn learns(&self, mode: Mode) -> bool {
        mode.learns() || (mode == Mode::Exploit && self.cfg.exploit_learns)
    }

    /// The sets the GA runs in for \[A\]-1 and for the last \[A\] (`ga_set`).
    fn ga_sets(&self) -> (Set, Set) {
        match self.cfg.ga_set {
            GaSet::Action => (Set::Prev, Set::A),
            GaSet::Match => (Set::PrevM, Set::M),
        }
    }
}

system!(Xcs, XcsCore, XcsConfig, "xcs");

impl<C: Condition> Discrete for Xcs<C> {
    fn pending_mut(&mut self) -> &mut Option<Mode> {
        &mut self.pending
    }

    fn form_sets(&mut self, x: &C::Input, mode: Mode) -> (usize, u64, f64) {
        let reinforce = self.learns(mode) && self.learns(self.prev_mode);
        let (ga_prev, _) = self.ga_sets();
        let core = &mut self.core;
        core.match_set(x);
        core.prediction_array();
        let a = core.choose_action(mode);
        if !core.sets.prev.is_empty() && reinforce {
            let max_pa = core.max_pa();
            let target = self.prev_reward + core.p.gamma * max_pa;
            core.update(Set::Prev, target);
            if self.prev_mode.evolves() {
                // What XCS-C hands its GA here (its children's prediction under
                // `offspring_init = reward`) is previousReward * gamma * max PA, a product.
                let ga_reward = self.prev_reward * core.p.gamma * max_pa;
                core.ga(ga_prev, self.prev_input.borrow(), ga_reward);
            }
        }
        C::store(x, &mut self.cur_input);
        (a, core.set_micro(Set::M), core.pa[a])
    }

    fn reinforce(&mut self, mode: Mode, r: f64, end_of_trial: bool, update_last: bool) {
        let learns = self.learns(mode);
        let (_, ga_last) = self.ga_sets();
        let core = &mut self.core;
        if end_of_trial {
            if update_last && learns {
                core.update(Set::A, r);
                if mode.evolves() {
                    core.ga(ga_last, self.cur_input.borrow(), r);
                }
            }
            core.sets.prev.clear();
            core.sets.prev_m.clear();
        } else {
            core.sets.copy(Set::A, Set::Prev);
            if ga_last == Set::M {
                core.sets.copy(Set::M, Set::PrevM);
            }
            self.prev_reward = r;
            self.prev_mode = mode;
            std::mem::swap(&mut self.prev_input, &mut self.cur_input);
        }
    }

    /// With `cutoff = drop`, \[A\]-1 was reinforced by the cut-off step's decision and \[A\]
    /// gets no update and no GA.
    fn cut_off_updates(&self) -> bool {
        self.cfg.cutoff == CutOff::Terminal
    }
}
