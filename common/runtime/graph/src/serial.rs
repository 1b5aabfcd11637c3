//! `[process.serial]`: the settings of the `serial` back-ends (docs/hardware.md, "Graph
//! keys").
//!
//! ```toml
//! [[process]]
//! name = "tile-monitor"
//! kind = "tile-monitor"
//! backend = "serial"
//! serial = { ports = ["/dev/ttyUSB0", "/dev/ttyUSB1", "/dev/ttyUSB2"], baud = 9600 }
//! ```
//!
//! Every key but the port(s) has a default per kind; a key another kind reads, or a value out
//! of range, is an error naming the file, the line and the key.
use crate::{ClockMode, ProcessKind, ProcessSpec};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Duration;
use toml::Spanned;

/// The baud rates a port may be set to.
pub const BAUD_RATES: [u32; 11] = [1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600];

/// `[process.serial]` as written (every key optional; see [`SerialSettings`] for the meaning
/// and the defaults).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialSection {
    /// The device of the sensor board or the motor board.
    #[serde(default)]
    pub port: Option<Spanned<String>>,
    /// The tile monitor's three supplies: home, black, white.
    #[serde(default)]
    pub ports: Option<Spanned<Vec<String>>>,
    /// Line speed, bit/s.
    #[serde(default)]
    pub baud: Option<Spanned<u32>>,
    /// Sensors: silence before a stall is reported; tile monitor: per query; motor: per ack.
    #[serde(default)]
    pub timeout_ms: Option<Spanned<u64>>,
    /// Motor: sends of an unacknowledged command after the first.
    #[serde(default)]
    pub retries: Option<Spanned<u32>>,
    /// Motor: the current command is sent again at least this often (the board's heartbeat).
    #[serde(default)]
    pub repeat_ms: Option<Spanned<u64>>,
    /// Motor: staleness of the newest command after which the wheels stop.
    #[serde(default)]
    pub watchdog_ms: Option<Spanned<u64>>,
    /// Motor: largest wheel speed sent, m/s (faster commands are clamped).
    #[serde(default)]
    pub max_wheel_mps: Option<Spanned<f64>>,
    /// Tile monitor: shortest time between two queries of one supply.
    #[serde(default)]
    pub poll_ms: Option<Spanned<u64>>,
    /// Tile monitor: failed queries in a row after which a supply's port is reopened.
    #[serde(default)]
    pub fail_limit: Option<Spanned<u32>>,
    /// First wait before reopening a lost port (doubling up to `reopen_max_ms`).
    #[serde(default)]
    pub reopen_ms: Option<Spanned<u64>>,
    /// Longest wait between two attempts to reopen a lost port.
    #[serde(default)]
    pub reopen_max_ms: Option<Spanned<u64>>,
}

/// The checked settings of a `serial` back-end, defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    /// The port(s): one for sensors and motor driver; home, black, white for the tile monitor.
    pub ports: Vec<String>,
    /// Line speed, bit/s (default 115200; 9600 for the tile monitor's supplies).
    pub baud: u32,
    /// Sensors: silence before a stall is reported (500 ms); tile monitor: the wait for one
    /// answer (1000 ms); motor: the wait for one acknowledgement (100 ms).
    pub timeout: Duration,
    /// Motor: resends of an unacknowledged command (2).
    pub retries: u32,
    /// Motor: heartbeat period (200 ms).
    pub repeat: Duration,
    /// Motor: watchdog (500 ms).
    pub watchdog: Duration,
    /// Motor: wheel speed limit, m/s (0.5).
    pub max_wheel_mps: f32,
    /// Tile monitor: shortest period of one supply's queries (100 ms).
    pub poll: Duration,
    /// Tile monitor: failures in a row before reopening (3).
    pub fail_limit: u32,
    /// First reopen back-off (500 ms).
    pub reopen: Duration,
    /// Longest reopen back-off (8000 ms).
    pub reopen_max: Duration,
}

/// Which keys a kind reads: (key, kinds).
const KEYS: &[(&str, &[ProcessKind])] = {
    use ProcessKind::{MotorDriver as M, Sensors as S, TileMonitor as T};
    &[
        ("port", &[S, M]),
        ("ports", &[T]),
        ("retries", &[M]),
        ("repeat_ms", &[M]),
        ("watchdog_ms", &[M]),
        ("max_wheel_mps", &[M]),
        ("poll_ms", &[T]),
        ("fail_limit", &[T]),
    ]
};

fn ms(v: &Option<Spanned<u64>>, default: u64) -> Duration {
    Duration::from_millis(v.as_ref().map_or(default, |s| *s.get_ref()))
}

