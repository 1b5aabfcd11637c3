//! The run folder of an arena experiment, written from the results alone.
//!
//! [`write_run_folder`] depends only on its arguments, so the in-process lab and a process
//! graph's run write the same folder: the learner service, which does not depend on the lab,
//! ends its run with an [`arena::FinishedRun`] in `run.json`, and `lcsbot run` writes the
//! folder from it ([`write_finished_run`]), adding `lockstep_skips`, `abandoned_trials` and
//! (with group recovery) `group_recovery` to `summary.json`:
//!
//! | file | content |
//! |---|---|
//! | `params.json` | the exact [`RigExperiment`] used |
//! | `trials.csv` | one row per trial: run, seed, trial, mode, energy, goal, success, time to goal, actions, return-home time, reward, start time |
//! | `success.svg` | windowed success % of the all, explore and exploit series |
//! | `failure_success.svg` | windowed failure-to-success ratio, same series |
//! | `actions.svg` | windowed actions per trial, same series, over all trials and over the trials that reached a goal |
//! | `time_to_goal_{all,explore,exploit}.svg` | windowed time to goal by goal tile, with the optimal band (two lines) |
//! | `paths/run-<seed>.svg` | the pen with the robot's path for the captured trials of that run |
//! | `learned_path.svg` | per run, the latest captured trial that succeeded, else its last captured trial (what was learned) |
//! | `summary.json` | `experiment`, `system`, `task`, `runs`, `seeds`, `params`, `per_run`, `wall_s`, `sim_time_s`, `sim_to_wall`, `final`, `series_final`, `windows`, `pen`, `files` |
//! | `summary.md` | the final figures as a Markdown table ([`summary_markdown`]) |
//!
//! `final.action_ends` (and `per_run[i].action_ends`) say why the actions ended, as mean
//! counts per trial by cause over the last 20 trials, with the share of offered samples
//! that left an interval of \[A\] ([`metrics::action_end_means`]); `action_ends_whole_run`
//! the same over every trial.
//!
//! `pen` states the light and the turns of the runs: `lamp_intensity_cd`, `ambient_lux`,
//! `lamp_lux_at_home`, `lamp_ratio_at_home` ([`arena::PhysicsConfig::lamp_ratio_at_home`]),
//! `turn` and `sample_hz`.
//!
//! Plots of an empty series (TCS's exploit series) are not written. Definitions of the
//! figures: [`super::metrics`].
use super::metrics::{self, Curve, Kind, SeriesFigures, FINAL_WINDOW};
use super::summary::{GroupRecoveries, Pen, PenFinal, PenRun, PenSummary, SeriesMean, SeriesMeans, Windows};
use super::timecourse;
use super::{system_label, task_name};
use crate::experiment::LabError;
use crate::out::{Csv, RunFolder};
use crate::plot::{line_plot, HLine, Series};
pub(crate) use crate::summary::to_value;
use arena::{ArenaTrial, FinishedRun, RigExperiment, RunResult, Task};
use serde_json::Value;
use std::path::Path;

/// The columns of `trials.csv`.
pub const CSV_HEADER: &[&str] = &[
    "run",
    "seed",
    "trial",
    "mode",
    "energy",
    "goal",
    "success",
    "time_to_goal_s",
    "actions",
    "return_home_s",
    "reward",
    "start_s",
];

fn trial_row(run: usize, seed: u64, r: &ArenaTrial) -> Vec<String> {
    vec![
        run.to_string(),
        seed.to_string(),
        r.trial.to_string(),
        if r.explore { "explore" } else { "exploit" }.to_string(),
        format!("{:.4}", r.energy),
        r.goal.map(|g| g.name()).unwrap_or("none").to_string(),
        u8::from(r.success).to_string(),
        r.time_to_goal_s.map(|t| format!("{t:.3}")).unwrap_or_default(),
        r.actions.to_string(),
        format!("{:.3}", r.return_home_s),
        format!("{:.3}", r.reward),
        format!("{:.3}", r.start_s),
    ]
}

