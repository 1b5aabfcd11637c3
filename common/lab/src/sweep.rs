//! Parameter sweeps over any experiment: a grid of `--vary KEY=v1,v2,...` axes.
//!
//! Every cell runs the base experiment with the cell's values as extra overrides, into its own
//! sub-folder. `sweep.json` holds one summary object per cell under `"cells"` (each with the
//! cell's `"point"`), and for a two-axis sweep heat-maps of the final figures are drawn.

use crate::experiment::{Experiment, LabError, Override, RunOptions, RunReport};
use crate::out::write_atomic;
use crate::plot::heat_map;
use crate::summary::Summary;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// `sweep.json`: every cell's summary (`C`: a grid experiment's is
/// [`crate::grid::summary::Summary`]; any experiment's as a [`Value`]) with its `point`, the
/// heat-maps drawn and, for a grid experiment's treatments, its description and t-tests.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepDoc<C = Value> {
    /// The base experiment.
    pub experiment: String,
    /// Its system.
    pub system: String,
    /// The axes.
    pub axes: Vec<AxisDoc>,
    /// One summary per cell, in [`cells`] order.
    pub cells: Vec<C>,
    /// The heat-map files drawn (two axes).
    pub figures: Vec<String>,
    /// A grid experiment's one-line description.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub describe: Option<String>,
    /// A grid experiment's Welch t-tests between the treatments.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ttests: Option<Vec<crate::grid::summary::TTest>>,
}

/// One axis as written in `sweep.json` and a shard's request.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AxisDoc {
    /// Parameter name.
    pub key: String,
    /// Its values, as written.
    pub values: Vec<String>,
}

/// One axis of a sweep: a parameter and its values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    /// Parameter name (lower case).
    pub key: String,
    /// Values as written.
    pub values: Vec<String>,
}

impl std::str::FromStr for Axis {
    type Err = LabError;
    /// `KEY=v1,v2,...` or `KEY=start..end:step` (inclusive numeric range).
    fn from_str(s: &str) -> Result<Self, LabError> {
        let (key, v) = lcs::settings::parse_assignment(s)?;
        let v = v.as_str();
        let values: Vec<String> = if let Some((range, step)) = v.split_once(':') {
            let (a, b) =
                range.split_once("..").ok_or_else(|| LabError::Key(crate::KeyError::BadOverride(s.to_string())))?;
            let bad = |why: &str| {
                LabError::Key(crate::KeyError::BadValue {
                    key: key.clone(),
                    value: v.to_string(),
                    reason: why.to_string(),
                })
            };
            let number = lcs::settings::parse_real;
            let a = number(a).map_err(|_| bad("range start is not a number"))?;
            let b = number(b).map_err(|_| bad("range end is not a number"))?;
            let st = number(step).map_err(|_| bad("step is not a number"))?;
            if st.is_nan() || st <= 0.0 || b < a || (b - a) / st > 10_000.0 {
                return Err(bad("need start <= end and 0 < step, at most 10000 points"));
            }
            let n = ((b - a) / st + 1e-9).floor() as usize;
            (0..=n).map(|i| fmt_num(a + st * i as f64)).collect()
        } else {
            v.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect()
        };
        if key.is_empty() || values.is_empty() {
            return Err(LabError::Key(crate::KeyError::BadOverride(s.to_string())));
        }
        Ok(Axis { key, values })
    }
}

fn fmt_num(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    if r.fract() == 0.0 {
        format!("{}", r as i64)
    } else {
        format!("{r}")
    }
}

/// Every combination of the axes' values, first axis slowest.
pub fn cells(axes: &[Axis]) -> Vec<Vec<Override>> {
    let mut out: Vec<Vec<Override>> = vec![vec![]];
    for a in axes {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                a.values.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push(Override { key: a.key.clone(), value: v.clone() });
                    p
                })
            })
            .collect();
    }
    out
}

/// One share of a sweep (or a report) spread over several machines: the cells whose index
/// `i` (in [`cells`] order) has `i % count == index`. Round-robin, so neighbouring cells —
/// often of similar cost — go to different shards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This share, from 0.
    pub index: usize,
    /// Number of shares.
    pub count: usize,
}

