//! Reading a recording back, checked before anything is played.
//!
//! [`Recording::open`] reads the whole file and refuses, naming the file, anything that is
//! not a finalised lcsbot recording of this protocol version: no MCAP magic, a truncated file
//! (no summary section: a recorder killed outright, a partial copy), a chunk whose CRC does
//! not match, a file without the lcsbot metadata or of another `protocol_version`.
//! [`Recording::messages`] then decodes one topic strictly (`msgs::decode`), any message that
//! does not decode being an error naming the topic and the message's place. A replay
//! therefore fails before its first message, never half-way.
use crate::{RecError, METADATA_NAME};
use std::collections::BTreeMap;
use std::path::Path;

/// A recording read into memory and checked.
#[derive(Debug)]
pub struct Recording {
    file: String,
    bytes: Vec<u8>,
    metadata: BTreeMap<String, String>,
    /// Channel topic → its schema's name (the type name).
    channels: BTreeMap<String, String>,
    /// The same, in the order of the channel ids.
    channel_list: Vec<(String, String)>,
}

impl Recording {
    /// Reads and checks `path`.
    pub fn open(path: &Path) -> Result<Recording, RecError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| RecError::Io { file: file.clone(), source })?;
        Recording::from_bytes(file, bytes)
    }

    /// Checks a recording held in memory; `file` names it in errors.
    pub fn from_bytes(file: String, bytes: Vec<u8>) -> Result<Recording, RecError> {
        let bad = |reason: String| RecError::Mcap { file: file.clone(), reason };
        let summary = mcap::Summary::read(&bytes)
            .map_err(|e| bad(e.to_string()))?
            .ok_or_else(|| bad("no summary section (truncated, or the recorder did not finish)".into()))?;
        let mut metadata = None;
        for idx in &summary.metadata_indexes {
            if idx.name == METADATA_NAME {
                metadata = Some(mcap::read::metadata(&bytes, idx).map_err(|e| bad(e.to_string()))?.metadata);
            }
        }
        let foreign = |reason: String| RecError::Foreign { file: file.clone(), reason };
        let metadata =
            metadata.ok_or_else(|| foreign(format!("no '{METADATA_NAME}' metadata: not an lcsbot recording")))?;
        let version = metadata.get("protocol_version").map(String::as_str).unwrap_or("none");
        if version != msgs::PROTOCOL_VERSION.to_string() {
            return Err(foreign(format!(
                "recorded with wire protocol version {version}, this build speaks {}",
                msgs::PROTOCOL_VERSION
            )));
        }
        let mut ids: Vec<&u16> = summary.channels.keys().collect();
        ids.sort_unstable();
        let channel_list: Vec<(String, String)> = ids
            .into_iter()
            .map(|id| &summary.channels[id])
            .map(|c| (c.topic.clone(), c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default()))
            .collect();
        let channels = channel_list.iter().cloned().collect();
        // Every record once, with the chunks' CRCs checked, and what the stream holds compared
        // with what the summary says (channels, message counts): a corrupt file fails here.
        let mut seen: BTreeMap<u16, (String, String, u64)> = BTreeMap::new();
        let mut stream = Stream::new(&bytes);
        while let Some(m) = stream.next() {
            let m = m.map_err(|e| bad(e.to_string()))?;
            let c = stream.channel(m.channel_id).unwrap_or(&NO_CHANNEL);
            let e = seen.entry(m.channel_id).or_insert_with(|| (c.topic.clone(), c.schema.clone(), 0));
            e.2 += 1;
        }
        let counts = summary.stats.as_ref().map(|s| &s.channel_message_counts);
        for (id, c) in &summary.channels {
            let schema = c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            let n = seen.get(id).map(|s| s.2).unwrap_or(0);
            if seen.get(id).is_some_and(|s| s.0 != c.topic || s.1 != schema)
                || counts.is_some_and(|k| k.get(id).copied().unwrap_or(0) != n)
            {
                return Err(bad(format!("channel {id} ('{}'): the messages disagree with the summary", c.topic)));
            }
        }
        if seen.keys().any(|id| !summary.channels.contains_key(id)) {
            return Err(bad("messages on a channel the summary does not list".into()));
        }
        Ok(Recording { file, bytes, metadata, channels, channel_list })
    }

    /// The file, as named in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The lcsbot metadata (graph, machine, robot, protocol_version, ...).
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The recorded topics with their type names.
    pub fn topics(&self) -> &BTreeMap<String, String> {
        &self.channels
    }

    /// The recorded topics with their schemas' names, in the order of their channel ids.
    pub fn channel_list(&self) -> &[(String, String)] {
        &self.channel_list
    }

    /// The file's bytes (checked by [`Recording::open`]).
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Every message of `topic` (a typed topic, whose type gives `M`, or a name), in the
    /// order recorded, decoded strictly as `M`.
    pub fn messages<M: msgs::Message>(&self, topic: impl msgs::topics::AsTopic<M>) -> Result<Vec<M>, RecError> {
        let topic = topic.topic_name();
        let Some(ty) = self.channels.get(topic) else {
            let valid: Vec<&str> = self.channels.keys().map(String::as_str).collect();
            return Err(RecError::Foreign {
                file: self.file.clone(),
                reason: format!("no topic '{topic}' in the recording (it has: {})", valid.join(", ")),
            });
        };
        if ty != M::TYPE_NAME {
            return Err(RecError::Foreign {
                file: self.file.clone(),
                reason: format!("topic '{topic}' holds {ty}, not {}", M::TYPE_NAME),
            });
        }
        let bad = |e: mcap::McapError| RecError::Mcap { file: self.file.clone(), reason: e.to_string() };
        let mut out = Vec::new();
        let mut stream = Stream::new(&self.bytes);
        while let Some(m) = stream.next() {
            let m = m.map_err(bad)?;
            if stream.channel(m.channel_id).is_none_or(|c| c.topic != topic) {
                continue;
            }
            let v = msgs::decode::<M>(&m.data).map_err(|source| RecError::Decode {
                file: self.file.clone(),
                topic: topic.to_string(),
                index: out.len(),
                source,
            })?;
            out.push(v);
        }
        Ok(out)
    }
}

