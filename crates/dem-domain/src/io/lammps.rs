//! LAMMPS files of a sample: data files (`read_data`) for atom style `bpm/sphere`, and
//! `dump custom` / `dump local` text frames of a [`Snapshot`] for OVITO.
//!
//! Atoms are the elements: `atom-ID molecule-ID atom-type diameter density x y z`, with
//! atom type = phase + 1, molecule 1, SI units (`units si`). Bonds carry a type: by
//! default one per bond class ([`LammpsBondTypes::ByClass`]: 1 matrix, 2 inclusion, 3
//! interface, 4 bridge), so an input script gives each class its `bond_coeff`; or any
//! numbering the caller makes, e.g. one type per bond for a per-bond stiffness
//! ([`LammpsBondTypes::PerBond`]), whose coefficients the file then carries in its
//! `Bond Coeffs` section ([`LammpsBondCoeffs`]; `dem_beam::BeamBond::bpm_rotational_coefficients`
//! maps a cohesive beam onto `bpm/rotational`). Broken bonds can be left out
//! ([`LammpsOptions::alive`]): LAMMPS then starts from the damaged sample. The positions are
//! the sample's reference ones, because LAMMPS's bonded particle models take each bond's
//! reference length and directions from the positions at their first run: a deformed
//! sample read by LAMMPS would be stress-free in its deformed shape.
//!
//! The box is the periodic cell (elements at their images inside it; bonds across a face
//! are found by LAMMPS as minimum images, which is why the cell must be periodic in the
//! input script too), or the container's bounding box grown to hold every sphere.
//!
//! The dump frames ([`write_lammps_dump_atoms`], [`write_lammps_dump_bonds`]) are what
//! LAMMPS's `dump custom` and `dump local` write, one timestep each: atoms with `id mol type
//! radius x y z` (current positions, wrapped into a periodic cell), `broken_share` with alive
//! flags, the displacement as `displacement[1..3]` and each of the snapshot's point fields as
//! `name` (one component) or `name[1]`, `name[2]`, … (the velocity as `vx vy vz`, the spin as
//! `omegax omegay omegaz`, LAMMPS's names, which OVITO maps itself); bonds with
//! `index batom1 batom2 bclass alive` (atom ids from 1, `index` the bond's row from 0) and
//! each bond field likewise.

use std::io::{BufWriter, Write};

use glam::DVec3;

use crate::error::{DomainError, check_positive};
use crate::io::snapshot::{BondSelection, Snapshot};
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

/// The `Bond Coeffs` section of a data file: one row of coefficients per bond type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LammpsBondCoeffs<'a> {
    /// The bond style the rows are for, written as the section's comment
    /// (`Bond Coeffs # bpm/rotational`), which `read_data` checks against `bond_style`.
    pub style: &'a str,
    /// Row k holds the coefficients of bond type k + 1 (finite numbers, the same count in
    /// every row).
    pub rows: &'a [Vec<f64>],
}

/// What [`write_lammps_data`] writes besides the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct LammpsOptions<'a> {
    /// Element density, kg/m³ (> 0). Default 2500 (glass).
    pub density_kg_m3: f64,
    /// Bond types. Default [`LammpsBondTypes::ByClass`].
    pub bond_types: LammpsBondTypes<'a>,
    /// The coefficients of each bond type, or none (default: the input script's
    /// `bond_coeff` then gives them).
    pub bond_coeffs: Option<LammpsBondCoeffs<'a>>,
    /// Which bonds are alive, one flag per bond: the broken ones are left out (default:
    /// every bond is written).
    pub alive: Option<&'a [bool]>,
    /// The first line of the file (a comment to LAMMPS; one line).
    pub title: String,
}

impl Default for LammpsOptions<'_> {
    fn default() -> Self {
        Self {
            density_kg_m3: 2500.0,
            bond_types: LammpsBondTypes::ByClass,
            bond_coeffs: None,
            alive: None,
            title: "dem sample".into(),
        }
    }
}

