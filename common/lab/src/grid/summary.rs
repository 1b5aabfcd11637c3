//! The `summary.json` of a grid run folder as typed structs: [`Summary`] is what is written
//! (through `serde_json::to_value`, so the keys come out sorted as they always have), and
//! [`Figures`] is what the report reads back from a summary or a sweep cell. Key names are
//! those of the files already written.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// One grid run folder's summary (before the runner adds `overrides`, `files` and, in a
/// sweep, `point`).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Experiment name.
    pub experiment: String,
    /// `zcs` or `xcs`.
    pub system: String,
    /// The problem's name.
    pub problem: String,
    /// Number of runs.
    pub runs: usize,
    /// The runs' seeds.
    pub seeds: Vec<u64>,
    /// Every parameter used (the `params.json` document).
    pub params: Value,
    /// The computed optimum.
    pub optimum: OptimumFigures,
    /// The final figures over runs.
    #[serde(rename = "final")]
    pub final_figures: FinalFigures,
    /// The final figures of each run.
    pub per_run: Vec<RunFigures>,
    /// Specificity at the end of the runs.
    pub specificity: Specificity,
    /// The course of learning over runs.
    pub time_course: super::timecourse::TimeCourse,
    /// Environment steps over all runs.
    pub env_steps: u64,
    /// Wall time of the runs, s.
    pub wall_s: f64,
    /// Environment steps per wall second.
    pub env_steps_per_s: f64,
}

/// The optimum of the problem.
#[derive(Clone, Debug, Serialize)]
pub struct OptimumFigures {
    /// Mean optimal steps.
    pub steps: f64,
    /// Mean optimal reward.
    pub reward: f64,
    /// Fewest steps per goal.
    pub per_goal: Vec<GoalSteps>,
    /// The reward-maximising policy.
    pub reward_max: RewardMax,
    /// Fraction of the trial mix that cannot reach a goal within the limit.
    pub cut_off_fraction: f64,
}

/// Fewest steps to one goal.
#[derive(Clone, Debug, Serialize)]
pub struct GoalSteps {
    /// The goal's name.
    pub goal: String,
    /// Mean fewest steps.
    pub steps: f64,
}

/// The reward-maximising policy's figures.
#[derive(Clone, Debug, Serialize)]
pub struct RewardMax {
    /// Mean reward.
    pub reward: f64,
    /// Mean steps.
    pub steps: f64,
}

/// The final figures over runs (means of the runs' last-window means).
#[derive(Clone, Debug, Serialize)]
pub struct FinalFigures {
    /// Trials in the final window.
    pub window: usize,
    /// Mean over runs of the final steps.
    pub steps_mean: f64,
    /// Sample sd over runs.
    pub steps_sd: f64,
    /// Mean over runs of the final reward.
    pub reward_mean: f64,
    /// Sample sd over runs.
    pub reward_sd: f64,
    /// The spec's combined score of the two means against the optimum.
    pub performance: f64,
    /// Sd of the per-run scores.
    pub performance_sd: f64,
    /// Fraction of the final window's trials cut off at the step limit.
    pub cut_off_rate: f64,
    /// Problems with energy (null otherwise): mean over runs of the fraction of the final
    /// window's trials that entered the goal paying the high reward for the energy (and
    /// need) the payoff was assessed with ([`gridworld::Problem::target_payoff`]: for
    /// woods1e-type3 the goal correct for that energy, E at e <= 0.5, F above).
    pub correct_goal_rate: Option<f64>,
    /// Problems with energy (null otherwise): mean over runs of the fraction of the final
    /// window's trials whose energy bit as perceived before the last move differs from the
    /// bit of the energy the payoff was assessed with. Only charging the move cost before
    /// the reward (`charge_order = before`) makes it nonzero: those are the non-Markov
    /// trials of section 2.9.1 (thesis.txt line 641).
    pub bit_mismatch_rate: Option<f64>,
    /// Problems with energy (null otherwise): the mean reward of the correct-goal trials of
    /// the final windows, pooled over runs (null when there is none).
    pub reward_correct_mean: Option<f64>,
}

