//! `lcsbot run GRAPH.toml`: start this machine's processes of a graph, watch them, restart
//! by policy, stop them cleanly.
//!
//! Each child runs in its own process group (so a terminal's Ctrl-C reaches the launcher only,
//! and the launcher decides the order of the stop), gets `--graph <run>/graph.toml --name
//! <process> --run-dir <run>` (and `--resume` when restarted) plus its `args`, and has its
//! output lines prefixed with its name, right-aligned to 12 columns: `     learner | ...`
//! (stdout to stdout, stderr to stderr; every line a child wrote is printed before the
//! launcher exits).
//! The run ends when the learner exits successfully (it has finished its trials) or when
//! every process of this machine but its bridges has exited successfully (the bridges are
//! then stopped); a failure beyond the restart
//! policy stops everything and makes the launcher exit non-zero.
//!
//! With `[run] group_recovery` (a lockstep graph) a failed participant of the lockstep
//! group (arena, sensors, tile monitor, learner, motor driver; within its own restart
//! policy) is not restarted alone: every participant is stopped, the newest complete group
//! checkpoint is chosen (`service::checkpoint::prepare_restore`), and all of them start
//! again from it with `--resume` (afresh when none is complete). Each recovery is listed in
//! the run folder's `recovery.json` (the checkpoint restored, the finished trials run again,
//! the parts checked, the time it took) and counted in its `summary.json`. `--resume` (with
//! `--out`) goes on with a run of such a graph that stopped before its end, as a recovery
//! from the newest complete checkpoint there (`check_resumable` says when it may).
//!
//! Which binary: a process's `bin` (default `lcsbot-<kind>`), looked up in `--bin-dir`
//! (default: the launcher's own folder). Every binary of this machine must exist before
//! anything starts. Any executable that takes the arguments above can stand in for a
//! service (the launcher's tests run graphs of small shell scripts this way).
//!
//! Exit codes: 0 when the run finished, 1 when a process failed beyond its restart policy
//! (or after the arena had finished), 130 on SIGINT/SIGTERM (each child gets SIGTERM, last
//! started first, and SIGKILL after `--grace-s`), 2 for an error before anything started
//! (bad graph, unknown `--machine`, missing binary).

use anyhow::{bail, Context, Result};
use graph::{Graph, ProcessKind, ProcessSpec, RestartPolicy};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How to launch.
pub struct LaunchOptions {
    /// The graph file.
    pub graph: PathBuf,
    /// Which machine of the graph this is (default: the first).
    pub machine: Option<String>,
    /// Run folder (default: `runs/<graph>-<unix time>`).
    pub out: Option<PathBuf>,
    /// Where the service binaries are (default: beside this executable).
    pub bin_dir: Option<PathBuf>,
    /// Extra arguments handed to every process (e.g. `--trials 20`).
    pub pass: Vec<String>,
    /// Grace period between SIGTERM and SIGKILL when stopping.
    pub grace: Duration,
    /// Go on with the unfinished run in `out` from its newest complete group checkpoint
    /// (see [`check_resumable`]).
    pub resume: bool,
}

struct Proc<'g> {
    spec: &'g ProcessSpec,
    path: PathBuf,
    child: Option<Child>,
    restarts: u32,
    done: bool,
    /// The threads copying each start's output, prefixed (they end at the child's exit).
    output: Vec<std::thread::JoinHandle<()>>,
}

