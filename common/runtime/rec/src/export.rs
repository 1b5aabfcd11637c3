//! `lcsbot export-view IN.mcap OUT.mcap`: a recording with the view channels added.
//!
//! The input is read and checked as a replay reads it ([`Recording::open`]: a finalised
//! lcsbot recording of this wire protocol). The output holds the input's `lcsbot` metadata,
//! every postcard channel with every message exactly as recorded (bytes, sequence,
//! `log_time`, `publish_time`, in the input's order) and, made from them by the same
//! [`crate::view::View`] the recorder runs, the view channels. View channels already in the
//! input (a recording made with them) are left out and made afresh, so exporting twice gives
//! the same file contents as exporting once.
use crate::live::AnyMessage;
use crate::record::McapSink;
use crate::recording::{Recording, Stream};
use crate::view::ViewConfig;
use crate::RecError;
use std::collections::BTreeMap;
use std::path::Path;

/// What an export wrote: messages per channel (postcard topics and view channels).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportSummary {
    /// Postcard messages copied, per topic.
    pub copied: BTreeMap<String, u64>,
    /// View messages made, per view channel.
    pub view: BTreeMap<String, u64>,
}

/// Reads `input`, writes `output` (never the same file).
pub fn export_view(input: &Path, output: &Path, cfg: ViewConfig) -> Result<ExportSummary, RecError> {
    let same = match (input.canonicalize(), output.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(RecError::Foreign {
            file: output.display().to_string(),
            reason: "the output is the input; write the export to another file".into(),
        });
    }
    let rec = Recording::open(input)?;
    let file = rec.file().to_string();
    let bad = |e: mcap::McapError| RecError::Mcap { file: file.clone(), reason: e.to_string() };
    // The postcard channels, in the input's channel order, with their wire types.
    let mut chans: Vec<(String, &'static str)> = Vec::new();
    for (topic, ty) in rec.channel_list() {
        if topic.starts_with("/view/") {
            continue;
        }
        let Some(ty) = msgs::with_type!(ty.as_str(), M => Some(<M as msgs::Message>::TYPE_NAME), else None) else {
            return Err(RecError::Foreign {
                file,
                reason: format!("channel '{topic}' holds {ty}, not an lcsbot wire type"),
            });
        };
        chans.push((topic.clone(), ty));
    }
    let index: BTreeMap<&str, usize> = chans.iter().enumerate().map(|(i, (t, _))| (t.as_str(), i)).collect();
    let mut sink = McapSink::create_with_metadata(output, rec.metadata(), &chans)?.with_view(cfg)?;
    let mut copied: BTreeMap<String, u64> = chans.iter().map(|(t, _)| (t.clone(), 0)).collect();
    let mut stream = Stream::new(rec.bytes());
    while let Some(m) = stream.next() {
        let m = m.map_err(bad)?;
        let topic = stream.channel(m.channel_id).map(|c| c.topic.as_str()).unwrap_or_default();
        let Some(&i) = index.get(topic) else { continue };
        let ty = chans[i].1;
        let decoded: Box<dyn AnyMessage> = msgs::with_type!(ty,
            M => Box::new(msgs::decode::<M>(&m.data).map_err(|source| RecError::Decode {
                file: file.clone(),
                topic: topic.to_string(),
                index: copied[topic] as usize,
                source,
            })?) as Box<dyn AnyMessage>,
            else return Err(RecError::Foreign { file, reason: format!("no wire type {ty}") }));
        let h = &m.header;
        sink.write_recorded(i, decoded.as_ref(), h.sequence, h.log_time, h.publish_time, &m.data)?;
        *copied.entry(topic.to_string()).or_default() += 1;
    }
    let view = sink.view_counts();
    sink.finish()?;
    Ok(ExportSummary { copied, view })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RecordingInfo;
    use msgs::{Header, RobotPose, SensorSample, TrialEvent, TrialEventKind};

    type Msgs = Vec<(String, u32, u64, u64, Vec<u8>)>;

    /// Every message of a file: topic, sequence, log and publish time, bytes, in file order.
    fn all(path: &Path) -> Msgs {
        let bytes = std::fs::read(path).unwrap();
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.sequence, m.log_time, m.publish_time, m.data.into_owned())
            })
            .collect()
    }

    /// A small run: poses every 10 ms, a sample every 50 ms, a trial started and ended.
    fn write(path: &Path, view: bool) {
        let info = RecordingInfo {
            graph_text: "g".into(),
            graph_file: "g.toml".into(),
            machine: "m".into(),
            robot: "r1".into(),
        };
        let chans = [
            ("world/pose".to_string(), "lcsbot::RobotPose"),
            ("sensors".to_string(), "lcsbot::SensorSample"),
            ("trial".to_string(), "lcsbot::TrialEvent"),
        ];
        let mut w = McapSink::create(path, &info, &chans).unwrap();
        if view {
            w = w.with_view(ViewConfig::default()).unwrap();
        }
        for k in 0..200u64 {
            let t = k * 10_000_000;
            let p = RobotPose {
                header: Header::new(k, t),
                x_m: 0.5 + k as f32 * 0.003,
                y_m: 0.4,
                heading_rad: 0.1,
                _pad: 0,
            };
            w.write(0, &p, 1_700_000_000_000_000_000 + k * 1_000).unwrap();
            if k % 5 == 0 {
                let s = SensorSample { header: Header::new(k / 5, t), ldr_ohm: [1e3, 2e3, 3e3], ..Default::default() };
                w.write(1, &s, 1_700_000_000_000_000_000 + k * 1_000 + 1).unwrap();
            }
            if k == 20 || k == 150 {
                let kind = if k == 20 { TrialEventKind::Started } else { TrialEventKind::Ended };
                let e = TrialEvent { header: Header::new(k / 100, t), kind: kind as u8, ..Default::default() };
                w.write(2, &e, 1_700_000_000_000_000_000 + k * 1_000 + 2).unwrap();
            }
        }
        w.finish().unwrap();
    }

    #[test]
    fn an_export_keeps_every_message_and_adds_the_view_the_recorder_writes() {
        let dir = std::env::temp_dir().join(format!("lcsbot-export-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (plain, direct, out) = (dir.join("plain.mcap"), dir.join("direct.mcap"), dir.join("out.mcap"));
        write(&plain, false);
        write(&direct, true);
        let s = export_view(&plain, &out, ViewConfig::default()).unwrap();
        assert_eq!(s.copied["world/pose"], 200);
        assert_eq!(s.view["/view/scene"], 20);
        let (a, b, c) = (all(&plain), all(&out), all(&direct));
        let postcard = |v: &Msgs| -> Msgs { v.iter().filter(|m| !m.0.starts_with("/view/")).cloned().collect() };
        let view = |v: &Msgs| -> Msgs { v.iter().filter(|m| m.0.starts_with("/view/")).cloned().collect() };
        assert_eq!(postcard(&b), a, "the export changed a postcard message");
        assert!(!view(&b).is_empty());
        assert_eq!(view(&b), view(&c), "the export's view differs from the recorder's");
        // Exporting an export: its view channels are made afresh, not doubled.
        let again = dir.join("again.mcap");
        export_view(&out, &again, ViewConfig::default()).unwrap();
        assert_eq!(all(&again), b);
        // The recording still replays (strict checks of Recording::open).
        let r = Recording::open(&out).unwrap();
        assert_eq!(r.messages::<RobotPose>("world/pose").unwrap().len(), 200);
        let e = export_view(&out, &out, ViewConfig::default()).unwrap_err().to_string();
        assert!(e.contains("the output is the input"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
