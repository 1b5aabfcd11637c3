//! Access control per topic on the zenoh link, with the rules the shipped remote-learner graph
//! generates (`[access]`, `service::bus_config_on`).
//!
//! Three zenoh sessions in this process over loopback, on a free port: the robot (the
//! listener, as the robot's bridge has it: user/password checked against the graph's
//! `remote-users.txt`), the learner (its machine's configuration) and a viewer (valid
//! credentials, the `viewer` role). The viewer publishes wheel commands and sensor samples,
//! the learner wheel commands (its own) and sensor samples (the robot's), the robot tile
//! reports, many times over; the receivers must get exactly what the roles own. The control runs the same exchange
//! with the robot's rules taken off, where the forbidden samples do arrive — so the rules,
//! not the set-up, are what stops them.
use bus::{Bus, BusConfig, Publisher, Subscriber, Transport, WhenFull};
use graph::Graph;
use msgs::{Action, Header, MotorCommand, SensorSample, TileReport};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use systest::Scratch;

/// Bound on a wait that should succeed.
const PATIENCE: Duration = Duration::from_secs(10);
/// How long each side keeps sending.
const SENDING: Duration = Duration::from_secs(2);

/// The shipped remote-learner graph and its credentials, copied to `dir`, on `port`.
fn graph(dir: &Path, port: u16) -> Graph {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../launch/graphs");
    let text = std::fs::read_to_string(root.join("remote-learner.toml")).expect("shipped graph");
    let text = text.replace("tcp/127.0.0.1:7448", &format!("tcp/127.0.0.1:{port}"));
    let text = text.replace("lcsbot_remote_", &format!("lcsbot_acl{}_", std::process::id()));
    std::fs::write(dir.join("remote.toml"), &text).expect("write graph");
    std::fs::copy(root.join("remote-users.txt"), dir.join("remote-users.txt")).expect("copy credentials");
    Graph::load(&dir.join("remote.toml")).expect("the shipped graph parses")
}

/// `machine`'s bus as a node of it would have it, with every topic on zenoh.
fn on(g: &Graph, machine: &str, node: &str) -> BusConfig {
    let mut c = service::bus_config_on(g, machine, node).expect("bus config");
    c.default_backend = Transport::Zenoh;
    c.topics.clear();
    c.when_full = WhenFull::Block;
    c
}

/// A peer of the viewer role: the learner machine's link, authenticated as `viewer`.
fn viewer(g: &Graph) -> BusConfig {
    let mut c = on(g, "learner-pc", "viewer");
    let auth = c.zenoh.auth.as_mut().expect("the learner's machine authenticates");
    auth.user = "viewer".into();
    auth.password = "viewer-loopback-demo".into();
    c.zenoh.access = None;
    c
}

fn command(seq: u64, right_mps: f32) -> MotorCommand {
    MotorCommand::new(Header::new(seq, seq), Action::Forward, 0.1, right_mps)
}

fn sample(seq: u64, ldr: f32) -> SensorSample {
    SensorSample { header: Header::new(seq, seq), ldr_ohm: [ldr; 3], ir: [0; 3], bumper: [0; 2], _pad: [0; 3] }
}

/// What each receiver got, by who sent it (the marker in the payload).
#[derive(Debug, Default, PartialEq)]
struct Heard {
    robot_cmd_from_learner: u64,
    robot_cmd_from_viewer: u64,
    robot_sensors_from_learner: u64,
    robot_sensors_from_viewer: u64,
    learner_tiles: u64,
    viewer_tiles: u64,
}

const LEARNER: f32 = 1.0;
const VIEWER: f32 = 2.0;

fn tile_report(seq: u64) -> TileReport {
    TileReport { header: Header::new(seq, seq), tile: 1, stale: 0, _pad: [0; 2], current_a: [0.5; 3] }
}

