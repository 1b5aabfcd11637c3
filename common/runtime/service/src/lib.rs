//! What every lcsbot service binary shares.
//!
//! A service is a library type holding its logic (in `arena`, the learner crate, ...) and a
//! binary of a few lines: parse [`Args`], [`init_tracing`], load its [`Context`] (graph,
//! process spec, bus built from the graph), install a [`Shutdown`], and call its `run`.
//!
//! ```no_run
//! let args = <service::Args as clap::Parser>::parse();
//! service::init_tracing(&args.name);
//! let ctx = service::Context::load(&args).unwrap();
//! let stop = service::Shutdown::install().unwrap();
//! while !stop.requested() { /* ... */ }
//! ```
//!
//! # Layout
//! - [`Args`]: the command line every service accepts (`--graph --name --run-dir --resume`).
//! - [`Context`]: the graph, this process's spec, and the [`bus::Bus`] built from the graph.
//! - [`Shutdown`]: SIGINT/SIGTERM as a flag.
//! - [`lockstep`]: the cross-process lockstep protocol and the `[run]` settings.
//! - [`checkpoint`]: group checkpoints of a lockstep graph (every participant's state at a
//!   trial boundary) and the group's restart from the last complete one.
//! - [`golden`]: a service in a thread over the in-process bus (golden tests).
//! - [`run_end`]: the run's end (`RunFinished`) sent until every process that stops on it
//!   has acknowledged it.
//! - [`wait`]: bounded waits ([`recv_until`]) and their timeout error.
#![deny(missing_docs)]

pub mod checkpoint;
pub mod golden;
pub mod lockstep;
pub mod run_end;
pub mod wait;

pub use wait::{await_ready, recv_until, WaitTimeout, Waited};

use anyhow::{Context as _, Result};
use bus::{Bus, BusConfig, Transport};
use graph::{Graph, ProcessSpec};
use serde::Deserialize as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The command line of every service (the launcher passes these).
#[derive(Debug, Clone, clap::Parser)]
pub struct Args {
    /// The graph file.
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// This process's name in the graph.
    #[arg(long, default_value = "")]
    pub name: String,
    /// The run folder.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Continue from the last checkpoint in the run folder.
    #[arg(long)]
    pub resume: bool,
    /// Print this service's default parameters (TOML) and exit.
    #[arg(long)]
    pub print_default_config: bool,
}

/// Sets up `tracing` once: `RUST_LOG`-style filtering (default `info`), compact lines,
/// colours only on a terminal (the launcher reads our output through a pipe).
pub fn init_tracing(name: &str) {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false)
        .without_time()
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .try_init();
    tracing::debug!(service = name, "tracing ready");
}

/// The whole `main` of a service binary: parse [`Args`], set up tracing, answer
/// `--print-default-config`, load the [`Context`], install the [`Shutdown`], call `run`, and
/// map the outcome to an exit code. An error that comes from the stop itself (a wait
/// interrupted by SIGTERM) is a clean stop, not a failure.
pub fn main(run: impl FnOnce(&Context, &Shutdown) -> Result<()>) -> std::process::ExitCode {
    main_with(
        |a: &Args| a.name.clone(),
        |args, stop| {
            if args.print_default_config {
                print!("{}", default_run_section());
                return Ok(());
            }
            run(&Context::load(&args)?, stop)
        },
    )
}

/// [`main`] for a service with a command line of its own (the bridge, which also runs
/// outside a graph): parse `A`, set up tracing under the name `name` gives, install the
/// [`Shutdown`], call `run`, and map the outcome to an exit code as [`main`] does.
pub fn main_with<A: clap::Parser>(
    name: impl FnOnce(&A) -> String,
    run: impl FnOnce(A, &Shutdown) -> Result<()>,
) -> std::process::ExitCode {
    let args = A::parse();
    init_tracing(&name(&args));
    let stop = match Shutdown::install() {
        Ok(s) => s,
        Err(e) => return exit(Err(e)),
    };
    match run(args, &stop) {
        Err(e) if stop.requested() => {
            tracing::info!("stopped ({e:#})");
            std::process::ExitCode::SUCCESS
        }
        r => exit(r),
    }
}