/// Writes `sample` as a LAMMPS data file; see the [module documentation](self).
///
/// # Errors
/// [`DomainError::InvalidParameter`] for a non-positive density; [`DomainError::FieldLength`]
/// unless per-bond types and alive flags are one per bond and there is one coefficient row
/// per bond type; [`DomainError::FieldShape`] for a type 0, rows of different lengths or a
/// coefficient that is not finite; [`DomainError::Io`] from the writer.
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
    if let Some(alive) = options.alive {
        check_count("alive", m, alive.len())?;
    }
    if let Some(c) = options.bond_coeffs {
        check_count_of(
            "bond_coeffs",
            "bond type",
            n_bond_types as usize,
            c.rows.len(),
        )?;
        let width = c.rows.first().map_or(0, Vec::len);
        if c.rows
            .iter()
            .any(|r| r.len() != width || r.iter().any(|v| !v.is_finite()))
        {
            return Err(DomainError::FieldShape {
                field: "bond_coeffs".into(),
                reason: "every row needs the same number of finite coefficients".into(),
            });
        }
    }
    let written: Vec<usize> = (0..m)
        .filter(|&b| options.alive.is_none_or(|a| a[b]))
        .collect();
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
    let (lo, hi) = box_bounds(sample, &positions);
    let mut w = BufWriter::new(writer);
    writeln!(w, "{}", options.title.replace(['\n', '\r'], " "))?;
    writeln!(w)?;
    writeln!(w, "{} atoms", sample.len())?;
    writeln!(w, "{n_atom_types} atom types")?;
    writeln!(w, "{} bonds", written.len())?;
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
    if let Some(c) = options.bond_coeffs {
        writeln!(w)?;
        writeln!(w, "Bond Coeffs # {}", c.style.replace(['\n', '\r'], " "))?;
        writeln!(w)?;
        for (k, row) in c.rows.iter().enumerate() {
            write!(w, "{}", k + 1)?;
            for v in row {
                write!(w, " {v:?}")?;
            }
            writeln!(w)?;
        }
    }
    if !written.is_empty() {
        writeln!(w)?;
        writeln!(w, "Bonds")?;
        writeln!(w)?;
        for (id, &b) in written.iter().enumerate() {
            let bond = sample.bonds[b];
            writeln!(w, "{} {} {} {}", id + 1, types[b], bond.i + 1, bond.j + 1)?;
        }
    }
    w.flush()?;
    Ok(())
}

fn check_count(field: &str, expected: usize, got: usize) -> Result<(), DomainError> {
    check_count_of(field, "bond", expected, got)
}

fn check_count_of(
    field: &str,
    per: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), DomainError> {
    if expected == got {
        return Ok(());
    }
    Err(DomainError::FieldLength {
        field: field.into(),
        per,
        count: expected,
        components: 1,
        expected,
        got,
    })
}

/// The box of a data file or dump frame: the periodic cell, or the container's bounding box
/// grown to hold every sphere at `positions`, plus 5 % so that spheres that move a little
/// stay inside a fixed (`f`) boundary.
fn box_bounds(sample: &Sample, positions: &[DVec3]) -> (DVec3, DVec3) {
    match sample.periodic_cell() {
        Some(cell) => (DVec3::ZERO, cell.lengths()),
        None => {
            let (mut lo, mut hi) = sample.container.aabb();
            for (p, r) in positions.iter().zip(&sample.radii) {
                lo = lo.min(*p - DVec3::splat(*r));
                hi = hi.max(*p + DVec3::splat(*r));
            }
            let pad = 0.05 * (hi - lo).max_element();
            (lo - DVec3::splat(pad), hi + DVec3::splat(pad))
        }
    }
}

/// The `TIMESTEP` and `BOX BOUNDS` items of a dump frame.
fn frame_header<W: Write>(
    w: &mut W,
    snapshot: &Snapshot<'_>,
    timestep: u64,
    count_item: &str,
    count: usize,
    positions: &[DVec3],
) -> Result<(), DomainError> {
    writeln!(w, "ITEM: TIMESTEP\n{timestep}")?;
    writeln!(w, "ITEM: NUMBER OF {count_item}\n{count}")?;
    let (lo, hi, flags) = match snapshot.periodic_cell() {
        Some(cell) => (DVec3::ZERO, cell.lengths(), "pp pp pp"),
        None => {
            let (lo, hi) = box_bounds(snapshot.sample(), positions);
            (lo, hi, "ff ff ff")
        }
    };
    writeln!(w, "ITEM: BOX BOUNDS {flags}")?;
    for a in 0..3 {
        writeln!(w, "{:?} {:?}", lo[a], hi[a])?;
    }
    Ok(())
}

