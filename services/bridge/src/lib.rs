//! The bridge service: forwards chosen topics between this machine's iceoryx2 graph and
//! zenoh, so a process on another machine can join. A thin layer over
//! [`bus::bridge::Bridge`].
//!
//! In a graph (as `lcsbot run` starts it, with `--graph`) it is a service like the others,
//! on [`service::main`]: [`run`] takes the bus of its machine from the graph and the topics
//! from its `params = { out = [...], in = [...] }` (`out`: iceoryx2 → zenoh, `in`: zenoh →
//! iceoryx2), and also watches the zenoh liveliness of the other machines' processes,
//! republishing each appearance and disappearance on this machine's iceoryx2 bus as a
//! `PeerStatus` on `peers` (the motor driver stops the wheels when the learner vanishes).
//!
//! By hand, outside a graph, it takes its own flags or a configuration file ([`Args`],
//! [`BridgeConfig`], [`run_standalone`]):
//!
//! ```text
//! lcsbot-bridge --robot r1 --listen tcp/127.0.0.1:7447 --topic sensors --topic motor/cmd=from-zenoh
//! lcsbot-bridge --config bridge.toml
//! lcsbot-bridge --print-default-config
//! ```
//! Either way it stops cleanly (threads joined, ports closed) on SIGINT or SIGTERM.
#![deny(missing_docs)]

use anyhow::{bail, Context as _, Result};
use bus::bridge::{Bridge, BridgeTopic, Direction};
use bus::{Bus, BusConfig, PeerEvent};
use clap::Parser;
use msgs::{Header, PeerStatus};
use serde::{Deserialize, Serialize};
use service::{Context, Shutdown};
use std::time::Duration;

/// The bridge's configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeConfig {
    /// Robot name: zenoh keys and iceoryx2 services live under `lcsbot/<robot>/`.
    pub robot: String,
    /// Topics to forward.
    pub topics: Vec<BridgeTopic>,
    /// The bus (iceoryx2 prefix, zenoh endpoints, security).
    pub bus: BusConfig,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        let mut bus = BusConfig { node_name: "bridge".into(), ..BusConfig::default() };
        bus.zenoh.listen = vec!["tcp/127.0.0.1:7447".into()];
        Self {
            robot: "robot".into(),
            topics: msgs::topics::ALL.iter().map(|(t, _)| BridgeTopic::new(t, Direction::Both)).collect(),
            bus,
        }
    }
}

/// The command line of the bridge run by hand (outside a graph; started by `lcsbot run`,
/// with `--graph`, it takes the command line of every service, [`service::Args`]).
#[derive(Debug, Parser)]
#[command(version, about = "Forward lcsbot topics between iceoryx2 and zenoh (in a graph: --graph FILE --name NAME)")]
pub struct Args {
    /// TOML configuration file (see --print-default-config); flags override it.
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Print the default configuration and exit.
    #[arg(long)]
    pub print_default_config: bool,
    /// Robot name (key prefix `lcsbot/ROBOT`).
    #[arg(long)]
    pub robot: Option<String>,
    /// Topic to forward, `name` or `name=to-zenoh|from-zenoh|both` (repeatable; replaces the
    /// configured list).
    #[arg(long = "topic")]
    pub topics: Vec<String>,
    /// Direction for topics given without one.
    #[arg(long, default_value = "both")]
    pub direction: Direction,
    /// zenoh endpoint to listen on (repeatable; replaces the configured list).
    #[arg(long)]
    pub listen: Vec<String>,
    /// zenoh endpoint to connect to (repeatable; replaces the configured list).
    #[arg(long)]
    pub connect: Vec<String>,
    /// iceoryx2 prefix (isolation domain).
    #[arg(long)]
    pub iceoryx2_prefix: Option<String>,
}

/// The `params` of a bridge process in a graph.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct GraphParams {
    /// Topics forwarded from this machine's iceoryx2 to zenoh.
    out: Vec<String>,
    /// Topics forwarded from zenoh into this machine's iceoryx2.
    #[serde(rename = "in")]
    into: Vec<String>,
}

/// The processes of the graph's other machines, by name, with their participant ids: the
/// peers whose liveliness this machine's bridge reports on the local bus.
type RemotePeers = Vec<(String, u32)>;

