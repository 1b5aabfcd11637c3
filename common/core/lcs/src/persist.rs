//! Exact save/load of a whole learner state.
//!
//! Format (version 1): a text header of five lines, then the payload.
//!
//! ```text
//! LCSBOT-LCS-STATE
//! version 1
//! kind xcs-ternary
//! length 12345
//! fnv1a64 0123456789abcdef
//! <payload: `length` bytes of JSON>
//! ```
//!
//! The payload is serde JSON with round-trip-exact floats; the checksum is
//! FNV-1a 64 over the payload bytes. Truncation, trailing bytes, a wrong
//! checksum, a different kind or version are each a typed [`StateError`].
//!
//! The header and its checks are an [`Envelope`] (magic, version, kind), the one
//! checksummed format of the workspace: the learner service's checkpoint file is an
//! envelope too, with a magic and kind of its own, around a payload that holds this state.

use std::io::{Read, Write};

use serde::de::DeserializeOwned;
use serde::Serialize;
use thiserror::Error;

/// The magic first line.
pub const MAGIC: &str = "LCSBOT-LCS-STATE";
/// The format version this library writes and reads.
pub const VERSION: u32 = 1;

/// Why a state could not be saved or loaded.
#[derive(Debug, Error)]
pub enum StateError {
    /// Reading or writing failed.
    #[error("state I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The first line is not the magic.
    #[error("not an lcsbot learner state (bad magic)")]
    BadMagic,
    /// A header line is missing or malformed.
    #[error("malformed state header: {0}")]
    Header(String),
    /// Written by another format version.
    #[error("state format version {found} is not supported (this library reads {reads})")]
    Version {
        /// Version found.
        found: u32,
        /// The version read here.
        reads: u32,
    },
    /// A state of another system or condition kind.
    #[error("state holds a `{found}` learner, expected `{expected}`")]
    Kind {
        /// Kind wanted.
        expected: String,
        /// Kind found.
        found: String,
    },
    /// Fewer payload bytes than the header announces.
    #[error("state truncated: {got} of {expected} payload bytes")]
    Truncated {
        /// Announced length.
        expected: usize,
        /// Bytes present.
        got: usize,
    },
    /// Bytes after the payload.
    #[error("{0} unexpected bytes after the state payload")]
    Trailing(usize),
    /// Checksum mismatch: the payload is corrupt.
    #[error("state checksum mismatch (header {expected:016x}, payload {found:016x}): corrupt file")]
    Checksum {
        /// Header checksum.
        expected: u64,
        /// Computed checksum.
        found: u64,
    },
    /// The payload does not decode.
    #[error("state payload does not decode: {0}")]
    Decode(String),
    /// The state cannot be encoded (e.g. a non-finite value).
    #[error("state cannot be encoded: {0}")]
    Encode(String),
    /// The decoded state is inconsistent (e.g. invalid config).
    #[error("state is inconsistent: {0}")]
    Invalid(String),
}

/// A learner whose whole state saves and loads exactly: every system of this crate.
///
/// A loaded learner equals the saved one (`PartialEq`) and continuing it reproduces the
/// uninterrupted run.
pub trait Persist: Sized {
    /// Saves the whole state (population, sets, counters, RNG, config, records).
    fn save<W: Write>(&self, w: &mut W) -> Result<(), StateError>;
    /// Loads a state written by [`Persist::save`], checking its config and its consistency.
    fn load<R: Read>(r: &mut R) -> Result<Self, StateError>;
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A checksummed envelope around a payload: a text header of five lines (`magic`, `version
/// N`, `kind K`, `length L`, `fnv1a64 H`), then the payload's `L` bytes, whose FNV-1a 64 is
/// `H`. What this crate's states are saved in, and the learner service's checkpoint.
///
/// ```
/// use lcs::persist::{Envelope, StateError};
/// let env = Envelope { magic: "EXAMPLE-FILE", version: 3, kind: "notes" };
/// let bytes = env.seal(b"{\"a\":1}");
/// assert!(bytes.starts_with(b"EXAMPLE-FILE\nversion 3\nkind notes\nlength 7\nfnv1a64 "));
/// assert_eq!(env.open(&bytes).unwrap(), b"{\"a\":1}");
/// let mut torn = bytes.clone();
/// torn.pop();
/// assert!(matches!(env.open(&torn), Err(StateError::Truncated { .. })));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Envelope<'a> {
    /// The first line: which kind of file this is.
    pub magic: &'a str,
    /// The format version written, and the only one read.
    pub version: u32,
    /// What the payload holds (a state's system and condition kind, say).
    pub kind: &'a str,
}

