//! Learner → launcher, recorders and dashboards: trial events and learner statistics.
use crate::{check_code, check_finite, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What a [`TrialEvent`] marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum TrialEventKind {
    /// Calibration finished.
    Calibrated = 0,
    /// The learner took control for a new trial.
    Started = 1,
    /// The trial ended (goal, wrong goal or timeout); the record fields are filled.
    Ended = 2,
    /// The robot is back on the home tile.
    Home = 3,
    /// The trial in flight was abandoned (learner lost); not counted.
    Abandoned = 4,
    /// The whole run is finished.
    RunFinished = 5,
}

impl TrialEventKind {
    /// Number of codes.
    pub const COUNT: u8 = 6;
    /// The kind for a wire code, if valid.
    pub fn from_code(c: u8) -> Option<Self> {
        use TrialEventKind::*;
        [Calibrated, Started, Ended, Home, Abandoned, RunFinished].get(c as usize).copied()
    }
}

/// One trial event with the trial's record so far.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::TrialEvent"))]
pub struct TrialEvent {
    /// Sequence number and timestamp.
    pub header: Header,
    /// Trial number, from 0.
    pub trial: u32,
    /// [`TrialEventKind`] code.
    pub kind: u8,
    /// 1 for an explore trial, 0 for exploit.
    pub explore: u8,
    /// [`crate::Tile`] code of the goal reached ([`crate::Tile::None`] on timeout).
    pub goal: u8,
    /// 1 when the trial reached the correct goal.
    pub success: u8,
    /// Number of actions (drop-decision cycles) in the trial.
    pub actions: u32,
    /// Internal energy level of the trial (0.5 in the one-objective task).
    pub energy: f32,
    /// Time from the learner's start to the monitor's report, seconds.
    pub time_to_goal_s: f32,
    /// Reward given at the end of the trial.
    pub reward: f32,
    /// Time the return-home wander took, seconds (filled on [`TrialEventKind::Home`]).
    pub return_home_s: f32,
}

impl TrialEvent {
    /// The event kind (`Abandoned` for an invalid code, which `decode` never lets through).
    pub fn kind(&self) -> TrialEventKind {
        TrialEventKind::from_code(self.kind).unwrap_or(TrialEventKind::Abandoned)
    }
    fn check(&self) -> Result<(), DecodeError> {
        const T: &str = "lcsbot::TrialEvent";
        check_code(T, "kind", self.kind, TrialEventKind::COUNT)?;
        check_code(T, "explore", self.explore, 2)?;
        check_code(T, "goal", self.goal, crate::Tile::COUNT)?;
        check_code(T, "success", self.success, 2)?;
        check_finite(T, "energy", self.energy)?;
        check_finite(T, "time_to_goal_s", self.time_to_goal_s)?;
        check_finite(T, "reward", self.reward)?;
        check_finite(T, "return_home_s", self.return_home_s)
    }
}
impl_message!(TrialEvent, "lcsbot::TrialEvent");

/// Population statistics the learner publishes after each trial.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::LearnerStats"))]
pub struct LearnerStats {
    /// Sequence number and timestamp.
    pub header: Header,
    /// Trial the statistics follow.
    pub trial: u32,
    /// Number of macroclassifiers.
    pub macro_size: u32,
    /// Summed numerosity.
    pub micro_size: u32,
    /// Covering events so far.
    pub covers: u32,
    /// GA invocations so far.
    pub ga_runs: u32,
    /// Padding; always zero.
    pub _pad: u32,
    /// Numerosity-weighted mean prediction error (0 for strength-based systems).
    pub mean_error: f32,
    /// Numerosity-weighted mean generality of the conditions, in [0, 1].
    pub mean_generality: f32,
}

impl LearnerStats {
    fn check(&self) -> Result<(), DecodeError> {
        check_finite("lcsbot::LearnerStats", "mean_error", self.mean_error)?;
        check_finite("lcsbot::LearnerStats", "mean_generality", self.mean_generality)
    }
}
impl_message!(LearnerStats, "lcsbot::LearnerStats");
