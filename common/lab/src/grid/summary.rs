//! The `summary.json` of a grid run folder as typed structs: [`Summary`] is what is written
//! (through `serde_json::to_value`, so the keys come out sorted as they always have) and what
//! is read back ([`GridDoc::read`]: a summary, or a `sweep.json` of them with its [`TTest`]s).
//! Key names are those of the files already written; a figure written as null (NaN is not
//! JSON) reads back as NaN, a field an older summary lacks as `None`.
//!
//! What the report and the grid's sections read of them is here too ([`at_optimum`],
//! [`ttest_entry`], [`ttest_table`]), so that [`crate::report`] depends on this leaf module
//! and not on the grid's sections ([`super::report`]), which depend on it.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

/// One grid run folder's summary (`summary.json`; a sweep's cell also has its `point`).
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    /// The course of learning over runs (older summaries have none).
    #[serde(default)]
    pub time_course: Option<super::timecourse::TimeCourse>,
    /// Environment steps over all runs.
    pub env_steps: u64,
    /// Wall time of the runs, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_s: f64,
    /// Environment steps per wall second.
    #[serde(deserialize_with = "nan_if_null")]
    pub env_steps_per_s: f64,
    /// The `--set` overrides of the run, key to value as written.
    #[serde(default)]
    pub overrides: BTreeMap<String, String>,
    /// The files of the run folder (added when it is written).
    #[serde(default)]
    pub files: Vec<String>,
    /// In a sweep, the cell's axis values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<BTreeMap<String, String>>,
}

/// The optimum of the problem.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OptimumFigures {
    /// Mean optimal steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps: f64,
    /// Mean optimal reward.
    #[serde(deserialize_with = "nan_if_null")]
    pub reward: f64,
    /// Fewest steps per goal.
    pub per_goal: Vec<GoalSteps>,
    /// The reward-maximising policy.
    pub reward_max: RewardMax,
    /// Fraction of the trial mix that cannot reach a goal within the limit.
    #[serde(deserialize_with = "nan_if_null")]
    pub cut_off_fraction: f64,
}

/// Fewest steps to one goal.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GoalSteps {
    /// The goal's name.
    pub goal: String,
    /// Mean fewest steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps: f64,
}

/// The reward-maximising policy's figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RewardMax {
    /// Mean reward.
    #[serde(deserialize_with = "nan_if_null")]
    pub reward: f64,
    /// Mean steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps: f64,
}

/// The final figures over runs (means of the runs' last-window means).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FinalFigures {
    /// Trials in the final window.
    pub window: usize,
    /// Mean over runs of the final steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps_mean: f64,
    /// Sample sd over runs.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps_sd: f64,
    /// Mean over runs of the final reward.
    #[serde(deserialize_with = "nan_if_null")]
    pub reward_mean: f64,
    /// Sample sd over runs.
    #[serde(deserialize_with = "nan_if_null")]
    pub reward_sd: f64,
    /// The spec's combined score of the two means against the optimum.
    #[serde(deserialize_with = "nan_if_null")]
    pub performance: f64,
    /// Sd of the per-run scores.
    #[serde(deserialize_with = "nan_if_null")]
    pub performance_sd: f64,
    /// Fraction of the final window's trials cut off at the step limit.
    #[serde(deserialize_with = "nan_if_null")]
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
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunFigures {
    /// Seed.
    pub seed: u64,
    /// Final steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps: f64,
    /// Final reward.
    #[serde(deserialize_with = "nan_if_null")]
    pub reward: f64,
    /// Performance.
    #[serde(deserialize_with = "nan_if_null")]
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
    #[serde(deserialize_with = "nan_if_null")]
    pub population_specificity: f64,
    /// Macroclassifiers at the end.
    pub macro_size: usize,
    /// Environment steps of the run.
    pub env_steps: u64,
    /// Reported trials until the optimum is held to the end (null: never; see
    /// [`super::timecourse`]).
    pub trials_to_optimum: Option<usize>,
    /// Reported trials completed before the last cover event (older summaries have none).
    #[serde(default)]
    pub last_cover_trial: Option<usize>,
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    #[serde(deserialize_with = "nan_if_null")]
    pub population: f64,
    /// Per state.
    pub per_state: Vec<StateSpecificity>,
}

/// Specificity of the classifiers matching one state, over runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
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

/// One Welch t-test between two treatments (or two experiments) over their per-run figures
/// (`t`, `df`, `t_crit`, `p` null when undefined: no spread in either sample).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TTest {
    /// First treatment's label.
    pub a: String,
    /// Second treatment's label.
    pub b: String,
    /// The metric (a per-run figure's key).
    pub metric: String,
    /// First sample's mean.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean_a: f64,
    /// Second sample's mean.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean_b: f64,
    /// The test at 95%.
    #[serde(flatten)]
    pub test: crate::summary::Welch,
}

/// The protocol's lengths as `params.json` states them (what the tables quote).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct Protocol {
    /// Trials before scaling.
    pub trials: u64,
    /// Trials after scaling (ZCS: on-line; XCS: explore, as many exploit).
    pub scaled_trials: u64,
    /// Trials reported (XCS: exploit; ZCS: the deterministic phase).
    pub reported_trials: u64,
    /// Trials of the final figures.
    pub final_window: u64,
}

impl Summary {
    /// The protocol of `params` (zeros where it states none).
    pub fn protocol(&self) -> Protocol {
        Protocol::deserialize(&self.params["protocol"]).unwrap_or_default()
    }
}