impl SerialSettings {
    /// The settings of a section for a kind (no checks: [`crate::Graph::parse`] made them).
    pub fn resolve(kind: ProcessKind, s: Option<&SerialSection>) -> SerialSettings {
        let d = SerialSection::default();
        let s = s.unwrap_or(&d);
        let tiles = kind == ProcessKind::TileMonitor;
        let ports = match (&s.port, &s.ports) {
            (Some(p), _) => vec![p.get_ref().clone()],
            (None, Some(ps)) => ps.get_ref().clone(),
            (None, None) => Vec::new(),
        };
        SerialSettings {
            ports,
            baud: s.baud.as_ref().map_or(if tiles { 9600 } else { 115_200 }, |b| *b.get_ref()),
            timeout: ms(
                &s.timeout_ms,
                match kind {
                    ProcessKind::TileMonitor => 1000,
                    ProcessKind::MotorDriver => 100,
                    _ => 500,
                },
            ),
            retries: s.retries.as_ref().map_or(2, |r| *r.get_ref()),
            repeat: ms(&s.repeat_ms, 200),
            watchdog: ms(&s.watchdog_ms, 500),
            max_wheel_mps: s.max_wheel_mps.as_ref().map_or(0.5, |v| *v.get_ref() as f32),
            poll: ms(&s.poll_ms, 100),
            fail_limit: s.fail_limit.as_ref().map_or(3, |v| *v.get_ref()),
            reopen: ms(&s.reopen_ms, 500),
            reopen_max: ms(&s.reopen_max_ms, 8000),
        }
    }

    /// The tile monitor's calibration file for a graph file: beside it, named after it
    /// (`pen.toml` → `pen.tiles.toml`), as `lcsbot calibrate tiles` writes it.
    pub fn calibration_path(graph_file: &Path) -> PathBuf {
        let stem = graph_file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "graph".into());
        graph_file.with_file_name(format!("{stem}.tiles.toml"))
    }
}

/// Checks `[process.serial]` against the process's kind and back-end; `invalid(span, key,
/// message)` makes the error (the key relative to the process).
pub(crate) fn check<E>(
    p: &ProcessSpec,
    clock: ClockMode,
    invalid: &dyn Fn(Range<usize>, String, String) -> E,
) -> Result<(), E> {
    let kind = p.kind.name();
    if p.backend == crate::Backend::Serial && clock != ClockMode::Monotonic {
        // A real device does not wait for a lockstep round, nor follow simulated time.
        return Err(invalid(
            p.name.span(),
            "backend".into(),
            format!("the serial back-end runs in real time: graph.clock must be \"monotonic\", not {clock:?}"),
        ));
    }
    let Some(s) = &p.serial else {
        if p.backend == crate::Backend::Serial {
            let want =
                if p.kind == ProcessKind::TileMonitor { "ports = [home, black, white]" } else { "port = \"/dev/...\"" };
            return Err(invalid(
                p.name.span(),
                "serial".into(),
                format!("backend 'serial' needs a [process.serial] table with {want}"),
            ));
        }
        return Ok(());
    };
    if p.backend != crate::Backend::Serial {
        return Err(invalid(
            p.name.span(),
            "serial".into(),
            format!("[process.serial] is read by the serial back-end only (this process's backend is '{}')", p.backend),
        ));
    }
    let given: [(&str, Option<Range<usize>>); 8] = [
        ("port", s.port.as_ref().map(|v| v.span())),
        ("ports", s.ports.as_ref().map(|v| v.span())),
        ("retries", s.retries.as_ref().map(|v| v.span())),
        ("repeat_ms", s.repeat_ms.as_ref().map(|v| v.span())),
        ("watchdog_ms", s.watchdog_ms.as_ref().map(|v| v.span())),
        ("max_wheel_mps", s.max_wheel_mps.as_ref().map(|v| v.span())),
        ("poll_ms", s.poll_ms.as_ref().map(|v| v.span())),
        ("fail_limit", s.fail_limit.as_ref().map(|v| v.span())),
    ];
    for ((key, span), (_, kinds)) in given.into_iter().zip(KEYS) {
        if let Some(span) = span {
            if !kinds.contains(&p.kind) {
                let readers: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
                return Err(invalid(
                    span,
                    format!("serial.{key}"),
                    format!("not a setting of {kind} (read by {} only)", readers.join(", ")),
                ));
            }
        }
    }
    check_values(p, s, invalid)
}