/// One run's final figures.
#[derive(Clone, Debug, Serialize)]
pub struct RunFigures {
    /// Seed.
    pub seed: u64,
    /// Final steps.
    pub steps: f64,
    /// Final reward.
    pub reward: f64,
    /// Performance.
    pub performance: f64,
    /// Mean specificity over matched states (null if none).
    pub specificity: Option<f64>,
    /// [`Specificity::macro_unweighted`] of this run (null if no state is matched).
    pub specificity_macro: Option<f64>,
    /// [`Specificity::over_visits`] of this run (null without a step in the window).
    pub specificity_visits: Option<f64>,
    /// [`Specificity::action_sets`] of this run (null without a step in the window).
    pub specificity_action_sets: Option<f64>,
    /// Mean specificity of the population.
    pub population_specificity: f64,
    /// Macroclassifiers at the end.
    pub macro_size: usize,
    /// Environment steps of the run.
    pub env_steps: u64,
    /// Reported trials until the optimum is held to the end (null: never; see
    /// [`super::timecourse`]).
    pub trials_to_optimum: Option<usize>,
    /// Reported trials completed before the last cover event.
    pub last_cover_trial: usize,
}

/// Specificity at the end of the runs, in each reading the study's text admits.
///
/// The study (thesis.txt 1844): "For each experimental treatment of increasing values of N,
/// with p# = 0.33 and roulette-wheel exploration, the average specificity is shown for all
/// classifiers which match in each environmental state. These figures are the end result
/// after 15000 exploit trials, and are the average of ten runs." Then (1846): "Considered
/// over all states in the environment, the average percentage specificity (i.e., the average
/// percentage of non-'#' alleles in the classifiers' conditions) is;" Table 4-8 (1854):
/// "Percentage specificity in all matching classifiers". It does not say whether a
/// macroclassifier counts once or by its numerosity, nor whether "over all states" means
/// each state once or as often as it is visited.
#[derive(Clone, Debug, Serialize)]
pub struct Specificity {
    /// The numerosity-weighted reading, each state once: per state, the mean specificity of
    /// the micro-classifiers matching it at the end ("all classifiers which match in each
    /// environmental state", a macroclassifier counting as `n` classifiers, as every
    /// specificity sum of XCS-C 1.1 does: `getMatchSet` and `getSpecAndSDev` add
    /// `getSpecificity(cl) * cl->num`); the mean over the matched states
    /// ("considered over all states in the environment"); the mean over runs ("the average
    /// of ten runs"). Null if no state is matched.
    pub overall: Option<f64>,
    /// Its sd over runs.
    pub overall_sd: Option<f64>,
    /// As [`Specificity::overall`], but each macroclassifier matching a state counts once
    /// whatever its numerosity ("all classifiers which match", the classifiers being the
    /// population's list entries).
    pub macro_unweighted: Option<f64>,
    /// Its sd over runs.
    pub macro_unweighted_sd: Option<f64>,
    /// Over visits: the numerosity-weighted specificity of \[M\] at every step of the
    /// exploit trials of the final window, averaged over those steps, so that a state counts
    /// as often as the greedy policy enters it ("the classifiers which match in each
    /// environmental state" read as the match sets the system formed, "the end result after
    /// 15000 exploit trials" as the last trials); the mean over runs.
    pub over_visits: Option<f64>,
    /// Its sd over runs.
    pub over_visits_sd: Option<f64>,
    /// The XCS code's own figure: the numerosity-weighted specificity of \[A\] at each step of
    /// an exploit trial, averaged over the trial's steps, then over the exploit trials of the
    /// final window (XCS-C's `testOneMultiStepProblem` sums `getSpecAndSDev` of \[A\]-1 and
    /// the last \[A\] and divides by the steps; read in its 1.2 main loop, the 1.1 one is not
    /// available). Not what the study's text describes (action sets, not "all classifiers
    /// which match"); kept beside the readings that are.
    pub action_sets: Option<f64>,
    /// Its sd over runs.
    pub action_sets_sd: Option<f64>,
    /// Mean over runs of the population's mean specificity.
    pub population: f64,
    /// Per state.
    pub per_state: Vec<StateSpecificity>,
}