impl Envelope<'_> {
    /// The header and `payload`, ready to be written.
    pub fn seal(&self, payload: &[u8]) -> Vec<u8> {
        let (magic, version, kind) = (self.magic, self.version, self.kind);
        let header = format!(
            "{magic}\nversion {version}\nkind {kind}\nlength {}\nfnv1a64 {:016x}\n",
            payload.len(),
            fnv1a64(payload)
        );
        let mut out = Vec::with_capacity(header.len() + payload.len());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(payload);
        out
    }

    /// The payload of `bytes`, once the magic, the version, the kind, the length and the
    /// checksum all check out; else the first that does not, as a [`StateError`].
    pub fn open<'b>(&self, bytes: &'b [u8]) -> Result<&'b [u8], StateError> {
        let magic = self.magic;
        if !bytes.starts_with(magic.as_bytes()) || bytes.get(magic.len()) != Some(&b'\n') {
            return Err(StateError::BadMagic);
        }
        // The header is the first five newline-terminated lines.
        let mut pos = 0;
        let mut header = Vec::with_capacity(5);
        for _ in 0..5 {
            let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
                return Err(StateError::Header("header cut short".into()));
            };
            let line =
                std::str::from_utf8(&bytes[pos..pos + nl]).map_err(|_| StateError::Header("not UTF-8".into()))?;
            header.push(line);
            pos += nl + 1;
        }
        let mut lines = header.into_iter();
        if lines.next() != Some(magic) {
            return Err(StateError::BadMagic);
        }
        let version: u32 =
            header_field(&mut lines, "version")?.parse().map_err(|_| StateError::Header("bad version".into()))?;
        if version != self.version {
            return Err(StateError::Version { found: version, reads: self.version });
        }
        let found = header_field(&mut lines, "kind")?;
        if found != self.kind {
            return Err(StateError::Kind { expected: self.kind.into(), found: found.into() });
        }
        let length: usize =
            header_field(&mut lines, "length")?.parse().map_err(|_| StateError::Header("bad length".into()))?;
        let sum = u64::from_str_radix(header_field(&mut lines, "fnv1a64")?, 16)
            .map_err(|_| StateError::Header("bad checksum field".into()))?;
        let payload = &bytes[pos..];
        if payload.len() < length {
            return Err(StateError::Truncated { expected: length, got: payload.len() });
        }
        if payload.len() > length {
            return Err(StateError::Trailing(payload.len() - length));
        }
        let found = fnv1a64(payload);
        if found != sum {
            return Err(StateError::Checksum { expected: sum, found });
        }
        Ok(payload)
    }
}

/// The envelope of a state of `kind`.
fn state_envelope(kind: &str) -> Envelope<'_> {
    Envelope { magic: MAGIC, version: VERSION, kind }
}

pub(crate) fn save<T: Serialize, W: Write>(state: &T, kind: &str, w: &mut W) -> Result<(), StateError> {
    let payload = serde_json::to_vec(state).map_err(|e| StateError::Encode(e.to_string()))?;
    w.write_all(&state_envelope(kind).seal(&payload))?;
    w.flush()?;
    Ok(())
}

fn header_field<'a>(lines: &mut impl Iterator<Item = &'a str>, name: &str) -> Result<&'a str, StateError> {
    let line = lines.next().ok_or_else(|| StateError::Header(format!("missing `{name}` line")))?;
    line.strip_prefix(name)
        .and_then(|r| r.strip_prefix(' '))
        .ok_or_else(|| StateError::Header(format!("expected `{name} ...`, found {line:?}")))
}

pub(crate) fn load<T: DeserializeOwned, R: Read>(kind: &str, r: &mut R) -> Result<T, StateError> {
    let mut bytes = Vec::new();
    r.read_to_end(&mut bytes)?;
    let payload = state_envelope(kind).open(&bytes)?;
    serde_json::from_slice(payload).map_err(|e| StateError::Decode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn errors_are_typed() {
        let v = vec![1.5f64, 0.1 + 0.2, 1e-300];
        let mut buf = Vec::new();
        save(&v, "test", &mut buf).unwrap();
        let back: Vec<f64> = load("test", &mut buf.as_slice()).unwrap();
        assert_eq!(
            back.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert!(matches!(load::<Vec<f64>, _>("other", &mut buf.as_slice()), Err(StateError::Kind { .. })));
        let cut = &buf[..buf.len() - 3];
        assert!(matches!(load::<Vec<f64>, _>("test", &mut &cut[..]), Err(StateError::Truncated { .. })));
        let mut bad = buf.clone();
        let last = bad.len() - 2;
        bad[last] ^= 1;
        assert!(matches!(load::<Vec<f64>, _>("test", &mut bad.as_slice()), Err(StateError::Checksum { .. })));
        let mut long = buf.clone();
        long.push(b' ');
        assert!(matches!(load::<Vec<f64>, _>("test", &mut long.as_slice()), Err(StateError::Trailing(1))));
        assert!(matches!(load::<Vec<f64>, _>("test", &mut &b"hello\n"[..]), Err(StateError::BadMagic)));
        assert!(matches!(load::<Vec<f64>, _>("test", &mut &b""[..]), Err(StateError::BadMagic)));
        let v2 = String::from_utf8(buf.clone()).unwrap().replace("version 1", "version 2");
        assert!(matches!(
            load::<Vec<f64>, _>("test", &mut v2.as_bytes()),
            Err(StateError::Version { found: 2, reads: 1 })
        ));
        assert!(matches!(load::<Vec<f64>, _>("test", &mut &buf[..30]), Err(StateError::Header(_))));
    }
}
