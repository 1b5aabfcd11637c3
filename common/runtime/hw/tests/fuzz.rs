//! Bounded fuzzing of the serial line parsers (proptest, fixed case counts): the frame check,
//! the sensor board's and motor board's bodies, the SCPI current reading, the calibration
//! file and the line splitter, fed arbitrary bytes and mutated good lines, never panic; every
//! rejection is a `Reject` (or a `CalibrationError` naming the file), and every accepted
//! frame carries values within the documented ranges.
use hw::frame::{seal, unseal};
use hw::port::{Line, LineReader, Port};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::io;
use std::time::{Duration, Instant};

/// A port that hands out scripted chunks, then times out.
struct Script(Vec<Vec<u8>>);

impl io::Read for Script {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.0.is_empty() {
            return Err(io::Error::new(io::ErrorKind::TimedOut, "script done"));
        }
        let mut c = self.0.remove(0);
        let n = c.len().min(buf.len());
        buf[..n].copy_from_slice(&c[..n]);
        if n < c.len() {
            self.0.insert(0, c.split_off(n));
        }
        Ok(n)
    }
}
impl io::Write for Script {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        Ok(b.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}
impl Port for Script {
    fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }
    fn discard_input(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Every parser on one line's bytes (the body if the frame checks out, else the raw text):
/// the answer is an `Ok` with checked values or a `Reject`; a panic is the failure.
fn every_parser(line: &[u8]) -> Result<(), TestCaseError> {
    let body = match unseal(line) {
        Ok(b) => b.to_string(),
        Err(_) => String::from_utf8_lossy(line).into_owned(),
    };
    if let Ok(f) = hw::sensors::parse(&body) {
        prop_assert!(f.ldr_ohm.iter().all(|&r| r >= 1));
        prop_assert!(f.ir.iter().chain(&f.bumper).all(|&b| b <= 1));
    }
    let _ = hw::motor::parse_command(&body);
    let _ = hw::motor::parse_ack(&body);
    if let Ok(a) = hw::tiles::parse_current(&body) {
        let (lo, hi) = hw::tiles::CURRENT_RANGE_A;
        prop_assert!(a.is_finite() && (lo..=hi).contains(&a));
    }
    if let Err(e) = hw::calibration::TileCalibration::parse(&body, "cal.toml") {
        prop_assert!(e.to_string().starts_with("cal.toml"), "{}", e);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, failure_persistence: None, rng_seed: RngSeed::Fixed(13), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_lines(line in proptest::collection::vec(any::<u8>(), 0..120)) {
        every_parser(&line)?;
    }

    #[test]
    fn mutated_good_lines(which in 0usize..4, flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 0..3), cut in any::<Option<usize>>()) {
        let good = ["S,17,1200,30000,450000,0,1,0,1,0", "M,42,F,120,120", "A,42", "+5.120E-02"];
        let mut b = if which < 3 { seal(good[which]).trim_end().as_bytes().to_vec() } else { good[3].as_bytes().to_vec() };
        for (at, x) in flips {
            let i = at % b.len();
            b[i] ^= x;
        }
        if let Some(c) = cut {
            b.truncate(c % (b.len() + 1));
        }
        every_parser(&b)?;
    }

    #[test]
    fn the_line_splitter_keeps_lines_within_its_limit(chunks in proptest::collection::vec(proptest::collection::vec(prop_oneof![any::<u8>(), Just(b'\n')], 0..80), 0..8), max in 1usize..64) {
        let mut port = Script(chunks);
        let mut r = LineReader::new(max);
        let far = Instant::now() + Duration::from_secs(5);
        for _ in 0..1000 {
            match r.read_line(&mut port, far) {
                Ok(Line::Text(t)) => prop_assert!(!t.is_empty() && t.len() <= max && !t.contains(&b'\n')),
                Ok(Line::Overlong { len }) => prop_assert!(len > max),
                Ok(Line::TimedOut) | Err(_) => break,
            }
        }
    }
}
