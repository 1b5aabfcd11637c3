//! `--set` overrides of the arena experiments: they apply, and bad ones are refused with
//! the right error.
use lab::arena_exp::ArenaExperiment;
use lab::{Experiment, LabError, Override, RunOptions};

fn o(s: &str) -> Override {
    s.parse().unwrap()
}

fn exp(name: &str) -> ArenaExperiment {
    ArenaExperiment::new(name).unwrap()
}

#[test]
fn catalogue_names_are_the_presets_plus_the_comparison_and_the_sensitivity() {
    let names: Vec<String> = lab::arena_exp::catalogue().iter().map(|e| e.name().to_string()).collect();
    let mut want: Vec<String> = arena::PRESETS.iter().map(|s| s.to_string()).collect();
    want.push("arena-compare".into());
    want.push("arena-sensitivity".into());
    assert_eq!(names, want);
    let runs: Vec<usize> = ["tcs-one", "tcs-two", "tcs-two-long", "xtcs-one", "xtcs-two", "qlearn-grid-5-two"]
        .iter()
        .map(|n| exp(n).default_runs())
        .collect();
    assert_eq!(runs, [5, 10, 5, 5, 5, 5]);
}

#[test]
fn overrides_apply() {
    let cfg = exp("xtcs-two")
        .configured(&[
            o("N=500"),
            o("theta_ga=30"),
            o("trials=12"),
            o("teleport_home=true"),
            o("timeout_s=20"),
            o("sim.physics.ambient_jumps=false"),
            o("sim.monitor.query_s=[0.2,0.3]"),
        ])
        .unwrap();
    assert_eq!((cfg.xtcs.n, cfg.xtcs.theta_ga, cfg.trials), (500, 30, 12));
    assert!(cfg.teleport_home && !cfg.sim.physics.ambient_jumps);
    assert_eq!(cfg.protocol.timeout_s, 20.0);
    assert_eq!(cfg.sim.monitor.query_s, [0.2, 0.3]);
    // The preset's first/middle/last capture follows the new length.
    assert_eq!(cfg.capture, vec![0, 6, 11]);
    // Everything else is the preset's.
    let base = exp("xtcs-two").config().clone();
    assert_eq!((cfg.xtcs.sigma, cfg.xtcs.eta, cfg.xtcs.eps0), (base.xtcs.sigma, base.xtcs.eta, base.xtcs.eps0));

    let tcs = exp("tcs-one").configured(&[o("beta=0.3"), o("s0=5")]).unwrap();
    assert_eq!((tcs.tcs.beta, tcs.tcs.s0, tcs.tcs.n), (0.3, 5.0, 600));
    let q = exp("qlearn-grid-3-two").configured(&[o("k=9"), o("epsilon=0.2")]).unwrap();
    assert_eq!((q.qlearn.k, q.qlearn.epsilon), (9, 0.2));
    // scale: 200 X-TCS two-objective trials x 0.1 = 20, a whole number of 4-trial blocks;
    // x 0.07 = 14 rounds to 16 (4 blocks); TCS rounds to single trials.
    assert_eq!(exp("xtcs-two").configured(&[o("scale=0.1")]).unwrap().trials, 20);
    assert_eq!(exp("xtcs-two").configured(&[o("scale=0.07")]).unwrap().trials, 16);
    assert_eq!(exp("tcs-two").configured(&[o("scale=0.07")]).unwrap().trials, 14);
    assert_eq!(exp("tcs-two-long").configured(&[o("capture=none")]).unwrap().capture, Vec::<u32>::new());
}

#[test]
fn unknown_keys_list_the_valid_ones() {
    let e = exp("tcs-one").configured(&[o("theta_ga=3")]).unwrap_err();
    match e {
        LabError::Key(lab::KeyError::UnknownKey { experiment, key, valid }) => {
            assert_eq!((experiment.as_str(), key.as_str()), ("tcs-one", "theta_ga"));
            for k in ["n", "beta", "s0", "sigma", "eta", "trials", "teleport_home", "sim.physics.slip_sd"] {
                assert!(valid.iter().any(|v| v == k), "{k} missing from {valid:?}");
            }
            assert!(!valid.iter().any(|v| v == "theta_ga" || v == "protocol.task"));
        }
        other => panic!("expected UnknownKey, got {other}"),
    }
    // Fields the rig derives from others are not keys.
    assert!(matches!(
        exp("xtcs-two").configured(&[o("protocol.task=one")]),
        Err(LabError::Key(lab::KeyError::UnknownKey { .. }))
    ));
}

