//! Golden test of the sensors service over the in-process bus: it announces itself, and each
//! `WorldState` after the arena's first tick gives exactly the `SensorSample` of the
//! in-process sampler ([`arena::SensorSim`], same seed), in order. No process is started.

use msgs::{topics, ClockTick, Header, LockstepAck};
use service::golden;
use service::lockstep::{RunSpec, READY};

#[test]
fn each_world_state_gives_the_sample_of_the_in_process_sampler() {
    let text = golden::graph("golden-sensors", 11, &[("sensors", "sensors")]);
    let (ctx, bus) = golden::context(&text, "sensors", std::env::temp_dir()).expect("context");
    let spec = RunSpec::load(&ctx).expect("run spec");
    let mut acks = bus.subscriber(topics::ack("sensors")).unwrap();
    let mut samples = bus.subscriber(topics::SENSORS).unwrap();
    let mut clock = bus.publisher(topics::CLOCK).unwrap();
    let mut states = bus.publisher(topics::WORLD_STATE).unwrap();
    let svc = golden::Running::start(ctx, svc_sensors::run);
    assert_eq!(golden::next(&mut acks), LockstepAck::new(1, READY, 0, 0), "the start-up announcement");
    clock.send(&ClockTick { header: Header::new(0, 0), tick: 0, skips: 0 }).unwrap();
    let mut reference = arena::SensorSim::new(spec.cfg.sim.sensors.clone(), spec.seed);
    let mut world =
        arena::World::new(spec.cfg.sim.physics.clone(), spec.seed, arena::rig::calibration_pose()).expect("world");
    for g in 1..=8u64 {
        world.set_wheel_targets(0.3, 0.1);
        for _ in 0..spec.period_ticks {
            world.step();
        }
        let mut state = arena::SensorSim::world_state(&world);
        state.header.stamp_ns = spec.group_start_ns(g);
        states.send(&state).unwrap();
        let got = golden::next(&mut samples);
        let mut want = reference.sample_state(&state);
        want.header.seq = g - 1; // the publisher numbers its messages from 0
        assert_eq!(got, want, "sample of group {g}");
    }
    assert!(samples.try_recv().unwrap().is_none(), "one sample per world state");
    svc.stop().expect("sensors service");
}
