//! The arena section of `docs/reproduction.md`, from run folders.
//!
//! [`report_section`] reads the `summary.json` of each run folder given (an `arena-compare`
//! folder stands for its `tcs-two/` and `xtcs-two/` sub-folders), copies a picture of a
//! learned trajectory (the `learned_path.svg` of xtcs-two, else of the first X-TCS folder,
//! else of the first folder that has one) to `<docs_dir>/img/arena-<name>-learned.svg`, and
//! returns the Markdown of [`report_section_from_summaries`]: an overview table, a table per
//! experiment with the measured figures beside the computed optimum, the t-tests of
//! [`super::comparisons`], and the picture.
use super::compare::{comparisons, tests_markdown};
use super::folder::fmt_opt;
use super::metrics::FINAL_WINDOW;
use super::summary::PenSummary;
use crate::experiment::LabError;
use crate::out::write_atomic;
use crate::summary::Summary;
use serde::Deserialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn read_value(dir: &Path) -> Result<Value, LabError> {
    let p = dir.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(|e| LabError::Other(format!("cannot read {}: {e}", p.display())))?;
    serde_json::from_str(&text).map_err(|e| LabError::Other(format!("{}: {e}", p.display())))
}

/// A preset's summary as typed, or an error naming what does not read.
fn pen_summary(v: &Value, what: &dyn std::fmt::Display) -> Result<PenSummary, LabError> {
    PenSummary::deserialize(v).map_err(|e| LabError::Other(format!("{what}: not a pen summary: {e}")))
}

fn read_summary(dir: &Path) -> Result<PenSummary, LabError> {
    pen_summary(&read_value(dir)?, &dir.join("summary.json").display())
}

/// Reads the run folders, saves the trajectory picture under `<docs_dir>/img/` and returns
/// the Markdown section (image path relative to `docs_dir`).
pub fn report_section(run_dirs: &[PathBuf], docs_dir: &Path) -> Result<String, LabError> {
    let mut found: Vec<(PathBuf, PenSummary)> = Vec::new();
    for d in run_dirs {
        let v = read_value(d)?;
        if v["experiment"] == "arena-compare" {
            for sub in ["tcs-two", "xtcs-two"] {
                found.push((d.join(sub), read_summary(&d.join(sub))?));
            }
        } else {
            found.push((d.clone(), pen_summary(&v, &d.join("summary.json").display())?));
        }
    }
    let has_pic = |(d, _): &&(PathBuf, PenSummary)| d.join("learned_path.svg").is_file();
    let pick = found
        .iter()
        .filter(has_pic)
        .find(|(_, s)| s.experiment == "xtcs-two")
        .or_else(|| found.iter().filter(has_pic).find(|(_, s)| s.system == "xtcs"))
        .or_else(|| found.iter().find(has_pic));
    let mut picture = None;
    if let Some((dir, s)) = pick {
        let name = &s.experiment;
        let rel = format!("img/arena-{name}-learned.svg");
        let src = dir.join("learned_path.svg");
        let bytes = std::fs::read(&src).map_err(|e| LabError::Other(format!("cannot read {}: {e}", src.display())))?;
        write_atomic(&docs_dir.join(&rel), &bytes)?;
        picture = Some((rel, name.to_string()));
    }
    let summaries: Vec<PenSummary> = found.into_iter().map(|(_, s)| s).collect();
    Ok(report_section_from_summaries(&summaries, picture.as_ref().map(|(r, n)| (r.as_str(), n.as_str()))))
}

/// One row of the section's overview table.
fn overview_row(v: &PenSummary) -> String {
    let f = &v.final_figures.figures;
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {} / {} | {}–{} | {} | {} ± {} | {} | {} | {} | {} | {} |\n",
        v.experiment,
        v.system,
        v.runs,
        v.params["trials"],
        fmt_opt(f.success_pct_all, 1),
        fmt_opt(f.success_pct_explore, 1),
        fmt_opt(f.success_pct_exploit, 1),
        fmt_opt(f.time_to_goal_explore_s, 1),
        fmt_opt(f.time_to_goal_exploit_s, 1),
        fmt_opt(Some(f.optimal_band_s[0]), 1),
        fmt_opt(Some(f.optimal_band_s[1]), 1),
        fmt_opt(f.failure_success_ratio, 2),
        fmt_opt(f.failure_success_ratio_run_mean, 2),
        fmt_opt(f.failure_success_ratio_run_se, 2),
        fmt_opt(f.actions_mean, 1),
        fmt_opt(f.actions_to_goal_mean, 1),
        fmt_opt(Some(v.pen.lamp_ratio_at_home), 2),
        fmt_opt(Some(v.wall_s), 1),
        fmt_opt(v.sim_to_wall, 0),
    )
}

