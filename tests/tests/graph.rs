//! Whole-system tests of the process graph: real binaries, loopback only, own iceoryx2
//! prefixes and zenoh ports, bounded by watchdogs, cleaning up after themselves.
use std::time::Duration;
use systest::*;

const LIMIT: Duration = Duration::from_secs(600);

/// The graph tests run one at a time: each starts five to eight processes that poll in
/// lockstep, and two graphs at once on two cores only measure the scheduler.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The per-trial CSV of a run folder.
fn trials_csv(dir: &std::path::Path) -> Vec<Vec<String>> {
    csv_rows(&dir.join("trials.csv"))
}

#[test]
fn sim_graph_in_lockstep_matches_the_in_process_run() {
    let _serial = serial();
    let s = Scratch::new("sim");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_t1_\""),
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 20"),
        ],
    );
    let run_dir = s.0.join("graph-run");
    let out = run_lcsbot(&["run", g.to_str().unwrap(), "--out", run_dir.to_str().unwrap()], LIMIT);
    assert!(out.status.success(), "graph failed\n{}", text(&out));
    for f in ["graph.toml", "trials.csv", "summary.json", "summary.md", "success.svg", "checkpoint.lcsbot"] {
        assert!(run_dir.join(f).is_file(), "run folder lacks {f}\n{}", text(&out));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap()).unwrap();
    for k in ["experiment", "system", "runs", "seeds", "params", "per_run", "wall_s", "final"] {
        assert!(summary.get(k).is_some(), "summary.json lacks {k}");
    }
    let lab_dir = s.0.join("lab-run");
    let lab = run_lcsbot(
        &["lab", "run", "xtcs-two", "--runs", "1", "--set", "trials=20", "--quiet", "--out", lab_dir.to_str().unwrap()],
        LIMIT,
    );
    assert!(lab.status.success(), "lab run failed\n{}", text(&lab));
    let (a, b) = (trials_csv(&run_dir), trials_csv(&lab_dir));
    assert_eq!(a.len(), 21, "20 trials and a header\n{a:?}");
    assert_eq!(a, b, "the multi-process trial log differs from the in-process one");
    assert!(shm_files("lcsbot_t1_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_t1_"));
}

#[test]
fn malformed_graph_is_a_clear_error() {
    let _serial = serial();
    let s = Scratch::new("bad");
    let g =
        graph_copy("sim.toml", &s.0, "bad.toml", &[("kind = \"learner\"", "kind = \"learner\"\nrestrat = \"never\"")]);
    let out =
        run_lcsbot(&["run", g.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()], Duration::from_secs(30));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:") && err.contains("restrat"), "{err}");
    let g2 = graph_copy("sim.toml", &s.0, "bad2.toml", &[("type = \"TileReport\"", "type = \"SensorSample\"")]);
    let out = run_lcsbot(&["run", g2.to_str().unwrap()], Duration::from_secs(30));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("bad2.toml:") && err.contains("topics.tile.type"), "{err}");
}

#[test]
fn sigint_to_the_launcher_leaves_no_child_and_no_shared_memory() {
    let _serial = serial();
    let s = Scratch::new("sigint");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_t3_\"")],
    );
    let mut child = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()]));
    let pid = child.id();
    // The arena says so once the five services are up and the simulation runs.
    child.wait_for_line("graph ready", Duration::from_secs(60));
    let kids = children_of(pid);
    assert_eq!(kids.len(), 5, "children: {:?}", kids.iter().map(|&k| comm(k)).collect::<Vec<_>>());
    signal(pid, libc::SIGINT);
    let out = child.finish(Duration::from_secs(60), "launcher after SIGINT");
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    for k in kids {
        assert!(!std::path::Path::new(&format!("/proc/{k}")).exists() || comm(k).is_empty(), "child {k} still alive");
    }
    assert!(shm_files("lcsbot_t3_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_t3_"));
}

