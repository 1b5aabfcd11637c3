//! The process-graph file: which processes run, on which machine, with which back-end and
//! parameters, over which transports, with which restart policy and clock.
//!
//! A graph is TOML. Parsing is strict (`deny_unknown_fields` everywhere) and every error names
//! the file, the line and the key. Semantic checks (duplicate names, a topic whose declared
//! type is not the type that topic carries, an unknown machine) run after parsing.
//!
//! ```
//! let text = r#"
//! [graph]
//! name = "demo"
//! clock = "lockstep"
//!
//! [topics]
//! sensors = { transport = "iceoryx2", type = "SensorSample" }
//!
//! [[process]]
//! name = "arena"
//! kind = "arena"
//! "#;
//! let g = graph::Graph::parse(text, "demo.toml").unwrap();
//! assert_eq!(g.processes[0].bin_name(), "lcsbot-arena");
//! let bad = text.replace("SensorSample", "TileReport");
//! let err = graph::Graph::parse(&bad, "demo.toml").unwrap_err().to_string();
//! assert!(err.contains("demo.toml:7") && err.contains("sensors"), "{err}");
//! ```
//!
//! # Layout
//! - [`Graph`] and its sections: [`GraphSection`], [`TopicSpec`], [`ProcessSpec`].
//! - [`GraphError`]: every way a graph file can be wrong, with its place.
//! - [`SerialSection`] (`[process.serial]`, as written) and [`SerialSettings`] (checked, with
//!   each kind's defaults): the ports, baud rates and timeouts of the `serial` back-ends.
#![deny(missing_docs)]

pub mod access;
mod serial;
pub use access::{AccessSection, RoleSpec};
pub use serial::{SerialSection, SerialSettings};

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A graph file that failed to load, with the place at fault.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, wrong type, missing key).
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A semantic error at a known place.
    #[error("{file}:{line}: {key}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The key at fault (dotted path).
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// How services read time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// Simulated time advances with the wall clock.
    Realtime,
    /// Simulated time advances `speed` times faster than the wall clock.
    Speed,
    /// Each tick waits for every participant's answer: as fast as possible, deterministic.
    Lockstep,
    /// Hardware: the monotonic clock.
    Monotonic,
}

/// Which transport carries a topic: the bus's own enum (`bus::Transport` is the same type),
/// so a graph's `[topics]` and its `[bus]` section name transports alike. `in-process` is
/// refused here: a graph's topics cross processes.
pub use msgs::topics::Transport;

/// What a process does (and the default binary that does it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProcessKind {
    /// Sensor acquisition.
    Sensors,
    /// The power-supply tile monitor.
    TileMonitor,
    /// The learner.
    Learner,
    /// The motor driver.
    MotorDriver,
    /// The arena simulation.
    Arena,
    /// The iceoryx2 ↔ zenoh bridge.
    Bridge,
}

impl ProcessKind {
    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            ProcessKind::Sensors => "sensors",
            ProcessKind::TileMonitor => "tile-monitor",
            ProcessKind::Learner => "learner",
            ProcessKind::MotorDriver => "motor-driver",
            ProcessKind::Arena => "arena",
            ProcessKind::Bridge => "bridge",
        }
    }
}

/// Which back-end of its kind a process runs (`backend = "..."`; each kind offers some,
/// [`ProcessKind::backends`]). An unknown name is a parse error at its place; a name its kind
/// does not offer is refused by the graph's check, so a service dispatches on this enum with
/// no fallback (`service::dispatch`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The simulated rig (the default).
    #[default]
    Sim,
    /// The hardware over serial lines (`[process.serial]`).
    Serial,
    /// A recording played back (`params = { recording = "FILE.mcap" }`).
    Replay,
}

impl Backend {
    /// The name written in a graph file.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Serial => "serial",
            Backend::Replay => "replay",
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl ProcessKind {
    /// The back-ends this kind of process offers.
    pub fn backends(self) -> &'static [Backend] {
        match self {
            ProcessKind::Sensors | ProcessKind::TileMonitor => &[Backend::Sim, Backend::Serial, Backend::Replay],
            ProcessKind::MotorDriver => &[Backend::Sim, Backend::Serial],
            ProcessKind::Learner | ProcessKind::Arena | ProcessKind::Bridge => &[Backend::Sim],
        }
    }
}

/// When the launcher restarts a process that exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Never: a failure fails the graph.
    #[default]
    Never,
    /// When it exits with a failure (non-zero code or a signal), up to `max_restarts` times.
    OnFailure,
}

