//! The motor-driver service: motor commands → wheel speeds, failing safe.
//!
//! Back-end `sim`: the wheel targets go to the arena as `MotorState`s, one per physics tick
//! of the next group ([`service::lockstep`]). The logic is [`robot::MotorDriver`]: the newest
//! command applies until it is older than the watchdog time (0.5 s of the graph clock by
//! default), then the wheels stop. A learner that restarts numbers its commands from zero
//! again; a command whose sequence number falls while its stamp rises is taken as such a
//! restart, not as a stale duplicate. When this machine's bridge reports that the learner
//! (on another machine) has lost its liveliness, the wheels stop at once, before the
//! watchdog would, until the learner commands again. On SIGINT/SIGTERM the driver publishes
//! a final stopped state before it exits. With `[run] group_recovery` it writes its part of
//! each group checkpoint before the first clock tick after the barrier
//! ([`service::checkpoint`]), and starts from it on `--resume`.
//!
//! Back-end `serial` ([`serial`]): the same logic on the monotonic clock, the wheel targets
//! sent to the motor board over a serial port with acknowledgements and retries; the
//! watchdog and the shutdown send a stop.

pub mod serial;

use anyhow::Result;
use msgs::{topics, Header, MotorCommand, MotorState, StopReason};
use robot::MotorDriver;
use service::lockstep::{announce, participant_id, process_of_kind, RunSpec, READY};
use service::{checkpoint, Context, Shutdown};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Runs the driver of the process's back-end until a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    use graph::Backend;
    service::dispatch(ctx, stop, &[(Backend::Sim, run_sim), (Backend::Serial, serial::run)])
}

/// The `sim` back-end, in the lockstep protocol of [`service::lockstep`].
fn run_sim(ctx: &Context, stop: &Shutdown) -> Result<()> {
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let local = ctx.bus.local();
    let spec = RunSpec::load(ctx)?;
    let cfg = spec.cfg.sim.motor.clone();
    let mut d = match checkpoint::restore::<Driving>(ctx)? {
        Some((_, state)) => state,
        None => Driving {
            driver: MotorDriver::new(cfg.clone()),
            last_cmd: None,
            reported_stop: false,
            stamp: 0,
            waited_out: false,
        },
    };
    // A group restart's learner numbers its commands from 0 again: they continue the numbers
    // of the commands before the checkpoint, as the uninterrupted run's would.
    let seq_base = d.last_cmd.map_or(0, |c| c.header.seq + 1);
    let mut cut = checkpoint::Cut::of(ctx, &spec);
    let mut trial = if cut.is_some() { Some(local.subscriber(topics::TRIAL)?) } else { None };
    let mut cmds = local.subscriber(topics::MOTOR_CMD)?;
    let mut clock = local.subscriber(topics::CLOCK)?;
    let mut states = local.publisher(topics::MOTOR_STATE)?;
    let mut acks = local.publisher(topics::ack(ctx.name()))?;
    // Processes of other machines appearing and vanishing, from this machine's bridge.
    let mut peers = local.subscriber(topics::PEERS)?;
    let learner_id = process_of_kind(ctx, graph::ProcessKind::Learner).map(|(_, id)| id);
    let me = participant_id(ctx, ctx.name());
    let mut pending = announce(&mut acks, &mut clock, (me, READY), stop, || Ok(false))?;
    let (p, dt) = (spec.period_ticks, spec.dt_ns);
    while !stop.requested() {
        let tick = match pending.take() {
            Some(t) => t,
            None => match service::recv(&mut clock, Duration::from_millis(100))? {
                Some(t) => t,
                None => continue,
            },
        };
        let t = tick.header.stamp_ns;
        if let (Some(cut), Some(trial)) = (cut.as_mut(), trial.as_mut()) {
            cut.before(trial, t, || &d)?;
        }
        d.stamp = t;
        note_peers(&mut peers, learner_id, &mut d.driver, Some(t))?;
        // From the second group on, the learner answers the sample stamped t with a command.
        if tick.tick > 0 {
            let got = await_command(&mut cmds, &mut d, (&cfg, seq_base), t, spec.timeout, stop)?;
            if !got && !d.waited_out {
                warn!(stamp_s = t as f64 * 1e-9, "no motor command for this sample; the watchdog decides");
            }
            d.waited_out = !got;
        }
        publish_group(&mut states, &mut d.driver, d.last_cmd.as_ref(), &mut d.reported_stop, t, p, dt)?;
    }
    // Fail safe on the way out.
    states.send(&MotorState {
        header: Header::new(0, d.stamp),
        stop_reason: StopReason::Shutdown as u8,
        ..MotorState::default()
    })?;
    info!(stale_updates = d.driver.stale_count(), rx = ?cmds.stats(), "motor driver stopped, wheels stopped");
    Ok(())
}

