//! Snapshots of a sample for ParaView and OVITO: geometry, per-element and per-bond fields.
//!
//! A [`Snapshot`] borrows a [`Sample`] (reference geometry, phases, bonds, container) and,
//! optionally, the current positions, which bonds are still alive and any number of named
//! f64 fields of 1, 3 or 9 components (scalars, vectors, tensors in row-major order). It
//! writes three kinds of `.vtp` file:
//!
//! * [`Snapshot::write_spheres`]: one point and one vertex cell per element, with the point
//!   arrays. The vertex cells make the elements visible as they are; for spheres use the
//!   *Point Gaussian* representation (Gaussian Radius from the `radius` array: tick "Use
//!   Scale Array", Scale Array `radius`, Gaussian Radius 1) or a *Glyph* filter (Glyph Type
//!   Sphere, Radius 1, Scale Array `radius`, Scale Factor 1, Glyph Mode "All Points").
//! * [`Snapshot::write_bonds`]: the bonds as two-point lines with the cell arrays, a
//!   selection of them ([`BondSelection`]: all, the intact ones, or the broken ones alone,
//!   which draw the crack pattern).
//! * [`write_box`]: the twelve edges of the container's bounding box (the periodic cell).
//!
//! # Arrays
//!
//! Point arrays: `radius` (m), `phase`, `element` (the element's index), `displacement` (m,
//! current − reference position, when current positions are given), `broken_share` (the
//! share of the element's bonds that are broken, when the alive flags are given), then the
//! caller's fields. Cell arrays of the bonds: `bond` (the bond's index in
//! [`Sample::bonds`]), `class` (0 matrix, 1 inclusion, 2 interface, 3 bridge: an interface
//! between two inclusions, [`Sample::is_bridge`], counted as interface in
//! [`crate::BondClass`]), `alive` (1 or 0, when given), then the caller's fields.
//!
//! # Periodic cells
//!
//! In a periodic sample every element is drawn at its image inside the cell (the sample's,
//! or the current one of [`Snapshot::with_cell`] for a stretched cell), and a bond
//! that crosses a cell face is cut where it crosses and each piece is drawn in the cell,
//! from the element to the face and from the opposite face on, so no line runs across the
//! cell. The pieces of one bond carry the same cell arrays (and the same `bond` index); the
//! points where a bond meets a face are extra points with `ghost` = 1 and the point arrays
//! of the element on their piece (elements have `ghost` = 0).
//!
//! # Example
//!
//! A cooled sample's crack pattern, and a collection of two such files:
//!
//! ```
//! use dem_domain::{BondSelection, PackingParams, PvdEntry, Snapshot, VtpFormat};
//!
//! let mut sample = dem_domain::pack(&PackingParams { n_elements: 200, ..Default::default() })?;
//! dem_domain::bond_to_coordination(&mut sample, &Default::default())?;
//! let m = sample.bonds.len();
//! let alive: Vec<bool> = (0..m).map(|b| b % 10 != 0).collect();
//! let break_temperature_c: Vec<f64> =
//!     (0..m).map(|b| if alive[b] { f64::NAN } else { 300.0 }).collect();
//! let snap = Snapshot::new(&sample)
//!     .with_alive(&alive)?
//!     .bond_field("break_temperature_c", 1, &break_temperature_c)?;
//! let (mut cracks, mut spheres, mut pvd) = (Vec::new(), Vec::new(), Vec::new());
//! snap.write_bonds(BondSelection::Broken, VtpFormat::RawAppended, &mut cracks)?;
//! snap.write_spheres(VtpFormat::RawAppended, &mut spheres)?;
//! let entries = [0.0, 1.0].map(|t| PvdEntry { time: t, part: 0, file: format!("cracks_{t}.vtp") });
//! dem_domain::write_pvd(&entries, &mut pvd)?;
//! # Ok::<(), dem_domain::DomainError>(())
//! ```

use std::io::Write;

use glam::DVec3;

use crate::error::DomainError;
use crate::io::vtk::{Array, Data, Piece, VtpFormat, write_piece};
use crate::periodic::PeriodicCell;
use crate::sample::{Container, Sample};

/// Which bonds [`Snapshot::write_bonds`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BondSelection {
    /// Every bond, alive or not (default).
    #[default]
    All,
    /// The bonds still alive (all of them without alive flags).
    Intact,
    /// The broken bonds alone: the crack pattern (none without alive flags).
    Broken,
}