fn describe(st: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (st.code(), st.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("signal {s}"),
        _ => "unknown status".into(),
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) with a pid we spawned and still own (not yet reaped); no memory involved.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

/// Runs the graph; returns the process exit code for the launcher.
pub fn run(opts: LaunchOptions) -> Result<i32> {
    let g = Graph::load(&opts.graph)?;
    let machine = opts.machine.clone().unwrap_or_else(|| g.graph.machines[0].clone());
    // Everything a process would read of the graph is checked before any starts: `[run]`
    // against the experiments (each error at its line) and every process's bus settings.
    service::lockstep::RunSpec::from_graph(&g)?;
    for p in g.processes_on(&machine) {
        service::bus_config(&g, p)
            .with_context(|| format!("{}: [bus] of process '{}'", opts.graph.display(), p.name.get_ref()))?;
    }
    let mut procs = processes(&opts, &g, &machine)?;
    let mut group = Group::of(&opts, &g, &machine)?;
    if opts.resume {
        check_resumable(&opts, group.as_mut())?;
    }
    let (run_dir, graph_copy, finished) = prepare_run_dir(&opts, &g, &machine)?;
    if group.is_some() && !opts.resume {
        // Never a previous run's checkpoints: this run starts afresh.
        let old = run_dir.join(service::checkpoint::DIR);
        if old.is_dir() {
            std::fs::remove_dir_all(&old).with_context(|| format!("removing {}", old.display()))?;
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).context("installing the Ctrl-C handler")?;
    }
    eprintln!("lcsbot: graph '{}' on machine '{machine}', run folder {}", g.graph.name, run_dir.display());
    for p in procs.iter_mut().filter(|p| !(opts.resume && service::checkpoint::is_participant(p.spec.kind))) {
        spawn(p, &graph_copy, &run_dir, &opts.pass, false)?;
    }
    if let (true, Some(gr)) = (opts.resume, group.as_mut()) {
        // As a recovery whose failure was the previous launcher's end: every participant
        // from the newest complete checkpoint (afresh when there is none).
        gr.recover(&mut procs, &opts, (&graph_copy, &run_dir), RESUMED.to_string())?;
    }

    let code = supervise(&mut procs, &mut group, &opts, (&graph_copy, &run_dir), &stop)?;
    // The children's last lines (every child has exited; a pipe still open after 2 s belongs
    // to a process of theirs, whose output is then left behind).
    let deadline = Instant::now() + Duration::from_secs(2);
    for h in procs.iter_mut().flat_map(|p| p.output.drain(..)) {
        while !h.is_finished() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if h.is_finished() {
            let _ = h.join();
        }
    }
    if g.graph.iceoryx2_prefix.is_some() {
        // Each machine of a multi-machine graph has its own prefix: clean only this machine's.
        let prefix = g.iceoryx2_prefix_on(&machine, "");
        let n = remove_shared_memory(&prefix);
        if n > 0 {
            eprintln!("lcsbot: removed {n} shared-memory file(s) of prefix {prefix}");
        }
    }
    // The learner (which does not depend on the lab) leaves its finished run; the run folder
    // with its plots and summary is written here.
    if let Some(group) = &group {
        // On a full disk this fails too: said, and the run's own exit code kept.
        let listed = match group.write_report(&run_dir) {
            Ok(path) => path.display().to_string(),
            Err(e) => format!("not listed: {e:#}"),
        };
        let t = group.totals();
        eprintln!(
            "lcsbot: {} group recoveries, {} finished trials run again ({listed})",
            t.recoveries, t.trials_replayed
        );
    }
    if code == 0 && finished.is_file() {
        lab::arena_exp::write_finished_run(&run_dir, group.as_ref().map(Group::totals))
            .with_context(|| format!("writing the run folder {}", run_dir.display()))?;
    }
    let summary = run_dir.join("summary.md");
    if code == 0 {
        if let Ok(s) = std::fs::read_to_string(&summary) {
            println!("{s}");
        }
    }
    eprintln!("lcsbot: run folder {}", run_dir.display());
    Ok(code)
}

/// What `recovery.json` names as the failure of a recovery that `lcsbot run --resume` made.
const RESUMED: &str = "the run's previous launcher (lcsbot run --resume)";

/// `--resume` goes on only with a run of the same graph, with group recovery, not finished;
/// the recoveries of its earlier launchers are read into `group` (so `recovery.json` and
/// `summary.json` count every one).
fn check_resumable(opts: &LaunchOptions, group: Option<&mut Group>) -> Result<()> {
    let out = opts.out.as_ref().context("--resume needs --out: the run folder to go on with")?;
    let Some(group) = group else {
        bail!(
            "{}: --resume needs [run] group_recovery = true (a run goes on from its group checkpoints)",
            opts.graph.display()
        );
    };
    let copy = out.join("graph.toml");
    let was = std::fs::read_to_string(&copy)
        .with_context(|| format!("--resume: {} is not a run folder (reading {})", out.display(), copy.display()))?;
    let now = std::fs::read_to_string(&opts.graph).with_context(|| format!("reading {}", opts.graph.display()))?;
    if was != now {
        bail!(
            "--resume: the run in {} was started from another graph than {} (its copy {} differs)",
            out.display(),
            opts.graph.display(),
            copy.display()
        );
    }
    let finished = out.join(lab::arena_exp::FinishedRun::FILE);
    if finished.is_file() {
        bail!(
            "--resume: the run in {} has finished (its {} is there): nothing to go on with",
            out.display(),
            finished.display()
        );
    }
    group.read_report(out)
}

/// The processes of `machine`, each with its binary (which must exist).
fn processes<'g>(opts: &LaunchOptions, g: &'g Graph, machine: &'g str) -> Result<Vec<Proc<'g>>> {
    if !g.graph.machines.iter().any(|m| m == machine) {
        bail!(
            "{}: machine '{machine}' is not one of graph.machines ({})",
            opts.graph.display(),
            g.graph.machines.join(", ")
        );
    }
    let bin_dir = match &opts.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .context("locating the launcher executable")?
            .parent()
            .map(Path::to_path_buf)
            .context("launcher executable has no folder")?,
    };
    let text = std::fs::read_to_string(&opts.graph).with_context(|| format!("reading {}", opts.graph.display()))?;
    let mut procs = Vec::new();
    for spec in g.processes_on(machine) {
        let path = bin_dir.join(spec.bin_name());
        if !path.is_file() {
            let line = text[..spec.name.span().start].bytes().filter(|&b| b == b'\n').count() + 1;
            bail!(
                "{}:{line}: process '{}'.bin: binary '{}' not found in {} (build it: cargo build --release --workspace --bins)",
                opts.graph.display(),
                spec.name.get_ref(),
                spec.bin_name(),
                bin_dir.display()
            );
        }
        procs.push(Proc { spec, path, child: None, restarts: 0, done: false, output: Vec::new() });
    }
    if procs.is_empty() {
        bail!("{}: no process belongs to machine '{machine}'", opts.graph.display());
    }
    Ok(procs)
}

