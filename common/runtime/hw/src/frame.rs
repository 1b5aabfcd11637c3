//! The framing of the sensor and motor boards' lines: `$BODY*CK`, `CK` the XOR of the
//! bytes of `BODY` as two upper-case hex digits (NMEA 0183's checksum), then `\n`.
//!
//! ```
//! use hw::frame::{seal, unseal};
//! let line = seal("A,7");
//! assert_eq!(line, "$A,7*5A\n");
//! assert_eq!(unseal(line.trim_end().as_bytes()), Ok("A,7"));
//! assert!(unseal(b"$A,7*5B").is_err());
//! ```

/// XOR of the bytes.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

/// `$BODY*CK\n`.
pub fn seal(body: &str) -> String {
    format!("${body}*{:02X}\n", checksum(body.as_bytes()))
}

/// Why a received line was refused (the caller adds the port and the line number:
/// [`Rejection`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Reject {
    /// A byte outside printable ASCII (line noise, a wrong baud rate).
    #[error("not printable ASCII")]
    NotAscii,
    /// No leading `$`.
    #[error("no leading '$'")]
    NotFramed,
    /// A frame cut short: no `*CK`, too few fields, or a frame broken off by the next `$`.
    #[error("truncated frame: {0}")]
    Truncated(&'static str),
    /// Longer than the line limit.
    #[error("over-long line: {len} bytes, limit {max}")]
    Overlong {
        /// Bytes seen.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// The checksum does not match the body.
    #[error("bad checksum: sent {sent}, body gives {computed:02X}")]
    BadChecksum {
        /// As sent (two characters, not always hex).
        sent: String,
        /// As computed.
        computed: u8,
    },
    /// A frame of a kind this side does not read.
    #[error("unexpected frame kind '{0}'")]
    Kind(String),
    /// The wrong number of fields.
    #[error("{got} fields, want {want}")]
    Fields {
        /// Fields found.
        got: usize,
        /// Fields wanted.
        want: usize,
    },
    /// A field that is not a number.
    #[error("{field}: '{text}' is not a number")]
    NotANumber {
        /// The field.
        field: &'static str,
        /// Its text.
        text: String,
    },
    /// A number outside its range.
    #[error("{field}: {value} is outside {min}..={max}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// Smallest accepted.
        min: f64,
        /// Largest accepted.
        max: f64,
    },
}

/// A refused line with its source: the port, the line's number on it, and its text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{port}: line {line}: {reason}: {text:?}")]
pub struct Rejection {
    /// The port's path.
    pub port: String,
    /// 1-based number of the line on that port since the driver started.
    pub line: u64,
    /// Why.
    pub reason: Reject,
    /// The line as received (at most 80 characters, lossy UTF-8).
    pub text: String,
}

impl Rejection {
    /// A rejection of `bytes`, line `line` of `port`.
    pub fn new(port: &str, line: u64, reason: Reject, bytes: &[u8]) -> Rejection {
        let text: String = String::from_utf8_lossy(bytes).chars().take(80).collect();
        Rejection { port: port.to_string(), line, reason, text }
    }
}

/// The body of a `$BODY*CK` line whose checksum holds.
pub fn unseal(line: &[u8]) -> Result<&str, Reject> {
    if !line.iter().all(|b| (0x20..0x7f).contains(b)) {
        return Err(Reject::NotAscii);
    }
    // Printable ASCII is UTF-8.
    let s = std::str::from_utf8(line).map_err(|_| Reject::NotAscii)?;
    let Some(rest) = s.strip_prefix('$') else {
        return Err(if s.contains('$') {
            Reject::Truncated("the line starts inside a frame")
        } else {
            Reject::NotFramed
        });
    };
    if rest.contains('$') {
        return Err(Reject::Truncated("a new frame starts before this one ends"));
    }
    let Some((body, sent)) = rest.rsplit_once('*') else {
        return Err(Reject::Truncated("no '*' checksum"));
    };
    if sent.len() < 2 {
        return Err(Reject::Truncated("checksum cut short"));
    }
    let computed = checksum(body.as_bytes());
    match u8::from_str_radix(sent, 16) {
        Ok(v) if sent.len() == 2 && v == computed => Ok(body),
        _ => Err(Reject::BadChecksum { sent: sent.chars().take(4).collect(), computed }),
    }
}

/// The fields of a body after its kind letter (`S,1,2` → `S`, `[1, 2]`).
pub fn fields<'a>(body: &'a str, kind: &str, want: usize) -> Result<Vec<&'a str>, Reject> {
    let mut it = body.split(',');
    let k = it.next().unwrap_or("");
    if k != kind {
        return Err(Reject::Kind(k.chars().take(8).collect()));
    }
    let f: Vec<&str> = it.collect();
    if f.len() != want {
        return Err(Reject::Fields { got: f.len(), want });
    }
    Ok(f)
}

/// An integer field within `min..=max`.
pub fn int(field: &'static str, text: &str, min: i64, max: i64) -> Result<i64, Reject> {
    // Plain decimal digits with an optional sign: no spaces, no '+' tricks beyond one sign.
    let digits = text.strip_prefix('-').unwrap_or(text);
    if digits.is_empty() || digits.len() > 12 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(Reject::NotANumber { field, text: text.chars().take(16).collect() });
    }
    let v: i64 = text.parse().map_err(|_| Reject::NotANumber { field, text: text.chars().take(16).collect() })?;
    if !(min..=max).contains(&v) {
        return Err(Reject::OutOfRange { field, value: v as f64, min: min as f64, max: max as f64 });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unseal_names_what_is_wrong() {
        let good = seal("S,1,2");
        let good = good.trim_end().as_bytes();
        assert_eq!(unseal(good), Ok("S,1,2"));
        assert_eq!(unseal(b"S,1,2*00"), Err(Reject::NotFramed));
        assert!(matches!(unseal(b"$S,1,2"), Err(Reject::Truncated(_))));
        assert!(matches!(unseal(b"$S,1,2*4"), Err(Reject::Truncated(_))));
        assert!(matches!(unseal(b"$S,1,$S,1,2*40"), Err(Reject::Truncated(_))));
        assert!(matches!(unseal(b"1,2*40$S"), Err(Reject::Truncated(_))));
        assert!(matches!(unseal(b"$S,1,2*ZZ"), Err(Reject::BadChecksum { .. })));
        assert!(
            matches!(unseal(b"$S,1,3*4B"), Err(Reject::BadChecksum { computed, .. }) if computed == checksum(b"S,1,3"))
        );
        assert_eq!(unseal(b"$S,\xff*00"), Err(Reject::NotAscii));
        assert_eq!(unseal(b"$S,\t*00"), Err(Reject::NotAscii));
    }

    #[test]
    fn integers_are_plain_decimal_in_range() {
        assert_eq!(int("x", "-12", -20, 20), Ok(-12));
        for bad in ["", "-", "+1", " 1", "1.0", "0x1", "99999999999999"] {
            assert!(matches!(int("x", bad, -20, 20), Err(Reject::NotANumber { .. })), "{bad:?}");
        }
        assert!(matches!(int("x", "21", -20, 20), Err(Reject::OutOfRange { field: "x", .. })));
    }
}