/// The error maker `check` is handed: `invalid(span, key, message)`.
type Invalid<'a, E> = &'a dyn Fn(Range<usize>, String, String) -> E;

/// `serial.KEY`.
fn key(k: &str) -> String {
    format!("serial.{k}")
}

/// Checks the values of a `[process.serial]` table the process may have: the port(s), the
/// baud rate and the ranges of the timings and limits.
fn check_values<E>(p: &ProcessSpec, s: &SerialSection, invalid: Invalid<'_, E>) -> Result<(), E> {
    check_ports(p, s, invalid)?;
    if let Some(b) = &s.baud {
        if !BAUD_RATES.contains(b.get_ref()) {
            let valid: Vec<String> = BAUD_RATES.iter().map(u32::to_string).collect();
            return Err(invalid(
                b.span(),
                key("baud"),
                format!("{} is not a standard rate (valid: {})", b.get_ref(), valid.join(", ")),
            ));
        }
    }
    check_ranges(s, invalid)?;
    let set = SerialSettings::resolve(p.kind, Some(s));
    if set.reopen > set.reopen_max {
        let span = s.reopen_ms.as_ref().map(|v| v.span()).unwrap_or_else(|| p.name.span());
        return Err(invalid(
            span,
            key("reopen_ms"),
            format!("{} ms is longer than reopen_max_ms ({} ms)", set.reopen.as_millis(), set.reopen_max.as_millis()),
        ));
    }
    Ok(())
}