/// Creates the run folder with the graph's copy (and its calibration) in it, and clears a
/// previous run's `run.json` there; returns the folder, the copy and where `run.json` goes.
fn prepare_run_dir(opts: &LaunchOptions, g: &Graph, machine: &str) -> Result<(PathBuf, PathBuf, PathBuf)> {
    let text = std::fs::read_to_string(&opts.graph).with_context(|| format!("reading {}", opts.graph.display()))?;
    let run_dir = opts.out.clone().unwrap_or_else(|| {
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
        PathBuf::from("runs").join(format!("{}-{machine}-{secs}", g.graph.name))
    });
    std::fs::create_dir_all(&run_dir).with_context(|| format!("creating run folder {}", run_dir.display()))?;
    // The learner's finished run, from which the run folder is written at the end: never a
    // previous run's.
    let finished = run_dir.join(lab::arena_exp::FinishedRun::FILE);
    if finished.is_file() {
        std::fs::remove_file(&finished).with_context(|| format!("removing {}", finished.display()))?;
    }
    let graph_copy = run_dir.join("graph.toml");
    std::fs::write(&graph_copy, &text).with_context(|| format!("writing {}", graph_copy.display()))?;
    // Credentials and certificates named by a relative path are read from beside the graph:
    // they go with the copy the processes read.
    let from = opts.graph.parent().unwrap_or(Path::new("."));
    for f in g.relative_files() {
        if f.components().any(|c| c == std::path::Component::ParentDir) {
            bail!(
                "{}: names {} by a path with '..': name it absolutely, or beside or below the graph",
                opts.graph.display(),
                f.display()
            );
        }
        let to = run_dir.join(&f);
        if let Some(dir) = to.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::copy(from.join(&f), &to)
            .with_context(|| format!("copying {} (named by the graph) to {}", from.join(&f).display(), to.display()))?;
    }
    // The tile monitor's calibration lives beside its graph: it goes with the copy (and so
    // the run folder records the calibration the run used).
    let calibration = graph::SerialSettings::calibration_path(&opts.graph);
    if calibration.is_file() {
        let to = graph::SerialSettings::calibration_path(&graph_copy);
        std::fs::copy(&calibration, &to)
            .with_context(|| format!("copying {} to {}", calibration.display(), to.display()))?;
    }
    Ok((run_dir, graph_copy, finished))
}

