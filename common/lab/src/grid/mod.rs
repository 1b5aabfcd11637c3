//! The grid-world experiments: ZCS and XCS on the problems of gridworlds.md, by name.
//!
//! A [`GridExperiment`] is a base [`Settings`] plus, for multi-treatment rows, a grid of
//! treatment values (`axes`) and which key the t-tests compare. Running one:
//!
//! - **one treatment** (no axes, or every axis key given with `--set`): R runs on seeds
//!   `0..R` over the cores ([`crate::runner::run_indexed`]), then the run folder:
//!   `params.json` (every parameter used), `trials.csv` (one row per trial per run),
//!   `curve.csv` (windowed means and sd over runs of steps, reward, cover events, macro- and
//!   microclassifiers; plotted in `covers.svg` and `population.svg`), `specificity.csv` (per state),
//!   `steps.svg` and `reward.svg` (curves with the optimum as a line), `summary.json`
//!   and `summary.md`;
//! - **several treatments**: one such folder per treatment (via [`crate::sweep::run_sweep`],
//!   heat-maps for two axes), and `sweep.json` with every treatment's summary under
//!   `"cells"` and the Welch t-tests under `"ttests"`.
//!
//! # Figures
//!
//! Per run, the final figures are the means of steps and reward over the last `window`
//! reported trials (XCS: exploit trials; ZCS: the deterministic phase). `final.steps_mean`
//! and `final.reward_mean` are their means over runs, `_sd` the sample sd over runs, and
//! `final.performance` is the spec's combined score of those two means against the
//! optimum (`performance_sd` is the sd of the per-run scores). On problems with energy,
//! `final.correct_goal_rate` is the share of the final window's trials that entered the goal
//! paying the high reward for the energy (and need) the payoff was assessed with,
//! `final.bit_mismatch_rate` the share whose energy bit seen before the last move differs
//! from that energy's bit (nonzero only with `charge_order = before`), and
//! `final.reward_correct_mean` the correct trials' mean reward (null elsewhere). Specificity: the mean
//! specificity of the classifiers matching each state at the end of the run (states
//! matched by nothing are left out), averaged over states (`overall`) and per state over
//! runs. Beside it, the other readings the study's text admits (see
//! [`summary::Specificity`]): `macro_unweighted` (each matching macroclassifier once),
//! `over_visits` (\[M\] at every step of the final window's reported trials) and
//! `action_sets` (XCS-C's own figure, \[A\] per step, then per trial), each with its `_sd`
//! over runs and its per-run key (`specificity_macro`, `specificity_visits`,
//! `specificity_action_sets`) for the t-tests. `time_course`: trials to the optimum and the
//! last cover event, per run and over runs ([`timecourse`]).
//!
//! # Layout
//! - [`settings`]: one treatment, `--set` keys and ranges.
//! - [`engine`]: one seeded run, the protocols, per-trial rows, specificity per state.
//! - [`presets`]: the rows of experiments.md.
//! - [`summary`]: `summary.json` as typed structs, written and read.
//! - [`timecourse`]: trials to the optimum, the last cover event.
//! - [`report`]: the grid-world sections of `docs/reproduction.md` (the arena's are in
//!   [`crate::arena_exp::report`]).

pub mod engine;
pub mod presets;
pub mod report;
pub mod settings;
pub mod summary;
pub mod timecourse;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use gridworld::{optimum, Optimum};
use serde::Deserialize;

use crate::curves::{across_runs, windowed, Band};
use crate::experiment::{Experiment, LabError, Override, RunOptions, RunReport};
use crate::out::{write_summary, Csv, RunFolder};
use crate::plot::{line_plot, HLine, Series};
use crate::stats::{mean, sd};
use crate::sweep::{Axis, SweepDoc};
use engine::{RunOutput, TrialRow};
pub use report::report_sections;
pub use settings::{GridSystem, Settings};
use summary::{
    finite, FinalFigures, GoalSteps, GridDoc, OptimumFigures, RewardMax, RunFigures, Specificity, StateSpecificity,
    Summary, TTest,
};
pub use summary::{ttest_entry, ttest_table};