/// SIGINT / SIGTERM as a flag that loops poll.
#[derive(Clone, Debug)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the handler (once per process).
    pub fn install() -> Result<Shutdown> {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || f.store(true, Ordering::SeqCst)).context("installing the SIGINT/SIGTERM handler")?;
        Ok(Shutdown(flag))
    }
    /// A flag no signal sets (tests, in-process use).
    pub fn never() -> Shutdown {
        Shutdown(Arc::new(AtomicBool::new(false)))
    }
    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
    /// Asks for a stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst)
    }
}

/// A service's view of its graph.
pub struct Context {
    /// The whole graph.
    pub graph: Graph,
    /// This process's entry.
    pub process: ProcessSpec,
    /// The run folder (created).
    pub run_dir: PathBuf,
    /// The bus, configured from the graph's `[bus]` and `[topics]`.
    pub bus: Bus,
    /// Continue from a checkpoint.
    pub resume: bool,
    /// The graph file as given (`--graph`): files that belong to the graph, such as the tile
    /// monitor's calibration, live beside it.
    pub graph_file: PathBuf,
}

impl Context {
    /// Loads the graph named by `--graph`, finds `--name` in it, builds the bus.
    pub fn load(args: &Args) -> Result<Context> {
        let path = args.graph.as_ref().context("--graph is required")?;
        let graph = Graph::load(path)?;
        let process = graph
            .process(&args.name)
            .with_context(|| format!("{}: no process named '{}'", path.display(), args.name))?
            .clone();
        let run_dir = args.run_dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(&graph.graph.name));
        std::fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
        let cfg = bus_config(&graph, &process).with_context(|| format!("{}: [bus]", path.display()))?;
        let bus = Bus::new(cfg).with_context(|| format!("{}: [bus]", path.display()))?;
        // The long spin only where a round crosses the network: on one machine the hops are
        // microseconds and 100 µs catches them, and under competing load a long spin hands the
        // core to the competitor for whole time slices (the suite under two busy loops).
        if graph.graph.clock == graph::ClockMode::Lockstep && graph.graph.machines.len() > 1 {
            set_spin(LOCKSTEP_SPIN);
        }
        Ok(Context { graph, process, run_dir, bus, resume: args.resume, graph_file: path.clone() })
    }

    /// The context of process `name` of a parsed graph over a bus of the caller's (an
    /// in-process bus in tests, or several services in one process); `graph_file` is where
    /// the graph's companion files are looked for. Nothing is created on disk.
    pub fn with_bus(graph: Graph, name: &str, graph_file: PathBuf, run_dir: PathBuf, bus: Bus) -> Result<Context> {
        let process = graph
            .process(name)
            .with_context(|| format!("{}: no process named '{name}'", graph_file.display()))?
            .clone();
        Ok(Context { graph, process, run_dir, bus, resume: false, graph_file })
    }

    /// The process's `params` table deserialised into its typed config (unknown keys are
    /// errors naming the process).
    pub fn params<T: serde::de::DeserializeOwned>(&self) -> Result<T> {
        T::deserialize(toml::Value::Table(self.process.params.clone()))
            .with_context(|| format!("process '{}': params", self.process.name.get_ref()))
    }

    /// This process's name.
    pub fn name(&self) -> &str {
        self.process.name.get_ref()
    }
}

/// A back-end's entry point: what a service runs for one value of `backend`.
pub type BackendRun = fn(&Context, &Shutdown) -> Result<()>;

