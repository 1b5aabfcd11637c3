//! Back-end `serial`: the motor board over a serial port (docs/hardware.md), in real time.
//!
//! The logic is the simulation's [`robot::MotorDriver`], on the machine's monotonic clock:
//! a command is stamped when it arrives (the learner's stamps come from another process's,
//! perhaps another machine's, clock), it applies until it is older than the watchdog time,
//! and a lost learner stops the wheels at once. The wheel targets go to the board whenever
//! they change and again every `repeat_ms` (the board's heartbeat); an unacknowledged
//! command is sent again up to `retries` times, then reported. The watchdog's stop and the
//! shutdown's stop are sent like any command. A `MotorState` is published per send.
use anyhow::{Context as _, Result};
use hw::motor::{MotorLink, WheelCommand};
use hw::port::{monotonic_ns, Backoff, Link, SerialOpener};
use msgs::{topics, Action, Header, MotorCommand, MotorState, StopReason};
use robot::{MotorConfig, MotorDriver};
use service::lockstep::process_of_kind;
use service::{Context, Shutdown};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long one wait for commands lasts: the resolution of the watchdog and the heartbeat.
pub const TICK: Duration = Duration::from_millis(20);

/// Failed sends logged one by one before the log thins to one in a hundred.
const LOG_FIRST: u64 = 10;

/// Drives the board until a stop is requested, then stops the wheels.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let set = ctx.process.serial_settings().context("the serial back-end needs [process.serial]")?;
    let port = set.ports.first().context("[process.serial] port")?;
    let cfg = MotorConfig { watchdog_ns: set.watchdog.as_nanos() as u64, max_wheel_mps: set.max_wheel_mps };
    let mut driver = MotorDriver::new(cfg.clone());
    let local = ctx.bus.local();
    let mut cmds = local.subscriber(topics::MOTOR_CMD)?;
    let mut states = local.publisher(topics::MOTOR_STATE)?;
    let mut peers = local.subscriber(topics::PEERS)?;
    let learner_id = process_of_kind(ctx, graph::ProcessKind::Learner).map(|(_, id)| id);
    let link =
        Link::new(port, Box::new(SerialOpener { baud: set.baud }), Backoff { first: set.reopen, max: set.reopen_max });
    let mut board = MotorLink::new(link, set.timeout, set.retries);
    info!(
        port = %port,
        baud = set.baud,
        watchdog_ms = set.watchdog.as_millis() as u64,
        "motor driver: serial back-end (real time)"
    );
    let mut last_cmd: Option<MotorCommand> = None;
    let mut sent: Option<(WheelCommand, Instant)> = None;
    let (mut failures, mut reported_stop) = (0u64, false);
    let mut send = |board: &mut MotorLink, w: &WheelCommand| match board.send(w) {
        Ok(_) => true,
        Err(e) => {
            failures += 1;
            if failures <= LOG_FIRST || failures.is_multiple_of(100) {
                warn!(failures, counts = ?board.counts(), "motor board: {e}");
            }
            false
        }
    };
    while !stop.requested() {
        // Every command waiting, each stamped on arrival (the wait is the loop's tick).
        let mut next = service::recv(&mut cmds, TICK)?;
        let now = monotonic_ns();
        while let Some(c) = next {
            crate::take(
                &mut driver,
                &cfg,
                &mut last_cmd,
                &MotorCommand { header: Header::new(c.header.seq, now), ..c },
            );
            next = cmds.try_recv()?;
        }
        crate::note_peers(&mut peers, learner_id, &mut driver, None)?;
        let (_, state) = driver.update(monotonic_ns());
        let stopped = state.stop_reason() == StopReason::Watchdog && last_cmd.is_some();
        if stopped && !reported_stop {
            warn!("watchdog: commands stale, wheels stopped");
        }
        reported_stop = stopped;
        let w = WheelCommand::from_mps(
            Action::from_code(state.action).unwrap_or(Action::Stop),
            state.left_mps,
            state.right_mps,
            set.max_wheel_mps,
        );
        if sent.is_none_or(|(prev, at)| prev != w || at.elapsed() >= set.repeat) {
            send(&mut board, &w);
            sent = Some((w, Instant::now()));
            states.send(&state)?;
        }
    }
    // Fail safe on the way out: the board is told to stop, whatever it was doing.
    let ok = send(&mut board, &WheelCommand::STOP);
    states.send(&MotorState {
        header: Header::new(0, monotonic_ns()),
        stop_reason: StopReason::Shutdown as u8,
        ..MotorState::default()
    })?;
    info!(stop_acknowledged = ok, counts = ?board.counts(), "motor driver stopped, wheels stopped");
    Ok(())
}
