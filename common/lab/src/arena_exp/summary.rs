//! The `summary.json` documents of the pen's experiments as typed structs: [`PenSummary`]
//! (one preset's run folder, also a process graph's), [`CompareSummary`] (`arena-compare`)
//! and [`SensitivitySummary`] (`arena-sensitivity`). They are written through
//! `serde_json::to_value`, so the keys come out sorted as they always have, and read back
//! with `serde_json::from_value`; key names are those of the files already written (the
//! committed `docs/reproduction-cache` reads back into them, a test checks).

use std::collections::BTreeMap;

use arena::{AgentStats, Calibration, Task};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::metrics::{FinalFigures, SeriesFigures};
use super::timecourse::{RunCourse, TimeCourse};

/// Mean action ends per trial by cause (see [`super::metrics::action_end_means`]): the keys
/// are the causes of [`arena::ActionEnds`], so they stay a map.
pub type ActionEnds = Map<String, Value>;

/// One preset's run folder summary (`summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PenSummary {
    /// Experiment (preset) name.
    pub experiment: String,
    /// `tcs`, `xtcs` or `qlearn`.
    pub system: String,
    /// One or two objectives.
    pub task: Task,
    /// Number of runs.
    pub runs: usize,
    /// The runs' seeds.
    pub seeds: Vec<u64>,
    /// The exact configuration used (the `params.json` document).
    pub params: Value,
    /// Each run's figures.
    pub per_run: Vec<PenRun>,
    /// Wall time of the runs, s.
    pub wall_s: f64,
    /// Simulated time over all runs, s.
    pub sim_time_s: f64,
    /// Simulated over wall time (null without wall time).
    pub sim_to_wall: Option<f64>,
    /// The final figures over runs.
    #[serde(rename = "final")]
    pub final_figures: PenFinal,
    /// Per series, the mean over runs of the final figures.
    pub series_final: SeriesMeans,
    /// The course of learning over runs.
    pub time_course: TimeCourse,
    /// The windows of the figures.
    pub windows: Windows,
    /// The light and the turns of the runs.
    pub pen: Pen,
    /// The files of the run folder (added when it is written).
    #[serde(default)]
    pub files: Vec<String>,
    /// A process graph's run: lockstep rounds that went on without every answer (see
    /// [`super::folder`]); the lab's runs leave it out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lockstep_skips: Option<u64>,
    /// A process graph's run: trials the learner abandoned and ran again; the lab's runs
    /// leave it out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abandoned_trials: Option<u64>,
    /// A process graph's run with `[run] group_recovery`: how often the launcher restarted
    /// the lockstep group from a checkpoint, and the finished trials that ran again (each
    /// recovery listed in the run folder's `recovery.json`); other runs leave it out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group_recovery: Option<GroupRecoveries>,
}

/// The recoveries of a run with group recovery, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroupRecoveries {
    /// Restarts of the whole group from a checkpoint (or afresh), `lcsbot run --resume`
    /// included.
    pub recoveries: u64,
    /// Finished trials run again, over every recovery.
    pub trials_replayed: u64,
}

/// One run of a preset.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PenRun {
    /// Seed.
    pub seed: u64,
    /// Trials run.
    pub trials: usize,
    /// Trials that reached the right goal.
    pub successes: usize,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Figures over the last trials of each series.
    #[serde(rename = "final")]
    pub final_figures: SeriesFigures,
    /// Figures over every trial of each series.
    pub whole_run: SeriesFigures,
    /// Failures over successes across the run (null without a success).
    pub failure_success_ratio_run: Option<f64>,
    /// The learner's statistics at the end.
    pub stats: AgentStats,
    /// The LDR calibration, when the run calibrated.
    pub calibration: Option<Calibration>,
    /// The course of learning.
    pub time_course: RunCourse,
    /// Action ends over the final window (null without records).
    pub action_ends: Option<ActionEnds>,
    /// Action ends over every trial.
    pub action_ends_whole_run: Option<ActionEnds>,
}

/// The final figures over runs, with the action ends.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PenFinal {
    /// The figures.
    #[serde(flatten)]
    pub figures: FinalFigures,
    /// Action ends over the final windows, mean over runs.
    pub action_ends: Option<ActionEnds>,
    /// Action ends over the whole runs, mean over runs.
    pub action_ends_whole_run: Option<ActionEnds>,
}

