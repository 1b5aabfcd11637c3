//! The course of learning in a grid run, as the study reads it off its plots (section 4.5:
//! "optimal performance" reached after so many exploit trials; 4.6: cover events stopping
//! by a trial): trials to the optimum and the last cover event, per run and over runs.
//!
//! Both count **reported trials** (XCS: exploit trials, the x axis of the study's XCS
//! plots; ZCS: trials of the deterministic phase), so they read against `curve.csv`.
//!
//! - *Trials to the optimum*: the end of the first window of `w` reported trials from which
//!   every later window's mean steps are within 5% of the optimal steps and its mean reward
//!   at least 95% of the optimal reward (the report's mark, `at_optimum`), to the end of the
//!   run; `None` when the last window misses the mark.
//! - *Last cover event*: reported trials completed before the last trial in which covering
//!   created a classifier (0 when no trial covered).

use serde::{Deserialize, Serialize};

use super::engine::RunOutput;
use crate::stats::{mean, sd};

/// The course of one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunCourse {
    /// Reported trials until the optimum is held to the end (`None`: never).
    pub trials_to_optimum: Option<usize>,
    /// Reported trials completed before the last cover event.
    pub last_cover_trial: usize,
}

/// Whether a window's mean steps and reward meet the report's optimum mark.
fn at_mark(steps: f64, reward: f64, opt_steps: f64, opt_reward: f64) -> bool {
    (steps - opt_steps).abs() <= 0.05 * opt_steps && reward >= 0.95 * opt_reward
}

/// The course of `run` against the optimum (`opt_steps`, `opt_reward`), windows of `w`.
pub fn of_run(run: &RunOutput, opt_steps: f64, opt_reward: f64, w: usize) -> RunCourse {
    let w = w.max(1);
    let rep: Vec<(f64, f64)> = run.reported().map(|t| (f64::from(t.steps), t.reward)).collect();
    let mut trials_to_optimum = None;
    if rep.len() >= w {
        let (mut s, mut r) = rep[..w].iter().fold((0.0, 0.0), |a, x| (a.0 + x.0, a.1 + x.1));
        // Window k ends at reported trial k + w - 1; the earliest end of an unbroken run of
        // windows at the mark that reaches the last window.
        let mut first_of_streak = None;
        for k in 0..=rep.len() - w {
            if k > 0 {
                s += rep[k + w - 1].0 - rep[k - 1].0;
                r += rep[k + w - 1].1 - rep[k - 1].1;
            }
            if at_mark(s / w as f64, r / w as f64, opt_steps, opt_reward) {
                first_of_streak.get_or_insert(k + w);
            } else {
                first_of_streak = None;
            }
        }
        trials_to_optimum = first_of_streak;
    }
    let mut reported = 0;
    let mut last_cover_trial = 0;
    for t in &run.trials {
        if t.covers > 0 {
            last_cover_trial = reported;
        }
        if t.reported() {
            reported += 1;
        }
    }
    RunCourse { trials_to_optimum, last_cover_trial }
}

/// The course over runs (`summary.json`'s `time_course`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeCourse {
    /// What the trial counts count.
    pub unit: String,
    /// The window of the optimum mark.
    pub window: usize,
    /// Runs that hold the optimum to the end.
    pub runs_reaching_optimum: usize,
    /// Mean trials to the optimum over those runs (`None` if none).
    pub trials_to_optimum_mean: Option<f64>,
    /// Its sd over those runs.
    pub trials_to_optimum_sd: Option<f64>,
    /// Mean over runs of the last cover event.
    pub last_cover_trial_mean: f64,
    /// Its sd over runs (null with one run).
    #[serde(deserialize_with = "crate::grid::summary::nan_if_null")]
    pub last_cover_trial_sd: f64,
}

/// The course over `courses` (one per run).
pub fn over_runs(courses: &[RunCourse], unit: &'static str, window: usize) -> TimeCourse {
    let reached: Vec<f64> = courses.iter().filter_map(|c| c.trials_to_optimum.map(|t| t as f64)).collect();
    let covers: Vec<f64> = courses.iter().map(|c| c.last_cover_trial as f64).collect();
    let finite = |x: f64| x.is_finite().then_some(x);
    TimeCourse {
        unit: unit.to_string(),
        window,
        runs_reaching_optimum: reached.len(),
        trials_to_optimum_mean: if reached.is_empty() { None } else { Some(mean(&reached)) },
        trials_to_optimum_sd: finite(sd(&reached)),
        last_cover_trial_mean: mean(&covers),
        last_cover_trial_sd: sd(&covers),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::engine::TrialRow;
    use gridworld::Pos;
    use lcs::Mode;

    fn row(trial: u32, mode: Mode, steps: u32, covers: u32) -> TrialRow {
        TrialRow {
            trial,
            mode,
            start: Pos { row: 0, col: 0 },
            goal: 1,
            steps,
            reward: 1000.0,
            energy: f64::NAN,
            need: f64::NAN,
            cut_off: false,
            covers,
            pop_macro: 0,
            pop_micro: 0,
        }
    }

    /// Explore/exploit pairs: exploit steps as given, covers in the explore trials as given.
    fn run(exploit_steps: &[u32], explore_covers: &[u32]) -> RunOutput {
        let mut trials = vec![];
        for (i, (&s, &c)) in exploit_steps.iter().zip(explore_covers).enumerate() {
            trials.push(row(2 * i as u32, Mode::Explore, 9, c));
            trials.push(row(2 * i as u32 + 1, Mode::Exploit, s, 0));
        }
        RunOutput {
            seed: 0,
            trials,
            steps: 0,
            specificity: vec![],
            specificity_macro: vec![],
            visit_match_specificity: None,
            visit_action_specificity: None,
            pop_specificity: 0.0,
            pop_macro: 0,
        }
    }

    #[test]
    fn the_optimum_counts_from_the_first_window_held_to_the_end() {
        // Optimum 2 steps, windows of 2: windows end at 2..=6 with means 6, 4, 2, 2 (at 5: 3), ...
        let r = run(&[8, 4, 4, 2, 2, 2, 2], &[1, 0, 1, 0, 0, 0, 0]);
        let c = of_run(&r, 2.0, 1000.0, 2);
        assert_eq!(c.trials_to_optimum, Some(5), "{c:?}");
        // The last cover event: in the explore trial before exploit trial 2 (2 completed).
        assert_eq!(c.last_cover_trial, 2);
        // A relapse in the last window: never.
        let r = run(&[2, 2, 2, 2, 8], &[0; 5]);
        assert_eq!(of_run(&r, 2.0, 1000.0, 2).trials_to_optimum, None);
        // At the optimum from the first window.
        let r = run(&[2, 2, 2], &[0; 3]);
        assert_eq!(of_run(&r, 2.0, 1000.0, 2), RunCourse { trials_to_optimum: Some(2), last_cover_trial: 0 });
    }

    #[test]
    fn over_runs_averages_the_runs_that_reached_the_optimum() {
        let cs = [
            RunCourse { trials_to_optimum: Some(100), last_cover_trial: 10 },
            RunCourse { trials_to_optimum: None, last_cover_trial: 30 },
            RunCourse { trials_to_optimum: Some(300), last_cover_trial: 20 },
        ];
        let t = over_runs(&cs, "exploit trials", 50);
        assert_eq!(
            (t.runs_reaching_optimum, t.trials_to_optimum_mean, t.last_cover_trial_mean),
            (2, Some(200.0), 20.0)
        );
    }
}