/// `trials.csv` of `results` (run = position in `results`).
pub fn trials_csv(results: &[RunResult]) -> String {
    let mut csv = Csv::new(CSV_HEADER);
    for (i, res) in results.iter().enumerate() {
        for r in &res.trials {
            csv.row(trial_row(i, res.seed, r));
        }
    }
    csv.as_str().to_string()
}

fn series_label(kind: Kind, w: usize) -> String {
    format!("{} ({w}-trial window)", kind.name())
}

/// The goal tiles of a task, by name.
fn goals(task: Task) -> &'static [&'static str] {
    match task {
        Task::One => &["black"],
        Task::Two => &["black", "white"],
    }
}

fn kinds_present(results: &[RunResult]) -> Vec<Kind> {
    Kind::EACH.into_iter().filter(|k| results.iter().any(|r| r.trials.iter().any(|t| k.includes(t)))).collect()
}

fn plot_curves(
    title: &str,
    y_label: &str,
    curves: &[(String, Curve)],
    hlines: &[HLine<'_>],
) -> Result<String, LabError> {
    let series: Vec<Series<'_>> = curves
        .iter()
        .filter(|(_, c)| !c.is_empty())
        .map(|(l, c)| Series { label: l, x: &c.x, band: &c.band })
        .collect();
    Ok(line_plot(title, "trial", y_label, &series, hlines)?)
}

fn trajectory_label(res: &RunResult, trial: u32) -> String {
    match res.trials.iter().find(|t| t.trial == trial) {
        Some(r) => format!(
            "seed {} trial {} {}{}: {}",
            res.seed,
            trial,
            if r.explore { "explore" } else { "exploit" },
            if res.task == Task::Two { format!(" e={:.2}", r.energy) } else { String::new() },
            match (r.goal, r.time_to_goal_s) {
                (Some(g), Some(t)) => format!("{} {:.1} s{}", g.name(), t, if r.success { "" } else { " (wrong)" }),
                _ => "timeout".to_string(),
            }
        ),
        None => format!("seed {} trial {trial}", res.seed),
    }
}

/// Writes the run folder of `results` (runs of `cfg`) into `out_dir` and returns the
/// `summary.json` document. `wall_s` is the wall time the runs took.
pub fn write_run_folder(
    out_dir: &Path,
    experiment_name: &str,
    cfg: &RigExperiment,
    results: &[RunResult],
    wall_s: f64,
) -> Result<PenSummary, LabError> {
    write_folder(out_dir, experiment_name, cfg, results, wall_s, None)
}

/// Writes the run folder of a process graph's run into `dir` from the learner's
/// [`FinishedRun`] there (`run.json`), `lockstep_skips` and `abandoned_trials` included, and
/// `recoveries` (a graph with `[run] group_recovery`: the launcher's count), and returns the
/// `summary.json` document.
pub fn write_finished_run(dir: &Path, recoveries: Option<GroupRecoveries>) -> Result<PenSummary, LabError> {
    let path = dir.join(FinishedRun::FILE);
    let text =
        std::fs::read_to_string(&path).map_err(|e| LabError::Other(format!("reading {}: {e}", path.display())))?;
    let run: FinishedRun =
        serde_json::from_str(&text).map_err(|e| LabError::Other(format!("{}: decoding: {e}", path.display())))?;
    let results = std::slice::from_ref(&run.result);
    write_folder(dir, &run.experiment, &run.cfg, results, run.wall_s, Some((&run, recoveries)))
}

/// `graph`: a process graph's run, whose summary also says `lockstep_skips` (in lockstep:
/// the rounds that went on without every answer, the arena stepping on without the learner
/// or the motor driver, the learner without the tile monitor; 0 means the run's trials are
/// the ones the in-process run gives, anything else that they are not) and
/// `abandoned_trials` (trials the learner abandoned on missing samples, run again). The
/// lab's runs (`None`) leave both out.
fn write_folder(
    out_dir: &Path,
    experiment_name: &str,
    cfg: &RigExperiment,
    results: &[RunResult],
    wall_s: f64,
    graph: Option<(&FinishedRun, Option<GroupRecoveries>)>,
) -> Result<PenSummary, LabError> {
    let mut folder = RunFolder::new(out_dir);
    let params = serde_json::to_value(cfg).map_err(|e| LabError::Other(format!("params to JSON: {e}")))?;
    folder.put_json("params.json", &params)?;
    folder.put("trials.csv", &trials_csv(results))?;
    put_curves(&mut folder, experiment_name, cfg, results)?;
    put_paths(&mut folder, experiment_name, results)?;
    let mut summary = summary_doc(experiment_name, cfg, results, params, wall_s);
    if let Some((run, recoveries)) = graph {
        summary.lockstep_skips = run.lockstep_skips;
        summary.abandoned_trials = Some(run.abandoned_trials);
        summary.group_recovery = recoveries;
    }
    folder.finish_with(&mut summary, |s, files| s.files = files, summary_markdown)?;
    Ok(summary)
}

/// The plots of the windowed curves: success, failure-to-success ratio, actions, time to
/// goal by goal for each series present.
fn put_curves(
    folder: &mut RunFolder,
    experiment_name: &str,
    cfg: &RigExperiment,
    results: &[RunResult],
) -> Result<(), LabError> {
    let mut put = |name: &str, text: &str| folder.put(name, text);
    let band = {
        let (lo, hi) = arena::optimal_band(&cfg.sim);
        [lo, hi]
    };
    let w = metrics::success_window(cfg.system);
    let kinds = kinds_present(results);
    let who =
        format!("{experiment_name}: {}, {}, {} runs", system_label(cfg.system), task_name(cfg.task), results.len());

    let curves_of = |f: &dyn Fn(&[&ArenaTrial]) -> f64| -> Vec<(String, Curve)> {
        kinds.iter().map(|&k| (series_label(k, w), metrics::curve(results, k, w, f))).collect()
    };
    put(
        "success.svg",
        &plot_curves(&format!("Success % — {who}"), "success %", &curves_of(&metrics::success_pct), &[])?,
    )?;
    put(
        "failure_success.svg",
        &plot_curves(
            &format!("Failure-to-success ratio — {who}"),
            "failures / max(successes, 1)",
            &curves_of(&metrics::ratio),
            &[],
        )?,
    )?;
    put(
        "actions.svg",
        &plot_curves(
            &format!("Actions per trial — {who}"),
            "actions",
            &curves_of(&metrics::actions)
                .into_iter()
                .chain(curves_of(&metrics::actions_to_goal).into_iter().map(|(l, c)| (format!("{l}, goal reached"), c)))
                .collect::<Vec<_>>(),
            &[],
        )?,
    )?;
    let lo_label = format!("optimal band lo {:.2} s", band[0]);
    let hi_label = format!("optimal band hi {:.2} s", band[1]);
    let hl = [HLine { label: &lo_label, y: band[0] }, HLine { label: &hi_label, y: band[1] }];
    for &k in &kinds {
        let cs: Vec<(String, Curve)> = goals(cfg.task)
            .iter()
            .map(|g| (format!("{g} ({w}-trial window)"), metrics::curve(results, k, w, &metrics::time_to(g))))
            .collect();
        put(
            &format!("time_to_goal_{}.svg", k.name()),
            &plot_curves(&format!("Time to goal by goal, {} trials — {who}", k.name()), "time to goal, s", &cs, &hl)?,
        )?;
    }

    Ok(())
}

/// The pen with the captured paths of each run, and the learned path of every run.
fn put_paths(folder: &mut RunFolder, experiment_name: &str, results: &[RunResult]) -> Result<(), LabError> {
    let mut put = |name: &str, text: &str| folder.put(name, text);
    let mut last_paths = Vec::new();
    let mut last_labels = Vec::new();
    for res in results {
        if res.trajectories.is_empty() {
            continue;
        }
        let labels: Vec<String> = res.trajectories.iter().map(|t| trajectory_label(res, t.trial)).collect();
        let title = format!("{experiment_name}, seed {}: captured trials", res.seed);
        put(&format!("paths/run-{}.svg", res.seed), &arena::pen_svg(&title, &res.trajectories, &labels))?;
        // The latest captured trial that succeeded shows what was learned; else the last.
        let ok = |t: &&arena::Trajectory| res.trials.iter().any(|r| r.trial == t.trial && r.success);
        let pick = res.trajectories.iter().rev().find(ok).or(res.trajectories.last());
        if let Some(t) = pick {
            last_paths.push(t.clone());
            last_labels.push(trajectory_label(res, t.trial));
        }
    }
    if !last_paths.is_empty() {
        let title = format!("{experiment_name}: latest successful captured trial of each run (else its last)");
        put("learned_path.svg", &arena::pen_svg(&title, &last_paths, &last_labels))?;
    }

    Ok(())
}

/// The `summary.json` document (without `files`, which the folder adds).
fn summary_doc(
    experiment_name: &str,
    cfg: &RigExperiment,
    results: &[RunResult],
    params: Value,
    wall_s: f64,
) -> PenSummary {
    let band = {
        let (lo, hi) = arena::optimal_band(&cfg.sim);
        [lo, hi]
    };
    let finals: Vec<SeriesFigures> = results.iter().map(|r| metrics::series_figures(&r.trials, FINAL_WINDOW)).collect();
    let run_ratios: Vec<Option<f64>> = results.iter().map(|r| metrics::run_ratio(&r.trials)).collect();
    let courses: Vec<timecourse::RunCourse> =
        results.iter().map(|r| timecourse::of_run(&r.trials, cfg.protocol.timeout_s)).collect();
    let sim_time_s: f64 = results.iter().map(|r| r.sim_time_s).sum();
    let ends = |w: usize| {
        metrics::mean_action_ends(&results.iter().map(|r| metrics::action_end_means(r, w)).collect::<Vec<_>>())
    };
    PenSummary {
        experiment: experiment_name.to_string(),
        system: cfg.system.name().to_string(),
        task: cfg.task,
        runs: results.len(),
        seeds: results.iter().map(|r| r.seed).collect(),
        params,
        per_run: results.iter().zip(&finals).zip(&courses).map(|((r, f), c)| pen_run(r, f, c)).collect(),
        wall_s,
        sim_time_s,
        sim_to_wall: if wall_s > 0.0 { Some(sim_time_s / wall_s) } else { None },
        final_figures: PenFinal {
            figures: metrics::final_figures(&finals, &run_ratios, band),
            action_ends: ends(FINAL_WINDOW),
            action_ends_whole_run: ends(usize::MAX),
        },
        series_final: series_means(&finals),
        time_course: timecourse::over_runs(&courses),
        windows: Windows { final_window: FINAL_WINDOW, curves: metrics::success_window(cfg.system) },
        pen: pen_of(cfg),
        files: vec![],
        lockstep_skips: None,
        abandoned_trials: None,
        group_recovery: None,
    }
}

/// One run's entry of `per_run`.
fn pen_run(r: &RunResult, f: &SeriesFigures, c: &timecourse::RunCourse) -> PenRun {
    PenRun {
        seed: r.seed,
        trials: r.trials.len(),
        successes: r.trials.iter().filter(|t| t.success).count(),
        sim_time_s: r.sim_time_s,
        final_figures: *f,
        whole_run: metrics::series_figures(&r.trials, usize::MAX),
        failure_success_ratio_run: metrics::run_ratio(&r.trials),
        stats: r.stats,
        calibration: r.calibration,
        time_course: *c,
        action_ends: metrics::action_end_means(r, FINAL_WINDOW),
        action_ends_whole_run: metrics::action_end_means(r, usize::MAX),
    }
}

/// Per series, the means over runs of the runs' final figures.
fn series_means(finals: &[SeriesFigures]) -> SeriesMeans {
    let of = |k: Kind| {
        let m =
            |f: &dyn Fn(&metrics::Figures) -> Option<f64>| metrics::mean_defined(finals.iter().map(|s| f(s.get(k))));
        SeriesMean {
            success_pct: m(&|x| x.success_pct),
            time_to_goal_s: m(&|x| x.time_to_goal_s),
            failure_success_ratio: m(&|x| x.failure_success_ratio),
            actions_mean: m(&|x| x.actions_mean),
            actions_to_goal_mean: m(&|x| x.actions_to_goal_mean),
        }
    };
    SeriesMeans { all: of(Kind::All), explore: of(Kind::Explore), exploit: of(Kind::Exploit) }
}

/// The light and the turns of `cfg`.
fn pen_of(cfg: &RigExperiment) -> Pen {
    let physics = &cfg.sim.physics;
    Pen {
        lamp_intensity_cd: physics.lamp_intensity,
        ambient_lux: physics.ambient_lux,
        lamp_lux_at_home: physics.lamp_lux_at_home(),
        lamp_ratio_at_home: physics.lamp_ratio_at_home(),
        turn: physics.turn.name().to_string(),
        sample_hz: 1e9 / cfg.sim.sensors.period_ns.max(1) as f64,
    }
}

/// Formats an optional number of a JSON document (`—` for null).
pub fn fmt_num(v: Option<&Value>, digits: usize) -> String {
    fmt_opt(v.and_then(Value::as_f64), digits)
}

/// Formats an optional figure (`—` where undefined or not finite: null in the JSON).
pub fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    match x.filter(|x| x.is_finite()) {
        Some(x) => format!("{x:.digits$}"),
        None => "—".to_string(),
    }
}

