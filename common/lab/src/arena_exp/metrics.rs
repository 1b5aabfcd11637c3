//! Figures and curves of arena runs.
//!
//! Three **series** of a run's trials: *all* (every trial in order, whatever its kind),
//! *explore* and *exploit*. TCS has only on-line (explore) trials, so its exploit series is
//! empty and its explore series is its all series.
//!
//! Definitions (*choices* where arena.md is silent, used everywhere in the module):
//! - **success %**: the share of trials of the window that reached the correct goal.
//! - **time to goal**: the mean time to goal of the *successful* trials of the window (the
//!   figure set beside the optimal band; wrong-goal times are drawn per goal in the curves);
//!   none when the window has no success.
//! - **failure-to-success ratio**: failures (wrong goal or timeout) divided by successes in
//!   the window, with the divisor floored at 1, so a window with no success scores its
//!   number of failures (the worst value) instead of infinity, and the ratio stays a number
//!   that can be averaged and t-tested.
//! - **actions**: the mean number of actions (drop-decision cycles) per trial, over all
//!   trials of the window; **actions to goal**: the same over the window's trials that
//!   reached a goal tile, correct or wrong (arena.md: the study counts the actions taken to
//!   reach the goal; *choice*: a wrong goal is a goal reached, a timeout is not), none when
//!   no trial of the window reached one.
//! - **failure-to-success ratio of a run** ([`run_ratio`]): failures over successes across
//!   the whole run (every trial, explore and exploit), one figure per run, averaged over
//!   runs with its standard error ([`RunRatios`]). Unlike the windowed ratio the divisor is
//!   not floored: a run with no success has no ratio (infinite). Such runs are left out of
//!   the mean and the standard error and counted instead
//!   (`failure_success_ratio_runs_without_success`), and the mean is null when no run had a
//!   success; the standard error (sample sd / √n) is null with fewer than two defined runs.
//! - **final figures**: over the last [`FINAL_WINDOW`] trials of each series, per run; the
//!   figure of an experiment is the mean over the runs where it is defined.
//! - **action ends** ([`action_end_means`]): why the actions ended ([`arena::ActionEnds`]),
//!   each cause as a mean count per trial over the window (the last [`FINAL_WINDOW`] trials
//!   of the all series, or the whole run), with `left_interval_share`, the window's offered
//!   samples that left an interval of a member of \[A\] over all its offered samples; over
//!   runs, the mean of the runs' figures.
//! - **curves**: trailing windows over each series ([`success_window`] trials: 20 for
//!   X-TCS and Q-learning, 50 for TCS, arena.md), averaged over runs point by point; x is
//!   the trial number (from 1) within the whole run, so the series line up.
use crate::curves::Band;
use arena::{ActionEnds, ArenaSystem, ArenaTrial, RunResult};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// Trials per window of the final figures.
pub const FINAL_WINDOW: usize = 20;

/// Window of the success and ratio curves for a system: 50 trials for TCS, 20 otherwise.
pub fn success_window(system: ArenaSystem) -> usize {
    match system {
        ArenaSystem::Tcs => 50,
        ArenaSystem::Xtcs | ArenaSystem::Qlearn => 20,
    }
}

/// A series of a run's trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Every trial.
    All,
    /// Explore (on-line) trials.
    Explore,
    /// Exploit trials.
    Exploit,
}

impl Kind {
    /// The three series, in report order.
    pub const EACH: [Kind; 3] = [Kind::All, Kind::Explore, Kind::Exploit];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::All => "all",
            Kind::Explore => "explore",
            Kind::Exploit => "exploit",
        }
    }

    /// Whether `r` belongs to the series.
    pub fn includes(self, r: &ArenaTrial) -> bool {
        match self {
            Kind::All => true,
            Kind::Explore => r.explore,
            Kind::Exploit => !r.explore,
        }
    }

    /// The trials of the series, in order.
    pub fn select(self, trials: &[ArenaTrial]) -> Vec<&ArenaTrial> {
        trials.iter().filter(|r| self.includes(r)).collect()
    }
}