/// The column names of a field: LAMMPS's own for velocity and spin, `name[k]` for the
/// components of others.
fn columns(name: &str, components: usize) -> Vec<String> {
    match (name, components) {
        ("velocity", 3) => ["vx", "vy", "vz"].map(String::from).to_vec(),
        ("spin", 3) => ["omegax", "omegay", "omegaz"].map(String::from).to_vec(),
        (_, 1) => vec![name.to_string()],
        _ => (1..=components).map(|k| format!("{name}[{k}]")).collect(),
    }
}

/// Writes `snapshot`'s elements as one `dump custom` frame at `timestep`; see the [module
/// documentation](self).
///
/// # Errors
/// [`DomainError::Io`] from the writer.
pub fn write_lammps_dump_atoms<W: Write>(
    snapshot: &Snapshot<'_>,
    timestep: u64,
    writer: W,
) -> Result<(), DomainError> {
    let sample = snapshot.sample();
    let n = sample.len();
    let positions: Vec<DVec3> = (0..n).map(|e| snapshot.drawn_position(e)).collect();
    let share = snapshot.broken_share();
    let has_displacement = snapshot.displacement(0).is_some();
    let fields: Vec<(&str, usize, &[f64])> = snapshot.point_fields().collect();
    let mut w = BufWriter::new(writer);
    frame_header(&mut w, snapshot, timestep, "ATOMS", n, &positions)?;
    write!(w, "ITEM: ATOMS id mol type radius x y z")?;
    if share.is_some() {
        write!(w, " broken_share")?;
    }
    if has_displacement {
        write!(w, " displacement[1] displacement[2] displacement[3]")?;
    }
    for (name, c, _) in &fields {
        for col in columns(name, *c) {
            write!(w, " {col}")?;
        }
    }
    writeln!(w)?;
    for (e, p) in positions.iter().enumerate() {
        write!(
            w,
            "{} 1 {} {:?} {:?} {:?} {:?}",
            e + 1,
            u32::from(sample.phases[e]) + 1,
            sample.radii[e],
            p.x,
            p.y,
            p.z
        )?;
        if let Some(share) = &share {
            write!(w, " {:?}", share[e])?;
        }
        if let Some(d) = snapshot.displacement(e) {
            write!(w, " {:?} {:?} {:?}", d.x, d.y, d.z)?;
        }
        for (_, c, values) in &fields {
            for v in &values[c * e..c * (e + 1)] {
                write!(w, " {v:?}")?;
            }
        }
        writeln!(w)?;
    }
    w.flush()?;
    Ok(())
}

/// Writes the bonds of `snapshot` that `which` selects as one `dump local` frame at
/// `timestep`; see the [module documentation](self).
///
/// # Errors
/// [`DomainError::Io`] from the writer.
pub fn write_lammps_dump_bonds<W: Write>(
    snapshot: &Snapshot<'_>,
    timestep: u64,
    which: BondSelection,
    writer: W,
) -> Result<(), DomainError> {
    let sample = snapshot.sample();
    let positions: Vec<DVec3> = (0..sample.len())
        .map(|e| snapshot.drawn_position(e))
        .collect();
    let chosen: Vec<usize> = (0..sample.bonds.len())
        .filter(|&b| match which {
            BondSelection::All => true,
            BondSelection::Intact => snapshot.is_alive(b),
            BondSelection::Broken => snapshot.has_alive() && !snapshot.is_alive(b),
        })
        .collect();
    let fields: Vec<(&str, usize, &[f64])> = snapshot.bond_fields().collect();
    let mut w = BufWriter::new(writer);
    frame_header(
        &mut w,
        snapshot,
        timestep,
        "ENTRIES",
        chosen.len(),
        &positions,
    )?;
    write!(w, "ITEM: ENTRIES index batom1 batom2 bclass alive")?;
    for (name, c, _) in &fields {
        for col in columns(name, *c) {
            write!(w, " {col}")?;
        }
    }
    writeln!(w)?;
    for &b in &chosen {
        let bond = sample.bonds[b];
        let class = if sample.is_bridge(b) {
            3
        } else {
            sample.bond_class(b).code()
        };
        write!(
            w,
            "{b} {} {} {class} {}",
            bond.i + 1,
            bond.j + 1,
            u8::from(snapshot.is_alive(b))
        )?;
        for (_, c, values) in &fields {
            for v in &values[c * b..c * (b + 1)] {
                write!(w, " {v:?}")?;
            }
        }
        writeln!(w)?;
    }
    w.flush()?;
    Ok(())
}
