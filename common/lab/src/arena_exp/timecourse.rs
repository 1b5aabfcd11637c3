//! The course of learning in the pen, as the study reports it for X-TCS (section 5.4.2 and
//! chapter 6, thesis.txt line 2335: "reliably achieving 100% accurate performance after
//! around 20 trials; around 40 minutes. Of this, an average of 22.6 minutes was actually
//! spent in learning"; line 2309: optimal behaviour on one objective "after an average of
//! about two and a half hours").
//!
//! - *Trials to the optimum*: the end of the first window of [`FINAL_WINDOW`] trials (all
//!   trials, explore and exploit) from which every later window's success is at least 95%
//!   (the pen's counterpart of the grid's reward mark) to the end of the run; `None` when the
//!   last window misses it.
//! - *Learning time*: the summed duration of the trials — from the learner's start to the
//!   goal report, or the protocol's time-out — without the wander home between them (the
//!   study's "actually spent in learning"); over the whole run and up to the optimum.
//! - *Time to the optimum*: simulated time from the run's start to the end of the trial at
//!   which the optimum is reached, wander home included (the study's "two and a half hours").

use serde::{Deserialize, Serialize};

use super::metrics::FINAL_WINDOW;
use crate::stats::mean;
use arena::ArenaTrial;

/// The pen's mark for a window of trials: at least this share reached the correct goal.
pub const SUCCESS_MARK: f64 = 0.95;

/// The course of one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunCourse {
    /// Trials until the success mark is held to the end (`None`: never).
    pub trials_to_optimum: Option<usize>,
    /// Summed trial durations of the whole run, s.
    pub learning_time_s: f64,
    /// Summed trial durations up to the optimum, s (`None`: never).
    pub learning_time_to_optimum_s: Option<f64>,
    /// Simulated time from the start to the end of the trial that reaches the optimum, s.
    pub time_to_optimum_s: Option<f64>,
}

fn duration(t: &ArenaTrial, timeout_s: f64) -> f64 {
    t.time_to_goal_s.unwrap_or(timeout_s)
}

/// The course of a run's `trials` (`timeout_s`: the protocol's trial time-out).
pub fn of_run(trials: &[ArenaTrial], timeout_s: f64) -> RunCourse {
    let w = FINAL_WINDOW;
    let mut trials_to_optimum = None;
    if trials.len() >= w {
        let mut hits = trials[..w].iter().filter(|t| t.success).count();
        for k in 0..=trials.len() - w {
            if k > 0 {
                hits = hits + usize::from(trials[k + w - 1].success) - usize::from(trials[k - 1].success);
            }
            if hits as f64 >= SUCCESS_MARK * w as f64 {
                trials_to_optimum.get_or_insert(k + w);
            } else {
                trials_to_optimum = None;
            }
        }
    }
    let learning = |ts: &[ArenaTrial]| ts.iter().map(|t| duration(t, timeout_s)).sum::<f64>();
    let first = trials.first().map(|t| t.start_s).unwrap_or(0.0);
    RunCourse {
        trials_to_optimum,
        learning_time_s: learning(trials),
        learning_time_to_optimum_s: trials_to_optimum.map(|k| learning(&trials[..k])),
        time_to_optimum_s: trials_to_optimum.map(|k| {
            let t = &trials[k - 1];
            t.start_s + duration(t, timeout_s) - first
        }),
    }
}

/// The course over runs (`summary.json`'s `time_course`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeCourse {
    /// The window of the success mark (trials).
    pub window: usize,
    /// The share of a window that must succeed.
    pub success_mark: f64,
    /// Runs that hold the mark to the end.
    pub runs_reaching_optimum: usize,
    /// Mean trials to the optimum over those runs.
    pub trials_to_optimum_mean: Option<f64>,
    /// Mean learning time of a whole run, s.
    pub learning_time_s_mean: f64,
    /// Mean learning time up to the optimum over the runs that reach it, s.
    pub learning_time_to_optimum_s_mean: Option<f64>,
    /// Mean simulated time to the optimum over the runs that reach it, s.
    pub time_to_optimum_s_mean: Option<f64>,
}

/// The course over `courses` (one per run).
pub fn over_runs(courses: &[RunCourse]) -> TimeCourse {
    let of = |f: &dyn Fn(&RunCourse) -> Option<f64>| {
        let xs: Vec<f64> = courses.iter().filter_map(f).collect();
        if xs.is_empty() {
            None
        } else {
            Some(mean(&xs))
        }
    };
    TimeCourse {
        window: FINAL_WINDOW,
        success_mark: SUCCESS_MARK,
        runs_reaching_optimum: courses.iter().filter(|c| c.trials_to_optimum.is_some()).count(),
        trials_to_optimum_mean: of(&|c| c.trials_to_optimum.map(|t| t as f64)),
        learning_time_s_mean: of(&|c| Some(c.learning_time_s)).unwrap_or(0.0),
        learning_time_to_optimum_s_mean: of(&|c| c.learning_time_to_optimum_s),
        time_to_optimum_s_mean: of(&|c| c.time_to_optimum_s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(i: u32, success: bool) -> ArenaTrial {
        ArenaTrial {
            trial: i,
            explore: i.is_multiple_of(2),
            energy: 0.0,
            goal: None,
            success,
            time_to_goal_s: success.then_some(10.0),
            actions: 5,
            return_home_s: 20.0,
            reward: 0.0,
            start_s: 40.0 * f64::from(i),
        }
    }

    #[test]
    fn the_optimum_is_the_first_window_of_successes_held_to_the_end() {
        // 30 failures, then successes: the first all-success... 95% window ends at trial 49
        // (19 of 20: one failure, trial 29, still inside it).
        let ts: Vec<ArenaTrial> = (0..60).map(|i| trial(i, i >= 30)).collect();
        let c = of_run(&ts, 30.0);
        assert_eq!(c.trials_to_optimum, Some(49), "{c:?}");
        assert_eq!(c.learning_time_s, 30.0 * 30.0 + 30.0 * 10.0);
        assert_eq!(c.learning_time_to_optimum_s, Some(30.0 * 30.0 + 19.0 * 10.0));
        assert_eq!(c.time_to_optimum_s, Some(40.0 * 48.0 + 10.0));
        // A failure in the last window's mark (two in 20): never.
        let mut ts = ts;
        ts[58].success = false;
        ts[59].success = false;
        assert_eq!(of_run(&ts, 30.0).trials_to_optimum, None);
        let t = over_runs(&[of_run(&ts, 30.0), c]);
        assert_eq!((t.runs_reaching_optimum, t.trials_to_optimum_mean), (1, Some(49.0)));
    }
}
