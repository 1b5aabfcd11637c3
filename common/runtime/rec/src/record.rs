//! `lcsbot record GRAPH [--machine M] --out FILE.mcap [--topics ...]`: every topic of a
//! running graph, as this machine sees it, into an MCAP file (the format: the crate docs).
//!
//! The recorder opens a subscriber per topic before it says it is recording (start the graph
//! after that line, or the first messages are missed), then writes each message as it comes.
//! It stops on SIGINT/SIGTERM, or once the run has ended (a `RunFinished` trial event) and
//! the topics have been quiet for [`QUIET_AFTER_END`]; either way the file is finalised (the
//! summary section and its indexes written, then the file synced), and a count per topic is
//! returned. A recorder killed outright leaves an MCAP file without its summary; the
//! `mcap recover` tool reads what the completed chunks hold, and [`crate::recording`]
//! refuses it.
use crate::live::{self, AnyMessage, AnySubscriber, TopicInfo};
use crate::view::{self, View, ViewConfig, ViewMessage};
use crate::{RecError, RecordingInfo, MESSAGE_ENCODING, METADATA_NAME, SCHEMA_ENCODING, VIEW_METADATA_NAME};
use anyhow::Context as _;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long the recorder keeps reading after the run's end, once no message comes.
pub const QUIET_AFTER_END: Duration = Duration::from_millis(300);

/// An MCAP file being written: one postcard channel per topic and, with
/// [`McapSink::with_view`], the view channels beside them (zstd chunks, message and chunk
/// indexes, summary with statistics: what rosbag2's MCAP storage writes).
pub struct McapSink {
    file: String,
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    channels: Vec<u16>,
    view: Option<ViewSink>,
}

/// The view channels of a sink and the view that fills them.
struct ViewSink {
    view: View,
    ids: Vec<u16>,
    seq: Vec<u32>,
    counts: Vec<u64>,
    buf: Vec<ViewMessage>,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("file", &self.file)
            .field("channels", &self.channels.len())
            .field("view", &self.view.is_some())
            .finish()
    }
}