/// Supervises the started processes until the learner finishes, a process fails beyond its
/// restart policy, everything of this machine is done, or a stop; returns the exit code.
/// With group recovery, a participant's failure restarts the whole group ([`Group`]).
fn supervise(
    procs: &mut [Proc<'_>],
    group: &mut Option<Group>,
    opts: &LaunchOptions,
    (graph_copy, run_dir): (&Path, &Path),
    stop: &AtomicBool,
) -> Result<i32> {
    let code = loop {
        if let Some(gr) = group.as_mut() {
            gr.prune(run_dir);
        }
        let mut group_failure = None;
        if stop.load(Ordering::SeqCst) {
            eprintln!("lcsbot: stop requested; stopping every process");
            stop_all(procs, opts.grace);
            break 130;
        }
        let mut outcome: Option<i32> = None;
        let arena_done = procs.iter().any(|p| p.spec.kind == ProcessKind::Arena && p.done);
        for p in procs.iter_mut() {
            let Some(child) = p.child.as_mut() else { continue };
            let Some(st) = child.try_wait().context("waiting for a child")? else { continue };
            p.child = None;
            let name = p.spec.name.get_ref().clone();
            if st.success() {
                eprintln!("lcsbot: {name} finished");
                p.done = true;
                if p.spec.kind == ProcessKind::Learner {
                    outcome = Some(0);
                    break;
                }
                continue;
            }
            // The arena owns simulated time: once it has finished, a restarted process would
            // wait for a clock that never ticks again.
            if arena_done {
                eprintln!("lcsbot: {name} failed ({}) after the arena finished; not restarted", describe(&st));
                outcome = Some(1);
                break;
            }
            if st.code() == Some(i32::from(service::EXIT_STORAGE_FULL)) {
                eprintln!(
                    "lcsbot: {name} could not write its files: the disk is full; stopping the graph (not restarted). \
                     Every file written is whole (the last checkpoint too); free space before the next run"
                );
                outcome = Some(1);
                break;
            }
            if p.spec.restart == RestartPolicy::OnFailure && p.restarts < p.spec.max_restarts {
                p.restarts += 1;
                eprintln!(
                    "lcsbot: {name} failed ({}); restart {} of {}",
                    describe(&st),
                    p.restarts,
                    p.spec.max_restarts
                );
                if group.is_some() && service::checkpoint::is_participant(p.spec.kind) {
                    group_failure = Some(format!("{name} ({})", describe(&st)));
                    break;
                }
                spawn(p, graph_copy, run_dir, &opts.pass, true)?;
            } else {
                eprintln!("lcsbot: {name} failed ({}) beyond its restart policy; stopping the graph", describe(&st));
                outcome = Some(1);
                break;
            }
        }
        if let Some(c) = outcome {
            stop_all(procs, opts.grace);
            break c;
        }
        if let (Some(gr), Some(failed)) = (group.as_mut(), group_failure) {
            gr.recover(procs, opts, (graph_copy, run_dir), failed)?;
        }
        // Nothing ticks without the arena: once it has finished, this machine's sensors, tile
        // monitor and motor driver have nothing left to do (a learner here finishes by
        // itself, writing its run folder; on a machine without the learner nobody else would
        // tell them the run is over).
        if procs.iter().any(|p| p.spec.kind == ProcessKind::Arena && p.done) {
            let idle = |p: &Proc<'_>| p.child.is_some() && follows_the_clock(p.spec.kind);
            if procs.iter().any(idle) {
                stop_where(procs, opts.grace, idle);
                for p in procs.iter_mut().filter(|p| p.child.is_none() && !p.done && follows_the_clock(p.spec.kind)) {
                    eprintln!("lcsbot: {} stopped (the arena has finished)", p.spec.name.get_ref());
                    p.done = true;
                }
            }
        }
        // Bridges serve the others and never finish by themselves: once every other process
        // of this machine is done, stop them and finish.
        if procs.iter().filter(|p| p.spec.kind != ProcessKind::Bridge).all(|p| p.done) {
            stop_all(procs, opts.grace);
            break 0;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Ok(code)
}

/// Group recovery (`[run] group_recovery`): every participant of the lockstep group
/// (`service::checkpoint`) on this machine, and the recoveries so far.
struct Group {
    names: Vec<String>,
    recoveries: Vec<Recovery>,
    last_prune: Instant,
}

/// The run folder's list of recoveries.
const RECOVERY_FILE: &str = "recovery.json";

/// One recovery of the group, as `recovery.json` lists it.
#[derive(serde::Serialize, serde::Deserialize)]
struct Recovery {
    /// The process whose failure started it, and how it ended.
    failed: String,
    /// The checkpoint restored (the trial run next), `None`: the group started afresh.
    from_trial: Option<u64>,
    /// The newest checkpoint any participant had written a part of (how far the run had come).
    reached_trial: Option<u64>,
    /// Finished trials run again (`reached_trial - from_trial`).
    trials_replayed: u64,
    /// Parts of the restored checkpoint opened and found clean (magic, length, checksum).
    parts_checked: usize,
    /// Incomplete or faulty checkpoints passed over, with the reason.
    passed_over: Vec<(u64, String)>,
    /// Wall time from the failure seen to the group started again, seconds.
    restart_s: f64,
}

impl Group {
    /// The group of a graph that asks for group recovery; every participant must run on
    /// `machine` (one launcher stops and starts them all).
    fn of(opts: &LaunchOptions, g: &Graph, machine: &str) -> Result<Option<Group>> {
        if !service::checkpoint::enabled(g) {
            return Ok(None);
        }
        let elsewhere: Vec<&str> = g
            .processes
            .iter()
            .filter(|p| service::checkpoint::is_participant(p.kind) && g.machine_of(p) != machine)
            .map(|p| p.name.get_ref().as_str())
            .collect();
        if !elsewhere.is_empty() {
            bail!(
                "{}: [run] group_recovery needs every lockstep participant on one machine; {} not on '{machine}'",
                opts.graph.display(),
                elsewhere.join(", ")
            );
        }
        let names = service::checkpoint::participants(g);
        Ok(Some(Group { names, recoveries: Vec::new(), last_prune: Instant::now() }))
    }

    /// Removes checkpoints older than the newest whole one, at most once a second.
    fn prune(&mut self, run_dir: &Path) {
        if self.last_prune.elapsed() >= Duration::from_secs(1) {
            service::checkpoint::prune(run_dir, &self.names);
            self.last_prune = Instant::now();
        }
    }

    /// A participant has failed (its policy allows a restart): stops every other participant,
    /// chooses the newest complete checkpoint and starts the whole group from it.
    fn recover(
        &mut self,
        procs: &mut [Proc<'_>],
        opts: &LaunchOptions,
        (graph_copy, run_dir): (&Path, &Path),
        failed: String,
    ) -> Result<()> {
        let t0 = Instant::now();
        let member = |p: &Proc<'_>| service::checkpoint::is_participant(p.spec.kind);
        stop_where(procs, opts.grace, |p| member(p) && p.child.is_some());
        let plan = service::checkpoint::prepare_restore(run_dir, &self.names)?;
        let from = plan.from.map(|b| b.trial);
        for p in procs.iter_mut().filter(|p| member(p)) {
            p.done = false;
            spawn(p, graph_copy, run_dir, &opts.pass, from.is_some())?;
        }
        let trials_replayed = plan.reached.unwrap_or(0).saturating_sub(from.unwrap_or(0));
        eprintln!(
            "lcsbot: group recovery {} after {failed}: restarted every participant from {} ({} parts checked clean, {trials_replayed} finished trials to run again)",
            self.recoveries.len() + 1,
            from.map_or("the start".to_string(), |t| format!("the checkpoint before trial {t}")),
            plan.parts_checked,
        );
        self.recoveries.push(Recovery {
            failed,
            from_trial: from,
            reached_trial: plan.reached,
            trials_replayed,
            parts_checked: plan.parts_checked,
            passed_over: plan.passed_over,
            restart_s: t0.elapsed().as_secs_f64(),
        });
        Ok(())
    }

    /// The recoveries an earlier launcher of this run folder listed in `recovery.json`
    /// (none when there is no such file).
    fn read_report(&mut self, run_dir: &Path) -> Result<()> {
        let path = run_dir.join(RECOVERY_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        #[derive(serde::Deserialize)]
        struct Doc {
            each: Vec<Recovery>,
        }
        let doc: Doc = serde_json::from_str(&text).with_context(|| format!("{}: decoding", path.display()))?;
        self.recoveries = doc.each;
        Ok(())
    }

    /// What `summary.json` says of the recoveries.
    fn totals(&self) -> lab::arena_exp::GroupRecoveries {
        lab::arena_exp::GroupRecoveries {
            recoveries: self.recoveries.len() as u64,
            trials_replayed: self.recoveries.iter().map(|r| r.trials_replayed).sum(),
        }
    }

    /// Writes `recovery.json` in the run folder: the recoveries and their totals.
    fn write_report(&self, run_dir: &Path) -> Result<PathBuf> {
        let replayed: u64 = self.recoveries.iter().map(|r| r.trials_replayed).sum();
        let doc = serde_json::json!({
            "recoveries": self.recoveries.len(),
            "trials_replayed": replayed,
            "each": self.recoveries,
        });
        let path = run_dir.join(RECOVERY_FILE);
        let text = serde_json::to_string_pretty(&doc).context("encoding recovery.json")?;
        runfolder::write_durable(&path, (text + "\n").as_bytes())?;
        Ok(path)
    }
}

/// zenoh's thread pools for the graph's processes (zenoh reads `ZENOH_RUNTIME` once, at its
/// first use; a value set in the launcher's environment wins): one receive worker instead of
/// zenoh's two, which otherwise both woke for each arriving message (counted per thread on
/// the remote-learner graph), on a machine with two cores to share among six processes.
const ZENOH_RUNTIME: &str = "(rx: (worker_threads: 1))";

fn spawn(p: &mut Proc<'_>, graph: &Path, run_dir: &Path, pass: &[String], resume: bool) -> Result<()> {
    use std::os::unix::process::CommandExt;
    let name = p.spec.name.get_ref().clone();
    let mut cmd = Command::new(&p.path);
    cmd.arg("--graph").arg(graph).arg("--name").arg(&name).arg("--run-dir").arg(run_dir);
    if resume {
        cmd.arg("--resume");
    }
    cmd.args(&p.spec.args).args(pass);
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        cmd.env("ZENOH_RUNTIME", ZENOH_RUNTIME);
    }
    cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).process_group(0);
    let mut child = cmd.spawn().with_context(|| format!("starting {} ({})", name, p.path.display()))?;
    for (stream, is_err) in [
        (child.stdout.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>), false),
        (child.stderr.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>), true),
    ] {
        if let Some(s) = stream {
            let name = name.clone();
            p.output.retain(|h| !h.is_finished());
            p.output.push(std::thread::spawn(move || {
                for line in BufReader::new(s).lines().map_while(Result::ok) {
                    if is_err {
                        eprintln!("{name:>12} | {line}");
                    } else {
                        println!("{name:>12} | {line}");
                    }
                }
            }));
        }
    }
    p.child = Some(child);
    Ok(())
}

/// Processes that only act on the arena's clock (nothing left to do once it has finished).
fn follows_the_clock(kind: ProcessKind) -> bool {
    matches!(kind, ProcessKind::Sensors | ProcessKind::TileMonitor | ProcessKind::MotorDriver)
}

/// SIGTERM to every running child, last started first, then SIGKILL after the grace period.
fn stop_all(procs: &mut [Proc<'_>], grace: Duration) {
    stop_where(procs, grace, |_| true)
}

/// Stops the running processes `which` selects: SIGTERM (last started first), then SIGKILL
/// for any still running after `grace`.
fn stop_where(procs: &mut [Proc<'_>], grace: Duration, which: impl Fn(&Proc<'_>) -> bool) {
    let chosen: Vec<bool> = procs.iter().map(&which).collect();
    for (p, _) in procs.iter().zip(&chosen).rev().filter(|(_, c)| **c) {
        if let Some(c) = &p.child {
            signal(c, libc::SIGTERM);
        }
    }
    let deadline = Instant::now() + grace;
    loop {
        let mut running = false;
        for (p, _) in procs.iter_mut().zip(&chosen).filter(|(_, c)| **c) {
            if let Some(c) = p.child.as_mut() {
                match c.try_wait() {
                    Ok(Some(_)) | Err(_) => p.child = None,
                    Ok(None) => running = true,
                }
            }
        }
        if !running {
            return;
        }
        if Instant::now() >= deadline {
            for (p, _) in procs.iter_mut().zip(&chosen).filter(|(_, c)| **c) {
                if let Some(mut c) = p.child.take() {
                    eprintln!("lcsbot: {} did not stop within {:?}; killing it", p.spec.name.get_ref(), grace);
                    let _ = c.kill();
                    let _ = c.wait();
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Removes what iceoryx2 left under this graph's own prefix once every process of the graph
/// on this machine has exited (its per-prefix management segment outlives the nodes by
/// design; dead nodes' resources are cleaned by the services at start-up). Only a graph that
/// sets `graph.iceoryx2_prefix` is cleaned, so other graphs on the machine are never touched.
fn remove_shared_memory(prefix: &str) -> usize {
    let mut n = 0;
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/nodes", "/tmp/iceoryx2/services"] {
        let Ok(rd) = std::fs::read_dir(dir) else { continue };
        for e in rd.flatten() {
            let name = e.file_name();
            if name.to_str().is_some_and(|s| s.starts_with(prefix)) {
                let p = e.path();
                let r = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                if r.is_ok() {
                    n += 1;
                }
            }
        }
    }
    // Node folders (named by node id) whose entries all carry this prefix: nodes of this
    // graph's processes, all of which have exited by now.
    if let Ok(rd) = std::fs::read_dir("/tmp/iceoryx2/nodes") {
        for e in rd.flatten() {
            let p = e.path();
            let Ok(inner) = std::fs::read_dir(&p) else { continue };
            let names: Vec<String> =
                inner.flatten().filter_map(|f| f.file_name().to_str().map(str::to_string)).collect();
            if !names.is_empty() && names.iter().all(|n| n.starts_with(prefix)) && std::fs::remove_dir_all(&p).is_ok() {
                n += 1;
            }
        }
    }
    n
}