#[test]
fn a_hung_learner_stops_the_wheels_and_a_killed_one_resumes() {
    let _serial = serial();
    let s = Scratch::new("kill");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_t4_\""),
            ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 50"),
            // Long enough that the run is still going when the learner is killed 1 s after
            // it resumes (a trial takes a few milliseconds of wall time in lockstep).
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 300\nteleport_home = true"),
        ],
    );
    let mut child = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()]));
    let pid = child.id();
    let t0 = std::time::Instant::now();
    let learner = loop {
        if let Some(k) = child_named(pid, "lcsbot-learner") {
            break k;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no learner process\n{}", child.text_so_far());
        std::thread::sleep(Duration::from_millis(50));
    };
    // Let it calibrate (the checkpoint after calibration is written), then hang it: the
    // graph's clock goes on at one group per lockstep timeout and the watchdog must stop the
    // wheels within 0.5 s of simulated time after the last command.
    let ck = s.0.join("r/checkpoint.lcsbot");
    while !ck.is_file() {
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint after calibration\n{}", child.text_so_far());
        std::thread::sleep(Duration::from_millis(50));
    }
    signal(learner, libc::SIGSTOP);
    child.wait_for_line("watchdog: commands stale", Duration::from_secs(120));
    signal(learner, libc::SIGCONT);
    // Back at work (the arena hears its acknowledgements again), then killed: the launcher
    // restarts it with --resume from the checkpoint.
    child.wait_for_line("learner answering again", Duration::from_secs(120));
    signal(learner, libc::SIGKILL);
    let out = child.finish(LIMIT, "graph after the learner was killed");
    let all = text(&out);
    let line = all
        .lines()
        .find(|l| l.contains("watchdog: commands stale"))
        .unwrap_or_else(|| panic!("no watchdog stop\n{all}"));
    let at: f64 = field(line, "at_s");
    let last: f64 = field(line, "last_cmd_s");
    assert!(at - last <= 0.5 + 0.0101, "stopped {:.3} s after the last command\n{line}", at - last);
    assert!(at - last > 0.45, "stopped before the watchdog time\n{line}");
    assert!(all.contains("restart 1 of"), "learner not restarted\n{all}");
    assert!(all.contains("resuming from the checkpoint"), "learner did not resume\n{all}");
    assert!(out.status.success(), "the run did not go on after the learner came back\n{all}");
    let rows = trials_csv(&s.0.join("r"));
    assert_eq!(rows.len(), 301, "300 trials and a header\n{rows:?}");
    assert!(shm_files("lcsbot_t4_").is_empty());
}

fn field(line: &str, key: &str) -> f64 {
    let pat = format!("{key}=");
    let i = line.find(&pat).unwrap_or_else(|| panic!("no {key} in {line}")) + pat.len();
    line[i..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .next()
        .unwrap_or("")
        .parse()
        .unwrap_or_else(|_| panic!("bad {key} in {line}"))
}

#[test]
fn a_remote_learner_lost_over_zenoh_stops_the_wheels_and_the_run_goes_on() {
    let _serial = serial();
    let s = Scratch::new("remote");
    let ep = free_endpoint();
    let (listen, connect) = (format!("listen = [\"{ep}\"]"), format!("connect = [\"{ep}\"]"));
    let g = graph_copy(
        "remote-learner.toml",
        &s.0,
        "remote-learner.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_remote_\"", "iceoryx2_prefix = \"lcsbot_t6_\""),
            ("listen = [\"tcp/127.0.0.1:7448\"]", &listen),
            ("connect = [\"tcp/127.0.0.1:7448\"]", &connect),
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 20\nteleport_home = true"),
        ],
    );
    let gs = g.to_str().unwrap();
    // One launcher per machine, the same graph file: the robot side (arena, sensors, tile
    // monitor, motor driver, bridge) and the learner alone, joined over zenoh on loopback.
    let robot_out = s.0.join("robot-run");
    let learner_out = s.0.join("learner-run");
    let r = spawn_lcsbot(&["run", gs, "--machine", "robot", "--out", robot_out.to_str().unwrap()]);
    let l = spawn_lcsbot(&["run", gs, "--machine", "learner-pc", "--out", learner_out.to_str().unwrap()]);
    // Once the learner has calibrated (its first checkpoint), kill it: the robot side must
    // see its liveliness vanish and stop the wheels; the learner side restarts it, it
    // resumes, and the run completes.
    let t0 = std::time::Instant::now();
    let ck = learner_out.join("checkpoint.lcsbot");
    while !ck.is_file() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint after calibration");
        std::thread::sleep(Duration::from_millis(20));
    }
    let learner = child_named(l.id(), "lcsbot-learner").expect("learner");
    signal(learner, libc::SIGKILL);
    let lo = wait_with_watchdog(l, LIMIT, "learner launcher");
    if !lo.status.success() {
        for k in children_of(r.id()) {
            signal(k, libc::SIGKILL);
        }
        signal(r.id(), libc::SIGKILL);
        let ro = r.wait_with_output().expect("robot output");
        panic!("learner side failed\n{}\nrobot side:\n{}", text(&lo), text(&ro));
    }
    let ro = wait_with_watchdog(r, Duration::from_secs(60), "robot launcher");
    let (robot, learner_side) = (text(&ro), text(&lo));
    assert!(ro.status.success(), "robot side failed\n{robot}");
    // Lost, then reachable again after that (the start-up "reachable" does not count).
    let lost = robot.find("learner lost (its liveliness token vanished): wheels stopped");
    let lost = lost.unwrap_or_else(|| panic!("the robot side never saw the learner go\n{robot}"));
    assert!(robot[lost..].contains("learner reachable again"), "the learner never came back\n{robot}");
    assert!(learner_side.contains("restart 1 of"), "learner not restarted\n{learner_side}");
    assert!(learner_side.contains("resuming from the checkpoint"), "{learner_side}");
    // The learner writes the per-trial log on its own machine.
    let rows = trials_csv(&learner_out);
    assert_eq!(rows.len(), 21, "20 trials and a header\n{rows:?}");
    assert!(shm_files("lcsbot_t6_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_t6_"));
}

