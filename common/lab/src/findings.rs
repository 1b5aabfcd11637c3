//! The study beside lcsbot: every result the study reports (`docs/study-findings.toml`), the
//! measurement of lcsbot that answers it, and a verdict computed by one rule ([`RULE`]).
//!
//! A [`Finding`] names the study's figure or claim, its place in the text, and the report
//! entry, treatment and summary key that measure it. [`judge`] looks each finding up in the
//! finished report entries (a [`Results`]), once per reading of the study the report holds
//! (the defaults, `params=thesis-table`, `params=xcs-c-1.1`), and returns a [`Judgement`]
//! per finding and reading. No verdict is typed by hand: the findings file holds only the
//! study's side.
//!
//! ```
//! use lab::findings::{judge, parse, Results, Verdict};
//! let file = r#"
//! [[finding]]
//! id = "woods1-steps"
//! chapter = 2
//! place = "2.5, Figure 2-4"
//! line = 440
//! claim = "about 1.7 steps"
//! kind = "value"
//! experiment = "zcs-woods1-bull"
//! metric = "final.steps_mean"
//! study = 1.7
//! "#;
//! let findings = parse(file, "findings.toml").unwrap();
//! let mut results = Results::default();
//! results.insert("zcs-woods1-bull", serde_json::json!({"final": {"steps_mean": 1.72}}));
//! let j = judge(&findings, &results);
//! assert_eq!(j[0].verdict, Verdict::Reproduced); // 1.7 against 1.7 ± 5%
//! ```

use std::collections::BTreeMap;
use std::fmt;

use serde::Deserialize;
use serde_json::Value;

use crate::experiment::LabError;
use crate::stats::{mean, welch};

/// Relative tolerance of a figure the study gives without a spread: the report's own mark
/// for "at the optimum" (within 5%).
pub const VALUE_TOLERANCE: f64 = 0.05;

/// Relative tolerance of a time course the study gives without a spread: its times (trials
/// to the optimum, cover events stopping) are read off plots of windowed curves and quoted
/// to one or two significant figures ("~4500 trials").
pub const TIME_TOLERANCE: f64 = 0.25;

/// How many standard errors make the study's spread when it gives a standard error: the
/// two-sided 95% interval of its mean (the level of every test in the study).
pub const SE_WIDTH: f64 = 1.96;

/// Significance level of every effect, two-tailed (the study's t-tests are at 95%).
pub const ALPHA: f64 = 0.05;

/// The verdict rule, printed at the top of the report before any table. It states exactly
/// what [`judge`] computes.
pub const RULE: &str = "### The verdict rule\n\n\
Fixed before the comparison was run and the same for every finding (`common/lab/src/findings.rs`); each \
finding of the study (`docs/study-findings.toml`: its place in the text, its figure or claim, the lcsbot \
entry, treatment and key that measure it) gets one of four verdicts per reading:\n\n\
- **An optimum claim** (the study says a treatment is, or is not, optimal): *reproduced* when lcsbot's \
treatment is (is not) at the optimum by this report's mark (final steps within 5% of the optimal steps and \
reward at least 95% of the optimal reward; in the pen, time to goal inside the computed optimal band and at \
least 95% of the trials to the correct goal); for a claim of optimality, *direction only* when one of the \
two halves holds; otherwise *not reproduced*.\n\
- **A figure** (the study's mean): *reproduced* when lcsbot's mean, rounded to the decimals the study \
prints, lies within the study's spread: its standard deviation where it gives one, 1.96 standard errors \
where it gives a standard error, its stated band where it gives a band, else 5% of the figure (25% for a \
time course, which the study reads off its plots; a time course that no run of lcsbot's reaches is not \
reproduced). Where the finding names a reference (the optimum, or \
chance), *direction only* when lcsbot lies outside the spread but on the same side of the reference as the \
study. Otherwise *not reproduced*.\n\
- **An effect** between two treatments: lcsbot's Welch two-tailed t-test over the per-run figures at 95%. \
Where the study reports a significant difference (or states a direction without a test), *reproduced* when \
lcsbot's difference has the same sign and is significant, *direction only* when it has the same sign but is \
not significant, *not reproduced* when the sign is the other or there is no difference. Where the study \
reports no significant difference, *reproduced* when lcsbot's is not significant either, else *not \
reproduced*. A test without spread in either sample is not significant.\n\
- **A best region** (where a sweep is best): *reproduced* when lcsbot's best treatment lies in the region \
the study names, else *not reproduced*.\n\
- A claim for several treatments at once (a selector naming more than one) takes the worst verdict of them.\n\
- *Not run*: lcsbot has no entry, treatment or key for it in this report.\n\n\
A finding on the edge of a line takes the stricter verdict; the rule is not loosened after a comparison.\n\n";

/// What kind of result a finding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The study says a treatment reaches (or misses) the optimum.
    Optimum,
    /// A figure: a mean, with or without its spread, or a band.
    Value,
    /// A difference between two treatments.
    Effect,
    /// Where a sweep is best.
    Best,
    /// A figure of the course of learning (trials to the optimum, the last cover event).
    TimeCourse,
}

