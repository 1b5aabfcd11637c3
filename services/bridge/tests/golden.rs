//! Golden test of the bridge process of a graph: over real iceoryx2 (its own prefix) and
//! zenoh (a free loopback port), what it forwards is exactly what was sent, headers and all,
//! in order, each way; a topic it is not given stays on its machine; and a process of the
//! other machine appearing on zenoh is republished on `peers` with its participant id.
use bus::Bus;
use msgs::{topics, Action, Header, MotorCommand, PeerStatus, SensorSample, TileReport};
use std::time::{Duration, Instant};

const PATIENCE: Duration = Duration::from_secs(30);

/// Two machines: the bridge with the robot's processes, the learner alone on the PC.
fn graph_text(tag: &str, endpoint: &str) -> String {
    format!(
        r#"[graph]
name = "golden-bridge"
robot = "{tag}"
machines = ["robot", "pc"]
clock = "lockstep"
iceoryx2_prefix = "{tag}_"

[run]
experiment = "xtcs-two"

[machine.robot.bus.zenoh]
listen = ["{endpoint}"]

[machine.pc.bus]
default_backend = "zenoh"

[machine.pc.bus.zenoh]
connect = ["{endpoint}"]

[[process]]
name = "arena"
kind = "arena"
machine = "robot"

[[process]]
name = "bridge"
kind = "bridge"
machine = "robot"
params = {{ out = ["sensors"], in = ["motor/cmd"] }}

[[process]]
name = "learner"
kind = "learner"
machine = "pc"
"#
    )
}

/// Sends `sent` on `tx` and checks that `rx`, across the bridge, gets exactly them, in order,
/// with the headers `tx` stamped. First a warm-up: `poke` (stamped `u64::MAX`) is sent until
/// it comes through (a zenoh subscriber only hears what is sent once it is matched), and
/// whatever the warm-up left is dropped.
fn forwarded_exactly<M: bus::Payload + PartialEq>(
    tx: &mut bus::Publisher<M>,
    rx: &mut bus::Subscriber<M>,
    mut poke: M,
    sent: &[M],
    what: &str,
) {
    poke.header_mut().stamp_ns = u64::MAX;
    let t0 = Instant::now();
    'warm: loop {
        assert!(t0.elapsed() < PATIENCE, "{what}: the bridge forwarded nothing within {PATIENCE:?}");
        tx.send(&poke).expect("warm-up send");
        let until = Instant::now() + Duration::from_millis(100);
        while Instant::now() < until {
            if rx
                .recv_timeout(Duration::from_millis(20))
                .expect("warm-up receive")
                .is_some_and(|m| m.header().stamp_ns == u64::MAX)
            {
                break 'warm;
            }
        }
    }
    let _ = all(rx);
    let first_seq = tx.next_seq();
    let mut want = Vec::new();
    for (m, seq) in sent.iter().zip(first_seq..) {
        tx.send(m).expect("send");
        let mut m = *m;
        m.header_mut().seq = seq;
        want.push(m);
    }
    assert_eq!(all(rx), want, "{what}");
}

/// Every message of `sub` until it has been quiet for 300 ms.
fn all<M: bus::Payload>(sub: &mut bus::Subscriber<M>) -> Vec<M> {
    let mut out = Vec::new();
    while let Some(m) = sub.recv_timeout(Duration::from_millis(300)).expect("receive") {
        out.push(m);
    }
    out
}

fn purge(prefix: &str) {
    let _ = bus::cleanup(prefix);
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"] {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[test]
fn the_bridge_of_a_graph_forwards_its_topics_exactly_and_reports_remote_peers() {
    let tag = format!("gb{}", std::process::id());
    let text = graph_text(&tag, &systest::free_endpoint());
    let g = graph::Graph::parse(&text, "golden-bridge.toml").expect("the golden graph");
    let node = |machine: &str, name: &str| {
        Bus::new(service::bus_config_on(&g, machine, name).expect("bus config")).expect("bus")
    };
    let bridge_bus = node("robot", "bridge");
    let run_dir = std::env::temp_dir().join(format!("{tag}-run"));
    let ctx = service::Context::with_bus(g.clone(), "bridge", "golden-bridge.toml".into(), run_dir, bridge_bus)
        .expect("the bridge's context");
    let learner_id = service::lockstep::participant_id(&ctx, "learner");
    let robot = node("robot", "arena");
    let mut peers = robot.subscriber(topics::PEERS).expect("peers");
    let svc = service::golden::Running::start(ctx, svc_bridge::run);
    let pc = node("pc", "learner");
    let _alive = pc.liveliness().expect("the learner's liveliness token");

    // The learner appears on zenoh: the bridge says so on the robot's bus.
    let p: PeerStatus = service::golden::next(&mut peers);
    assert_eq!((p.participant, p.alive), (learner_id, 1), "{p:?}");

    // out: sensors, iceoryx2 → zenoh.
    let mut samples_tx = robot.publisher(topics::SENSORS).expect("sensors publisher");
    let mut samples_rx = pc.subscriber(topics::SENSORS).expect("sensors subscriber");
    let samples: Vec<SensorSample> = (1..=5u64)
        .map(|k| SensorSample {
            header: Header::new(0, k * 50_000_000),
            ldr_ohm: [k as f32, 2.0 * k as f32, 3.0 * k as f32],
            ..Default::default()
        })
        .collect();
    let what = "the samples the bridge forwarded to zenoh";
    forwarded_exactly(&mut samples_tx, &mut samples_rx, SensorSample::default(), &samples, what);

    // in: motor/cmd, zenoh → iceoryx2.
    let mut cmds_tx = pc.publisher(topics::MOTOR_CMD).expect("command publisher");
    let mut cmds_rx = robot.subscriber(topics::MOTOR_CMD).expect("command subscriber");
    let cmds: Vec<MotorCommand> = [(Action::Forward, 0.2, 0.2), (Action::Left, 0.1, 0.3), (Action::Right, 0.3, 0.1)]
        .iter()
        .zip(1u64..)
        .map(|(&(a, l, r), k)| MotorCommand::new(Header::new(0, k * 50_000_000), a, l, r))
        .collect();
    let stop = MotorCommand::new(Header::new(0, 0), Action::Stop, 0.0, 0.0);
    forwarded_exactly(&mut cmds_tx, &mut cmds_rx, stop, &cmds, "the commands the bridge forwarded to iceoryx2");

    // A topic the bridge is not given stays on the robot.
    let mut tiles_tx = robot.publisher(topics::TILE).expect("tile publisher");
    let mut tiles_rx = pc.subscriber(topics::TILE).expect("tile subscriber");
    for _ in 0..5 {
        tiles_tx.send(&TileReport::default()).expect("send a report");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(all(&mut tiles_rx).is_empty(), "the bridge forwarded a topic it was not given");

    svc.stop().expect("the bridge stops cleanly");
    drop((samples_tx, cmds_rx, tiles_tx, peers, robot));
    purge(&format!("{tag}_"));
}