impl RunFigures {
    /// A per-run figure by its key in `per_run` (`steps`, `reward`, `performance`,
    /// `specificity`, ...), where it is defined.
    pub fn metric(&self, m: &str) -> Option<f64> {
        let count = |n: usize| Some(n as f64);
        let x = match m {
            "seed" => Some(self.seed as f64),
            "steps" => Some(self.steps),
            "reward" => Some(self.reward),
            "performance" => Some(self.performance),
            "specificity" => self.specificity,
            "specificity_macro" => self.specificity_macro,
            "specificity_visits" => self.specificity_visits,
            "specificity_action_sets" => self.specificity_action_sets,
            "population_specificity" => Some(self.population_specificity),
            "macro_size" => count(self.macro_size),
            "env_steps" => Some(self.env_steps as f64),
            "trials_to_optimum" => self.trials_to_optimum.and_then(count),
            "last_cover_trial" => self.last_cover_trial.and_then(count),
            _ => None,
        };
        x.filter(|x| x.is_finite())
    }
}

/// A grid experiment's document as read: its treatments (one for a single treatment) and,
/// for several, the t-tests between them.
#[derive(Clone, Debug)]
pub struct GridDoc {
    /// The experiment's name.
    pub experiment: String,
    /// The treatments.
    pub cells: Vec<Summary>,
    /// The t-tests between them.
    pub ttests: Vec<TTest>,
}

impl GridDoc {
    /// A `summary.json` (one treatment) or `sweep.json` document.
    pub fn read(doc: &Value) -> Result<GridDoc, serde_json::Error> {
        if doc.get("cells").is_some() {
            Ok(GridDoc::of_sweep(crate::sweep::SweepDoc::deserialize(doc)?))
        } else {
            Ok(GridDoc::of_one(&Summary::deserialize(doc)?))
        }
    }

    /// One treatment's summary.
    pub fn of_one(s: &Summary) -> GridDoc {
        GridDoc { experiment: s.experiment.clone(), cells: vec![s.clone()], ttests: vec![] }
    }

    /// A sweep's document.
    pub fn of_sweep(doc: crate::sweep::SweepDoc<Summary>) -> GridDoc {
        GridDoc { experiment: doc.experiment, cells: doc.cells, ttests: doc.ttests.unwrap_or_default() }
    }
}

/// Whether a treatment counts as reaching the optimum: final steps within 5% of the optimal
/// steps and final reward at least 95% of the optimal reward.
pub fn at_optimum(c: &Summary) -> bool {
    let (f, o) = (&c.final_figures, &c.optimum);
    (f.steps_mean - o.steps).abs() <= 0.05 * o.steps && f.reward_mean >= 0.95 * o.reward
}

/// One t-test of metric `m` between the per-run figures of two summaries.
pub fn ttest_entry(la: &str, a: &Summary, lb: &str, b: &Summary, m: &str) -> TTest {
    let xs = |c: &Summary| -> Vec<f64> { c.per_run.iter().filter_map(|r| r.metric(m)).collect() };
    let (xa, xb) = (xs(a), xs(b));
    let t = crate::stats::welch(&xa, &xb, 0.05);
    TTest {
        a: la.to_string(),
        b: lb.to_string(),
        metric: m.to_string(),
        // No spread in either sample: the test is undefined, nothing is claimed significant.
        mean_a: t.as_ref().map_or_else(|| crate::stats::mean(&xa), |t| t.mean_a),
        mean_b: t.as_ref().map_or_else(|| crate::stats::mean(&xb), |t| t.mean_b),
        test: crate::summary::Welch::of(t.as_ref()),
    }
}

/// A Markdown table of t-test entries.
pub fn ttest_table(tests: &[TTest]) -> String {
    let f = |x: f64| finite(x).map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into());
    let o = |x: Option<f64>| f(x.unwrap_or(f64::NAN));
    let mut md = String::from(
        "| a | b | metric | mean a | mean b | t | t crit | significant |\n|---|---|---|---|---|---|---|---|\n",
    );
    for t in tests {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            t.a,
            t.b,
            t.metric,
            f(t.mean_a),
            f(t.mean_b),
            o(t.test.t),
            o(t.test.t_crit),
            if t.test.t.is_none() {
                "undefined (no spread)"
            } else if t.test.significant {
                "yes"
            } else {
                "no"
            },
        ));
    }
    md
}

/// Reads a figure written as a number, or as null where it was not finite (NaN is not
/// JSON), back as NaN.
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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
            time_course: Some(super::super::timecourse::over_runs(&[], "exploit trials", 50)),
            env_steps: 10,
            wall_s: 1.0,
            env_steps_per_s: 10.0,
            overrides: BTreeMap::new(),
            files: vec![],
            point: None,
        };
        let v = serde_json::to_value(&s).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "env_steps",
                "env_steps_per_s",
                "experiment",
                "files",
                "final",
                "optimum",
                "overrides",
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
        let back = GridDoc::read(&v).unwrap();
        let f = &back.cells[0].final_figures;
        assert_eq!(f.steps_mean, 2.5);
        assert!(f.steps_sd.is_nan(), "null reads back as NaN");
        assert_eq!((back.cells[0].optimum.steps, back.cells[0].optimum.reward, f.performance), (2.0, 1000.0, 0.9));
        assert_eq!(serde_json::to_value(&back.cells[0]).unwrap(), v, "written out as it was read");
        assert!(GridDoc::read(&Value::Null).is_err());
    }
}