/// Which treatments the t-tests compare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Compare {
    /// No t-tests.
    None,
    /// Every pair of values of this key, the other keys fixed.
    Pairs(String),
    /// Each value of this key against the next one, the other keys fixed.
    Adjacent(String),
}

/// A named grid experiment (one row of experiments.md).
#[derive(Clone, Debug)]
pub struct GridExperiment {
    name: String,
    describe: String,
    base: Settings,
    axes: Vec<Axis>,
    compare: Compare,
    metrics: Vec<&'static str>,
}

/// Metrics every t-test table holds.
const METRICS: &[&str] = &["steps", "reward", "performance"];

impl GridExperiment {
    /// An experiment from its base settings, treatment axes and comparison.
    pub fn new(name: &str, describe: &str, base: Settings, axes: Vec<Axis>, compare: Compare) -> Self {
        let mut metrics = METRICS.to_vec();
        if name.contains("specificity") {
            metrics.push("specificity");
        }
        GridExperiment { name: name.into(), describe: describe.into(), base, axes, compare, metrics }
    }

    /// The base settings (before treatments and overrides).
    pub fn base(&self) -> &Settings {
        &self.base
    }

    /// The treatment axes.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The settings of one treatment: the base, then `overrides` in order (a named parameter
    /// set, `params`, first), then `runs`.
    pub fn settings(&self, overrides: &[Override], runs: Option<usize>) -> Result<Settings, LabError> {
        let mut s = self.base.clone();
        for o in &crate::experiment::params_first(overrides) {
            s.set(&self.name, &o.key, &o.value)?;
        }
        if let Some(r) = runs {
            s.set(&self.name, "runs", &r.to_string())?;
        }
        s.check()?;
        Ok(s)
    }

    fn run_single(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        let s = self.settings(&opts.overrides, opts.runs)?;
        let problem = s.check()?;
        let opt = optimum(&problem);
        let t0 = Instant::now();
        let results = crate::runner::run_indexed(
            s.runs,
            opts.threads,
            |i| engine::run(&s, &problem, i as u64),
            |d, n| (opts.progress)(d, n),
        );
        let wall_s = t0.elapsed().as_secs_f64();
        let runs: Vec<RunOutput> = results
            .into_iter()
            .enumerate()
            .map(|(i, r)| r.map_err(|e| LabError::Other(format!("{} seed {i}: {e}", self.name))))
            .collect::<Result<_, _>>()?;
        let states = engine::states(&problem);
        let ran = Ran { name: &self.name, s: &s, problem: &problem, opt: &opt, runs: &runs, states: &states };
        let mut doc = summary(&ran, wall_s);
        doc.overrides = opts.overrides.iter().map(|o| (o.key.clone(), o.value.clone())).collect();
        let folder = write_run_folder(opts, &ran, &doc)?;
        let md = folder.finish_with(&mut doc, |d, files| d.files = files, |d| render(&GridDoc::of_one(d)))?;
        Ok(RunReport {
            out_dir: opts.out_dir.clone(),
            summary_md: md,
            summary: crate::summary::Summary::Grid(Box::new(doc)),
        })
    }