/// The direction of an effect, `a` against `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum Direction {
    /// a is below b.
    #[serde(rename = "a<b")]
    Below,
    /// a is above b.
    #[serde(rename = "a>b")]
    Above,
    /// No difference.
    #[serde(rename = "none")]
    None,
}

/// Which end of a metric is best.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    /// The largest value is best.
    Max,
    /// The smallest value is best.
    Min,
}

/// A reference value: a number, or a dotted path into the cell (`optimum.steps`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Reference {
    /// A stated number.
    Number(f64),
    /// A key of the cell's summary.
    Path(String),
}

/// One side of an effect.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Side {
    /// The report entry (default: the finding's experiment).
    #[serde(default)]
    pub experiment: Option<String>,
    /// The treatment selector.
    #[serde(default)]
    pub cell: Option<String>,
    /// The per-run key on this side (default: the finding's `per_run`).
    #[serde(default)]
    pub per_run: Option<String>,
}

/// One result of the study and the measurement that answers it (see the findings file's
/// header for the fields).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Finding {
    pub id: String,
    pub chapter: u8,
    pub place: String,
    pub line: usize,
    pub claim: String,
    pub kind: Kind,
    pub experiment: String,
    #[serde(default)]
    pub cell: Option<String>,
    #[serde(default)]
    pub readings: Option<Vec<String>>,
    #[serde(default)]
    pub note: Option<String>,
    #[serde(default)]
    pub expect: Option<bool>,
    #[serde(default)]
    pub metric: Option<String>,
    #[serde(default)]
    pub study: Option<f64>,
    #[serde(default)]
    pub sd: Option<f64>,
    #[serde(default)]
    pub se: Option<f64>,
    #[serde(default)]
    pub n: Option<u32>,
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    #[serde(default)]
    pub tolerance: Option<f64>,
    #[serde(default)]
    pub reference: Option<Reference>,
    #[serde(default)]
    pub a: Option<Side>,
    #[serde(default)]
    pub b: Option<Side>,
    #[serde(default)]
    pub per_run: Option<String>,
    #[serde(default)]
    pub direction: Option<Direction>,
    #[serde(default)]
    pub significant: Option<bool>,
    #[serde(default)]
    pub study_t: Option<f64>,
    #[serde(default)]
    pub order: Option<Order>,
    #[serde(default)]
    pub best: Option<Vec<String>>,
    #[serde(default)]
    pub among: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    finding: Vec<Finding>,
}

/// The readings of the study a report can hold: (name, entry-label suffix).
pub const READINGS: &[(&str, &str)] =
    &[("defaults", ""), ("thesis-table", "@params=thesis-table"), ("xcs-c-1.1", "@params=xcs-c-1.1")];

/// Parses a findings file; `origin` names it in errors. Checks every finding has the fields
/// its kind needs, ids are unique, and readings are known.
pub fn parse(text: &str, origin: &str) -> Result<Vec<Finding>, LabError> {
    let f: File = toml::from_str(text).map_err(|e| LabError::Other(format!("{origin}: {e}")))?;
    let mut seen = std::collections::BTreeSet::new();
    for x in &f.finding {
        let bad = |why: &str| LabError::Other(format!("{origin}: finding {:?}: {why}", x.id));
        if !seen.insert(x.id.clone()) {
            return Err(bad("the id is used twice"));
        }
        let need = |v: bool, what: &str| if v { Ok(()) } else { Err(bad(what)) };
        match x.kind {
            Kind::Optimum => need(x.expect.is_some(), "an optimum finding needs `expect`")?,
            Kind::Value | Kind::TimeCourse => {
                need(x.metric.is_some(), "needs `metric`")?;
                need(x.study.is_some() || x.range.is_some(), "needs `study` or `range`")?;
            }
            Kind::Effect => {
                need(x.a.is_some() && x.b.is_some(), "an effect needs `a` and `b`")?;
                need(x.direction.is_some(), "an effect needs `direction`")?;
                let per_run = |s: &Option<Side>| s.as_ref().and_then(|s| s.per_run.clone()).or(x.per_run.clone());
                need(per_run(&x.a).is_some() && per_run(&x.b).is_some(), "an effect needs `per_run`")?;
            }
            Kind::Best => {
                need(x.metric.is_some() && x.order.is_some(), "a best finding needs `metric` and `order`")?;
                need(x.best.as_ref().is_some_and(|b| !b.is_empty()), "a best finding needs `best`")?;
            }
        }
        for r in x.readings.iter().flatten() {
            if !READINGS.iter().any(|(n, _)| n == r) {
                return Err(bad(&format!("unknown reading {r:?} (known: defaults, thesis-table, xcs-c-1.1)")));
            }
        }
    }
    Ok(f.finding)
}

/// Reads and parses a findings file.
pub fn load(path: &std::path::Path) -> Result<Vec<Finding>, LabError> {
    let text = std::fs::read_to_string(path).map_err(|e| LabError::Other(format!("{}: {e}", path.display())))?;
    parse(&text, &path.display().to_string())
}

