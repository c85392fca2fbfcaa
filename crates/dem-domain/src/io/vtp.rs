//! The one-file ParaView PolyData of a sample: elements as points, bonds as lines.
//!
//! Elements are points with point data `radius` (m), `phase` and the rest of a
//! [`Snapshot`]'s point arrays; bonds are two-point lines with cell
//! data `bond`, `class` (0 matrix, 1 inclusion, 2 interface, 3 bridge) plus any per-bond f64
//! fields the caller passes (e.g. `broken`, `stress`). A periodic sample's bonds are drawn
//! inside the cell, cut where they cross a face. In ParaView, show the points with a
//! *Point Gaussian* or *Glyph* (sphere, scale by `radius`) representation.

use std::io::Write;

use crate::error::DomainError;
use crate::io::snapshot::{BondSelection, Snapshot};
use crate::io::vtk::VtpFormat;
use crate::sample::Sample;

/// Writes `sample` as ASCII VTK XML PolyData; see [`write_vtp_with`].
///
/// # Errors
/// [`DomainError::FieldLength`] when an extra field does not have one value per bond,
/// [`DomainError::FieldShape`] for a reserved or repeated name; [`DomainError::Io`] from
/// the writer.
pub fn write_vtp<W: Write>(
    sample: &Sample,
    extra_bond_fields: &[(&str, &[f64])],
    writer: W,
) -> Result<(), DomainError> {
    write_vtp_with(sample, extra_bond_fields, VtpFormat::Ascii, writer)
}

/// Writes `sample` as VTK XML PolyData in the given encoding: the bonds of
/// [`Snapshot::write_bonds`] with one Float64 cell array per `extra_bond_fields` entry (one
/// value per bond).
///
/// # Errors
/// As [`write_vtp`].
pub fn write_vtp_with<W: Write>(
    sample: &Sample,
    extra_bond_fields: &[(&str, &[f64])],
    format: VtpFormat,
    writer: W,
) -> Result<(), DomainError> {
    let mut snap = Snapshot::new(sample);
    for (name, v) in extra_bond_fields {
        snap = snap.bond_field(name, 1, v)?;
    }
    snap.write_bonds(BondSelection::All, format, writer)
}
