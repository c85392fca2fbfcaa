//! LAMMPS data files (`read_data`) of a sample, for atom style `bpm/sphere`.
//!
//! Atoms are the elements: `atom-ID molecule-ID atom-type diameter density x y z`, with
//! atom type = phase + 1, molecule 1, SI units (`units si`). Bonds carry a type: by
//! default one per bond class ([`LammpsBondTypes::ByClass`]: 1 matrix, 2 inclusion, 3
//! interface, 4 bridge), so an input script gives each class its `bond_coeff`; or any
//! numbering the caller makes, e.g. one type per bond for a per-bond stiffness
//! ([`LammpsBondTypes::PerBond`]). This crate knows no stiffness: the coefficients are the
//! input script's (docs/experiments.md maps the cohesive beam onto `bpm/rotational`).
//!
//! The box is the periodic cell (elements at their images inside it; bonds across a face
//! are found by LAMMPS as minimum images, which is why the cell must be periodic in the
//! input script too), or the container's bounding box grown to hold every sphere.

use std::io::{BufWriter, Write};

use glam::DVec3;

use crate::error::{DomainError, check_positive};
use crate::sample::Sample;

/// The `bond type` column of a data file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LammpsBondTypes<'a> {
    /// 1 matrix, 2 inclusion, 3 interface, 4 bridge (an interface between two inclusions,
    /// [`Sample::is_bridge`]); four bond types are always declared.
    #[default]
    ByClass,
    /// The caller's type of each bond (≥ 1); as many bond types are declared as the largest.
    PerBond(&'a [u32]),
}

/// What [`write_lammps_data`] writes besides the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct LammpsOptions<'a> {
    /// Element density, kg/m³ (> 0). Default 2500 (glass).
    pub density_kg_m3: f64,
    /// Bond types. Default [`LammpsBondTypes::ByClass`].
    pub bond_types: LammpsBondTypes<'a>,
    /// The first line of the file (a comment to LAMMPS; one line).
    pub title: String,
}

impl Default for LammpsOptions<'_> {
    fn default() -> Self {
        Self {
            density_kg_m3: 2500.0,
            bond_types: LammpsBondTypes::ByClass,
            title: "dem sample".into(),
        }
    }
}

/// Writes `sample` as a LAMMPS data file; see the [module documentation](self).
///
/// # Errors
/// [`DomainError::InvalidParameter`] for a non-positive density; [`DomainError::FieldLength`]
/// unless per-bond types are one per bond, [`DomainError::FieldShape`] for a type 0;
/// [`DomainError::Io`] from the writer.
pub fn write_lammps_data<W: Write>(
    sample: &Sample,
    options: &LammpsOptions<'_>,
    writer: W,
) -> Result<(), DomainError> {
    check_positive("density_kg_m3", options.density_kg_m3)?;
    let m = sample.bonds.len();
    let types: Vec<u32> = match options.bond_types {
        LammpsBondTypes::ByClass => (0..m)
            .map(|b| {
                if sample.is_bridge(b) {
                    4
                } else {
                    u32::from(sample.bond_class(b).code()) + 1
                }
            })
            .collect(),
        LammpsBondTypes::PerBond(t) => {
            if t.len() != m {
                return Err(DomainError::FieldLength {
                    field: "bond_types".into(),
                    per: "bond",
                    count: m,
                    components: 1,
                    expected: m,
                    got: t.len(),
                });
            }
            if t.contains(&0) {
                return Err(DomainError::FieldShape {
                    field: "bond_types".into(),
                    reason: "LAMMPS numbers bond types from 1".into(),
                });
            }
            t.to_vec()
        }
    };
    let n_bond_types = match options.bond_types {
        LammpsBondTypes::ByClass => 4,
        LammpsBondTypes::PerBond(_) => types.iter().copied().max().unwrap_or(1),
    };
    let n_atom_types = sample
        .phases
        .iter()
        .copied()
        .max()
        .map_or(1, |p| u32::from(p) + 1);
    let positions: Vec<DVec3> = match sample.periodic_cell() {
        Some(cell) => sample.positions.iter().map(|&p| cell.wrap(p)).collect(),
        None => sample.positions.clone(),
    };
    let (lo, hi) = match sample.periodic_cell() {
        Some(cell) => (DVec3::ZERO, cell.lengths()),
        None => {
            let (mut lo, mut hi) = sample.container.aabb();
            for (p, r) in positions.iter().zip(&sample.radii) {
                lo = lo.min(*p - DVec3::splat(*r));
                hi = hi.max(*p + DVec3::splat(*r));
            }
            // A margin keeps spheres that move a little inside a fixed (`f`) boundary.
            let pad = 0.05 * (hi - lo).max_element();
            (lo - DVec3::splat(pad), hi + DVec3::splat(pad))
        }
    };
    let mut w = BufWriter::new(writer);
    writeln!(w, "{}", options.title.replace(['\n', '\r'], " "))?;
    writeln!(w)?;
    writeln!(w, "{} atoms", sample.len())?;
    writeln!(w, "{n_atom_types} atom types")?;
    writeln!(w, "{m} bonds")?;
    writeln!(w, "{n_bond_types} bond types")?;
    writeln!(w)?;
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        writeln!(w, "{:?} {:?} {name}lo {name}hi", lo[a], hi[a])?;
    }
    writeln!(w)?;
    writeln!(w, "Atoms # bpm/sphere")?;
    writeln!(w)?;
    for (e, p) in positions.iter().enumerate() {
        writeln!(
            w,
            "{} 1 {} {:?} {:?} {:?} {:?} {:?}",
            e + 1,
            u32::from(sample.phases[e]) + 1,
            2.0 * sample.radii[e],
            options.density_kg_m3,
            p.x,
            p.y,
            p.z
        )?;
    }
    if m > 0 {
        writeln!(w)?;
        writeln!(w, "Bonds")?;
        writeln!(w)?;
        for (b, bond) in sample.bonds.iter().enumerate() {
            writeln!(w, "{} {} {} {}", b + 1, types[b], bond.i + 1, bond.j + 1)?;
        }
    }
    w.flush()?;
    Ok(())
}