    fn run_treatments(&self, axes: &[Axis], opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        // Check every treatment before running any, so a bad value fails at once.
        let grid = crate::sweep::cells(axes);
        let mut runs = 0;
        for cell in &grid {
            let mut o = opts.overrides.clone();
            o.extend(cell.iter().cloned());
            runs = self.settings(&o, opts.runs)?.runs;
        }
        let total = runs * grid.len();
        let done = AtomicUsize::new(0);
        let progress = |_: usize, _: usize| {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            (opts.progress)(d, total)
        };
        let sub = RunOptions {
            runs: opts.runs,
            overrides: opts.overrides.clone(),
            out_dir: opts.out_dir.clone(),
            threads: opts.threads,
            progress: &progress,
        };
        // Each cell overrides every axis key, so the nested run is a single treatment.
        let mut rep = crate::sweep::run_sweep(self, axes, &sub)?;
        let mut doc: SweepDoc<Summary> = SweepDoc::deserialize(&rep.summary.to_value())
            .map_err(|e| LabError::Other(format!("{}: a treatment's summary does not read back: {e}", self.name)))?;
        doc.ttests = Some(ttests(&doc.cells, axes, &self.compare, &self.metrics));
        doc.describe = Some(self.describe.clone());
        rep.summary_md = render(&GridDoc::of_sweep(doc.clone()));
        write_summary(&opts.out_dir, "sweep.json", &doc, false, &rep.summary_md)?;
        rep.summary = crate::summary::Summary::GridSweep(Box::new(doc));
        Ok(rep)
    }
}

impl Experiment for GridExperiment {
    fn name(&self) -> &str {
        &self.name
    }
    fn system(&self) -> &str {
        self.base.system.name()
    }
    fn describe(&self) -> String {
        format!("{}; {} runs by default", self.describe, self.base.runs)
    }
    fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        let given: Vec<&str> = opts.overrides.iter().map(|o| o.key.as_str()).collect();
        let axes: Vec<Axis> = self.axes.iter().filter(|a| !given.contains(&a.key.as_str())).cloned().collect();
        if axes.is_empty() {
            self.run_single(opts)
        } else {
            self.run_treatments(&axes, opts)
        }
    }
}

/// Every grid experiment as a catalogue entry.
pub fn catalogue() -> Vec<Box<dyn Experiment>> {
    // Invariant: the preset table uses only valid keys and values (tested).
    let all = presets::all().expect("grid presets are valid");
    all.into_iter().map(|e| Box::new(e) as Box<dyn Experiment>).collect()
}

/// Per-run final figures over the last `w` reported trials: (steps, reward).
fn final_figures(run: &RunOutput, w: usize) -> (f64, f64) {
    let rep: Vec<&TrialRow> = run.reported().collect();
    let tail = &rep[rep.len().saturating_sub(w)..];
    let steps: Vec<f64> = tail.iter().map(|t| f64::from(t.steps)).collect();
    let reward: Vec<f64> = tail.iter().map(|t| t.reward).collect();
    (mean(&steps), mean(&reward))
}

/// The goal choice in a run's final window, for problems with energy (`None` otherwise): the
/// fraction of the `w` last reported trials that entered the goal whose target payoff is the
/// high one for the energy (and need) the payoff was assessed with, the fraction whose energy
/// bit before the last move differs from that energy's bit, and the correct trials' summed
/// reward and count. The energies are recomputed from the trial's start energy and steps as
/// the environment keeps them (`max(0, e0 - c x charges)`).
fn goal_choice(run: &RunOutput, w: usize, problem: &gridworld::Problem) -> Option<(f64, f64, f64, usize)> {
    if !problem.kind().has_energy() {
        return None;
    }
    let rep: Vec<&TrialRow> = run.reported().collect();
    let tail = &rep[rep.len().saturating_sub(w)..];
    let (mut correct, mut mismatch, mut sum) = (0usize, 0usize, 0.0);
    for t in tail {
        let goal = match t.goal {
            1 => gridworld::Goal::Food,
            2 => gridworld::Goal::Energy,
            3 => gridworld::Goal::Maintenance,
            _ => continue,
        };
        let assessed = problem.energy_at_step(t.energy, t.steps);
        let seen = (t.energy - problem.move_cost() * f64::from(t.steps.saturating_sub(1))).max(0.0);
        let need = if t.need.is_finite() { t.need } else { 0.0 };
        mismatch += usize::from((seen > 0.5) != (assessed > 0.5));
        if problem.target_payoff(goal, false, assessed, need) >= gridworld::problem::REWARD_HIGH {
            correct += 1;
            sum += t.reward;
        }
    }
    let n = tail.len().max(1) as f64;
    Some((correct as f64 / n, mismatch as f64 / n, sum, correct))
}

