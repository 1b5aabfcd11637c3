//! Dumps every per-trial record of a few short runs (Debug), for byte-for-byte comparisons
//! of behaviour across code changes.
//!
//! `cargo run --release -p lcsbot-arena-sim --example records -- [TRIALS] [SEEDS] [PRESET...] [--old]`
//!
//! `--old` restores the pen of before arc turns and the stated lamp: turns on the spot, a
//! lamp of 100 lx·m² against 20 lx ambient (the lab's `--set sim.physics.turn=spin
//! sim.physics.lamp_intensity=100 sim.physics.ambient_lux=20`).
fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let old = args.iter().any(|a| a == "--old");
    args.retain(|a| a != "--old");
    let trials: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(8);
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let names: Vec<&str> = if args.len() > 2 {
        args[2..].iter().map(|s| s.as_str()).collect()
    } else {
        vec!["xtcs-one", "xtcs-two", "tcs-one", "tcs-two"]
    };
    for name in names {
        let Some(mut cfg) = arena::preset(name) else {
            eprintln!("unknown preset {name}");
            std::process::exit(2);
        };
        cfg.trials = trials;
        cfg.capture = (0..trials as u32).collect();
        if old {
            cfg.sim.physics.turn = arena::Turn::Spin;
            cfg.sim.physics.lamp_intensity = 100.0;
            cfg.sim.physics.ambient_lux = 20.0;
        }
        for seed in 1..=seeds {
            let r = match arena::run(&cfg, seed) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("{name} seed {seed}: {e}");
                    std::process::exit(1);
                }
            };
            println!("# {name} seed {seed}");
            for t in &r.trials {
                println!("{t:?}");
            }
            println!("calibration {:?}", r.calibration);
            println!("sim_time_s {:?}", r.sim_time_s);
            println!("stats {:?}", r.stats);
            for tr in &r.trajectories {
                println!("path {} {:?}", tr.trial, tr.points);
            }
        }
    }
}