/// Runs the back-end of `ctx`'s process from the service's table of back-ends (one entry
/// per back-end it offers, [`graph::ProcessKind::backends`]). The graph's check refuses a
/// back-end the process's kind does not offer, so a missing entry is this service's own
/// error, reported as such, never a silent fall-back to another back-end.
pub fn dispatch(ctx: &Context, stop: &Shutdown, backends: &[(graph::Backend, BackendRun)]) -> Result<()> {
    let want = ctx.process.backend;
    match backends.iter().find(|(b, _)| *b == want) {
        Some((_, run)) => run(ctx, stop),
        None => anyhow::bail!(
            "process '{}' ({}): this service has no '{want}' back-end (it has: {})",
            ctx.name(),
            ctx.process.kind.name(),
            backends.iter().map(|(b, _)| b.name()).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// Builds the bus configuration of a process from its graph: `[bus]` as the base, the
/// per-topic transports of `[topics]`, the node name from the process and the iceoryx2 prefix
/// and zenoh key prefix from the graph (so concurrent graphs never collide).
pub fn bus_config(g: &Graph, p: &ProcessSpec) -> Result<BusConfig> {
    bus_config_on(g, g.machine_of(p), p.name.get_ref())
}

/// [`bus_config`] for a node on `machine` that is not one of the graph's processes (the
/// recorder and the topic tools), named `node_name`.
pub fn bus_config_on(g: &Graph, machine: &str, node_name: &str) -> Result<BusConfig> {
    // The sections as written, at their lines; then the machine's merged view of them.
    g.check_bus::<BusConfig>()?;
    let table = g.bus_on(machine);
    let mut cfg = BusConfig::deserialize(toml::Value::Table(table.clone()))?;
    if !table.contains_key("default_backend") {
        cfg.default_backend = Transport::Iceoryx2;
    }
    for (topic, b) in g.topics_on(machine) {
        cfg.topics.insert(topic.clone(), b);
        // `clock/ack` sets the transport of every participant's acknowledgement topic.
        if topic == msgs::topics::LOCKSTEP_ACK.name() {
            for q in &g.processes {
                cfg.topics.insert(msgs::topics::ack(q.name.get_ref()).to_string(), b);
            }
        }
    }
    // In lockstep every message counts: a sample, report, command or event dropped on a full
    // queue costs a lockstep timeout and the run's identity with the in-process one, so
    // publishers block instead of dropping unless the graph says otherwise (`when_full`).
    if g.graph.clock == graph::ClockMode::Lockstep && !table.contains_key("when_full") {
        cfg.when_full = bus::WhenFull::Block;
    }
    cfg.node_name = node_name.to_string();
    cfg.iceoryx2.prefix = g.iceoryx2_prefix_on(machine, &cfg.iceoryx2.prefix);
    if table.get("zenoh").and_then(|z| z.get("key_prefix")).is_none() {
        cfg.zenoh.key_prefix = format!("{}/{}", msgs::topics::ROOT, g.graph.robot);
    }
    relative_to_graph(g, &mut cfg.zenoh);
    if cfg.zenoh.access.is_none() {
        cfg.zenoh.access = access_on(g, machine, &cfg.zenoh);
    }
    Ok(cfg)
}

/// Credential and certificate files named by a relative path are the graph file's
/// neighbours (zenoh would read them relative to the working directory).
fn relative_to_graph(g: &Graph, z: &mut bus::ZenohConfig) {
    let Some(dir) = g.dir() else { return };
    let fix = |f: &mut String| {
        if !f.is_empty() && std::path::Path::new(f.as_str()).is_relative() {
            *f = dir.join(&*f).to_string_lossy().into_owned();
        }
    };
    if let Some(auth) = &mut z.auth {
        auth.dictionary_file.iter_mut().for_each(fix);
    }
    if let Some(tls) = &mut z.tls {
        fix(&mut tls.root_ca_certificate);
        let files = [
            &mut tls.listen_private_key,
            &mut tls.listen_certificate,
            &mut tls.connect_private_key,
            &mut tls.connect_certificate,
        ];
        files.into_iter().flatten().for_each(fix);
    }
}

/// The access rules of `machine`'s zenoh sessions, from the graph's `[access]` (none
/// without one). A listener knows who connects to it: a grant per role, by user and
/// certificate name. A machine that connects cannot learn the user of the peer it reaches
/// (zenoh's user/password is checked by the listener only), and the peer may be reached
/// through a relay: it grants any peer what the graph's other machines' roles may do, and
/// nothing to outside roles such as a viewer.
fn access_on(g: &Graph, machine: &str, z: &bus::ZenohConfig) -> Option<bus::AccessConfig> {
    let access = g.access.as_ref()?;
    let grant = |role: &str, spec: &graph::RoleSpec, named: bool| bus::Grant {
        role: role.to_string(),
        users: if named { spec.user.iter().cloned().collect() } else { Vec::new() },
        cert_common_names: if named { spec.cert_common_name.iter().cloned().collect() } else { Vec::new() },
        publish: spec.publish_names(),
        subscribe: spec.subscribe_names(),
    };
    let mut grants = Vec::new();
    if !z.listen.is_empty() {
        grants.extend(access.role.iter().map(|(role, spec)| grant(role, spec, true)));
    }
    if !z.connect.is_empty() {
        let others = access.role.iter().filter(|(r, _)| r.as_str() != machine && g.graph.machines.contains(r));
        grants.extend(others.map(|(role, spec)| grant(role, spec, false)));
    }
    Some(bus::AccessConfig { grants })
}

/// The default `[run]` section, as TOML (for `--print-default-config`).
pub fn default_run_section() -> String {
    let d = graph::RunSection::default();
    format!(
        "[run]\n# An arena experiment preset (lcsbot lab list).\nexperiment = {:?}\n# trials = 200\n# teleport_home = false\n# Overrides as in `lcsbot lab run --set K=V`.\nset = []\nlockstep_timeout_ms = {}\ncheckpoint_every = {}\n",
        d.experiment.get_ref(), d.lockstep_timeout_ms, d.checkpoint_every
    )
}

/// Maps a service's result to its exit code, logging the error chain.
pub fn exit(r: Result<()>) -> std::process::ExitCode {
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if storage_full(&e) => {
            tracing::error!("{e:#}");
            eprintln!("error: {e:#}: the disk is full; stopping (a restart would fail the same way)");
            std::process::ExitCode::from(EXIT_STORAGE_FULL)
        }
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The exit code of a service that could not write because its disk (or quota) is full:
/// the launcher does not restart it (it would fail the same way) but stops the graph, the
/// files already written intact (every one is written whole or not at all).
pub const EXIT_STORAGE_FULL: u8 = 74;

/// Whether an error comes from a full disk or quota (`ENOSPC`, `EDQUOT`) anywhere in its chain.
pub fn storage_full(e: &anyhow::Error) -> bool {
    use std::io::ErrorKind;
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| matches!(io.kind(), ErrorKind::StorageFull | ErrorKind::QuotaExceeded))
    })
}

/// How long [`recv`] polls back to back (yielding the core between polls) before it sleeps
/// on the bus's wake-up (an iceoryx2 event, or a condition variable for zenoh / in-process),
/// outside lockstep.
pub const SPIN: std::time::Duration = std::time::Duration::from_micros(100);

/// The same in a lockstep graph spread over several machines ([`Context::load`] sets it):
/// long enough that no wait of a round sleeps while an answer crosses the network.
pub const LOCKSTEP_SPIN: std::time::Duration = std::time::Duration::from_millis(5);

static SPIN_NS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(SPIN.as_nanos() as u64);

/// How long [`recv`] spins in this process: [`SPIN`], or [`LOCKSTEP_SPIN`] once the context
/// of a lockstep graph over several machines is loaded.
pub fn spin() -> std::time::Duration {
    std::time::Duration::from_nanos(SPIN_NS.load(std::sync::atomic::Ordering::Relaxed))
}

/// Sets how long [`recv`] spins in this process.
pub fn set_spin(d: std::time::Duration) {
    SPIN_NS.store(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX), std::sync::atomic::Ordering::Relaxed);
}

