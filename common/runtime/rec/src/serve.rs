//! `lcsbot view GRAPH [--machine M] [--listen HOST:PORT]`: the view channels of a running
//! graph, live, over Foxglove's WebSocket protocol (the server of Foxglove's own SDK, whose
//! subprotocol is `foxglove.sdk.v1`: the protocol once named `foxglove.websocket.v1`, which
//! it no longer accepts; the Foxglove app offers the new name).
//!
//! The viewer joins the graph as `lcsbot record` does (one more node of machine M: iceoryx2
//! on the graph's machine, zenoh on a machine that gets topics through a bridge), runs every
//! message through a [`View`] and logs what it makes on the server's channels. It is an
//! observer: it only subscribes, and it reads its subscribers continuously whatever the
//! clients do (a slow or stopped client loses messages inside the server, never holds up
//! the graph), so a lockstep run with a viewer attached is the run without one.
//!
//! Before anything is served, and with nothing left behind when one fails, three checks:
//! the machine is one of the graph's, the address can be listened on (a port in use is an
//! error naming it), and the graph is running (a message on one of its topics within
//! [`ServeOptions::wait`]). The caller (`lcsbot`) maps each to exit code 2.
//!
//! Live, the rates are cut for the clients, by the wall clock: the scene and the transform at
//! most every [`SCENE_WALL_INTERVAL`], the per-sample channels at most every
//! [`SAMPLE_WALL_INTERVAL`] (a lockstep run goes some thousand times faster than real time);
//! the latest message held back is sent when the graph pauses. Logs, rewards, tile reports
//! and learner statistics all go out. The viewer stops on SIGINT/SIGTERM, or once the run
//! has ended and the topics have been quiet for [`crate::record::QUIET_AFTER_END`].
use crate::live::{self, AnyMessage, AnySubscriber, TopicInfo};
use crate::view::{self, Ch, View, ViewConfig, ViewMessage};
use anyhow::Context as _;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The port Foxglove connects to by default.
pub const DEFAULT_PORT: u16 = 8765;
/// The least wall time between two scenes (or transforms) sent live.
pub const SCENE_WALL_INTERVAL: Duration = Duration::from_millis(50);
/// The least wall time between two messages of a per-sample channel sent live.
pub const SAMPLE_WALL_INTERVAL: Duration = Duration::from_millis(20);

/// What to serve, and where.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The graph file of the running graph.
    pub graph: PathBuf,
    /// The machine of the graph to join (default: the graph's first).
    pub machine: Option<String>,
    /// Where to listen (`HOST:PORT`; port 0 for any free one).
    pub listen: String,
    /// How long to wait for the graph's first message before calling it not running.
    pub wait: Duration,
}

/// Why the viewer did not start: each is exit code 2 for `lcsbot view`.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address is not `HOST:PORT`, or cannot be listened on (a port in use).
    #[error("--listen {addr}: {reason}")]
    Listen {
        /// The address given.
        addr: String,
        /// Why not.
        reason: String,
    },
    /// No message came on any of the graph's topics.
    #[error("{graph}: the graph is not running on machine '{machine}' (no message on any of its {topics} topics within {wait_s} s)")]
    NotRunning {
        /// The graph file.
        graph: String,
        /// The machine joined.
        machine: String,
        /// How many topics were watched.
        topics: usize,
        /// How long.
        wait_s: f64,
    },
}

/// The server once it is up, for the caller's first line.
#[derive(Debug, Clone)]
pub struct Serving {
    /// The address clients connect to.
    pub addr: std::net::SocketAddr,
    /// The graph topics watched.
    pub topics: Vec<TopicInfo>,
    /// The view channels served.
    pub channels: Vec<&'static str>,
}

/// What the viewer saw and sent.
#[derive(Debug, Clone, Default)]
pub struct ServeSummary {
    /// Wire messages received, per topic.
    pub received: BTreeMap<String, u64>,
    /// View messages handed to the server, per view channel.
    pub sent: BTreeMap<String, u64>,
    /// Whether the run's end was seen (the viewer stopped by itself).
    pub run_ended: bool,
}

