//! The one temporal driver of TCS and X-TCS: the timeline, the drop-decision cycle of
//! `offer` (continue/drop split, action time-out) and the time-out, bumper and reward arms of
//! `event`, written once over [`Temporal`]. A temporal system supplies only how it forms
//! \[M\] and \[A\] (and what it reinforces then), how a split is won, and how an action's end
//! and a reward are reinforced.

use crate::api::{Decision, EndReason, Event, LcsError, Mode, TemporalLearner};
use crate::checks::check_input;
use crate::sets::Set;
use crate::system::{Core, Input, System};
use crate::timeline::Timeline;

/// What a temporal system supplies to the driver.
pub trait Temporal: System {
    /// The timeline.
    fn timeline(&self) -> &Timeline;
    /// The timeline, to move.
    fn timeline_mut(&mut self) -> &mut Timeline;
    /// The action time-out, s (0 = off).
    fn action_timeout_s(&self) -> f64;
    /// Forms \[M\] for `x`, reinforces the carried \[A\]-1 if the system does so here, chooses
    /// the action and forms \[A\]. Returns the action, the numerosity of \[M\] and the
    /// chosen action's value.
    fn form_sets(&mut self, x: &Input<Self::Core>, mode: Mode) -> (usize, u64, f64);
    /// Both the continue set (S1) and the drop set (S2) of the sample `x` are non-empty:
    /// whether drop wins.
    fn drop_wins(&mut self, x: &Input<Self::Core>) -> bool;
    /// Reinforcement at the end of an action (all dropped, drop won, bumper), with the final
    /// set in \[A\]. Returns whether \[A\] is carried into \[A\]-1.
    fn reinforce_action_end(&mut self) -> bool;
    /// Reinforcement on the external reward `r` at time `t`.
    fn reinforce_reward(&mut self, r: f64, t: f64);
}

/// The accessors of [`Temporal`] over a driver's fields `tl` and `cfg.action_timeout_s`.
macro_rules! timeline_parts {
    () => {
        fn timeline(&self) -> &crate::timeline::Timeline {
            &self.tl
        }
        fn timeline_mut(&mut self) -> &mut crate::timeline::Timeline {
            &mut self.tl
        }
        fn action_timeout_s(&self) -> f64 {
            self.cfg.action_timeout_s
        }
    };
}
pub(crate) use timeline_parts;

/// Records the end of the running action at `t` for `reason` and carries \[A\] into \[A\]-1
/// (or clears \[A\]-1).
fn close_action<S: Temporal>(s: &mut S, t: f64, reason: EndReason, carried: bool) {
    let core = s.core_mut();
    let final_size = core.sets().a.len();
    let rec = core.rec_mut();
    rec.final_set_size = final_size;
    rec.end = Some(reason);
    rec.end_time = t;
    if carried {
        core.sets_mut().copy(Set::A, Set::Prev);
    } else {
        core.sets_mut().prev.clear();
    }
    s.timeline_mut().end_action(t);
    s.add_step();
}

/// Ends the running action with its final set in \[A\]: reinforcement, then the record.
fn end_action<S: Temporal>(s: &mut S, t: f64, reason: EndReason) -> EndReason {
    let carried = s.reinforce_action_end();
    close_action(s, t, reason, carried);
    reason
}

/// Ends the trial at `t` for `reason`.
fn end_trial<S: Temporal>(s: &mut S, t: f64, reason: EndReason) -> EndReason {
    s.core_mut().sets_mut().prev.clear();
    let tl = s.timeline_mut();
    tl.in_trial = false;
    tl.running = false;
    let duration = t - tl.trial_start;
    s.book_mut().close_timed(reason, duration);
    reason
}

impl<S: Temporal> TemporalLearner for S {
    fn start_trial(&mut self, t: f64) {
        let sets = self.core_mut().sets_mut();
        sets.prev.clear();
        sets.a.clear();
        *self.timeline_mut() = Timeline::starting(t);
        self.book_mut().start();
    }

    fn start_action(&mut self, x: &Input<S::Core>, t: f64, mode: Mode) -> Result<usize, LcsError> {
        check_input::<<S::Core as Core>::Cond>(x, self.core().input_len())?;
        if !self.timeline().in_trial {
            return Err(LcsError::NoTrial);
        }
        if self.timeline().running {
            return Err(LcsError::ActionRunning);
        }
        self.timeline_mut().advance(t)?;
        self.core_mut().open_step(mode, t);
        let (a, match_micro, value) = self.form_sets(x, mode);
        let core = self.core_mut();
        core.sets_mut().last_drop.clear();
        core.record_choice(a, match_micro, value);
        self.timeline_mut().begin_action(mode, t);
        Ok(a)
    }

    fn offer(&mut self, x: &Input<S::Core>, t: f64) -> Result<Decision, LcsError> {
        check_input::<<S::Core as Core>::Cond>(x, self.core().input_len())?;
        if !self.timeline().running {
            return Err(LcsError::NoAction);
        }
        self.timeline_mut().advance(t)?;
        if self.timeline().action_timed_out(t, self.action_timeout_s()) {
            // No update, no GA, no bucket; [A]-1 is cleared.
            close_action(self, t, EndReason::ActionTimeout, false);
            return Ok(Decision::End(EndReason::ActionTimeout));
        }
        let core = self.core_mut();
        core.rec_mut().offers += 1;
        core.split(x);
        let sets = core.sets();
        if sets.s2.is_empty() {
            return Ok(Decision::Continue);
        }
        if sets.s1.is_empty() {
            return Ok(Decision::End(end_action(self, t, EndReason::AllDropped)));
        }
        if self.drop_wins(x) {
            self.core_mut().sets_mut().copy(Set::S2, Set::A);
            Ok(Decision::End(end_action(self, t, EndReason::DropWon)))
        } else {
            let sets = self.core_mut().sets_mut();
            sets.copy(Set::S1, Set::A);
            sets.copy(Set::S2, Set::LastDrop);
            Ok(Decision::Continue)
        }
    }

    fn event(&mut self, ev: Event, t: f64) -> Result<EndReason, LcsError> {
        if !self.timeline().in_trial {
            return Err(LcsError::NoTrial);
        }
        self.timeline_mut().advance(t)?;
        let running = self.timeline().running;
        match ev {
            Event::Timeout => {
                if running {
                    let rec = self.core_mut().rec_mut();
                    rec.end = Some(EndReason::Timeout);
                    rec.end_time = t;
                    self.add_step();
                }
                Ok(end_trial(self, t, EndReason::Timeout))
            }
            Event::Bumper => {
                if !running {
                    return Err(LcsError::NoAction);
                }
                self.core_mut().sets_mut().copy(Set::LastDrop, Set::A);
                Ok(end_action(self, t, EndReason::Bumper))
            }
            Event::Reward { r } => {
                if !r.is_finite() {
                    return Err(LcsError::NotFinite(r));
                }
                if !running {
                    return Err(LcsError::NoAction);
                }
                self.core_mut().rec_mut().reward = r;
                self.reinforce_reward(r, t);
                let core = self.core_mut();
                let final_size = core.sets().a.len();
                let rec = core.rec_mut();
                rec.final_set_size = final_size;
                rec.end = Some(EndReason::Reward);
                rec.end_time = t;
                self.add_step();
                Ok(end_trial(self, t, EndReason::Reward))
            }
        }
    }

    fn action_running(&self) -> bool {
        self.timeline().running
    }
    fn last_drop_set(&self) -> &[u32] {
        &self.core().sets().last_drop
    }
    fn prev_duration(&self) -> f64 {
        self.timeline().prev_duration
    }
}