/// A named f64 field: `values.len()` = count × `components`, tuples in element or bond
/// order.
#[derive(Debug, Clone)]
struct Field<'a> {
    name: String,
    components: usize,
    values: &'a [f64],
}

/// Names the writer gives its own arrays; a caller's field may not reuse them.
const RESERVED_POINT: [&str; 6] = [
    "radius",
    "phase",
    "element",
    "ghost",
    "displacement",
    "broken_share",
];
const RESERVED_CELL: [&str; 3] = ["bond", "class", "alive"];

/// The state of a sample to write: its geometry, optional current positions and alive
/// flags, and named point and bond fields. See the [module documentation](self).
#[derive(Debug, Clone)]
pub struct Snapshot<'a> {
    sample: &'a Sample,
    positions: Option<&'a [DVec3]>,
    alive: Option<&'a [bool]>,
    cell: Option<PeriodicCell>,
    point_fields: Vec<Field<'a>>,
    bond_fields: Vec<Field<'a>>,
}

impl<'a> Snapshot<'a> {
    /// The reference configuration of `sample`, with no fields. The sample's own
    /// [`Sample::bond_fields`] are not written unless passed with [`Snapshot::bond_field`].
    pub fn new(sample: &'a Sample) -> Self {
        Self {
            sample,
            positions: None,
            alive: None,
            cell: None,
            point_fields: Vec::new(),
            bond_fields: Vec::new(),
        }
    }

    /// The current element positions (m), one per element; adds the `displacement` array.
    ///
    /// # Errors
    /// [`DomainError::FieldLength`] unless there is one position per element.
    pub fn with_positions(mut self, positions: &'a [DVec3]) -> Result<Self, DomainError> {
        check_len(
            "positions",
            "element",
            self.sample.len(),
            1,
            positions.len(),
        )?;
        self.positions = Some(positions);
        Ok(self)
    }

    /// Which bonds are still alive, one flag per bond; adds the `alive` and `broken_share`
    /// arrays and lets [`BondSelection`] tell intact from broken bonds.
    ///
    /// # Errors
    /// [`DomainError::FieldLength`] unless there is one flag per bond.
    pub fn with_alive(mut self, alive: &'a [bool]) -> Result<Self, DomainError> {
        check_len("alive", "bond", self.sample.bonds.len(), 1, alive.len())?;
        self.alive = Some(alive);
        Ok(self)
    }

    /// The periodic cell as it is now, for a periodic sample whose cell was stretched or
    /// shrunk along its axes (by a macro strain, a free cooling): elements are wrapped and
    /// bonds cut at its faces, and [`Snapshot::write_box`] draws it.
    ///
    /// # Errors
    /// [`DomainError::FieldShape`] for a sample that is not periodic.
    pub fn with_cell(mut self, cell: PeriodicCell) -> Result<Self, DomainError> {
        if self.sample.periodic_cell().is_none() {
            return Err(DomainError::FieldShape {
                field: "cell".into(),
                reason: "the sample is not a periodic cell".into(),
            });
        }
        self.cell = Some(cell);
        Ok(self)
    }

    /// A point field: `components` (1, 3 or 9) values per element, e.g. `velocity` (m/s,
    /// 3) or `stress` (Pa, 9, row-major).
    ///
    /// # Errors
    /// [`DomainError::FieldShape`] for another number of components, an empty or reserved
    /// name or one used twice; [`DomainError::FieldLength`] unless `values.len()` is the
    /// element count × `components`.
    pub fn point_field(
        mut self,
        name: &str,
        components: usize,
        values: &'a [f64],
    ) -> Result<Self, DomainError> {
        let f = field(
            name,
            components,
            values,
            "element",
            self.sample.len(),
            &RESERVED_POINT,
            &self.point_fields,
        )?;
        self.point_fields.push(f);
        Ok(self)
    }

    /// A bond field: `components` (1, 3 or 9) values per bond, e.g. `axial_force_n`,
    /// `failure_ratio` or `break_temperature_c` (NaN for a bond that did not break).
    ///
    /// # Errors
    /// As [`Snapshot::point_field`], per bond.
    pub fn bond_field(
        mut self,
        name: &str,
        components: usize,
        values: &'a [f64],
    ) -> Result<Self, DomainError> {
        let f = field(
            name,
            components,
            values,
            "bond",
            self.sample.bonds.len(),
            &RESERVED_CELL,
            &self.bond_fields,
        )?;
        self.bond_fields.push(f);
        Ok(self)
    }