fn run_specificity(run: &RunOutput) -> f64 {
    mean_over_states(&run.specificity)
}

/// The mean over the matched states of per-state figures (NaN if none is matched).
fn mean_over_states(per_state: &[Option<f64>]) -> f64 {
    let v: Vec<f64> = per_state.iter().flatten().copied().collect();
    if v.is_empty() {
        f64::NAN
    } else {
        mean(&v)
    }
}

/// The mean and sd over runs of the defined per-run figures (null where none is).
fn over_runs(per_run: &[Option<f64>]) -> (Option<f64>, Option<f64>) {
    let v: Vec<f64> = per_run.iter().flatten().copied().filter(|x| x.is_finite()).collect();
    (finite(if v.is_empty() { f64::NAN } else { mean(&v) }), finite(sd(&v)))
}

/// What a single treatment's runs are summarised from.
struct Ran<'a> {
    name: &'a str,
    s: &'a Settings,
    problem: &'a gridworld::Problem,
    opt: &'a Optimum,
    runs: &'a [RunOutput],
    states: &'a [engine::State],
}

/// The last `w` reported trials of `run`.
fn final_window(run: &RunOutput, w: usize) -> Vec<&TrialRow> {
    let mut rep: Vec<&TrialRow> = run.reported().collect();
    rep.drain(..rep.len().saturating_sub(w));
    rep
}

/// The summary of a single treatment (before the run folder adds `overrides` and `files`).
fn summary(r: &Ran<'_>, wall_s: f64) -> Summary {
    let w = r.s.final_window();
    let courses: Vec<timecourse::RunCourse> =
        r.runs.iter().map(|x| timecourse::of_run(x, r.opt.steps_mean, r.opt.reward_mean, w)).collect();
    let per_run = run_figures(r, w, &courses);
    let env_steps: u64 = r.runs.iter().map(|x| x.steps).sum();
    Summary {
        experiment: r.name.to_string(),
        system: r.s.system.name().to_string(),
        problem: r.s.problem.name().to_string(),
        runs: r.runs.len(),
        seeds: r.runs.iter().map(|x| x.seed).collect(),
        params: r.s.params_json(r.problem),
        optimum: optimum_figures(r.opt),
        final_figures: final_over_runs(r, w, &per_run),
        specificity: specificity_over_runs(r, &per_run),
        per_run,
        time_course: Some(timecourse::over_runs(&courses, r.s.system.reported_unit(), w)),
        env_steps,
        wall_s,
        env_steps_per_s: env_steps as f64 / wall_s.max(1e-9),
        overrides: BTreeMap::new(),
        files: vec![],
        point: None,
    }
}

/// Each run's final figures over the last `w` reported trials, and its course.
fn run_figures(r: &Ran<'_>, w: usize, courses: &[timecourse::RunCourse]) -> Vec<RunFigures> {
    r.runs
        .iter()
        .zip(courses)
        .map(|(x, c)| {
            let (steps, reward) = final_figures(x, w);
            RunFigures {
                seed: x.seed,
                steps,
                reward,
                performance: r.opt.performance(reward, steps),
                specificity: finite(run_specificity(x)),
                specificity_macro: finite(mean_over_states(&x.specificity_macro)),
                specificity_visits: x.visit_match_specificity,
                specificity_action_sets: x.visit_action_specificity,
                population_specificity: x.pop_specificity,
                macro_size: x.pop_macro,
                env_steps: x.steps,
                trials_to_optimum: c.trials_to_optimum,
                last_cover_trial: Some(c.last_cover_trial),
            }
        })
        .collect()
}

/// The optimum's figures as written.
fn optimum_figures(opt: &Optimum) -> OptimumFigures {
    OptimumFigures {
        steps: opt.steps_mean,
        reward: opt.reward_mean,
        per_goal: opt
            .per_goal
            .iter()
            .map(|g| GoalSteps { goal: g.goal.name().to_string(), steps: g.steps_mean })
            .collect(),
        reward_max: RewardMax { reward: opt.reward_max.reward_mean, steps: opt.reward_max.steps_mean },
        cut_off_fraction: opt.cut_off_fraction,
    }
}

