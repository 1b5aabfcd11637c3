//! Golden test of the learner service over the in-process bus: it announces that it will
//! calibrate; then each `SensorSample` gives exactly the `MotorCommand` and `TrialEvent`s of
//! the in-process learner ([`arena::TrialProtocol`], same experiment and seed) given the same
//! samples, followed by its acknowledgement of the sample's group, vouching for its events so
//! far. No process is started.

use msgs::{topics, ClockTick, Header, LockstepAck};
use service::golden;
use service::lockstep::{RunSpec, READY_TO_CALIBRATE};

#[test]
fn each_sample_gives_the_command_and_events_of_the_in_process_learner() {
    let run_dir = std::env::temp_dir().join(format!("lcsbot-golden-learner-{}", std::process::id()));
    std::fs::create_dir_all(&run_dir).expect("run folder");
    let text = golden::graph("golden-learner", 9, &[("learner", "learner")]);
    let (ctx, bus) = golden::context(&text, "learner", run_dir.clone()).expect("context");
    let spec = RunSpec::load(&ctx).expect("run spec");
    let mut acks = bus.subscriber(topics::ack("learner")).unwrap();
    let mut cmds = bus.subscriber(topics::MOTOR_CMD).unwrap();
    let mut events = bus.subscriber(topics::TRIAL).unwrap();
    let mut clock = bus.publisher(topics::CLOCK).unwrap();
    let mut samples = bus.publisher(topics::SENSORS).unwrap();
    let svc = golden::Running::start(ctx, svc_learner::run);
    assert_eq!(golden::next(&mut acks), LockstepAck::new(1, READY_TO_CALIBRATE, 0, 0), "the start-up announcement");
    clock.send(&ClockTick { header: Header::new(0, 0), tick: 0, skips: 0 }).unwrap();
    let mut reference = arena::experiment::build_learner(&spec.cfg, spec.seed).expect("learner");
    let mut sensors = arena::SensorSim::new(spec.cfg.sim.sensors.clone(), spec.seed);
    let mut world =
        arena::World::new(spec.cfg.sim.physics.clone(), spec.seed, arena::rig::calibration_pose()).expect("world");
    let (mut n_cmds, mut n_events) = (0u64, 0u64);
    let mut kinds = Vec::new();
    for g in 1..=400u64 {
        // The robot follows the reference learner's commands, as the arena would.
        for _ in 0..spec.period_ticks {
            world.step();
        }
        let t = spec.group_start_ns(g);
        let mut state = arena::SensorSim::world_state(&world);
        state.header.stamp_ns = t;
        let mut s = sensors.sample_state(&state);
        s.header.seq = g - 1; // as the publisher numbers it
        samples.send(&s).unwrap();
        let mut want_events = Vec::new();
        let mut want = reference.on_sample(&s, &mut want_events).expect("reference learner");
        world.set_wheel_targets(f64::from(want.left_mps), f64::from(want.right_mps));
        want.header.seq = n_cmds;
        n_cmds += 1;
        assert_eq!(golden::next(&mut cmds), want, "command for the sample of group {g}");
        for mut e in want_events {
            e.header.seq = n_events;
            n_events += 1;
            kinds.push(e.kind());
            assert_eq!(golden::next(&mut events), e, "trial event at group {g}");
        }
        let a = loop {
            let mut a = golden::next(&mut acks);
            a.header.seq = 0; // the announcements before it were numbered too
            if !service::lockstep::is_ready(a.tick) {
                break a;
            }
        };
        assert_eq!(a, LockstepAck::new(1, g, t, n_events), "acknowledgement of group {g}");
    }
    assert!(kinds.contains(&msgs::TrialEventKind::Calibrated), "the run got nowhere: events {kinds:?}");
    assert!(events.try_recv().unwrap().is_none() && cmds.try_recv().unwrap().is_none(), "nothing else");
    svc.stop().expect("learner service");
    let _ = std::fs::remove_dir_all(&run_dir);
}