#[test]
fn speed_mode_paces_simulated_time_by_the_wall_clock() {
    let _serial = serial();
    let s = Scratch::new("speed");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("clock = \"lockstep\"", "clock = \"speed\"\nspeed = 100.0"),
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_t7_\""),
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 2\nteleport_home = true"),
        ],
    );
    let t0 = std::time::Instant::now();
    let out = run_lcsbot(&["run", g.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()], LIMIT);
    let whole_run_s = t0.elapsed().as_secs_f64();
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert_eq!(trials_csv(&s.0.join("r")).len(), 3, "2 trials and a header\n{all}");
    // Paced, not free-running: at 100x, simulated time cannot have run ahead of 100 times the
    // wall clock, neither by the arena's own count nor by this test's watch (the arena stops
    // on a group it had already paced to; 1 ms is for rounding). In lockstep the same two
    // trials take a fraction of that wall time, so this fails if pacing breaks. No upper
    // bound: a loaded machine may fall behind at will.
    let line = all.lines().find(|l| l.contains("arena stopped")).unwrap_or_else(|| panic!("no arena summary\n{all}"));
    let (sim_s, wall_s) = (field(line, "sim_s"), field(line, "wall_s"));
    assert!(sim_s > 10.0, "two trials are more than 10 s of simulated time\n{line}");
    let earliest = sim_s / 100.0 - 0.001;
    assert!(wall_s >= earliest, "ran ahead of the wall clock: {sim_s:.1} s simulated in {wall_s:.3} s\n{line}");
    assert!(whole_run_s >= earliest, "the run took {whole_run_s:.3} s for {sim_s:.1} s simulated at 100x\n{line}");
    assert!(shm_files("lcsbot_t7_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_t7_"));
}

#[test]
fn a_learner_killed_before_its_first_checkpoint_calibrates_again() {
    let _serial = serial();
    let s = Scratch::new("precal");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_t8_\""),
            ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 100"),
            // The published calibration (100 readings an end): a kill inside it often comes
            // while the robot is turned away from the lamp, which is what fails without the
            // calibration pose (a longer calibration would be killed while still at the lamp
            // and pass either way).
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 10\nteleport_home = true"),
        ],
    );
    // Catch the learner after the graph is up (its ports are open) but before it has
    // calibrated; a run where it got as far as its checkpoint is let go and tried again.
    for attempt in 0..20 {
        let out_dir = s.0.join(format!("r{attempt}"));
        let mut child = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
        child.wait_for_line("graph ready", Duration::from_secs(60));
        let learner = child_named(child.id(), "lcsbot-learner").expect("learner process");
        signal(learner, libc::SIGSTOP);
        let caught = !out_dir.join("checkpoint.lcsbot").is_file();
        signal(learner, if caught { libc::SIGKILL } else { libc::SIGCONT });
        let out = child.finish(LIMIT, "graph after an early kill");
        let all = text(&out);
        assert!(out.status.success(), "{all}");
        if !caught {
            continue;
        }
        // The restarted learner had nothing to resume: it asked for the calibration pose and
        // calibrated (off the lamp a calibration fails: bright end not below dark end).
        assert!(all.contains("restart 1 of"), "learner not restarted\n{all}");
        assert!(!all.contains("resuming from the checkpoint"), "{all}");
        assert!(!all.contains("calibration:"), "a calibration failed\n{all}");
        assert_eq!(trials_csv(&out_dir).len(), 11, "10 trials and a header\n{all}");
        assert!(shm_files("lcsbot_t8_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_t8_"));
        return;
    }
    panic!("the learner always reached its first checkpoint before it could be stopped");
}