/// The finished report entries a judgement reads: entry label → its `summary`.
#[derive(Clone, Debug, Default)]
pub struct Results {
    entries: BTreeMap<String, Value>,
}

impl Results {
    /// Adds the summary of the entry labelled `label`.
    pub fn insert(&mut self, label: &str, summary: Value) {
        self.entries.insert(label.to_string(), summary);
    }
    /// The summary of `label`, if the report holds it.
    pub fn get(&self, label: &str) -> Option<&Value> {
        self.entries.get(label)
    }
}

/// A verdict (see [`RULE`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    /// The study's result holds in lcsbot.
    Reproduced,
    /// The sign agrees, the size or the significance does not.
    DirectionOnly,
    /// lcsbot's result disagrees.
    NotReproduced,
    /// lcsbot has no measurement of it in this report.
    NotRun,
}

impl Verdict {
    /// Every verdict, in the order the report counts them.
    pub const ALL: [Verdict; 4] =
        [Verdict::Reproduced, Verdict::DirectionOnly, Verdict::NotReproduced, Verdict::NotRun];
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Reproduced => "reproduced",
            Verdict::DirectionOnly => "direction only",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotRun => "not run",
        })
    }
}

/// The verdict on one finding in one reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Judgement {
    /// The finding's id.
    pub id: String,
    /// The reading (`defaults`, `thesis-table`, `xcs-c-1.1`).
    pub reading: String,
    /// The study's side, in words and figures.
    pub study: String,
    /// lcsbot's side, in words and figures (why, when not run).
    pub lcsbot: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// Follows a dotted path (`final.steps_mean`) into `v`.
pub fn path<'a>(v: &'a Value, dotted: &str) -> Option<&'a Value> {
    dotted.split('.').try_fold(v, |v, k| match v {
        Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => v.get(k),
    })
}

/// Whether a cell's `point` matches a selector `k=v,k=v` (every key listed must match;
/// values compare as text, or as numbers where both are numbers).
pub fn matches(cell: &Value, selector: &str) -> bool {
    selector.split(',').map(str::trim).filter(|s| !s.is_empty()).all(|kv| {
        let Some((k, want)) = kv.split_once('=') else { return false };
        let Some(have) = cell["point"].get(k.trim()) else { return false };
        let have = have.as_str().map(str::to_string).unwrap_or_else(|| have.to_string());
        let want = want.trim();
        have == want || matches!((have.parse::<f64>(), want.parse::<f64>()), (Ok(a), Ok(b)) if a == b)
    })
}

/// A cell's treatment as `key=value` pairs joined by `sep` (empty for a single treatment).
pub fn point_text(cell: &Value, sep: &str) -> String {
    cell["point"]
        .as_object()
        .map(|p| p.iter().map(|(k, v)| format!("{k}={}", v.as_str().unwrap_or(""))).collect::<Vec<_>>().join(sep))
        .unwrap_or_default()
}

/// The cells of an entry's summary: its `cells`, or the summary itself.
pub fn cells_of(summary: &Value) -> Vec<&Value> {
    match summary["cells"].as_array() {
        Some(c) => c.iter().collect(),
        None => vec![summary],
    }
}

/// The one cell of `summary` that `selector` names (`None`: the summary's only cell).
///
/// An entry that holds several systems side by side instead of cells (`arena-compare`:
/// `final.tcs-two`, `final.xtcs-two`, ...) takes the selector `system=NAME`: the cell is that
/// system's view, every object of the summary that has a `NAME` key narrowed to it (and each
/// per-run element likewise).
pub fn cell(summary: &Value, selector: Option<&str>) -> Result<Value, String> {
    let sel = selector.map(str::trim).filter(|s| !s.is_empty());
    if let (None, Some(system)) = (summary["cells"].as_array(), sel.and_then(|s| s.strip_prefix("system="))) {
        return system_view(summary, system.trim());
    }
    let cs = cells_of(summary);
    match sel {
        None if cs.len() == 1 => Ok(cs[0].clone()),
        None => Err(format!("{} treatments and no cell named", cs.len())),
        Some(sel) => {
            let hit: Vec<&Value> = cs.into_iter().filter(|c| matches(c, sel)).collect();
            match hit.len() {
                1 => Ok(hit[0].clone()),
                0 => Err(format!("no treatment {sel}")),
                k => Err(format!("{k} treatments match {sel}")),
            }
        }
    }
}

fn system_view(summary: &Value, system: &str) -> Result<Value, String> {
    let Some(obj) = summary.as_object() else { return Err("the entry is not an object".into()) };
    let mut view = serde_json::Map::new();
    for (k, v) in obj {
        if let Some(x) = v.get(system) {
            view.insert(k.clone(), x.clone());
        }
    }
    if view.is_empty() {
        return Err(format!("no system {system} in the entry"));
    }
    if let Some(runs) = summary["per_run"].as_array() {
        view.insert("per_run".into(), Value::Array(runs.iter().filter_map(|r| r.get(system).cloned()).collect()));
    }
    Ok(Value::Object(view))
}

