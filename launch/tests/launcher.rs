//! The launcher's supervision (`lcsbot run`), with small shell scripts standing in for the
//! services: each graph names `bin = "stand-in"` and the launcher finds it through
//! `--bin-dir`. The stand-in records its name, pid and whether it was started with
//! `--resume` in `<run>/started`, then does what its `args` say. Every test checks, by pid,
//! that no child is left. No test waits on the wall clock: they wait for a recorded start
//! or a printed line, each with a deadline.
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use systest::{signal, text, Scratch, Watched};

const LIMIT: Duration = Duration::from_secs(60);

/// The stand-in service. It records its start (`up`: a line in `<run>/started` and a file
/// `<run>/NAME.up`) once it is ready for what its mode expects, then, by its `args`: `run`
/// sleeps until SIGTERM; `exit N` exits N; `deaf` ignores SIGTERM and sleeps; `after N
/// FILE...` exits N once every `<run>/FILE` exists; `on-term FILE` sleeps and on SIGTERM
/// creates `<run>/FILE` and exits 0. Every start prints a line to stdout and one to stderr.
const STAND_IN: &str = r#"#!/bin/sh
resume=fresh
while [ $# -gt 0 ]; do
  case "$1" in
    --graph) shift 2 ;;
    --name) name="$2"; shift 2 ;;
    --run-dir) dir="$2"; shift 2 ;;
    --resume) resume=resume; shift ;;
    *) break ;;
  esac
done
echo "out of $name"
echo "err of $name" >&2
up() { echo "$name $$ $resume" >> "$dir/started"; : > "$dir/$name.up"; }
case "$1" in
  run) up; exec sleep 600 ;;
  exit) up; exit "$2" ;;
  deaf) trap '' TERM; up; exec sleep 600 ;;
  after)
    code="$2"; shift 2; up; n=0
    for f in "$@"; do
      while [ ! -e "$dir/$f" ] && [ $n -lt 600 ]; do sleep 0.1; n=$((n + 1)); done
    done
    exit "$code" ;;
  on-term)
    trap 'kill $pid 2>/dev/null; : > "$dir/$2"; exit 0' TERM
    up; sleep 600 & pid=$!
    wait $pid ;;
esac
exit 99
"#;

/// A scratch folder with the stand-in binary in `bin/` and a graph of `processes` (TOML
/// `[[process]]` bodies, given `bin = "stand-in"` unless they name a `bin`).
struct Rig {
    scratch: Scratch,
}