/// The Markdown section from `summary.json` documents; `picture` = (path relative to the
/// document, experiment name) of the learned-trajectory image.
pub fn report_section_from_summaries(summaries: &[PenSummary], picture: Option<(&str, &str)>) -> String {
    let mut s = String::from("## Robot arena\n\n");
    s.push_str(&format!(
        "The simulated pen of arena.md, in one process per run (`lcsbot lab run NAME`). Figures are over the last {FINAL_WINDOW} trials of each series (all trials whatever their kind, explore, exploit), per run, then the mean over runs; TCS has on-line (explore) trials only. Time to goal is the mean over successful trials; the failure-to-success ratio divides failures by successes with the divisor floored at 1; the run ratio is failures over successes across each whole run, mean ± standard error over the runs that had a success; actions to goal count the trials that reached a goal tile. The optimal band is computed from the model (straight drive from the nearest and farthest home starts, plus the monitor latency).\n\n"
    ));
    s.push_str("| experiment | system | runs | trials | success % all | explore | exploit | time to goal explore / exploit, s | optimal band, s | failure/success | run ratio ± se | actions | actions to goal | lamp/ambient at home | wall s | sim/wall |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for v in summaries {
        s.push_str(&overview_row(v));
    }
    s.push('\n');
    for v in summaries {
        let body = super::summary_markdown(v);
        // Demote the folder summary's title to a sub-heading of this section.
        s.push_str(&format!("### {}", body.strip_prefix("# ").unwrap_or(&body)));
        s.push('\n');
    }
    let by = |n: &str| summaries.iter().find(|v| v.experiment == n);
    let tests = comparisons(by("tcs-two"), by("xtcs-two"));
    if !tests.is_empty() {
        s.push_str("### Comparisons (two-tailed Welch t-tests, 95%)\n\n");
        s.push_str(&tests_markdown(&tests));
        s.push('\n');
    }
    if let Some((rel, name)) = picture {
        s.push_str(&format!(
            "### A learned trajectory\n\nPer run of {name}, the latest captured trial that succeeded, else its last (circle = start, disc = end):\n\n![{name}: learned paths]({rel})\n"
        ));
    }
    s
}

/// The final-figures table of one summary, without its title line.
fn table_of(summary: &PenSummary) -> String {
    let md = super::summary_markdown(summary);
    md.split_once("\n\n").map(|(_, rest)| rest.to_string()).unwrap_or(md)
}

/// A sentence placing the measured time to goal against the optimal band.
pub fn band_verdict(summary: &PenSummary) -> String {
    let f = &summary.final_figures.figures;
    let finite = |x: f64| if x.is_finite() { x } else { f64::NAN };
    let (lo, hi) = (finite(f.optimal_band_s[0]), finite(f.optimal_band_s[1]));
    let mut parts = Vec::new();
    for (t, what) in [(f.time_to_goal_exploit_s, "exploit"), (f.time_to_goal_explore_s, "explore")] {
        if let Some(t) = t.filter(|t| t.is_finite()) {
            let place = if t < lo {
                "below the band (the band assumes the monitor's full latency range; a shorter time means an early report)"
            } else if t <= hi {
                "within the band"
            } else {
                "above the band"
            };
            parts.push(format!("{what} trials reach the correct goal in {t:.1} s on average, {place}"));
        }
    }
    if parts.is_empty() {
        return format!("No successful trial in the final windows; the optimal band is {lo:.1}–{hi:.1} s.\n");
    }
    format!("Against the optimal band {lo:.1}–{hi:.1} s: {}.\n", parts.join("; "))
}

/// The learned-trajectory picture of a run folder as Markdown. The image is copied to
/// `docs/img/arena-<name>-learned.svg` and referenced as `img/…` when a `docs` folder
/// exists in the working directory (the report is built from the repository root);
/// otherwise the run folder's own file is referenced.
fn picture_md(run_dir: &Path, name: &str) -> String {
    let src = run_dir.join("learned_path.svg");
    if !src.is_file() {
        return String::new();
    }
    let docs = Path::new("docs");
    let rel = format!("img/arena-{name}-learned.svg");
    let target =
        if docs.is_dir() && std::fs::read(&src).map(|b| write_atomic(&docs.join(&rel), &b).is_ok()).unwrap_or(false) {
            rel
        } else {
            src.display().to_string()
        };
    format!("Per run of {name}, the latest captured trial that succeeded, else its last (circle = start, disc = end):\n\n![{name}: learned paths]({target})\n")
}