/// The figures of a window of trials (`None` where undefined: an empty window, or no
/// success for the time to goal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Trials in the window.
    pub trials: usize,
    /// Success %.
    pub success_pct: Option<f64>,
    /// Mean time to goal of the successful trials, s.
    pub time_to_goal_s: Option<f64>,
    /// Failures / max(successes, 1).
    pub failure_success_ratio: Option<f64>,
    /// Mean actions per trial.
    pub actions_mean: Option<f64>,
    /// Mean actions of the trials that reached a goal tile (correct or wrong).
    pub actions_to_goal_mean: Option<f64>,
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Failures divided by successes, the divisor floored at 1 (see the module docs).
pub fn failure_success_ratio(successes: usize, failures: usize) -> f64 {
    failures as f64 / successes.max(1) as f64
}

/// The figures of `window`.
pub fn figures(window: &[&ArenaTrial]) -> Figures {
    let n = window.len();
    let s = window.iter().filter(|r| r.success).count();
    Figures {
        trials: n,
        success_pct: (n > 0).then(|| 100.0 * s as f64 / n as f64),
        time_to_goal_s: mean(window.iter().filter(|r| r.success).filter_map(|r| r.time_to_goal_s)),
        failure_success_ratio: (n > 0).then(|| failure_success_ratio(s, n - s)),
        actions_mean: mean(window.iter().map(|r| f64::from(r.actions))),
        actions_to_goal_mean: mean(window.iter().filter(|r| r.goal.is_some()).map(|r| f64::from(r.actions))),
    }
}

/// The failure-to-success ratio of a whole run: failures (wrong goal or timeout) over
/// successes across every trial; `None` when the run has no success (see the module docs).
pub fn run_ratio(trials: &[ArenaTrial]) -> Option<f64> {
    let s = trials.iter().filter(|r| r.success).count();
    (s > 0).then(|| (trials.len() - s) as f64 / s as f64)
}

/// The per-run failure-to-success ratios of an experiment, summarised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunRatios {
    /// Mean over the runs with at least one success.
    pub mean: Option<f64>,
    /// Standard error of that mean (sample sd / √n; none with fewer than two runs).
    pub se: Option<f64>,
    /// Runs with at least one success (the n of the mean).
    pub runs: usize,
    /// Runs without any success (no ratio; left out of the mean).
    pub runs_without_success: usize,
}

/// Summarises per-run ratios ([`run_ratio`] of each run).
pub fn run_ratios(per_run: &[Option<f64>]) -> RunRatios {
    let v: Vec<f64> = per_run.iter().flatten().copied().collect();
    let n = v.len();
    RunRatios {
        mean: (n > 0).then(|| crate::stats::mean(&v)),
        se: (n > 1).then(|| crate::stats::sd(&v) / (n as f64).sqrt()),
        runs: n,
        runs_without_success: per_run.len() - n,
    }
}

/// The figures of the last `w` trials of series `kind`.
pub fn tail_figures(trials: &[ArenaTrial], kind: Kind, w: usize) -> Figures {
    let s = kind.select(trials);
    figures(&s[s.len().saturating_sub(w)..])
}

/// Per-series figures of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeriesFigures {
    /// Every trial.
    pub all: Figures,
    /// Explore trials.
    pub explore: Figures,
    /// Exploit trials.
    pub exploit: Figures,
}

impl SeriesFigures {
    /// The figures of `kind`.
    pub fn get(&self, kind: Kind) -> &Figures {
        match kind {
            Kind::All => &self.all,
            Kind::Explore => &self.explore,
            Kind::Exploit => &self.exploit,
        }
    }
}

/// The per-series figures of a run over the last `w` trials of each series (`usize::MAX`
/// for the whole run).
pub fn series_figures(trials: &[ArenaTrial], w: usize) -> SeriesFigures {
    SeriesFigures {
        all: tail_figures(trials, Kind::All, w),
        explore: tail_figures(trials, Kind::Explore, w),
        exploit: tail_figures(trials, Kind::Exploit, w),
    }
}

/// The mean of the defined values; `None` when none is defined.
pub fn mean_defined(xs: impl IntoIterator<Item = Option<f64>>) -> Option<f64> {
    mean(xs.into_iter().flatten())
}

