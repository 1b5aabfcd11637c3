//! Lockstep across machines: the learner's per-trial log does not depend on how the graph's
//! processes are spread. The remote-learner graph (the learner alone on a second machine) and
//! the robot/PC split (the tile monitor on the PC) give the trials `lcsbot lab run` gives in
//! one process, over loopback and across two network namespaces joined by a veth pair (the
//! latter as root only; the test says why it skips otherwise). And a run in which a lockstep
//! wait times out says so in its `summary.json`.
use std::path::Path;
use std::process::Child;
use std::time::Duration;
use systest::netns::NetnsPair;
use systest::*;

const LIMIT: Duration = Duration::from_secs(600);
const TRIALS: usize = 20;

/// One graph at a time (each runs six to eight processes that poll in lockstep).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// How the graph's two machines reach each other.
enum Link<'a> {
    /// Both on this machine's loopback.
    Loopback,
    /// Each machine in its own namespace, zenoh over the veth addresses.
    Namespaces(&'a NetnsPair),
}

impl Link<'_> {
    /// Edits that point the shipped graph's two zenoh sections at this link: the listening
    /// machine's endpoint `listen_at`, the other connecting to it.
    fn edits(&self, shipped_port: u16) -> Vec<(String, String)> {
        let (host, port, extra) = match self {
            Link::Loopback => ("127.0.0.1".to_string(), free_port(), ""),
            // A fresh namespace has no listener: the shipped port is free there.
            Link::Namespaces(ns) => (ns.robot_ip.clone(), shipped_port, "\nallow_non_loopback = true"),
        };
        let shipped = format!("tcp/127.0.0.1:{shipped_port}");
        vec![
            (format!("listen = [\"{shipped}\"]"), format!("listen = [\"tcp/{host}:{port}\"]{extra}")),
            (format!("connect = [\"{shipped}\"]"), format!("connect = [\"tcp/{host}:{port}\"]{extra}")),
        ]
    }

    /// Starts `lcsbot ARGS` on the graph's first machine (`robot = true`) or its second.
    fn spawn(&self, robot: bool, args: &[&str]) -> Child {
        match self {
            Link::Loopback => spawn_lcsbot(args),
            Link::Namespaces(ns) => {
                piped(&mut ns.command(if robot { &ns.robot } else { &ns.other }, &bin_dir().join("lcsbot")))
                    .args(args)
                    .spawn()
                    .expect("start lcsbot in a namespace")
            }
        }
    }
}

/// The per-trial CSV of a run folder.
fn trials_csv(dir: &Path) -> Vec<Vec<String>> {
    csv_rows(&dir.join("trials.csv"))
}

/// The in-process run of the same experiment (the reference log).
fn lab_trials(dir: &Path, trials: usize, teleport: bool) -> Vec<Vec<String>> {
    let n = format!("trials={trials}");
    let mut args = vec!["lab", "run", "xtcs-two", "--runs", "1", "--set", &n, "--quiet"];
    if teleport {
        args.extend(["--set", "teleport_home=true"]);
    }
    let out = dir.to_str().unwrap();
    args.extend(["--out", out]);
    let lab = run_lcsbot(&args, LIMIT);
    assert!(lab.status.success(), "lab run failed\n{}", text(&lab));
    trials_csv(dir)
}

/// Waits for both launchers; if one fails, the other is killed and both outputs reported.
fn wait_pair(first: Child, second: Child, what: &str) -> (String, String) {
    let a = wait_with_watchdog(first, LIMIT, what);
    if !a.status.success() {
        for k in children_of(second.id()) {
            signal(k, libc::SIGKILL);
        }
        signal(second.id(), libc::SIGKILL);
        let b = second.wait_with_output().expect("second launcher's output");
        panic!("{what}: the first launcher failed\n{}\nthe second:\n{}", text(&a), text(&b));
    }
    let b = wait_with_watchdog(second, Duration::from_secs(120), what);
    assert!(b.status.success(), "{what}: the second launcher failed\n{}\nthe first:\n{}", text(&b), text(&a));
    (text(&a), text(&b))
}

