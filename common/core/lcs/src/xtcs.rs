//! X-TCS: XCS with TCS's drop-decision cycle and temporal discounting: what X-TCS does in
//! [`Temporal`]'s places, over the accuracy core.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::api::Mode;
use crate::book::TrialBook;
use crate::condition::{Condition, Interval};
use crate::config::{ConfigError, DropDecision, XtcsConfig};
use crate::sets::Set;
use crate::system::system;
use crate::temporal::{timeline_parts, Temporal};
use crate::timeline::Timeline;
use crate::xcs_core::{XClassifier, XcsCore, XcsParams};

/// An X-TCS learner over conditions `C` (intervals by default).
///
/// - `start_action`: \[M\] (covering to theta_mna actions), prediction array;
///   the carried \[A\]-1 is updated toward `exp(-eta t_i) max(PA)` and the GA
///   runs in it; the action is chosen by roulette on the prediction array
///   (explore) or deterministically; \[A\] formed.
/// - `offer`: continue/drop split; when both are non-empty the one with the
///   higher fitness-weighted prediction wins (continue on a tie), or, with
///   `drop_decision = array`, drop wins when the prediction array of the current
///   sample's match set values another action above the running one.
/// - action end (all dropped, drop won, bumper): the final \[A\] becomes \[A\]-1
///   with `t_i` = its duration; its update waits for the next \[M\].
/// - reward: \[A\] is updated toward `exp(-sigma t') r` and the GA runs in it;
///   the trial ends. Timeout: no update; the trial ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "C: Condition")]
pub struct Xtcs<C: Condition = Interval> {
    cfg: XtcsConfig,
    core: XcsCore<C>,
    tl: Timeline,
    cur_input: C::Owned,
    prev_input: C::Owned,
    #[serde(flatten)]
    book: TrialBook,
}

impl<C: Condition> Xtcs<C> {
    /// A new X-TCS with an empty population.
    pub fn new(cfg: XtcsConfig, n_actions: usize, input_len: usize, seed: u64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let core = XcsCore::seeded(XcsParams::from_xtcs(&cfg, n_actions), n_actions, input_len, seed)?;
        Ok(Xtcs {
            cfg,
            core,
            tl: Timeline::default(),
            cur_input: C::Owned::default(),
            prev_input: C::Owned::default(),
            book: TrialBook::default(),
        })
    }
    /// The prediction array of the last `start_action`.
    pub fn prediction_array(&self) -> &[f64] {
        &self.core.pa
    }
    /// Test and seeding hook: adds a classifier as given (sets cleared).
    #[doc(hidden)]
    pub fn insert_classifier(&mut self, cl: XClassifier<C>) {
        self.core.insert_as_given(cl);
    }

    /// Whether a decision in `mode` updates sets: explore always, exploit when
    /// `exploit_learns`.
    fn learns(&self, mode: Mode) -> bool {
        mode.learns() || (mode == Mode::Exploit && self.cfg.exploit_learns)
    }
}

system!(Xtcs, XcsCore, XtcsConfig, "xtcs");

impl<C: Condition> Temporal for Xtcs<C> {
    timeline_parts!();

    fn form_sets(&mut self, x: &C::Input, mode: Mode) -> (usize, u64, f64) {
        let reinforce = self.learns(mode) && self.learns(self.tl.prev_mode);
        let core = &mut self.core;
        core.match_set(x);
        core.prediction_array();
        if !core.sets.prev.is_empty() && reinforce {
            let target = self.tl.pass_back_discount(self.cfg.eta) * core.max_pa();
            core.update(Set::Prev, target);
            if self.tl.prev_mode.evolves() {
                core.ga(Set::Prev, self.prev_input.borrow(), target);
            }
        }
        let a = core.choose_action(mode);
        C::store(x, &mut self.cur_input);
        (a, core.set_micro(Set::M), core.pa[a])
    }

    /// `sets`: the fitness-weighted predictions of continue and drop; `array`: the running
    /// action against the best of the current sample's prediction array. A tie goes to
    /// continue.
    fn drop_wins(&mut self, x: &C::Input) -> bool {
        match self.cfg.drop_decision {
            DropDecision::Sets => self.core.set_prediction(Set::S2) > self.core.set_prediction(Set::S1),
            DropDecision::Array => {
                // Every member of [A] advocates the running action; continue is non-empty,
                // so that action is present in the current match set.
                let running = self.core.sets.a.first().map(|&i| self.core.pop[i as usize].action as usize);
                let pa = self.core.prediction_array_of(x);
                match running.and_then(|a| pa.get(a).copied().flatten()) {
                    Some(v) => pa.iter().flatten().any(|&w| w > v),
                    None => false,
                }
            }
        }
    }

    /// Nothing is updated at an action's end: the final \[A\] becomes \[A\]-1 and its update
    /// waits for the next \[M\].
    fn reinforce_action_end(&mut self) -> bool {
        let carried = self.learns(self.tl.mode);
        if carried {
            std::mem::swap(&mut self.prev_input, &mut self.cur_input);
        }
        carried
    }

    fn reinforce_reward(&mut self, r: f64, t: f64) {
        if self.learns(self.tl.mode) {
            let target = self.tl.reward_discount(self.cfg.sigma, t) * r;
            self.core.update(Set::A, target);
            if self.tl.mode.evolves() {
                self.core.ga(Set::A, self.cur_input.borrow(), target);
            }
        }
    }
}
