//! Grid-world throughput, single-threaded: environment steps/s and trials/s of whole runs
//! (learner + environment + per-trial records), as `lcsbot lab run` drives them.
//!
//! `cargo bench -p lcsbot-lab --bench grid` prints one line per configuration: steps/s and
//! trials/s by wall time and by the process's CPU time (the same on an idle machine; on a
//! shared one the CPU-time figures are the ones to compare). The issue's
//! targets (10x the C library xcsf on the same maze and protocol): 60,000 steps/s for XCS
//! on maze5 at N = 1000 and 31,000 at N = 2000.
//!
//! Each configuration is timed over a fixed number of trials from an empty population (so
//! the figures include the early, long, random-walk-like trials and the population's
//! growth to N). `GRID_BENCH_SCALE` (default 1) multiplies the trial counts;
//! `GRID_BENCH_REPEAT` (default 1) runs each configuration that many times on seeds 0, 1, ...
//! and sums them; arguments after `--` keep only the cases whose name contains one of them
//! (`cargo bench -p lcsbot-lab --bench grid -- maze5em`). XCS runs
//! twice on lcs.md's defaults (exploit trials learning, 50-step trials, free mutation):
//! with the study's printed nu = 0.1 and with the default nu = 5 (the xcsf default, the
//! reference's protocol).

use std::time::Instant;

use gridworld::ProblemKind;
use lab::grid::engine;
use lab::grid::Settings;

/// CPU seconds this thread has run, from `/proc/thread-self/schedstat` (nanoseconds), so the
/// figures hold on a machine shared with other work (wall time counts the waits for a core).
/// `None` where `/proc` is absent.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

struct Case {
    name: String,
    settings: Settings,
}

fn xcs(problem: ProblemKind, n: &str, nu: &str, exploit_trials: usize) -> Settings {
    let mut s = Settings::xcs(problem);
    s.set("bench", "nu", nu).expect("valid");
    s.set("bench", "n", n).expect("valid");
    s.set("bench", "explore", "random").expect("valid");
    s.set("bench", "cell_bits", "3").expect("valid");
    s.trials = exploit_trials;
    s
}

fn main() {
    let scale: f64 = std::env::var("GRID_BENCH_SCALE").ok().and_then(|v| v.parse().ok()).unwrap_or(1.0);
    let repeat: u64 = std::env::var("GRID_BENCH_REPEAT").ok().and_then(|v| v.parse().ok()).unwrap_or(1).max(1);
    // cargo bench passes `--bench`; every other argument is a filter on the case names.
    let filters: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let t = |n: usize| ((n as f64 * scale).round() as usize).max(10);
    let mut zcs = Settings::zcs(ProblemKind::Woods1);
    zcs.trials = t(2000);
    let mut cases = vec![];
    for nu in ["0.1", "5"] {
        let name = |what: &str| format!("xcs {what} nu={nu}");
        cases.push(Case { name: name("maze5 N=1000"), settings: xcs(ProblemKind::Maze5, "1000", nu, t(2000)) });
        cases.push(Case { name: name("maze5 N=2000"), settings: xcs(ProblemKind::Maze5, "2000", nu, t(2000)) });
        cases.push(Case { name: name("woods1 N=800"), settings: xcs(ProblemKind::Woods1, "800", nu, t(4000)) });
        cases
            .push(Case { name: name("maze5em N=6400"), settings: xcs(ProblemKind::Maze5emType1, "6400", nu, t(1000)) });
    }
    cases.push(Case { name: "zcs woods1 N=400".into(), settings: zcs });
    println!(
        "{:<28} {:>8} {:>10} {:>7} {:>7} {:>10} {:>9} {:>12} {:>11}",
        "case", "trials", "env steps", "wall s", "cpu s", "steps/s", "trials/s", "steps/cpu-s", "trials/cpu-s"
    );
    for c in cases.iter().filter(|c| filters.is_empty() || filters.iter().any(|f| c.name.contains(f.as_str()))) {
        let problem = c.settings.check().expect("bench settings are valid");
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let (mut trials, mut steps) = (0usize, 0u64);
        for seed in 0..repeat {
            let out = engine::run(&c.settings, &problem, seed).expect("run");
            trials += out.trials.len();
            steps += out.steps;
        }
        let secs = t0.elapsed().as_secs_f64();
        let cpu = match (c0, cpu_seconds()) {
            (Some(a), Some(b)) if b > a => b - a,
            _ => f64::NAN,
        };
        let (trials_n, steps_n) = (trials, steps);
        let (trials, steps) = (trials as f64, steps as f64);
        println!(
            "{:<28} {:>8} {:>10} {:>7.2} {:>7.2} {:>10.0} {:>9.0} {:>12.0} {:>11.0}",
            c.name,
            trials_n,
            steps_n,
            secs,
            cpu,
            steps / secs,
            trials / secs,
            steps / cpu,
            trials / cpu
        );
    }
}
