//! The reproduction report (`docs/reproduction.md`): every experiment run by name and
//! tabulated next to its optimum, section by section.
//!
//! A report is a list of [`Section`]s; each holds [`Entry`]s (an experiment name, a note, and
//! a [`Render`] function turning the experiment's [`RunReport`] into Markdown) and optional
//! cross-experiment [`Comparison`]s (Welch t-tests between two single-treatment experiments).
//! [`crate::grid::report_sections`] gives the grid-world part and [`crate::arena_exp::report_sections`]
//! the arena's, each with its own renderer; the caller passes the list to [`build`]. This
//! module imports none of them: it reads the typed summaries ([`crate::summary`],
//! [`crate::grid::summary`]) and the section modules depend on its [`Section`] and [`Entry`].
//!
//! Lengths: [`ReportOptions::scale`] is handed to every experiment as the override
//! `scale=F` (grid experiments multiply their trial counts by it; an experiment added later
//! should accept the same key), and `runs` as the run count. The report states the scale and
//! the lengths actually used, and the command that regenerates it.
//!
//! Resuming: every finished experiment leaves `report-entry.json` in its run folder (what
//! was asked: name, overrides, runs; and what came out). With [`ReportOptions::resume`] an
//! experiment whose folder holds an entry for exactly the same request is not run again, so
//! a report of several hours can be built over several sittings; the report says which
//! experiments it reused. An unreadable entry is run again, never trusted.
//!
//! The request also carries [`RESULTS_VERSION`], the version of what the experiments
//! measure: a change that alters any experiment's numbers (an algorithm, a preset, a map, a
//! reward rule) bumps it, and every entry of an older version is run again. A change that
//! only makes the code faster keeps it, and must be checked to leave the per-trial records
//! byte-identical.
//!
//! Entries can also be kept outside the (machine-local) runs folder: with
//! [`ReportOptions::cache`] every finished entry is copied to `<cache>/<label>.json`, and a
//! resumed report looks there first. `docs/reproduction-cache/` is that folder for the
//! committed report, so a report longer than one sitting carries over between machines.
//! Entries are written as compact JSON, one line each.
//!
//! Scheduling: the entries not reused run over [`ReportOptions::threads`] workers, longest
//! expected first (an entry's expected time is the wall time its cache file or run folder
//! recorded last, whatever was asked then; an entry with none is expected at the mean of
//! the others), each worker taking the next entry as it frees, so two long entries no
//! longer end up last. With at least as many entries as threads each entry's runs go on one
//! thread (fewer entries share the threads out).
//! The order decides only when an entry runs, never what it computes; the report lists the
//! entries in its own order. Progress is reported per entry, named with its place in the
//! queue and its expected time. A report that ran every entry (none reused) states its
//! wall time in its header and, with a cache, records it in [`REPORT_WALL_FILE`], so that
//! a later report of the same request that reuses the entries quotes it.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::Value;

use crate::experiment::{find, Experiment, LabError, Override, RunOptions, RunReport};
use crate::grid::summary::{at_optimum, ttest_entry, ttest_table};
use crate::summary::Summary;

/// Turns one experiment's report into Markdown.
pub type Render = fn(&RunReport) -> String;

/// One experiment of a section.
#[derive(Clone)]
pub struct Entry {
    /// Catalogue name, optionally followed by overrides for this entry alone:
    /// `xcs-woods1@nu=5@trials=100` runs `xcs-woods1` with `nu=5` and `trials=100` (the
    /// whole string names the heading and the run folder).
    pub experiment: String,
    /// A sentence of context printed under the heading (what the row of the study asks).
    pub note: String,
    /// How to render its result.
    pub render: Render,
}

impl Entry {
    /// The heading and folder name (the whole `experiment` string).
    pub fn label(&self) -> String {
        self.experiment.clone()
    }
    /// The catalogue name (before any `@`).
    pub fn name(&self) -> &str {
        self.experiment.split('@').next().unwrap_or("")
    }
    /// The entry's own overrides (after the name).
    pub fn overrides(&self) -> Result<Vec<Override>, LabError> {
        self.experiment.split('@').skip(1).map(str::parse).collect()
    }
}

/// A Welch t-test between two single-treatment experiments, over their per-run figures.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// First experiment.
    pub a: String,
    /// Second experiment.
    pub b: String,
    /// What the comparison shows.
    pub what: String,
}

/// A section of the report.
#[derive(Clone)]
pub struct Section {
    /// Heading.
    pub title: String,
    /// Text under the heading.
    pub intro: String,
    /// The experiments, in order.
    pub entries: Vec<Entry>,
    /// Cross-experiment t-tests printed at the end of the section.
    pub comparisons: Vec<Comparison>,
}

/// How to build a report.
pub struct ReportOptions<'a> {
    /// Runs per treatment (`None`: each preset's).
    pub runs: Option<usize>,
    /// Length multiplier for every experiment (1 = the default lengths).
    pub scale: f64,
    /// Per-experiment multipliers that replace `scale`: a name matches an entry's whole label
    /// (`xcs-n-sweep@nu=5`, that entry alone) or its catalogue name (`xcs-n-sweep`, every
    /// entry of that experiment without a label of its own here).
    pub scale_for: Vec<(String, f64)>,
    /// Folder for the run folders (one sub-folder per experiment).
    pub runs_dir: PathBuf,
    /// Worker threads.
    pub threads: usize,
    /// Called with (experiment, finished, total) as runs finish.
    pub progress: &'a (dyn Fn(&str, usize, usize) + Sync),
    /// The command line that produced the report (printed in it).
    pub command: String,
    /// Reuse the results of experiments already run with the same request (see the module
    /// docs).
    pub resume: bool,
    /// A folder that keeps a copy of every finished entry as `<label>.json`, read first when
    /// resuming (see the module docs).
    pub cache: Option<PathBuf>,
    /// A folder of hand-written notes kept across regenerations: `overview.md` goes after
    /// the overview, `<section>.md` (the section title in lower case, every run of other
    /// characters than letters and digits a `-`) at the end of that section. Their figures
    /// are placeholders filled from the entries ([`crate::notes`]).
    pub notes: Option<PathBuf>,
    /// The study's findings (`docs/study-findings.toml`): when given, the report opens with
    /// the verdict rule and counts and holds the section "The study beside lcsbot"
    /// ([`crate::findings`]).
    pub findings: Option<PathBuf>,
}

/// The file name stem of a section's notes: `"XCS in the grid worlds"` → `xcs-in-the-grid-worlds`.
pub fn notes_slug(title: &str) -> String {
    let mut out = String::new();
    for c in title.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') && !out.is_empty() {
            out.push('-');
        }
    }
    out.trim_end_matches('-').to_string()
}

