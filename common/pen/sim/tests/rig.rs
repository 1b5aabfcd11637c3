//! Whole-rig tests: wander home, teleport, determinism, and the message-order contract.
use arena::experiment::build_agent;
use arena::geom::monitored_tile_at;
use arena::rig::{calibration_pose, random_home_pose, TrialLog};
use arena::rng::stream;
use arena::{
    build_rig, plan, preset, run, Alternation, MotorDriver, ProtocolConfig, SensorSim, TileMonitorSim, TrialProtocol,
    World,
};
use msgs::{decode, encode, MotorCommand, RobotPose, SensorSample, Tile, TileReport, TrialEvent, TrialEventKind};

fn small(name: &str, trials: usize) -> arena::RigExperiment {
    let mut cfg = preset(name).expect("preset");
    cfg.trials = trials;
    cfg.capture = vec![0];
    cfg
}

#[test]
fn the_wander_reaches_home_after_every_trial() {
    let cfg = small("xtcs-one", 4);
    let mut rig = build_rig(&cfg, 21).unwrap();
    let mut last_on_home_ns = None;
    let mut homes = 0;
    while !rig.learner().finished() {
        let before = rig.events().len();
        rig.tick().unwrap();
        let p = rig.world().pose();
        if monitored_tile_at(p.x, p.y) == Tile::Home {
            last_on_home_ns = Some(rig.world().time_ns());
        }
        for e in &rig.events()[before..] {
            if e.kind() == TrialEventKind::Home {
                homes += 1;
                // The monitor said home: the robot was truly there within the longest latency.
                let seen = last_on_home_ns.expect("never on the home tile");
                assert!(rig.world().time_ns() - seen <= 1_500_000_000, "home reported without the robot there");
                assert!(e.return_home_s > 0.0);
            }
        }
        assert!(rig.sim_time_s() < 4.0 * 1000.0, "wander never got home");
    }
    assert_eq!(homes, 4);
    assert_eq!(rig.records().len(), 4);
    assert_eq!(rig.trajectories().len(), 1);
}

#[test]
fn teleport_home_is_quick_and_lands_on_home() {
    let mut cfg = small("tcs-two", 6);
    cfg.teleport_home = true;
    let r = run(&cfg, 5).unwrap();
    assert_eq!(r.trials.len(), 6);
    for t in &r.trials {
        // Teleport, then the monitor's next home reading: at most one cycle of queries.
        assert!(t.return_home_s < 1.5, "return home took {} s", t.return_home_s);
    }
    let mut rng = stream(9, "x");
    for _ in 0..100 {
        let p = random_home_pose(&mut rng);
        assert_eq!(monitored_tile_at(p.x, p.y), Tile::Home);
    }
}

#[test]
fn same_seed_same_log_and_another_seed_differs() {
    let cfg = small("xtcs-two", 8);
    let a = run(&cfg, 77).unwrap();
    let b = run(&cfg, 77).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.trials.len(), 8);
    let c = run(&cfg, 78).unwrap();
    assert_ne!(a.trials, c.trials);
}

