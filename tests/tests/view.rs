//! `lcsbot view` against real graphs: a lockstep run with a viewer attached gives the same
//! trial log as the run without one (the viewer only observes), and bad input — a port in
//! use, a graph that is not running, an unknown machine, an address that is not HOST:PORT —
//! is a clear error with exit code 2, leaving no shared memory behind. (The WebSocket client's
//! side, subscribing and decoding what comes: `tests/python/test_live.py`.)
use std::time::Duration;
use systest::*;

const LIMIT: Duration = Duration::from_secs(600);
const TRIALS: usize = 20;

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn a_lockstep_run_with_a_viewer_attached_gives_the_same_trial_log() {
    let _serial = serial();
    let s = Scratch::new("view-observer");
    let g = sim_graph(&s.0, "lcsbot_tv1_", &format!("trials = {TRIALS}"));
    let gs = g.to_str().unwrap();
    let alone = s.0.join("alone");
    let out = run_lcsbot(&["run", gs, "--out", alone.to_str().unwrap()], LIMIT);
    assert!(out.status.success(), "run without a viewer failed\n{}", text(&out));

    let port = free_port().to_string();
    let listen = format!("127.0.0.1:{port}");
    // Started before the graph: it waits (up to --wait) for the graph's first message.
    let mut viewer = Watched::new(spawn_lcsbot(&["view", gs, "--listen", &listen, "--wait", "60"]));
    let watched = s.0.join("watched");
    let run = spawn_lcsbot(&["run", gs, "--out", watched.to_str().unwrap()]);
    let line = viewer.wait_for_line("serving ", Duration::from_secs(120));
    assert!(line.contains(&format!("ws://{listen}")), "{line}");
    let out = wait_with_watchdog(run, LIMIT, "the run with a viewer");
    assert!(out.status.success(), "run with a viewer failed\n{}", text(&out));
    // The viewer stops by itself once the run has ended, with a count per view channel.
    let v = viewer.finish(Duration::from_secs(60), "viewer");
    assert!(v.status.success(), "{}", text(&v));
    let vt = text(&v);
    assert!(vt.contains("the run ended"), "{vt}");
    let sent = |ch: &str| -> u64 {
        let line = vt.lines().find(|l| l.split_whitespace().next() == Some(ch)).unwrap_or_else(|| panic!("{ch}: {vt}"));
        line.split_whitespace().nth(1).and_then(|n| n.parse().ok()).unwrap_or(0)
    };
    assert!(sent("/view/scene") > 0 && sent("/view/log") > 0 && sent("/view/reward") > 0, "{vt}");

    let (a, b) = (csv_rows(&alone.join("trials.csv")), csv_rows(&watched.join("trials.csv")));
    assert_eq!(a.len(), TRIALS + 1);
    assert_eq!(a, b, "the trial log with a viewer attached differs");
    assert_eq!(lockstep_skips(&watched), Some(0), "the viewed run waited out a lockstep timeout");
    assert!(shm_files("lcsbot_tv1_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_tv1_"));
}

/// Runs `lcsbot view ARGS` and checks it fails with exit code 2 saying `says`.
fn refused(args: &[&str], says: &str) -> String {
    let out = run_lcsbot(args, Duration::from_secs(120));
    let t = text(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {t}");
    assert!(t.contains(says), "{args:?} did not say {says:?}: {t}");
    assert!(!t.contains("serving "), "{args:?} served: {t}");
    t
}

#[test]
fn bad_input_is_a_clear_error_with_exit_code_2_and_nothing_started() {
    let _serial = serial();
    let s = Scratch::new("view-bad");
    let g = sim_graph(&s.0, "lcsbot_tv2_", &format!("trials = {TRIALS}"));
    let gs = g.to_str().unwrap();
    // Nothing runs this graph.
    let t = refused(&["view", gs, "--listen", &format!("127.0.0.1:{}", free_port()), "--wait", "0.5"], "not running");
    assert!(t.contains("machine 'local'"), "{t}");
    assert!(
        shm_files("lcsbot_tv2_").is_empty(),
        "the refused viewer left shared memory: {:?}",
        shm_files("lcsbot_tv2_")
    );
    refused(&["view", gs, "--machine", "robot"], "machine 'robot' is not one of graph.machines");
    // A port in use (held here).
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = held.local_addr().unwrap().to_string();
    let t =
        refused(&["view", gs, "--listen", &addr, "--wait", "0.5"], &format!("--listen {addr}: cannot listen there"));
    assert!(!t.contains("not running"), "the port was checked after joining the graph: {t}");
    refused(&["view", gs, "--listen", "nonsense"], "--listen nonsense: not HOST:PORT");
    refused(&["view", &s.0.join("none.toml").display().to_string()], "none.toml");
    drop(held);
}