/// The device path (`port`), or the tile monitor's three distinct ones (`ports`).
fn check_ports<E>(p: &ProcessSpec, s: &SerialSection, invalid: Invalid<'_, E>) -> Result<(), E> {
    match (&s.port, &s.ports) {
        (None, None) => {
            let want = if p.kind == ProcessKind::TileMonitor { "ports" } else { "port" };
            Err(invalid(p.name.span(), key(want), "missing: the device path(s) of the serial back-end".into()))
        }
        (Some(port), _) if port.get_ref().trim().is_empty() => {
            Err(invalid(port.span(), key("port"), "an empty device path".into()))
        }
        (_, Some(ports)) => {
            let v = ports.get_ref();
            if v.len() != 3 {
                return Err(invalid(
                    ports.span(),
                    key("ports"),
                    format!("{} port(s): the tile monitor polls three supplies, [home, black, white]", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|s| s.trim().is_empty()) {
                return Err(invalid(ports.span(), key("ports"), format!("entry {i} is an empty device path")));
            }
            for (i, a) in v.iter().enumerate() {
                if v[..i].contains(a) {
                    return Err(invalid(
                        ports.span(),
                        key("ports"),
                        format!("'{a}' is given twice: one port per supply"),
                    ));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The timings, retry counts and the wheel-speed limit within their ranges.
fn check_ranges<E>(s: &SerialSection, invalid: Invalid<'_, E>) -> Result<(), E> {
    let range_u64: [(&str, &Option<Spanned<u64>>, u64, u64); 6] = [
        ("timeout_ms", &s.timeout_ms, 1, 60_000),
        ("repeat_ms", &s.repeat_ms, 10, 10_000),
        ("watchdog_ms", &s.watchdog_ms, 10, 10_000),
        ("poll_ms", &s.poll_ms, 0, 60_000),
        ("reopen_ms", &s.reopen_ms, 1, 600_000),
        ("reopen_max_ms", &s.reopen_max_ms, 1, 600_000),
    ];
    for (k, v, lo, hi) in range_u64 {
        if let Some(v) = v {
            if !(lo..=hi).contains(v.get_ref()) {
                return Err(invalid(v.span(), key(k), format!("{} is outside {lo}..={hi}", v.get_ref())));
            }
        }
    }
    for (k, v, lo, hi) in [("retries", &s.retries, 0, 10), ("fail_limit", &s.fail_limit, 1, 100)] {
        if let Some(v) = v {
            if !(lo..=hi).contains(v.get_ref()) {
                return Err(invalid(v.span(), key(k), format!("{} is outside {lo}..={hi}", v.get_ref())));
            }
        }
    }
    if let Some(v) = &s.max_wheel_mps {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0 && x <= 2.0) {
            return Err(invalid(v.span(), key("max_wheel_mps"), format!("{x} must be in (0, 2] m/s")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::{Graph, SerialSettings};
    use std::time::Duration;

    const HW: &str = r#"[graph]
name = "pen"
clock = "monotonic"

[[process]]
name = "sensors"
kind = "sensors"
backend = "serial"
serial = { port = "/dev/ttyACM0" }

[[process]]
name = "tiles"
kind = "tile-monitor"
backend = "serial"

[process.serial]
ports = ["/dev/ttyUSB0", "/dev/ttyUSB1", "/dev/ttyUSB2"]
timeout_ms = 800

[[process]]
name = "motor"
kind = "motor-driver"
backend = "serial"
serial = { port = "/dev/ttyACM1", retries = 4 }
"#;

    fn err(text: &str) -> String {
        Graph::parse(text, "pen.toml").unwrap_err().to_string()
    }

    #[test]
    fn serial_settings_take_each_kinds_defaults() {
        let g = Graph::parse(HW, "pen.toml").unwrap();
        let s = g.process("sensors").unwrap().serial_settings().unwrap();
        assert_eq!(
            (s.ports, s.baud, s.timeout),
            (vec!["/dev/ttyACM0".to_string()], 115_200, Duration::from_millis(500))
        );
        let t = g.process("tiles").unwrap().serial_settings().unwrap();
        assert_eq!((t.ports.len(), t.baud, t.timeout, t.fail_limit), (3, 9600, Duration::from_millis(800), 3));
        let m = g.process("motor").unwrap().serial_settings().unwrap();
        assert_eq!((m.retries, m.timeout, m.watchdog), (4, Duration::from_millis(100), Duration::from_millis(500)));
        assert_eq!((m.reopen, m.reopen_max), (Duration::from_millis(500), Duration::from_millis(8000)));
        assert_eq!(
            SerialSettings::calibration_path(std::path::Path::new("launch/graphs/pen.toml")),
            std::path::Path::new("launch/graphs/pen.tiles.toml")
        );
    }

    #[test]
    fn bad_serial_keys_name_file_line_and_key() {
        let cases = [
            (
                HW.replace("timeout_ms = 800", "timeout_ms = 0"),
                "pen.toml:18: process 'tiles'.serial.timeout_ms: 0 is outside",
            ),
            (
                HW.replace("timeout_ms = 800", "baud = 1234"),
                "pen.toml:18: process 'tiles'.serial.baud: 1234 is not a standard",
            ),
            (
                HW.replace("\"/dev/ttyUSB2\"]", "]"),
                "pen.toml:17: process 'tiles'.serial.ports: 2 port(s): the tile monitor polls three",
            ),
            (
                HW.replace("\"/dev/ttyUSB2\"", "\"/dev/ttyUSB1\""),
                "pen.toml:17: process 'tiles'.serial.ports: '/dev/ttyUSB1' is given twice",
            ),
            (
                HW.replace("timeout_ms = 800", "retries = 1"),
                "pen.toml:18: process 'tiles'.serial.retries: not a setting of tile-monitor",
            ),
            (
                HW.replace("retries = 4", "retries = 40"),
                "pen.toml:24: process 'motor'.serial.retries: 40 is outside 0..=10",
            ),
            (HW.replace("\"/dev/ttyACM0\"", "\"\""), "pen.toml:9: process 'sensors'.serial.port: an empty device path"),
            (
                HW.replace("serial = { port = \"/dev/ttyACM0\" }\n", ""),
                "pen.toml:6: process 'sensors'.serial: backend 'serial' needs",
            ),
            (
                HW.replace(
                    "backend = \"serial\"\nserial = { port = \"/dev/ttyACM0\" }",
                    "serial = { port = \"/dev/ttyACM0\" }",
                ),
                "pen.toml:6: process 'sensors'.serial: [process.serial] is read by the serial back-end only",
            ),
            (
                HW.replace("retries = 4", "reopen_ms = 9000"),
                "pen.toml:24: process 'motor'.serial.reopen_ms: 9000 ms is longer than reopen_max_ms",
            ),
            (HW.replace("retries = 4", "max_wheel_mps = -1.0"), "pen.toml:24: process 'motor'.serial.max_wheel_mps"),
            (
                HW.replace("clock = \"monotonic\"", "clock = \"lockstep\""),
                "pen.toml:6: process 'sensors'.backend: the serial back-end runs in real time",
            ),
        ];
        for (text, want) in cases {
            let e = err(&text);
            assert!(e.starts_with(want), "want {want:?}\n got {e}");
        }
        // A wrong type and an unknown key are schema errors at their place.
        let e = err(&HW.replace("timeout_ms = 800", "timeout_ms = -5"));
        assert!(e.starts_with("pen.toml:18:") && e.contains("timeout_ms"), "{e}");
        let e = err(&HW.replace("timeout_ms = 800", "parity = \"odd\""));
        assert!(e.starts_with("pen.toml:18:") && e.contains("parity"), "{e}");
    }
}