impl McapSink {
    /// Creates `path` with the metadata of `info` and a postcard channel per `(topic, type
    /// name)`; [`McapSink::write`]'s index is the place in `channels`.
    pub fn create(
        path: &Path,
        info: &RecordingInfo,
        channels: &[(String, &'static str)],
    ) -> Result<McapSink, RecError> {
        let meta: BTreeMap<String, String> = [
            ("graph", info.graph_text.clone()),
            ("graph_file", info.graph_file.clone()),
            ("machine", info.machine.clone()),
            ("robot", info.robot.clone()),
            ("protocol_version", msgs::PROTOCOL_VERSION.to_string()),
            ("lcsbot_version", env!("CARGO_PKG_VERSION").to_string()),
            ("message_encoding", MESSAGE_ENCODING.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        McapSink::create_with_metadata(path, &meta, channels)
    }

    /// As [`McapSink::create`], with the `lcsbot` metadata given whole (`export-view` copies
    /// a recording's own).
    pub fn create_with_metadata(
        path: &Path,
        meta: &BTreeMap<String, String>,
        channels: &[(String, &'static str)],
    ) -> Result<McapSink, RecError> {
        let file = path.display().to_string();
        let mcap_err = |e: mcap::McapError| RecError::Mcap { file: file.clone(), reason: e.to_string() };
        let f = std::fs::File::create(path).map_err(|source| RecError::Io { file: file.clone(), source })?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(format!("lcsbot {} (mcap-rs)", env!("CARGO_PKG_VERSION")));
        let mut writer = opts.create(BufWriter::new(f)).map_err(mcap_err)?;
        writer
            .write_metadata(&mcap::records::Metadata { name: METADATA_NAME.into(), metadata: meta.clone() })
            .map_err(mcap_err)?;
        let mut ids = Vec::with_capacity(channels.len());
        for (topic, ty) in channels {
            let desc = format!(
                "{ty}: postcard of the fixed-size #[repr(C)] struct of lcsbot msgs, protocol version {}",
                msgs::PROTOCOL_VERSION
            );
            let schema = writer.add_schema(ty, SCHEMA_ENCODING, desc.as_bytes()).map_err(mcap_err)?;
            ids.push(writer.add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new()).map_err(mcap_err)?);
        }
        Ok(McapSink { file, writer, channels: ids, view: None })
    }

    /// Adds the view channels ([`crate::view`]): from now on every message written also goes
    /// through a [`View`], and what it makes is written on those channels, their `log_time`
    /// the view time of their stamp, `publish_time` the stamp.
    pub fn with_view(mut self, cfg: ViewConfig) -> Result<McapSink, RecError> {
        let file = self.file.clone();
        let mcap_err = |e: mcap::McapError| RecError::Mcap { file: file.clone(), reason: e.to_string() };
        let chans = view::channels();
        let mut ids = Vec::with_capacity(chans.len());
        for c in &chans {
            let schema = self.writer.add_schema(&c.schema_name, &c.schema_encoding, &c.schema).map_err(mcap_err)?;
            ids.push(
                self.writer.add_channel(schema, c.topic, &c.message_encoding, &BTreeMap::new()).map_err(mcap_err)?,
            );
        }
        let meta: BTreeMap<String, String> = [
            ("view_version", "1".to_string()),
            ("scene_period_ns", view::SCENE_PERIOD_NS.to_string()),
            ("calib_readings", cfg.calib_readings.to_string()),
            ("channels", chans.iter().map(|c| c.topic).collect::<Vec<_>>().join(",")),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        self.writer
            .write_metadata(&mcap::records::Metadata { name: VIEW_METADATA_NAME.into(), metadata: meta })
            .map_err(mcap_err)?;
        let n = chans.len();
        self.view = Some(ViewSink { view: View::new(cfg), ids, seq: vec![0; n], counts: vec![0; n], buf: Vec::new() });
        Ok(self)
    }

    /// Writes one message on the channel at `index` (of [`McapSink::create`]'s list),
    /// received at `log_time_ns`.
    pub fn write(&mut self, index: usize, m: &dyn AnyMessage, log_time_ns: u64) -> Result<(), RecError> {
        let data = m
            .postcard()
            .map_err(|e| RecError::Mcap { file: self.file.clone(), reason: format!("encoding a message: {e}") })?;
        let h = m.header();
        self.write_recorded(index, m, h.seq as u32, log_time_ns, h.stamp_ns, &data)
    }

    /// Writes a message as recorded elsewhere: its postcard bytes `data` with the given
    /// sequence and times, unchanged; `m` is the same message decoded (for the view).
    pub fn write_recorded(
        &mut self,
        index: usize,
        m: &dyn AnyMessage,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[index],
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let file = &self.file;
        let mcap_err = |e: mcap::McapError| RecError::Mcap { file: file.clone(), reason: e.to_string() };
        self.writer.write_to_known_channel(&header, data).map_err(mcap_err)?;
        if let Some(v) = &mut self.view {
            v.view.on_message(m, log_time_ns, &mut v.buf);
            for vm in v.buf.drain(..) {
                let header = mcap::records::MessageHeader {
                    channel_id: v.ids[vm.channel],
                    sequence: v.seq[vm.channel],
                    log_time: v.view.view_time(vm.stamp_ns),
                    publish_time: vm.stamp_ns,
                };
                v.seq[vm.channel] = v.seq[vm.channel].wrapping_add(1);
                v.counts[vm.channel] += 1;
                self.writer.write_to_known_channel(&header, &vm.data).map_err(mcap_err)?;
            }
        }
        Ok(())
    }

    /// Messages written per view channel (empty without the view).
    pub fn view_counts(&self) -> BTreeMap<String, u64> {
        match &self.view {
            Some(v) => view::channels().iter().map(|c| c.topic.to_string()).zip(v.counts.iter().copied()).collect(),
            None => BTreeMap::new(),
        }
    }

    /// Writes the summary section and syncs the file.
    pub fn finish(mut self) -> Result<(), RecError> {
        let file = self.file.clone();
        self.writer.finish().map_err(|e| RecError::Mcap { file: file.clone(), reason: e.to_string() })?;
        let f = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| RecError::Io { file: file.clone(), source: e.into_error() })?;
        f.sync_all().map_err(|source| RecError::Io { file, source })
    }
}

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The graph file.
    pub graph: PathBuf,
    /// The machine of the graph to record on (default: the graph's first).
    pub machine: Option<String>,
    /// The MCAP file to write.
    pub out: PathBuf,
    /// Only these topics (default: all).
    pub topics: Vec<String>,
    /// Write the view channels beside the postcard ones ([`crate::view`]; `lcsbot record`
    /// does unless `--no-view`).
    pub view: bool,
}

/// What a recording holds: messages per topic.
#[derive(Debug, Clone, Default)]
pub struct RecordSummary {
    /// Messages written, per topic (the view channels' too).
    pub counts: BTreeMap<String, u64>,
    /// Whether the run's end was seen (the recorder stopped by itself).
    pub run_ended: bool,
}

/// Records until `stop` is set or the run ends; `on_ready` is called once every subscriber is
/// open (with the topics and the transport of each).
pub fn record(
    opts: &RecordOptions,
    stop: &service::Shutdown,
    on_ready: impl FnOnce(&[TopicInfo]),
) -> anyhow::Result<RecordSummary> {
    let graph_file = opts.graph.display().to_string();
    let g = graph::Graph::load(&opts.graph)?;
    let machine = live::machine_of(&g, &graph_file, opts.machine.as_deref())?;
    let (bus, topics) = live::join(&g, &machine, "recorder", &opts.topics).with_context(|| graph_file.clone())?;
    let mut subs: Vec<Box<dyn AnySubscriber>> = Vec::with_capacity(topics.len());
    for t in &topics {
        subs.push(live::subscribe(&bus, t)?);
    }
    let info = RecordingInfo {
        graph_text: std::fs::read_to_string(&opts.graph).with_context(|| format!("reading {graph_file}"))?,
        graph_file: graph_file.clone(),
        machine: machine.clone(),
        robot: g.graph.robot.clone(),
    };
    let chans: Vec<(String, &'static str)> = topics.iter().map(|t| (t.name.clone(), t.type_name)).collect();
    let mut sink = McapSink::create(&opts.out, &info, &chans)?;
    if opts.view {
        sink = sink.with_view(ViewConfig::default())?;
    }
    on_ready(&topics);
    let mut tally = Tally {
        counts: vec![0u64; topics.len()],
        trial: topics.iter().position(|t| t.name == msgs::topics::TRIAL.name()),
        ended: None,
    };
    let result = live::drain(&mut subs, &mut Recorder { tally: &mut tally, sink: &mut sink }, stop, QUIET_AFTER_END);
    // Finalise whatever happened: a recording cut short by an error is still readable.
    let view_counts = sink.view_counts();
    let fin = sink.finish();
    result?;
    fin?;
    for (t, s) in topics.iter().zip(&subs) {
        let st = s.stats();
        if st.gaps + st.decode_errors > 0 {
            tracing::warn!(topic = %t.name, gaps = st.gaps, decode_errors = st.decode_errors, "messages missed");
        }
    }
    let mut counts: BTreeMap<String, u64> = topics.iter().map(|t| t.name.clone()).zip(tally.counts).collect();
    counts.extend(view_counts);
    Ok(RecordSummary { counts, run_ended: tally.ended.is_some() })
}

/// What the recorder's [`live::drain`] writes to: the file, and the tally.
struct Recorder<'a> {
    tally: &'a mut Tally,
    sink: &'a mut McapSink,
}

impl live::Drain for Recorder<'_> {
    fn take(&mut self, i: usize, m: &dyn AnyMessage, t: u64) -> anyhow::Result<()> {
        self.tally.note_run_end(i, m);
        self.sink.write(i, m, t)?;
        self.tally.counts[i] += 1;
        Ok(())
    }
    fn ended(&self) -> Option<Instant> {
        self.tally.ended
    }
}

/// The recorder's state between messages: messages written per subscriber, which one carries
/// trial events, and when the run's end was seen.
struct Tally {
    counts: Vec<u64>,
    trial: Option<usize>,
    ended: Option<Instant>,
}

impl Tally {
    /// Notes the run's end when message `m` of subscriber `i` is the trial topic's
    /// `RunFinished`.
    fn note_run_end(&mut self, i: usize, m: &dyn AnyMessage) {
        if Some(i) != self.trial || self.ended.is_some() {
            return;
        }
        let ev: Option<msgs::TrialEvent> = m.postcard().ok().and_then(|b| msgs::decode(&b).ok());
        if ev.is_some_and(|e| e.kind() == msgs::TrialEventKind::RunFinished) {
            tracing::info!("the run has ended; recording what is still in flight");
            self.ended = Some(Instant::now());
        }
    }
}

impl RecordSummary {
    /// One line per topic: `topic  N`.
    pub fn write_table(&self, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        crate::write_counts(out, &self.counts)
    }
}
