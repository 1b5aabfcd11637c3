//! Comparisons of experiments.md's arena section: X-TCS against TCS on the same seeds, and
//! explore against exploit trials for X-TCS, by two-tailed Welch t-tests at 95%.
//!
//! The tests read only `summary.json` documents (their `per_run[].final` figures, see
//! [`super::metrics`]), so they can be run on folders written earlier or by the process
//! graph. X-TCS against TCS pairs runs by seed (only seeds present in both count):
//! failure-to-success ratio, actions per trial and success % over the last 20 trials
//! whatever their kind, and the failure-to-success ratio of each whole run (runs without a
//! success, whose ratio is undefined, are left out with their pair). Explore against exploit (X-TCS alone): success %, failure-to-success
//! ratio and time to goal over the last 20 trials of each series.
//!
//! Each test is `{name, a_label, b_label, a, b, n_a, n_b, t, df, t_crit, p, significant}`
//! with `a`, `b` the two means; `t`, `df`, `t_crit`, `p` are null and `significant` false
//! when the test is undefined (a sample of fewer than two values, or no spread in either).
//!
//! [`CompareExperiment`] (`arena-compare`) runs `tcs-two` and `xtcs-two` on seeds `0..R`
//! (default 5, the runs of xtcs-two), writes both run folders under its own folder
//! (`tcs-two/`, `xtcs-two/`; each records the wall time of the whole comparison, since the
//! runs share the cores), and the tests in `compare.json` and `summary.json`.
use super::folder::{fmt_opt, to_value, write_run_folder};
use super::metrics::{Figures, Kind};
use super::summary::{CompareSummary, ComparedRun, PenSummary, PenTest};
use super::{check_runs, keys, ArenaExperiment};
use crate::experiment::{Experiment, LabError, RunOptions, RunReport};
use crate::out::write_atomic;
use crate::stats::welch;

/// Pretty JSON with a final newline, as the pen's documents are written.
pub(crate) fn json_text(v: &serde_json::Value) -> String {
    format!("{}\n", serde_json::to_string_pretty(v).unwrap_or_default())
}

/// Significance level of every test.
pub const ALPHA: f64 = 0.05;

/// One Welch test (see the module docs).
pub fn ttest(name: &str, a_label: &str, a: &[f64], b_label: &str, b: &[f64]) -> PenTest {
    let mean = |x: &[f64]| (!x.is_empty()).then(|| crate::stats::mean(x));
    PenTest {
        name: name.to_string(),
        a_label: a_label.to_string(),
        b_label: b_label.to_string(),
        a: mean(a),
        b: mean(b),
        n_a: a.len(),
        n_b: b.len(),
        test: crate::summary::Welch::of(welch(a, b, ALPHA).as_ref()),
    }
}

/// `(seed, figure(run))` of `per_run[].final.<series>` where the figure is defined.
pub fn per_run(summary: &PenSummary, series: Kind, figure: fn(&Figures) -> Option<f64>) -> Vec<(u64, f64)> {
    summary.per_run.iter().filter_map(|r| Some((r.seed, figure(r.final_figures.get(series))?))).collect()
}

/// The values of `a` and `b` whose seed is in both (runs paired by seed), in their order.
fn paired(a: &[(u64, f64)], b: &[(u64, f64)]) -> (Vec<f64>, Vec<f64>) {
    let keep = |x: &[(u64, f64)], other: &[(u64, f64)]| -> Vec<f64> {
        x.iter().filter(|(s, _)| other.iter().any(|(u, _)| u == s)).map(|p| p.1).collect()
    };
    (keep(a, b), keep(b, a))
}

