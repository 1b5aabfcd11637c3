//! The rig's serial devices: the sensor board, the motor board and the tile monitor's power
//! supplies — their line protocols and drivers (docs/hardware.md).
//!
//! Everything is written over a byte [`port::Port`] (a `Read + Write` with a timeout)
//! opened by an [`port::Opener`], so the drivers run against pseudo-terminals in tests
//! ([`pty`]) and against real serial ports (the `serialport` crate) in the services. A
//! [`port::Link`] reopens a lost port with back-off. The drivers turn device traffic into
//! the rig's messages: [`sensors::SensorLink`] → `SensorSample`, [`tiles::TileMonitorSerial`]
//! → `TileReport`, and [`motor::MotorLink`] sends the motor driver's wheel targets. Nothing
//! received panics: every refused line is a typed [`frame::Rejection`] naming the port and
//! the line, counted and logged.
//!
//! ```
//! use hw::port::{Backoff, Link};
//! use hw::pty::{FakeDevice, TempDir};
//! use hw::sensors::{encode, SensorFrame, SensorLink};
//! use std::time::Duration;
//!
//! let dir = TempDir::new("doc").unwrap();
//! let mut board = FakeDevice::new(dir.path(), "sensors").unwrap();
//! let opener = Box::new(hw::port::SerialOpener { baud: 115_200 });
//! let mut link = SensorLink::new(Link::new(&board.path_str(), opener, Backoff::default()), Duration::from_secs(1));
//! // Open the port before the board speaks (a pty drops nothing, a real line would).
//! assert!(link.next(Duration::from_millis(1), &|| 0).is_none());
//! let f = SensorFrame { seq: 1, ldr_ohm: [1000, 2000, 3000], ir: [0, 1, 0], bumper: [0, 0] };
//! board.write(b"$S,garbage*00\n").unwrap();
//! board.write(encode(&f).as_bytes()).unwrap();
//! let s = link.next(Duration::from_secs(5), &|| 42).unwrap();
//! assert_eq!((s.ldr_ohm, s.ir, s.header.stamp_ns), ([1000.0, 2000.0, 3000.0], [0, 1, 0], 42));
//! assert_eq!(link.counts().bad_checksum, 1);
//! ```
//!
//! # Layout
//! - [`port`]: [`port::Port`], [`port::Opener`], [`port::SerialOpener`], [`port::Link`]
//!   (reopen with [`port::Backoff`]), [`port::LineReader`], [`port::monotonic_ns`].
//! - [`frame`]: `$BODY*CK` framing with an XOR checksum, [`frame::Reject`] and
//!   [`frame::Rejection`].
//! - [`sensors`]: the sensor board's frame and [`sensors::SensorLink`].
//! - [`motor`]: the motor board's commands and acknowledgements, [`motor::MotorLink`].
//! - [`tiles`]: SCPI supplies ([`tiles::Supply`]) and [`tiles::TileMonitorSerial`].
//! - [`calibration`]: the tile monitor's calibration file.
//! - [`pty`]: fake devices on pseudo-terminals.
#![deny(missing_docs)]

pub mod calibration;
pub mod frame;
pub mod motor;
pub mod port;
pub mod pty;
pub mod sensors;
pub mod tiles;