/// The notes file `name` of `opts.notes` with its placeholders filled ([`crate::notes`]),
/// with a blank line after it, or nothing.
fn notes(opts: &ReportOptions<'_>, name: &str, cx: &crate::notes::Context<'_>) -> Result<String, LabError> {
    let Some(dir) = &opts.notes else { return Ok(String::new()) };
    let path = dir.join(name);
    match std::fs::read_to_string(&path) {
        Ok(t) => Ok(format!("{}\n\n", crate::notes::fill(t.trim_end(), &path.display().to_string(), cx)?)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(String::new()),
        Err(e) => Err(LabError::Other(format!("report notes {}: {e}", path.display()))),
    }
}

impl ReportOptions<'_> {
    fn scale_of(&self, e: &Entry) -> f64 {
        let label = e.label();
        let by = |want: &str| self.scale_for.iter().find(|(n, _)| n == want).map(|&(_, s)| s);
        by(&label).or_else(|| by(e.name())).unwrap_or(self.scale)
    }
}

/// One run experiment in the report.
struct Done {
    name: String,
    report: RunReport,
    wall_s: f64,
    scale: f64,
    reused: bool,
}

/// The file a finished experiment leaves in its run folder for [`ReportOptions::resume`].
pub const ENTRY_FILE: &str = "report-entry.json";

/// The version of what the experiments measure, part of every report entry's request (see
/// the module docs): bump it with any change that alters an experiment's numbers. The pen's
/// experiments carry [`PEN_RESULTS_VERSION`] instead ([`Experiment::results_version`]).
pub const RESULTS_VERSION: u32 = 2;

/// [`RESULTS_VERSION`] of the pen's experiments (TCS, X-TCS and the Q-learner in the
/// simulated pen), kept apart so that a change to the pen does not rerun the grid worlds.
/// 3: the default bumper reading became `level` (section 3.3.3, thesis.txt line 1209).
pub const PEN_RESULTS_VERSION: u32 = 3;

/// What was asked of an experiment: the key a cached result must match.
fn request(label: &str, overrides: &[Override], runs: Option<usize>, version: u32) -> Value {
    let o: Vec<String> = overrides.iter().map(|o| format!("{}={}", o.key, o.value)).collect();
    serde_json::json!({ "experiment": label, "overrides": o, "runs": runs, "results_version": version })
}

/// The cache file of the experiment labelled `label` run at length multiplier `scale`:
/// `<label>.json` at the default length, `<label>@scale=<F>.json` otherwise, so a shortened
/// run and the full-length one of the same entry never overwrite each other.
fn cache_file(cache: &std::path::Path, label: &str, scale: f64) -> PathBuf {
    if scale == 1.0 {
        cache.join(format!("{label}.json"))
    } else {
        cache.join(format!("{label}@scale={scale}.json"))
    }
}

/// A cached result for exactly `req` from the entry file `file`: `Ok(None)` when there is
/// no file or it holds another request, `Err` (naming the file and what is wrong) when the
/// file is there but does not read back as an entry. `run_dir` is the run folder the result
/// refers to.
fn cached(file: &std::path::Path, run_dir: &std::path::Path, req: &Value) -> Result<Option<(RunReport, f64)>, String> {
    let Ok(bytes) = std::fs::read(file) else { return Ok(None) };
    let unreadable = |what: String| format!("`{}`: {what}", file.display());
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| unreadable(e.to_string()))?;
    match v.get("request") {
        Some(r) if r == req => {}
        Some(_) => return Ok(None),
        None => return Err(unreadable("no \"request\"".into())),
    }
    let field = |k: &str| v.get(k).ok_or_else(|| unreadable(format!("no {k:?}")));
    let summary_md = field("summary_md")?.as_str().ok_or_else(|| unreadable("\"summary_md\" is not text".into()))?;
    let wall_s = field("wall_s")?.as_f64().ok_or_else(|| unreadable("\"wall_s\" is not a number".into()))?;
    let report = RunReport {
        out_dir: run_dir.to_path_buf(),
        summary_md: summary_md.to_string(),
        summary: Summary::from_value(field("summary")?.clone()),
    };
    Ok(Some((report, wall_s)))
}

/// Looks `file` up with [`cached`]; an unreadable entry is noted in `unreadable` and kept
/// as `<file>.unreadable` (the new entry will overwrite the original), then counts as absent.
fn cached_or_note(
    file: &std::path::Path,
    run_dir: &std::path::Path,
    req: &Value,
    unreadable: &mut Vec<String>,
) -> Option<(RunReport, f64)> {
    match cached(file, run_dir, req) {
        Ok(hit) => hit,
        Err(why) => {
            let mut keep = file.as_os_str().to_owned();
            keep.push(".unreadable");
            let kept = std::fs::copy(file, &keep).is_ok();
            unreadable.push(if kept { format!("{why} (kept as `.unreadable`)") } else { why });
            None
        }
    }
}

/// Writes the entry into the run folder and, when there is one, into the cache.
fn save_entry(
    report: &RunReport,
    req: &Value,
    wall_s: f64,
    cache: Option<&std::path::Path>,
    scale: f64,
) -> Result<(), LabError> {
    let v = serde_json::json!({
        "request": req, "summary_md": report.summary_md, "summary": report.summary, "wall_s": wall_s
    });
    // Compact: the sweeps' entries hold every cell's parameters and per-run figures, and
    // pretty-printing doubled the committed cache; `summary_md` inside is the readable part.
    let text = serde_json::to_string(&v).map_err(|e| LabError::Other(format!("report entry: {e}")))? + "\n";
    crate::out::write_atomic(&report.out_dir.join(ENTRY_FILE), text.as_bytes())?;
    if let (Some(cache), Some(label)) = (cache, req["experiment"].as_str()) {
        crate::out::write_atomic(&cache_file(cache, label, scale), text.as_bytes())?;
    }
    Ok(())
}

/// The overrides and the request of entry `e` of experiment `exp` (with its scale).
fn entry_request(
    exp: &dyn Experiment,
    e: &Entry,
    opts: &ReportOptions<'_>,
) -> Result<(Vec<Override>, Value, f64), LabError> {
    let scale = opts.scale_of(e);
    let mut overrides =
        if scale == 1.0 { vec![] } else { vec![Override { key: "scale".into(), value: scale.to_string() }] };
    overrides.extend(e.overrides()?);
    let req = request(&e.label(), &overrides, opts.runs, exp.results_version());
    Ok((overrides, req, scale))
}