/// The `final` figures of an experiment: per-run figures over the last [`FINAL_WINDOW`]
/// trials of each series, averaged over runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FinalFigures {
    /// Success % over the last 20 trials, whatever their kind.
    pub success_pct_all: Option<f64>,
    /// Success % over the last 20 exploit trials.
    pub success_pct_exploit: Option<f64>,
    /// Success % over the last 20 explore trials.
    pub success_pct_explore: Option<f64>,
    /// Mean time to goal of the successful trials among the last 20 exploit trials, s.
    pub time_to_goal_exploit_s: Option<f64>,
    /// Mean time to goal of the successful trials among the last 20 explore trials, s.
    pub time_to_goal_explore_s: Option<f64>,
    /// Failure-to-success ratio over the last 20 trials, whatever their kind.
    pub failure_success_ratio: Option<f64>,
    /// Mean actions per trial over the last 20 trials, whatever their kind.
    pub actions_mean: Option<f64>,
    /// Mean actions of the trials that reached a goal among the last 20 trials, whatever
    /// their kind.
    pub actions_to_goal_mean: Option<f64>,
    /// Failure-to-success ratio of the whole run, mean over the runs with a success.
    pub failure_success_ratio_run_mean: Option<f64>,
    /// Standard error of `failure_success_ratio_run_mean`.
    pub failure_success_ratio_run_se: Option<f64>,
    /// Runs without any success (no ratio of the run; not in its mean).
    pub failure_success_ratio_runs_without_success: usize,
    /// The computed optimal band of time to goal, s.
    pub optimal_band_s: [f64; 2],
}

/// Averages per-run final figures; `run_ratios` are the runs' whole-run ratios
/// ([`run_ratio`]).
pub fn final_figures(per_run: &[SeriesFigures], run_ratios: &[Option<f64>], optimal_band_s: [f64; 2]) -> FinalFigures {
    let m = |f: &dyn Fn(&SeriesFigures) -> Option<f64>| mean_defined(per_run.iter().map(f));
    let rr = self::run_ratios(run_ratios);
    FinalFigures {
        success_pct_all: m(&|s| s.all.success_pct),
        success_pct_exploit: m(&|s| s.exploit.success_pct),
        success_pct_explore: m(&|s| s.explore.success_pct),
        time_to_goal_exploit_s: m(&|s| s.exploit.time_to_goal_s),
        time_to_goal_explore_s: m(&|s| s.explore.time_to_goal_s),
        failure_success_ratio: m(&|s| s.all.failure_success_ratio),
        actions_mean: m(&|s| s.all.actions_mean),
        actions_to_goal_mean: m(&|s| s.all.actions_to_goal_mean),
        failure_success_ratio_run_mean: rr.mean,
        failure_success_ratio_run_se: rr.se,
        failure_success_ratio_runs_without_success: rr.runs_without_success,
        optimal_band_s,
    }
}

/// The action ends of the last `w` trials of run `r` (`usize::MAX`: every trial) as mean
/// counts per trial by cause, plus `trials` (how many trials had a record) and
/// `left_interval_share` (null with no offered sample); `None` when no trial of the window
/// has a record (a run written before they were counted).
pub fn action_end_means(r: &RunResult, w: usize) -> Option<Map<String, Value>> {
    let tail = &r.trials[r.trials.len().saturating_sub(w)..];
    let window: Vec<&ActionEnds> =
        tail.iter().filter_map(|t| r.action_ends.iter().find(|e| e.trial == t.trial)).collect();
    if window.is_empty() {
        return None;
    }
    let mut sum = ActionEnds::default();
    window.iter().for_each(|e| sum.add(e));
    let n = window.len() as f64;
    let mut m = Map::new();
    m.insert("trials".into(), window.len().into());
    for (k, v) in sum.named() {
        m.insert(k.into(), (f64::from(v) / n).into());
    }
    let share =
        (sum.samples_offered > 0).then(|| f64::from(sum.samples_left_interval) / f64::from(sum.samples_offered));
    m.insert("left_interval_share".into(), share.into());
    Some(m)
}

