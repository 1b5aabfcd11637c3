//! The choices the study's corrected reading replaced stay reachable: the settings that
//! restore every old choice reproduce, byte for byte, per-trial records made with the code
//! before the change (`tests/fixtures/before-fidelity/*.csv`, written by that code's
//! `lcsbot lab run ... --runs 1` with the lengths below).
//!
//! Old choices and the keys restoring them — XCS in the grid: the printed table
//! (`params=thesis-table`: nu 0.1, F_I 10), Wilson 1995's exploit (`exploit_learns=false`),
//! no children's error reduction (`offspring_error_factor=1`), niche mutation
//! (`mutation=niche`), the last \[A\] of a cut-off trial updated (`cutoff=terminal`) and the
//! problem's own step limit (`step_limit=problem`); X-TCS in the pen: the first three, turns
//! on the spot (`sim.physics.turn=spin`), the old lamp (`sim.physics.lamp_intensity=100`,
//! `sim.physics.ambient_lux=20`) and the bumper reading before the pen's results version 3
//! (`bumper_reading=press_or_forward`).

use std::path::{Path, PathBuf};

use lab::experiment::find;
use lab::{Override, RunOptions};

const GRID_OLD: &[&str] = &[
    "params=thesis-table",
    "exploit_learns=false",
    "offspring_error_factor=1",
    "mutation=niche",
    "cutoff=terminal",
    "step_limit=problem",
];
const ARENA_OLD: &[&str] = &[
    "params=thesis-table",
    "exploit_learns=false",
    "offspring_error_factor=1",
    "sim.physics.turn=spin",
    "sim.physics.lamp_intensity=100",
    "sim.physics.ambient_lux=20",
    "bumper_reading=press_or_forward",
];

fn run(name: &str, own: &[&str], old: &[&str]) -> (String, String) {
    let mut cat = lab::grid::catalogue();
    cat.extend(lab::arena_exp::catalogue());
    let e = find(&cat, name).unwrap();
    let dir: PathBuf = std::env::temp_dir().join(format!("lcsbot-before-fidelity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // The old keys last on purpose: a named set applies first whatever its place.
    let overrides: Vec<Override> = own.iter().chain(old).map(|s| s.parse().unwrap()).collect();
    let opts = RunOptions { runs: Some(1), overrides, out_dir: dir.clone(), threads: 1, progress: &|_, _| {} };
    e.run(&opts).unwrap();
    let got = std::fs::read_to_string(dir.join("trials.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/before-fidelity").join(format!("{name}.csv"));
    (got, std::fs::read_to_string(fixture).unwrap())
}

#[test]
fn old_settings_reproduce_xcs_woods1_before_the_change() {
    let (got, want) = run("xcs-woods1", &["trials=30"], GRID_OLD);
    assert_eq!(got, want);
    // And the new defaults do not: the comparison can fail.
    let (new, want) = run("xcs-woods1", &["trials=30"], &[]);
    assert_ne!(new, want);
}

#[test]
fn old_settings_reproduce_xcs_maze5em_before_the_change() {
    let (got, want) = run("xcs-maze5em", &["trials=4", "n=6400", "p_hash=0.33", "explore=roulette"], GRID_OLD);
    assert_eq!(got, want);
}

#[test]
fn old_settings_reproduce_xtcs_one_and_two_before_the_change() {
    for name in ["xtcs-one", "xtcs-two"] {
        let (got, want) = run(name, &["trials=8"], ARENA_OLD);
        assert_eq!(got, want, "{name}");
    }
    let (new, want) = run("xtcs-two", &["trials=8"], &[]);
    assert_ne!(new, want);
}