    /// The sample the snapshot shows.
    pub fn sample(&self) -> &Sample {
        self.sample
    }

    /// The periodic cell the snapshot is drawn in, if the sample is periodic.
    pub(super) fn periodic_cell(&self) -> Option<PeriodicCell> {
        self.cell.or(self.sample.periodic_cell().copied())
    }

    /// Writes the twelve edges of the container's bounding box, or of the current periodic
    /// cell ([`Snapshot::with_cell`]); see [`write_box`].
    ///
    /// # Errors
    /// [`DomainError::Io`] from the writer.
    pub fn write_box<W: Write>(&self, format: VtpFormat, writer: W) -> Result<(), DomainError> {
        match self.periodic_cell() {
            Some(cell) => write_box(&Container::Periodic(cell), format, writer),
            None => write_box(&self.sample.container, format, writer),
        }
    }

    /// The share of each element's bonds that are broken (0 for an element without
    /// bonds), when the alive flags are given.
    pub(super) fn broken_share(&self) -> Option<Vec<f64>> {
        let alive = self.alive?;
        let s = self.sample;
        let (mut broken, mut total) = (vec![0u32; s.len()], vec![0u32; s.len()]);
        for (b, bond) in s.bonds.iter().enumerate() {
            for e in [bond.i as usize, bond.j as usize] {
                total[e] += 1;
                broken[e] += u32::from(!alive[b]);
            }
        }
        Some(
            broken
                .iter()
                .zip(&total)
                .map(|(&b, &t)| {
                    if t == 0 {
                        0.0
                    } else {
                        f64::from(b) / f64::from(t)
                    }
                })
                .collect(),
        )
    }

    /// Whether bond `b` is alive (every bond without alive flags).
    pub(super) fn is_alive(&self, b: usize) -> bool {
        self.alive.is_none_or(|a| a[b])
    }

    /// Whether alive flags were given.
    pub(super) fn has_alive(&self) -> bool {
        self.alive.is_some()
    }

    /// The current − reference position of element `e`, when current positions are given.
    pub(super) fn displacement(&self, e: usize) -> Option<DVec3> {
        self.positions.map(|p| p[e] - self.sample.positions[e])
    }

    /// The caller's point fields: name, components, values.
    pub(super) fn point_fields(&self) -> impl Iterator<Item = (&str, usize, &[f64])> {
        self.point_fields
            .iter()
            .map(|f| (f.name.as_str(), f.components, f.values))
    }

    /// The caller's bond fields: name, components, values.
    pub(super) fn bond_fields(&self) -> impl Iterator<Item = (&str, usize, &[f64])> {
        self.bond_fields
            .iter()
            .map(|f| (f.name.as_str(), f.components, f.values))
    }

    fn position(&self, e: usize) -> DVec3 {
        self.positions.map_or(self.sample.positions[e], |p| p[e])
    }

    /// Where element `e` is drawn: inside the cell in a periodic sample.
    pub(super) fn drawn_position(&self, e: usize) -> DVec3 {
        match self.periodic_cell() {
            Some(cell) => cell.wrap(self.position(e)),
            None => self.position(e),
        }
    }

    /// The point arrays for points whose data come from elements `source`.
    fn point_arrays(&self, source: &[u32]) -> Vec<Array> {
        let s = self.sample;
        let per = |f: &dyn Fn(usize) -> f64| -> Vec<f64> {
            source.iter().map(|&e| f(e as usize)).collect()
        };
        let mut out = vec![
            Array::new("radius", 1, Data::F64(per(&|e| s.radii[e]))),
            Array::new(
                "phase",
                1,
                Data::I32(
                    source
                        .iter()
                        .map(|&e| i32::from(s.phases[e as usize]))
                        .collect(),
                ),
            ),
            Array::new(
                "element",
                1,
                Data::I64(source.iter().map(|&e| i64::from(e)).collect()),
            ),
        ];
        if let Some(p) = self.positions {
            out.push(Array::new(
                "displacement",
                3,
                Data::F64(
                    source
                        .iter()
                        .flat_map(|&e| (p[e as usize] - s.positions[e as usize]).to_array())
                        .collect(),
                ),
            ));
        }
        if let Some(share) = self.broken_share() {
            out.push(Array::new("broken_share", 1, Data::F64(per(&|e| share[e]))));
        }
        for f in &self.point_fields {
            let c = f.components;
            out.push(Array::new(
                &f.name,
                c,
                Data::F64(
                    source
                        .iter()
                        .flat_map(|&e| &f.values[c * e as usize..c * (e as usize + 1)])
                        .copied()
                        .collect(),
                ),
            ));
        }
        out
    }

