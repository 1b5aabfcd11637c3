//! The extension module `lcsbot._lcsbot`: the four classifier systems, the grid worlds, the
//! pen and the lab, for Python. The Python package `lcsbot` (in `python/`) wraps it: typed
//! stubs, numpy views of populations, and the Gymnasium environments.
//!
//! Every error the Rust side can report reaches Python as an exception: a bad key, value,
//! type or shape as `ValueError` naming the parameter; a state file that cannot be read as
//! `OSError` or `ValueError` naming the file; a misuse of a system's step protocol as
//! `RuntimeError`. Nothing here panics on what Python passes in.
use pyo3::prelude::*;

mod args;
mod lab;
mod systems;
mod vec;
mod worlds;

/// The extension module.
#[pymodule]
fn _lcsbot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<systems::Zcs>()?;
    m.add_class::<systems::Xcs>()?;
    m.add_class::<systems::Tcs>()?;
    m.add_class::<systems::Xtcs>()?;
    m.add_class::<worlds::GridWorld>()?;
    m.add_class::<worlds::Pen>()?;
    m.add_class::<vec::GridVec>()?;
    m.add_class::<vec::PenVec>()?;
    m.add_function(wrap_pyfunction!(worlds::grid_problems, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::pen_presets, m)?)?;
    m.add_function(wrap_pyfunction!(lab::lab_list, m)?)?;
    m.add_function(wrap_pyfunction!(lab::lab_run, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
