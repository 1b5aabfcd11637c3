//! Draws the pen with the robot's path for the first, middle and last trial of a preset.
//!
//! `cargo run --release -p lcsbot-arena-sim --example pen -- PRESET SEED OUT.svg [TRIALS]`
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("xtcs-two");
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let out = args.get(2).cloned().unwrap_or_else(|| format!("{name}-{seed}.svg"));
    let Some(mut cfg) = arena::preset(name) else {
        eprintln!("unknown preset {name}; known: {:?}", arena::PRESETS);
        std::process::exit(2);
    };
    if let Some(n) = args.get(3).and_then(|s| s.parse::<usize>().ok()) {
        cfg.trials = n;
        cfg.capture = vec![0, (n / 2) as u32, n.saturating_sub(1) as u32];
    }
    let r = match arena::run(&cfg, seed) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let labels: Vec<String> = r
        .trajectories
        .iter()
        .map(|t| {
            let rec = &r.trials[t.trial as usize];
            format!(
                "trial {} {} e={:.2} {}",
                t.trial,
                if rec.explore { "explore" } else { "exploit" },
                rec.energy,
                rec.goal.map(|g| g.name()).unwrap_or("timeout")
            )
        })
        .collect();
    let svg = arena::pen_svg(&format!("{name}, seed {seed}"), &r.trajectories, &labels);
    if let Err(e) = std::fs::write(&out, svg) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!("wrote {out}");
}