/// The final figures of a `summary.json` document as a Markdown table.
pub fn summary_markdown(summary: &PenSummary) -> String {
    let f = &summary.final_figures.figures;
    let band = (fmt_opt(Some(f.optimal_band_s[0]), 2), fmt_opt(Some(f.optimal_band_s[1]), 2));
    let row = |label: &str, x: Option<f64>, digits: usize, optimum: &str| {
        format!("| {label} | {} | {optimum} |\n", fmt_opt(x, digits))
    };
    let band_txt = format!("{}–{}", band.0, band.1);
    let seeds: Vec<String> = summary.seeds.iter().map(u64::to_string).collect();
    let mut s = format!(
        "# {}\n\n{} runs (seeds {}), {} s wall, {} s simulated. Figures over the last {} trials of each series, mean over runs.\n\n",
        summary.experiment,
        summary.runs,
        seeds.join(","),
        fmt_opt(Some(summary.wall_s), 1),
        fmt_opt(Some(summary.sim_time_s), 0),
        FINAL_WINDOW,
    );
    let pen = &summary.pen;
    s.push_str(&format!(
        "Pen: lamp {} cd against {} lx ambient, lamp-to-ambient ratio {} at the home tile (centre LDR facing the lamp); turns: {}; sampling {} Hz.\n\n",
        fmt_opt(Some(pen.lamp_intensity_cd), 0),
        fmt_opt(Some(pen.ambient_lux), 1),
        fmt_opt(Some(pen.lamp_ratio_at_home), 2),
        pen.turn,
        fmt_opt(Some(pen.sample_hz), 1),
    ));
    s.push_str("| figure | measured | optimum |\n|---|---|---|\n");
    s.push_str(&row("success % (all trials)", f.success_pct_all, 1, "100"));
    s.push_str(&row("success % (explore)", f.success_pct_explore, 1, "100"));
    s.push_str(&row("success % (exploit)", f.success_pct_exploit, 1, "100"));
    s.push_str(&row("time to goal, explore, s", f.time_to_goal_explore_s, 2, &band_txt));
    s.push_str(&row("time to goal, exploit, s", f.time_to_goal_exploit_s, 2, &band_txt));
    s.push_str(&row("failure-to-success ratio", f.failure_success_ratio, 2, "0"));
    s.push_str(&row("actions per trial", f.actions_mean, 1, "—"));
    s.push_str(&row("actions per trial, goal reached", f.actions_to_goal_mean, 1, "—"));
    let none = f.failure_success_ratio_runs_without_success;
    s.push_str(&format!(
        "| failure-to-success ratio of the whole run, mean ± se over runs{} | {} ± {} | 0 |\n",
        if none > 0 { format!(" ({none} run(s) without a success left out)") } else { String::new() },
        fmt_opt(f.failure_success_ratio_run_mean, 2),
        fmt_opt(f.failure_success_ratio_run_se, 2),
    ));
    if let Some(r) = summary.group_recovery {
        s.push_str(&format!(
            "\nGroup recovery: the lockstep group restarted {} time(s) from its checkpoints, {} finished trial(s) run again (each in `recovery.json`).\n",
            r.recoveries, r.trials_replayed
        ));
    }
    s
}
