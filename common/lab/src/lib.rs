//! The experiment engine of lcsbot.
//!
//! Named presets for every experiment of the study, run over seeds `0..R` on all cores,
//! with per-trial records, windowed curves averaged over runs, Welch t-tests, SVG plots and a
//! machine-readable `summary.json` per run folder.
//!
//! ```
//! // Welch's t-test between two treatments, at 95%:
//! let r = lab::stats::welch(&[1.0, 2.0, 3.0, 4.0], &[3.0, 4.0, 5.0, 6.0], 0.05).unwrap();
//! assert!(r.t < 0.0 && r.t_crit > 2.0);
//! ```
//!
//! # Layout
//! - [`experiment`]: the [`Experiment`] trait, run options, overrides, errors.
//! - [`sweep`]: grids of parameter values over any experiment, `sweep.json`, heat-maps.
//! - [`summary`]: every `summary.json` and `sweep.json` as one typed [`summary::Summary`].
//! - [`stats`]: mean, sd, Welch's t-test with critical values for fractional df.
//! - [`curves`]: trailing-window means, averaging over runs.
//! - [`runner`]: seeded jobs over all cores, results in seed order.
//! - [`plot`]: SVG line plots with bands and optimum lines; heat-maps.
//! - [`out`]: atomic file writes, CSV, the run-folder writer (re-exported from `runfolder`).
//! - [`catalogue`]: every experiment by name (grid and arena) and the report's sections, in order.
//! - [`grid`]: the grid-world experiments (ZCS and XCS on gridworlds.md), by name.
//! - [`arena_exp`]: the robot-arena experiments (TCS, X-TCS, Q-learning in the simulated pen), by name.
//! - [`findings`]: the study's reported results beside lcsbot's, one verdict rule for all.
//! - [`investigations`]: the report's sections on what does not yet reproduce, and why.
//! - [`notes`]: the report's hand-written notes, their figures filled from the entries.
//! - [`report`]: `docs/reproduction.md`: every experiment run and tabulated, by sections (the
//!   grid's and the arena's sections are in [`grid::report`] and [`arena_exp::report`]).
//!
//! # Results and the direction of dependency
//!
//! Every `summary.json` and `sweep.json` is a serde struct beside the code that writes it
//! ([`grid::summary`], [`arena_exp::summary`], [`sweep::SweepDoc`]; [`summary::Summary`] is
//! any of them, and what [`RunReport::summary`] carries), written through
//! `serde_json::to_value` (keys sorted) and read back by field; `tests/cache.rs` reads the
//! committed `docs/reproduction-cache` into them. Only
//! [`findings`] and [`notes`] still look figures up by a dotted path, because the path is
//! data (written in `docs/study-findings.toml` and the notes), and a sweep over any
//! experiment reads its cells' `final` figures by name, since the cells' type is the base
//! experiment's.
//!
//! The modules depend one way: the summary types (with what is computed from them alone:
//! [`grid::summary::at_optimum`], the grid's t-tests) are leaves; [`report`] (the report's
//! engine: entries, cache, scheduling, header) reads them and defines [`report::Section`];
//! the sections ([`grid::report`], [`arena_exp::report`], [`investigations`]) use
//! [`report`]'s types, and [`catalogue`] lists them. [`report`] imports no section module.
#![deny(missing_docs)]

pub mod arena_exp;
pub mod catalogue;
pub mod curves;
pub mod experiment;
pub mod findings;
pub mod grid;
pub mod investigations;
pub mod notes;
pub mod plot;
pub mod report;
pub mod runner;
pub mod stats;
pub mod summary;
pub mod sweep;

/// Atomic file writes, CSV and the run-folder writer (the `lcsbot-runfolder` crate, which the
/// runtime uses without the lab).
pub use runfolder as out;

pub use experiment::{Experiment, LabError, Override, RunOptions, RunReport};
/// The errors of `--set KEY=VALUE` overrides: the settings engine's, shared with the arena
/// (`arena::keys`), the graph's `[run] set` and the system configs.
pub use lcs::settings::KeyError;
