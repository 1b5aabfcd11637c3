//! ZCS on discrete multistep problems (Wilson 1994): what ZCS does in [`Discrete`]'s two
//! places, over the strength core.

use serde::{Deserialize, Serialize};

use crate::api::Mode;
use crate::book::TrialBook;
use crate::condition::{Condition, Ternary};
use crate::config::{ConfigError, ZcsConfig};
use crate::discrete::Discrete;
use crate::sets::Set;
use crate::system::system;
use crate::zcs_core::{ZClassifier, ZcsCore, ZcsParams};

/// A ZCS learner.
///
/// [`crate::StepLearner::decide`]: \[M\] (cover by phi), action by roulette on summed
/// strength (deterministic: the largest sum), \[A\]; then the implicit bucket
/// brigade's first half: beta x S leaves every member of \[A\] into the bucket,
/// gamma x bucket is shared over \[A\]-1, and \[M\] \ \[A\] is taxed by tau.
/// [`crate::StepLearner::reward`]: beta x r is shared over \[A\], the GA runs with
/// probability rho (Explore mode only), and \[A\] becomes \[A\]-1 (cleared at
/// the end of a trial).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct Zcs<C: Condition = Ternary> {
    cfg: ZcsConfig,
    core: ZcsCore<C>,
    pending: Option<Mode>,
    #[serde(flatten)]
    book: TrialBook,
}

impl<C: Condition> Zcs<C> {
    /// A new ZCS with `N` random classifiers of strength S0.
    pub fn new(cfg: ZcsConfig, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let core = ZcsCore::seeded(ZcsParams::from_zcs(&cfg), n_actions, input_len, seed)?;
        Ok(Zcs { cfg, core, pending: None, book: TrialBook::default() })
    }
    /// Test and seeding hook: replaces the population (sets are cleared).
    #[doc(hidden)]
    pub fn set_population(&mut self, pop: Vec<ZClassifier<C>>) {
        self.core.replace_population(pop);
    }
}

system!(Zcs, ZcsCore, ZcsConfig, "zcs");

impl<C: Condition> Discrete for Zcs<C> {
    fn pending_mut(&mut self) -> &mut Option<Mode> {
        &mut self.pending
    }

    fn form_sets(&mut self, x: &C::Input, mode: Mode) -> (usize, u64, f64) {
        let core = &mut self.core;
        core.match_set(x);
        let a = core.choose_action(mode);
        if mode.learns() {
            let bucket = core.collect_bucket(Set::A);
            core.share(Set::Prev, core.p.gamma * bucket);
            core.tax(a);
        }
        (a, core.sets.m.len() as u64, core.sums[a])
    }

    /// ZCS always treats a cut-off as an end of trial, so `update_last` is not read.
    fn reinforce(&mut self, mode: Mode, r: f64, end_of_trial: bool, _update_last: bool) {
        let core = &mut self.core;
        if mode.learns() {
            core.share(Set::A, core.p.beta * r);
        }
        if mode.evolves() {
            core.maybe_ga();
        }
        if end_of_trial || !mode.learns() {
            core.sets.prev.clear();
        } else {
            core.sets.copy(Set::A, Set::Prev);
        }
    }
}