/// Renders an arena experiment's [`crate::RunReport`] for `lcsbot lab report`: the final figures
/// beside the optimum and the band verdict; for `arena-compare`, the t-tests, both
/// experiments' tables and the learned trajectory of xtcs-two. A summary that does not read
/// as the pen's says so in its place.
pub fn render(rep: &crate::RunReport) -> String {
    let p = match &rep.summary {
        Summary::Pen(p) => p,
        Summary::Compare(c) => return render_compare(rep, &c.tests),
        other => return not_the_pens(rep, other),
    };
    format!("{}\n{}", table_of(p), band_verdict(p))
}

/// What a pen renderer says of a summary of another kind.
fn not_the_pens(rep: &crate::RunReport, s: &Summary) -> String {
    format!("(the summary of {} is not the pen's: it reads as `{}`)\n", rep.out_dir.display(), s.kind())
}

/// `arena-compare`'s report: the tests, both presets' tables (from their run folders) and
/// the learned trajectory of xtcs-two.
fn render_compare(rep: &crate::RunReport, tests: &[super::summary::PenTest]) -> String {
    {
        let mut md = String::from("Two-tailed Welch t-tests at 95%, runs paired by seed:\n\n");
        md.push_str(&tests_markdown(tests));
        for name in ["tcs-two", "xtcs-two"] {
            let sub = rep.out_dir.join(name);
            if let Ok(v) = read_summary(&sub) {
                md.push_str(&format!("\n#### {name}\n\n{}\n{}", table_of(&v), band_verdict(&v)));
            }
        }
        md.push('\n');
        md.push_str(&picture_md(&rep.out_dir.join("xtcs-two"), "xtcs-two"));
        md
    }
}

/// Renders `arena-sensitivity`'s report: its table (or that the summary does not read).
fn render_sensitivity(rep: &crate::RunReport) -> String {
    match &rep.summary {
        Summary::Sensitivity(s) => super::sensitivity::table(&s.rows),
        other => not_the_pens(rep, other),
    }
}

/// The arena section for `lcsbot lab report` (`lab::report::build`): `arena-compare`
/// (tcs-two and xtcs-two on the same seeds, with the t-tests and the picture), then the
/// other arena rows. Its comparisons live in `arena-compare`, so the section lists none.
pub fn report_sections() -> Vec<crate::report::Section> {
    let entry = |name: &str, note: &str| crate::report::Entry { experiment: name.into(), note: note.into(), render };
    let mut entries = vec![
        entry(
            "arena-compare",
            "X-TCS (xtcs-two) against TCS (tcs-two) on the same seeds, and X-TCS's explore against exploit trials.",
        ),
        crate::report::Entry {
            experiment: "arena-sensitivity".into(),
            note: "How the results move with the choices the study leaves open: turn model, lamp-to-ambient ratio, \
                   sampling rate, exploit learning, action time-out (one factor at a time from the defaults, 5 runs each)."
                .into(),
            render: render_sensitivity,
        },
        entry("tcs-one", "TCS, one objective: drive to the black tile."),
        entry("xtcs-one", "X-TCS, one objective."),
        entry(
            "xtcs-one@params=thesis-table",
            "X-TCS, one objective, with the study's printed table (nu = 0.1, F_I = 10).",
        ),
        entry(
            "xtcs-two@params=thesis-table",
            "X-TCS, two objectives, with the study's printed table (nu = 0.1, F_I = 10).",
        ),
        entry("tcs-two-long", "TCS, two objectives, five times longer, slower discounting."),
        entry(
            "tcs-two-long@trials=200",
            "TCS, two objectives at N = 2000, sigma = 0.05, eta = 0.1 over 200 trials (the study's longer single runs).",
        ),
    ];
    for task in ["one", "two"] {
        for k in [3, 5, 9] {
            let name = format!("qlearn-grid-{k}-{task}");
            let note = format!(
                "Tabular Q-learning on a fixed grid of {k} bins per LDR: what an a priori discretisation costs."
            );
            entries.push(crate::report::Entry { experiment: name, note, render });
        }
    }
    vec![crate::report::Section {
        title: "Robot arena (simulated pen)".into(),
        intro: format!(
            "The simulated pen of arena.md, one process per run. Figures are over the last {FINAL_WINDOW} trials of each series (all trials whatever their kind, explore, exploit), per run, then the mean over runs; TCS has on-line (explore) trials only, so its exploit figures are empty. Time to goal is the mean over successful trials; the failure-to-success ratio divides failures by successes with the divisor floored at 1; the run ratio is failures over successes across each whole run, mean ± standard error over the runs that had a success; actions to goal count the trials that reached a goal tile. The optimal band is computed from the model (straight drive from the nearest and farthest home starts, plus the monitor latency)."
        ),
        entries,
        comparisons: vec![],
    }]
}