#[test]
fn bad_values_name_the_range() {
    let cases = [
        ("xtcs-two", "beta=2", "(0, 1]"),
        ("xtcs-two", "n=0", "n"),
        ("xtcs-two", "explore=random", "roulette"),
        ("tcs-one", "beta=abc", "beta"),
        ("tcs-one", "trials=0", "1..=100000"),
        ("tcs-one", "teleport_home=maybe", "true or false"),
        ("tcs-one", "timeout_s=-1", "(0, 3600]"),
        ("tcs-one", "scale=0", "(0, 100]"),
        ("qlearn-grid-5-one", "k=1", "2..=64"),
        ("qlearn-grid-5-one", "alpha=0", "(0, 1]"),
        ("xtcs-one", "sim.physics.ambient_jumps=2", "true or false"),
        ("xtcs-one", "sim.physics.slip_sd=x", "number"),
        ("xtcs-one", "sim.sensors.period_ns=3", "sensor period"),
        ("xtcs-one", "sim.sensors.period_ns=3", "sim.sensors.period_ns"),
        ("xtcs-one", "sim.physics.turn_inner_mps=0.4", "turn_inner_mps"),
        ("xtcs-one", "sim.physics.turn=wobble", "arc"),
        ("xtcs-one", "lamp_ratio=0", "[0.01, 1000]"),
    ];
    for (name, set, want) in cases {
        match exp(name).configured(&[o(set)]) {
            Err(LabError::Key(lab::KeyError::BadValue { reason, .. })) => {
                assert!(reason.contains(want), "{name} {set}: {reason}")
            }
            other => panic!("{name} {set}: expected BadValue, got {other:?}"),
        }
    }
}

#[test]
fn a_bad_override_stops_the_run_before_anything_is_written() {
    let dir = std::env::temp_dir().join(format!("lcsbot-arena-keys-{}", std::process::id()));
    let progress = |_: usize, _: usize| {};
    let opts = RunOptions {
        runs: Some(1),
        overrides: vec![o("bogus=1")],
        out_dir: dir.clone(),
        threads: 1,
        progress: &progress,
    };
    assert!(matches!(exp("xtcs-one").run(&opts), Err(LabError::Key(lab::KeyError::UnknownKey { .. }))));
    let opts = RunOptions { runs: Some(0), overrides: vec![], out_dir: dir.clone(), threads: 1, progress: &progress };
    assert!(matches!(exp("xtcs-one").run(&opts), Err(LabError::Key(lab::KeyError::BadValue { .. }))));
    assert!(!dir.exists());
}

#[test]
fn sample_hz_sets_the_period_and_refuses_a_period_that_is_not_whole_ticks() {
    for (hz, period) in [("5", 200_000_000u64), ("10", 100_000_000), ("20", 50_000_000), ("2", 500_000_000)] {
        let cfg = exp("xtcs-two").configured(&[o(&format!("sample_hz={hz}"))]).unwrap();
        assert_eq!(cfg.sim.sensors.period_ns, period, "{hz} Hz");
    }
    // 3 Hz is 333333333.3 ns, 40 Hz is 25 ms (2.5 steps of 10 ms), 1 Hz is beyond the
    // motor watchdog (0.5 s): each refused, naming the key and the period's field.
    for bad in ["3", "40", "1", "0", "fast"] {
        match exp("xtcs-two").configured(&[o(&format!("sample_hz={bad}"))]) {
            Err(LabError::Key(lab::KeyError::BadValue { key, reason, .. })) => {
                assert_eq!(key, "sample_hz");
                if bad != "0" && bad != "fast" {
                    assert!(reason.contains("sim.sensors.period_ns"), "{bad}: {reason}");
                }
            }
            other => panic!("sample_hz={bad}: expected BadValue, got {other:?}"),
        }
    }
}