/// The final figures over runs, the goal choice on problems with energy.
fn final_over_runs(r: &Ran<'_>, w: usize, per_run: &[RunFigures]) -> FinalFigures {
    let steps: Vec<f64> = per_run.iter().map(|f| f.steps).collect();
    let reward: Vec<f64> = per_run.iter().map(|f| f.reward).collect();
    let perf: Vec<f64> = per_run.iter().map(|f| f.performance).collect();
    let cut: Vec<f64> = r
        .runs
        .iter()
        .map(|x| {
            let tail = final_window(x, w);
            tail.iter().filter(|t| t.cut_off).count() as f64 / tail.len().max(1) as f64
        })
        .collect();
    let choice: Vec<(f64, f64, f64, usize)> = r.runs.iter().filter_map(|x| goal_choice(x, w, r.problem)).collect();
    let (correct_goal_rate, bit_mismatch_rate, reward_correct_mean) = if choice.is_empty() {
        (None, None, None)
    } else {
        let rate = |f: fn(&(f64, f64, f64, usize)) -> f64| mean(&choice.iter().map(f).collect::<Vec<_>>());
        let n: usize = choice.iter().map(|c| c.3).sum();
        let sum: f64 = choice.iter().map(|c| c.2).sum();
        (Some(rate(|c| c.0)), Some(rate(|c| c.1)), (n > 0).then(|| sum / n as f64))
    };
    FinalFigures {
        window: w,
        steps_mean: mean(&steps),
        steps_sd: sd(&steps),
        reward_mean: mean(&reward),
        reward_sd: sd(&reward),
        performance: r.opt.performance(mean(&reward), mean(&steps)),
        performance_sd: sd(&perf),
        cut_off_rate: mean(&cut),
        correct_goal_rate,
        bit_mismatch_rate,
        reward_correct_mean,
    }
}

/// Specificity at the end of the runs, in each reading (see [`summary::Specificity`]).
fn specificity_over_runs(r: &Ran<'_>, per_run: &[RunFigures]) -> Specificity {
    let per_state: Vec<StateSpecificity> = r
        .states
        .iter()
        .enumerate()
        .map(|(k, st)| {
            let v: Vec<f64> = r.runs.iter().filter_map(|x| x.specificity[k]).collect();
            StateSpecificity {
                cell: [st.cell.row, st.cell.col],
                state: st.perception.to_string(),
                mean: finite(if v.is_empty() { f64::NAN } else { mean(&v) }),
                sd: finite(sd(&v)),
                runs_matched: v.len(),
            }
        })
        .collect();
    let spec_ok: Vec<f64> = per_run.iter().filter_map(|f| f.specificity).collect();
    let of = |f: fn(&RunFigures) -> Option<f64>| over_runs(&per_run.iter().map(f).collect::<Vec<_>>());
    let ((macro_unweighted, macro_unweighted_sd), (over_visits, over_visits_sd), (action_sets, action_sets_sd)) =
        (of(|f| f.specificity_macro), of(|f| f.specificity_visits), of(|f| f.specificity_action_sets));
    Specificity {
        overall: finite(if spec_ok.is_empty() { f64::NAN } else { mean(&spec_ok) }),
        overall_sd: finite(sd(&spec_ok)),
        macro_unweighted,
        macro_unweighted_sd,
        over_visits,
        over_visits_sd,
        action_sets,
        action_sets_sd,
        population: mean(&r.runs.iter().map(|x| x.pop_specificity).collect::<Vec<_>>()),
        per_state,
    }
}

/// Every `k`-th point, so a plot holds at most about 1000.
fn thin(x: &[f64], b: &Band) -> (Vec<f64>, Band) {
    let k = x.len().div_ceil(1000).max(1);
    let pick = |v: &[f64]| v.iter().step_by(k).copied().collect::<Vec<_>>();
    (pick(x), Band { mean: pick(&b.mean), sd: pick(&b.sd) })
}