/// The remote-learner graph over `link`: its learner's log equals the in-process one.
fn remote_learner(link: &Link<'_>, tag: &str, prefix: &str, teleport: bool) {
    let s = Scratch::new(tag);
    let extra = if teleport { "\nteleport_home = true" } else { "" };
    let mut edits = link.edits(7448);
    edits.push(("iceoryx2_prefix = \"lcsbot_remote_\"".into(), format!("iceoryx2_prefix = \"{prefix}\"")));
    edits.push(("experiment = \"xtcs-two\"".into(), format!("experiment = \"xtcs-two\"\ntrials = {TRIALS}{extra}")));
    let edits: Vec<(&str, &str)> = edits.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let g = graph_copy("remote-learner.toml", &s.0, "remote-learner.toml", &edits);
    let gs = g.to_str().unwrap();
    let (robot_out, learner_out) = (s.0.join("robot-run"), s.0.join("learner-run"));
    let r = link.spawn(true, &["run", gs, "--machine", "robot", "--out", robot_out.to_str().unwrap()]);
    let l = link.spawn(false, &["run", gs, "--machine", "learner-pc", "--out", learner_out.to_str().unwrap()]);
    let (learner, robot) = wait_pair(l, r, "remote-learner graph");
    assert!(!robot.contains("learner silent") && !robot.contains("did not arrive"), "{robot}");
    assert!(!learner.contains("did not acknowledge") && !learner.contains("did not arrive"), "{learner}");
    let a = trials_csv(&learner_out);
    assert_eq!(a.len(), TRIALS + 1, "{TRIALS} trials and a header\n{a:?}");
    assert_eq!(lockstep_skips(&learner_out), Some(0), "lockstep_skips in the learner's summary\n{learner}");
    let b = lab_trials(&s.0.join("lab-run"), TRIALS, teleport);
    assert_eq!(a, b, "the remote learner's trial log differs from the in-process one (teleport {teleport})");
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
}

/// The robot/PC split over `link`: the robot's learner log equals the in-process one.
fn robot_pc_split(link: &Link<'_>, tag: &str, prefix: &str) {
    let s = Scratch::new(tag);
    let mut edits = link.edits(7447);
    edits.push(("iceoryx2_prefix = \"lcsbot_split_\"".into(), format!("iceoryx2_prefix = \"{prefix}\"")));
    edits.push((
        "experiment = \"xtcs-two\"".into(),
        format!("experiment = \"xtcs-two\"\ntrials = {TRIALS}\nteleport_home = true"),
    ));
    let edits: Vec<(&str, &str)> = edits.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let robot = graph_copy("robot.toml", &s.0, "robot.toml", &edits);
    let pc = graph_copy("pc.toml", &s.0, "pc.toml", &edits);
    let robot_out = s.0.join("robot-run");
    let r = link.spawn(true, &["run", robot.to_str().unwrap(), "--out", robot_out.to_str().unwrap()]);
    let p = link.spawn(false, &["run", pc.to_str().unwrap(), "--out", s.0.join("pc-run").to_str().unwrap()]);
    let (ro, _) = wait_pair(r, p, "robot/PC split");
    assert!(!ro.contains("did not arrive") && !ro.contains("did not acknowledge"), "{ro}");
    let rows = trials_csv(&robot_out);
    assert_eq!(rows.len(), TRIALS + 1, "{rows:?}");
    assert_eq!(lockstep_skips(&robot_out), Some(0), "lockstep_skips in the robot's summary\n{ro}");
    assert_eq!(rows, lab_trials(&s.0.join("lab-run"), TRIALS, true), "the robot/PC split's trial log differs");
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
}

/// The namespace pair, or `None` with the reason printed (the test then passes as skipped).
fn namespaces(tag: &str) -> Option<NetnsPair> {
    match NetnsPair::new(tag) {
        Ok(ns) => Some(ns),
        Err(why) => {
            eprintln!("SKIPPED: cannot make two network namespaces here: {why}");
            None
        }
    }
}

#[test]
fn a_remote_learner_in_lockstep_logs_the_same_trials_as_one_process() {
    // The bridge forwards each topic on its own, so acknowledgements can overtake what they
    // vouch for: the acks name the sequence numbers they cover. With the wander home and with
    // teleporting (which hangs on the learner's trial events reaching the arena in time).
    let _serial = serial();
    remote_learner(&Link::Loopback, "remote-lo-walk", "lcsbot_r1_", false);
    remote_learner(&Link::Loopback, "remote-lo-tele", "lcsbot_r2_", true);
}

