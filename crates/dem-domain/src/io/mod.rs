//! Sample files, over `std::io::Read` / `std::io::Write` (this crate never opens files).
//!
//! * CSV ([`write_csv`], [`read_csv`], [`read_csv_periodic`]): two files, elements and
//!   bonds, bit-exact round trip.
//! * ParaView / OVITO PolyData ([`Snapshot`], [`write_box`], [`write_pvd`]): elements as
//!   points with vertex cells, bonds as lines (a periodic cell's drawn inside the cell),
//!   named point and bond fields, the crack pattern as its own file, time series as `.pvd`
//!   collections; ASCII or raw-appended binary. [`write_vtp`] is the one-file shorthand.
//! * Sample states ([`write_state`], [`read_state`]): a bonded sample with every bond's
//!   reference geometry, alive flags and breaks, the current poses, the periodic cell and the
//!   phases' parameters, in a JSON header and two CSV files, bit-exact round trip.
//! * LAMMPS data files ([`write_lammps_data`]), atom style `bpm/sphere`.

pub mod csv;
pub mod lammps;
pub mod pvd;
pub mod snapshot;
pub mod state;
mod vtk;
pub mod vtp;

pub use csv::{read_csv, read_csv_periodic, write_csv};
pub use lammps::{
    LammpsBondCoeffs, LammpsBondTypes, LammpsOptions, write_lammps_data, write_lammps_dump_atoms,
    write_lammps_dump_bonds,
};
pub use pvd::{PvdEntry, write_pvd};
pub use snapshot::{BondSelection, Snapshot, write_box};
pub use state::{
    BondBreak, BondReference, PhaseRecord, Pose, STATE_VERSION, SampleState, read_state,
    write_state,
};
pub use vtk::VtpFormat;
pub use vtp::{write_vtp, write_vtp_with};