/// The windowed curves of a treatment over runs, by trial of the curve.
struct Curves {
    x: Vec<f64>,
    steps: Band,
    reward: Band,
    macro_size: Band,
    micro_size: Band,
    covers: Band,
}

/// The curves: XCS over exploit trials only; ZCS over every trial (on-line, then
/// deterministic).
fn curves(s: &Settings, runs: &[RunOutput]) -> Curves {
    let series = |f: &dyn Fn(&TrialRow) -> f64| -> Band {
        let per_run: Vec<Vec<f64>> = runs
            .iter()
            .map(|r| {
                let xs: Vec<f64> = match s.system {
                    GridSystem::Xcs => r.reported().map(f).collect(),
                    GridSystem::Zcs => r.trials.iter().map(f).collect(),
                };
                windowed(&xs, s.window)
            })
            .collect();
        across_runs(&per_run)
    };
    let steps = series(&|t| f64::from(t.steps));
    let x: Vec<f64> = (1..=steps.mean.len()).map(|i| i as f64).collect();
    Curves {
        x,
        steps,
        reward: series(&|t| t.reward),
        macro_size: series(&|t| f64::from(t.pop_macro)),
        micro_size: series(&|t| f64::from(t.pop_micro)),
        covers: covers_series(runs, s),
    }
}

/// `curve.csv`: the curves' means (and the sd of steps and reward) per trial.
fn curve_csv(c: &Curves) -> String {
    let mut curve = Csv::new(&[
        "trial",
        "steps_mean",
        "steps_sd",
        "reward_mean",
        "reward_sd",
        "covers_mean",
        "macro_mean",
        "micro_mean",
    ]);
    for (i, xi) in c.x.iter().enumerate() {
        curve.row([
            *xi,
            c.steps.mean[i],
            c.steps.sd[i],
            c.reward.mean[i],
            c.reward.sd[i],
            c.covers.mean[i],
            c.macro_size.mean[i],
            c.micro_size.mean[i],
        ]);
    }
    curve.as_str().to_string()
}

/// `specificity.csv`: one row per state.
fn specificity_csv(states: &[engine::State], per_state: &[StateSpecificity]) -> String {
    let mut spec = Csv::new(&["row", "col", "state", "mean_specificity", "sd", "runs_matched"]);
    for (st, v) in states.iter().zip(per_state) {
        let f = |x: Option<f64>| x.map(|x| format!("{x:.4}")).unwrap_or_default();
        spec.row([
            st.cell.row.to_string(),
            st.cell.col.to_string(),
            st.perception.to_string(),
            f(v.mean),
            f(v.sd),
            v.runs_matched.to_string(),
        ]);
    }
    spec.as_str().to_string()
}

/// The plots of the curves: steps and reward with the optimum, cover events, population.
fn put_plots(folder: &mut RunFolder, r: &Ran<'_>, c: &Curves) -> Result<(), LabError> {
    let s = r.s;
    let (x_label, what) = match s.system {
        GridSystem::Xcs => ("exploit trial".to_string(), "exploit trials".to_string()),
        GridSystem::Zcs => ("trial".to_string(), format!("deterministic phase after trial {}", s.scaled_trials())),
    };
    let title = |fig: &str| format!("{}: {fig} ({} runs, window {}, {what})", r.name, r.runs.len(), s.window);
    let x = &c.x;
    for (file, fig, band, y) in [
        ("steps.svg", "steps to goal", &c.steps, r.opt.steps_mean),
        ("reward.svg", "reward", &c.reward, r.opt.reward_mean),
    ] {
        let (tx, tb) = thin(x, band);
        let label = format!("optimum {y:.3}");
        let svg = line_plot(
            &title(fig),
            &x_label,
            fig,
            &[Series { label: s.system.name(), x: &tx, band: &tb }],
            &[HLine { label: &label, y }],
        )?;
        folder.put(file, &svg)?;
    }
    // The course of learning: cover events, and the population's macro- and microclassifiers.
    let (tx, tc) = thin(x, &c.covers);
    let svg = line_plot(
        &title("cover events per trial"),
        &x_label,
        "covers",
        &[Series { label: "covers", x: &tx, band: &tc }],
        &[],
    )?;
    folder.put("covers.svg", &svg)?;
    let ((tx, tm), (_, tu)) = (thin(x, &c.macro_size), thin(x, &c.micro_size));
    let svg = line_plot(
        &title("population size"),
        &x_label,
        "classifiers",
        &[
            Series { label: "macroclassifiers", x: &tx, band: &tm },
            Series { label: "microclassifiers", x: &tx, band: &tu },
        ],
        &[],
    )?;
    folder.put("population.svg", &svg)?;
    Ok(())
}