/// With [`ReportOptions::resume`], entry `e`'s result from the cache or its run folder:
/// (report, wall seconds).
fn lookup(
    exp: &dyn Experiment,
    e: &Entry,
    opts: &ReportOptions<'_>,
    unreadable: &mut Vec<String>,
) -> Result<Option<(RunReport, f64)>, LabError> {
    if !opts.resume {
        return Ok(None);
    }
    let (_, req, scale) = entry_request(exp, e, opts)?;
    let (name, out_dir) = (e.label(), opts.runs_dir.join(e.label()));
    let from_cache = match opts.cache.as_deref() {
        Some(c) => cached_or_note(&cache_file(c, &name, scale), &out_dir, &req, unreadable),
        None => None,
    };
    Ok(from_cache.or_else(|| cached_or_note(&out_dir.join(ENTRY_FILE), &out_dir, &req, unreadable)))
}

/// Runs entry `e` of experiment `exp` on `threads` threads and saves its entry; `shown` is the
/// name its progress is reported under: (report, wall seconds).
fn execute(
    exp: &dyn Experiment,
    e: &Entry,
    opts: &ReportOptions<'_>,
    threads: usize,
    shown: &str,
) -> Result<(RunReport, f64), LabError> {
    let (overrides, req, scale) = entry_request(exp, e, opts)?;
    let progress = |d: usize, n: usize| (opts.progress)(shown, d, n);
    let ro =
        RunOptions { runs: opts.runs, overrides, out_dir: opts.runs_dir.join(e.label()), threads, progress: &progress };
    let t = Instant::now();
    let report = exp.run(&ro)?;
    let wall_s = t.elapsed().as_secs_f64();
    save_entry(&report, &req, wall_s, opts.cache.as_deref(), scale)?;
    Ok((report, wall_s))
}

/// Runs entry `e` of experiment `exp`, or with [`ReportOptions::resume`] takes its result
/// from the cache or its run folder: (report, wall seconds, scale, reused).
fn run_entry(
    exp: &dyn Experiment,
    e: &Entry,
    opts: &ReportOptions<'_>,
    unreadable: &mut Vec<String>,
) -> Result<(RunReport, f64, f64, bool), LabError> {
    let scale = opts.scale_of(e);
    match lookup(exp, e, opts, unreadable)? {
        Some((report, wall_s)) => Ok((report, wall_s, scale, true)),
        None => {
            let (report, wall_s) = execute(exp, e, opts, opts.threads, &e.label())?;
            Ok((report, wall_s, scale, false))
        }
    }
}

/// The wall time entry `e` took when it last ran, whatever was asked then (another results
/// version, another run count): its cache file, else its run folder's entry. What the
/// scheduler orders the entries by.
fn recorded_wall(e: &Entry, opts: &ReportOptions<'_>) -> Option<f64> {
    let label = e.label();
    let mut files = vec![];
    if let Some(c) = opts.cache.as_deref() {
        files.push(cache_file(c, &label, opts.scale_of(e)));
    }
    files.push(opts.runs_dir.join(&label).join(ENTRY_FILE));
    files.iter().find_map(|f| {
        let v: Value = serde_json::from_slice(&std::fs::read(f).ok()?).ok()?;
        v.get("wall_s")?.as_f64().filter(|w| w.is_finite() && *w >= 0.0)
    })
}

/// The order to run entries in, longest expected first (ties in report order), with each
/// one's expected wall seconds: its recorded time, else the mean of the recorded ones (0 when
/// none is recorded). `walls[k]` is entry `todo[k]`'s recorded time.
fn longest_first(todo: &[usize], walls: &[Option<f64>]) -> Vec<(usize, f64)> {
    let known: Vec<f64> = walls.iter().flatten().copied().collect();
    let guess = if known.is_empty() { 0.0 } else { known.iter().sum::<f64>() / known.len() as f64 };
    let mut order: Vec<(usize, f64)> = todo.iter().zip(walls).map(|(&k, w)| (k, w.unwrap_or(guess))).collect();
    order.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    order
}

/// The file a report run from an empty cache leaves in the cache: the report's request, its
/// wall time and threads, for the header of a later report that reuses every entry.
pub const REPORT_WALL_FILE: &str = "report-wall.json";

/// The file a report shard leaves in its cache folder: what was asked, its share, and the
/// entries it holds, for [`merge_report`].
pub const REPORT_SHARD_FILE: &str = "report-shard.json";

/// What identifies a report: shards of one request may be merged, shards of two may not.
fn report_request(sections: &[Section], opts: &ReportOptions<'_>) -> Value {
    serde_json::json!({
        "sections": sections.iter().map(|s| s.title.clone()).collect::<Vec<_>>(),
        "runs": opts.runs,
        "scale": opts.scale,
        "scale_for": opts.scale_for.iter().map(|(n, f)| format!("{n}={f}")).collect::<Vec<_>>(),
        "runs_dir": opts.runs_dir.display().to_string(),
        "notes": opts.notes.as_ref().map(|n| n.display().to_string()),
        "findings": opts.findings.as_ref().map(|n| n.display().to_string()),
        "results_version": [RESULTS_VERSION, PEN_RESULTS_VERSION],
    })
}

