//! LDR calibration: bright and dark ends per sensor, then a linear map into [0.2, 0.8].
//!
//! The map is linear in the raw reading (ohms), as the robot's ADC reading was: the dark
//! end maps to 0.2, the bright end to 0.8, and values beyond either end are clamped.
//! Each end is the mean of its readings (100 per end in the trial protocol).
use serde::{Deserialize, Serialize};

/// Lowest scaled value.
pub const SCALED_LO: f64 = 0.2;
/// Highest scaled value.
pub const SCALED_HI: f64 = 0.8;

/// Why a calibration failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    /// No readings for one end.
    #[error("no {0} readings for sensor {1}")]
    NoReadings(&'static str, usize),
    /// The bright end is not brighter (lower resistance) than the dark end.
    #[error("sensor {sensor}: bright end {bright_ohm} Ω is not below dark end {dark_ohm} Ω")]
    NoContrast {
        /// Sensor index.
        sensor: usize,
        /// Mean bright reading, Ω.
        bright_ohm: f64,
        /// Mean dark reading, Ω.
        dark_ohm: f64,
    },
    /// A reading is not a finite positive resistance.
    #[error("sensor {0}: reading {1} is not a finite positive resistance")]
    BadReading(usize, f64),
}

/// Per-sensor bright and dark ends, ohms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Mean reading next to the lamp facing it, Ω (low).
    pub bright_ohm: [f64; 3],
    /// Mean reading facing away from the lamp, Ω (high).
    pub dark_ohm: [f64; 3],
}

impl Calibration {
    /// The calibration from raw bright and dark readings (each `[left, centre, right]`).
    pub fn from_readings(bright: &[[f32; 3]], dark: &[[f32; 3]]) -> Result<Self, CalibrationError> {
        let mean = |rs: &[[f32; 3]], i: usize, what| -> Result<f64, CalibrationError> {
            if rs.is_empty() {
                return Err(CalibrationError::NoReadings(what, i));
            }
            let mut s = 0.0;
            for r in rs {
                let v = f64::from(r[i]);
                if !(v.is_finite() && v > 0.0) {
                    return Err(CalibrationError::BadReading(i, v));
                }
                s += v;
            }
            Ok(s / rs.len() as f64)
        };
        let mut c = Calibration { bright_ohm: [0.0; 3], dark_ohm: [0.0; 3] };
        for i in 0..3 {
            c.bright_ohm[i] = mean(bright, i, "bright")?;
            c.dark_ohm[i] = mean(dark, i, "dark")?;
            if c.bright_ohm[i] >= c.dark_ohm[i] {
                return Err(CalibrationError::NoContrast {
                    sensor: i,
                    bright_ohm: c.bright_ohm[i],
                    dark_ohm: c.dark_ohm[i],
                });
            }
        }
        Ok(c)
    }

    /// Scales one raw reading of sensor `i` into [0.2, 0.8].
    pub fn scale(&self, i: usize, ohm: f32) -> f64 {
        let (b, d) = (self.bright_ohm[i], self.dark_ohm[i]);
        let f = (d - f64::from(ohm)) / (d - b);
        (SCALED_LO + (SCALED_HI - SCALED_LO) * f).clamp(SCALED_LO, SCALED_HI)
    }

    /// Scales the three readings of a sample.
    pub fn scale_all(&self, ohm: &[f32; 3]) -> [f64; 3] {
        [self.scale(0, ohm[0]), self.scale(1, ohm[1]), self.scale(2, ohm[2])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_map_to_band_edges_and_clamp() {
        let bright = vec![[400.0, 500.0, 600.0], [600.0, 500.0, 400.0]];
        let dark = vec![[12_000.0, 10_000.0, 11_000.0]; 3];
        let c = Calibration::from_readings(&bright, &dark).unwrap();
        assert_eq!(c.bright_ohm, [500.0, 500.0, 500.0]);
        for i in 0..3 {
            assert!((c.scale(i, c.bright_ohm[i] as f32) - 0.8).abs() < 1e-9);
            assert!((c.scale(i, c.dark_ohm[i] as f32) - 0.2).abs() < 1e-9);
        }
        // Midway in ohms → 0.5; beyond the ends → clamped.
        assert!((c.scale(1, 5_250.0) - 0.5).abs() < 1e-9);
        assert_eq!(c.scale(1, 100.0), 0.8);
        assert_eq!(c.scale(1, 50_000.0), 0.2);
    }

    #[test]
    fn no_contrast_is_an_error() {
        let r = vec![[1000.0; 3]];
        assert!(matches!(Calibration::from_readings(&r, &r), Err(CalibrationError::NoContrast { sensor: 0, .. })));
        assert_eq!(Calibration::from_readings(&[], &r), Err(CalibrationError::NoReadings("bright", 0)));
    }
}