/// A figure of a window, by name in the tests.
type Figure = (fn(&Figures) -> Option<f64>, &'static str);

/// The X-TCS against TCS tests (runs paired by seed) and, when `xtcs` is given, its
/// explore against exploit tests.
pub fn comparisons(tcs: Option<&PenSummary>, xtcs: Option<&PenSummary>) -> Vec<PenTest> {
    let mut out = Vec::new();
    if let (Some(t), Some(x)) = (tcs, xtcs) {
        let figures: [Figure; 3] = [
            (|f| f.failure_success_ratio, "failure-to-success ratio"),
            (|f| f.actions_mean, "actions per trial"),
            (|f| f.success_pct, "success % (all trials)"),
        ];
        for (figure, what) in figures {
            let (av, bv) = paired(&per_run(x, Kind::All, figure), &per_run(t, Kind::All, figure));
            out.push(ttest(&format!("X-TCS vs TCS: {what}, last 20 trials"), "X-TCS", &av, "TCS", &bv));
        }
        // arena.md: the failure-to-success ratio as one figure per run (failures over
        // successes across the whole run); runs without a success have none and are left out.
        let whole = |s: &PenSummary| -> Vec<(u64, f64)> {
            s.per_run.iter().filter_map(|r| Some((r.seed, r.failure_success_ratio_run?))).collect()
        };
        let (av, bv) = paired(&whole(x), &whole(t));
        out.push(ttest("X-TCS vs TCS: failure-to-success ratio of the whole run", "X-TCS", &av, "TCS", &bv));
    }
    if let Some(x) = xtcs {
        let figures: [Figure; 3] = [
            (|f| f.success_pct, "success %"),
            (|f| f.failure_success_ratio, "failure-to-success ratio"),
            (|f| f.time_to_goal_s, "time to goal, s"),
        ];
        for (figure, what) in figures {
            let a: Vec<f64> = per_run(x, Kind::Explore, figure).into_iter().map(|p| p.1).collect();
            let b: Vec<f64> = per_run(x, Kind::Exploit, figure).into_iter().map(|p| p.1).collect();
            out.push(ttest(
                &format!("X-TCS explore vs exploit: {what}, last 20 of each"),
                "explore",
                &a,
                "exploit",
                &b,
            ));
        }
    }
    out
}

/// The tests as a Markdown table.
pub fn tests_markdown(tests: &[PenTest]) -> String {
    let mut s = String::from("| test | a | mean a | b | mean b | t | df | t crit (95%) | p | significant |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for t in tests {
        s.push_str(&format!(
            "| {} | {} (n={}) | {} | {} (n={}) | {} | {} | {} | {} | {} | {} |\n",
            t.name,
            t.a_label,
            t.n_a,
            fmt_opt(t.a, 2),
            t.b_label,
            t.n_b,
            fmt_opt(t.b, 2),
            fmt_opt(t.test.t, 2),
            fmt_opt(t.test.df, 1),
            fmt_opt(t.test.t_crit, 2),
            fmt_opt(t.test.p, 3),
            match (t.test.significant, t.test.t.is_none()) {
                (_, true) => "undefined",
                (true, _) => "yes",
                _ => "no",
            }
        ));
    }
    s
}

/// `arena-compare`: tcs-two and xtcs-two on the same seeds, with the t-tests.
#[derive(Debug, Clone)]
pub struct CompareExperiment {
    tcs: ArenaExperiment,
    xtcs: ArenaExperiment,
}

impl CompareExperiment {
    /// The comparison of the `tcs-two` and `xtcs-two` presets (`None` if the arena lacks
    /// either).
    pub fn new() -> Option<Self> {
        Some(Self { tcs: ArenaExperiment::new("tcs-two")?, xtcs: ArenaExperiment::new("xtcs-two")? })
    }
}

impl Experiment for CompareExperiment {
    fn name(&self) -> &str {
        "arena-compare"
    }
    fn system(&self) -> &str {
        "xtcs"
    }
    fn results_version(&self) -> u32 {
        crate::report::PEN_RESULTS_VERSION
    }
    fn describe(&self) -> String {
        format!(
            "X-TCS (xtcs-two) against TCS (tcs-two) on the same seeds, Welch t-tests; explore vs exploit for X-TCS; {} runs each",
            self.xtcs.default_runs()
        )
    }
    /// Overrides apply to both configurations (a key must be valid for both systems), except
    /// `params`, a named parameter set of X-TCS, which applies to X-TCS alone.
    fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        let mut tcs = self.tcs.config().clone();
        let mut xtcs = self.xtcs.config().clone();
        for o in &crate::experiment::params_first(&opts.overrides) {
            // A named parameter set is X-TCS's (TCS has none): it applies to that side alone.
            if o.key != "params" {
                keys::apply(self.name(), &mut tcs, &o.key, &o.value)?;
            }
            keys::apply(self.name(), &mut xtcs, &o.key, &o.value)?;
        }
        let runs = check_runs(opts.runs.unwrap_or(self.xtcs.default_runs()))?;
        let t0 = std::time::Instant::now();
        let all = crate::runner::run_indexed(
            2 * runs,
            opts.threads,
            |i| if i < runs { arena::run(&tcs, i as u64) } else { arena::run(&xtcs, (i - runs) as u64) },
            opts.progress,
        );
        let wall_s = t0.elapsed().as_secs_f64();
        let mut results = Vec::with_capacity(all.len());
        for (i, r) in all.into_iter().enumerate() {
            results.push(r.map_err(|e| LabError::Other(format!("arena-compare job {i}: {e}")))?);
        }
        let (tr, xr) = results.split_at(runs);
        let ts = write_run_folder(&opts.out_dir.join("tcs-two"), "tcs-two", &tcs, tr, wall_s)?;
        let xs = write_run_folder(&opts.out_dir.join("xtcs-two"), "xtcs-two", &xtcs, xr, wall_s)?;
        let tests = comparisons(Some(&ts), Some(&xs));
        write_atomic(&opts.out_dir.join("compare.json"), json_text(&to_value(&tests)).as_bytes())?;
        let summary = CompareSummary {
            experiment: self.name().to_string(),
            system: "tcs,xtcs".to_string(),
            runs,
            seeds: (0..runs as u64).collect(),
            params: [("tcs-two".into(), ts.params.clone()), ("xtcs-two".into(), xs.params.clone())]
                .into_iter()
                .collect(),
            per_run: ts
                .per_run
                .iter()
                .zip(&xs.per_run)
                .zip(0..)
                .map(|((t, x), seed)| ComparedRun { seed, tcs: t.final_figures, xtcs: x.final_figures })
                .collect(),
            wall_s,
            final_figures: [
                ("tcs-two".into(), ts.final_figures.clone()),
                ("xtcs-two".into(), xs.final_figures.clone()),
            ]
            .into_iter()
            .collect(),
            time_course: [("tcs-two".into(), ts.time_course.clone()), ("xtcs-two".into(), xs.time_course.clone())]
                .into_iter()
                .collect(),
            tests,
        };
        let md = format!(
            "# arena-compare\n\n{runs} runs each (seeds 0..{runs}), {:.1} s wall.\n\n{}\n#{}\n#{}",
            wall_s,
            tests_markdown(&summary.tests),
            super::summary_markdown(&ts),
            super::summary_markdown(&xs)
        );
        crate::out::write_summary(&opts.out_dir, "summary.json", &summary, true, &md)?;
        let summary = crate::summary::Summary::Compare(Box::new(summary));
        Ok(RunReport { out_dir: opts.out_dir.clone(), summary_md: md, summary })
    }
}