/// Runs this shard's share of the entries (entry k of the sections, in order, when
/// `k % count == index`) into the cache (`opts.cache`, required) and writes
/// [`REPORT_SHARD_FILE`] there; returns a one-paragraph summary (the report itself is written
/// by [`merge_report`]).
pub fn build_shard(
    catalogue: &[Box<dyn Experiment>],
    sections: &[Section],
    opts: &ReportOptions<'_>,
    shard: crate::sweep::Shard,
) -> Result<String, LabError> {
    let cache = opts.cache.as_deref().ok_or_else(|| {
        LabError::Other("a sharded report keeps its entries in --cache DIR for `lcsbot lab merge`: give --cache".into())
    })?;
    let mut unreadable = vec![];
    let mut held = vec![];
    let mut k = 0;
    for s in sections {
        for e in &s.entries {
            if shard.owns(k) {
                run_entry(find(catalogue, e.name())?, e, opts, &mut unreadable)?;
                let scale = opts.scale_of(e);
                let file = cache_file(cache, &e.label(), scale);
                held.push(file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default());
            }
            k += 1;
        }
    }
    let doc = serde_json::json!({
        "request": report_request(sections, opts),
        "shard": {"index": shard.index, "count": shard.count},
        "entries": held,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| LabError::Other(e.to_string()))?;
    crate::out::write_atomic(&cache.join(REPORT_SHARD_FILE), text.as_bytes())?;
    Ok(format!(
        "Shard {} of {} of the report: {} of {k} entries in `{}`. Join the shards with `lcsbot lab merge OUT DIR...`.\n",
        shard.index,
        shard.count,
        held.len(),
        cache.display()
    ))
}

/// Joins the cache folders of every shard of one sharded report into `out` (the entries
/// copied: a cache of the whole report) and builds the report from it, running nothing:
/// the same sections, tables and figures as the unsharded report. Its header differs in
/// what it must: the command, and that every entry was taken from the shards' results.
/// `catalogue` and `all_sections` are the lab's (the shards' request names the sections).
pub fn merge_report(
    catalogue: &[Box<dyn Experiment>],
    all_sections: &[Section],
    out: &std::path::Path,
    dirs: &[PathBuf],
    command: String,
) -> Result<String, LabError> {
    let mut shards = Vec::new();
    for d in dirs {
        let file = d.join(REPORT_SHARD_FILE);
        let bad = |why: String| LabError::Other(format!("{}: {why}", file.display()));
        let text = std::fs::read_to_string(&file).map_err(|e| bad(format!("cannot read ({e})")))?;
        let v: Value = serde_json::from_str(&text).map_err(|e| bad(format!("not a report shard file: {e}")))?;
        let index = v["shard"]["index"].as_u64().ok_or_else(|| bad("no shard.index".into()))? as usize;
        let count = v["shard"]["count"].as_u64().ok_or_else(|| bad("no shard.count".into()))? as usize;
        if count == 0 || index >= count {
            return Err(bad(format!("shard {index}/{count} is out of range")));
        }
        let entries: Vec<String> = v["entries"]
            .as_array()
            .ok_or_else(|| bad("no entries".into()))?
            .iter()
            .filter_map(|e| e.as_str().map(str::to_string))
            .collect();
        shards.push((d.clone(), v["request"].clone(), crate::sweep::Shard { index, count }, entries));
    }
    let listed: Vec<_> = shards.iter().map(|(d, r, s, _)| (d.as_path(), r, *s)).collect();
    crate::sweep::check_shards(&listed, "report")?;
    let req = &shards[0].1;
    std::fs::create_dir_all(out).map_err(|e| LabError::Other(format!("{}: {e}", out.display())))?;
    for (d, _, _, entries) in &shards {
        for name in entries {
            let from = d.join(name);
            std::fs::copy(&from, out.join(name)).map_err(|e| LabError::Other(format!("{}: {e}", from.display())))?;
        }
    }
    let titles: Vec<&str> =
        req["sections"].as_array().map(|a| a.iter().filter_map(Value::as_str).collect()).unwrap_or_default();
    let sections: Vec<Section> = all_sections.iter().filter(|s| titles.contains(&s.title.as_str())).cloned().collect();
    let scale_for = req["scale_for"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .filter_map(|s| s.rsplit_once('=').and_then(|(n, f)| Some((n.to_string(), f.parse().ok()?))))
                .collect()
        })
        .unwrap_or_default();
    let opts = ReportOptions {
        runs: req["runs"].as_u64().map(|r| r as usize),
        scale: req["scale"].as_f64().unwrap_or(1.0),
        scale_for,
        runs_dir: PathBuf::from(req["runs_dir"].as_str().unwrap_or("out/report")),
        threads: 1,
        progress: &|_, _, _| {},
        command,
        resume: true,
        cache: Some(out.to_path_buf()),
        notes: req["notes"].as_str().map(PathBuf::from),
        findings: req["findings"].as_str().map(PathBuf::from),
    };
    // Every entry must come from a shard: a miss would run it here.
    let mut k = 0;
    for s in &sections {
        for e in &s.entries {
            let file = cache_file(out, &e.label(), opts.scale_of(e));
            if !file.exists() {
                return Err(LabError::Other(format!(
                    "merge: no shard holds entry {k} ({}); was every shard run to the end?",
                    e.label()
                )));
            }
            k += 1;
        }
    }
    build(catalogue, &sections, &opts)
}

/// An entry's result as it ran: its report and wall seconds.
type Ran = (RunReport, f64);

/// Runs the entries `order` names (indices into `flat`, longest expected first, with the
/// expected seconds) over `opts.threads` workers, each taking the next entry as it frees:
/// with more entries than threads each entry runs its runs on one thread, so the long ones
/// start first and the short ones fill in at the end. Returns (index, (report, wall s)) in
/// the order they finished; the first error stops the workers from starting more entries.
fn run_scheduled(
    catalogue: &[Box<dyn Experiment>],
    flat: &[&Entry],
    order: &[(usize, f64)],
    opts: &ReportOptions<'_>,
) -> Result<Vec<(usize, Ran)>, LabError> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Mutex;
    if order.is_empty() {
        return Ok(vec![]);
    }
    let workers = opts.threads.clamp(1, order.len());
    let inner = (opts.threads / workers).max(1);
    let (next, failed) = (AtomicUsize::new(0), AtomicBool::new(false));
    let out: Mutex<Vec<(usize, Result<Ran, LabError>)>> = Mutex::new(vec![]);
    let n = order.len();
    std::thread::scope(|sc| {
        for _ in 0..workers {
            sc.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                if j >= n || failed.load(Ordering::Relaxed) {
                    break;
                }
                let (k, expected) = order[j];
                let e = flat[k];
                let shown = format!("{} ({} of {n}, expected {expected:.0} s)", e.label(), j + 1);
                let r = find(catalogue, e.name()).and_then(|exp| execute(exp, e, opts, inner, &shown));
                failed.fetch_or(r.is_err(), Ordering::Relaxed);
                out.lock().unwrap_or_else(|p| p.into_inner()).push((k, r));
            });
        }
    });
    let mut finished = vec![];
    let mut results = out.into_inner().unwrap_or_else(|p| p.into_inner());
    // The error of the earliest entry in report order, whatever finished first.
    results.sort_by_key(|(k, _)| *k);
    for (k, r) in results {
        finished.push((k, r?));
    }
    Ok(finished)
}

/// The header's figure for the whole report from an empty cache: measured now when no entry
/// was reused (and recorded in the cache, when there is one, for later reports of the same
/// request), else the one recorded there by the run that filled it, else `None`.
fn empty_cache_wall(
    done: &[Done],
    opts: &ReportOptions<'_>,
    sections: &[Section],
    total_s: f64,
) -> Result<Option<(f64, usize)>, LabError> {
    let req = report_request(sections, opts);
    let file = opts.cache.as_deref().map(|c| c.join(REPORT_WALL_FILE));
    if done.iter().all(|d| !d.reused) {
        if let Some(f) = &file {
            let v = serde_json::json!({"request": req, "wall_s": total_s, "threads": opts.threads});
            let text = serde_json::to_string(&v).map_err(|e| LabError::Other(format!("report wall: {e}")))? + "\n";
            crate::out::write_atomic(f, text.as_bytes())?;
        }
        return Ok(Some((total_s, opts.threads)));
    }
    let recorded = file.and_then(|f| serde_json::from_slice::<Value>(&std::fs::read(f).ok()?).ok());
    Ok(recorded
        .filter(|v| v["request"] == req)
        .and_then(|v| Some((v["wall_s"].as_f64()?, v["threads"].as_u64()? as usize))))
}