/// Runs the bridge process of a graph until a stop is requested: the topics of its `params`,
/// the liveliness of the other machines' processes republished on `peers`.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let p: GraphParams = ctx.params()?;
    let mut topics: Vec<BridgeTopic> = p.out.iter().map(|t| BridgeTopic::new(t, Direction::ToZenoh)).collect();
    topics.extend(p.into.iter().map(|t| BridgeTopic::new(t, Direction::FromZenoh)));
    if topics.is_empty() {
        bail!("process '{}': params names no topic to bridge (out = [...], in = [...])", ctx.name());
    }
    let here = ctx.graph.machine_of(&ctx.process).to_string();
    let remote = ctx
        .graph
        .processes
        .iter()
        .filter(|q| ctx.graph.machine_of(q) != here)
        .map(|q| (q.name.get_ref().clone(), service::lockstep::participant_id(ctx, q.name.get_ref())))
        .collect();
    // The spin is the graph's (long in lockstep over several machines: see `service::recv`).
    serve(&ctx.bus, &topics, remote, service::spin(), stop)
}

/// Runs the bridge by hand (outside a graph) until a stop is requested: the configuration
/// of `--config` (or the default) with the flags applied over it.
pub fn run_standalone(args: Args, stop: &Shutdown) -> Result<()> {
    if args.print_default_config {
        print!("{}", toml::to_string(&BridgeConfig::default())?);
        return Ok(());
    }
    let cfg = load(&args)?;
    let bus = Bus::new(cfg.bus.clone()).context("opening the bus")?;
    serve(&bus, &cfg.topics, Vec::new(), Duration::ZERO, stop)
}

/// Forwards `topics` (threads polling for `spin` between rounds), republishing the liveliness
/// of the `remote` processes, until a stop; then reports what was forwarded.
fn serve(bus: &Bus, topics: &[BridgeTopic], remote: RemotePeers, spin: Duration, stop: &Shutdown) -> Result<()> {
    let bridge = Bridge::spinning(bus, topics, spin).context("starting the bridge")?;
    let z = &bus.config().zenoh;
    tracing::info!(prefix = %z.key_prefix, topics = topics.len(), listen = ?z.listen, connect = ?z.connect, "bridge running");
    let mut watch = if remote.is_empty() { None } else { Some(PeerWatch::new(bus, remote)?) };
    while !stop.requested() {
        match watch.as_mut() {
            Some(w) => w.pump(Duration::from_millis(50))?,
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    }
    let stats = bridge.stats();
    bridge.stop();
    tracing::info!(?stats, "bridge stopped");
    Ok(())
}

/// Republishes the liveliness of the other machines' processes on this machine's bus.
struct PeerWatch {
    alive: bus::Liveliness,
    out: bus::Publisher<PeerStatus>,
    remote: RemotePeers,
}

impl PeerWatch {
    fn new(bus: &Bus, remote: RemotePeers) -> Result<Self> {
        let alive = bus.liveliness().context("declaring the bridge's liveliness token")?;
        let out = bus.publisher_on::<PeerStatus>(msgs::topics::PEERS, bus::Transport::Iceoryx2)?;
        Ok(Self { alive, out, remote })
    }

    /// Waits up to `timeout` for a change and republishes every change of a remote process.
    fn pump(&mut self, timeout: Duration) -> Result<()> {
        let mut next = self.alive.event_timeout(timeout);
        while let Some(ev) = next {
            let (name, up) = match ev {
                PeerEvent::Appeared(n) => (n, true),
                PeerEvent::Vanished(n) => (n, false),
            };
            if let Some((_, id)) = self.remote.iter().find(|(n, _)| *n == name) {
                tracing::info!(peer = %name, alive = up, "remote process {}", if up { "appeared" } else { "vanished" });
                self.out.send(&PeerStatus {
                    header: Header::new(0, 0),
                    participant: *id,
                    alive: u8::from(up),
                    _pad: [0; 3],
                })?;
            }
            next = self.alive.try_event();
        }
        Ok(())
    }
}

/// The configuration of `--config` (or the default), the flags applied over it.
fn load(args: &Args) -> Result<BridgeConfig> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("parsing {}", p.display()))?
        }
        None => BridgeConfig::default(),
    };
    if let Some(r) = &args.robot {
        cfg.robot = r.clone();
    }
    if !args.topics.is_empty() {
        cfg.topics = args
            .topics
            .iter()
            .map(|t| match t.split_once('=') {
                Some((name, dir)) => Ok(BridgeTopic::new(name, dir.parse().map_err(anyhow::Error::msg)?)),
                None => Ok(BridgeTopic::new(t, args.direction)),
            })
            .collect::<Result<_>>()?;
    }
    if !args.listen.is_empty() {
        cfg.bus.zenoh.listen = args.listen.clone();
    }
    if !args.connect.is_empty() {
        cfg.bus.zenoh.connect = args.connect.clone();
    }
    if let Some(p) = &args.iceoryx2_prefix {
        cfg.bus.iceoryx2.prefix = p.clone();
    }
    cfg.bus.zenoh.key_prefix = msgs::topics::key(&cfg.robot, "").trim_end_matches('/').to_string();
    if cfg.topics.is_empty() {
        bail!("no topics to bridge");
    }
    Ok(cfg)
}
