//! What the `replay` back-ends of the sensors and tile-monitor services share.
//!
//! A replay graph has the processes to feed (a learner, say) and, in place of the arena and
//! the simulated or real sensors and supplies, `sensors` and `tile-monitor` processes with
//! `backend = "replay"` and `params = { recording = "FILE.mcap" }` (a relative path is taken
//! from the launcher's working folder). `[graph] clock` sets the pace:
//!
//! - `lockstep`: as fast as the graph answers. The sensors replay waits until every learner
//!   and tile monitor of the graph is ready, then publishes each recorded `SensorSample` and
//!   waits for the learner's acknowledgement of it (at most the lockstep timeout, then it
//!   goes on and says so). The tile-monitor replay, on each sample stamped `t`, publishes
//!   every recorded `TileReport` stamped at or before `t` and acknowledges the sample, so the
//!   learner handles exactly the reports it handled in the recorded run before each sample.
//! - `realtime` / `speed`: the samples at their recorded spacing (the header stamps: the
//!   recorded graph's clock), divided by `graph.speed`; the tile reports still follow them.
//!
//! The same `[run]` and `graph.seed` as the recorded run make a fresh learner take the same
//! decisions (`tests/tests/record.rs`). When the recording ends the sensors replay says so
//! and exits; the tile-monitor replay exits at the run's end (`RunFinished`), as its `sim`
//! back-end does. A recording that does not open or decode, or lacks the topic, stops the
//! service before its first message with an error naming the file.
use crate::recording::Recording;
use anyhow::Context as _;
use serde::Deserialize;
use service::lockstep::RunSpec;
use service::{Context, Shutdown};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// `params` of a process with `backend = "replay"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayParams {
    /// The recording to play (from `lcsbot record`).
    pub recording: PathBuf,
}

/// How a replay is paced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Each sample waits for the graph's answer to the one before.
    Lockstep {
        /// How long an answer is waited for.
        timeout: Duration,
    },
    /// At the recorded spacing of the header stamps, `speed` times faster.
    Recorded {
        /// The speed factor (1 = as recorded).
        speed: f64,
    },
}

/// The recording of a replay process and the pace of its graph, checked.
#[derive(Debug)]
pub struct ReplaySetup {
    /// The recording.
    pub recording: Recording,
    /// The pace.
    pub pace: Pace,
    /// The run settings (the same `[run]` as the recorded run).
    pub spec: RunSpec,
}

impl ReplaySetup {
    /// Reads the process's `params`, opens its recording and the run settings. A graph with an
    /// arena is refused: the recording stands in for it.
    pub fn load(ctx: &Context) -> anyhow::Result<ReplaySetup> {
        let name = ctx.name();
        if let Some(a) = ctx.graph.processes.iter().find(|p| p.kind == graph::ProcessKind::Arena) {
            anyhow::bail!(
                "process '{name}': a replay graph has no arena (the recording stands in for it), but '{}' is one",
                a.name.get_ref()
            );
        }
        let params: ReplayParams = ctx.params().with_context(|| {
            format!("process '{name}': the replay back-end needs params = {{ recording = \"FILE.mcap\" }}")
        })?;
        let recording =
            Recording::open(&params.recording).with_context(|| format!("process '{name}': replay back-end"))?;
        let spec = RunSpec::load(ctx)?;
        let pace =
            if spec.lockstep { Pace::Lockstep { timeout: spec.timeout } } else { Pace::Recorded { speed: spec.speed } };
        tracing::info!(file = %recording.file(), ?pace, "replaying");
        Ok(ReplaySetup { recording, pace, spec })
    }
}

/// Sleeps until a stamp is due at a recorded pace (the first stamp given is due at once).
#[derive(Debug)]
pub struct Pacer {
    speed: f64,
    start: Option<(u64, Instant)>,
}

impl Pacer {
    /// A pacer at `speed` times the recorded pace.
    pub fn new(speed: f64) -> Pacer {
        Pacer { speed, start: None }
    }

    /// Waits until `stamp_ns` is due, looking at `stop` at least every 50 ms; false when a
    /// stop came first.
    pub fn wait(&mut self, stamp_ns: u64, stop: &Shutdown) -> bool {
        let (s0, w0) = *self.start.get_or_insert((stamp_ns, Instant::now()));
        let due = w0 + Duration::from_secs_f64(stamp_ns.saturating_sub(s0) as f64 * 1e-9 / self.speed);
        loop {
            if stop.requested() {
                return false;
            }
            let now = Instant::now();
            if now >= due {
                return true;
            }
            std::thread::sleep((due - now).min(Duration::from_millis(50)));
        }
    }
}

/// Whether a `RunFinished` trial event has come (every waiting event is taken).
pub fn run_finished<F: bus::Flavour>(trial: &mut bus::Subscriber<msgs::TrialEvent, F>) -> anyhow::Result<bool> {
    let mut done = false;
    while let Some(e) = trial.try_recv()? {
        if e.kind() == msgs::TrialEventKind::RunFinished {
            tracing::info!("run finished");
            done = true;
        }
    }
    Ok(done)
}