/// Writes a single treatment's run folder but for `summary.json` and `summary.md` (which
/// the returned folder's `finish_with` writes, listed before `trials.csv`).
fn write_run_folder(opts: &RunOptions<'_>, r: &Ran<'_>, doc: &Summary) -> Result<RunFolder, LabError> {
    let mut folder = RunFolder::new(&opts.out_dir).without_json_newline();
    folder.put_json("params.json", &doc.params)?;
    let c = curves(r.s, r.runs);
    folder.put("curve.csv", &curve_csv(&c))?;
    folder.put("specificity.csv", &specificity_csv(r.states, &doc.specificity.per_state))?;
    put_plots(&mut folder, r, &c)?;
    // Grid folders list the summary before the per-trial table.
    folder.list_summary();
    if r.s.trial_csv {
        folder.put("trials.csv", &trials_csv(r.runs))?;
    }
    Ok(folder)
}

/// Cover events per window of the curve's trials, mean over runs: for XCS the covers of
/// every trial since the previous exploit trial (its explore trial and itself), for ZCS each
/// trial's own.
fn covers_series(runs: &[RunOutput], s: &Settings) -> Band {
    let per_run: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| {
            let mut xs = vec![];
            let mut pending = 0;
            for t in &r.trials {
                pending += t.covers;
                if s.system == GridSystem::Zcs || t.reported() {
                    xs.push(f64::from(pending));
                    pending = 0;
                }
            }
            windowed(&xs, s.window)
        })
        .collect();
    across_runs(&per_run)
}

/// One row per trial per run.
fn trials_csv(runs: &[RunOutput]) -> String {
    let mut csv = Csv::new(&[
        "seed",
        "trial",
        "mode",
        "start_row",
        "start_col",
        "goal",
        "steps",
        "reward",
        "energy",
        "need",
        "cut_off",
        "covers",
        "macro_size",
    ]);
    for r in runs {
        for t in &r.trials {
            let goal = ["none", "food", "energy", "maintenance"][t.goal as usize];
            let opt_num = |x: f64| if x.is_nan() { String::new() } else { format!("{x:.4}") };
            csv.row([
                r.seed.to_string(),
                t.trial.to_string(),
                format!("{:?}", t.mode).to_ascii_lowercase(),
                t.start.row.to_string(),
                t.start.col.to_string(),
                goal.to_string(),
                t.steps.to_string(),
                format!("{}", t.reward),
                opt_num(t.energy),
                opt_num(t.need),
                u8::from(t.cut_off).to_string(),
                t.covers.to_string(),
                t.pop_macro.to_string(),
            ]);
        }
    }
    csv.as_str().to_string()
}