/// Resolves every name of `sections` (entries, their overrides, comparisons), so a typo
/// fails before hours of runs.
fn check_names(catalogue: &[Box<dyn Experiment>], sections: &[Section]) -> Result<(), LabError> {
    for s in sections {
        for e in &s.entries {
            find(catalogue, e.name())?;
            e.overrides()?;
        }
        for c in &s.comparisons {
            find(catalogue, &c.a)?;
            find(catalogue, &c.b)?;
        }
    }
    Ok(())
}

/// Every entry's result, in order: those already run are taken, the others run longest
/// first over the threads: (report, wall seconds, reused).
fn gather(
    catalogue: &[Box<dyn Experiment>],
    flat: &[&Entry],
    opts: &ReportOptions<'_>,
    unreadable: &mut Vec<String>,
) -> Result<Vec<(RunReport, f64, bool)>, LabError> {
    let mut got: Vec<Option<(RunReport, f64, bool)>> = Vec::with_capacity(flat.len());
    for e in flat {
        got.push(lookup(find(catalogue, e.name())?, e, opts, unreadable)?.map(|(r, w)| (r, w, true)));
    }
    let todo: Vec<usize> = (0..flat.len()).filter(|&k| got[k].is_none()).collect();
    let walls: Vec<Option<f64>> = todo.iter().map(|&k| recorded_wall(flat[k], opts)).collect();
    let order = longest_first(&todo, &walls);
    for (k, r) in run_scheduled(catalogue, flat, &order, opts)? {
        got[k] = Some((r.0, r.1, false));
    }
    got.into_iter()
        .zip(flat)
        .map(|(g, e)| {
            g.ok_or_else(|| LabError::Other(format!("report: entry {} was neither reused nor run", e.label())))
        })
        .collect()
}

/// The Markdown of one section: its entries (taken in order from `results`, each added to
/// `done`) and its comparisons.
fn section_body(
    catalogue: &[Box<dyn Experiment>],
    s: &Section,
    opts: &ReportOptions<'_>,
    results: &mut impl Iterator<Item = (RunReport, f64, bool)>,
    done: &mut Vec<Done>,
) -> Result<String, LabError> {
    let mut body = format!("## {}\n\n{}\n\n", s.title, s.intro);
    for e in &s.entries {
        let exp = find(catalogue, e.name())?;
        let (report, wall_s, reused) = results
            .next()
            .ok_or_else(|| LabError::Other(format!("report: entry {} was neither reused nor run", e.label())))?;
        let lead = if e.note.is_empty() { String::new() } else { format!("{} ", e.note) };
        body.push_str(&format!(
            "### {}\n\n{lead}{} (`{}`; run folder `{}`; {:.0} s.)\n\n",
            e.label(),
            exp.describe(),
            exp.system(),
            report.out_dir.display(),
            wall_s
        ));
        body.push_str(&(e.render)(&report));
        body.push('\n');
        done.push(Done { name: e.label(), report, wall_s, scale: opts.scale_of(e), reused });
    }
    if !s.comparisons.is_empty() {
        body.push_str(&comparisons_md(&s.comparisons, done));
    }
    Ok(body)
}

/// The section's comparisons between single-treatment grid experiments already in `done`.
fn comparisons_md(comparisons: &[Comparison], done: &[Done]) -> String {
    let mut md = String::from("### Comparisons between experiments\n\n");
    let mut tests = vec![];
    for c in comparisons {
        let get = |n: &str| {
            let d = done.iter().find(|d| d.name == n)?;
            d.report.summary.grid()?.cells.into_iter().next()
        };
        let (Some(a), Some(b)) = (get(&c.a), get(&c.b)) else { continue };
        md.push_str(&format!("- {} vs {}: {}.\n", c.a, c.b, c.what));
        for m in ["steps", "reward", "performance"] {
            tests.push(ttest_entry(&c.a, &a, &c.b, &b, m));
        }
    }
    md.push('\n');
    md.push_str(&ttest_table(&tests));
    md.push('\n');
    md
}

/// Runs every experiment of `sections` and returns the Markdown report.
pub fn build(
    catalogue: &[Box<dyn Experiment>],
    sections: &[Section],
    opts: &ReportOptions<'_>,
) -> Result<String, LabError> {
    check_names(catalogue, sections)?;
    let findings = match &opts.findings {
        Some(p) => Some(crate::findings::load(p)?),
        None => None,
    };
    let t0 = Instant::now();
    let mut unreadable: Vec<String> = vec![];
    // Every entry first (the notes and the findings read the results of any section).
    let flat: Vec<&Entry> = sections.iter().flat_map(|s| &s.entries).collect();
    let mut results = gather(catalogue, &flat, opts, &mut unreadable)?.into_iter();
    let mut done: Vec<Done> = vec![];
    let mut bodies = vec![];
    for s in sections {
        bodies.push(section_body(catalogue, s, opts, &mut results, &mut done)?);
    }
    let mut results = crate::findings::Results::default();
    for d in &done {
        results.insert(&d.name, d.report.summary.to_value());
    }
    let findings = findings.unwrap_or_default();
    let judged = crate::findings::judge(&findings, &results);
    let all_labels: Vec<String> = crate::catalogue::report_sections()
        .iter()
        .chain(sections)
        .flat_map(|s| s.entries.iter().map(Entry::label))
        .collect();
    let known = |l: &str| all_labels.iter().any(|x| x == l);
    let cx = crate::notes::Context { results: &results, known: &known, findings: &findings, judged: &judged };
    let total_s = t0.elapsed().as_secs_f64();
    let empty = empty_cache_wall(&done, opts, sections, total_s)?;
    let mut md = header(&done, &unreadable, opts, total_s, &empty, &judged);
    md.push_str(&notes(opts, "overview.md", &cx)?);
    if opts.findings.is_some() {
        md.push_str(&crate::findings::section(&findings, &judged));
    }
    for (s, body) in sections.iter().zip(bodies) {
        md.push_str(&body);
        md.push_str(&notes(opts, &format!("{}.md", notes_slug(&s.title)), &cx)?);
    }
    let investigations = investigation_notes(opts)?;
    if !investigations.is_empty() {
        md.push_str(INVESTIGATIONS);
        for name in investigations {
            md.push_str(&notes(opts, &name, &cx)?);
        }
    }
    Ok(md)
}

/// The heading of the notes that belong to no section.
const INVESTIGATIONS: &str = "## Investigations\n\nWhy what does not reproduce does not: one note per \
    question, each with what the study's text says, the hypotheses, the measurement that tests each (an entry of \
    this report) and the conclusion (kept in `docs/reproduction-notes/`).\n\n";

