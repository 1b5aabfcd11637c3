//! Every `summary.json` and `sweep.json` the lab writes, as one typed [`Summary`].
//!
//! The documents themselves are defined beside what writes them: a grid run folder's
//! [`grid::summary::Summary`], a sweep's [`SweepDoc`] (of grid summaries, for the grid's
//! multi-treatment rows), a pen preset's [`PenSummary`], `arena-compare`'s
//! [`CompareSummary`] and `arena-sensitivity`'s [`SensitivitySummary`]. Each is written
//! through `serde_json::to_value` (so the keys come out sorted, as they always have) and
//! reads back with [`Summary::read`]; the committed `docs/reproduction-cache` reads back
//! into them (`tests/cache.rs`).

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::arena_exp::summary::{CompareSummary, PenSummary, SensitivitySummary};
use crate::grid;
use crate::grid::summary::GridDoc;
use crate::sweep::SweepDoc;

/// One summary document of any of the lab's experiments.
#[derive(Clone, Debug)]
pub enum Summary {
    /// A grid experiment's single treatment.
    Grid(Box<grid::summary::Summary>),
    /// A grid experiment's treatments (`sweep.json`).
    GridSweep(Box<SweepDoc<grid::summary::Summary>>),
    /// A pen preset's run folder.
    Pen(Box<PenSummary>),
    /// `arena-compare`.
    Compare(Box<CompareSummary>),
    /// `arena-sensitivity`.
    Sensitivity(Box<SensitivitySummary>),
    /// A document of no type above, kept as written: a sweep over a pen experiment (its
    /// cells are that experiment's documents) or a sweep shard's file.
    Other(Value),
}

impl serde::Serialize for Summary {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_value().serialize(s)
    }
}

impl Summary {
    /// Reads a document by its shape: `cells` (a sweep), the two pen comparisons by name,
    /// `task` (a pen preset), else a grid treatment.
    pub fn read(v: &Value) -> Result<Summary, serde_json::Error> {
        Ok(if v.get("cells").is_some() {
            Summary::GridSweep(Box::new(Deserialize::deserialize(v)?))
        } else if v["experiment"] == "arena-compare" {
            Summary::Compare(Box::new(Deserialize::deserialize(v)?))
        } else if v["experiment"] == "arena-sensitivity" {
            Summary::Sensitivity(Box::new(Deserialize::deserialize(v)?))
        } else if v.get("task").is_some() {
            Summary::Pen(Box::new(Deserialize::deserialize(v)?))
        } else {
            Summary::Grid(Box::new(Deserialize::deserialize(v)?))
        })
    }

    /// [`Summary::read`], or [`Summary::Other`] when the document is none of the typed ones.
    pub fn from_value(v: Value) -> Summary {
        Summary::read(&v).unwrap_or(Summary::Other(v))
    }

    /// A grid experiment's treatments and t-tests (`None` for the other experiments).
    pub fn grid(&self) -> Option<GridDoc> {
        match self {
            Summary::Grid(s) => Some(GridDoc::of_one(s)),
            Summary::GridSweep(d) => Some(GridDoc::of_sweep((**d).clone())),
            _ => None,
        }
    }

    /// Which of the documents it is: `grid`, `grid-sweep`, `pen`, `arena-compare` or
    /// `arena-sensitivity`.
    pub fn kind(&self) -> &'static str {
        match self {
            Summary::Grid(_) => "grid",
            Summary::GridSweep(_) => "grid-sweep",
            Summary::Pen(_) => "pen",
            Summary::Compare(_) => "arena-compare",
            Summary::Sensitivity(_) => "arena-sensitivity",
            Summary::Other(_) => "other",
        }
    }

    /// The document as written (keys sorted).
    pub fn to_value(&self) -> Value {
        let v = match self {
            Summary::Grid(s) => serde_json::to_value(s),
            Summary::GridSweep(s) => serde_json::to_value(s),
            Summary::Pen(s) => serde_json::to_value(s),
            Summary::Compare(s) => serde_json::to_value(s),
            Summary::Sensitivity(s) => serde_json::to_value(s),
            Summary::Other(v) => Ok(v.clone()),
        };
        // Plain data with string keys always serialises.
        v.unwrap_or_default()
    }
}

/// A typed summary as the document written (keys sorted; plain data always serialises).
pub(crate) fn to_value<T: serde::Serialize>(doc: &T) -> Value {
    serde_json::to_value(doc).unwrap_or_default()
}

/// A Welch test's outcome as every summary writes it, beside the samples' labels and means
/// of the document's own test type: `t`, `df`, `t_crit`, `p` null when the test is
/// undefined (a sample of fewer than two values, or no spread in either), and then not
/// significant.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Welch {
    /// Welch's t.
    pub t: Option<f64>,
    /// Degrees of freedom.
    pub df: Option<f64>,
    /// Critical t at the test's level.
    pub t_crit: Option<f64>,
    /// Two-tailed p.
    pub p: Option<f64>,
    /// Significant at the test's level.
    pub significant: bool,
}

impl Welch {
    /// The outcome of [`crate::stats::welch`] (a figure that is not finite is undefined).
    pub fn of(r: Option<&crate::stats::TTest>) -> Welch {
        let finite = |x: f64| x.is_finite().then_some(x);
        match r {
            Some(r) => Welch {
                t: finite(r.t),
                df: finite(r.df),
                t_crit: finite(r.t_crit),
                p: finite(r.p),
                significant: r.significant,
            },
            None => Welch::default(),
        }
    }
}