/// The runs' [`action_end_means`] averaged key by key over the runs where each is defined
/// (`trials` is summed); `None` when no run has any.
pub fn mean_action_ends(per_run: &[Option<Map<String, Value>>]) -> Option<Map<String, Value>> {
    let runs: Vec<&Map<String, Value>> = per_run.iter().flatten().collect();
    let first = runs.first()?;
    let mut out = Map::new();
    for k in first.keys() {
        let vals = runs.iter().map(|m| m.get(k).and_then(Value::as_f64));
        let v = if k == "trials" { Value::from(vals.flatten().sum::<f64>() as u64) } else { mean_defined(vals).into() };
        out.insert(k.clone(), v);
    }
    Some(out)
}

/// A curve averaged over runs: the trial numbers and the band (mean, sd) at each.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Trial number (from 1) within the run.
    pub x: Vec<f64>,
    /// Mean and sd over runs.
    pub band: Band,
}

impl Curve {
    /// Whether the curve has no point.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty() || self.band.mean.is_empty()
    }
}

/// Trailing-window values of `f` over a series: element `i` is `f` of the series' trials
/// `i+1-w ..= i` (fewer at the start).
fn trailing(series: &[&ArenaTrial], w: usize, f: &dyn Fn(&[&ArenaTrial]) -> f64) -> Vec<f64> {
    let w = w.max(1);
    (0..series.len()).map(|i| f(&series[(i + 1).saturating_sub(w)..=i])).collect()
}

/// The curve of `f` over trailing windows of `w` trials of series `kind`, averaged over
/// runs. `f` may return NaN for "undefined here": such points are left out of the mean, and
/// points undefined in every run are dropped.
pub fn curve(results: &[RunResult], kind: Kind, w: usize, f: &dyn Fn(&[&ArenaTrial]) -> f64) -> Curve {
    let series: Vec<Vec<&ArenaTrial>> = results.iter().map(|r| kind.select(&r.trials)).collect();
    let len = series.iter().map(Vec::len).min().unwrap_or(0);
    let per_run: Vec<Vec<f64>> = series.iter().map(|s| trailing(&s[..len], w, f)).collect();
    let xs: Vec<f64> =
        series.first().map(|s| s[..len].iter().map(|r| f64::from(r.trial) + 1.0).collect()).unwrap_or_default();
    let mut out = Curve { x: Vec::new(), band: Band { mean: Vec::new(), sd: Vec::new() } };
    for (i, &x) in xs.iter().enumerate() {
        let vals: Vec<f64> = per_run.iter().map(|c| c[i]).filter(|v| v.is_finite()).collect();
        if vals.is_empty() {
            continue;
        }
        out.x.push(x);
        out.band.mean.push(crate::stats::mean(&vals));
        out.band.sd.push(crate::stats::sd(&vals));
    }
    out
}

/// Success % of a window.
pub fn success_pct(w: &[&ArenaTrial]) -> f64 {
    figures(w).success_pct.unwrap_or(f64::NAN)
}

/// Failure-to-success ratio of a window.
pub fn ratio(w: &[&ArenaTrial]) -> f64 {
    figures(w).failure_success_ratio.unwrap_or(f64::NAN)
}

/// Mean actions of a window.
pub fn actions(w: &[&ArenaTrial]) -> f64 {
    figures(w).actions_mean.unwrap_or(f64::NAN)
}

/// Mean actions of a window's trials that reached a goal (NaN if none did).
pub fn actions_to_goal(w: &[&ArenaTrial]) -> f64 {
    figures(w).actions_to_goal_mean.unwrap_or(f64::NAN)
}

/// Mean time to goal of the window's trials that reached the goal tile named `goal`
/// (`"black"` or `"white"`; NaN if none did).
pub fn time_to(goal: &'static str) -> impl Fn(&[&ArenaTrial]) -> f64 {
    move |w: &[&ArenaTrial]| {
        mean(w.iter().filter(|r| r.goal.map(|g| g.name()) == Some(goal)).filter_map(|r| r.time_to_goal_s))
            .unwrap_or(f64::NAN)
    }
}