/// The simulated driver's state between groups (its part of a group checkpoint).
#[derive(serde::Serialize, serde::Deserialize)]
struct Driving {
    driver: MotorDriver,
    /// The newest command taken (its number continued past a group restart).
    last_cmd: Option<MotorCommand>,
    /// Whether the watchdog's stop was reported, and whether the last wait ran out.
    reported_stop: bool,
    waited_out: bool,
    /// The newest group's stamp.
    stamp: u64,
}

/// Takes every command that arrives (its number raised by `seq_base`), until one answers
/// the sample stamped `t` (`true`) or `timeout` passes (`false`: the watchdog decides).
fn await_command(
    cmds: &mut bus::Subscriber<MotorCommand, bus::Local>,
    d: &mut Driving,
    (cfg, seq_base): (&robot::MotorConfig, u64),
    t: u64,
    timeout: Duration,
    stop: &Shutdown,
) -> Result<bool> {
    let waited = service::recv_until(cmds, Instant::now() + timeout, stop, |mut c| {
        c.header.seq += seq_base;
        take(&mut d.driver, cfg, &mut d.last_cmd, &c);
        Ok(c.header.stamp_ns >= t)
    })?;
    Ok(waited.done())
}

/// The wheel targets of the `p` ticks of the group starting at `t` (`dt` apart), saying once
/// when the watchdog stops the wheels.
fn publish_group(
    states: &mut bus::Publisher<MotorState, bus::Local>,
    driver: &mut MotorDriver,
    last_cmd: Option<&MotorCommand>,
    reported_stop: &mut bool,
    t: u64,
    p: u64,
    dt: u64,
) -> Result<()> {
    for k in 0..p {
        let (_, state) = driver.update(t + k * dt);
        let stopped = state.stop_reason() == StopReason::Watchdog && last_cmd.is_some();
        if stopped && !*reported_stop {
            let last_cmd_s = last_cmd.map(|c| c.header.stamp_ns as f64 * 1e-9).unwrap_or(0.0);
            warn!(at_s = (t + k * dt) as f64 * 1e-9, last_cmd_s, "watchdog: commands stale, wheels stopped");
        }
        *reported_stop = stopped;
        states.send(&state)?;
    }
    Ok(())
}

/// Reads what this machine's bridge says about the other machines' processes: the learner
/// gone stops the wheels at once (before the watchdog would), until it commands again.
/// `at_ns`: the graph clock's time, when there is one, for the log.
pub(crate) fn note_peers(
    peers: &mut bus::Subscriber<msgs::PeerStatus, bus::Local>,
    learner_id: Option<u32>,
    driver: &mut MotorDriver,
    at_ns: Option<u64>,
) -> Result<()> {
    while let Some(st) = peers.try_recv()? {
        if Some(st.participant) != learner_id {
            continue;
        }
        if st.is_alive() {
            info!("learner reachable again");
        } else {
            const LOST: &str = "learner lost (its liveliness token vanished): wheels stopped";
            match at_ns {
                Some(t) => warn!(at_s = t as f64 * 1e-9, "{LOST}"),
                None => warn!("{LOST}"),
            }
            driver.peer_lost();
        }
    }
    Ok(())
}

/// Takes a command, treating a fall in sequence number with a later stamp as a restarted
/// learner (its publisher numbers from zero again).
pub(crate) fn take(
    driver: &mut MotorDriver,
    cfg: &robot::MotorConfig,
    last: &mut Option<MotorCommand>,
    c: &MotorCommand,
) {
    if let Some(prev) = last {
        if c.header.seq <= prev.header.seq && c.header.stamp_ns > prev.header.stamp_ns {
            info!("learner restarted (command numbers begin again)");
            *driver = MotorDriver::new(cfg.clone());
        }
    }
    if driver.on_command(c) {
        *last = Some(*c);
    }
}
