//! Every experiment the lab knows, grid and arena, and the report's sections: what the CLI
//! (`lcsbot lab list/run/report`) and the Python package (`lcsbot.lab`) list and run.
use crate::Experiment;

/// The whole catalogue, in listing order.
pub fn all() -> Vec<Box<dyn Experiment>> {
    let mut v: Vec<Box<dyn Experiment>> = Vec::new();
    v.extend(crate::grid::catalogue());
    v.extend(crate::arena_exp::catalogue());
    v
}

/// The sections of `lcsbot lab report`, in order.
pub fn report_sections() -> Vec<crate::report::Section> {
    let mut s = Vec::new();
    s.extend(crate::grid::report_sections());
    s.extend(crate::arena_exp::report_sections());
    s.extend(crate::investigations::report_sections());
    s
}