fn number(v: &Value, dotted: &str) -> Result<f64, String> {
    path(v, dotted).and_then(Value::as_f64).ok_or_else(|| format!("no figure `{dotted}`"))
}

/// Decimals the study prints for `x` (its shortest representation).
fn decimals(x: f64) -> usize {
    let s = format!("{x}");
    s.split_once('.').map(|(_, d)| d.len()).unwrap_or(0)
}

fn round_to(x: f64, d: usize) -> f64 {
    let p = 10f64.powi(d as i32);
    (x * p).round() / p
}

/// A figure for the table: the study's decimals plus one, at least two significant digits.
fn show(x: f64, study_decimals: usize) -> String {
    let d = if x.abs() >= 100.0 { study_decimals.min(1) } else { (study_decimals + 1).max(2) };
    format!("{x:.d$}")
}

fn bool_word(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// Judges every finding in every reading the report holds for it (see [`RULE`]): a finding
/// with no entry in any reading is judged once, `not run`, in its first reading.
pub fn judge(findings: &[Finding], results: &Results) -> Vec<Judgement> {
    let mut out = vec![];
    for f in findings {
        let wanted: Vec<&(&str, &str)> =
            READINGS.iter().filter(|(n, _)| f.readings.as_ref().is_none_or(|r| r.iter().any(|x| x == n))).collect();
        for (i, (name, suffix)) in wanted.iter().enumerate() {
            let present = results.get(&format!("{}{suffix}", f.experiment)).is_some();
            // The first reading asked for is always judged (not run, if absent); the others
            // only where the report holds them.
            if !present && i > 0 {
                continue;
            }
            let study = study_text(f);
            let (lcsbot, verdict) = match judge_one(f, suffix, results) {
                Ok(x) => x,
                Err(why) => (why, Verdict::NotRun),
            };
            out.push(Judgement { id: f.id.clone(), reading: name.to_string(), study, lcsbot, verdict });
        }
    }
    out
}

/// The study's side of a finding, in words.
fn study_text(f: &Finding) -> String {
    match f.kind {
        Kind::Optimum => (if f.expect == Some(true) { "optimal" } else { "not optimal" }).to_string(),
        Kind::Value | Kind::TimeCourse => {
            let spread = match (f.sd, f.se, f.range) {
                (_, _, Some([lo, hi])) => format!("{lo} to {hi}"),
                (Some(sd), _, _) => format!("{} ± {sd} (sd)", f.study.unwrap_or(f64::NAN)),
                (None, Some(se), _) => format!("{} ± {se} (se)", f.study.unwrap_or(f64::NAN)),
                (None, None, None) => format!("{}", f.study.unwrap_or(f64::NAN)),
            };
            match f.n {
                Some(n) => format!("{spread}, n = {n}"),
                None => spread,
            }
        }
        Kind::Effect => {
            let d = match f.direction {
                Some(Direction::Below) => "a < b",
                Some(Direction::Above) => "a > b",
                _ => "no difference",
            };
            let s = match f.significant {
                Some(true) => ", significant",
                Some(false) => ", not significant",
                None => " (no test)",
            };
            let t = f.study_t.map(|t| format!(", t = {t}")).unwrap_or_default();
            format!("{d}{s}{t}")
        }
        Kind::Best => format!("best in {}", f.best.as_deref().unwrap_or_default().join(" / ")),
    }
}

fn label(experiment: &str, suffix: &str) -> String {
    format!("{experiment}{suffix}")
}

fn entry<'a>(results: &'a Results, experiment: &str, suffix: &str) -> Result<&'a Value, String> {
    let l = label(experiment, suffix);
    results.get(&l).ok_or_else(|| format!("no entry `{l}` in this report"))
}

fn judge_one(f: &Finding, suffix: &str, results: &Results) -> Result<(String, Verdict), String> {
    match f.kind {
        Kind::Optimum => optimum(f, entry(results, &f.experiment, suffix)?),
        Kind::Value | Kind::TimeCourse => {
            let summary = entry(results, &f.experiment, suffix)?;
            let sel = f.cell.as_deref().unwrap_or("");
            let many: Vec<&Value> = cells_of(summary).into_iter().filter(|c| matches(c, sel)).collect();
            if summary["cells"].is_array() && many.len() > 1 {
                // A claim for every treatment the selector names: the worst verdict stands.
                let each = many.iter().map(|c| value(f, c)).collect::<Result<Vec<_>, _>>()?;
                let worst = each.iter().map(|(_, v)| *v).max().unwrap_or(Verdict::NotRun);
                let within = each.iter().filter(|(_, v)| *v == Verdict::Reproduced).count();
                let figures: Vec<&str> = each.iter().map(|(t, _)| t.split(' ').next().unwrap_or("")).collect();
                let text = format!("{within} of {} treatments within: {}", each.len(), figures.join(", "));
                return Ok((text, worst));
            }
            value(f, &cell(summary, f.cell.as_deref())?)
        }
        Kind::Effect => effect(f, suffix, results),
        Kind::Best => best(f, entry(results, &f.experiment, suffix)?),
    }
}

