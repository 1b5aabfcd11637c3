//! Wall time of `lcsbot lab run xtcs-two`: 5 runs × 200 trials, faithful wander home, on
//! all cores, and the ratio of simulated to wall time (issue 5, item 7: under 60 s on the
//! 2-core machine). Writes the run folder to a temporary directory, removed afterwards.
//!
//! `cargo bench -p lcsbot-lab --bench arena` (release). Options: `--runs N`, `--threads N`,
//! `--experiment NAME`, and `--set KEY=VALUE` as on the CLI.
use lab::arena_exp::ArenaExperiment;
use lab::{Experiment, Override, RunOptions};

fn main() {
    if let Err(e) = real_main() {
        eprintln!("arena bench: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut name, mut runs, mut threads, mut overrides) = ("xtcs-two".to_string(), None, None, Vec::new());
    while let Some(a) = args.next() {
        let mut val = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--experiment" => name = val()?,
            "--runs" => runs = Some(val()?.parse::<usize>().map_err(|e| e.to_string())?),
            "--threads" => threads = Some(val()?.parse::<usize>().map_err(|e| e.to_string())?),
            "--set" => overrides.push(val()?.parse::<Override>().map_err(|e| e.to_string())?),
            // cargo bench passes --bench; libtest-style filters are ignored.
            _ => {}
        }
    }
    let exp = ArenaExperiment::new(&name).ok_or_else(|| format!("no arena experiment {name}"))?;
    let runs_n = runs.unwrap_or(exp.default_runs());
    let threads = threads.unwrap_or_else(|| lab::runner::default_threads(runs_n));
    let out_dir = std::env::temp_dir().join(format!("lcsbot-arena-bench-{}", std::process::id()));
    let progress = |_: usize, _: usize| {};
    let opts = RunOptions { runs, overrides, out_dir: out_dir.clone(), threads, progress: &progress };
    let t0 = std::time::Instant::now();
    let report = exp.run(&opts).map_err(|e| e.to_string())?;
    let total_s = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out_dir);
    let lab::summary::Summary::Pen(s) = &report.summary else {
        return Err(format!("{name}: not a pen summary ({})", report.summary.kind()));
    };
    let (runs_wall, sim) = (s.wall_s, s.sim_time_s);
    let trials: usize = s.per_run.iter().map(|r| r.trials).sum();
    println!("arena bench: {name}, {runs_n} runs, {trials} trials in all, {threads} threads");
    println!("  wall time of the runs:           {runs_wall:8.2} s");
    println!("  wall time incl. writing folder:  {total_s:8.2} s (target < 60 s)");
    println!("  simulated time:                  {sim:8.0} s ({:.2} h)", sim / 3600.0);
    println!("  simulated / wall:                {:8.0} x", sim / runs_wall);
    println!("  simulated / wall, per core:      {:8.0} x", sim / runs_wall / threads as f64);
    let f = &s.final_figures.figures;
    println!(
        "  final: success % all {:?}, exploit {:?}, explore {:?}",
        f.success_pct_all, f.success_pct_exploit, f.success_pct_explore
    );
    Ok(())
}
