//! Every experiment the CLI knows, from every part of the lab.
use lab::Experiment;

/// The whole catalogue, in listing order.
pub fn all() -> Vec<Box<dyn Experiment>> {
    let mut v: Vec<Box<dyn Experiment>> = Vec::new();
    v.extend(lab::grid::catalogue());
    v.extend(lab::arena_exp::catalogue());
    v
}

/// The sections of `lcsbot lab report`, in order.
pub fn report_sections() -> Vec<lab::report::Section> {
    let mut s = Vec::new();
    s.extend(lab::grid::report_sections());
    s.extend(lab::arena_exp::report_sections());
    s
}