/// The notes files of `opts.notes` that are neither the overview nor a section's (of the whole
/// report, so `--only` does not move a section's notes here), in name order.
fn investigation_notes(opts: &ReportOptions<'_>) -> Result<Vec<String>, LabError> {
    let Some(dir) = &opts.notes else { return Ok(vec![]) };
    let Ok(list) = std::fs::read_dir(dir) else { return Ok(vec![]) };
    let sections: Vec<String> =
        crate::catalogue::report_sections().iter().map(|s| format!("{}.md", notes_slug(&s.title))).collect();
    let mut names = vec![];
    for e in list {
        let e = e.map_err(|e| LabError::Other(format!("report notes {}: {e}", dir.display())))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") && name != "overview.md" && !sections.contains(&name) {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

fn header(
    done: &[Done],
    unreadable: &[String],
    opts: &ReportOptions<'_>,
    total_s: f64,
    empty: &Option<(f64, usize)>,
    judged: &[crate::findings::Judgement],
) -> String {
    let mut md = String::from("# Reproduction report: the study beside lcsbot\n\n");
    md.push_str(
        "Generated by `lcsbot lab report`; every figure below was measured by the command below, nothing is \
         typed in by hand. Each experiment's optimum is computed by breadth-first search over its map \
         (`gridworld::optimum`). \"Performance\" is the spec's combined score \
         ((R/R_opt) + (S_opt - |S_opt - S|)/S_opt)/2, 1 at the optimum. Steps and reward are the means over \
         the last window of reported trials, mean ± sd over runs (seeds 0..R-1).\n\n",
    );
    md.push_str(&format!("Command: `{}` ({:.0} s on {} threads).\n\n", opts.command, total_s, opts.threads));
    md.push_str(&provenance(done, unreadable, opts, empty));
    md.push_str(&lengths(done, opts));
    if opts.findings.is_some() {
        md.push_str(
            "**The study beside lcsbot** (verdicts by the rule below, computed from this report's entries; \
                     the section of that name has one row per finding):\n\n",
        );
        for (r, _) in crate::findings::READINGS {
            if judged.iter().any(|j| j.reading == *r) {
                md.push_str(&format!("- {}\n", crate::findings::count_line(judged, r)));
            }
        }
        md.push('\n');
        md.push_str(crate::findings::RULE);
    }
    md.push_str(&overview(done));
    md.push_str(READING);
    md
}

/// Where the figures come from: the whole report's wall time from an empty cache, the
/// entries reused, those ignored as unreadable.
fn provenance(done: &[Done], unreadable: &[String], opts: &ReportOptions<'_>, empty: &Option<(f64, usize)>) -> String {
    let mut md = String::new();
    let summed: f64 = done.iter().map(|d| d.wall_s).sum();
    match empty {
        Some((wall, threads)) => md.push_str(&format!(
            "The whole report, from an empty cache: {wall:.0} s wall on {threads} threads ({} entries, scheduled \
             longest first; {summed:.0} s summed over the entries).\n\n",
            done.len()
        )),
        None => md.push_str(&format!(
            "The whole report, from an empty cache: not measured (this run reused earlier entries, and no run \
             of this request from an empty cache is recorded in the cache); {summed:.0} s summed over the \
             entries.\n\n"
        )),
    }
    let reused: Vec<&str> = done.iter().filter(|d| d.reused).map(|d| d.name.as_str()).collect();
    if !reused.is_empty() {
        let place = match &opts.cache {
            Some(c) => format!("`{}` or the cache `{}`", opts.runs_dir.display(), c.display()),
            None => format!("`{}`", opts.runs_dir.display()),
        };
        md.push_str(&format!(
            "Resumed: {} of {} experiments were taken from earlier runs of the same request (and results version \
             {RESULTS_VERSION}, the pen's {PEN_RESULTS_VERSION}) in {place} ({}); their wall times are those of the runs that produced them, \
             {summed:.0} s summed over all experiments.\n\n",
            reused.len(),
            done.len(),
            reused.join(", ")
        ));
    }
    if !unreadable.is_empty() {
        md.push_str(&format!(
            "Ignored, because they did not read back as saved entries: {}.\n\n",
            unreadable.join("; ")
        ));
    }
    md
}

/// The lengths run: the defaults, or the reduced scale with a table of what ran.
fn lengths(done: &[Done], opts: &ReportOptions<'_>) -> String {
    let scaled: Vec<&Done> = done.iter().filter(|d| d.scale != 1.0).collect();
    if scaled.is_empty() && opts.runs.is_none() {
        return "Lengths: every experiment at its default length and run count.\n\n".into();
    }
    let mut md = String::from("**Reduced scale.** This report was not run at the default lengths: ");
    if let Some(r) = opts.runs {
        md.push_str(&format!("{r} runs per treatment instead of each preset's; "));
    }
    md.push_str(
        "the lengths actually run are in the table below (ZCS counts are on-line trials, plus 20% \
         deterministic; XCS counts are exploit trials, with as many explore trials). To go on to full \
         length (release build; the cache keeps every experiment already finished at full length, the \
         notes the hand-written sections): `lcsbot lab report --out docs/reproduction.md --runs-dir \
         out/report-full --cache docs/reproduction-cache --notes docs/reproduction-notes --findings \
         docs/study-findings.toml --resume`.\n\n",
    );
    if !scaled.is_empty() {
        md.push_str("| experiment | scale | trials run | default trials |\n|---|---|---|---|\n");
        for d in &scaled {
            let (run, default) = match d.report.summary.grid().and_then(|g| g.cells.into_iter().next()) {
                Some(c) => {
                    let p = c.protocol();
                    (p.scaled_trials.to_string(), p.trials.to_string())
                }
                None => ("null".to_string(), "null".to_string()),
            };
            md.push_str(&format!("| {} | {} | {run} | {default} |\n", d.name, d.scale));
        }
        md.push('\n');
    }
    md
}

/// The overview table of the grid experiments (the arena's have their own tables).
fn overview(done: &[Done]) -> String {
    let mut md = String::from(
        "## Overview\n\n| experiment | treatments | at the optimum | best performance | wall s |\n|---|---|---|---|---|\n",
    );
    for d in done {
        // Not a grid experiment (the arena's have their own tables): no optimum to count.
        let Some(g) = d.report.summary.grid() else { continue };
        let perfs: Vec<f64> = g.cells.iter().map(|c| c.final_figures.performance).filter(|p| p.is_finite()).collect();
        if perfs.is_empty() {
            continue;
        }
        let best = perfs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.0} |\n",
            d.name,
            g.cells.len(),
            g.cells.iter().filter(|c| at_optimum(c)).count(),
            best,
            d.wall_s
        ));
    }
    md.push_str(
        "\n\"At the optimum\" counts treatments whose final steps are within 5% of the optimal steps and whose \
         reward is at least 95% of the optimal reward.\n\n",
    );
    md
}

