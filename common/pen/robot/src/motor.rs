//! The motor-driver service's logic: [`MotorCommand`] → wheel targets, failing safe.
//!
//! The driver keeps the newest command (by sequence number; an older or duplicate one is
//! ignored) and applies it until it goes stale: when the graph clock is more than
//! `watchdog_ns` past the command's stamp, the wheels are stopped
//! ([`StopReason::Watchdog`]). Before the first command the wheels are stopped too. When the
//! learner is known to be gone (its liveliness was lost, [`MotorDriver::peer_lost`]) the
//! wheels stop at once ([`StopReason::PeerLost`]) until a new command is accepted.
use msgs::{Action, Header, MotorCommand, MotorState, StopReason};
use serde::{Deserialize, Serialize};

/// Parameters of the motor driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotorConfig {
    /// Staleness after which the wheels stop, ns of the graph clock (0.5 s default).
    pub watchdog_ns: u64,
    /// Largest wheel speed accepted, m/s; faster commands are clamped.
    pub max_wheel_mps: f32,
}

impl Default for MotorConfig {
    fn default() -> Self {
        Self { watchdog_ns: 500_000_000, max_wheel_mps: 0.5 }
    }
}

/// Wheel targets the driver applies, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelTargets {
    /// Left wheel, m/s.
    pub left_mps: f32,
    /// Right wheel, m/s.
    pub right_mps: f32,
}

/// The fail-safe motor driver.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MotorDriver {
    cfg: MotorConfig,
    last: Option<MotorCommand>,
    seq: u64,
    stale_count: u64,
    peer_lost: bool,
}

impl MotorDriver {
    /// A driver with the wheels stopped.
    pub fn new(cfg: MotorConfig) -> Self {
        Self { cfg, last: None, seq: 0, stale_count: 0, peer_lost: false }
    }
    /// Takes a command; returns false when it was older than (or the same as) the one held.
    pub fn on_command(&mut self, cmd: &MotorCommand) -> bool {
        if let Some(prev) = &self.last {
            if cmd.header.seq <= prev.header.seq {
                return false;
            }
        }
        self.last = Some(*cmd);
        self.peer_lost = false;
        true
    }
    /// The learner is known to be gone: stop the wheels now rather than when its last
    /// command goes stale. The next accepted command lifts this.
    pub fn peer_lost(&mut self) {
        self.peer_lost = true;
    }
    /// How many updates found the command stale.
    pub fn stale_count(&self) -> u64 {
        self.stale_count
    }
    /// The wheel targets at graph time `now_ns`, with the state to publish.
    pub fn update(&mut self, now_ns: u64) -> (WheelTargets, MotorState) {
        let m = self.cfg.max_wheel_mps;
        let (targets, reason, action, cmd_seq) = match &self.last {
            _ if self.peer_lost => {
                (WheelTargets::default(), StopReason::PeerLost, Action::Stop, self.last.map_or(0, |c| c.header.seq))
            }
            None => (WheelTargets::default(), StopReason::Watchdog, Action::Stop, 0),
            Some(c) if now_ns.saturating_sub(c.header.stamp_ns) > self.cfg.watchdog_ns => {
                self.stale_count += 1;
                (WheelTargets::default(), StopReason::Watchdog, Action::Stop, c.header.seq)
            }
            Some(c) if c.action() == Action::Stop => {
                (WheelTargets::default(), StopReason::Commanded, Action::Stop, c.header.seq)
            }
            Some(c) => (
                WheelTargets { left_mps: c.left_mps.clamp(-m, m), right_mps: c.right_mps.clamp(-m, m) },
                StopReason::Running,
                c.action(),
                c.header.seq,
            ),
        };
        let state = MotorState {
            header: Header::new(self.seq, now_ns),
            stop_reason: reason as u8,
            action: action as u8,
            _pad: [0; 6],
            cmd_seq,
            left_mps: targets.left_mps,
            right_mps: targets.right_mps,
        };
        self.seq += 1;
        (targets, state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lost_peer_stops_the_wheels_until_the_next_command() {
        let mut d = MotorDriver::new(MotorConfig::default());
        assert!(d.on_command(&MotorCommand::new(Header::new(0, 1_000_000_000), Action::Forward, 0.3, 0.3)));
        d.peer_lost();
        // Still fresh by the watchdog, stopped all the same.
        let (t, s) = d.update(1_100_000_000);
        assert_eq!(t, WheelTargets::default());
        assert_eq!(s.stop_reason(), StopReason::PeerLost);
        assert_eq!(s.cmd_seq, 0);
        // An old duplicate does not lift it; a new command does.
        assert!(!d.on_command(&MotorCommand::new(Header::new(0, 1_000_000_000), Action::Forward, 0.3, 0.3)));
        assert_eq!(d.update(1_150_000_000).1.stop_reason(), StopReason::PeerLost);
        assert!(d.on_command(&MotorCommand::new(Header::new(1, 1_200_000_000), Action::Forward, 0.2, 0.2)));
        let (t, s) = d.update(1_250_000_000);
        assert_eq!((t.left_mps, s.stop_reason()), (0.2, StopReason::Running));
    }

    #[test]
    fn applies_fresh_commands_and_stops_stale_ones() {
        let mut d = MotorDriver::new(MotorConfig::default());
        let (t, s) = d.update(0);
        assert_eq!(t, WheelTargets::default());
        assert_eq!(s.stop_reason(), StopReason::Watchdog);
        assert!(d.on_command(&MotorCommand::new(Header::new(0, 1_000_000_000), Action::Forward, 0.3, 0.3)));
        let (t, s) = d.update(1_400_000_000);
        assert_eq!(t.left_mps, 0.3);
        assert_eq!(s.stop_reason(), StopReason::Running);
        // 0.5 s is still fresh; one nanosecond more is stale.
        assert_eq!(d.update(1_500_000_000).0.left_mps, 0.3);
        let (t, s) = d.update(1_500_000_001);
        assert_eq!(t, WheelTargets::default());
        assert_eq!(s.stop_reason(), StopReason::Watchdog);
        assert_eq!(d.stale_count(), 1);
        // An old command does not replace a newer one.
        assert!(!d.on_command(&MotorCommand::new(Header::new(0, 1_600_000_000), Action::Left, -0.2, 0.2)));
        // Commanded stop and clamping.
        assert!(d.on_command(&MotorCommand::new(Header::new(1, 2_000_000_000), Action::Stop, 0.3, 0.3)));
        assert_eq!(d.update(2_000_000_000).1.stop_reason(), StopReason::Commanded);
        assert!(d.on_command(&MotorCommand::new(Header::new(2, 2_000_000_000), Action::Wheels, 9.0, -9.0)));
        let (t, _) = d.update(2_000_000_000);
        assert_eq!((t.left_mps, t.right_mps), (0.5, -0.5));
    }
}
