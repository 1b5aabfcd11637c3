//! TCS: ZCS in continuous time (Hurst, Bull & Melhuish), with the drop-decision cycle and
//! temporal discounting: what TCS does in [`Temporal`]'s places, over the strength core.

use serde::{Deserialize, Serialize};

use crate::api::Mode;
use crate::book::TrialBook;
use crate::condition::{Condition, Interval};
use crate::config::{ConfigError, DropChoice, TcsConfig};
use crate::select::{argmax_iter, roulette};
use crate::sets::Set;
use crate::system::system;
use crate::temporal::{timeline_parts, Temporal};
use crate::timeline::Timeline;
use crate::zcs_core::{ZClassifier, ZcsCore, ZcsParams};

/// A TCS learner over conditions `C` (intervals by default).
///
/// - `start_action`: \[M\] (cover by phi), action by roulette on summed
///   strength (or deterministic), \[A\]; \[M\] \ \[A\] is taxed.
/// - `offer`: splits \[A\] into continue/drop (see [`crate::Decision`]); a split is
///   decided by the strongest member of \[A\] (or roulette, `drop_choice`).
/// - action end (all dropped, drop won, bumper): the final \[A\] pays
///   beta x S into the bucket, \[A\]-1 gets `exp(-eta t_i) x bucket` shared,
///   the GA runs with probability rho, \[A\]-1 = final \[A\].
/// - reward: as an action end, plus `beta exp(-sigma t') r` shared over \[A\];
///   the trial ends.
/// - timeout: no update; the trial ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct Tcs<C: Condition = Interval> {
    cfg: TcsConfig,
    core: ZcsCore<C>,
    tl: Timeline,
    #[serde(flatten)]
    book: TrialBook,
}

impl<C: Condition> Tcs<C> {
    /// A new TCS with `N` random classifiers of strength S0.
    pub fn new(cfg: TcsConfig, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let core = ZcsCore::seeded(ZcsParams::from_tcs(&cfg), n_actions, input_len, seed)?;
        Ok(Tcs { cfg, core, tl: Timeline::default(), book: TrialBook::default() })
    }
    /// Test and seeding hook: replaces the population (sets are cleared).
    #[doc(hidden)]
    pub fn set_population(&mut self, pop: Vec<ZClassifier<C>>) {
        self.core.replace_population(pop);
    }

    /// The final \[A\] pays beta x S into the bucket; \[A\]-1 gets exp(-eta t_i) x bucket.
    fn pass_back(&mut self) {
        let core = &mut self.core;
        let bucket = core.collect_bucket(Set::A);
        if self.tl.prev_mode.learns() {
            let disc = self.tl.pass_back_discount(self.cfg.eta);
            core.share(Set::Prev, disc * bucket);
        }
    }
}

system!(Tcs, ZcsCore, TcsConfig, "tcs");

impl<C: Condition> Temporal for Tcs<C> {
    timeline_parts!();

    fn form_sets(&mut self, x: &C::Input, mode: Mode) -> (usize, u64, f64) {
        let core = &mut self.core;
        core.match_set(x);
        let a = core.choose_action(mode);
        if mode.learns() {
            core.tax(a);
        }
        (a, core.sets.m.len() as u64, core.sums[a])
    }

    /// One member of \[A\] decides: the strongest (ties at random), or one drawn by roulette
    /// on strength.
    fn drop_wins(&mut self, _x: &C::Input) -> bool {
        let core = &mut self.core;
        let k = {
            let it = core.sets.a.iter().map(|&i| core.pop[i as usize].s);
            match core.p.drop_choice {
                DropChoice::Strongest => argmax_iter(&mut core.rng, it),
                DropChoice::Roulette => roulette(&mut core.rng, it),
            }
        };
        !core.sets.s1.contains(&core.sets.a[k])
    }

    fn reinforce_action_end(&mut self) -> bool {
        let learns = self.tl.mode.learns();
        if learns {
            self.pass_back();
        }
        if self.tl.mode.evolves() {
            self.core.maybe_ga();
        }
        learns
    }

    /// Bucket first (as ZCS's last step), then the reward share.
    fn reinforce_reward(&mut self, r: f64, t: f64) {
        if self.tl.mode.learns() {
            let amount = self.core.p.beta * self.tl.reward_discount(self.cfg.sigma, t) * r;
            self.pass_back();
            self.core.share(Set::A, amount);
        }
        if self.tl.mode.evolves() {
            self.core.maybe_ga();
        }
    }
}