impl Shard {
    /// Whether cell (or entry) `i` is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = LabError;
    /// `I/N` with 0 ≤ I < N.
    fn from_str(s: &str) -> Result<Self, LabError> {
        let bad = |why: &str| {
            LabError::Key(crate::KeyError::BadValue {
                key: "shard".into(),
                value: s.to_string(),
                reason: why.to_string(),
            })
        };
        let (i, n) = s.split_once('/').ok_or_else(|| bad("expected I/N, e.g. 0/3"))?;
        let index: usize = i.trim().parse().map_err(|_| bad("I is not a whole number"))?;
        let count: usize = n.trim().parse().map_err(|_| bad("N is not a whole number"))?;
        if count == 0 || index >= count {
            return Err(bad("need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

/// The file a sharded sweep writes instead of `sweep.json`: its request, its share, and its
/// cells' summaries, for [`merge`].
pub const SHARD_FILE: &str = "shard.json";

/// Runs `base` once per cell of the grid and writes `sweep.json` (+ heat-maps for two axes).
pub fn run_sweep(base: &dyn Experiment, axes: &[Axis], opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
    run_sweep_shard(base, axes, opts, None)
}

/// [`run_sweep`], or with `shard` only that share of the cells, writing [`SHARD_FILE`] (and
/// the cells' folders) for [`merge`] to join.
pub fn run_sweep_shard(
    base: &dyn Experiment,
    axes: &[Axis],
    opts: &RunOptions<'_>,
    shard: Option<Shard>,
) -> Result<RunReport, LabError> {
    let grid = cells(axes);
    let mut docs = Vec::with_capacity(grid.len());
    for (i, cell) in grid.iter().enumerate() {
        if shard.is_none_or(|s| s.owns(i)) {
            docs.push((i, run_cell(base, cell, opts)?));
        }
    }
    let request = request_doc(base.name(), base.system(), axes, opts);
    match shard {
        None => write_sweep(&request, axes, docs.into_iter().map(|(_, d)| d).collect(), &opts.out_dir),
        Some(s) => {
            let doc = json!({
                "request": request,
                "shard": {"index": s.index, "count": s.count},
                "cells": docs.iter().map(|(i, d)| json!({"index": i, "summary": d})).collect::<Vec<_>>(),
            });
            let text = serde_json::to_string_pretty(&doc).map_err(|e| LabError::Other(e.to_string()))?;
            write_atomic(&opts.out_dir.join(SHARD_FILE), text.as_bytes())?;
            let md = format!(
                "Shard {} of {} of the sweep of {}: {} of {} cells. Join the shards with `lcsbot lab merge OUT DIR...`.\n",
                s.index,
                s.count,
                base.name(),
                docs.len(),
                grid.len()
            );
            write_atomic(&opts.out_dir.join("summary.md"), md.as_bytes())?;
            Ok(RunReport { out_dir: opts.out_dir.clone(), summary_md: md, summary: Summary::Other(doc) })
        }
    }
}

/// The folder name of a cell: `key=value,key=value`.
fn cell_dir(cell: &[Override]) -> String {
    cell.iter().map(|o| format!("{}={}", o.key, o.value)).collect::<Vec<_>>().join(",")
}

/// Runs one cell into its sub-folder; its summary with the cell's `point`.
fn run_cell(base: &dyn Experiment, cell: &[Override], opts: &RunOptions<'_>) -> Result<Value, LabError> {
    let mut overrides = opts.overrides.clone();
    overrides.extend(cell.iter().cloned());
    let dir = opts.out_dir.join(cell_dir(cell));
    let sub = RunOptions { runs: opts.runs, overrides, out_dir: dir, threads: opts.threads, progress: opts.progress };
    let mut doc = base.run(&sub)?.summary.to_value();
    let point: serde_json::Map<String, Value> = cell.iter().map(|o| (o.key.clone(), json!(o.value))).collect();
    doc["point"] = Value::Object(point);
    Ok(doc)
}

/// What identifies a sweep: shards of one request may be merged, shards of two may not.
fn request_doc(experiment: &str, system: &str, axes: &[Axis], opts: &RunOptions<'_>) -> Value {
    json!({
        "experiment": experiment,
        "system": system,
        "axes": axes.iter().map(|a| json!({"key": a.key, "values": a.values})).collect::<Vec<_>>(),
        "runs": opts.runs,
        "overrides": opts.overrides.iter().map(|o| format!("{}={}", o.key, o.value)).collect::<Vec<_>>(),
    })
}

/// Writes `sweep.json`, the heat-maps (two axes) and `summary.md` from every cell's summary,
/// in [`cells`] order.
fn write_sweep(request: &Value, axes: &[Axis], docs: Vec<Value>, out_dir: &Path) -> Result<RunReport, LabError> {
    let name = request["experiment"].as_str().unwrap_or_default();
    let mut md =
        format!("# Sweep of {} over {}\n\n", name, axes.iter().map(|a| a.key.as_str()).collect::<Vec<_>>().join(" x "));
    md.push_str("| cell | steps | reward | performance |\n|---|---|---|---|\n");
    for doc in &docs {
        let f = &doc["final"];
        let point: Vec<String> = axes
            .iter()
            .map(|a| format!("{}={}", a.key, doc["point"][a.key.as_str()].as_str().unwrap_or_default()))
            .collect();
        md.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            point.join(", "),
            cell_fig(f, "steps_mean"),
            cell_fig(f, "reward_mean"),
            cell_fig(f, "performance")
        ));
    }
    let mut figures = vec![];
    if axes.len() == 2 {
        for fig in ["performance", "steps_mean", "reward_mean"] {
            let (ra, ca) = (&axes[0], &axes[1]);
            let values: Vec<Vec<f64>> = (0..ra.values.len())
                .map(|r| {
                    (0..ca.values.len())
                        .map(|c| docs[r * ca.values.len() + c]["final"][fig].as_f64().unwrap_or(f64::NAN))
                        .collect()
                })
                .collect();
            if values.iter().flatten().all(|v| v.is_nan()) {
                continue;
            }
            let svg = heat_map(&format!("{name}: {fig}"), &ra.key, &ra.values, &ca.key, &ca.values, &values)?;
            let file = format!("heatmap_{fig}.svg");
            write_atomic(&out_dir.join(&file), svg.as_bytes())?;
            figures.push(file);
        }
    }
    let doc = SweepDoc {
        experiment: name.to_string(),
        system: request["system"].as_str().unwrap_or_default().to_string(),
        axes: axes.iter().map(|a| AxisDoc { key: a.key.clone(), values: a.values.clone() }).collect(),
        cells: docs,
        figures,
        describe: None,
        ttests: None,
    };
    let doc = serde_json::to_value(&doc).map_err(|e| LabError::Other(e.to_string()))?;
    crate::out::write_summary(out_dir, "sweep.json", &doc, false, &md)?;
    Ok(RunReport { out_dir: out_dir.to_path_buf(), summary_md: md, summary: Summary::from_value(doc) })
}

/// One shard's folder as read back.
struct ShardFolder {
    dir: PathBuf,
    request: Value,
    shard: Shard,
    cells: Vec<(usize, Value)>,
}

fn read_shard(dir: &Path) -> Result<ShardFolder, LabError> {
    let file = dir.join(SHARD_FILE);
    let bad = |why: String| LabError::Other(format!("{}: {why}", file.display()));
    let text = std::fs::read_to_string(&file)
        .map_err(|e| bad(format!("cannot read ({e}); is {} a shard's folder?", dir.display())))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| bad(format!("not a shard file: {e}")))?;
    let index = v["shard"]["index"].as_u64().ok_or_else(|| bad("no shard.index".into()))? as usize;
    let count = v["shard"]["count"].as_u64().ok_or_else(|| bad("no shard.count".into()))? as usize;
    if count == 0 || index >= count {
        return Err(bad(format!("shard {index}/{count} is out of range")));
    }
    let mut cells = Vec::new();
    for c in v["cells"].as_array().ok_or_else(|| bad("no cells".into()))? {
        let i = c["index"].as_u64().ok_or_else(|| bad("a cell without an index".into()))? as usize;
        if i % count != index {
            return Err(bad(format!("cell {i} does not belong to shard {index}/{count}")));
        }
        cells.push((i, c["summary"].clone()));
    }
    Ok(ShardFolder { dir: dir.to_path_buf(), request: v["request"].clone(), shard: Shard { index, count }, cells })
}

fn axes_of(request: &Value, file: &Path) -> Result<Vec<Axis>, LabError> {
    let bad = || LabError::Other(format!("{}: request.axes is malformed", file.display()));
    let mut axes = Vec::new();
    for a in request["axes"].as_array().ok_or_else(bad)? {
        let key = a["key"].as_str().ok_or_else(bad)?.to_string();
        let values = a["values"]
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|v| v.as_str().map(str::to_string).ok_or_else(bad))
            .collect::<Result<Vec<_>, _>>()?;
        axes.push(Axis { key, values });
    }
    Ok(axes)
}

/// Joins the folders of every shard of one sharded sweep into `out`: the cells' folders are
/// copied, and `sweep.json`, the heat-maps and `summary.md` are written exactly as the
/// unsharded sweep writes them. Shards of different requests, a shard given twice, or a
/// missing shard are errors naming the folder (or the missing shard numbers).
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<RunReport, LabError> {
    if dirs.is_empty() {
        return Err(LabError::Other("merge: no shard folders given".into()));
    }
    let shards = dirs.iter().map(|d| read_shard(d)).collect::<Result<Vec<_>, _>>()?;
    let first = &shards[0];
    let listed: Vec<(&Path, &Value, Shard)> = shards.iter().map(|s| (s.dir.as_path(), &s.request, s.shard)).collect();
    check_shards(&listed, "sweep")?;
    let axes = axes_of(&first.request, &first.dir.join(SHARD_FILE))?;
    let grid = cells(&axes);
    let mut docs: Vec<Option<Value>> = vec![None; grid.len()];
    for s in &shards {
        for (i, d) in &s.cells {
            let slot = docs.get_mut(*i).ok_or_else(|| {
                LabError::Other(format!("{}: cell {i} is beyond the grid's {}", s.dir.display(), grid.len()))
            })?;
            *slot = Some(d.clone());
            let name = cell_dir(&grid[*i]);
            copy_tree(&s.dir.join(&name), &out.join(&name))?;
        }
    }
    let docs = docs
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            d.ok_or_else(|| LabError::Other(format!("merge: no shard holds cell {i} ({})", cell_dir(&grid[i]))))
        })
        .collect::<Result<Vec<_>, _>>()?;
    write_sweep(&first.request, &axes, docs, out)
}

