//! Record and replay, and the topic tools, against real graphs: `lcsbot record` writes a
//! short lockstep run to MCAP; the sensors and tile reports of that recording, replayed into
//! a fresh learner with the same seed, give the same motor commands, trial events, statistics
//! and trial log; a truncated recording is refused naming the file; `lcsbot topic list | echo
//! | hz` and the recorder read a running graph over iceoryx2 on its machine and over zenoh
//! from the other machine of the remote-learner graph. The replay at the recorded pace (50x)
//! gives the same trials too.
use msgs::{LearnerStats, MotorCommand, TrialEvent};
use rec::recording::Recording;
use std::path::{Path, PathBuf};
use std::time::Duration;
use systest::*;

const LIMIT: Duration = Duration::from_secs(600);
const TRIALS: usize = 4;

/// One graph at a time (each starts several processes that poll in lockstep).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Starts `lcsbot record GRAPH --out FILE` and waits until it records.
fn start_recorder(graph: &Path, out: &Path, extra: &[&str]) -> Watched {
    let mut args = vec!["record", graph.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let mut w = Watched::new(spawn_lcsbot(&args));
    w.wait_for_line("recording ", Duration::from_secs(60));
    w
}

/// A replay graph: the recording's sensors and tile reports into a fresh learner.
fn replay_graph(dir: &Path, prefix: &str, recording: &Path) -> PathBuf {
    replay_graph_clocked(dir, prefix, recording, "clock = \"lockstep\"")
}

/// [`replay_graph`] with another `clock = ...` line (and `speed = ...`).
fn replay_graph_clocked(dir: &Path, prefix: &str, recording: &Path, clock: &str) -> PathBuf {
    let r = recording.display();
    let text = format!(
        r#"[graph]
name = "replay"
robot = "r1"
{clock}
seed = 0
iceoryx2_prefix = "{prefix}"

[run]
experiment = "xtcs-two"
trials = {TRIALS}
lockstep_timeout_ms = 1000

[bus]
default_backend = "iceoryx2"
queue_depth = 256

[bus.iceoryx2]
max_publishers = 8
max_subscribers = 8

[[process]]
name = "sensors"
kind = "sensors"
backend = "replay"
params = {{ recording = "{r}" }}

[[process]]
name = "tile-monitor"
kind = "tile-monitor"
backend = "replay"
params = {{ recording = "{r}" }}

[[process]]
name = "learner"
kind = "learner"
"#
    );
    let p = dir.join(format!("{prefix}replay.toml"));
    std::fs::write(&p, systest::own_prefixes(&text)).expect("write the replay graph");
    p
}

#[test]
fn a_replayed_recording_gives_a_fresh_learner_the_same_decisions() {
    let _serial = serial();
    let s = Scratch::new("record");
    let g = sim_graph(&s.0, "lcsbot_tr1_", &format!("trials = {TRIALS}"));
    let file = s.0.join("run.mcap");
    let recorder = start_recorder(&g, &file, &[]);
    let run_dir = s.0.join("run");
    let out = run_lcsbot(&["run", g.to_str().unwrap(), "--out", run_dir.to_str().unwrap()], LIMIT);
    assert!(out.status.success(), "recorded run failed\n{}", text(&out));
    // The recorder stops by itself once the run has ended.
    let rec_out = recorder.finish(Duration::from_secs(60), "recorder");
    assert!(rec_out.status.success(), "{}", text(&rec_out));
    assert!(text(&rec_out).contains("the run ended"), "{}", text(&rec_out));
    let recorded = Recording::open(&file).expect("the recording opens");
    assert_eq!(recorded.metadata()["graph"], std::fs::read_to_string(&g).unwrap());
    let postcard = recorded.topics().keys().filter(|t| !t.starts_with("/view/")).count();
    assert_eq!(postcard, msgs::topics::ALL.len() - 1 + 5, "{:?}", recorded.topics());
    assert_eq!(recorded.topics().len(), postcard + rec::view::CHANNEL_COUNT, "{:?}", recorded.topics());
    let samples = recorded.messages::<msgs::SensorSample>("sensors").unwrap();
    assert!(samples.len() > 100, "{} samples", samples.len());

    // The replay, itself recorded.
    let rg = replay_graph(&s.0, "lcsbot_tr2_", &file);
    let file2 = s.0.join("replay.mcap");
    let recorder2 = start_recorder(&rg, &file2, &[]);
    let replay_dir = s.0.join("replay");
    let out2 = run_lcsbot(&["run", rg.to_str().unwrap(), "--out", replay_dir.to_str().unwrap()], LIMIT);
    assert!(out2.status.success(), "replay failed\n{}", text(&out2));
    let rec2 = recorder2.finish(Duration::from_secs(60), "recorder of the replay");
    assert!(rec2.status.success(), "{}", text(&rec2));
    let replayed = Recording::open(&file2).expect("the replay's recording opens");
    assert_eq!(replayed.messages::<msgs::SensorSample>("sensors").unwrap(), samples, "samples replayed differ");
    let cmds = |r: &Recording| r.messages::<MotorCommand>("motor/cmd").unwrap();
    let (a, b) = (cmds(&recorded), cmds(&replayed));
    assert_eq!(a.len(), samples.len(), "one command per sample");
    assert_eq!(a, b, "the replayed learner's motor commands differ");
    assert_eq!(
        recorded.messages::<TrialEvent>("trial").unwrap(),
        replayed.messages::<TrialEvent>("trial").unwrap(),
        "trial events differ"
    );
    assert_eq!(
        recorded.messages::<LearnerStats>("learner/stats").unwrap(),
        replayed.messages::<LearnerStats>("learner/stats").unwrap(),
        "learner statistics differ"
    );
    let (ta, tb) = (csv_rows(&run_dir.join("trials.csv")), csv_rows(&replay_dir.join("trials.csv")));
    assert_eq!(ta.len(), TRIALS + 1);
    assert_eq!(ta, tb, "trial logs differ");
    assert_eq!(lockstep_skips(&replay_dir), Some(0), "the replay waited out a lockstep timeout");

    // At the recorded pace, 50 times faster: the same trials, and no sooner than the pace
    // allows (a lower bound only: the machine may be slower).
    let sg = replay_graph_clocked(&s.0, "lcsbot_tr7_", &file, "clock = \"speed\"\nspeed = 50.0");
    let paced_dir = s.0.join("paced");
    let t0 = std::time::Instant::now();
    let out3 = run_lcsbot(&["run", sg.to_str().unwrap(), "--out", paced_dir.to_str().unwrap()], LIMIT);
    let wall = t0.elapsed().as_secs_f64();
    assert!(out3.status.success(), "paced replay failed\n{}", text(&out3));
    let span_s = (samples.last().unwrap().header.stamp_ns - samples[0].header.stamp_ns) as f64 * 1e-9;
    assert!(wall >= span_s / 50.0, "{wall} s for {span_s} s of recording at 50x");
    assert_eq!(csv_rows(&paced_dir.join("trials.csv")), ta, "the paced replay's trial log differs");
    for p in ["lcsbot_tr1_", "lcsbot_tr2_", "lcsbot_tr7_"] {
        assert!(shm_files(p).is_empty(), "stale shared memory: {:?}", shm_files(p));
    }
}

#[test]
fn a_truncated_recording_is_refused_naming_the_file() {
    let _serial = serial();
    let s = Scratch::new("rec-bad");
    // A recording of nothing at all, finalised by SIGINT before any graph ran.
    let g = sim_graph(&s.0, "lcsbot_tr3_", &format!("trials = {TRIALS}"));
    let good = s.0.join("empty.mcap");
    let rec = start_recorder(&g, &good, &["--topics", "sensors", "tile"]);
    signal(rec.id(), libc::SIGINT);
    let out = rec.finish(Duration::from_secs(60), "recorder after SIGINT");
    assert!(out.status.success(), "{}", text(&out));
    let r = Recording::open(&good).expect("a stopped recorder's file opens");
    // The postcard channels asked for; the view channels are in every recording (--no-view
    // leaves them out).
    let postcard: Vec<_> = r.topics().keys().filter(|t| !t.starts_with("/view/")).collect();
    assert_eq!(postcard, ["sensors", "tile"]);
    assert_eq!(r.topics().len(), 2 + rec::view::CHANNEL_COUNT, "{:?}", r.topics());
    let bytes = std::fs::read(&good).unwrap();
    let cut = s.0.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let rg = replay_graph(&s.0, "lcsbot_tr4_", &cut);
    let out = run_lcsbot(&["run", rg.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()], LIMIT);
    assert!(!out.status.success(), "a truncated recording was played\n{}", text(&out));
    let all = text(&out);
    assert!(all.contains(&format!("{}: not a readable MCAP recording", cut.display())), "{all}");
    assert!(!all.contains("panicked"), "{all}");
    // Unknown topics, to the recorder and the tools alike, name the topic.
    for args in [
        vec!["record", g.to_str().unwrap(), "--out", s.0.join("x.mcap").to_str().unwrap(), "--topics", "sensorz"],
        vec!["topic", "echo", g.to_str().unwrap(), "sensorz"],
        vec!["topic", "hz", g.to_str().unwrap(), "sensorz"],
    ] {
        let out = run_lcsbot(&args, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}\n{}", text(&out));
        assert!(err.contains("unknown topic 'sensorz'") && err.contains("sensors"), "{args:?}: {err}");
    }
    // The recorder ran on this prefix with no graph, so no launcher removed what iceoryx2
    // keeps per prefix (its global management file): the test removes its own, and the
    // failed replay's prefix (run by a launcher) must have been left clean.
    for f in shm_files("lcsbot_tr3_") {
        let _ = std::fs::remove_file(f);
    }
    assert!(shm_files("lcsbot_tr4_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_tr4_"));
}

/// Runs `lcsbot topic ...` to completion and returns its stdout.
fn topic(args: &[&str]) -> String {
    let mut all = vec!["topic"];
    all.extend_from_slice(args);
    let out = run_lcsbot(&all, Duration::from_secs(120));
    assert!(out.status.success(), "lcsbot {all:?}\n{}", text(&out));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The checks of the tools on a running graph, from `machine`.
fn check_tools(g: &str, machine: &str) {
    let m = ["--machine", machine];
    let list = topic(&[&["list", g][..], &m, &["--wait", "1"]].concat());
    let line = list.lines().find(|l| l.starts_with("sensors ")).unwrap_or_else(|| panic!("{list}"));
    let cols: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(cols[1], "SensorSample", "{list}");
    assert!(cols[3].parse::<u64>().unwrap() > 0, "no sensor samples within the wait\n{list}");
    let echo = topic(&[&["echo", g, "sensors"][..], &m, &["--json", "--count", "5"]].concat());
    let seqs: Vec<u64> = echo
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .map(|v| v["header"]["seq"].as_u64().expect("header.seq"))
        .collect();
    assert_eq!(seqs.len(), 5, "{echo}");
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{echo}");
    let plain = topic(&[&["echo", g, "sensors"][..], &m, &["--count", "1"]].concat());
    assert!(plain.starts_with("SensorSample { header: Header { seq: "), "{plain}");
    let hz = topic(&[&["hz", g, "sensors"][..], &m, &["--count", "40", "--window", "0.2"]].concat());
    let total = hz.lines().last().unwrap_or("");
    assert!(total.starts_with("total: rate ") && total.contains("gaps 0") && total.ends_with("n 40"), "{hz}");
    let rate: f64 = total.split_whitespace().nth(2).and_then(|r| r.parse().ok()).unwrap_or(0.0);
    assert!(rate > 0.0, "{hz}");
}

#[test]
fn topic_tools_read_a_running_graph_over_iceoryx2() {
    let _serial = serial();
    let s = Scratch::new("topics");
    // Paced by the wall clock (20x), so the graph is still running when the tools look.
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_tr5_\""),
            ("clock = \"lockstep\"", "clock = \"speed\"\nspeed = 20.0"),
        ],
    );
    let mut run = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", s.0.join("r").to_str().unwrap()]));
    run.wait_for_line("graph ready", Duration::from_secs(60));
    check_tools(g.to_str().unwrap(), "local");
    signal(run.id(), libc::SIGINT);
    let out = run.finish(Duration::from_secs(60), "launcher after SIGINT");
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    assert!(shm_files("lcsbot_tr5_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_tr5_"));
}