/// Serves until `stop` is set or the run ends; `on_ready` is called once the server is up.
pub fn serve(
    opts: &ServeOptions,
    stop: &service::Shutdown,
    on_ready: impl FnOnce(&Serving),
) -> anyhow::Result<ServeSummary> {
    let graph_file = opts.graph.display().to_string();
    let g = graph::Graph::load(&opts.graph)?;
    let machine = live::machine_of(&g, &graph_file, opts.machine.as_deref())?;
    let addr = resolve(&opts.listen)?;
    // The port is checked before the graph is joined, so a port in use leaves nothing behind.
    drop(
        std::net::TcpListener::bind(addr).map_err(|e| ServeError::Listen {
            addr: opts.listen.clone(),
            reason: format!("cannot listen there: {e}"),
        })?,
    );
    let prefix = service::bus_config_on(&g, &machine, "viewer")?.iceoryx2.prefix;
    let before = iox_files(&prefix);
    let (bus, topics) = live::join(&g, &machine, "viewer", &[]).with_context(|| graph_file.clone())?;
    let mut subs: Vec<Box<dyn AnySubscriber>> = Vec::with_capacity(topics.len());
    for t in &topics {
        subs.push(live::subscribe(&bus, t)?);
    }
    let early = match first_messages(&mut subs, opts.wait, stop)? {
        Some(early) => early,
        None => {
            drop(subs);
            drop(bus);
            remove_own_leftovers(&prefix, &before);
            let wait_s = opts.wait.as_secs_f64();
            return Err(ServeError::NotRunning { graph: graph_file, machine, topics: topics.len(), wait_s }.into());
        }
    };

    let ctx = foxglove::Context::new();
    let chans = view::channels();
    let raw = raw_channels(&ctx, &chans)?;
    let server_info: std::collections::HashMap<String, String> =
        [("graph".to_string(), g.graph.name.clone()), ("machine".to_string(), machine.clone())].into_iter().collect();
    let server = foxglove::WebSocketServer::new()
        .name(format!("lcsbot view {}", g.graph.name))
        .context(&ctx)
        .bind(addr.ip().to_string(), addr.port())
        .server_info(server_info)
        .start_blocking()
        .map_err(|e| ServeError::Listen { addr: opts.listen.clone(), reason: e.to_string() })?;
    let bound = std::net::SocketAddr::new(addr.ip(), server.port());
    on_ready(&Serving { addr: bound, topics: topics.clone(), channels: chans.iter().map(|c| c.topic).collect() });

    let mut st = Live {
        out: Outbox::new(&raw),
        view: View::new(ViewConfig::default()),
        buf: Vec::new(),
        received: vec![0u64; topics.len()],
        trial: topics.iter().position(|t| t.name == msgs::topics::TRIAL.name()),
        ended: None,
    };
    for (i, m, t) in early {
        st.take(i, m.as_ref(), t);
    }
    let result = live::drain(&mut subs, &mut st, stop, crate::record::QUIET_AFTER_END);
    st.out.flush();
    let sent = chans.iter().map(|c| c.topic.to_string()).zip(st.out.sent.iter().copied()).collect();
    server.stop().wait_blocking();
    result?;
    Ok(ServeSummary {
        received: topics.iter().map(|t| t.name.clone()).zip(st.received).collect(),
        sent,
        run_ended: st.ended.is_some(),
    })
}

/// A message taken from subscriber `.0` at unix time `.2` (ns).
type Early = (usize, Box<dyn AnyMessage>, u64);

/// Is the graph running? Polls every subscriber until one has a message (kept for the view:
/// `Some`), or `wait` passes or a stop is asked for (`None`).
fn first_messages(
    subs: &mut [Box<dyn AnySubscriber>],
    wait: Duration,
    stop: &service::Shutdown,
) -> anyhow::Result<Option<Vec<Early>>> {
    let deadline = Instant::now() + wait;
    loop {
        let mut early = Vec::new();
        for (i, sub) in subs.iter_mut().enumerate() {
            if let Some(m) = sub.try_next()? {
                early.push((i, m, live::unix_ns()));
            }
        }
        if !early.is_empty() {
            return Ok(Some(early));
        }
        if Instant::now() >= deadline || stop.requested() {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// One raw channel of `ctx` per view channel, in [`view::channels`] order.
fn raw_channels(
    ctx: &Arc<foxglove::Context>,
    chans: &[view::ViewChannel],
) -> anyhow::Result<Vec<Arc<foxglove::RawChannel>>> {
    let mut raw = Vec::with_capacity(chans.len());
    for c in chans {
        let schema = foxglove::Schema::new(c.schema_name.clone(), c.schema_encoding.clone(), c.schema.clone());
        let ch = ctx
            .channel_builder(c.topic)
            .schema(schema)
            .message_encoding(c.message_encoding.clone())
            .build_raw()
            .with_context(|| format!("view channel {}", c.topic))?;
        raw.push(ch);
    }
    Ok(raw)
}

/// The viewer's state between messages.
struct Live<'a> {
    out: Outbox<'a>,
    view: View,
    buf: Vec<ViewMessage>,
    received: Vec<u64>,
    trial: Option<usize>,
    ended: Option<Instant>,
}

impl Live<'_> {
    fn take(&mut self, i: usize, m: &dyn AnyMessage, t: u64) {
        self.received[i] += 1;
        if Some(i) == self.trial {
            let kind = m.as_any().downcast_ref::<msgs::TrialEvent>().map(|e| e.kind());
            if kind == Some(msgs::TrialEventKind::RunFinished) && self.ended.is_none() {
                tracing::info!("the run has ended");
                self.ended = Some(Instant::now());
            }
        }
        self.view.on_message(m, t, &mut self.buf);
        for vm in self.buf.drain(..) {
            let lt = self.view.view_time(vm.stamp_ns);
            self.out.offer(vm, lt);
        }
    }
}

impl live::Drain for Live<'_> {
    fn take(&mut self, i: usize, m: &dyn AnyMessage, t: u64) -> anyhow::Result<()> {
        Live::take(self, i, m, t);
        Ok(())
    }
    fn idle(&mut self) {
        self.out.flush();
    }
    fn ended(&self) -> Option<Instant> {
        self.ended
    }
}