/// How to read the optima (true at any scale).
const READING: &str = "### Reading the optima\n\n\
- For the energy problems the optimum is a bound: it is the policy that knows e exactly; a learner sees only \
the energy bit, so near e = 0.5 with a move cost it may need a step more.\n\
- For woods1e-type3 the optimum is \"the goal correct at arrival, by the shortest way\" (about 750 reward); \
wandering to burn energy before entering E pays more but takes longer, so a learner can beat the optimal reward \
while losing on steps (the deception of type 3).\n\
- A performance near 1 needs both figures near the optimum; a system that reaches the goal reliably but by \
longer ways scores lower on the steps half only.\n\n";

#[cfg(test)]
mod tests {
    use super::*;

    /// An experiment that counts its runs and reports a fixed one-cell summary.
    struct Counting(std::sync::atomic::AtomicUsize);

    impl Experiment for Counting {
        fn name(&self) -> &str {
            "counting"
        }
        fn system(&self) -> &str {
            "xcs"
        }
        fn describe(&self) -> String {
            "counts its runs".into()
        }
        fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
            let n = self.0.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            std::fs::create_dir_all(&opts.out_dir).map_err(|e| LabError::Other(e.to_string()))?;
            Ok(RunReport {
                out_dir: opts.out_dir.clone(),
                summary_md: format!("run {n}"),
                summary: Summary::Other(
                    serde_json::json!({"final": {"performance": 0.5, "steps_mean": 3.0, "reward_mean": 1.0}}),
                ),
            })
        }
    }

    /// A catalogue of one [`Counting`] experiment and a report of one section running it.
    fn counting_report() -> (Vec<Box<dyn Experiment>>, Vec<Section>) {
        let cat: Vec<Box<dyn Experiment>> = vec![Box::new(Counting(Default::default()))];
        let render: Render = |r| r.summary_md.clone();
        let sections = vec![Section {
            title: "T".into(),
            intro: String::new(),
            entries: vec![Entry { experiment: "counting".into(), note: String::new(), render }],
            comparisons: vec![],
        }];
        (cat, sections)
    }

    fn no_progress(_: &str, _: usize, _: usize) {}

    /// The options the tests start from: 2 runs at full length into `runs_dir`, resuming,
    /// no cache, no notes.
    fn test_opts(runs_dir: PathBuf) -> ReportOptions<'static> {
        ReportOptions {
            runs: Some(2),
            scale: 1.0,
            scale_for: vec![],
            runs_dir,
            threads: 1,
            progress: &no_progress,
            command: "test".into(),
            resume: true,
            cache: None,
            notes: None,
            findings: None,
        }
    }

    /// An experiment that notes which entry (its run folder's name) started when, and how
    /// many threads it was given.
    struct Recording(std::sync::Arc<std::sync::Mutex<Vec<(String, usize)>>>);

    impl Experiment for Recording {
        fn name(&self) -> &str {
            "recording"
        }
        fn system(&self) -> &str {
            "xcs"
        }
        fn describe(&self) -> String {
            "notes the order its entries start in".into()
        }
        fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
            let label = opts.out_dir.file_name().unwrap().to_string_lossy().to_string();
            self.0.lock().unwrap().push((label.clone(), opts.threads));
            std::fs::create_dir_all(&opts.out_dir).map_err(|e| LabError::Other(e.to_string()))?;
            (opts.progress)(2, 2);
            Ok(RunReport {
                out_dir: opts.out_dir.clone(),
                summary_md: format!("ran {label}"),
                summary: Summary::Other(
                    serde_json::json!({"final": {"performance": 0.5, "steps_mean": 3.0, "reward_mean": 1.0}}),
                ),
            })
        }
    }

    #[test]
    fn the_order_is_longest_recorded_first_and_the_unknown_at_the_mean() {
        // Entries 0..4; 1 and 3 have no recorded time: they are expected at the mean (20 s).
        let order = longest_first(&[0, 1, 2, 3, 4], &[Some(10.0), None, Some(30.0), None, Some(20.0)]);
        assert_eq!(order, [(2, 30.0), (1, 20.0), (3, 20.0), (4, 20.0), (0, 10.0)]);
        // Nothing recorded: report order.
        assert_eq!(longest_first(&[3, 5], &[None, None]), [(3, 0.0), (5, 0.0)]);
    }

    #[test]
    fn entries_run_longest_first_and_the_report_keeps_its_order() {
        let base = std::env::temp_dir().join(format!("lcsbot-report-schedule-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let runs_dir = base.join("runs");
        let labels = ["recording@a=1", "recording@a=2", "recording@a=3"];
        // Wall times an earlier run of another request recorded: 5, 50 and 20 s.
        for (label, wall) in labels.iter().zip([5.0, 50.0, 20.0]) {
            std::fs::create_dir_all(runs_dir.join(label)).unwrap();
            std::fs::write(runs_dir.join(label).join(ENTRY_FILE), format!("{{\"wall_s\": {wall}}}")).unwrap();
        }
        let render: Render = |r| r.summary_md.clone();
        let sections = vec![Section {
            title: "T".into(),
            intro: String::new(),
            entries: labels.iter().map(|l| Entry { experiment: l.to_string(), note: String::new(), render }).collect(),
            comparisons: vec![],
        }];
        let shown = std::sync::Mutex::new(vec![]);
        let progress = |name: &str, d: usize, n: usize| shown.lock().unwrap().push((name.to_string(), d, n));
        let cache = base.join("cache");
        for threads in [1, 2] {
            let ran = std::sync::Arc::new(std::sync::Mutex::new(vec![]));
            let cat: Vec<Box<dyn Experiment>> = vec![Box::new(Recording(ran.clone()))];
            let opts = ReportOptions {
                threads,
                resume: false,
                cache: Some(cache.clone()),
                progress: &progress,
                ..test_opts(runs_dir.clone())
            };
            let md = build(&cat, &sections, &opts).unwrap();
            // The report lists the entries in its own order, whatever order they ran in.
            let at: Vec<usize> = labels.iter().map(|l| md.find(&format!("ran {l}")).unwrap()).collect();
            assert!(at[0] < at[1] && at[1] < at[2], "{md}");
            assert!(md.contains("from an empty cache: ") && md.contains(&format!("wall on {threads} threads")), "{md}");
            // Three entries over at most two workers: each entry's runs on one thread.
            let ran = std::mem::take(&mut *ran.lock().unwrap());
            assert_eq!(ran.len(), 3, "{ran:?}");
            assert!(ran.iter().all(|(_, t)| *t == 1), "{ran:?}");
            let started = std::mem::take(&mut *shown.lock().unwrap());
            assert_eq!(started.len(), 3, "{started:?}");
            if threads == 1 {
                // One worker: strictly longest first by the recorded 5, 50 and 20 s.
                assert!(started[0].0.starts_with("recording@a=2 (1 of 3, expected 50 s)"), "{started:?}");
                assert!(started[1].0.starts_with("recording@a=3 (2 of 3, expected 20 s)"), "{started:?}");
                assert!(started[2].0.starts_with("recording@a=1 (3 of 3, expected 5 s)"), "{started:?}");
            }
        }
        // A report that reuses every entry quotes the wall time of the one run from an
        // empty cache (the last one, on 2 threads).
        let cat: Vec<Box<dyn Experiment>> = vec![Box::new(Recording(Default::default()))];
        let opts =
            ReportOptions { threads: 2, resume: true, cache: Some(cache.clone()), ..test_opts(runs_dir.clone()) };
        let md = build(&cat, &sections, &opts).unwrap();
        assert!(md.contains("Resumed: 3 of 3") && md.contains("wall on 2 threads"), "{md}");
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn resume_reuses_a_finished_experiment_of_the_same_request_only() {
        let dir = std::env::temp_dir().join(format!("lcsbot-report-resume-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (cat, sections) = counting_report();
        let opts = |resume: bool, scale: f64| ReportOptions { scale, resume, ..test_opts(dir.clone()) };
        let first = build(&cat, &sections, &opts(true, 1.0)).unwrap();
        assert!(first.contains("run 1") && !first.contains("Resumed:"), "{first}");
        // Same request: reused, not run again.
        let second = build(&cat, &sections, &opts(true, 1.0)).unwrap();
        assert!(second.contains("run 1") && second.contains("Resumed: 1 of 1"), "{second}");
        // Without --resume, or for another request (another scale), it runs again.
        assert!(build(&cat, &sections, &opts(false, 1.0)).unwrap().contains("run 2"));
        assert!(build(&cat, &sections, &opts(true, 0.5)).unwrap().contains("run 3"));
        // A torn entry is not trusted.
        std::fs::write(dir.join("counting").join(ENTRY_FILE), "{\"request\": ").unwrap();
        assert!(build(&cat, &sections, &opts(true, 0.5)).unwrap().contains("run 4"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_cache_folder_carries_entries_to_an_empty_runs_folder() {
        let base = std::env::temp_dir().join(format!("lcsbot-report-cache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let cache = base.join("cache");
        let (cat, sections) = counting_report();
        let opts = |runs_dir: &str| ReportOptions { cache: Some(cache.clone()), ..test_opts(base.join(runs_dir)) };
        assert!(build(&cat, &sections, &opts("a")).unwrap().contains("run 1"));
        let file = cache.join("counting.json");
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains(&format!("\"results_version\":{RESULTS_VERSION}")), "{text}");
        assert_eq!(text.lines().count(), 1, "an entry is one line of compact JSON");
        // Another machine: empty runs folder, same cache: reused.
        let other = build(&cat, &sections, &opts("b")).unwrap();
        assert!(other.contains("run 1") && other.contains("Resumed: 1 of 1"), "{other}");
        // A shortened run of the same entry keeps a file of its own beside the full one.
        let mut half = opts("h");
        half.scale = 0.5;
        assert!(build(&cat, &sections, &half).unwrap().contains("run 2"));
        assert!(cache.join("counting@scale=0.5.json").exists());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text, "the full-length entry was overwritten");
        // An entry of another results version is run again.
        std::fs::write(&file, text.replace(&format!("\"results_version\":{RESULTS_VERSION}"), "\"results_version\":0"))
            .unwrap();
        let _ = std::fs::remove_dir_all(base.join("a"));
        let _ = std::fs::remove_dir_all(base.join("b"));
        assert!(build(&cat, &sections, &opts("c")).unwrap().contains("run 3"));
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn an_unreadable_entry_is_named_kept_and_run_again() {
        let base = std::env::temp_dir().join(format!("lcsbot-report-unreadable-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let cache = base.join("cache");
        let (cat, sections) = counting_report();
        let opts = |runs_dir: &str| ReportOptions { cache: Some(cache.clone()), ..test_opts(base.join(runs_dir)) };
        assert!(build(&cat, &sections, &opts("a")).unwrap().contains("run 1"));
        let file = cache.join("counting.json");
        let garbage = "{\"request\": {\"experiment\": \"coun";
        std::fs::write(&file, garbage).unwrap();
        let md = build(&cat, &sections, &opts("b")).unwrap();
        assert!(md.contains("run 2"), "run again: {md}");
        assert!(md.contains("Ignored") && md.contains("counting.json") && md.contains("line 1"), "{md}");
        let mut kept = file.as_os_str().to_owned();
        kept.push(".unreadable");
        assert_eq!(std::fs::read_to_string(&kept).unwrap(), garbage, "the unreadable file is kept");
        // The fresh entry replaced it and is reused.
        let again = build(&cat, &sections, &opts("c")).unwrap();
        assert!(again.contains("run 2") && again.contains("Resumed: 1 of 1") && !again.contains("Ignored"), "{again}");
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn hand_written_notes_survive_a_regeneration() {
        assert_eq!(
            notes_slug("XCS in the grid worlds with Butz & Wilson's nu = 5"),
            "xcs-in-the-grid-worlds-with-butz-wilson-s-nu-5"
        );
        let base = std::env::temp_dir().join(format!("lcsbot-report-notes-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let dir = base.join("notes");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("overview.md"), "### What these runs show\n\nBy hand.\n").unwrap();
        std::fs::write(dir.join("t.md"), "Section T, by hand.").unwrap();
        let (cat, sections) = counting_report();
        let opts =
            ReportOptions { runs: Some(1), resume: false, notes: Some(dir.clone()), ..test_opts(base.join("runs")) };
        let md = build(&cat, &sections, &opts).unwrap();
        let (o, t, run) =
            (md.find("By hand.").unwrap(), md.find("Section T, by hand.").unwrap(), md.find("run 1").unwrap());
        assert!(o < run && run < t, "{md}");
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn a_scale_for_a_label_beats_one_for_the_experiment() {
        let opts = ReportOptions {
            runs: None,
            scale_for: vec![("xcs-n-sweep".into(), 0.5), ("xcs-n-sweep@nu=5".into(), 0.1)],
            resume: false,
            ..test_opts(PathBuf::from("unused"))
        };
        let render: Render = |r| r.summary_md.clone();
        let entry = |x: &str| Entry { experiment: x.into(), note: String::new(), render };
        assert_eq!(opts.scale_of(&entry("xcs-n-sweep@nu=5")), 0.1);
        assert_eq!(opts.scale_of(&entry("xcs-n-sweep")), 0.5);
        assert_eq!(opts.scale_of(&entry("xcs-n-sweep@nu=2")), 0.5);
        assert_eq!(opts.scale_of(&entry("xcs-woods1@nu=5")), 1.0);
    }
}
