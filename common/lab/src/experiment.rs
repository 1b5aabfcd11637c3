//! The experiment catalogue: every named experiment, its options, and what a run returns.
//!
//! An [`Experiment`] is a named preset (system, world, parameters, length, runs). Running one
//! writes a run folder (the exact parameters used, per-trial CSV, `summary.json`, SVG plots and
//! `summary.md`) and returns a [`RunReport`]. Grid-world and arena experiments implement the
//! same trait, so the CLI lists and runs them alike.

use std::path::PathBuf;

/// Why an experiment could not be run.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// No experiment has that name.
    #[error("unknown experiment '{name}'; valid names: {}", valid.join(", "))]
    UnknownExperiment {
        /// The name asked for.
        name: String,
        /// Every valid name.
        valid: Vec<String>,
    },
    /// A `--set KEY=VALUE` override names no parameter of the experiment, has a bad value,
    /// or is not of that form (the arena's and the grid's experiments alike).
    #[error(transparent)]
    Key(#[from] crate::KeyError),
    /// Writing the run folder failed.
    #[error(transparent)]
    Write(#[from] crate::out::WriteError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// Anything else, with context.
    #[error("{0}")]
    Other(String),
}

/// One `--set KEY=VALUE` override, key lower-cased.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Parameter name (lower case).
    pub key: String,
    /// Value as written.
    pub value: String,
}

/// `overrides` with every `params` (a named parameter set) moved to the front, the rest in
/// their order ([`lcs::settings::named_first`]): a set is applied before the other `--set`
/// keys, so those override it.
pub fn params_first(overrides: &[Override]) -> Vec<Override> {
    lcs::settings::named_first(overrides, |o| o.key.as_str())
}

impl std::str::FromStr for Override {
    type Err = LabError;
    fn from_str(s: &str) -> Result<Self, LabError> {
        let (key, value) = lcs::settings::parse_assignment(s)?;
        Ok(Override { key, value })
    }
}

/// How to run an experiment.
pub struct RunOptions<'a> {
    /// Number of independent runs (seeds `0..runs`); `None` = the preset's.
    pub runs: Option<usize>,
    /// Parameter overrides, applied in order after the preset.
    pub overrides: Vec<Override>,
    /// Folder to write into (created).
    pub out_dir: PathBuf,
    /// Worker threads.
    pub threads: usize,
    /// Called as runs finish: (finished, total).
    pub progress: &'a (dyn Fn(usize, usize) + Sync),
}

/// What a finished experiment reports to the caller.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The run folder.
    pub out_dir: PathBuf,
    /// A short Markdown table of the results (also written as `summary.md`).
    pub summary_md: String,
    /// The `summary.json` (or `sweep.json`) document, typed.
    pub summary: crate::summary::Summary,
}

/// A named, runnable experiment.
pub trait Experiment: Sync {
    /// The name used on the command line.
    fn name(&self) -> &str;
    /// The classifier system (or baseline) it runs: `zcs`, `xcs`, `tcs`, `xtcs`, `qlearn`.
    fn system(&self) -> &str;
    /// One line: world, parameters, length, runs.
    fn describe(&self) -> String;
    /// Runs it and writes the run folder.
    fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError>;
    /// The version of what it measures, part of the request a cached report entry must
    /// match ([`crate::report::RESULTS_VERSION`] for the grid worlds; the pen's experiments
    /// have [`crate::report::PEN_RESULTS_VERSION`], so a change to the pen reruns only them).
    fn results_version(&self) -> u32 {
        crate::report::RESULTS_VERSION
    }
}

/// Finds an experiment by name in a catalogue, or lists the valid names.
pub fn find<'a>(catalogue: &'a [Box<dyn Experiment>], name: &str) -> Result<&'a dyn Experiment, LabError> {
    catalogue.iter().find(|e| e.name() == name).map(|e| e.as_ref()).ok_or_else(|| LabError::UnknownExperiment {
        name: name.to_string(),
        valid: catalogue.iter().map(|e| e.name().to_string()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_parse_and_reject() {
        let o: Override = "Beta = 0.85".parse().unwrap();
        assert_eq!(o, Override { key: "beta".into(), value: "0.85".into() });
        assert!(matches!("beta".parse::<Override>(), Err(LabError::Key(crate::KeyError::BadOverride(_)))));
        assert!(matches!("=3".parse::<Override>(), Err(LabError::Key(crate::KeyError::BadOverride(_)))));
    }
}