/// The exchange, in two phases so that no subscriber ever has two senders at once (the bus
/// numbers each publisher's samples from 0, and a subscriber drops a number it has seen as
/// a duplicate): first the viewer sends wheel commands and sensor samples, then the learner
/// does; all along the robot sends tile reports. Counts what arrived where.
fn exchange(robot: &Bus, learner: &Bus, viewer: &Bus) -> Heard {
    let mut robot_cmd: Subscriber<MotorCommand> = robot.subscriber("motor/cmd").unwrap();
    let mut robot_sensors: Subscriber<SensorSample> = robot.subscriber("sensors").unwrap();
    let mut learner_tiles: Subscriber<TileReport> = learner.subscriber("tile").unwrap();
    let mut viewer_tiles: Subscriber<TileReport> = viewer.subscriber("tile").unwrap();
    let mut robot_tx: Publisher<TileReport> = robot.publisher("tile").unwrap();
    assert!(robot_tx.wait_for_subscribers(PATIENCE), "the robot's reports found no subscriber");
    let mut heard = Heard::default();
    let mut seq = 0;
    for (sender, marker) in [(viewer, VIEWER), (learner, LEARNER)] {
        let mut cmd: Publisher<MotorCommand> = sender.publisher("motor/cmd").unwrap();
        let mut fake: Publisher<SensorSample> = sender.publisher("sensors").unwrap();
        if marker == LEARNER {
            assert!(cmd.wait_for_subscribers(PATIENCE), "the learner's commands found no subscriber");
        }
        let end = Instant::now() + SENDING;
        while Instant::now() < end {
            seq += 1;
            cmd.send(&command(seq, marker)).unwrap();
            fake.send(&sample(seq, marker)).unwrap();
            robot_tx.send(&tile_report(seq)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
            drain(&mut robot_cmd, |c| match c.right_mps {
                x if x == LEARNER => heard.robot_cmd_from_learner += 1,
                _ => heard.robot_cmd_from_viewer += 1,
            });
            drain(&mut robot_sensors, |s| match s.ldr_ohm[0] {
                x if x == LEARNER => heard.robot_sensors_from_learner += 1,
                _ => heard.robot_sensors_from_viewer += 1,
            });
            drain(&mut learner_tiles, |_| heard.learner_tiles += 1);
            drain(&mut viewer_tiles, |_| heard.viewer_tiles += 1);
        }
    }
    assert!(seq >= 100, "only {seq} rounds sent in 2 x {SENDING:?}");
    heard
}

fn drain<M: bus::Payload>(rx: &mut Subscriber<M>, mut each: impl FnMut(M)) {
    while let Some(m) = rx.try_recv().unwrap() {
        each(m);
    }
}

#[test]
fn a_peer_publishes_only_the_topics_its_role_owns() {
    let s = Scratch::new("access-roles");
    let g = graph(&s.0, systest::free_port());
    let robot = Bus::new(on(&g, "robot", "bridge")).expect("robot bus");
    let learner = Bus::new(on(&g, "learner-pc", "learner")).expect("learner bus");
    let viewer = Bus::new(viewer(&g)).expect("viewer bus");
    let heard = exchange(&robot, &learner, &viewer);
    assert!(heard.robot_cmd_from_learner >= 20, "the learner's wheel commands must arrive: {heard:?}");
    assert!(heard.learner_tiles >= 20 && heard.viewer_tiles >= 20, "the robot's reports reach both: {heard:?}");
    assert_eq!(heard.robot_cmd_from_viewer, 0, "a viewer's wheel command got through: {heard:?}");
    assert_eq!(heard.robot_sensors_from_learner, 0, "the learner published sensor samples: {heard:?}");
    assert_eq!(heard.robot_sensors_from_viewer, 0, "a viewer published sensor samples: {heard:?}");
}

#[test]
fn without_the_rules_the_same_forbidden_samples_arrive() {
    let s = Scratch::new("access-control");
    let g = graph(&s.0, systest::free_port());
    let mut open = on(&g, "robot", "bridge");
    open.zenoh.access = None;
    let robot = Bus::new(open).expect("robot bus");
    let mut learner = on(&g, "learner-pc", "learner");
    learner.zenoh.access = None;
    let learner = Bus::new(learner).expect("learner bus");
    let viewer = Bus::new(viewer(&g)).expect("viewer bus");
    let heard = exchange(&robot, &learner, &viewer);
    assert!(heard.robot_cmd_from_viewer > 0, "the control must let a viewer's command through: {heard:?}");
    assert!(heard.robot_sensors_from_learner > 0 && heard.robot_sensors_from_viewer > 0, "{heard:?}");
}

#[test]
fn the_generated_rules_follow_the_roles() {
    let s = Scratch::new("access-rules");
    let g = graph(&s.0, 7448);
    let robot = on(&g, "robot", "bridge").zenoh.access.expect("the robot's rules");
    let roles: Vec<(&str, &[String])> = robot.grants.iter().map(|gr| (gr.role.as_str(), &gr.users[..])).collect();
    assert_eq!(
        roles,
        [
            ("learner-pc", &["learner".to_string()][..]),
            ("robot", &["robot".to_string()][..]),
            ("viewer", &["viewer".to_string()][..])
        ]
    );
    let viewer = robot.grants.iter().find(|gr| gr.role == "viewer").unwrap();
    assert!(viewer.publish.is_empty() && viewer.subscribe == ["**"]);
    // The learner connects: it cannot learn its peer's user, so it grants any peer what the
    // robot's role may do, and nothing to the viewer role.
    let learner = on(&g, "learner-pc", "learner").zenoh.access.expect("the learner's rules");
    assert_eq!(learner.grants.len(), 1);
    assert!(learner.grants[0].role == "robot" && learner.grants[0].any_peer());
    // The credentials file is the graph file's neighbour.
    let auth = on(&g, "robot", "bridge").zenoh.auth.unwrap();
    assert_eq!(auth.dictionary_file.as_deref().map(Path::new), Some(s.0.join("remote-users.txt").as_path()));
}
