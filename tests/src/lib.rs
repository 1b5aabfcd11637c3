//! Helpers for the whole-system tests in `tests/tests/`: find the built binaries, make a
//! private copy of a shipped graph (own iceoryx2 prefix, own zenoh ports, shorter run), run
//! the launcher with a watchdog, wait for what it prints, and clean up.
//!
//! Ports come from [`free_port`] (the OS's choice, never the same twice in one process), so
//! two test runs on one machine cannot collide; the bus crate's tests take theirs here too.
//! Shared memory the same way: every iceoryx2 prefix a test names (`lcsbot_t1_`) is made
//! this process's own by [`own_prefix`] (`lcsbot_t1_4242_`) wherever a graph copy is written
//! and wherever [`shm_files`] looks, so two suites at once (two checkouts, a helper's and a
//! lead's) never meet on a service name.
//!
//! A top-level tests crate cannot use `CARGO_BIN_EXE_*` of other packages: the binaries are
//! built first (`cargo build --release --workspace --bins`, the README's test command does)
//! and found beside this test executable's `deps/` folder.
#![deny(missing_docs)]

pub mod netns;
pub mod pen;
pub mod relay;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

/// A loopback TCP port that was free a moment ago: bound on `127.0.0.1:0`, read back and
/// released for the caller to listen on. One process never hands out the same port twice
/// (the OS could give a released port back to the next bind), so the tests of one binary
/// never collide; another process would have to take the port in the moment between release
/// and listen, which the OS's allocation (it cycles through its ephemeral range) makes rare.
pub fn free_port() -> u16 {
    static GIVEN: Mutex<BTreeSet<u16>> = Mutex::new(BTreeSet::new());
    for _ in 0..1000 {
        let l = std::net::TcpListener::bind(("127.0.0.1", 0)).expect("bind a loopback port");
        let port = l.local_addr().expect("the bound address").port();
        if GIVEN.lock().unwrap_or_else(|e| e.into_inner()).insert(port) {
            return port;
        }
    }
    panic!("the OS kept offering ports this process has already handed out");
}

/// A zenoh TCP endpoint on loopback at a [`free_port`], e.g. `tcp/127.0.0.1:40123`.
pub fn free_endpoint() -> String {
    format!("tcp/127.0.0.1:{}", free_port())
}

/// The folder holding the workspace's binaries (the test executable's grandparent).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>/deps/..").to_path_buf();
    for b in
        ["lcsbot", "lcsbot-arena", "lcsbot-learner", "lcsbot-sensors", "lcsbot-tile-monitor", "lcsbot-motor-driver"]
    {
        assert!(
            dir.join(b).is_file(),
            "{} not built in {}: run `cargo build --release --workspace --bins` first",
            b,
            dir.display()
        );
    }
    dir
}

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// A fresh scratch folder for one test (removed by [`Scratch`]'s drop).
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A new empty folder named after the test.
    pub fn new(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("lcsbot-systest-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch dir");
        Scratch(d)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// The iceoryx2 prefix a test names, made this process's own: `lcsbot_t1_` becomes
/// `lcsbot_t1_<pid>_`. The tests keep short fixed names; the process id keeps two test
/// processes on one machine apart (a fixed prefix shared by two suites made one suite's
/// learner see the other's services and restart in a storm).
pub fn own_prefix(prefix: &str) -> String {
    format!("{prefix}{}_", std::process::id())
}

/// Every `iceoryx2_prefix = "..."` line of a graph's text with its value made
/// [`own_prefix`].
pub fn own_prefixes(text: &str) -> String {
    const KEY: &str = "iceoryx2_prefix = \"";
    let mut out = String::with_capacity(text.len() + 16);
    for line in text.split_inclusive('\n') {
        match line.strip_prefix(KEY).and_then(|rest| rest.split_once('"')) {
            Some((value, tail)) => out.push_str(&format!("{KEY}{}\"{tail}", own_prefix(value))),
            None => out.push_str(line),
        }
    }
    out
}

/// Copies a shipped graph, replacing text (prefixes, ports, run length) as given; the
/// iceoryx2 prefix is then made this process's own ([`own_prefixes`]).
pub fn graph_copy(shipped: &str, dir: &Path, file: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("launch/graphs").join(shipped)).expect("shipped graph");
    for (a, b) in edits {
        assert!(text.contains(a), "graph {shipped} has no {a:?}");
        text = text.replacen(a, b, 1);
    }
    let p = dir.join(file);
    std::fs::write(&p, own_prefixes(&text)).expect("write graph copy");
    // The files it names by a relative path (credentials) are read beside it.
    for line in text.lines() {
        let named = line.trim().strip_prefix("dictionary_file").and_then(|r| r.trim_start().strip_prefix('='));
        if let Some(name) = named.map(|v| v.trim().trim_matches('"')).filter(|n| Path::new(n).is_relative()) {
            std::fs::copy(root().join("launch/graphs").join(name), dir.join(name))
                .expect("copy a file the graph names");
        }
    }
    p
}