/// The two halves of the optimum mark of a cell, with the figures that decide them: the
/// grid's (steps within 5% of the optimal steps; reward at least 95% of the optimal reward)
/// or, for a pen experiment, its counterpart (time to goal inside the computed optimal band;
/// at least 95% of the trials to the correct goal).
fn halves(c: &Value) -> Result<(bool, bool, String), String> {
    if path(c, "final.success_pct_all").is_some() {
        let success = number(c, "final.success_pct_all")?;
        let time = number(c, "final.time_to_goal_exploit_s").or_else(|_| number(c, "final.time_to_goal_explore_s"))?;
        let (lo, hi) = (number(c, "final.optimal_band_s.0")?, number(c, "final.optimal_band_s.1")?);
        let text = format!("success {success:.0}%, time to goal {time:.1} s (optimal band {lo:.1}-{hi:.1} s)");
        return Ok((time >= lo && time <= hi, success >= 95.0, text));
    }
    let (s, r) = (number(c, "final.steps_mean")?, number(c, "final.reward_mean")?);
    let (so, ro) = (number(c, "optimum.steps")?, number(c, "optimum.reward")?);
    let text = format!("steps {s:.2} (optimum {so:.3}), reward {r:.1} (optimum {ro:.1})");
    Ok(((s - so).abs() <= 0.05 * so, r >= 0.95 * ro, text))
}

fn optimum(f: &Finding, summary: &Value) -> Result<(String, Verdict), String> {
    if f.cell.as_deref().map(str::trim) == Some("*") {
        let cs = cells_of(summary);
        let mut at = 0;
        for c in &cs {
            let (a, b, _) = halves(c)?;
            at += usize::from(a && b);
        }
        let v = match f.expect {
            Some(true) if at == cs.len() => Verdict::Reproduced,
            Some(false) if at == 0 => Verdict::Reproduced,
            _ => Verdict::NotReproduced,
        };
        return Ok((format!("{at} of {} treatments at the optimum", cs.len()), v));
    }
    let (a, b, text) = halves(&cell(summary, f.cell.as_deref())?)?;
    let text = format!("{text}: {}", if a && b { "at the optimum" } else { "not at the optimum" });
    let v = match (f.expect, a, b) {
        (Some(true), true, true) | (Some(false), false, _) | (Some(false), _, false) => Verdict::Reproduced,
        (Some(true), true, false) | (Some(true), false, true) => Verdict::DirectionOnly,
        _ => Verdict::NotReproduced,
    };
    Ok((text, v))
}

fn value(f: &Finding, c: &Value) -> Result<(String, Verdict), String> {
    let metric = f.metric.as_deref().unwrap_or_default();
    if f.kind == Kind::TimeCourse && path(c, metric).is_some_and(Value::is_null) {
        // Measured, and never: no run reached the mark the time course counts to.
        return Ok((format!("never: no run reaches the mark (`{metric}` is null)"), Verdict::NotReproduced));
    }
    let m = number(c, metric)?;
    let default_tol = if f.kind == Kind::TimeCourse { TIME_TOLERANCE } else { VALUE_TOLERANCE };
    let (lo, hi, d) = match (f.range, f.study) {
        (Some([lo, hi]), _) => (lo, hi, decimals(lo).max(decimals(hi))),
        (None, Some(s)) => {
            let spread = match (f.sd, f.se) {
                (Some(sd), _) => sd,
                (None, Some(se)) => SE_WIDTH * se,
                (None, None) => f.tolerance.unwrap_or(default_tol) * s.abs(),
            };
            (s - spread, s + spread, decimals(s).max(f.sd.or(f.se).map(decimals).unwrap_or(0)))
        }
        (None, None) => return Err("no study figure".into()),
    };
    let mr = round_to(m, d);
    let eps = 1e-9 * (1.0 + mr.abs());
    let text = format!("{} (`{metric}`)", show(m, d));
    if mr >= lo - eps && mr <= hi + eps {
        return Ok((text, Verdict::Reproduced));
    }
    let reference = match &f.reference {
        Some(Reference::Number(x)) => Some(*x),
        Some(Reference::Path(p)) => Some(number(c, p)?),
        None => None,
    };
    let centre = f.study.unwrap_or((lo + hi) / 2.0);
    let v = match reference {
        Some(r) if (centre - r).signum() == (m - r).signum() && m != r && centre != r => Verdict::DirectionOnly,
        _ => Verdict::NotReproduced,
    };
    let text = match reference {
        Some(r) => format!("{text}; reference {}", show(r, d)),
        None => text,
    };
    Ok((text, v))
}

