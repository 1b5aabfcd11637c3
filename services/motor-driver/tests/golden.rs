//! Golden test of the motor driver over the in-process bus: it announces itself; on each
//! tick, once the learner's command for it is in (from the second group on), it publishes
//! the group's `P` wheel states, exactly those of the in-process driver
//! ([`robot::MotorDriver`]) given the same commands; and on a stop it publishes the
//! fail-safe stopped state. No process is started.

use msgs::{topics, Action, ClockTick, Header, LockstepAck, MotorCommand, StopReason};
use service::golden;
use service::lockstep::{RunSpec, READY};

#[test]
fn each_tick_gives_the_wheel_states_of_the_in_process_driver() {
    let text = golden::graph("golden-motor", 3, &[("motor", "motor-driver"), ("learner", "learner")]);
    let (ctx, bus) = golden::context(&text, "motor", std::env::temp_dir()).expect("context");
    let spec = RunSpec::load(&ctx).expect("run spec");
    let mut acks = bus.subscriber(topics::ack("motor")).unwrap();
    let mut states = bus.subscriber(topics::MOTOR_STATE).unwrap();
    let mut clock = bus.publisher(topics::CLOCK).unwrap();
    let mut cmds = bus.publisher(topics::MOTOR_CMD).unwrap();
    let svc = golden::Running::start(ctx, svc_motor_driver::run);
    assert_eq!(golden::next(&mut acks), LockstepAck::new(1, READY, 0, 0), "the start-up announcement");
    let mut reference = robot::MotorDriver::new(spec.cfg.sim.motor.clone());
    let actions = [Action::Forward, Action::Left, Action::Left, Action::Right, Action::Forward, Action::Stop];
    let mut seq = 0u64;
    for g in 0..=actions.len() as u64 {
        let t = spec.group_start_ns(g);
        if g > 0 {
            let a = actions[g as usize - 1];
            let (l, r) = match a {
                Action::Forward => (0.2, 0.2),
                Action::Left => (0.1, 0.3),
                Action::Right => (0.3, 0.1),
                _ => (0.0, 0.0),
            };
            let c = MotorCommand::new(Header::new(g - 1, t), a, l, r);
            cmds.send(&c).unwrap();
            reference.on_command(&c);
        }
        clock.send(&ClockTick { header: Header::new(0, t), tick: g, skips: 0 }).unwrap();
        for k in 0..spec.period_ticks {
            let (_, mut want) = reference.update(t + k * spec.dt_ns);
            want.header.seq = seq;
            seq += 1;
            assert_eq!(golden::next(&mut states), want, "group {g}, tick {k}");
        }
    }
    svc.stop().expect("motor driver service");
    let last = golden::next(&mut states);
    assert_eq!(last.stop_reason(), StopReason::Shutdown, "the fail-safe state on the way out: {last:?}");
    assert_eq!((last.header.seq, last.header.stamp_ns), (seq, spec.group_start_ns(actions.len() as u64)));
}