/// The `[graph]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSection {
    /// Name of the graph (used in run folder names).
    pub name: String,
    /// Robot name: topics live under `lcsbot/<robot>/`.
    #[serde(default = "default_robot")]
    pub robot: String,
    /// Machines this graph spans; each `lcsbot run` starts the processes of one of them.
    #[serde(default = "default_machines")]
    pub machines: Vec<String>,
    /// Clock mode.
    #[serde(default = "default_clock")]
    pub clock: ClockMode,
    /// Speed factor for [`ClockMode::Speed`].
    #[serde(default = "default_speed")]
    pub speed: f64,
    /// Run seed, handed to every process.
    #[serde(default)]
    pub seed: u64,
    /// iceoryx2 prefix for this graph's services (isolates concurrent graphs).
    #[serde(default)]
    pub iceoryx2_prefix: Option<String>,
}

fn default_robot() -> String {
    "r1".into()
}
fn default_machines() -> Vec<String> {
    vec!["local".into()]
}
fn default_clock() -> ClockMode {
    ClockMode::Lockstep
}
fn default_speed() -> f64 {
    1.0
}

/// One entry of `[topics]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopicSpec {
    /// Transport (spanned: a refused one is reported at its place).
    pub transport: toml::Spanned<Transport>,
    /// Declared payload type (short, e.g. `SensorSample`, or full, `lcsbot::SensorSample`);
    /// checked against the type the topic carries.
    #[serde(rename = "type", default)]
    pub ty: Option<toml::Spanned<String>>,
}

/// One `[[process]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// Unique name (log prefix, participant id).
    pub name: toml::Spanned<String>,
    /// What it does.
    pub kind: ProcessKind,
    /// Binary to start (default `lcsbot-<kind>`), found beside the launcher.
    #[serde(default)]
    pub bin: Option<String>,
    /// Machine it belongs to (default: the first of `graph.machines`).
    #[serde(default)]
    pub machine: Option<toml::Spanned<String>>,
    /// Back-end (per kind, [`ProcessKind::backends`]; default `sim`).
    #[serde(default)]
    pub backend: Backend,
    /// Restart policy.
    #[serde(default)]
    pub restart: RestartPolicy,
    /// Restarts allowed under [`RestartPolicy::OnFailure`].
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// Extra command-line arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Kind-specific parameters, validated by the process's own typed config.
    #[serde(default)]
    pub params: toml::Table,
    /// `[process.serial]`: ports, baud rate and timeouts of the `serial` back-end (required
    /// by it, refused by the others).
    #[serde(default)]
    pub serial: Option<SerialSection>,
}

fn default_max_restarts() -> u32 {
    3
}

impl ProcessSpec {
    /// The binary's file name.
    pub fn bin_name(&self) -> String {
        self.bin.clone().unwrap_or_else(|| format!("lcsbot-{}", self.kind.name()))
    }

    /// The checked settings of the `serial` back-end, with the kind's defaults for what the
    /// graph leaves out; `None` unless `backend = "serial"` (a parsed graph has checked them).
    pub fn serial_settings(&self) -> Option<SerialSettings> {
        (self.backend == Backend::Serial).then(|| SerialSettings::resolve(self.kind, self.serial.as_ref()))
    }
}

/// A parsed and checked graph file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Graph {
    /// `[graph]`.
    pub graph: GraphSection,
    /// `[bus]`: transport settings (zenoh endpoints, lease, TLS, auth), read by the bus.
    #[serde(default)]
    pub bus: toml::Table,
    /// `[run]`: which experiment the rig runs, read by the learner and the simulated
    /// services (the launcher checks it against the experiments before starting any
    /// process).
    #[serde(default)]
    pub run: RunSection,
    /// `[topics]`: transport per topic (topics not listed use iceoryx2).
    #[serde(default)]
    pub topics: BTreeMap<String, TopicSpec>,
    /// `[[process]]`.
    #[serde(rename = "process", default)]
    pub processes: Vec<ProcessSpec>,
    /// `[machine.NAME]`: per-machine overlays of `[bus]` and `[topics]` (a graph that spans
    /// machines says, for example, that the robot listens and the PC connects, or that a topic
    /// is shared memory on the robot and zenoh on the learner's machine).
    #[serde(default)]
    pub machine: BTreeMap<String, MachineSection>,
    /// `[access]`: which role publishes and which subscribes each topic on the zenoh links
    /// (none: zenoh's links carry every topic both ways, as before).
    #[serde(default)]
    pub access: Option<AccessSection>,
    /// The file's name and text, for placing later checks' errors ([`Graph::place`]).
    #[serde(skip)]
    source: Source,
}

/// Where a parsed graph came from.
#[derive(Debug, Clone, PartialEq, Default)]
struct Source {
    file: String,
    text: String,
}