/// The rig's loop rebuilt from the separate services, with every message crossing an
/// encode/decode boundary as it would between processes, in the documented order. The
/// trial log must be identical to the in-process rig's.
#[test]
fn services_wired_by_hand_in_the_documented_order_reproduce_the_rig() {
    let cfg = small("xtcs-two", 5);
    let seed = 31;
    let reference = {
        let mut rig = build_rig(&cfg, seed).unwrap();
        rig.run_trials(cfg.trials).unwrap();
        rig.events().to_vec()
    };

    // The same components a process graph would start, each from the run seed.
    let mut world = World::new(cfg.sim.physics.clone(), seed, calibration_pose()).unwrap();
    let mut sensors = SensorSim::new(cfg.sim.sensors.clone(), seed);
    let mut monitor = TileMonitorSim::new(cfg.sim.monitor.clone(), seed);
    let mut driver = MotorDriver::new(cfg.sim.motor.clone());
    let agent = build_agent(&cfg, seed).unwrap();
    let trials = plan(cfg.task, Alternation::Alternate, cfg.trials, &mut stream(seed, "schedule"));
    let p = &cfg.sim.physics;
    let protocol = ProtocolConfig {
        task: cfg.task,
        forward_mps: p.forward_mps as f32,
        turn_wheel_mps: p.turn_wheel_mps() as f32,
        turn_radps: p.turn_radps,
        turn: p.turn,
        turn_outer_mps: p.turn_outer_mps as f32,
        turn_inner_mps: p.turn_inner_mps as f32,
        ..cfg.protocol.clone()
    };
    let mut learner = TrialProtocol::new(protocol, agent, trials, stream(seed, "learner.wander")).unwrap();
    let mut teleport_rng = stream(seed, "rig.teleport");
    let teleport = cfg.teleport_home;
    let mut pending_cmd: Option<Vec<u8>> = None;
    let mut pending_teleport = false;
    let mut events: Vec<TrialEvent> = Vec::new();
    let mut log = TrialLog::new();
    while !learner.finished() {
        // 1. teleport requests of the previous tick.
        if pending_teleport {
            world.teleport(random_home_pose(&mut teleport_rng));
            pending_teleport = false;
        }
        // 2. motor driver: last tick's command, watchdog at t_k.
        if let Some(bytes) = pending_cmd.take() {
            driver.on_command(&decode::<MotorCommand>(&bytes).unwrap());
        }
        let (targets, _) = driver.update(world.time_ns());
        world.set_wheel_targets(f64::from(targets.left_mps), f64::from(targets.right_mps));
        // 3. arena steps and publishes the pose.
        world.step();
        let pose_bytes = encode(&world.pose_msg()).unwrap();
        // 4. tile monitor.
        let report = monitor.poll(&decode::<RobotPose>(&pose_bytes).unwrap()).map(|r| encode(&r).unwrap());
        // 5. sensors.
        let sample = sensors.due(world.time_ns()).then(|| encode(&sensors.sample(&world)).unwrap());
        // 6. learner: the report before the sample.
        if let Some(r) = report {
            learner.on_tile_report(&decode::<TileReport>(&r).unwrap());
        }
        if let Some(s) = sample {
            let mut ev = Vec::new();
            let cmd = learner.on_sample(&decode::<SensorSample>(&s).unwrap(), &mut ev).unwrap();
            pending_cmd = Some(encode(&cmd).unwrap());
            for e in ev {
                let e: TrialEvent = decode(&encode(&e).unwrap()).unwrap();
                if teleport && matches!(e.kind(), TrialEventKind::Ended | TrialEventKind::Calibrated) {
                    pending_teleport = true;
                }
                log.push(&e);
                events.push(e);
            }
        }
        assert!(world.time_ns() < 20_000_000_000_000, "runaway");
    }
    assert_eq!(events, reference);
    assert_eq!(log.records().len(), 5);
}

#[test]
fn csv_rows_have_one_field_per_header_column() {
    let r = run(&small("qlearn-grid-3-one", 3), 2).unwrap();
    let cols = arena::ArenaTrial::CSV_HEADER.split(',').count();
    assert_eq!(cols, 10);
    for t in &r.trials {
        let row = t.csv_row();
        assert_eq!(row.split(',').count(), cols, "{row}");
        assert_eq!(row.split(',').nth(5).unwrap().is_empty(), t.time_to_goal_s.is_none());
    }
}

#[test]
fn a_trial_outcome_names_the_timeout_or_the_goal() {
    let r = |goal, success, t| arena::ArenaTrial {
        trial: 0,
        explore: true,
        energy: 0.3,
        goal,
        success,
        time_to_goal_s: t,
        actions: 3,
        return_home_s: 1.0,
        reward: 0.0,
        start_s: 0.0,
    };
    assert_eq!(r(None, false, None).outcome(30.0), "failure: timed out after 30 s");
    assert_eq!(r(Some(Tile::White), false, Some(8.52)).outcome(30.0), "failure: wrong goal white in 8.5 s");
    assert_eq!(r(Some(Tile::Black), true, Some(12.26)).outcome(30.0), "success at black in 12.3 s");
}

