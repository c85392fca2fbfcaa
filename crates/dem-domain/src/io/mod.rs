//! Sample files, over `std::io::Read` / `std::io::Write` (this crate never opens files).
//!
//! * CSV ([`write_csv`], [`read_csv`], [`read_csv_periodic`]): two files, elements and
//!   bonds, bit-exact round trip.
//! * ParaView PolyData ([`write_vtp`], [`write_vtp_with`]): elements as points, bonds as
//!   lines, ASCII or raw-appended binary.

pub mod csv;
pub mod vtp;

pub use csv::{read_csv, read_csv_periodic, write_csv};
pub use vtp::{VtpFormat, write_vtp, write_vtp_with};
