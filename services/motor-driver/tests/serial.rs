//! The `serial` back-end is selected by the graph, sends the commands to the board, and
//! sends a stop when the commands go stale and when it shuts down.
use hw::motor::WheelCommand;
use hw::pty::{FakeMotorBoard, TempDir};
use msgs::{topics, Action, Header, MotorCommand, StopReason};
use service::{Context, Shutdown};
use std::time::{Duration, Instant};

#[test]
fn the_serial_back_end_drives_the_board_and_stops_it_on_watchdog_and_shutdown() {
    let dir = TempDir::new("svc-motor").unwrap();
    let board = FakeMotorBoard::start(dir.path(), "motor").unwrap();
    let text = format!(
        "[graph]\nname = \"hw\"\nclock = \"monotonic\"\n\n[[process]]\nname = \"motor\"\nkind = \"motor-driver\"\nbackend = \"serial\"\nserial = {{ port = \"{}\", watchdog_ms = 300, repeat_ms = 100, timeout_ms = 200, reopen_ms = 20, reopen_max_ms = 200 }}\n",
        board.path()
    );
    let graph = graph::Graph::parse(&text, "hw.toml").unwrap();
    let bus = bus::Bus::in_process();
    let mut states = bus.subscriber(topics::MOTOR_STATE).unwrap();
    let mut cmds = bus.publisher(topics::MOTOR_CMD).unwrap();
    let ctx = Context::with_bus(graph, "motor", dir.path().join("hw.toml"), dir.path().into(), bus.clone()).unwrap();
    let stop = Shutdown::never();
    let svc = {
        let stop = stop.clone();
        std::thread::spawn(move || svc_motor_driver::run(&ctx, &stop))
    };
    let deadline = || Instant::now() + Duration::from_secs(30);
    let command_until = |want: &dyn Fn(&WheelCommand) -> bool| {
        let by = deadline();
        while let Some((_, c)) = board.next_command(by) {
            if want(&c) {
                return c;
            }
        }
        panic!("the board never got such a command");
    };
    // Before any command: stopped (and the heartbeat says so).
    command_until(&|c| *c == WheelCommand::STOP);
    // A forward command reaches the board as wheel speeds in mm/s.
    cmds.send(&MotorCommand::new(Header::new(0, 0), Action::Forward, 0.3, 0.3)).unwrap();
    let fwd = command_until(&|c| c.action == Action::Forward);
    assert_eq!((fwd.left_mm_s, fwd.right_mm_s), (300, 300));
    // No more commands: the watchdog stops the wheels, on the board and in the state.
    command_until(&|c| *c == WheelCommand::STOP);
    // The states say so too: running the forward command, then stopped by the watchdog.
    let by = deadline();
    let mut ran = false;
    loop {
        assert!(Instant::now() < by, "no running-then-watchdog states (ran: {ran})");
        if let Some(s) = states.recv_timeout(Duration::from_millis(200)).unwrap() {
            match s.stop_reason() {
                StopReason::Running if s.action == Action::Forward as u8 => ran = true,
                StopReason::Watchdog if ran => break,
                _ => {}
            }
        }
    }
    // Driving again, then a shutdown: a stop goes to the board and a last state says why.
    cmds.send(&MotorCommand::new(Header::new(1, 0), Action::Left, 0.1, 0.3)).unwrap();
    let left = command_until(&|c| c.action == Action::Left);
    assert_eq!((left.left_mm_s, left.right_mm_s), (100, 300));
    stop.request();
    svc.join().unwrap().unwrap();
    command_until(&|c| *c == WheelCommand::STOP);
    let mut last = None;
    while let Some(s) = states.try_recv().unwrap() {
        last = Some(s);
    }
    assert_eq!(last.map(|s| s.stop_reason()), Some(StopReason::Shutdown));
}