#[test]
fn the_robot_pc_split_in_lockstep_logs_the_same_trials_as_one_process() {
    let _serial = serial();
    robot_pc_split(&Link::Loopback, "split-lo", "lcsbot_r3_");
}

#[test]
fn across_two_network_namespaces_a_remote_learner_logs_the_same_trials() {
    let _serial = serial();
    let Some(ns) = namespaces("rl") else { return };
    remote_learner(&Link::Namespaces(&ns), "remote-ns", "lcsbot_r4_", false);
}

#[test]
fn across_two_network_namespaces_the_robot_pc_split_logs_the_same_trials() {
    let _serial = serial();
    let Some(ns) = namespaces("sp") else { return };
    robot_pc_split(&Link::Namespaces(&ns), "split-ns", "lcsbot_r5_");
}

#[test]
fn a_lockstep_run_whose_timeout_fires_says_so_in_its_summary() {
    let _serial = serial();
    let s = Scratch::new("skips");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_r6_\""),
            ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 100"),
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 6\nteleport_home = true"),
        ],
    );
    let out_dir = s.0.join("run");
    let mut w = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
    // After the first trial, the learner is stopped for ten lockstep timeouts (the sleep is
    // the fault, not a wait for anything): the arena steps on without it.
    w.wait_for_line("trial 1/6", LIMIT);
    let learner = child_named(w.id(), "lcsbot-learner").expect("learner process");
    signal(learner, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1000));
    signal(learner, libc::SIGCONT);
    let out = w.finish(LIMIT, "graph with a stalled learner");
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert!(all.contains("learner silent"), "the arena did not step on without the learner\n{all}");
    let skips = lockstep_skips(&out_dir).unwrap_or_else(|| panic!("no lockstep_skips in the summary\n{all}"));
    assert!(skips >= 1, "lockstep_skips {skips} after a stall past the timeout\n{all}");
    assert!(all.contains("not comparable"), "the learner did not warn that the run is not comparable\n{all}");
    assert!(shm_files("lcsbot_r6_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_r6_"));
}

