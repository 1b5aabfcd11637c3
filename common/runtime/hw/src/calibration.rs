//! The tile monitor's calibration file: each supply's idle level and threshold, written by
//! `lcsbot calibrate tiles GRAPH` beside the graph (`pen.toml` → `pen.tiles.toml`).
//!
//! ```toml
//! version = 1
//!
//! [[supply]]
//! tile = "home"                # home, black, white: one entry each
//! port = "/dev/ttyUSB0"        # must be the port the graph gives this supply
//! idn = "RIGOL TECHNOLOGIES,DP711,DP7A000000001,00.01.05"
//! samples = 50                 # readings taken
//! idle_a = 0.0512              # mean reading with the robot off every monitored tile
//! idle_sd_a = 0.0021           # their standard deviation
//! loaded_a = 0.452             # optional: mean reading with the robot on this tile
//! threshold_a = 0.2516         # above: the robot is on this tile
//! ```
//!
//! The threshold is halfway between the idle and the loaded level when the loaded level was
//! measured, else `max(idle mean + 6 sd, idle max) + margin` ([`threshold`]).
use msgs::Tile;
use serde::{Deserialize, Serialize};
use std::path::Path;
use toml::Spanned;

/// The format's version.
pub const VERSION: u32 = 1;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TileCalibration {
    /// [`VERSION`].
    pub version: u32,
    /// One entry per supply.
    pub supply: Vec<SupplyCalibration>,
}

/// One supply's entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupplyCalibration {
    /// `home`, `black` or `white`.
    pub tile: Spanned<String>,
    /// The port it was calibrated on.
    pub port: String,
    /// Its answer to `*IDN?`.
    #[serde(default)]
    pub idn: String,
    /// Readings taken per level.
    pub samples: u32,
    /// Mean idle reading, A.
    pub idle_a: f64,
    /// Standard deviation of the idle readings, A.
    pub idle_sd_a: f64,
    /// Mean reading with the robot on the tile, A (when measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loaded_a: Option<f64>,
    /// Above this the robot is on the tile, A.
    pub threshold_a: f64,
}

/// A calibration file that cannot be used, with its place.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// Missing or unreadable.
    #[error("{file}: cannot read ({source}); run `lcsbot calibrate tiles GRAPH` first")]
    Read {
        /// The file.
        file: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Wrong at a place.
    #[error("{file}:{line}: {key}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// The key at fault.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// The tile of a name.
pub fn tile_named(name: &str) -> Option<Tile> {
    crate::tiles::TILES.into_iter().find(|t| t.name() == name)
}

impl TileCalibration {
    /// Reads and checks a calibration file.
    pub fn load(path: &Path) -> Result<TileCalibration, CalibrationError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|source| CalibrationError::Read { file: file.clone(), source })?;
        TileCalibration::parse(&text, &file)
    }

    /// Parses and checks calibration text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<TileCalibration, CalibrationError> {
        let line_of = |at: usize| text[..at.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1;
        let invalid = |line, key: String, message: String| CalibrationError::Invalid {
            file: file.to_string(),
            line,
            key,
            message,
        };
        let c: TileCalibration = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(s.start)).unwrap_or(0);
            invalid(line, "(file)".into(), e.message().to_string())
        })?;
        if c.version != VERSION {
            return Err(invalid(0, "version".into(), format!("{} is not version {VERSION}", c.version)));
        }
        for want in crate::tiles::TILES {
            let n = c.supply.iter().filter(|s| s.tile.get_ref() == want.name()).count();
            if n != 1 {
                return Err(invalid(0, "supply".into(), format!("{n} entries for tile '{}', want one", want.name())));
            }
        }
        for (i, s) in c.supply.iter().enumerate() {
            let line = line_of(s.tile.span().start);
            let key = |k: &str| format!("supply[{i}].{k}");
            if tile_named(s.tile.get_ref()).is_none() {
                return Err(invalid(line, key("tile"), format!("'{}' is not home, black or white", s.tile.get_ref())));
            }
            for (k, v) in [("idle_a", s.idle_a), ("idle_sd_a", s.idle_sd_a), ("threshold_a", s.threshold_a)] {
                if !v.is_finite() || v < crate::tiles::CURRENT_RANGE_A.0 || v > crate::tiles::CURRENT_RANGE_A.1 {
                    return Err(invalid(line, key(k), format!("{v} is not a current in amperes")));
                }
            }
            if s.threshold_a <= s.idle_a {
                return Err(invalid(
                    line,
                    key("threshold_a"),
                    format!("{} A is not above the idle level {} A", s.threshold_a, s.idle_a),
                ));
            }
        }
        Ok(c)
    }

    /// The entry of a tile.
    pub fn of(&self, tile: Tile) -> Option<&SupplyCalibration> {
        self.supply.iter().find(|s| s.tile.get_ref() == tile.name())
    }

    /// The file's text, with a header saying what made it.
    pub fn to_text(&self, made_by: &str) -> Result<String, toml::ser::Error> {
        Ok(format!(
            "# Tile-monitor calibration (docs/hardware.md), written by {made_by}.\n# Idle: the robot off every monitored tile.\n{}",
            toml::to_string(self)?
        ))
    }
}

