//! The lamp against the ambient light: the lamp-to-ambient ratio at home, the calibration
//! ends, and the scaled LDR inputs at the home tile's centre facing the lamp and facing
//! away, for the default pen, the old pen (100 lx·m² against 20 lx) and a range of ratios.
//!
//! `cargo run --release -p lcsbot-arena-sim --example contrast -- [SEED]`
use arena::world::HOME_CENTRE_XY;
use arena::{PhysicsConfig, Pose, World};

fn show(label: &str, physics: PhysicsConfig, seed: u64) {
    let mut cfg = arena::preset("xtcs-one").expect("preset");
    cfg.trials = 1;
    cfg.teleport_home = true;
    cfg.capture = Vec::new();
    cfg.sim.physics = physics.clone();
    let r = match arena::run(&cfg, seed) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{label}: {e}");
            std::process::exit(1);
        }
    };
    let Some(cal) = r.calibration else {
        eprintln!("{label}: no calibration");
        std::process::exit(1);
    };
    let at = |heading: f64| {
        let w = World::new(physics.clone(), seed, Pose { x: HOME_CENTRE_XY.0, y: HOME_CENTRE_XY.1, heading })
            .expect("world");
        let ohm = [0, 1, 2].map(|i| w.ldr_ohm(i) as f32);
        cal.scale_all(&ohm)
    };
    let facing = at(std::f64::consts::FRAC_PI_2);
    let away = at(-std::f64::consts::FRAC_PI_2);
    println!(
        "{label}: lamp {:.0} lx·m², ambient {:.1} lx, lamp at home {:.1} lx, ratio {:.2}; calibration bright {:.0?} Ω dark {:.0?} Ω; home facing lamp {:.3?}, facing away {:.3?}, centre contrast {:.3}",
        physics.lamp_intensity,
        physics.ambient_lux,
        physics.lamp_lux_at_home(),
        physics.lamp_ratio_at_home(),
        cal.bright_ohm,
        cal.dark_ohm,
        facing,
        away,
        facing[1] - away[1]
    );
}

fn main() {
    let seed: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    show("default", PhysicsConfig::default(), seed);
    show("old pen", PhysicsConfig { lamp_intensity: 100.0, ambient_lux: 20.0, ..PhysicsConfig::default() }, seed);
    for ratio in [0.85, 1.0, 2.0, 5.0, 10.0, 20.0] {
        let mut p = PhysicsConfig::default();
        p.set_lamp_ratio_at_home(ratio);
        show(&format!("ratio {ratio}"), p, seed);
    }
}