/// The `[run]` section: which experiment the rig runs. Its keys are checked when the graph
/// is parsed (an unknown key is an error at its line); what they name (the experiment, the
/// `set` keys and values) is checked against the experiments by the launcher before any
/// process starts (`service::lockstep::RunSpec::from_graph`), with [`Graph::place`] giving
/// each error its line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunSection {
    /// An arena experiment preset (`lcsbot lab list`), e.g. `xtcs-two`.
    pub experiment: toml::Spanned<String>,
    /// Number of trials (default: the preset's).
    pub trials: Option<usize>,
    /// Teleport the robot home instead of the wander (default: the preset's, i.e. wander).
    pub teleport_home: Option<bool>,
    /// Parameter overrides as in `lcsbot lab run --set K=V`.
    pub set: Vec<toml::Spanned<String>>,
    /// How long (wall clock) a lockstep wait lasts before a silent participant is skipped.
    pub lockstep_timeout_ms: u64,
    /// Checkpoint the learner's population every this many trials (0 = never).
    pub checkpoint_every: usize,
    /// Lockstep graphs: every participant checkpoints its whole state at the same trial
    /// boundaries (`checkpoint_every`), and when any of them dies the launcher restarts them
    /// all from the last complete checkpoint (`service::checkpoint`). Off by default: a
    /// failed process is restarted alone by its own policy.
    pub group_recovery: bool,
}

impl Default for RunSection {
    fn default() -> Self {
        Self {
            experiment: toml::Spanned::new(0..0, "xtcs-two".into()),
            trials: None,
            teleport_home: None,
            set: Vec::new(),
            lockstep_timeout_ms: 1000,
            checkpoint_every: 1,
            group_recovery: false,
        }
    }
}

/// One `[machine.NAME]` overlay.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSection {
    /// Merged over `[bus]` (tables merge key by key; other values replace).
    #[serde(default)]
    pub bus: toml::Table,
    /// Replaces the transport of the topics it names.
    #[serde(default)]
    pub topics: BTreeMap<String, TopicSpec>,
}

/// Merges `over` into `base`: tables recursively, everything else replaced.
pub fn merge_tables(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The graph file being checked: its name and text, to place an error at a line.
struct Place<'a> {
    text: &'a str,
    file: &'a str,
}

impl Place<'_> {
    /// The error of the value at `span`, naming its key.
    fn invalid(&self, span: Range<usize>, key: String, message: String) -> GraphError {
        GraphError::Invalid { file: self.file.to_string(), line: line_of(self.text, span), key, message }
    }

    /// Where `needle` is first written (the start of the file when it is not).
    fn first_line(&self, needle: &str) -> Range<usize> {
        self.text.find(needle).map(|i| i..i).unwrap_or(0..0)
    }
}

fn line_of(text: &str, span: Range<usize>) -> usize {
    text[..span.start.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

/// Where `key = ...` is written in the table `[table]` of `text` (the table's header when the
/// key is not written on a line of its own there, the start of the file when neither is).
///
/// The `[graph]` keys are plain values, without spans; a search for the key's name alone
/// would find it first in a value or another key (`robot` in `machines = ["robot"]`).
fn key_span(text: &str, table: &str, key: &str) -> Range<usize> {
    let (mut in_table, mut header, mut at) = (false, None, 0);
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            in_table = t.trim_start_matches('[').trim_end_matches(']').trim() == table;
            if in_table && header.is_none() {
                header = Some(at..at);
            }
        } else if in_table {
            if let Some(rest) = t.strip_prefix(key) {
                if rest.trim_start().starts_with('=') {
                    return at..at;
                }
            }
        }
        at += line.len();
    }
    header.unwrap_or(0..0)
}

/// A TOML error of graph text as a [`GraphError::Parse`] at its line and column, naming the
/// key where the message names only a type.
fn parse_error(text: &str, file: &str, e: &toml::de::Error) -> GraphError {
    let (line, column) = e
        .span()
        .map(|s| {
            let line = line_of(text, s.clone());
            let line_start = text[..s.start.min(text.len())].rfind('\n').map(|i| i + 1).unwrap_or(0);
            (line, s.start - line_start + 1)
        })
        .unwrap_or((0, 0));
    let mut message = e.message().to_string();
    // A wrong-typed value's message names the type, not the key: take the key from
    // the line (`key = value`, the error's column in the value).
    if let Some(src) = line.checked_sub(1).and_then(|l| text.lines().nth(l)) {
        let key = src.get(..column.saturating_sub(1)).and_then(|head| head.split_once('=')).map(|(k, _)| k.trim());
        if let Some(key) = key.filter(|k| !k.is_empty() && !message.contains(*k)) {
            message = format!("{key}: {message}");
        }
    }
    GraphError::Parse { file: file.to_string(), line, column, message }
}