/// The stated lamp dominates the pen: the calibration finds bright ends next to the lamp
/// far below the dark ends facing away, and at the home tile's centre the scaled centre LDR
/// reads clearly higher facing the lamp than facing away (about 0.64 vs 0.20; the old pen,
/// a 100 lx·m² lamp against 20 lx, gave about 0.42 vs 0.20).
#[test]
fn calibration_works_and_home_shows_a_clear_contrast() {
    let contrast = |physics: arena::PhysicsConfig| {
        let mut cfg = preset("xtcs-one").unwrap();
        cfg.trials = 1;
        cfg.teleport_home = true;
        cfg.sim.physics = physics.clone();
        let cal = run(&cfg, 5).unwrap().calibration.unwrap();
        for i in 0..3 {
            assert!(cal.bright_ohm[i] * 10.0 < cal.dark_ohm[i], "{cal:?}");
        }
        let (x, y) = arena::world::HOME_CENTRE_XY;
        let at = |heading| {
            let w = World::new(physics.clone(), 5, arena::Pose { x, y, heading }).unwrap();
            cal.scale(1, w.ldr_ohm(1) as f32)
        };
        (at(std::f64::consts::FRAC_PI_2), at(-std::f64::consts::FRAC_PI_2))
    };
    let (facing, away) = contrast(arena::PhysicsConfig::default());
    assert!((facing - 0.636).abs() < 0.01 && (away - 0.204).abs() < 0.01, "{facing} {away}");
    let old = arena::PhysicsConfig { lamp_intensity: 100.0, ambient_lux: 20.0, ..arena::PhysicsConfig::default() };
    let (facing, away) = contrast(old);
    assert!((facing - 0.419).abs() < 0.01 && (away - 0.204).abs() < 0.01, "{facing} {away}");
}

/// The learner follows the sampling period: at 5 Hz every sample, and so every trial start
/// and goal report handled, falls on the 200 ms grid, and the run still calibrates and
/// completes its trials.
#[test]
fn the_learner_follows_a_slower_sampling_rate() {
    let mut cfg = preset("xtcs-one").unwrap();
    cfg.trials = 4;
    cfg.teleport_home = true;
    cfg.sim.sensors.period_ns = 200_000_000;
    let r = run(&cfg, 3).unwrap();
    assert_eq!(r.trials.len(), 4);
    for t in &r.trials {
        let k = t.start_s / 0.2;
        assert!((k - k.round()).abs() < 1e-6, "start {} not on the 5 Hz grid", t.start_s);
    }
}

/// Every action of every trial is counted once by why it ended (TCS and X-TCS, both drop
/// decisions of X-TCS): one record per trial, in order, whose sum of causes is the trial's
/// number of actions; only a sample offered to [A] can leave an interval of it.
#[test]
fn every_action_end_is_counted_once_per_trial() {
    for (name, sets) in [("xtcs-one", vec![]), ("xtcs-two", vec![("drop_decision", "array")]), ("tcs-one", vec![])] {
        let mut cfg = small(name, 8);
        for (k, v) in sets {
            arena::keys::apply(name, &mut cfg, k, v).unwrap();
        }
        let r = arena::run(&cfg, 3).unwrap();
        assert_eq!(r.action_ends.len(), r.trials.len(), "{name}");
        let mut sum = arena::ActionEnds::default();
        for (t, e) in r.trials.iter().zip(&r.action_ends) {
            assert_eq!((e.trial, e.actions, e.ended()), (t.trial, t.actions, t.actions), "{name}: {e:?}");
            assert_eq!(e.goal + e.trial_timeout, 1, "{name}: the last action ends the trial");
            assert_eq!(e.goal == 1, t.goal.is_some(), "{name}");
            assert!(e.samples_left_interval <= e.samples_offered);
            sum.add(e);
        }
        assert!(sum.drop_won + sum.all_dropped > 0, "{name}: the drop decision ends actions: {sum:?}");
        assert!(sum.samples_left_interval > 0 && sum.agent_other == 0 && sum.action_timeout == 0, "{name}: {sum:?}");
    }
}