/// Checks that `shards` (folder, request, share) are every share of one request, once each:
/// a share of another request (another `what`), of another count, given twice, or missing
/// is an error naming the folder (or the missing shares).
pub(crate) fn check_shards(shards: &[(&Path, &Value, Shard)], what: &str) -> Result<(), LabError> {
    let Some(&(first_dir, first_req, first)) = shards.first() else {
        return Err(LabError::Other("merge: no shard folders given".into()));
    };
    let count = first.count;
    let mut seen: Vec<Option<&Path>> = vec![None; count];
    for &(dir, req, sh) in shards {
        if req != first_req {
            return Err(LabError::Other(format!(
                "{}: a shard of another {what} than {} (what was asked differs: experiments, lengths, runs or --set)",
                dir.display(),
                first_dir.display()
            )));
        }
        if sh.count != count {
            return Err(LabError::Other(format!(
                "{}: shard {}/{} does not match {}'s {count} shards",
                dir.display(),
                sh.index,
                sh.count,
                first_dir.display()
            )));
        }
        if let Some(other) = seen[sh.index] {
            return Err(LabError::Other(format!(
                "{}: shard {}/{count} given twice (also {})",
                dir.display(),
                sh.index,
                other.display()
            )));
        }
        seen[sh.index] = Some(dir);
    }
    let missing: Vec<String> =
        seen.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(LabError::Other(format!("merge: shard(s) {} missing", missing.join(", "))));
    }
    Ok(())
}

