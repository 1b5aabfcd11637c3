//! Recordings of a live lcsbot graph, their replay, and the topic tools.
//!
//! A recording is an [MCAP](https://mcap.dev) file, the standard robotics log container (the
//! `mcap` command-line tool, its Python reader and log viewers open it):
//!
//! - one **channel** per topic, named by the topic relative to the robot (`sensors`,
//!   `clock/ack/learner`, ...), with message encoding [`MESSAGE_ENCODING`] (`postcard`: the
//!   bytes `msgs::encode` gives, the same as on zenoh);
//! - one **schema** per payload type, named by its type name (`lcsbot::SensorSample`), of
//!   encoding [`SCHEMA_ENCODING`], whose data is a one-line description (the layout itself is
//!   `common/runtime/msgs`, versioned by `msgs::PROTOCOL_VERSION`);
//! - each message's `log_time` is when the recorder received it (wall clock, ns since the
//!   Unix epoch), `publish_time` the message header's stamp (the graph's clock), `sequence`
//!   the header's sequence number (low 32 bits);
//! - one **metadata** record named [`METADATA_NAME`] with the graph file's text and path,
//!   the machine recorded on, the robot, `protocol_version` and the lcsbot version;
//! - beside them, unless left out, the **view channels** (`/view/scene`, `/view/ldr`, ...;
//!   [`view`]) in encodings Foxglove decodes, and a metadata record [`VIEW_METADATA_NAME`];
//! - zstd-compressed chunks, message and chunk indexes, a summary with statistics.
//!
//! ```
//! use msgs::{Header, SensorSample};
//! let dir = std::env::temp_dir().join(format!("rec-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("a.mcap");
//! let info = rec::RecordingInfo { graph_text: "[graph]\nname = \"g\"\n".into(), graph_file: "g.toml".into(),
//!     machine: "local".into(), robot: "r1".into() };
//! let mut w = rec::record::McapSink::create(&path, &info, &[("sensors".into(), "lcsbot::SensorSample")]).unwrap();
//! let s = SensorSample { header: Header::new(0, 50_000_000), ldr_ohm: [1.0, 2.0, 3.0], ..Default::default() };
//! w.write(0, &s, 1).unwrap();
//! w.finish().unwrap();
//! let r = rec::recording::Recording::open(&path).unwrap();
//! assert_eq!(r.metadata()["protocol_version"], msgs::PROTOCOL_VERSION.to_string());
//! assert_eq!(r.messages::<SensorSample>("sensors").unwrap(), vec![s]);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
//!
//! # Layout
//! - [`live`]: the topics of a graph on a machine, and type-erased subscribers to them.
//! - [`record`]: `lcsbot record` ([`record::record`]) and the MCAP writer ([`record::McapSink`]).
//! - [`recording`]: reading a recording back, checked ([`recording::Recording`]).
//! - [`replay`]: what the `replay` back-ends of the sensors and tile-monitor services share
//!   (their parameters, pacing).
//! - [`tools`]: `lcsbot topic list | echo | hz`.
//! - [`view`]: the view channels Foxglove decodes (scene, transforms, logs, plottable
//!   channels), made from the wire messages.
//! - [`export`]: `lcsbot export-view`, the view channels added to an older recording.
//! - [`serve`]: `lcsbot view`, the view channels of a running graph over Foxglove's
//!   WebSocket protocol.
#![deny(missing_docs)]

pub mod export;
pub mod live;
pub mod record;
pub mod recording;
pub mod replay;
pub mod serve;
pub mod tools;
pub mod view;

/// Writes one line per topic or channel, `name  N`, the names padded to the longest: the
/// table `lcsbot record`, `export-view` and `view` print when they end.
pub fn write_counts<'a>(
    out: &mut dyn std::io::Write,
    counts: impl IntoIterator<Item = (&'a String, &'a u64)> + Clone,
) -> std::io::Result<()> {
    let w = counts.clone().into_iter().map(|(t, _)| t.len()).max().unwrap_or(5);
    for (t, n) in counts {
        writeln!(out, "{t:w$}  {n}")?;
    }
    out.flush()
}

/// The message encoding of every channel: postcard, as `msgs::encode` writes it.
pub const MESSAGE_ENCODING: &str = "postcard";
/// The encoding named by every schema record (a custom one: MCAP has no well-known postcard
/// schema language; the data is a description, the layout is `common/runtime/msgs`).
pub const SCHEMA_ENCODING: &str = "lcsbot-msgs";
/// The name of the metadata record the recorder writes.
pub const METADATA_NAME: &str = "lcsbot";
/// The name of the metadata record that says the view channels are there (their version,
/// the scene's period, the calibration length the scaled LDRs assumed).
pub const VIEW_METADATA_NAME: &str = "lcsbot.view";

/// What the recorder writes into a recording's metadata.
#[derive(Debug, Clone)]
pub struct RecordingInfo {
    /// The graph file's text.
    pub graph_text: String,
    /// The graph file as given.
    pub graph_file: String,
    /// The machine of the graph the recording was made on.
    pub machine: String,
    /// The graph's robot (topics live under `lcsbot/<robot>/`).
    pub robot: String,
}

/// Everything that can go wrong with a recording or a live topic, naming the file or topic.
#[derive(Debug, thiserror::Error)]
pub enum RecError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a readable MCAP recording (corrupt, truncated, not finalised).
    #[error("{file}: not a readable MCAP recording: {reason}")]
    Mcap {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The recording was made by another version of the wire protocol, or lacks what lcsbot
    /// writes.
    #[error("{file}: {reason}")]
    Foreign {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A recorded message did not decode as its topic's type.
    #[error("{file}: topic '{topic}', message {index}: {source}")]
    Decode {
        /// The file.
        file: String,
        /// The topic.
        topic: String,
        /// Its place among the topic's messages (from 0).
        index: usize,
        /// The decoder's error.
        #[source]
        source: msgs::DecodeError,
    },
    /// A topic name that the graph does not carry.
    #[error("unknown topic '{topic}' (topics of this graph: {valid})")]
    UnknownTopic {
        /// The name given.
        topic: String,
        /// The valid names, comma-separated.
        valid: String,
    },
    /// The bus failed.
    #[error("topic '{topic}': {source}")]
    Bus {
        /// The topic.
        topic: String,
        /// The bus's error.
        #[source]
        source: bus::BusError,
    },
}
