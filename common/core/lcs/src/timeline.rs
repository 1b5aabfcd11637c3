//! The time bookkeeping of a temporal system (TCS, X-TCS). All times come from the caller.

use serde::{Deserialize, Serialize};

use crate::api::{LcsError, Mode};

/// Where a temporal system is in its trial and its action.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    pub in_trial: bool,
    pub running: bool,
    pub trial_start: f64,
    pub action_start: f64,
    pub last_t: f64,
    /// t_i: duration of the action whose set is now \[A\]-1.
    pub prev_duration: f64,
    pub mode: Mode,
    pub prev_mode: Mode,
}

impl Timeline {
    /// A trial starting at `t`, no action running.
    pub fn starting(t: f64) -> Self {
        Timeline { in_trial: true, trial_start: t, action_start: t, last_t: t, ..Default::default() }
    }

    /// Whether the running action has reached the action time-out `limit` (0 = off) at `t`.
    pub fn action_timed_out(&self, t: f64, limit: f64) -> bool {
        limit > 0.0 && t - self.action_start >= limit
    }

    /// Moves the clock to `t`, which must be finite and not before the last time of the trial.
    pub fn advance(&mut self, t: f64) -> Result<(), LcsError> {
        if !t.is_finite() {
            return Err(LcsError::NotFinite(t));
        }
        if self.in_trial && t < self.last_t {
            return Err(LcsError::TimeReversed { t, last: self.last_t });
        }
        self.last_t = t;
        Ok(())
    }

    /// An action in `mode` starts at `t`.
    pub fn begin_action(&mut self, mode: Mode, t: f64) {
        self.mode = mode;
        self.running = true;
        self.action_start = t;
    }

    /// The running action ends at `t`: its duration becomes t_i.
    pub fn end_action(&mut self, t: f64) {
        self.prev_duration = t - self.action_start;
        self.prev_mode = self.mode;
        self.running = false;
    }

    /// exp(-eta t_i), the discount of what is passed back to \[A\]-1.
    pub fn pass_back_discount(&self, eta: f64) -> f64 {
        (-eta * self.prev_duration).exp()
    }

    /// exp(-sigma t'), the discount of a reward at `t` (t' = `t` - the trial's start).
    pub fn reward_discount(&self, sigma: f64, t: f64) -> f64 {
        let t_prime = t - self.trial_start;
        (-sigma * t_prime).exp()
    }
}