/// The longest record (or decompressed chunk) a recording may hold: far above what lcsbot
/// writes (chunks of about 1 MiB), and the most a corrupt length field can make the reader
/// allocate.
pub const RECORD_LIMIT: usize = 64 << 20;

/// A channel as [`Stream`] knows it.
#[derive(Debug, Clone, Default)]
pub struct StreamChannel {
    /// The topic.
    pub topic: String,
    /// The schema's name (empty without a schema).
    pub schema: String,
}

static NO_CHANNEL: StreamChannel = StreamChannel { topic: String::new(), schema: String::new() };

/// One message of a [`Stream`].
#[derive(Debug, Clone)]
pub struct StreamMessage {
    /// Its channel (look it up with [`Stream::channel`]).
    pub channel_id: u16,
    /// Sequence, log and publish time.
    pub header: mcap::records::MessageHeader,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// Every message of an MCAP file in file order, read defensively: each chunk is
/// decompressed whole and its CRC checked before any of its records is looked at, and no
/// record or chunk longer than [`RECORD_LIMIT`] is read, so a corrupt or hostile file is an
/// error, never a huge allocation (the `mcap` crate's own `MessageStream` trusts the length
/// fields inside a compressed chunk).
pub struct Stream<'a> {
    buf: &'a [u8],
    reader: mcap::sans_io::LinearReader,
    channels: std::collections::HashMap<u16, StreamChannel>,
    schemas: std::collections::HashMap<u16, String>,
    failed: bool,
}

