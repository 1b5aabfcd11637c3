//! The trial book: the record of the running trial, the last finished one, and how many
//! have finished. Every system keeps one.

use serde::{Deserialize, Serialize};

use crate::api::{EndReason, StepRecord, TrialRecord};

/// The trial records of one learner. Serialised flat into the learner's state, under the
/// names `trial`, `last_trial` and `trials`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialBook {
    /// The running trial.
    pub trial: TrialRecord,
    /// The last finished trial.
    pub last_trial: Option<TrialRecord>,
    /// Trials finished.
    pub trials: u64,
}

impl TrialBook {
    /// Starts a new trial record (the index is the number of trials finished).
    pub fn start(&mut self) {
        self.trial = TrialRecord { index: self.trials, ..Default::default() };
    }

    /// Adds a finished step or action to the running trial.
    pub fn add_step(&mut self, s: &StepRecord) {
        self.trial.add_step(s);
    }

    /// Closes the running trial, starts the next one, and returns the closed record.
    pub fn close(&mut self) -> TrialRecord {
        let t = self.trial;
        self.last_trial = Some(t);
        self.trials += 1;
        self.start();
        t
    }

    /// Closes a temporal trial that ended for `reason` after `duration`.
    pub fn close_timed(&mut self, reason: EndReason, duration: f64) -> TrialRecord {
        self.trial.end = Some(reason);
        self.trial.duration = duration;
        self.close()
    }
}