/// Welch t-tests between the treatments of `cells` that differ only in the compared key.
pub fn ttests(cells: &[Summary], axes: &[Axis], compare: &Compare, metrics: &[&str]) -> Vec<TTest> {
    let (key, adjacent) = match compare {
        Compare::None => return vec![],
        Compare::Pairs(k) => (k, false),
        Compare::Adjacent(k) => (k, true),
    };
    let Some(axis) = axes.iter().find(|a| &a.key == key) else { return vec![] };
    let point_of = |c: &Summary, k: &str| c.point.as_ref().and_then(|p| p.get(k)).cloned().unwrap_or_default();
    let label =
        |c: &Summary| axes.iter().map(|a| format!("{}={}", a.key, point_of(c, &a.key))).collect::<Vec<_>>().join(", ");
    let rest = |c: &Summary| axes.iter().filter(|a| &a.key != key).map(|a| point_of(c, &a.key)).collect::<Vec<_>>();
    let mut groups: Vec<(Vec<String>, Vec<&Summary>)> = vec![];
    for c in cells {
        let r = rest(c);
        match groups.iter_mut().find(|g| g.0 == r) {
            Some(g) => g.1.push(c),
            None => groups.push((r, vec![c])),
        }
    }
    let mut out = vec![];
    for (_, mut members) in groups {
        let order = |c: &Summary| axis.values.iter().position(|v| *v == point_of(c, key)).unwrap_or(usize::MAX);
        members.sort_by_key(|c| order(c));
        let mut pairs = vec![];
        for i in 0..members.len() {
            for j in i + 1..members.len() {
                if !adjacent || j == i + 1 {
                    pairs.push((members[i], members[j]));
                }
            }
        }
        for (a, b) in pairs {
            for m in metrics {
                out.push(ttest_entry(&label(a), a, &label(b), b, m));
            }
        }
    }
    out
}

/// A figure with `prec` decimals, `-` where undefined.
fn fmt(x: Option<f64>, prec: usize) -> String {
    x.map(|x| format!("{x:.prec$}")).unwrap_or_else(|| "-".into())
}

/// Markdown of one summary (single treatment) or sweep document (several): a table of the
/// measured figures beside the optimum, and the t-tests.
pub fn render(doc: &GridDoc) -> String {
    let mut md = String::new();
    let Some(first) = doc.cells.first() else { return "(no treatments)\n".into() };
    let proto = first.protocol();
    md.push_str(&format!(
        "{} runs per treatment; {} reported trials ({}), final figures over the last {}.\n\n",
        first.runs,
        proto.reported_trials,
        if first.system == "zcs" {
            format!("deterministic phase after {} on-line trials", proto.scaled_trials)
        } else {
            format!("exploit trials, {} explore trials between them", proto.scaled_trials)
        },
        proto.final_window,
    ));
    let with_spec = doc.experiment.contains("specificity");
    md.push_str(
        "| treatment | steps (mean ± sd) | optimum steps | reward (mean ± sd) | optimum reward | performance |",
    );
    md.push_str(if with_spec { " specificity |\n" } else { "\n" });
    md.push_str("|---|---|---|---|---|---|");
    md.push_str(if with_spec { "---|\n" } else { "\n" });
    for c in &doc.cells {
        let point = c.point.as_ref().map(|p| p.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", "));
        let (fin, opt) = (&c.final_figures, &c.optimum);
        md.push_str(&format!(
            "| {} | {} ± {} | {} | {} ± {} | {} | {} |",
            point.filter(|p| !p.is_empty()).unwrap_or_else(|| c.problem.clone()),
            fmt(finite(fin.steps_mean), 2),
            fmt(finite(fin.steps_sd), 2),
            fmt(finite(opt.steps), 3),
            fmt(finite(fin.reward_mean), 1),
            fmt(finite(fin.reward_sd), 1),
            fmt(finite(opt.reward), 1),
            fmt(finite(fin.performance), 3),
        ));
        if with_spec {
            md.push_str(&format!(" {} ± {} |", fmt(c.specificity.overall, 3), fmt(c.specificity.overall_sd, 3)));
        }
        md.push('\n');
    }
    if !doc.ttests.is_empty() {
        md.push_str("\nWelch two-tailed t-tests at 95% over the per-run figures:\n\n");
        md.push_str(&ttest_table(&doc.ttests));
    }
    md
}
