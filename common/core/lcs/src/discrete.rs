//! The one discrete driver of ZCS and XCS: input and order checks, the step record, the
//! pending decision and the trial book, written once over [`Discrete`]. A discrete system
//! supplies only how it forms \[M\] and \[A\] (reinforcing \[A\]-1 from them) and what a
//! reward does.

use crate::api::{LcsError, Mode, StepLearner, StepOutcome};
use crate::checks::check_input;
use crate::system::{Core, Input, System};

/// What a discrete system supplies to the driver.
pub trait Discrete: System {
    /// The mode of the decision awaiting its reward.
    fn pending_mut(&mut self) -> &mut Option<Mode>;
    /// Forms \[M\] for `x`, chooses the action, forms \[A\] and reinforces \[A\]-1. Returns
    /// the action, the numerosity of \[M\] and the chosen action's value.
    fn form_sets(&mut self, x: &Input<Self::Core>, mode: Mode) -> (usize, u64, f64);
    /// Takes the reward `r` of a decision in `mode`; at the end of a trial \[A\] is updated
    /// toward it when `update_last`, else \[A\] becomes \[A\]-1.
    fn reinforce(&mut self, mode: Mode, r: f64, end_of_trial: bool, update_last: bool);
    /// Whether a trial cut off at the step limit updates its last \[A\] (by default a cut-off
    /// is an end of trial like any other).
    fn cut_off_updates(&self) -> bool {
        true
    }
}

/// Takes the reward of the pending decision; closes the trial at its end.
fn settle<S: Discrete>(s: &mut S, r: f64, end_of_trial: bool, update_last: bool) -> Result<StepOutcome, LcsError> {
    if !r.is_finite() {
        return Err(LcsError::NotFinite(r));
    }
    let mode = s.pending_mut().take().ok_or(LcsError::NoDecision)?;
    s.core_mut().rec_mut().reward = r;
    s.reinforce(mode, r, end_of_trial, update_last);
    s.add_step();
    let trial = end_of_trial.then(|| s.book_mut().close());
    Ok(StepOutcome { step: *s.core().rec(), trial })
}

impl<S: Discrete> StepLearner for S {
    fn start_trial(&mut self) {
        self.core_mut().sets_mut().prev.clear();
        *self.pending_mut() = None;
        self.book_mut().start();
    }

    fn decide(&mut self, x: &Input<S::Core>, mode: Mode) -> Result<usize, LcsError> {
        check_input::<<S::Core as Core>::Cond>(x, self.core().input_len())?;
        if self.pending_mut().is_some() {
            return Err(LcsError::RewardPending);
        }
        self.core_mut().open_step(mode, 0.0);
        let (a, match_micro, value) = self.form_sets(x, mode);
        let core = self.core_mut();
        core.record_choice(a, match_micro, value);
        let rec = core.rec_mut();
        rec.final_set_size = rec.action_set_size;
        *self.pending_mut() = Some(mode);
        Ok(a)
    }

    fn reward(&mut self, r: f64, end_of_trial: bool) -> Result<StepOutcome, LcsError> {
        settle(self, r, end_of_trial, true)
    }

    fn cut_off(&mut self, r: f64) -> Result<StepOutcome, LcsError> {
        let update_last = self.cut_off_updates();
        settle(self, r, true, update_last)
    }
}