/// The iceoryx2 files under `prefix` (shared memory and iceoryx2's folders).
fn iox_files(prefix: &str) -> std::collections::BTreeSet<PathBuf> {
    let mut out = std::collections::BTreeSet::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/services"] {
        let Ok(rd) = std::fs::read_dir(dir) else { continue };
        for e in rd.flatten() {
            if e.file_name().to_str().is_some_and(|n| n.starts_with(prefix)) {
                out.insert(e.path());
            }
        }
    }
    out
}

/// A viewer that found no graph leaves nothing behind: what iceoryx2 created under the
/// prefix for it (the prefix's management segment outlives its nodes by design) is removed,
/// provided no node of the prefix is alive (a graph starting at that moment keeps its files).
fn remove_own_leftovers(prefix: &str, before: &std::collections::BTreeSet<PathBuf>) {
    if !bus::cleanup(prefix).is_ok_and(|r| r.alive == 0) {
        return;
    }
    for p in iox_files(prefix).difference(before) {
        let r = if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
        if let Err(e) = r {
            tracing::warn!(file = %p.display(), error = %e, "could not remove a viewer's iceoryx2 file");
        }
    }
}

/// `HOST:PORT` (a name is resolved; its first address is used).
fn resolve(listen: &str) -> Result<std::net::SocketAddr, ServeError> {
    use std::net::ToSocketAddrs as _;
    let bad = |reason: String| ServeError::Listen { addr: listen.to_string(), reason };
    let mut addrs = listen.to_socket_addrs().map_err(|e| bad(format!("not HOST:PORT ({e})")))?;
    addrs.next().ok_or_else(|| bad("the name resolves to no address".into()))
}

/// The server's channels with the wall-clock rate cut (module docs).
struct Outbox<'a> {
    raw: &'a [Arc<foxglove::RawChannel>],
    last: Vec<Option<Instant>>,
    pending: Vec<Option<(ViewMessage, u64)>>,
    sent: Vec<u64>,
}

impl<'a> Outbox<'a> {
    fn new(raw: &'a [Arc<foxglove::RawChannel>]) -> Self {
        let n = raw.len();
        Outbox { raw, last: vec![None; n], pending: vec![None; n], sent: vec![0; n] }
    }

    fn interval(ch: usize) -> Option<Duration> {
        const SCENE: usize = Ch::Scene as usize;
        const TF: usize = Ch::Tf as usize;
        const LDR: usize = Ch::Ldr as usize;
        const CONTACTS: usize = Ch::Contacts as usize;
        const CMD: usize = Ch::WheelsCmd as usize;
        const STATE: usize = Ch::WheelsState as usize;
        match ch {
            SCENE | TF => Some(SCENE_WALL_INTERVAL),
            LDR | CONTACTS | CMD | STATE => Some(SAMPLE_WALL_INTERVAL),
            _ => None,
        }
    }

    fn offer(&mut self, vm: ViewMessage, log_time: u64) {
        let ch = vm.channel;
        match Self::interval(ch) {
            Some(iv) if self.last[ch].is_some_and(|t| t.elapsed() < iv) => self.pending[ch] = Some((vm, log_time)),
            _ => self.send(vm, log_time),
        }
    }

    fn send(&mut self, vm: ViewMessage, log_time: u64) {
        let ch = vm.channel;
        self.raw[ch].log_with_meta(&vm.data, foxglove::PartialMetadata { log_time: Some(log_time) });
        self.last[ch] = Some(Instant::now());
        self.pending[ch] = None;
        self.sent[ch] += 1;
    }

    /// Sends what was held back (the graph paused).
    fn flush(&mut self) {
        for ch in 0..self.pending.len() {
            if let Some((vm, t)) = self.pending[ch].take() {
                self.send(vm, t);
            }
        }
    }
}