impl Rig {
    fn new(test: &str, processes: &[&str]) -> Rig {
        use std::os::unix::fs::PermissionsExt;
        let scratch = Scratch::new(&format!("launcher-{test}"));
        let bin = scratch.0.join("bin");
        std::fs::create_dir_all(&bin).expect("bin dir");
        let exe = bin.join("stand-in");
        std::fs::write(&exe, STAND_IN).expect("write the stand-in");
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).expect("chmod the stand-in");
        let mut g = String::from("[graph]\nname = \"stand-ins\"\nmachines = [\"local\"]\n");
        for p in processes {
            let bin = if p.contains("bin = ") { "" } else { "bin = \"stand-in\"\n" };
            g.push_str(&format!("\n[[process]]\n{bin}{p}\n"));
        }
        std::fs::write(scratch.0.join("graph.toml"), g).expect("write the graph");
        Rig { scratch }
    }

    fn run_dir(&self) -> PathBuf {
        self.scratch.0.join("run")
    }

    /// `lcsbot run` on this rig's graph, with `extra` arguments.
    fn spawn(&self, extra: &[&str]) -> Watched {
        let graph = self.scratch.0.join("graph.toml");
        let child = Command::new(env!("CARGO_BIN_EXE_lcsbot"))
            .arg("run")
            .arg(&graph)
            .arg("--bin-dir")
            .arg(self.scratch.0.join("bin"))
            .arg("--out")
            .arg(self.run_dir())
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start lcsbot");
        Watched::new(child)
    }

    fn run(&self, extra: &[&str]) -> Output {
        self.spawn(extra).finish(LIMIT, "lcsbot run")
    }

    /// Every start so far: (name, pid, "fresh" or "resume").
    fn started(&self) -> Vec<(String, u32, String)> {
        let Ok(t) = std::fs::read_to_string(self.run_dir().join("started")) else { return Vec::new() };
        t.lines()
            .map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                assert_eq!(f.len(), 3, "bad start record {l:?}");
                (f[0].to_string(), f[1].parse().expect("pid"), f[2].to_string())
            })
            .collect()
    }

    /// Waits until `n` starts are recorded.
    fn wait_started(&self, n: usize, w: &mut Watched) -> Vec<(String, u32, String)> {
        let deadline = Instant::now() + LIMIT;
        loop {
            let s = self.started();
            if s.len() >= n {
                return s;
            }
            assert!(Instant::now() < deadline, "only {} of {n} starts recorded\n{}", s.len(), w.text_so_far());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Starts of the process `name`, in order.
    fn starts_of(&self, name: &str) -> Vec<String> {
        self.started().into_iter().filter(|(n, _, _)| n == name).map(|(_, _, r)| r).collect()
    }

    /// Fails unless every process ever started is gone (the launcher has exited, so an
    /// orphan would be re-parented and reaped at once: the wait is for that, not for time).
    fn assert_no_child_left(&self) {
        let deadline = Instant::now() + Duration::from_secs(10);
        for (name, pid, _) in self.started() {
            while alive(pid) {
                assert!(Instant::now() < deadline, "{name} (pid {pid}) is still running");
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

/// Whether `pid` is a live (not zombie) process.
fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat.rsplit_once(')').and_then(|(_, r)| r.split_whitespace().next()) != Some("Z"),
        Err(_) => false,
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_finished_run_exits_0_with_every_line_prefixed_by_its_process() {
    let rig = Rig::new(
        "ok",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"learner\"\nkind = \"learner\"\nargs = [\"after\", \"0\", \"arena.up\"]",
        ],
    );
    let out = rig.run(&[]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let (o, e) = (String::from_utf8_lossy(&out.stdout), stderr(&out));
    // Right-aligned to 12 columns, stdout to stdout and stderr to stderr, the last lines of
    // a child that exits at once included.
    for name in ["arena", "learner"] {
        assert!(o.lines().any(|l| l == format!("{name:>12} | out of {name}")), "stdout of {name}\n{}", text(&out));
        assert!(e.lines().any(|l| l == format!("{name:>12} | err of {name}")), "stderr of {name}\n{}", text(&out));
        assert!(!o.contains(&format!("err of {name}")) && !e.contains(&format!("out of {name}")), "{}", text(&out));
    }
    assert!(e.contains("lcsbot: learner finished"), "{e}");
    // The arena, still running when the learner finished, was stopped.
    assert_eq!(rig.starts_of("arena"), ["fresh"]);
    rig.assert_no_child_left();
}

#[test]
fn restarts_exhausted_stop_everything_and_exit_1() {
    let rig = Rig::new(
        "restarts",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"learner\"\nkind = \"learner\"\nrestart = \"on-failure\"\nmax_restarts = 2\nargs = [\"after\", \"3\", \"arena.up\"]",
        ],
    );
    let out = rig.run(&[]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(e.contains("learner failed (exit code 3); restart 1 of 2"), "{e}");
    assert!(e.contains("learner failed (exit code 3); restart 2 of 2"), "{e}");
    assert!(e.contains("learner failed (exit code 3) beyond its restart policy; stopping the graph"), "{e}");
    assert!(!e.contains("restart 3 of"), "{e}");
    // Started once, then twice more with --resume; the arena once, then stopped with it.
    assert_eq!(rig.starts_of("learner"), ["fresh", "resume", "resume"]);
    assert_eq!(rig.starts_of("arena"), ["fresh"]);
    rig.assert_no_child_left();
}

#[test]
fn restart_never_stops_everything_at_the_first_failure() {
    let rig = Rig::new(
        "never",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"tiles\"\nkind = \"tile-monitor\"\nrestart = \"never\"\nargs = [\"after\", \"4\", \"arena.up\", \"learner.up\"]",
            "name = \"learner\"\nkind = \"learner\"\nargs = [\"run\"]",
        ],
    );
    let out = rig.run(&[]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(e.contains("tiles failed (exit code 4) beyond its restart policy"), "{e}");
    assert!(!e.contains("restart 1 of"), "{e}");
    assert_eq!(rig.starts_of("tiles"), ["fresh"]);
    assert_eq!((rig.starts_of("arena").len(), rig.starts_of("learner").len()), (1, 1));
    rig.assert_no_child_left();
}

#[test]
fn a_failure_after_the_arena_has_finished_is_not_restarted() {
    // The arena finishes once the others are up; the launcher then stops the sensors (they
    // follow its clock), which mark that; only then does the learner fail, so the launcher
    // has seen the arena finish before it sees the failure.
    let rig = Rig::new(
        "after-arena",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"after\", \"0\", \"sensors.up\", \"learner.up\"]",
            "name = \"sensors\"\nkind = \"sensors\"\nargs = [\"on-term\", \"sensors-stopped\"]",
            "name = \"learner\"\nkind = \"learner\"\nrestart = \"on-failure\"\nargs = [\"after\", \"5\", \"sensors-stopped\"]",
        ],
    );
    let out = rig.run(&[]);
    let e = stderr(&out);
    assert!(e.contains("lcsbot: sensors stopped (the arena has finished)"), "{e}");
    assert!(e.contains("learner failed (exit code 5) after the arena finished; not restarted"), "{e}");
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert_eq!(rig.starts_of("learner"), ["fresh"]);
    rig.assert_no_child_left();
}

#[test]
fn sigterm_to_the_launcher_stops_every_child_and_exits_130() {
    let rig = Rig::new(
        "sigterm",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"motor\"\nkind = \"motor-driver\"\nargs = [\"run\"]",
            "name = \"learner\"\nkind = \"learner\"\nargs = [\"run\"]",
        ],
    );
    let mut w = rig.spawn(&[]);
    rig.wait_started(3, &mut w);
    signal(w.id(), libc::SIGTERM);
    let out = w.finish(LIMIT, "launcher after SIGTERM");
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    assert!(e.contains("stop requested; stopping every process"), "{e}");
    // They obeyed SIGTERM: nobody needed killing.
    assert!(!e.contains("killing it"), "{e}");
    rig.assert_no_child_left();
}

#[test]
fn a_child_that_ignores_sigterm_is_killed_after_the_grace_period() {
    let rig = Rig::new(
        "deaf",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"learner\"\nkind = \"learner\"\nargs = [\"deaf\"]",
        ],
    );
    let mut w = rig.spawn(&["--grace-s", "0.5"]);
    rig.wait_started(2, &mut w);
    let t0 = Instant::now();
    signal(w.id(), libc::SIGTERM);
    let out = w.finish(LIMIT, "launcher after SIGTERM");
    let waited = t0.elapsed();
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    assert!(e.contains("lcsbot: learner did not stop within 500ms; killing it"), "{e}");
    assert!(!e.contains("arena did not stop"), "the arena obeyed SIGTERM\n{e}");
    // SIGKILL comes no sooner than the grace period (a lower bound only).
    assert!(waited >= Duration::from_millis(500), "stopped after {waited:?}");
    rig.assert_no_child_left();
}

#[test]
fn a_missing_binary_is_a_clear_error_before_anything_starts() {
    let rig = Rig::new(
        "missing",
        &[
            "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
            "name = \"learner\"\nkind = \"learner\"\nbin = \"no-such-binary\"",
        ],
    );
    let g = rig.scratch.0.join("graph.toml");
    let text_g = std::fs::read_to_string(&g).unwrap();
    let line = text_g.lines().position(|l| l == "name = \"learner\"").unwrap() + 1;
    let out = rig.run(&[]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let bin = rig.scratch.0.join("bin");
    let want = format!(
        "{}:{line}: process 'learner'.bin: binary 'no-such-binary' not found in {}",
        g.display(),
        bin.display()
    );
    assert!(e.contains(&want), "want {want:?}\n{e}");
    assert!(rig.started().is_empty(), "something started: {:?}", rig.started());
    assert!(!rig.run_dir().exists(), "a run folder was made");
}

#[test]
fn an_unknown_machine_is_a_clear_error_before_anything_starts() {
    let rig = Rig::new("machine", &["name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]"]);
    let out = rig.run(&["--machine", "robot"]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(e.contains("machine 'robot' is not one of graph.machines (local)"), "{e}");
    assert!(rig.started().is_empty(), "something started: {:?}", rig.started());
    assert!(!rig.run_dir().exists(), "a run folder was made");
}

/// A bad `[run]` (an unknown key, an experiment or a `set` key the experiments do not know,
/// a bad value) or a back-end name no service has is refused by `lcsbot run` before any
/// process starts, naming the graph file and the line at fault, within a second.
#[test]
fn a_bad_run_section_or_backend_is_refused_at_its_line_before_anything_starts() {
    let procs = [
        "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
        "name = \"learner\"\nkind = \"learner\"\nargs = [\"run\"]",
    ];
    let cases: [(&str, &str, &str, &str); 7] = [
        ("run-key", "[run]\nexperiment = \"xtcs-two\"\ntrails = 20\n", "trails = 20", "unknown field `trails`"),
        (
            "run-experiment",
            "[run]\nexperiment = \"xtcs-three\"\n",
            "experiment = \"xtcs-three\"",
            "unknown arena experiment 'xtcs-three'",
        ),
        ("run-set-key", "[run]\nset = [\n  \"beta=0.2\",\n  \"betta=0.2\",\n]\n", "  \"betta=0.2\",", "betta"),
        ("run-set-value", "[run]\nset = [\"beta=fast\"]\n", "set = [\"beta=fast\"]", "fast"),
        ("backend", "", "backend = \"gpio\"", "unknown variant `gpio`"),
        ("bus-key", "[machine.local.bus.zenoh]\nlease_msec = 500\n", "lease_msec = 500", "unknown field `lease_msec`"),
        (
            "access-no-publisher",
            "[access.role.viewer]\nuser = \"viewer\"\nsubscribe = [\"sensors\"]\n",
            "subscribe = [\"sensors\"]",
            "\"sensors\": no role publishes it",
        ),
    ];
    for (name, run, at, says) in cases {
        let rig = Rig::new(name, &procs);
        let g = rig.scratch.0.join("graph.toml");
        let mut text_g = std::fs::read_to_string(&g).unwrap();
        if name == "backend" {
            text_g = text_g.replace("kind = \"learner\"", "kind = \"learner\"\nbackend = \"gpio\"");
        }
        text_g.push_str(&format!("\n{run}"));
        std::fs::write(&g, &text_g).unwrap();
        let line = text_g.lines().position(|l| l == at).unwrap_or_else(|| panic!("{name}: no line {at:?}")) + 1;
        let t = Instant::now();
        let out = rig.run(&[]);
        let took = t.elapsed();
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", text(&out));
        let place = format!("{}:{line}", g.display());
        assert!(e.contains(&place) && e.contains(says), "{name}: want {place:?} and {says:?}\n{e}");
        assert!(took < Duration::from_secs(1), "{name}: refused after {took:?}");
        assert!(rig.started().is_empty(), "{name}: something started: {:?}", rig.started());
        assert!(!rig.run_dir().exists(), "{name}: a run folder was made");
    }
}

/// `--resume` goes on only with an unfinished run of the same graph that has group
/// recovery: anything else is refused before a process starts, saying why, and the run
/// folder is left as it was.
#[test]
fn resume_is_refused_without_group_recovery_for_another_graph_or_a_finished_run() {
    let procs = [
        "name = \"arena\"\nkind = \"arena\"\nargs = [\"run\"]",
        "name = \"learner\"\nkind = \"learner\"\nargs = [\"run\"]",
    ];
    let group = "\n[run]\nexperiment = \"xtcs-two\"\ngroup_recovery = true\n";
    // (case, [run] added to the graph, what the run folder holds, what the refusal says)
    type Files<'a> = &'a [(&'a str, &'a str)];
    let cases: [(&str, &str, Files, &str); 4] = [
        ("no-group", "", &[], "--resume needs [run] group_recovery = true"),
        ("no-run-folder", group, &[], "is not a run folder"),
        ("other-graph", group, &[("graph.toml", "[graph]\nname = \"other\"\n")], "was started from another graph"),
        ("finished", group, &[("graph.toml", "SAME"), ("run.json", "{}")], "has finished"),
    ];
    for (name, run, files, says) in cases {
        let rig = Rig::new(&format!("resume-{name}"), &procs);
        let g = rig.scratch.0.join("graph.toml");
        let mut text_g = std::fs::read_to_string(&g).unwrap();
        text_g.push_str(run);
        std::fs::write(&g, &text_g).unwrap();
        if !files.is_empty() {
            std::fs::create_dir_all(rig.run_dir()).unwrap();
        }
        for (file, body) in files {
            std::fs::write(rig.run_dir().join(file), if *body == "SAME" { text_g.as_str() } else { body }).unwrap();
        }
        let out = rig.run(&["--resume"]);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", text(&out));
        assert!(e.contains(says), "{name}: want {says:?}\n{e}");
        assert!(rig.started().is_empty(), "{name}: something started: {:?}", rig.started());
        let held = std::fs::read_dir(rig.run_dir()).map(|d| d.flatten().count()).unwrap_or(0);
        assert_eq!(held, files.len(), "{name}: the run folder changed");
    }
}