    /// Writes the elements as points with one vertex cell each and the point arrays.
    ///
    /// # Errors
    /// [`DomainError::Io`] from the writer.
    pub fn write_spheres<W: Write>(&self, format: VtpFormat, writer: W) -> Result<(), DomainError> {
        let n = self.sample.len();
        let source: Vec<u32> = (0..n as u32).collect();
        let piece = Piece {
            points: (0..n)
                .flat_map(|e| self.drawn_position(e).to_array())
                .collect(),
            verts: (0..n as i64).collect(),
            lines: Vec::new(),
            point_data: self.point_arrays(&source),
            cell_data: Vec::new(),
            point_scalars: Some("radius"),
            cell_scalars: None,
        };
        write_piece(piece, format, writer)
    }

    /// Writes the selected bonds as lines between the elements (points with the point
    /// arrays and `ghost`), with the cell arrays.
    ///
    /// # Errors
    /// [`DomainError::Io`] from the writer.
    pub fn write_bonds<W: Write>(
        &self,
        which: BondSelection,
        format: VtpFormat,
        writer: W,
    ) -> Result<(), DomainError> {
        let d = self.draw(which);
        let mut point_data = self.point_arrays(&d.source);
        point_data.push(Array::new(
            "ghost",
            1,
            Data::I32(
                (0..d.source.len())
                    .map(|k| i32::from(k >= self.sample.len()))
                    .collect(),
            ),
        ));
        let s = self.sample;
        let mut cell_data = vec![
            Array::new(
                "bond",
                1,
                Data::I64(d.bond.iter().map(|&b| i64::from(b)).collect()),
            ),
            Array::new(
                "class",
                1,
                Data::I32(
                    d.bond
                        .iter()
                        .map(|&b| {
                            let b = b as usize;
                            if s.is_bridge(b) {
                                3
                            } else {
                                i32::from(s.bond_class(b).code())
                            }
                        })
                        .collect(),
                ),
            ),
        ];
        if let Some(alive) = self.alive {
            cell_data.push(Array::new(
                "alive",
                1,
                Data::I32(
                    d.bond
                        .iter()
                        .map(|&b| i32::from(alive[b as usize]))
                        .collect(),
                ),
            ));
        }
        for f in &self.bond_fields {
            let c = f.components;
            cell_data.push(Array::new(
                &f.name,
                c,
                Data::F64(
                    d.bond
                        .iter()
                        .flat_map(|&b| &f.values[c * b as usize..c * (b as usize + 1)])
                        .copied()
                        .collect(),
                ),
            ));
        }
        let piece = Piece {
            points: d.points.iter().flat_map(|p| p.to_array()).collect(),
            verts: Vec::new(),
            lines: d.lines,
            point_data,
            cell_data,
            point_scalars: Some("radius"),
            cell_scalars: Some("class"),
        };
        write_piece(piece, format, writer)
    }