impl Graph {
    /// Reads and checks a graph file.
    pub fn load(path: &Path) -> Result<Graph, GraphError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| GraphError::Read { file: file.clone(), source })?;
        Graph::parse(&text, &file)
    }

    /// Parses and checks graph text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Graph, GraphError> {
        let g: Graph = toml::from_str(text).map_err(|e| parse_error(text, file, &e))?;
        g.check(text, file)?;
        Ok(Graph { source: Source { file: file.to_string(), text: text.to_string() }, ..g })
    }

    /// The directory of the graph file (files a graph names by a relative path, such as its
    /// credentials, are read from there); `None` for graph text parsed without a file.
    pub fn dir(&self) -> Option<&Path> {
        let file = Path::new(&self.source.file);
        file.parent().filter(|_| file.is_file())
    }

    /// The files the bus sections name by a relative path (zenoh's credentials dictionary and
    /// TLS files, of `[bus]` and every machine's overlay), relative to the graph file: they
    /// are read from beside it, so a copy of the graph takes them along.
    pub fn relative_files(&self) -> Vec<PathBuf> {
        const KEYS: [(&str, &str); 6] = [
            ("auth", "dictionary_file"),
            ("tls", "root_ca_certificate"),
            ("tls", "listen_private_key"),
            ("tls", "listen_certificate"),
            ("tls", "connect_private_key"),
            ("tls", "connect_certificate"),
        ];
        let buses = std::iter::once(&self.bus).chain(self.machine.values().map(|m| &m.bus));
        let mut files: Vec<PathBuf> = buses
            .filter_map(|b| b.get("zenoh").and_then(|z| z.as_table()))
            .flat_map(|z| {
                KEYS.iter().filter_map(move |(t, k)| z.get(*t).and_then(|t| t.get(*k)).and_then(|v| v.as_str()))
            })
            .map(PathBuf::from)
            .filter(|p| !p.as_os_str().is_empty() && p.is_relative())
            .collect();
        files.sort();
        files.dedup();
        files
    }

    /// `file:line` of a span of the parsed text (a value's [`toml::Spanned::span`]); a span
    /// of nothing written (a default) places the `[run]` header, or the file's first line.
    pub fn place(&self, span: Range<usize>) -> String {
        let span = if span.is_empty() && span.start == 0 { key_span(&self.source.text, "run", "") } else { span };
        format!("{}:{}", self.source.file, line_of(&self.source.text, span))
    }

    /// Deserializes the file's `[bus]` and every `[machine.NAME.bus]` overlay as `T` from the
    /// text itself, so that a bad key or value there is a [`GraphError::Parse`] at its
    /// file:line:column like any other. `T` is the bus's configuration (`bus::BusConfig`, which
    /// this crate does not depend on); it must accept a partial section, as an overlay is one.
    pub fn check_bus<T: serde::de::DeserializeOwned>(&self) -> Result<(), GraphError> {
        #[derive(Deserialize)]
        #[serde(bound = "T: serde::de::DeserializeOwned")]
        #[expect(dead_code, reason = "deserialized to be checked, never read")]
        struct Machine<T> {
            bus: Option<T>,
        }
        #[derive(Deserialize)]
        #[serde(bound = "T: serde::de::DeserializeOwned")]
        #[expect(dead_code, reason = "deserialized to be checked, never read")]
        struct File<T> {
            bus: Option<T>,
            #[serde(default)]
            machine: BTreeMap<String, Machine<T>>,
        }
        let Source { file, text } = &self.source;
        toml::from_str::<File<T>>(text).map(|_| ()).map_err(|e| parse_error(text, file, &e))
    }

    fn check(&self, text: &str, file: &str) -> Result<(), GraphError> {
        let at = Place { text, file };
        self.check_graph_table(&at)?;
        self.check_machines(&at)?;
        self.check_topics(&at)?;
        self.check_processes(&at)?;
        self.check_access(&at)
    }

    /// `[access]` (see [`access`]): known topics, a publisher for every topic subscribed to
    /// by name, a role for every machine with zenoh endpoints that authenticates as it does,
    /// bridges that forward only what the roles publish.
    fn check_access(&self, at: &Place<'_>) -> Result<(), GraphError> {
        let Some(access) = &self.access else { return Ok(()) };
        for m in &self.graph.machines {
            let zenoh = self.bus_on(m).get("zenoh").and_then(|z| z.as_table()).cloned().unwrap_or_default();
            let has = |k: &str| zenoh.get(k).and_then(|v| v.as_array()).is_some_and(|a| !a.is_empty());
            if (has("listen") || has("connect")) && !access.role.contains_key(m) {
                return Err(at.invalid(
                    at.first_line("[access"),
                    "access.role".into(),
                    format!("machine {m} has zenoh endpoints but no [access.role.{m}]: its links would carry nothing"),
                ));
            }
        }
        for (name, role) in &access.role {
            self.check_role(at, access, name, role)?;
        }
        for p in self.processes.iter().filter(|p| p.kind == ProcessKind::Bridge) {
            self.check_bridge_access(at, access, p)?;
        }
        Ok(())
    }

    fn check_role(
        &self,
        at: &Place<'_>,
        access: &AccessSection,
        name: &str,
        role: &RoleSpec,
    ) -> Result<(), GraphError> {
        let key = |what: &str| format!("access.role.{name}.{what}");
        let header = at.first_line(&format!("[access.role.{name}]"));
        let named = |v: &Option<String>| v.as_deref().is_some_and(|s| !s.is_empty());
        if !named(&role.user) && !named(&role.cert_common_name) {
            return Err(at.invalid(
                header,
                format!("access.role.{name}"),
                "names neither a user nor a cert_common_name: its peers could not be told apart".into(),
            ));
        }
        for (list, patterns, what) in [(&role.publish, false, "publish"), (&role.subscribe, true, "subscribe")] {
            for t in list {
                if let Some(fault) = access::topic_fault(t.get_ref(), patterns) {
                    return Err(at.invalid(t.span(), key(what), format!("{:?}: {fault}", t.get_ref())));
                }
            }
        }
        for t in role.subscribe.iter().filter(|t| !access::is_pattern(t.get_ref())) {
            if !access.role.values().any(|r| r.publishes(t.get_ref())) {
                return Err(at.invalid(t.span(), key("subscribe"), format!("{:?}: no role publishes it", t.get_ref())));
            }
        }
        let (Some(user), true) = (&role.user, self.graph.machines.contains(&name.to_string())) else { return Ok(()) };
        let bus = self.bus_on(name);
        let auth_user =
            bus.get("zenoh").and_then(|z| z.get("auth")).and_then(|a| a.get("user")).and_then(|u| u.as_str());
        if auth_user != Some(user.as_str()) {
            return Err(at.invalid(
                key_span(at.text, &format!("access.role.{name}"), "user"),
                key("user"),
                format!(
                    "{user:?}, but machine {name} authenticates as {} ([machine.{name}.bus.zenoh.auth] user)",
                    auth_user.map(|u| format!("{u:?}")).unwrap_or_else(|| "nobody".into())
                ),
            ));
        }
        Ok(())
    }

    /// A bridge forwards out to zenoh only topics its machine's role publishes, and in only
    /// topics another role publishes (else zenoh's rules would drop them on the link).
    fn check_bridge_access(&self, at: &Place<'_>, access: &AccessSection, p: &ProcessSpec) -> Result<(), GraphError> {
        let m = self.machine_of(p);
        let name = p.name.get_ref();
        let list = |k: &str| -> Vec<String> {
            p.params
                .get(k)
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(|t| t.as_str().map(str::to_string)).collect())
                .unwrap_or_default()
        };
        let own = access.role.get(m);
        for t in list("out") {
            if !own.is_some_and(|r| r.publishes(&t)) {
                return Err(at.invalid(
                    p.name.span(),
                    format!("process '{name}'.params.out"),
                    format!("forwards {t:?} out to zenoh, which the role of its machine {m} does not publish ([access.role.{m}])"),
                ));
            }
        }
        for t in list("in") {
            if !access.role.iter().any(|(r, spec)| r != m && spec.publishes(&t)) {
                return Err(at.invalid(
                    p.name.span(),
                    format!("process '{name}'.params.in"),
                    format!("forwards {t:?} in from zenoh, which no other role publishes"),
                ));
            }
        }
        Ok(())
    }

    /// `[graph]`: at least one machine, a positive speed, a robot name fit for a prefix.
    fn check_graph_table(&self, at: &Place<'_>) -> Result<(), GraphError> {
        let graph_key = |key: &str| key_span(at.text, "graph", key);
        if self.graph.machines.is_empty() {
            return Err(at.invalid(graph_key("machines"), "graph.machines".into(), "at least one machine".into()));
        }
        if !(self.graph.speed.is_finite() && self.graph.speed > 0.0) {
            return Err(at.invalid(
                graph_key("speed"),
                "graph.speed".into(),
                format!("{} must be a positive number", self.graph.speed),
            ));
        }
        let robot = &self.graph.robot;
        if robot.is_empty() || !robot.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(at.invalid(
                graph_key("robot"),
                "graph.robot".into(),
                format!("'{robot}': a non-empty name of ASCII letters, digits, '-' and '_' only"),
            ));
        }
        Ok(())
    }

    /// Every `[machine.NAME]` names one of `graph.machines`.
    fn check_machines(&self, at: &Place<'_>) -> Result<(), GraphError> {
        for m in self.machine.keys() {
            if !self.graph.machines.contains(m) {
                return Err(at.invalid(
                    at.first_line(&format!("[machine.{m}")),
                    format!("machine.{m}"),
                    format!("'{m}' is not one of graph.machines ({})", self.graph.machines.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// Every topic (of `[topics]` and of the machines' overlays) is a known one, crosses
    /// processes, and carries the type it says.
    fn check_topics(&self, at: &Place<'_>) -> Result<(), GraphError> {
        let all_topics = self.topics.iter().chain(self.machine.values().flat_map(|m| m.topics.iter()));
        for (topic, spec) in all_topics {
            let Some(carried) = msgs::topics::type_of(topic) else {
                let valid: Vec<&str> = msgs::topics::ALL.iter().map(|(t, _)| *t).collect();
                return Err(at.invalid(
                    at.first_line(topic),
                    format!("topics.{topic}"),
                    format!("unknown topic; valid: {}", valid.join(", ")),
                ));
            };
            if spec.transport.get_ref() == &Transport::InProcess {
                return Err(at.invalid(
                    spec.transport.span(),
                    format!("topics.{topic}.transport"),
                    "'in-process' carries a topic only inside one process; a graph's topics cross processes (valid: iceoryx2, zenoh, both)".into(),
                ));
            }
            if let Some(ty) = &spec.ty {
                let short = carried.rsplit("::").next().unwrap_or(carried);
                if ty.get_ref() != carried && ty.get_ref() != short {
                    return Err(at.invalid(
                        ty.span(),
                        format!("topics.{topic}.type"),
                        format!("topic '{topic}' carries {short}, not {}", ty.get_ref()),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every process: a unique name without spaces, a known machine, a back-end of its
    /// kind, and a `[process.serial]` that fits it.
    fn check_processes(&self, at: &Place<'_>) -> Result<(), GraphError> {
        let mut seen: BTreeMap<&str, ()> = BTreeMap::new();
        for p in &self.processes {
            let name = p.name.get_ref();
            if name.is_empty() || name.contains(char::is_whitespace) {
                return Err(at.invalid(p.name.span(), "process.name".into(), "a non-empty name without spaces".into()));
            }
            if seen.insert(name, ()).is_some() {
                return Err(at.invalid(
                    p.name.span(),
                    "process.name".into(),
                    format!("duplicate process name '{name}'"),
                ));
            }
            if let Some(m) = &p.machine {
                if !self.graph.machines.contains(m.get_ref()) {
                    return Err(at.invalid(
                        m.span(),
                        format!("process '{name}'.machine"),
                        format!("'{}' is not one of graph.machines ({})", m.get_ref(), self.graph.machines.join(", ")),
                    ));
                }
            }
            let backends = p.kind.backends();
            if !backends.contains(&p.backend) {
                let valid: Vec<&str> = backends.iter().map(|b| b.name()).collect();
                return Err(at.invalid(
                    p.name.span(),
                    format!("process '{name}'.backend"),
                    format!("'{}' is not a back-end of {} (valid: {})", p.backend, p.kind.name(), valid.join(", ")),
                ));
            }
            serial::check(p, self.graph.clock, &|span, key, message| {
                at.invalid(span, format!("process '{name}'.{key}"), message)
            })?;
        }
        Ok(())
    }

    /// The machine a process belongs to.
    pub fn machine_of<'a>(&'a self, p: &'a ProcessSpec) -> &'a str {
        p.machine.as_ref().map(|m| m.get_ref().as_str()).unwrap_or(self.graph.machines[0].as_str())
    }

    /// The transport of a topic on a machine (its overlay first, then `[topics]`; iceoryx2
    /// unless the graph says otherwise).
    pub fn transport(&self, machine: &str, topic: &str) -> Transport {
        self.machine
            .get(machine)
            .and_then(|m| m.topics.get(topic))
            .or_else(|| self.topics.get(topic))
            .map(|t| *t.transport.get_ref())
            .unwrap_or(Transport::Iceoryx2)
    }

    /// Every topic given a transport, for `machine`, with its transport.
    pub fn topics_on(&self, machine: &str) -> BTreeMap<String, Transport> {
        let mut out: BTreeMap<String, Transport> =
            self.topics.iter().map(|(k, v)| (k.clone(), *v.transport.get_ref())).collect();
        if let Some(m) = self.machine.get(machine) {
            out.extend(m.topics.iter().map(|(k, v)| (k.clone(), *v.transport.get_ref())));
        }
        out
    }

    /// The iceoryx2 prefix of `machine`'s processes: `graph.iceoryx2_prefix`, or `base` (the
    /// bus's own, from `[bus.iceoryx2]` or its default) when the graph sets none, and on a
    /// graph over several machines the machine's name and `_` after it: each machine has its
    /// own shared memory (on one test host the two "machines" must not see each other's
    /// iceoryx2 services: only the bridges connect them, over zenoh). The one home of this
    /// rule: the services' bus and the launcher's clean-up both read it.
    pub fn iceoryx2_prefix_on(&self, machine: &str, base: &str) -> String {
        let prefix = self.graph.iceoryx2_prefix.as_deref().unwrap_or(base);
        if self.graph.machines.len() > 1 {
            format!("{prefix}{machine}_")
        } else {
            prefix.to_string()
        }
    }

    /// `[bus]` with the machine's overlay merged in.
    pub fn bus_on(&self, machine: &str) -> toml::Table {
        let mut b = self.bus.clone();
        if let Some(m) = self.machine.get(machine) {
            merge_tables(&mut b, &m.bus);
        }
        b
    }

    /// The processes to start on `machine`.
    pub fn processes_on<'a>(&'a self, machine: &'a str) -> impl Iterator<Item = &'a ProcessSpec> + 'a {
        self.processes.iter().filter(move |p| self.machine_of(p) == machine)
    }

    /// The process with this name.
    pub fn process(&self, name: &str) -> Option<&ProcessSpec> {
        self.processes.iter().find(|p| p.name.get_ref() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[graph]
name = "t"
machines = ["robot", "pc"]

[topics]
tile = { transport = "zenoh", type = "lcsbot::TileReport" }

[[process]]
name = "tiles"
kind = "tile-monitor"
machine = "pc"
restart = "on-failure"

[[process]]
name = "learner"
kind = "learner"
"#;

    #[test]
    fn good_graph_parses_with_defaults() {
        let g = Graph::parse(GOOD, "g.toml").unwrap();
        assert_eq!(g.graph.clock, ClockMode::Lockstep);
        assert_eq!(g.transport("robot", "tile"), Transport::Zenoh);
        assert_eq!(g.transport("robot", "sensors"), Transport::Iceoryx2);
        assert_eq!(g.processes_on("pc").count(), 1);
        assert_eq!(g.machine_of(g.process("learner").unwrap()), "robot");
        assert_eq!(g.process("tiles").unwrap().max_restarts, 3);
    }

    fn err(text: &str) -> String {
        Graph::parse(text, "g.toml").unwrap_err().to_string()
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = err(&GOOD.replace("restart = \"on-failure\"", "restart = \"on-failure\"\nbogus = 1"));
        assert!(e.starts_with("g.toml:14:") && e.contains("bogus"), "{e}");
    }

    #[test]
    fn semantic_errors_name_line_and_key() {
        let e = err(&GOOD.replace("lcsbot::TileReport", "SensorSample"));
        assert!(e.starts_with("g.toml:7: topics.tile.type") && e.contains("carries TileReport"), "{e}");
        let e = err(&GOOD.replace("name = \"learner\"", "name = \"tiles\""));
        assert!(e.starts_with("g.toml:16:") && e.contains("duplicate"), "{e}");
        let e = err(&GOOD.replace("machine = \"pc\"", "machine = \"moon\""));
        assert!(e.starts_with("g.toml:12:") && e.contains("moon"), "{e}");
        let e = err(&GOOD.replace("transport = \"zenoh\"", "transport = \"in-process\""));
        assert!(e.starts_with("g.toml:7: topics.tile.transport") && e.contains("in-process"), "{e}");
        let e = err(&GOOD.replace("tile = {", "tiles = {"));
        assert!(e.contains("topics.tiles") && e.contains("unknown topic"), "{e}");
        let e = err(&GOOD.replace("kind = \"learner\"", "kind = \"learner\"\nbackend = \"serial\""));
        assert!(e.contains("backend") && e.contains("serial"), "{e}");
        let e = err(&GOOD.replace("kind = \"learner\"", "kind = \"teacher\""));
        assert!(e.starts_with("g.toml:") && e.contains("teacher"), "{e}");
    }

    /// GOOD with `lines` added at the end of `[graph]` (after line 4, `machines = ...`).
    fn with_graph_keys(lines: &str) -> String {
        GOOD.replacen("machines = [\"robot\", \"pc\"]\n", &format!("machines = [\"robot\", \"pc\"]\n{lines}\n"), 1)
    }

    #[test]
    fn empty_machines_is_an_error_at_its_line() {
        let e = err(&GOOD.replace("machines = [\"robot\", \"pc\"]", "machines = []"));
        assert!(e.starts_with("g.toml:4: graph.machines: "), "{e}");
        // Absent, the default is one machine.
        let g = Graph::parse(
            &GOOD.replace("machines = [\"robot\", \"pc\"]", "").replace("machine = \"pc\"\n", ""),
            "g.toml",
        )
        .unwrap();
        assert_eq!(g.graph.machines, ["local"]);
    }

    #[test]
    fn speed_must_be_a_positive_finite_number() {
        for bad in ["0.0", "-1.5", "nan", "inf", "-inf"] {
            // The graph's name mentions "speed" first: the error must still point at the key.
            let text = with_graph_keys(&format!("clock = \"speed\"\nspeed = {bad}"))
                .replace("name = \"t\"", "name = \"speed-trial\"");
            let e = err(&text);
            assert!(e.starts_with("g.toml:6: graph.speed: "), "speed = {bad}: {e}");
            assert!(e.contains("positive"), "{e}");
        }
        let g = Graph::parse(&with_graph_keys("clock = \"speed\"\nspeed = 4.0"), "g.toml").unwrap();
        assert_eq!((g.graph.clock, g.graph.speed), (ClockMode::Speed, 4.0));
        // An integer reads as a number too: 0 is refused, 2 is 2.0.
        let e = err(&with_graph_keys("speed = 0"));
        assert!(e.starts_with("g.toml:5: graph.speed: 0 must be a positive number"), "{e}");
        assert_eq!(Graph::parse(&with_graph_keys("speed = 2"), "g.toml").unwrap().graph.speed, 2.0);
        // A string is a schema error naming its place.
        let e = err(&with_graph_keys("speed = \"fast\""));
        assert!(e.starts_with("g.toml:5:9: speed: invalid type"), "{e}");
    }

    #[test]
    fn robot_names_are_topic_safe() {
        // Topics live under lcsbot/<robot>/, so no '/', no spaces, no key-expression wildcards.
        for bad in ["", "r 1", "r/1", "r*", "$r", "r#1", "rö"] {
            // `machines` (line 4) holds the word "robot" first: the error must point at line 5.
            let e = err(&with_graph_keys(&format!("robot = \"{bad}\"")));
            assert!(e.starts_with("g.toml:5: graph.robot: "), "robot = {bad:?}: {e}");
        }
        for good in ["r1", "lab-bot_2"] {
            let g = Graph::parse(&with_graph_keys(&format!("robot = \"{good}\"")), "g.toml").unwrap();
            assert_eq!(g.graph.robot, good);
        }
    }

    #[test]
    fn process_names_are_non_empty_and_unspaced() {
        for bad in ["", " ", "my learner", "learner\\t"] {
            let e = err(&GOOD.replace("name = \"learner\"", &format!("name = \"{bad}\"")));
            assert!(e.starts_with("g.toml:16: process.name: "), "name = {bad:?}: {e}");
            assert!(e.contains("without spaces"), "{e}");
        }
    }

    #[test]
    fn machine_overlays_merge_over_the_graph() {
        let text = format!(
            "{GOOD}\n[bus.zenoh]\nlease_ms = 1000\nlisten = [\"tcp/127.0.0.1:7447\"]\n\n[machine.pc.bus.zenoh]\nlisten = []\nconnect = [\"tcp/127.0.0.1:7447\"]\n\n[machine.pc.topics]\nsensors = {{ transport = \"zenoh\" }}\n"
        );
        let g = Graph::parse(&text, "g.toml").unwrap();
        assert_eq!(g.transport("pc", "sensors"), Transport::Zenoh);
        assert_eq!(g.transport("robot", "sensors"), Transport::Iceoryx2);
        let pc = g.bus_on("pc");
        let z = pc["zenoh"].as_table().unwrap();
        assert_eq!(z["lease_ms"].as_integer(), Some(1000));
        assert!(z["listen"].as_array().unwrap().is_empty());
        assert_eq!(z["connect"].as_array().unwrap().len(), 1);
        let bad = text.replace("[machine.pc.topics]", "[machine.mars.topics]");
        let e = Graph::parse(&bad, "g.toml").unwrap_err().to_string();
        assert!(e.contains("machine.mars"), "{e}");
    }

    #[test]
    fn syntax_error_has_position() {
        let e = err("[graph\nname = 1");
        assert!(e.starts_with("g.toml:1:"), "{e}");
    }
}