#[test]
fn topic_tools_read_a_running_graph_over_zenoh_from_the_other_machine() {
    let _serial = serial();
    let s = Scratch::new("topics-zenoh");
    let ep = free_endpoint();
    let g = graph_copy(
        "remote-learner.toml",
        &s.0,
        "remote.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_remote_\"", "iceoryx2_prefix = \"lcsbot_tr6_\""),
            ("clock = \"lockstep\"", "clock = \"speed\"\nspeed = 20.0"),
            ("listen = [\"tcp/127.0.0.1:7448\"]", &format!("listen = [\"{ep}\"]")),
            ("connect = [\"tcp/127.0.0.1:7448\"]", &format!("connect = [\"{ep}\"]")),
        ],
    );
    let gs = g.to_str().unwrap();
    let mut robot =
        Watched::new(spawn_lcsbot(&["run", gs, "--machine", "robot", "--out", s.0.join("robot").to_str().unwrap()]));
    let mut learner = Watched::new(spawn_lcsbot(&[
        "run",
        gs,
        "--machine",
        "learner-pc",
        "--out",
        s.0.join("learner").to_str().unwrap(),
    ]));
    robot.wait_for_line("graph ready", Duration::from_secs(60));
    // The learner's machine reads every topic over zenoh; the bridge forwards `sensors`.
    let list = topic(&["list", gs, "--machine", "learner-pc", "--wait", "1"]);
    assert!(list.lines().any(|l| l.starts_with("sensors ") && l.contains(" zenoh ")), "{list}");
    check_tools(gs, "learner-pc");
    // The recorder on the learner's machine records over zenoh too.
    let file = s.0.join("learner-pc.mcap");
    let rec = start_recorder(&g, &file, &["--machine", "learner-pc", "--topics", "sensors", "trial"]);
    let w = topic(&["echo", gs, "sensors", "--machine", "learner-pc", "--count", "20"]);
    assert_eq!(w.lines().count(), 20, "{w}");
    signal(rec.id(), libc::SIGINT);
    let out = rec.finish(Duration::from_secs(60), "recorder on learner-pc");
    assert!(out.status.success(), "{}", text(&out));
    let r = Recording::open(&file).expect("the zenoh recording opens");
    assert_eq!(r.metadata()["machine"], "learner-pc");
    // (Not necessarily all 20 the echo saw: zenoh declares a subscriber to its peers
    // asynchronously.)
    assert!(!r.messages::<msgs::SensorSample>("sensors").unwrap().is_empty(), "{}", text(&out));
    for w in [&mut learner, &mut robot] {
        signal(w.id(), libc::SIGINT);
    }
    for (w, what) in [(learner, "learner-pc launcher"), (robot, "robot launcher")] {
        let out = w.finish(Duration::from_secs(60), what);
        assert_eq!(out.status.code(), Some(130), "{what}\n{}", text(&out));
    }
    assert!(shm_files("lcsbot_tr6_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_tr6_"));
}
