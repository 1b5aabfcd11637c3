//! A quick look at the rig experiments: success rates over the last trials, time to goal,
//! actions and return-home time, per preset and seed.
//!
//! `cargo run --release -p lcsbot-arena-sim --example quick -- [TRIALS] [SEEDS] [PRESET...] [--timeout-zero] [--lamp=LX_M2]`
fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let timeout_zero = args.iter().any(|a| a == "--timeout-zero");
    args.retain(|a| a != "--timeout-zero");
    let lamp: Option<f64> = args.iter().find_map(|a| a.strip_prefix("--lamp=").and_then(|v| v.parse().ok()));
    args.retain(|a| !a.starts_with("--lamp="));
    let trials: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(200);
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let names: Vec<&str> = if args.len() > 2 {
        args[2..].iter().map(|s| s.as_str()).collect()
    } else {
        vec!["xtcs-two", "tcs-two", "xtcs-one", "tcs-one"]
    };
    for name in names {
        let Some(mut cfg) = arena::preset(name) else {
            eprintln!("unknown preset {name}; known: {:?}", arena::PRESETS);
            std::process::exit(2);
        };
        cfg.trials = trials;
        // Keep every path, to tell timeouts spent on the spot from timeouts spent driving.
        cfg.capture = (0..trials as u32).collect();
        cfg.protocol.timeout_as_zero_reward = timeout_zero;
        if let Some(i) = lamp {
            cfg.sim.physics.lamp_intensity = i;
        }
        for seed in 1..=seeds {
            let r = match arena::run(&cfg, seed) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("{name} seed {seed}: {e}");
                    std::process::exit(1);
                }
            };
            let n = r.trials.len();
            let last = &r.trials[n.saturating_sub(40)..];
            let pct = |v: &[&arena::ArenaTrial]| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    100.0 * v.iter().filter(|t| t.success).count() as f64 / v.len() as f64
                }
            };
            let all: Vec<_> = last.iter().collect();
            let exploit: Vec<_> = last.iter().filter(|t| !t.explore).collect();
            let explore: Vec<_> = last.iter().filter(|t| t.explore).collect();
            let ttg: Vec<f64> = last.iter().filter(|t| t.success).filter_map(|t| t.time_to_goal_s).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let acts: Vec<f64> = last.iter().map(|t| f64::from(t.actions)).collect();
            let home: Vec<f64> = r.trials.iter().map(|t| t.return_home_s).collect();
            let stuck = r
                .trajectories
                .iter()
                .filter(|tr| r.trials[tr.trial as usize].goal.is_none())
                .filter(|tr| {
                    let len: f64 = tr.points.windows(2).map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y)).sum();
                    len < 0.5
                })
                .count();
            let timeouts = r.trials.iter().filter(|t| t.goal.is_none()).count();
            let goals = |tile| last.iter().filter(|t| t.goal == Some(tile)).count();
            println!(
                "{name} seed {seed}: last {} trials: success all {:.0}% exploit {:.0}% explore {:.0}%; goals black {} white {} none {}; time to goal {:.1} s; actions {:.0}; home {:.0} s; total successes {}/{n}; timeouts {timeouts}/{n} of which {stuck} on the spot (path < 0.5 m); band {:.2?}",
                last.len(),
                pct(&all),
                pct(&exploit),
                pct(&explore),
                goals(msgs::Tile::Black),
                goals(msgs::Tile::White),
                last.iter().filter(|t| t.goal.is_none()).count(),
                mean(&ttg),
                mean(&acts),
                mean(&home),
                r.trials.iter().filter(|t| t.success).count(),
                r.optimal_band_s
            );
        }
    }
}
