//! The records of a pen run: one [`ArenaTrial`] per trial, built by [`TrialLog`] from the
//! learner's trial events (in one process or from a graph's `trial` topic), and the
//! [`Trajectory`] of a captured trial.
use msgs::{Tile, TrialEvent, TrialEventKind};
use serde::{Deserialize, Serialize};

/// The record of one trial, built from the learner's [`TrialEvent`]s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArenaTrial {
    /// Trial index, from 0.
    pub trial: u32,
    /// Explore (true) or exploit trial.
    pub explore: bool,
    /// Internal energy level.
    pub energy: f64,
    /// Goal tile reached (`None` on timeout).
    pub goal: Option<Tile>,
    /// Reached the correct goal.
    pub success: bool,
    /// Time from the learner's start to the monitor's goal report, s (`None` on timeout).
    pub time_to_goal_s: Option<f64>,
    /// Actions (drop-decision cycles).
    pub actions: u32,
    /// Return-home time, s.
    pub return_home_s: f64,
    /// Discounted reward given (0 on timeout).
    pub reward: f64,
    /// Simulated time of the learner's start, s.
    pub start_s: f64,
}

impl ArenaTrial {
    /// Column names of [`ArenaTrial::csv_row`].
    pub const CSV_HEADER: &'static str =
        "trial,explore,energy,goal,success,time_to_goal_s,actions,return_home_s,reward,start_s";

    /// How the trial ended, for a log line: `success at black in 12.3 s`, `failure: wrong
    /// goal white in 8.5 s`, or `failure: timed out after 30 s` (`timeout_s`, the
    /// protocol's timeout: a timed-out record has no time to goal).
    pub fn outcome(&self, timeout_s: f64) -> String {
        match (self.goal, self.time_to_goal_s) {
            (Some(g), Some(t)) if self.success => format!("success at {} in {t:.1} s", g.name()),
            (Some(g), Some(t)) => format!("failure: wrong goal {} in {t:.1} s", g.name()),
            (Some(g), None) => format!("failure: {}", g.name()),
            (None, _) => format!("failure: timed out after {timeout_s} s"),
        }
    }

    /// One CSV line (no newline): the goal as `black`/`white`/`none`, booleans as 0/1, an
    /// empty `time_to_goal_s` on timeout.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:.6},{},{},{},{},{:.3},{:.6},{:.3}",
            self.trial,
            u8::from(self.explore),
            self.energy,
            self.goal.unwrap_or(Tile::None).name(),
            u8::from(self.success),
            self.time_to_goal_s.map(|t| format!("{t:.3}")).unwrap_or_default(),
            self.actions,
            self.return_home_s,
            self.reward,
            self.start_s
        )
    }
}

/// Builds [`ArenaTrial`]s from a stream of [`TrialEvent`]s (the same in one process or
/// from the `trial` topic of a process graph).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TrialLog {
    records: Vec<ArenaTrial>,
    open: Option<ArenaTrial>,
    started_s: f64,
}

impl TrialLog {
    /// An empty log.
    pub fn new() -> Self {
        Self::default()
    }
    /// Takes one event; returns the record completed by it (on `Home`).
    pub fn push(&mut self, e: &TrialEvent) -> Option<&ArenaTrial> {
        match e.kind() {
            TrialEventKind::Started => self.started_s = e.header.stamp_s(),
            TrialEventKind::Ended => {
                let goal = Tile::from_code(e.goal).filter(|&t| t != Tile::None);
                self.open = Some(ArenaTrial {
                    trial: e.trial,
                    explore: e.explore != 0,
                    energy: f64::from(e.energy),
                    goal,
                    success: e.success != 0,
                    time_to_goal_s: goal.map(|_| f64::from(e.time_to_goal_s)),
                    actions: e.actions,
                    return_home_s: 0.0,
                    reward: f64::from(e.reward),
                    start_s: self.started_s,
                });
            }
            TrialEventKind::Home => {
                if let Some(mut r) = self.open.take() {
                    r.return_home_s = f64::from(e.return_home_s);
                    self.records.push(r);
                    return self.records.last();
                }
            }
            _ => {}
        }
        None
    }
    /// The completed records.
    pub fn records(&self) -> &[ArenaTrial] {
        &self.records
    }
    /// Takes the completed records out.
    pub fn into_records(self) -> Vec<ArenaTrial> {
        self.records
    }
}

/// Where the robot was, for drawings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PosePoint {
    /// Simulated time since the trial's start, s.
    pub t_s: f64,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
}

/// The path of one trial, from the learner's start to the goal report or timeout, one
/// point per sensor sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Trial index.
    pub trial: u32,
    /// Points in time order.
    pub points: Vec<PosePoint>,
}
