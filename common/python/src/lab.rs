//! The lab's experiments by name, as the CLI's `lcsbot lab list` and `lcsbot lab run`.
use lab::{Override, RunOptions};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Every experiment: (name, system, one-line description).
#[pyfunction]
pub fn lab_list() -> Vec<(String, String, String)> {
    lab::catalogue::all().iter().map(|e| (e.name().to_string(), e.system().to_string(), e.describe())).collect()
}

/// Runs experiment `name` into the folder `out` and returns its `summary.json` as text.
/// `runs` = None keeps the preset's; `set` maps keys to values as `--set` takes them.
/// The interpreter lock is released while the runs go (on all cores unless `threads`).
#[pyfunction]
#[pyo3(signature = (name, out, runs = None, set = None, threads = None))]
pub fn lab_run(
    py: Python<'_>,
    name: &str,
    out: PathBuf,
    runs: Option<usize>,
    set: Option<&Bound<'_, PyDict>>,
    threads: Option<usize>,
) -> PyResult<String> {
    let mut overrides = Vec::new();
    if let Some(set) = set {
        for (k, v) in set.iter() {
            let key: String =
                k.extract().map_err(|_| PyValueError::new_err("set: keys must be strings (parameter names)"))?;
            let value = crate::systems::value_text(&v)?;
            overrides.push(Override { key: key.to_ascii_lowercase(), value });
        }
    }
    if runs == Some(0) {
        return Err(PyValueError::new_err("runs = 0: at least one run"));
    }
    let name = name.to_string();
    let result = py.detach(move || {
        let cat = lab::catalogue::all();
        let exp = lab::experiment::find(&cat, &name)?;
        let opts = RunOptions {
            runs,
            overrides,
            out_dir: out,
            threads: threads.unwrap_or_else(|| lab::runner::default_threads(usize::MAX)),
            progress: &|_, _| {},
        };
        exp.run(&opts)
    });
    match result {
        Ok(report) => serde_json::to_string(&report.summary).map_err(|e| PyRuntimeError::new_err(e.to_string())),
        Err(e @ (lab::LabError::UnknownExperiment { .. } | lab::LabError::Key(_))) => {
            Err(PyValueError::new_err(e.to_string()))
        }
        Err(e) => Err(PyRuntimeError::new_err(e.to_string())),
    }
}