/// The shipped `sim.toml` as `<dir>/<prefix>sim.toml`, on its own iceoryx2 prefix, with `run`
/// (e.g. `trials = 4`) added to its `[run]` section after the experiment.
pub fn sim_graph(dir: &Path, prefix: &str, run: &str) -> PathBuf {
    graph_copy(
        "sim.toml",
        dir,
        &format!("{prefix}sim.toml"),
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", &format!("iceoryx2_prefix = \"{prefix}\"")),
            ("experiment = \"xtcs-two\"", &format!("experiment = \"xtcs-two\"\n{run}")),
        ],
    )
}

/// `lockstep_skips` of a run folder's summary (how many lockstep rounds waited out their
/// timeout); `None` when the summary or the key is missing.
pub fn lockstep_skips(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["lockstep_skips"].as_u64()
}

/// Starts `lcsbot` with arguments, output captured.
pub fn spawn_lcsbot(args: &[&str]) -> Child {
    piped(&mut Command::new(bin_dir().join("lcsbot"))).args(args).spawn().expect("start lcsbot")
}

/// Sets a command up as the tests run `lcsbot`: from the workspace root, no input, both
/// output streams piped (read them with [`Watched`]).
pub fn piped(cmd: &mut Command) -> &mut Command {
    cmd.current_dir(root()).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped())
}

/// A running child whose output is read line by line as it comes (a child blocked on a full
/// pipe would never exit), so a test can wait for what it prints — an observable state of
/// the graph — instead of sleeping.
pub struct Watched {
    child: Child,
    lines: mpsc::Receiver<(bool, String)>,
    stdout: Vec<u8>,
    stderr: Vec<u8>,
}

impl Watched {
    /// Starts reading the child's piped stdout and stderr.
    pub fn new(mut child: Child) -> Watched {
        let (tx, rx) = mpsc::channel();
        for (stream, is_err) in [
            (child.stdout.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>), false),
            (child.stderr.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>), true),
        ] {
            let Some(s) = stream else { continue };
            let tx = tx.clone();
            std::thread::spawn(move || {
                use std::io::BufRead;
                for line in std::io::BufReader::new(s).lines().map_while(Result::ok) {
                    if tx.send((is_err, line)).is_err() {
                        break;
                    }
                }
            });
        }
        Watched { child, lines: rx, stdout: Vec::new(), stderr: Vec::new() }
    }

    /// The child's pid.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    fn keep(&mut self, (is_err, line): (bool, String)) -> String {
        let buf = if is_err { &mut self.stderr } else { &mut self.stdout };
        buf.extend_from_slice(line.as_bytes());
        buf.push(b'\n');
        line
    }

    /// What the child has printed so far (the lines read by now).
    pub fn text_so_far(&mut self) -> String {
        while let Ok(l) = self.lines.try_recv() {
            self.keep(l);
        }
        format!(
            "--- stdout\n{}\n--- stderr\n{}",
            String::from_utf8_lossy(&self.stdout),
            String::from_utf8_lossy(&self.stderr)
        )
    }

    /// The next line the child prints (either stream), if one comes within `timeout`.
    pub fn next_line(&mut self, timeout: Duration) -> Option<String> {
        let l = self.lines.recv_timeout(timeout).ok()?;
        Some(self.keep(l))
    }

    /// Waits for a line (either stream) containing `pat` and returns it; fails, after killing
    /// the child and its children, when `limit` passes or the child's output ends first.
    pub fn wait_for_line(&mut self, pat: &str, limit: Duration) -> String {
        let deadline = Instant::now() + limit;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    let line = self.keep(l);
                    if line.contains(pat) {
                        return line;
                    }
                }
                Err(e) => {
                    self.kill_all();
                    let why = if e == mpsc::RecvTimeoutError::Timeout {
                        format!("within {limit:?}")
                    } else {
                        "before its output ended".into()
                    };
                    panic!("no line with {pat:?} {why}\n{}", self.text_so_far());
                }
            }
        }
    }

    /// SIGKILL to the child's children (the launcher's run in their own process groups) and
    /// to the child.
    fn kill_all(&mut self) {
        for k in children_of(self.child.id()) {
            signal(k, libc::SIGKILL);
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits for the child to exit; kills it (and fails) past `limit`.
    pub fn finish(mut self, limit: Duration, what: &str) -> Output {
        let t0 = Instant::now();
        let status = loop {
            match self.child.try_wait().expect("wait") {
                Some(st) => break st,
                None if t0.elapsed() > limit => {
                    self.kill_all();
                    panic!("{what} did not finish within {limit:?}\n{}", self.text_so_far());
                }
                None => {
                    if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(50)) {
                        self.keep(l);
                    }
                }
            }
        };
        // The rest of the output: the readers end at end of file.
        while let Ok(l) = self.lines.recv_timeout(Duration::from_secs(10)) {
            self.keep(l);
        }
        Output { status, stdout: std::mem::take(&mut self.stdout), stderr: std::mem::take(&mut self.stderr) }
    }
}

