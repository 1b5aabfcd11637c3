//! Back-end `serial`: the sensor board's framed lines (docs/hardware.md), in real time.
//!
//! Outside lockstep there is no handshake and no acknowledgement: each good frame is
//! published as it arrives, stamped with the machine's monotonic clock, at the board's own
//! rate. Refused lines are counted and logged (one by one at first, then thinned, with the
//! counts every [`SUMMARY`] while anything goes wrong, and at the stop).
use anyhow::{Context as _, Result};
use hw::port::{monotonic_ns, Backoff, Link, SerialOpener};
use hw::sensors::SensorLink;
use msgs::topics;
use service::{Context, Shutdown};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How often the counts are logged while lines are being refused or the board is silent.
pub const SUMMARY: Duration = Duration::from_secs(10);

/// Publishes the board's samples until a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let set = ctx.process.serial_settings().context("the serial back-end needs [process.serial]")?;
    let port = set.ports.first().context("[process.serial] port")?;
    let local = ctx.bus.local();
    let mut samples = local.publisher(topics::SENSORS)?;
    let link =
        Link::new(port, Box::new(SerialOpener { baud: set.baud }), Backoff { first: set.reopen, max: set.reopen_max });
    let mut board = SensorLink::new(link, set.timeout);
    info!(port = %port, baud = set.baud, stall_ms = set.timeout.as_millis() as u64, "sensors: serial back-end (real time)");
    let (mut logged, mut at) = (board.counts(), Instant::now());
    while !stop.requested() {
        if let Some(s) = board.next(Duration::from_millis(100), &monotonic_ns) {
            samples.send(&s)?;
        }
        let c = board.counts();
        if at.elapsed() >= SUMMARY {
            if (c.rejected(), c.stalls, c.losses, c.missed)
                != (logged.rejected(), logged.stalls, logged.losses, logged.missed)
            {
                warn!(port = %port, counts = ?c, "sensor board: lines refused, frames missed or silences");
            }
            (logged, at) = (c, Instant::now());
        }
    }
    info!(port = %port, counts = ?board.counts(), "sensors stopped");
    Ok(())
}