/// Per series (all, explore, exploit) the means over runs of the final figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SeriesMeans {
    /// Every trial.
    pub all: SeriesMean,
    /// Explore trials.
    pub explore: SeriesMean,
    /// Exploit trials.
    pub exploit: SeriesMean,
}

/// The means over runs of one series' final figures (null where no run defines one).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SeriesMean {
    /// Success %.
    pub success_pct: Option<f64>,
    /// Time to goal of the successful trials, s.
    pub time_to_goal_s: Option<f64>,
    /// Failures over successes.
    pub failure_success_ratio: Option<f64>,
    /// Actions per trial.
    pub actions_mean: Option<f64>,
    /// Actions of the trials that reached a goal.
    pub actions_to_goal_mean: Option<f64>,
}

/// The windows of the figures, trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Windows {
    /// Of the final figures.
    #[serde(rename = "final")]
    pub final_window: usize,
    /// Of the curves.
    pub curves: usize,
}

/// The light and the turns of the runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Pen {
    /// The lamp's intensity, cd.
    pub lamp_intensity_cd: f64,
    /// Ambient light, lx.
    pub ambient_lux: f64,
    /// The lamp's light at the home tile, lx.
    pub lamp_lux_at_home: f64,
    /// Lamp over ambient light at the home tile.
    pub lamp_ratio_at_home: f64,
    /// The turn model's name.
    pub turn: String,
    /// Sampling rate, Hz.
    pub sample_hz: f64,
}

/// `arena-compare`'s `summary.json`: tcs-two and xtcs-two side by side, and the tests.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompareSummary {
    /// `arena-compare`.
    pub experiment: String,
    /// `tcs,xtcs`.
    pub system: String,
    /// Runs of each preset.
    pub runs: usize,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Each preset's configuration, by preset name.
    pub params: BTreeMap<String, Value>,
    /// Per seed, each preset's final figures.
    pub per_run: Vec<ComparedRun>,
    /// Wall time of all runs, s.
    pub wall_s: f64,
    /// Each preset's final figures, by preset name.
    #[serde(rename = "final")]
    pub final_figures: BTreeMap<String, PenFinal>,
    /// Each preset's course of learning, by preset name.
    pub time_course: BTreeMap<String, TimeCourse>,
    /// The Welch tests.
    pub tests: Vec<PenTest>,
}

/// One seed of `arena-compare`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ComparedRun {
    /// Seed.
    pub seed: u64,
    /// TCS's final figures.
    #[serde(rename = "tcs-two")]
    pub tcs: SeriesFigures,
    /// X-TCS's final figures.
    #[serde(rename = "xtcs-two")]
    pub xtcs: SeriesFigures,
}

/// One Welch test of the pen's comparisons (see [`super::compare`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PenTest {
    /// What is tested.
    pub name: String,
    /// First sample's label.
    pub a_label: String,
    /// Second sample's label.
    pub b_label: String,
    /// First sample's mean (null if empty).
    pub a: Option<f64>,
    /// Second sample's mean (null if empty).
    pub b: Option<f64>,
    /// First sample's size.
    pub n_a: usize,
    /// Second sample's size.
    pub n_b: usize,
    /// The test at 95%.
    #[serde(flatten)]
    pub test: crate::summary::Welch,
}

/// `arena-sensitivity`'s `summary.json`: one row per setting and preset.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SensitivitySummary {
    /// `arena-sensitivity`.
    pub experiment: String,
    /// Runs per cell.
    pub runs: usize,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Wall time of all runs, s.
    pub wall_s: f64,
    /// The cells.
    pub rows: Vec<SensitivityRow>,
}

/// One setting on one preset.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// The setting's slug.
    pub setting: String,
    /// What the setting changes.
    pub what: String,
    /// The preset.
    pub preset: String,
    /// The light and the turns.
    pub pen: Pen,
    /// The final figures.
    #[serde(rename = "final")]
    pub final_figures: PenFinal,
    /// Runs.
    pub runs: usize,
}