/// Mean, standard deviation and extremes of readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Readings.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (population).
    pub sd: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

/// The statistics of `v` (all zero when empty).
pub fn stats(v: &[f64]) -> Stats {
    if v.is_empty() {
        return Stats { n: 0, mean: 0.0, sd: 0.0, min: 0.0, max: 0.0 };
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let min = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    Stats { n: v.len(), mean, sd, min, max }
}

/// The threshold from the idle readings and, when measured, the loaded level: halfway
/// between them; else `max(mean + 6 sd, max) + margin_a` (the load of the robot's pickups is
/// unknown, so the margin says how much above the idle noise counts as a load).
pub fn threshold(idle: &Stats, loaded_a: Option<f64>, margin_a: f64) -> f64 {
    match loaded_a {
        Some(l) if l > idle.max => 0.5 * (idle.mean + l),
        _ => (idle.mean + 6.0 * idle.sd).max(idle.max) + margin_a,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"version = 1

[[supply]]
tile = "home"
port = "/dev/ttyUSB0"
samples = 10
idle_a = 0.05
idle_sd_a = 0.001
threshold_a = 0.2

[[supply]]
tile = "black"
port = "/dev/ttyUSB1"
samples = 10
idle_a = 0.05
idle_sd_a = 0.001
loaded_a = 0.45
threshold_a = 0.25

[[supply]]
tile = "white"
port = "/dev/ttyUSB2"
samples = 10
idle_a = 0.05
idle_sd_a = 0.001
threshold_a = 0.2
"#;

    #[test]
    fn the_file_round_trips_and_bad_values_name_their_place() {
        let c = TileCalibration::parse(GOOD, "pen.tiles.toml").unwrap();
        assert_eq!(c.of(Tile::Black).map(|s| s.threshold_a), Some(0.25));
        let again = TileCalibration::parse(&c.to_text("a test").unwrap(), "again.toml").unwrap();
        assert_eq!(again.supply.len(), 3);
        assert_eq!(again.of(Tile::Black).and_then(|s| s.loaded_a), Some(0.45));
        let e = TileCalibration::parse(&GOOD.replace("threshold_a = 0.25", "threshold_a = 0.01"), "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.toml:12: supply[1].threshold_a: 0.01 A is not above"), "{e}");
        let e = TileCalibration::parse(&GOOD.replace("\"white\"", "\"home\""), "p.toml").unwrap_err().to_string();
        assert!(e.contains("2 entries for tile 'home'"), "{e}");
        let e = TileCalibration::parse(&GOOD.replace("samples = 10\nidle_a = 0.05\nidle_sd_a = 0.001\nthreshold_a = 0.2\n\n[[supply]]\ntile = \"black\"", "samples = 10\nidle_a = 0.05\nidle_sd_a = 0.001\nthreshold_a = 0.2\nbogus = 1\n\n[[supply]]\ntile = \"black\""), "p.toml").unwrap_err().to_string();
        assert!(e.starts_with("p.toml:10:") && e.contains("bogus"), "{e}");
        let e = TileCalibration::load(Path::new("/nonexistent/pen.tiles.toml")).unwrap_err().to_string();
        assert!(e.contains("lcsbot calibrate tiles"), "{e}");
    }

    #[test]
    fn thresholds_sit_between_the_levels_or_above_the_idle_noise() {
        let idle = stats(&[0.04, 0.05, 0.06]);
        assert!((threshold(&idle, Some(0.45), 0.05) - 0.25).abs() < 1e-12);
        let t = threshold(&idle, None, 0.05);
        assert!((t - (0.05 + 6.0 * idle.sd + 0.05)).abs() < 1e-12, "{t}");
        // A "loaded" level inside the idle noise is no level: fall back to the margin.
        assert_eq!(threshold(&idle, Some(0.055), 0.05), t);
    }
}