/// A test that fails (or forgets [`Watched::finish`]) leaves no launcher and no graph behind:
/// a graph left running keeps its iceoryx2 services, and the next run of the same prefix
/// would wait on them.
impl Drop for Watched {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            self.kill_all();
        }
    }
}

/// Waits for a child with a watchdog; kills it (and fails) past `limit`.
pub fn wait_with_watchdog(child: Child, limit: Duration, what: &str) -> Output {
    Watched::new(child).finish(limit, what)
}

/// Runs `lcsbot` to completion under a watchdog.
pub fn run_lcsbot(args: &[&str], limit: Duration) -> Output {
    wait_with_watchdog(spawn_lcsbot(args), limit, &format!("lcsbot {}", args.join(" ")))
}

/// Text of an output's two streams, for messages.
pub fn text(o: &Output) -> String {
    format!("--- stdout\n{}\n--- stderr\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The pids of live processes whose parent is `parent`.
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir("/proc") else { return out };
    for e in rd.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else { continue };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else { continue };
        // Fields after the parenthesised command name: state ppid ...
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { continue };
        let mut f = rest.split_whitespace();
        let state = f.next().unwrap_or("");
        let ppid: u32 = f.next().and_then(|s| s.parse().ok()).unwrap_or(0);
        if ppid == parent && state != "Z" {
            out.push(pid);
        }
    }
    out
}

/// The command name of a pid.
pub fn comm(pid: u32) -> String {
    std::fs::read_to_string(format!("/proc/{pid}/comm")).map(|s| s.trim().to_string()).unwrap_or_default()
}

/// The first child of `parent` whose command name starts with `name` (e.g. `lcsbot-learner`).
pub fn child_named(parent: u32, name: &str) -> Option<u32> {
    children_of(parent).into_iter().find(|&k| comm(k).starts_with(name))
}

/// Files in /dev/shm (and iceoryx2's temp folder) whose name contains `prefix` made this
/// process's own ([`own_prefix`]): what a graph copy of this process left behind.
pub fn shm_files(prefix: &str) -> Vec<PathBuf> {
    let prefix = own_prefix(prefix);
    let mut out = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        walk(Path::new(dir), &prefix, &mut out);
    }
    out
}

fn walk(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.contains(prefix)) {
            out.push(p.clone());
        }
        if p.is_dir() {
            walk(&p, prefix, out);
        }
    }
}

/// Sends a signal to a pid.
pub fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on a pid this test started; no memory is involved.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// Reads a CSV file into rows of cells (no quoting is needed for the numeric files compared).
pub fn csv_rows(p: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()));
    t.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_iceoryx2_prefix_line_is_made_this_process_own_and_nothing_else_moves() {
        let text = "[graph]\niceoryx2_prefix = \"lcsbot_t1_\"\nseed = 0\n[machine.b]\niceoryx2_prefix = \"x_\" # b\nname = \"iceoryx2_prefix = \\\"y_\\\"\"\n";
        let pid = std::process::id();
        let want = format!(
            "[graph]\niceoryx2_prefix = \"lcsbot_t1_{pid}_\"\nseed = 0\n[machine.b]\niceoryx2_prefix = \"x_{pid}_\" # b\nname = \"iceoryx2_prefix = \\\"y_\\\"\"\n"
        );
        assert_eq!(own_prefixes(text), want);
        assert_eq!(own_prefixes("no prefix\n"), "no prefix\n");
    }
}
