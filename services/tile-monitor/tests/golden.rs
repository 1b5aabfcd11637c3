//! Golden test of the tile monitor over the in-process bus: it announces itself; for each
//! group it reports exactly what the in-process monitor ([`arena::TileMonitorSim`], same
//! seed) reports for the group's poses, in order, then acknowledges the group's tick,
//! vouching for every report so far. No process is started.

use msgs::{topics, ClockTick, Header, LockstepAck};
use service::golden;
use service::lockstep::{RunSpec, READY};

#[test]
fn each_group_reports_as_the_in_process_monitor_then_acknowledges() {
    let text = golden::graph("golden-tiles", 5, &[("tiles", "tile-monitor")]);
    let (ctx, bus) = golden::context(&text, "tiles", std::env::temp_dir()).expect("context");
    let spec = RunSpec::load(&ctx).expect("run spec");
    let mut acks = bus.subscriber(topics::ack("tiles")).unwrap();
    let mut reports = bus.subscriber(topics::TILE).unwrap();
    let mut clock = bus.publisher(topics::CLOCK).unwrap();
    let mut poses = bus.publisher(topics::POSE).unwrap();
    let svc = golden::Running::start(ctx, svc_tile_monitor::run);
    assert_eq!(golden::next(&mut acks), LockstepAck::new(1, READY, 0, 0), "the start-up announcement");
    clock.send(&ClockTick { header: Header::new(0, 0), tick: 0, skips: 0 }).unwrap();
    let a = loop {
        let mut a = golden::next(&mut acks);
        a.header.seq = 0; // the announcements before it were numbered too
        if a.tick != READY {
            break a;
        }
    };
    assert_eq!(a, LockstepAck::new(1, 0, 0, 0), "the answer to the first tick");
    let mut reference = arena::TileMonitorSim::new(spec.cfg.sim.monitor.clone(), spec.seed);
    let mut world =
        arena::World::new(spec.cfg.sim.physics.clone(), spec.seed, arena::rig::calibration_pose()).expect("world");
    // Drive away from the lamp and across tiles, so the group's reports are not all alike.
    let mut want_all = Vec::new();
    for g in 0..60u64 {
        world.set_wheel_targets(0.3, 0.28);
        for _ in 0..spec.period_ticks {
            world.step();
            let p = world.pose_msg();
            poses.send(&p).unwrap();
            if let Some(mut r) = reference.poll(&p) {
                r.header.seq = want_all.len() as u64; // the publisher numbers from 0
                want_all.push(r);
            }
        }
        let t = spec.group_start_ns(g + 1);
        clock.send(&ClockTick { header: Header::new(0, t), tick: g + 1, skips: 0 }).unwrap();
        let mut a = golden::next(&mut acks);
        a.header.seq = 0;
        assert_eq!(a, LockstepAck::new(1, g + 1, t, want_all.len() as u64), "the answer to tick {}", g + 1);
    }
    let mut got = Vec::new();
    while let Some(r) = reports.try_recv().unwrap() {
        got.push(r);
    }
    assert!(!want_all.is_empty(), "the path reports no tile: the test drives nowhere");
    assert_eq!(got, want_all);
    svc.stop().expect("tile monitor service");
}