/// Copies the folder `from` into `to` (created), files and sub-folders.
fn copy_tree(from: &Path, to: &Path) -> Result<(), LabError> {
    let io = |p: &Path, e: std::io::Error| LabError::Other(format!("{}: {e}", p.display()));
    std::fs::create_dir_all(to).map_err(|e| io(to, e))?;
    for entry in std::fs::read_dir(from).map_err(|e| io(from, e))? {
        let entry = entry.map_err(|e| io(from, e))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        if entry.file_type().map_err(|e| io(&src, e))?.is_dir() {
            copy_tree(&src, &dst)?;
        } else {
            std::fs::copy(&src, &dst).map_err(|e| io(&src, e))?;
        }
    }
    Ok(())
}

fn cell_fig(f: &Value, k: &str) -> String {
    f.get(k).and_then(Value::as_f64).map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_lists_and_ranges() {
        let a: Axis = "N=200..1000:200".parse().unwrap();
        assert_eq!(a.key, "n");
        assert_eq!(a.values, vec!["200", "400", "600", "800", "1000"]);
        let b: Axis = "beta=0.1,0.5".parse().unwrap();
        assert_eq!(b.values, vec!["0.1", "0.5"]);
        let c: Axis = "gamma=0.1..0.3:0.1".parse().unwrap();
        assert_eq!(c.values, vec!["0.1", "0.2", "0.3"]);
        assert!("beta".parse::<Axis>().is_err());
        assert!("n=5..1:1".parse::<Axis>().is_err());
        assert!("n=1..5:0".parse::<Axis>().is_err());
    }

    #[test]
    fn grid_is_the_cartesian_product_first_axis_slowest() {
        let axes = vec!["a=1,2".parse().unwrap(), "b=x,y,z".parse().unwrap()];
        let g = cells(&axes);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0][0].value, "1");
        assert_eq!(g[0][1].value, "x");
        assert_eq!(g[3][0].value, "2");
        assert_eq!(g[5][1].value, "z");
    }
}
