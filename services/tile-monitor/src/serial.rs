//! Back-end `serial`: the three monitored power supplies over their serial ports, with SCPI
//! (docs/hardware.md), in real time.
//!
//! Each supply's idle level and threshold come from the calibration file beside the graph
//! (`lcsbot calibrate tiles GRAPH`); a supply calibrated on another port than the graph now
//! gives it is refused, since the calibration would belong to another supply. One report is
//! published per answered or failed query, stamped with the machine's monotonic clock; a
//! supply that stops answering or whose port vanishes is marked stale in the reports (and
//! in the log, once per change) while it is reopened with back-off, the others going on.
//! Outside lockstep there are no acknowledgements of rounds; the run's end (`RunFinished`)
//! still stops the monitor, once it has acknowledged it ([`service::run_end`]).
use anyhow::{bail, Context as _, Result};
use graph::SerialSettings;
use hw::calibration::TileCalibration;
use hw::port::{monotonic_ns, Backoff, SerialOpener};
use hw::tiles::{MonitorSettings, SupplySetup, TileMonitorSerial, TILES};
use msgs::topics;
use service::{Context, Shutdown};
use std::time::Duration;
use tracing::{info, warn};

/// The supplies of the process, checked against the calibration file beside the graph.
pub fn supplies(ctx: &Context, set: &SerialSettings) -> Result<[SupplySetup; 3]> {
    let path = SerialSettings::calibration_path(&ctx.graph_file);
    let cal = TileCalibration::load(&path)?;
    let setup = |i: usize| -> Result<SupplySetup> {
        let tile = TILES[i];
        let port = set.ports.get(i).context("[process.serial] ports")?;
        let c = cal.of(tile).with_context(|| format!("{}: no entry for tile '{}'", path.display(), tile.name()))?;
        if &c.port != port {
            bail!(
                "{}: the {} supply was calibrated on {}, the graph gives it {port}: run `lcsbot calibrate tiles {}` again",
                path.display(),
                tile.name(),
                c.port,
                ctx.graph_file.display()
            );
        }
        info!(tile = tile.name(), port = %port, idle_a = c.idle_a, threshold_a = c.threshold_a, "supply calibration");
        Ok(SupplySetup {
            tile,
            port: port.clone(),
            opener: Box::new(SerialOpener { baud: set.baud }),
            threshold_a: c.threshold_a,
            idle_a: c.idle_a,
        })
    };
    Ok([setup(0)?, setup(1)?, setup(2)?])
}

/// Polls the supplies and publishes reports until a stop is requested or the run ends.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let set = ctx.process.serial_settings().context("the serial back-end needs [process.serial]")?;
    let supplies = supplies(ctx, &set)?;
    let local = ctx.bus.local();
    let mut reports = local.publisher(topics::TILE)?;
    let mut trial = local.subscriber(topics::TRIAL)?;
    // Nothing acknowledges rounds here; this topic answers only the run's end.
    let mut acks = local.publisher(topics::ack(ctx.name()))?;
    let me = service::lockstep::participant_id(ctx, ctx.name());
    let settings = MonitorSettings {
        timeout: set.timeout,
        poll: set.poll,
        fail_limit: set.fail_limit,
        backoff: Backoff { first: set.reopen, max: set.reopen_max },
    };
    info!(
        baud = set.baud,
        timeout_ms = set.timeout.as_millis() as u64,
        poll_ms = set.poll.as_millis() as u64,
        "tile monitor: serial back-end (real time)"
    );
    let mut monitor = TileMonitorSerial::start(supplies, settings);
    let (mut stale, mut sent) = (0u8, 0u64);
    while !stop.requested() {
        if let Some(r) = monitor.next_report(Duration::from_millis(100), &monotonic_ns) {
            for (i, tile) in TILES.iter().enumerate() {
                let (was, is) = (stale & (1 << i) != 0, r.is_stale(i));
                // The start (all stale until the first answers) is not news.
                if is && !was && sent > 0 {
                    warn!(tile = tile.name(), port = %set.ports[i], "supply stale (no good answer to its last query)");
                } else if was && !is && sent > 0 {
                    info!(tile = tile.name(), port = %set.ports[i], "supply answering again");
                }
            }
            stale = r.stale;
            reports.send(&r)?;
            sent += 1;
        }
        if rec::replay::run_finished(&mut trial)? {
            service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
            stop.request();
            break;
        }
    }
    for (tile, c) in TILES.iter().zip(monitor.counts()) {
        info!(tile = tile.name(), counts = ?c, "supply");
    }
    info!(reports = sent, "tile monitor stopped");
    Ok(())
}
