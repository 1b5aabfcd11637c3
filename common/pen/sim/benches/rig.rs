//! Speed of the in-process rig: 200 trials of the two-objective X-TCS task (xtcs-two
//! preset: N = 2000, sigma = 0.05, eta = 0.1, faithful wander home), one run per seed,
//! single-threaded. Prints wall time, simulated time and their ratio per run.
//!
//! `cargo bench -p lcsbot-arena-sim --bench rig [-- RUNS]` (default 5 runs, seeds 1..=RUNS).
use std::time::Instant;

fn main() {
    let runs: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(5);
    let cfg = match arena::preset("xtcs-two") {
        Some(c) => arena::RigExperiment { capture: Vec::new(), ..c },
        None => {
            eprintln!("no xtcs-two preset");
            std::process::exit(2);
        }
    };
    let (mut wall_sum, mut sim_sum) = (0.0, 0.0);
    for seed in 1..=runs {
        let t = Instant::now();
        let r = match arena::run(&cfg, seed) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("seed {seed}: {e}");
                std::process::exit(1);
            }
        };
        let wall = t.elapsed().as_secs_f64();
        let ok = r.trials.iter().filter(|t| t.success).count();
        println!(
            "xtcs-two seed {seed}: {} trials, wall {wall:.3} s, simulated {:.0} s, sim/wall {:.0}x, success {ok}/{}",
            r.trials.len(),
            r.sim_time_s,
            r.sim_time_s / wall,
            r.trials.len()
        );
        wall_sum += wall;
        sim_sum += r.sim_time_s;
    }
    println!(
        "total: {runs} runs, wall {wall_sum:.3} s ({:.3} s per run), simulated {sim_sum:.0} s ({:.1} h), sim/wall {:.0}x",
        wall_sum / runs as f64,
        sim_sum / 3600.0,
        sim_sum / wall_sum
    );
}