    /// The drawn lines: the elements' points first, then the points where bonds meet the
    /// faces of a periodic cell.
    fn draw(&self, which: BondSelection) -> Drawn {
        let s = self.sample;
        let n = s.len();
        let mut d = Drawn {
            points: (0..n).map(|e| self.drawn_position(e)).collect(),
            source: (0..n as u32).collect(),
            lines: Vec::new(),
            bond: Vec::new(),
        };
        let keep = |b: usize| match (which, self.alive) {
            (BondSelection::All, _) | (BondSelection::Intact, None) => true,
            (BondSelection::Intact, Some(a)) => a[b],
            (BondSelection::Broken, Some(a)) => !a[b],
            (BondSelection::Broken, None) => false,
        };
        for (b, bond) in s.bonds.iter().enumerate() {
            if !keep(b) {
                continue;
            }
            let (i, j) = (bond.i as usize, bond.j as usize);
            let Some(cell) = self.periodic_cell() else {
                d.lines.push([i as i64, j as i64]);
                d.bond.push(b as u32);
                continue;
            };
            let l = cell.lengths();
            let start = d.points[i];
            let v = self.position(j) + cell.offset(bond.shift) - self.position(i);
            let end = start + v;
            // Parameters along the bond where it meets a plane x_a = k·L_a.
            let mut cuts = vec![0.0, 1.0];
            for a in 0..3 {
                if v[a] == 0.0 {
                    continue;
                }
                let (lo, hi) = (start[a].min(end[a]), start[a].max(end[a]));
                let mut k = (lo / l[a]).floor() + 1.0;
                while k * l[a] < hi {
                    let t = (k * l[a] - start[a]) / v[a];
                    if t > 0.0 && t < 1.0 {
                        cuts.push(t);
                    }
                    k += 1.0;
                }
            }
            if cuts.len() == 2 {
                d.lines.push([i as i64, j as i64]);
                d.bond.push(b as u32);
                continue;
            }
            cuts.sort_by(f64::total_cmp);
            cuts.dedup();
            for w in cuts.windows(2) {
                let (t0, t1) = (w[0], w[1]);
                // The image cell this piece lies in, from its midpoint.
                let shift = (start + v * (0.5 * (t0 + t1))) / l;
                let back = shift.floor() * l;
                let mut end_point = |t: f64| -> i64 {
                    if t == 0.0 {
                        return i as i64;
                    }
                    let p = start + v * t - back;
                    if t == 1.0 && p.distance(d.points[j]) <= 1e-9 * l.max_element() {
                        return j as i64;
                    }
                    d.points.push(p);
                    // A face point carries the data of the element on its own piece.
                    let near_i = if t0 == 0.0 {
                        true
                    } else if t1 == 1.0 {
                        false
                    } else {
                        t0 + t1 < 1.0
                    };
                    d.source.push(if near_i { i as u32 } else { j as u32 });
                    (d.points.len() - 1) as i64
                };
                let line = [end_point(t0), end_point(t1)];
                d.lines.push(line);
                d.bond.push(b as u32);
            }
        }
        d
    }
}

struct Drawn {
    points: Vec<DVec3>,
    /// The element whose point arrays each point carries.
    source: Vec<u32>,
    lines: Vec<[i64; 2]>,
    /// The bond each line draws.
    bond: Vec<u32>,
}

fn check_len(
    name: &str,
    per: &'static str,
    count: usize,
    components: usize,
    got: usize,
) -> Result<(), DomainError> {
    let expected = count * components;
    if got == expected {
        Ok(())
    } else {
        Err(DomainError::FieldLength {
            field: name.to_owned(),
            per,
            count,
            components,
            expected,
            got,
        })
    }
}

fn field<'a>(
    name: &str,
    components: usize,
    values: &'a [f64],
    per: &'static str,
    count: usize,
    reserved: &[&str],
    existing: &[Field<'_>],
) -> Result<Field<'a>, DomainError> {
    let shape = |reason: String| DomainError::FieldShape {
        field: name.to_owned(),
        reason,
    };
    if ![1, 3, 9].contains(&components) {
        return Err(shape(format!(
            "{components} components; 1 (scalar), 3 (vector) or 9 (tensor) are accepted"
        )));
    }
    if name.trim().is_empty() {
        return Err(shape("an array needs a name".into()));
    }
    if reserved.contains(&name) || existing.iter().any(|f| f.name == name) {
        return Err(shape(format!(
            "the name is already used (the writer's own arrays are {})",
            reserved.join(", ")
        )));
    }
    check_len(name, per, count, components, values.len())?;
    Ok(Field {
        name: name.to_owned(),
        components,
        values,
    })
}

/// Writes the twelve edges of the bounding box of `container` (the cell of a periodic
/// sample, the box of a cuboid, the box around a cylinder) as eight points and twelve lines.
///
/// # Errors
/// [`DomainError::Io`] from the writer.
pub fn write_box<W: Write>(
    container: &Container,
    format: VtpFormat,
    writer: W,
) -> Result<(), DomainError> {
    let (lo, hi) = container.aabb();
    // Corner k has the upper bound on axis a where bit a of k is set.
    let corner = |k: usize| {
        DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let mut lines = Vec::new();
    for k in 0..8usize {
        for bit in [1, 2, 4] {
            if k & bit == 0 {
                lines.push([k as i64, (k | bit) as i64]);
            }
        }
    }
    let piece = Piece {
        points: (0..8).flat_map(|k| corner(k).to_array()).collect(),
        verts: Vec::new(),
        lines,
        point_data: Vec::new(),
        cell_data: Vec::new(),
        point_scalars: None,
        cell_scalars: None,
    };
    write_piece(piece, format, writer)
}