impl<'a> Stream<'a> {
    /// A stream over the whole file `buf`.
    pub fn new(buf: &'a [u8]) -> Stream<'a> {
        let opts = mcap::sans_io::LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(RECORD_LIMIT);
        Stream {
            buf,
            reader: mcap::sans_io::LinearReader::new_with_options(opts),
            channels: Default::default(),
            schemas: Default::default(),
            failed: false,
        }
    }

    /// The channel of `id`, once its record has been read.
    pub fn channel(&self, id: u16) -> Option<&StreamChannel> {
        self.channels.get(&id)
    }

    /// The next message, an error (after which the stream ends), or the end.
    #[allow(clippy::should_implement_trait)] // a lending iterator: `channel` borrows the stream
    pub fn next(&mut self) -> Option<Result<StreamMessage, mcap::McapError>> {
        use mcap::records::Record;
        use mcap::sans_io::LinearReadEvent;
        if self.failed {
            return None;
        }
        while let Some(event) = self.reader.next_event() {
            let rec = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.buf.len());
                    self.reader.insert(n).copy_from_slice(&self.buf[..n]);
                    self.reader.notify_read(n);
                    self.buf = &self.buf[n..];
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => mcap::parse_record(opcode, data),
                Err(e) => Err(e),
            };
            match rec {
                Ok(Record::Schema { header, .. }) => {
                    self.schemas.insert(header.id, header.name);
                }
                Ok(Record::Channel(c)) => {
                    let schema = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    self.channels.insert(c.id, StreamChannel { topic: c.topic, schema });
                }
                Ok(Record::Message { header, data }) => {
                    if !self.channels.contains_key(&header.channel_id) {
                        self.failed = true;
                        return Some(Err(mcap::McapError::UnknownChannel(header.sequence, header.channel_id)));
                    }
                    return Some(Ok(StreamMessage { channel_id: header.channel_id, header, data: data.into_owned() }));
                }
                Ok(_) => {}
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::McapSink;
    use crate::RecordingInfo;
    use msgs::{Header, SensorSample, TileReport};

    fn info() -> RecordingInfo {
        RecordingInfo { graph_text: "g".into(), graph_file: "g.toml".into(), machine: "m".into(), robot: "r1".into() }
    }

    /// A finalised recording of `n` samples and one tile report, as bytes.
    fn recording(n: u64) -> (Vec<u8>, Vec<SensorSample>) {
        let dir = std::env::temp_dir().join(format!("lcsbot-rec-unit-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.mcap");
        let chans = [("sensors".to_string(), "lcsbot::SensorSample"), ("tile".to_string(), "lcsbot::TileReport")];
        let mut w = McapSink::create(&path, &info(), &chans).unwrap();
        let samples: Vec<SensorSample> = (0..n)
            .map(|i| SensorSample {
                header: Header::new(i, i * 50_000_000),
                ldr_ohm: [1e3 + i as f32, 2e3, 3e3],
                ..Default::default()
            })
            .collect();
        for s in &samples {
            w.write(0, s, 1_000 + s.header.seq).unwrap();
        }
        w.write(1, &TileReport { header: Header::new(0, 7), tile: 1, ..Default::default() }, 5).unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        (bytes, samples)
    }

    fn open(bytes: &[u8]) -> Result<Recording, RecError> {
        Recording::from_bytes("x.mcap".into(), bytes.to_vec())
    }

    #[test]
    fn a_recording_reads_back_in_order_with_its_metadata() {
        let (bytes, samples) = recording(50);
        let r = open(&bytes).unwrap();
        assert_eq!(r.messages::<SensorSample>("sensors").unwrap(), samples);
        assert_eq!(r.messages::<TileReport>("tile").unwrap().len(), 1);
        assert_eq!(r.metadata()["machine"], "m");
        let e = r.messages::<TileReport>("sensors").unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("holds lcsbot::SensorSample"), "{e}");
        let e = r.messages::<SensorSample>("sensorz").unwrap_err().to_string();
        assert!(e.contains("no topic 'sensorz'") && e.contains("sensors"), "{e}");
    }

    #[test]
    fn truncated_garbage_and_foreign_files_are_errors_naming_the_file() {
        let (bytes, _) = recording(50);
        for cut in [0, 7, 8, 100, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
            let e = open(&bytes[..cut]).expect_err("a truncated recording opened").to_string();
            assert!(e.starts_with("x.mcap: "), "cut at {cut}: {e}");
        }
        let e = open(b"hello, not an mcap file").unwrap_err().to_string();
        assert!(e.starts_with("x.mcap: not a readable MCAP recording"), "{e}");
        let text = String::from_utf8_lossy(&bytes).into_owned();
        assert!(text.contains("protocol_version"));
        // Another protocol version: the metadata value "2" as "9" (same length, so the file's
        // offsets and lengths stay right; the metadata record carries no CRC).
        let at = bytes.windows(16).position(|w| w == b"protocol_version").unwrap();
        let mut other = bytes.clone();
        let v = at + 16 + 4; // the value's u32 length, then the value
        assert_eq!(other[v], b'0' + msgs::PROTOCOL_VERSION as u8);
        other[v] = b'9';
        let e = open(&other).unwrap_err().to_string();
        assert!(e.contains("x.mcap: recorded with wire protocol version 9"), "{e}");
    }

    #[test]
    fn every_flipped_byte_is_an_error_or_the_same_recording_never_a_panic() {
        let (bytes, samples) = recording(20);
        let mut refused = 0;
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            match open(&b).and_then(|r| r.messages::<SensorSample>("sensors")) {
                Err(e) => {
                    assert!(e.to_string().starts_with("x.mcap: "), "byte {i}: {e}");
                    refused += 1;
                }
                // Bytes a linear read does not look at (the summary's indexes, the library
                // string) may change without harm; what is read must be intact.
                Ok(s) => assert_eq!(s, samples, "byte {i}: different samples read without an error"),
            }
        }
        assert!(refused > bytes.len() / 2, "only {refused} of {} flips refused", bytes.len());
    }
}