/// Specificity of the classifiers matching one state, over runs.
#[derive(Clone, Debug, Serialize)]
pub struct StateSpecificity {
    /// Row and column of the cell.
    pub cell: [usize; 2],
    /// The perception.
    pub state: String,
    /// Mean over the runs that matched it.
    pub mean: Option<f64>,
    /// Sd over those runs.
    pub sd: Option<f64>,
    /// Runs in which some classifier matched it.
    pub runs_matched: usize,
}

/// What the report reads of a grid summary or sweep cell: the final figures and the optimum
/// (a missing or null figure reads as undefined).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct Figures {
    /// The final figures.
    #[serde(rename = "final")]
    pub final_figures: FinalView,
    /// The optimum.
    pub optimum: OptimumView,
}

/// The final figures the report reads.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct FinalView {
    /// Mean final steps.
    pub steps_mean: Option<f64>,
    /// Its sd over runs.
    pub steps_sd: Option<f64>,
    /// Mean final reward.
    pub reward_mean: Option<f64>,
    /// Its sd over runs.
    pub reward_sd: Option<f64>,
    /// Performance.
    pub performance: Option<f64>,
}

/// The optimum the report reads.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct OptimumView {
    /// Mean optimal steps.
    pub steps: Option<f64>,
    /// Mean optimal reward.
    pub reward: Option<f64>,
}

impl Figures {
    /// The figures of a summary or cell (all undefined if it has none).
    pub fn of(doc: &Value) -> Figures {
        Figures::deserialize(doc).unwrap_or_default()
    }
}

/// A number, or null where it is not finite (NaN is not JSON).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_those_of_the_files_written_and_figures_read_back() {
        let s = Summary {
            experiment: "e".into(),
            system: "xcs".into(),
            problem: "woods1".into(),
            runs: 1,
            seeds: vec![0],
            params: Value::Null,
            optimum: OptimumFigures {
                steps: 2.0,
                reward: 1000.0,
                per_goal: vec![GoalSteps { goal: "food".into(), steps: 2.0 }],
                reward_max: RewardMax { reward: 1000.0, steps: 2.0 },
                cut_off_fraction: 0.0,
            },
            final_figures: FinalFigures {
                window: 50,
                steps_mean: 2.5,
                steps_sd: f64::NAN,
                reward_mean: 990.0,
                reward_sd: 1.0,
                performance: 0.9,
                performance_sd: 0.0,
                cut_off_rate: 0.0,
                correct_goal_rate: None,
                bit_mismatch_rate: None,
                reward_correct_mean: None,
            },
            per_run: vec![],
            specificity: Specificity {
                overall: None,
                overall_sd: None,
                macro_unweighted: None,
                macro_unweighted_sd: None,
                over_visits: None,
                over_visits_sd: None,
                action_sets: None,
                action_sets_sd: None,
                population: 0.5,
                per_state: vec![],
            },
            time_course: super::super::timecourse::over_runs(&[], "exploit trials", 50),
            env_steps: 10,
            wall_s: 1.0,
            env_steps_per_s: 10.0,
        };
        let v = serde_json::to_value(&s).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "env_steps",
                "env_steps_per_s",
                "experiment",
                "final",
                "optimum",
                "params",
                "per_run",
                "problem",
                "runs",
                "seeds",
                "specificity",
                "system",
                "time_course",
                "wall_s"
            ]
        );
        assert!(v["final"]["steps_sd"].is_null(), "NaN is written as null");
        let f = Figures::of(&v);
        assert_eq!((f.final_figures.steps_mean, f.final_figures.steps_sd), (Some(2.5), None));
        assert_eq!(
            (f.optimum.steps, f.optimum.reward, f.final_figures.performance),
            (Some(2.0), Some(1000.0), Some(0.9))
        );
        assert!(Figures::of(&Value::Null).final_figures.performance.is_none());
    }
}