#[test]
fn lamp_ratio_sets_the_ambient_and_turn_keys_reach_the_physics() {
    let cfg = exp("xtcs-one").configured(&[o("lamp_ratio=2")]).unwrap();
    let p = &cfg.sim.physics;
    assert!((p.lamp_ratio_at_home() - 2.0).abs() < 1e-12, "{}", p.lamp_ratio_at_home());
    assert!((p.ambient_lux - p.lamp_lux_at_home() / 2.0).abs() < 1e-9);
    // The ratio is taken with the lamp configured before it.
    let cfg = exp("xtcs-one").configured(&[o("sim.physics.lamp_intensity=100"), o("lamp_ratio=1")]).unwrap();
    assert!((cfg.sim.physics.ambient_lux - 100.0 / (2.43 * 2.43)).abs() < 1e-9);
    // The keys that restore the old pen.
    let old = exp("xtcs-one")
        .configured(&[o("sim.physics.turn=spin"), o("sim.physics.lamp_intensity=100"), o("sim.physics.ambient_lux=20")])
        .unwrap();
    assert_eq!(old.sim.physics.turn, arena::Turn::Spin);
    assert_eq!((old.sim.physics.lamp_intensity, old.sim.physics.ambient_lux), (100.0, 20.0));
    assert_eq!(old.sim.physics.ambient_bounds_lux(), [8.0, 40.0]);
    let arc = exp("xtcs-one")
        .configured(&[o("sim.physics.turn_outer_mps=0.25"), o("sim.physics.turn_inner_mps=0.05")])
        .unwrap();
    assert_eq!((arc.sim.physics.turn_outer_mps, arc.sim.physics.turn_inner_mps), (0.25, 0.05));
    // The protocol's copies are derived, not keys.
    for k in ["protocol.turn=spin", "protocol.turn_inner_mps=0.2"] {
        assert!(
            matches!(exp("xtcs-one").configured(&[o(k)]), Err(LabError::Key(lab::KeyError::UnknownKey { .. }))),
            "{k}"
        );
    }
}

#[test]
fn xtcs_takes_the_printed_table_as_a_named_set() {
    let o = |items: &[&str]| -> Vec<lab::Override> { items.iter().map(|s| s.parse().unwrap()).collect() };
    let cfg = exp("xtcs-two").configured(&o(&["nu=3", "params=thesis-table"])).unwrap();
    assert_eq!((cfg.xtcs.nu, cfg.xtcs.f_i, cfg.xtcs.params.as_str(), cfg.xtcs.n), (3.0, 10.0, "thesis-table", 2000));
    let d = exp("xtcs-one").configured(&[]).unwrap();
    assert_eq!((d.xtcs.nu, d.xtcs.f_i, d.xtcs.exploit_learns, d.xtcs.offspring_error_factor), (5.0, 0.01, true, 0.25));
    let e = exp("xtcs-one").configured(&o(&["params=xcs-c-1.1"])).unwrap_err().to_string();
    assert!(e.contains("thesis-table"), "{e}");
    assert!(exp("tcs-one").configured(&o(&["params=thesis-table"])).is_err());
}

#[test]
fn combined_arena_experiments_give_a_named_set_to_xtcs_alone() {
    let dir = std::env::temp_dir().join(format!("lcsbot-arena-params-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let overrides: Vec<lab::Override> =
        ["params=thesis-table", "trials=4"].iter().map(|s| s.parse().unwrap()).collect();
    let opts = lab::RunOptions { runs: Some(1), overrides, out_dir: dir.clone(), threads: 1, progress: &|_, _| {} };
    let rep = lab::arena_exp::CompareExperiment::new().unwrap().run(&opts).unwrap();
    let summary = rep.summary.to_value();
    assert_eq!(summary["params"]["xtcs-two"]["xtcs"]["params"], "thesis-table", "{}", summary["params"]);
    assert_eq!(summary["params"]["xtcs-two"]["xtcs"]["nu"], 0.1);
    assert_eq!(summary["params"]["tcs-two"]["system"], "tcs");
    let _ = std::fs::remove_dir_all(&dir);
}