/// Receives the next message within `timeout`: polls, yielding the core between polls, for
/// [`spin()`], then sleeps until the publisher's wake-up or the timeout.
///
/// Why spin first: in a lockstep graph the next message is nearly always a few microseconds
/// away, and a sleeping receiver pays a wake-up through the kernel (a socket datagram for
/// iceoryx2 events) on every hop. Measured on the 2-core machine with the 20-trial sim graph:
/// blocking at once 3.0 s of simulation loop, spinning 100 µs first 0.55 s. On this virtual
/// machine a core that has nothing to run halts, and waking it costs tens of microseconds, so
/// in a lockstep graph over several machines, where an answer over zenoh takes 50-150 µs,
/// every wait spins up to 5 ms: the remote-learner graph's round fell from about 420 µs to
/// 170 µs (docs/architecture.md, "Speed"). On one machine 100 µs is enough, and outside
/// lockstep the waits are long and spinning would only burn the core.
pub fn recv<M: bus::Payload, F: bus::Flavour>(
    sub: &mut bus::Subscriber<M, F>,
    timeout: std::time::Duration,
) -> Result<Option<M>> {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(m) = sub.try_recv()? {
            return Ok(Some(m));
        }
        let el = t0.elapsed();
        if el >= timeout {
            return Ok(None);
        }
        if el < spin() {
            std::thread::yield_now();
        } else {
            return Ok(sub.recv_timeout(timeout - el)?);
        }
    }
}
