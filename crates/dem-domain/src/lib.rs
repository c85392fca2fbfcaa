//! Geometry and packing of bonded discrete-element samples of brittle materials.
//!
//! A [`Sample`] is a set of spherical elements (centres, radii, phase ids), the cohesive
//! bonds between them and the container it was packed in. This crate builds samples:
//!
//! * [`pack`]: dense random packing of polydisperse spheres in a cuboid, a cylinder or a
//!   periodic cell (soft-sphere jamming by FIRE minimisation, see [`packing`]);
//! * [`PeriodicCell`]: periodic cuboid cells and the minimum-image geometry every periodic
//!   computation goes through (see [`periodic`]); bonds across the cell faces carry an
//!   image shift ([`Bond::shift`]);
//! * [`bond_to_coordination`]: bonds the closest pairs up to a target mean coordination
//!   number, guaranteeing ≥ 3 bonds per element (see [`bonding`]);
//! * [`place_inclusions`]: non-overlapping spherical inclusions up to ≥ 45 % volume
//!   fraction, assigning elements to the inclusion phase (see [`inclusions`]);
//! * [`CellList`] / [`neighbour_pairs`]: the neighbour search used by all of the above and,
//!   through [`ContactSearch`], by the solvers' contact detection;
//! * element sets for boundary conditions ([`Sample::face_set`], [`Sample::named_set`]) and
//!   descriptors ([`Sample::coordination_number`], [`Sample::fabric_tensor`], ...);
//! * sample files over `std::io` ([`write_csv`], [`read_csv`], [`Snapshot`] and
//!   [`write_pvd`] for ParaView and OVITO, [`write_lammps_data`]), and sample states with
//!   the whole state of their bonds ([`SampleState`], [`write_state`], [`read_state`]).
//!
//! # Architecture invariants
//!
//! * **Geometry only.** This crate knows nothing of mechanics: no stiffness, no material
//!   parameters, no time, no forces between bonded elements. A bond is a pair of indices;
//!   per-bond physical quantities travel as opaque named columns
//!   ([`Sample::bond_fields`]) that other crates fill and read. A [`SampleState`] keeps
//!   what a solver made of a sample as geometry (segment lengths, body-frame directions)
//!   and opaque named numbers (a phase's parameters).
//! * **No files, no configuration.** Formats are written to `std::io::Write` and read from
//!   `std::io::Read`; the crate never opens a path, reads the environment or parses a
//!   configuration language. Parameter structs are plain Rust with documented defaults.
//! * **SI units.** Lengths in m everywhere in the public API.
//! * **Deterministic.** A seed gives a bit-identical sample whatever the number of rayon
//!   threads: parallel work is split into fixed chunks combined in order.
//! * **No panics on user input.** Every bad input is a typed [`DomainError`].
//!
//! # Example
//!
//! ```
//! use dem_domain::{BondingParams, PackingParams, bond_to_coordination, pack};
//!
//! let mut sample = pack(&PackingParams { n_elements: 500, seed: 7, ..Default::default() })?;
//! let report = bond_to_coordination(&mut sample, &BondingParams { target_cn: 6.0, ..Default::default() })?;
//! println!("cn = {:.3}", sample.coordination_number());
//! assert!((sample.coordination_number() - 6.0).abs() < 0.01);
//! assert_eq!(report.n_low_coordination_final, 0);
//! # Ok::<(), dem_domain::DomainError>(())
//! ```

pub mod bonding;
mod cell;
mod error;
pub mod inclusions;
pub mod io;
pub mod packing;
pub mod periodic;
mod plausible;
mod relax;
mod sample;

pub use bonding::{
    BondingParams, BondingReport, LowCoordination, MAX_CN, MIN_CN, bond_to_coordination,
};
pub use cell::{CellList, ContactSearch, neighbour_pairs, neighbour_pairs_periodic};
pub use error::DomainError;
pub use inclusions::{
    InclusionBoundary, InclusionParams, InclusionReport, place_inclusions, set_inclusions,
};
pub use io::{
    BondBreak, BondReference, BondSelection, LammpsBondCoeffs, LammpsBondTypes, LammpsOptions,
    PhaseRecord, Pose, PvdEntry, STATE_VERSION, SampleState, Snapshot, VtpFormat, read_csv,
    read_csv_periodic, read_state, write_box, write_csv, write_lammps_data,
    write_lammps_dump_atoms, write_lammps_dump_bonds, write_pvd, write_state, write_vtp,
    write_vtp_with,
};
pub use packing::{ContainerShape, PackingParams, RadiusDistribution, pack};
pub use periodic::{ImageShift, PeriodicCell};
pub use plausible::{PlausibleLimits, SampleDefect};
pub use sample::{Bond, BondClass, Container, Face, Inclusion, SET_NAMES, Sample};