fn effect(f: &Finding, suffix: &str, results: &Results) -> Result<(String, Verdict), String> {
    let side = |s: &Option<Side>| -> Result<Vec<f64>, String> {
        let s = s.as_ref().ok_or("no side")?;
        let exp = s.experiment.as_deref().unwrap_or(&f.experiment);
        let summary = entry(results, exp, suffix)?;
        let c = cell(summary, s.cell.as_deref())?;
        let key = s.per_run.as_deref().or(f.per_run.as_deref()).ok_or("no per_run key")?;
        let runs = c["per_run"].as_array().ok_or_else(|| "no per-run figures".to_string())?;
        let xs: Vec<f64> = runs.iter().filter_map(|r| path(r, key).and_then(Value::as_f64)).collect();
        if xs.is_empty() {
            return Err(format!("no per-run figure `{key}`"));
        }
        Ok(xs)
    };
    let (xa, xb) = (side(&f.a)?, side(&f.b)?);
    let (ma, mb) = (mean(&xa), mean(&xb));
    let test = welch(&xa, &xb, ALPHA);
    let significant = test.is_some_and(|t| t.significant);
    let sign = (ma - mb).partial_cmp(&0.0).map(|o| o as i8).unwrap_or(0);
    let text = match test {
        Some(t) => format!(
            "a {} vs b {}, t = {:.2}, p = {:.3}, significant: {}",
            show(ma, 2),
            show(mb, 2),
            t.t,
            t.p,
            bool_word(significant)
        ),
        None => format!("a {} vs b {}, no spread: no test", show(ma, 2), show(mb, 2)),
    };
    let want: i8 = match f.direction {
        Some(Direction::Below) => -1,
        Some(Direction::Above) => 1,
        _ => 0,
    };
    let v = if want == 0 || f.significant == Some(false) {
        if significant {
            Verdict::NotReproduced
        } else {
            Verdict::Reproduced
        }
    } else if sign == want && significant {
        Verdict::Reproduced
    } else if sign == want {
        Verdict::DirectionOnly
    } else {
        Verdict::NotReproduced
    };
    Ok((text, v))
}

fn best(f: &Finding, summary: &Value) -> Result<(String, Verdict), String> {
    let metric = f.metric.as_deref().unwrap_or_default();
    let among = f.among.as_deref().unwrap_or("");
    let mut top: Option<(&Value, f64)> = None;
    for c in cells_of(summary).into_iter().filter(|c| matches(c, among)) {
        let x = number(c, metric)?;
        let better = match (top, f.order) {
            (None, _) => true,
            (Some((_, y)), Some(Order::Min)) => x < y,
            (Some((_, y)), _) => x > y,
        };
        if better {
            top = Some((c, x));
        }
    }
    let (c, x) = top.ok_or_else(|| format!("no treatment {among}"))?;
    let point = point_text(c, ",");
    let inside = f.best.iter().flatten().any(|sel| matches(c, sel));
    let v = if inside { Verdict::Reproduced } else { Verdict::NotReproduced };
    Ok((format!("best {point} ({} `{metric}`)", show(x, 2)), v))
}

/// The counts of each verdict in `reading`: one line of the report.
pub fn count_line(judged: &[Judgement], reading: &str) -> String {
    let of: Vec<&Judgement> = judged.iter().filter(|j| j.reading == reading).collect();
    let parts: Vec<String> =
        Verdict::ALL.iter().map(|v| format!("{} {v}", of.iter().filter(|j| j.verdict == *v).count())).collect();
    format!("{} findings in the {reading} reading: {}", of.len(), parts.join(", "))
}