/// The learner's launcher and the robot's, across the namespaces; the link between them
/// goes down for 5 s while a trial is in flight (once the learner's `Started` of a trial is
/// seen on the robot; if that trial ends before the link is down, the next one is tried, up
/// to three times). The liveliness token of the learner vanishes with the link (zenoh's
/// lease, 1 s), so the motor driver stops the wheels within the watchdog time of the last
/// command; the arena steps on without the learner (lockstep timeouts); when the link is back
/// the learner finds samples missing, abandons the trial in flight (not counted, the learning
/// system back to its state at the trial's start) and runs it again. The run completes with
/// every trial once.
#[test]
fn across_two_network_namespaces_a_link_down_for_five_seconds_abandons_the_trial_in_flight() {
    use msgs::{MotorCommand, MotorState, TrialEvent, TrialEventKind};
    const N: usize = 60;
    let _serial = serial();
    let Some(ns) = namespaces("dn") else { return };
    let link = Link::Namespaces(&ns);
    let s = Scratch::new("link-down");
    let prefix = "lcsbot_r7_";
    let mut edits = link.edits(7448);
    edits.push(("iceoryx2_prefix = \"lcsbot_remote_\"".into(), format!("iceoryx2_prefix = \"{prefix}\"")));
    edits.push((
        "experiment = \"xtcs-two\"".into(),
        format!("experiment = \"xtcs-two\"\ntrials = {N}\nteleport_home = true"),
    ));
    let edits: Vec<(&str, &str)> = edits.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let g = graph_copy("remote-learner.toml", &s.0, "remote-learner.toml", &edits);
    let gs = g.to_str().unwrap();
    let (robot_out, learner_out) = (s.0.join("robot-run"), s.0.join("learner-run"));
    let r = link.spawn(true, &["run", gs, "--machine", "robot", "--out", robot_out.to_str().unwrap()]);
    let mut robot = Watched::new(r);
    let l = link.spawn(false, &["run", gs, "--machine", "learner-pc", "--out", learner_out.to_str().unwrap()]);
    let learner = Watched::new(l);
    robot.wait_for_line("graph ready", Duration::from_secs(120));
    // On the robot's machine (its shared memory is the host's): what the run did, to check
    // afterwards, and the trial events as they come, to time the fault.
    let file = s.0.join("robot.mcap");
    let mut args = vec!["record", gs, "--machine", "robot", "--out", file.to_str().unwrap()];
    args.extend(["--topics", "trial", "motor/cmd", "motor/state"]);
    let mut rec = Watched::new(spawn_lcsbot(&args));
    rec.wait_for_line("recording ", Duration::from_secs(60));
    let mut echo = Watched::new(spawn_lcsbot(&["topic", "echo", gs, "trial", "--machine", "robot", "--json"]));
    let event = |echo: &mut Watched| -> TrialEvent {
        let line = echo.next_line(LIMIT).expect("a trial event within the limit");
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"))
    };
    let mut abandoned = None;
    for _attempt in 0..3 {
        let started = loop {
            let e = event(&mut echo);
            if e.kind() == TrialEventKind::Started && (e.trial as usize) < N - 1 {
                break e;
            }
        };
        ns.set_link(false).expect("link down");
        // The fault itself lasts 5 s (the sleep is the fault, not a wait for anything).
        std::thread::sleep(Duration::from_secs(5));
        ns.set_link(true).expect("link up");
        let next = event(&mut echo);
        if next.kind() == TrialEventKind::Abandoned {
            assert_eq!(next.trial, started.trial, "the abandoned trial is the one in flight");
            abandoned = Some(next);
            break;
        }
        // The trial ended before the link went down: try again on the next one.
    }
    let abandoned = abandoned.expect("three link drops, none while a trial was in flight");
    let learner_o = learner.finish(LIMIT, "learner-pc launcher");
    let robot_o = robot.finish(Duration::from_secs(120), "robot launcher");
    let (lt, rt) = (text(&learner_o), text(&robot_o));
    assert!(learner_o.status.success(), "{lt}\nrobot:\n{rt}");
    assert!(robot_o.status.success(), "{rt}\nlearner:\n{lt}");
    signal(echo.id(), libc::SIGINT);
    let _ = echo.finish(Duration::from_secs(30), "topic echo");
    let rec_o = rec.finish(Duration::from_secs(60), "recorder");
    assert!(rec_o.status.success(), "{}", text(&rec_o));
    assert!(lt.contains("the trial in flight is abandoned"), "{lt}");
    assert!(rt.contains("learner lost"), "the motor driver did not see the learner go\n{rt}");

    // Every trial once, the abandoned one too (run again), none counted twice.
    let rows = trials_csv(&learner_out);
    assert_eq!(rows.len(), N + 1, "{rows:?}");
    let idx: Vec<String> = rows[1..].iter().map(|r| r[2].clone()).collect();
    assert_eq!(idx, (0..N).map(|i| i.to_string()).collect::<Vec<_>>(), "trial indices\n{rows:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(learner_out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["abandoned_trials"].as_u64() >= Some(1), "{summary}");

    // The wheels stopped within the watchdog time (0.5 s of the graph clock) of the last
    // command before the link went down.
    let r = rec::recording::Recording::open(&file).expect("the recording opens");
    let t_a = abandoned.header.stamp_ns;
    let cmds = r.messages::<MotorCommand>("motor/cmd").unwrap();
    let last = cmds.iter().map(|c| c.header.stamp_ns).filter(|&t| t < t_a).max().expect("commands before the gap");
    let states = r.messages::<MotorState>("motor/state").unwrap();
    let stop = states
        .iter()
        .find(|m| m.header.stamp_ns > last && m.left_mps == 0.0 && m.right_mps == 0.0)
        .expect("a stopped wheel state after the last command");
    let after_s = (stop.header.stamp_ns - last) as f64 * 1e-9;
    let said = lt.lines().find(|l| l.contains("the trial in flight is abandoned")).unwrap_or("");
    eprintln!(
        "LINK DOWN: trial {} abandoned; wheels stopped {after_s:.3} s after the last command; lockstep_skips {}; the learner: {said}",
        abandoned.trial, summary["lockstep_skips"]
    );
    assert!(after_s <= 0.5, "wheels stopped {after_s} s after the last command");
    let events = r.messages::<TrialEvent>("trial").unwrap();
    let ended: Vec<u32> = events.iter().filter(|e| e.kind() == TrialEventKind::Ended).map(|e| e.trial).collect();
    assert_eq!(ended, (0..N as u32).collect::<Vec<_>>(), "each trial ended once");
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
}
