//! dem-domain (under construction).

pub mod bonding;
mod cell;
mod error;
pub mod inclusions;
pub mod packing;
mod relax;
mod sample;

pub use bonding::{BondingParams, BondingReport, LowCoordination, bond_to_coordination};
pub use cell::{CellList, neighbour_pairs};
pub use error::DomainError;
pub use inclusions::{InclusionBoundary, InclusionParams, InclusionReport, place_inclusions};
pub use packing::{ContainerShape, PackingParams, RadiusDistribution, pack};
pub use sample::{Bond, BondClass, Container, Face, Inclusion, SET_NAMES, Sample};