fn cell_text(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The section "The study beside lcsbot": the counts, then one row per finding and reading.
pub fn section(findings: &[Finding], judged: &[Judgement]) -> String {
    let mut md = String::from("## The study beside lcsbot\n\n");
    md.push_str(
        "Every result the study reports in chapters 2-5 (`docs/study-findings.toml`), beside lcsbot's \
         measurement of it and the verdict of the rule above, computed from this report's entries. \"Line\" is \
         the line of the study's text (`thesis.txt`); a and b of an effect are the finding's two treatments.\n\n",
    );
    for (r, _) in READINGS {
        if judged.iter().any(|j| j.reading == *r) {
            md.push_str(&format!("- {}\n", count_line(judged, r)));
        }
    }
    md.push_str("\n| finding | place (line) | the study | lcsbot | reading | verdict |\n|---|---|---|---|---|---|\n");
    for j in judged {
        let Some(f) = findings.iter().find(|f| f.id == j.id) else { continue };
        let what = match (&f.cell, f.kind) {
            (Some(c), _) if c.trim() != "*" => format!("`{}` {}", f.experiment, c),
            (_, Kind::Effect) => {
                let s = |s: &Option<Side>| {
                    let s = s.clone().unwrap_or(Side { experiment: None, cell: None, per_run: None });
                    format!("{} {}", s.experiment.unwrap_or_else(|| f.experiment.clone()), s.cell.unwrap_or_default())
                        .trim()
                        .to_string()
                };
                format!("a: `{}`, b: `{}`", s(&f.a), s(&f.b))
            }
            _ => format!("`{}`", f.experiment),
        };
        md.push_str(&format!(
            "| **{}**: {} ({}) | {} ({}) | {} | {} | {} | {} |\n",
            f.id,
            cell_text(&f.claim),
            cell_text(&what),
            cell_text(&f.place),
            f.line,
            cell_text(&j.study),
            cell_text(&j.lcsbot),
            j.reading,
            j.verdict
        ));
    }
    let notes: Vec<&Finding> = findings.iter().filter(|f| f.note.is_some()).collect();
    if !notes.is_empty() {
        md.push_str("\nWhere lcsbot's measurement differs from the study's:\n\n");
        for f in notes {
            md.push_str(&format!("- **{}**: {}\n", f.id, f.note.as_deref().unwrap_or_default()));
        }
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn one(toml_body: &str) -> Finding {
        let text = format!(
            "[[finding]]\nid = \"x\"\nchapter = 4\nplace = \"4.4\"\nline = 1\nclaim = \"c\"\nexperiment = \"e\"\n{toml_body}"
        );
        parse(&text, "t").unwrap().remove(0)
    }

    fn results(summary: Value) -> Results {
        let mut r = Results::default();
        r.insert("e", summary);
        r
    }

    fn verdict(f: &Finding, r: &Results) -> Verdict {
        judge(std::slice::from_ref(f), r)[0].verdict
    }

    #[test]
    fn a_figure_is_reproduced_inside_the_spread_and_not_outside() {
        let f = one("kind = \"value\"\nmetric = \"final.steps_mean\"\nstudy = 1.76\nsd = 0.03");
        assert_eq!(verdict(&f, &results(json!({"final": {"steps_mean": 1.789}}))), Verdict::Reproduced);
        assert_eq!(verdict(&f, &results(json!({"final": {"steps_mean": 1.80}}))), Verdict::NotReproduced);
        // A standard error counts 1.96 times.
        let f = one("kind = \"value\"\nmetric = \"m\"\nstudy = 0.155\nse = 0.033");
        assert_eq!(verdict(&f, &results(json!({"m": 0.2}))), Verdict::Reproduced);
        assert_eq!(verdict(&f, &results(json!({"m": 0.23}))), Verdict::NotReproduced);
    }

    #[test]
    fn a_figure_beside_a_reference_can_agree_in_direction_only() {
        let f = one("kind = \"value\"\nmetric = \"final.steps_mean\"\nstudy = 4.8\nreference = \"optimum.steps\"");
        let r = |s: f64| results(json!({"final": {"steps_mean": s}, "optimum": {"steps": 4.45}}));
        assert_eq!(verdict(&f, &r(4.9)), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r(9.0)), Verdict::DirectionOnly);
        assert_eq!(verdict(&f, &r(4.2)), Verdict::NotReproduced);
    }

    #[test]
    fn an_effect_needs_the_sign_and_the_significance() {
        let f = one("kind = \"effect\"\nper_run = \"steps\"\ndirection = \"a<b\"\nsignificant = true\n\
             a = { cell = \"explore=roulette\" }\nb = { cell = \"explore=random\" }");
        let r = |a: [f64; 3], b: [f64; 3]| {
            let runs = |x: [f64; 3]| x.iter().map(|s| json!({"steps": s})).collect::<Vec<_>>();
            results(json!({"cells": [
                {"point": {"explore": "roulette"}, "per_run": runs(a)},
                {"point": {"explore": "random"}, "per_run": runs(b)},
            ]}))
        };
        assert_eq!(verdict(&f, &r([1.0, 1.1, 1.2], [2.0, 2.1, 2.2])), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r([1.0, 2.1, 1.2], [2.0, 1.1, 2.2])), Verdict::DirectionOnly);
        assert_eq!(verdict(&f, &r([2.0, 2.1, 2.2], [1.0, 1.1, 1.2])), Verdict::NotReproduced);
        // The study's "no significant difference".
        let g = one("kind = \"effect\"\nper_run = \"steps\"\ndirection = \"none\"\nsignificant = false\n\
             a = { cell = \"explore=roulette\" }\nb = { cell = \"explore=random\" }");
        assert_eq!(verdict(&g, &r([1.0, 2.1, 1.2], [2.0, 1.1, 2.2])), Verdict::Reproduced);
        assert_eq!(verdict(&g, &r([1.0, 1.1, 1.2], [2.0, 2.1, 2.2])), Verdict::NotReproduced);
    }

    #[test]
    fn an_optimum_claim_reads_both_halves_of_the_mark() {
        let f = one("kind = \"optimum\"\nexpect = true");
        let r = |s: f64, rw: f64| {
            results(
                json!({"final": {"steps_mean": s, "reward_mean": rw}, "optimum": {"steps": 1.688, "reward": 1000.0}}),
            )
        };
        assert_eq!(verdict(&f, &r(1.72, 1000.0)), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r(1.9, 1000.0)), Verdict::DirectionOnly);
        assert_eq!(verdict(&f, &r(1.9, 900.0)), Verdict::NotReproduced);
        let g = one("kind = \"optimum\"\nexpect = false");
        assert_eq!(verdict(&g, &r(1.9, 1000.0)), Verdict::Reproduced);
        assert_eq!(verdict(&g, &r(1.72, 1000.0)), Verdict::NotReproduced);
    }

    #[test]
    fn a_missing_entry_or_key_is_not_run_and_other_readings_are_judged_where_present() {
        let f = one("kind = \"value\"\nmetric = \"final.nothing\"\nstudy = 1.0");
        assert_eq!(verdict(&f, &Results::default()), Verdict::NotRun);
        let mut r = results(json!({"final": {}}));
        assert_eq!(verdict(&f, &r), Verdict::NotRun);
        r.insert("e@params=thesis-table", json!({"final": {"nothing": 1.0}}));
        let j = judge(std::slice::from_ref(&f), &r);
        assert_eq!(j.len(), 2);
        assert_eq!((j[1].reading.as_str(), j[1].verdict), ("thesis-table", Verdict::Reproduced));
        assert!(count_line(&j, "defaults").contains("1 not run"), "{}", count_line(&j, "defaults"));
    }

    #[test]
    fn a_system_of_a_side_by_side_entry_is_a_cell_and_the_pen_has_its_own_mark() {
        let f = one("kind = \"optimum\"\nexpect = false\ncell = \"system=tcs-two\"");
        let pen = |success: f64, time: f64| {
            json!({"success_pct_all": success, "time_to_goal_exploit_s": null,
            "time_to_goal_explore_s": time, "optimal_band_s": [5.7, 8.5]})
        };
        let r = |tcs: Value| {
            results(json!({"final": {"tcs-two": tcs, "xtcs-two": pen(100.0, 7.0)},
                           "per_run": [{"seed": 0, "tcs-two": {"s": 1.0}}]}))
        };
        assert_eq!(verdict(&f, &r(pen(24.0, 13.0))), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r(pen(96.0, 7.0))), Verdict::NotReproduced);
        let g = one("kind = \"optimum\"\nexpect = true\ncell = \"system=xtcs-two\"");
        assert_eq!(verdict(&g, &r(pen(24.0, 13.0))), Verdict::Reproduced);
        let both = r(pen(24.0, 13.0));
        let summary = both.get("e").unwrap();
        let view = cell(summary, Some("system=tcs-two")).unwrap();
        assert_eq!(view["per_run"], json!([{"s": 1.0}]));
        assert!(cell(summary, Some("system=nope")).is_err());
    }

    #[test]
    fn a_claim_for_every_treatment_takes_the_worst_verdict() {
        let f = one("kind = \"time-course\"\nmetric = \"t\"\nrange = [0.0, 2000.0]\ncell = \"p=1\"");
        let r = |a: f64, b: f64| {
            results(json!({"cells": [
                {"point": {"p": "1", "n": "200"}, "t": a},
                {"point": {"p": "1", "n": "400"}, "t": b},
                {"point": {"p": "2", "n": "400"}, "t": 9999.0},
            ]}))
        };
        assert_eq!(verdict(&f, &r(1500.0, 1900.0)), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r(1500.0, 2500.0)), Verdict::NotReproduced);
    }

    #[test]
    fn a_time_course_never_reached_is_not_reproduced_and_a_missing_one_not_run() {
        let f = one("kind = \"time-course\"\nmetric = \"time_course.t\"\nstudy = 20.0");
        assert_eq!(verdict(&f, &results(json!({"time_course": {"t": null}}))), Verdict::NotReproduced);
        assert_eq!(verdict(&f, &results(json!({"time_course": {}}))), Verdict::NotRun);
        assert_eq!(verdict(&f, &results(json!({"time_course": {"t": 22.0}}))), Verdict::Reproduced);
    }

    #[test]
    fn a_best_region_is_checked_against_the_best_cell() {
        let f = one("kind = \"best\"\nmetric = \"final.performance\"\norder = \"max\"\nbest = [\"gamma=0.05\"]");
        let r = |a: f64, b: f64| {
            results(json!({"cells": [
                {"point": {"gamma": "0.05"}, "final": {"performance": a}},
                {"point": {"gamma": "0.71"}, "final": {"performance": b}},
            ]}))
        };
        assert_eq!(verdict(&f, &r(0.9, 0.5)), Verdict::Reproduced);
        assert_eq!(verdict(&f, &r(0.4, 0.5)), Verdict::NotReproduced);
    }

    #[test]
    fn a_malformed_finding_is_refused_by_name() {
        let text = "[[finding]]\nid = \"y\"\nchapter = 4\nplace = \"p\"\nline = 1\nclaim = \"c\"\nexperiment = \"e\"\nkind = \"effect\"\n";
        let e = parse(text, "f.toml").unwrap_err().to_string();
        assert!(e.contains("f.toml") && e.contains("\"y\"") && e.contains("`a` and `b`"), "{e}");
        let e = parse("[[finding]]\nid = 3\n", "f.toml").unwrap_err().to_string();
        assert!(e.contains("f.toml"), "{e}");
    }
}
