//! A wireless-like link: the remote-learner graph with the learner's zenoh link through a
//! fault-injecting relay (delay, seeded jitter, stalls shorter than the lockstep timeout).
//! The run completes with the in-process trials and no lockstep skip, only slower; each case
//! prints its wall time, so the note can say how the lockstep run grows with the delay.
use std::time::{Duration, Instant};
use systest::relay::{Faults, Relay};
use systest::*;

const LIMIT: Duration = Duration::from_secs(600);
const TRIALS: usize = 5;

/// The remote-learner graph with the learner connecting through a relay with `faults`;
/// returns (wall seconds, trials.csv rows, stalls injected).
fn through_relay(tag: &str, prefix: &str, faults: Faults) -> (f64, Vec<Vec<String>>, u64) {
    let s = Scratch::new(tag);
    let robot_port = free_port();
    // The relay listens on its own port and forwards to the robot's.
    let relay = Relay::start(robot_port, faults);
    let shipped = "tcp/127.0.0.1:7448";
    let listen = format!("listen = [\"tcp/127.0.0.1:{robot_port}\"]");
    let connect = format!("connect = [\"tcp/127.0.0.1:{}\"]", relay.port);
    let run = format!("experiment = \"xtcs-two\"\ntrials = {TRIALS}\nteleport_home = true");
    let pre = format!("iceoryx2_prefix = \"{prefix}\"");
    let g = graph_copy(
        "remote-learner.toml",
        &s.0,
        "remote-learner.toml",
        &[
            (&format!("listen = [\"{shipped}\"]"), &listen),
            (&format!("connect = [\"{shipped}\"]"), &connect),
            ("iceoryx2_prefix = \"lcsbot_remote_\"", &pre),
            ("experiment = \"xtcs-two\"", &run),
        ],
    );
    let gs = g.to_str().unwrap();
    let (robot_out, learner_out) = (s.0.join("robot-run"), s.0.join("learner-run"));
    let t0 = Instant::now();
    let r = spawn_lcsbot(&["run", gs, "--machine", "robot", "--out", robot_out.to_str().unwrap()]);
    let l = spawn_lcsbot(&["run", gs, "--machine", "learner-pc", "--out", learner_out.to_str().unwrap()]);
    let lo = wait_with_watchdog(l, LIMIT, "learner launcher");
    let ro = wait_with_watchdog(r, Duration::from_secs(120), "robot launcher");
    let wall = t0.elapsed().as_secs_f64();
    assert!(lo.status.success() && ro.status.success(), "{tag}\n{}\n{}", text(&lo), text(&ro));
    assert!(!text(&ro).contains("learner silent"), "{tag}: the arena stepped without the learner\n{}", text(&ro));
    assert_eq!(lockstep_skips(&learner_out), Some(0), "{tag}: lockstep_skips\n{}", text(&lo));
    assert!(relay.bytes.load(std::sync::atomic::Ordering::Relaxed) > 0, "{tag}: nothing crossed the relay");
    let stalls = relay.stalls.load(std::sync::atomic::Ordering::Relaxed);
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
    (wall, csv_rows(&learner_out.join("trials.csv")), stalls)
}

#[test]
fn a_delayed_jittery_stalling_link_slows_the_lockstep_run_but_changes_no_trial() {
    let s = Scratch::new("relay-lab");
    let n = format!("trials={TRIALS}");
    let out = s.0.join("lab");
    let lab = run_lcsbot(
        &[
            "lab",
            "run",
            "xtcs-two",
            "--runs",
            "1",
            "--set",
            &n,
            "--set",
            "teleport_home=true",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert!(lab.status.success(), "{}", text(&lab));
    let reference = csv_rows(&out.join("trials.csv"));
    assert_eq!(reference.len(), TRIALS + 1);

    let ms = Duration::from_millis;
    let cases = [
        ("relay-plain", "lcsbot_rl0_", Faults::none()),
        ("relay-1ms", "lcsbot_rl1_", Faults { delay: ms(1), jitter: ms(1), ..Faults::none() }),
        (
            "relay-3ms-stalls",
            "lcsbot_rl3_",
            // About one chunk in 500 held 300 ms (well inside the 2 s lockstep timeout).
            Faults { delay: ms(3), jitter: ms(2), stall_chance: 0.002, stall: ms(300), seed: 7 },
        ),
    ];
    for (tag, prefix, faults) in cases {
        let (wall, rows, stalls) = through_relay(tag, prefix, faults);
        println!(
            "RELAY {tag}: delay {:?} + jitter < {:?}, {stalls} stalls of {:?}: {TRIALS} trials in {wall:.1} s",
            faults.delay, faults.jitter, faults.stall
        );
        assert_eq!(rows, reference, "{tag}: the trial log differs from the in-process run");
        if faults.stall_chance > 0.0 {
            assert!(stalls > 0, "{tag}: no stall was injected");
        }
    }
}
