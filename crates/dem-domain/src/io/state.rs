//! Sample states: a bonded sample with the whole state of its bonds, so that a damaged sample
//! can be saved, reloaded bit for bit, tested again or handed to another code.
//!
//! A [`SampleState`] is a [`Sample`] (reference centres, radii, phases, bonds with their image
//! shifts, the container or periodic cell, the inclusions) together with what a solver made
//! of it and did to it:
//!
//! * the reference geometry of every bond ([`BondReference`]): the two segment lengths
//!   (their sum is the free length at the reference temperature), the bond direction and
//!   the torsion reference vector frozen in each end's body frame. A reload uses these
//!   instead of measuring the bonds again, so that a deformed sample keeps its stresses;
//! * which bonds are alive, and for each broken bond the order, the temperature change and
//!   the step (a time step, or an event of a sequentially linear solver) at which it broke;
//! * the current pose of every element (centre and orientation) and, optionally, its
//!   velocity and spin; the deformation of a periodic cell (strained by its servo);
//! * the temperature change from the reference and the step count;
//! * the phases' parameters and the rule for bonds between phases, as opaque names and
//!   numbers: this crate knows no mechanics, the solver that wrote them reads them.
//!
//! # Files
//!
//! Three text files, written by [`write_state`] and read by [`read_state`]:
//!
//! * a JSON header (`state.json` by convention): `format` = `"dem-sample-state"`,
//!   `version` ([`STATE_VERSION`]), counts, the container, the phases, the inclusions, the
//!   temperature change, the step count, and an FNV-1a 64 checksum of each CSV file;
//! * elements (`elements.csv`): `id,x_m,y_m,z_m,radius_m,phase` (the reference),
//!   `pose_x_m,pose_y_m,pose_z_m,q_w,q_x,q_y,q_z` (the current pose), and, when velocities
//!   are kept, `v_x_m_s,v_y_m_s,v_z_m_s,w_x_rad_s,w_y_rad_s,w_z_rad_s`;
//! * bonds (`bonds.csv`): `i,j,shift_x,shift_y,shift_z`, `segment_i_m,segment_j_m`,
//!   `direction_i_{x,y,z}`, `direction_j_{x,y,z}`, `torsion_i_{x,y,z}`,
//!   `torsion_j_{x,y,z}`, `alive` (1 or 0), and for a broken bond `broken_order`,
//!   `broken_delta_t_k`, `broken_step` (empty for a live one).
//!
//! Bonds keep their order: a bond's index is its row. Every float is written in Rust's
//! shortest round-trip form, so a reload gives the very bits saved, and saving again gives
//! the same bytes.
//!
//! # Errors
//!
//! A file of another format or version is [`DomainError::StateVersion`]; a truncated or
//! corrupted file is [`DomainError::Csv`] naming the file (`state`, `elements`, `bonds`)
//! and its line, or [`DomainError::StateChecksum`] when a CSV file parses but is not the
//! one the header was written with.

use std::collections::BTreeMap;
use std::io::{BufWriter, Read, Write};

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::DomainError;
use crate::periodic::PeriodicCell;
use crate::sample::{Bond, Container, Inclusion, Sample};

/// The version of the state files this code writes and reads.
pub const STATE_VERSION: u32 = 1;

/// The header's `format` value.
pub const STATE_FORMAT: &str = "dem-sample-state";

/// The reference geometry of one bond, as the solver made it in the reference state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondReference {
    /// Reference lengths of the two segments (element centre to contact point), m; end `i`
    /// first. Their sum is the free length at the reference temperature.
    pub segment_lengths: [f64; 2],
    /// The bond direction frozen in each end's body frame (unit vectors).
    pub direction_body: [DVec3; 2],
    /// The torsion reference vector frozen in each end's body frame (unit, ⟂ the bond).
    pub torsion_reference_body: [DVec3; 2],
}

/// When a broken bond broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondBreak {
    /// Its place in the order in which the bonds broke, from 0.
    pub order: u32,
    /// The temperature change from the reference at the break, K.
    pub delta_t: f64,
    /// The step at the break: a time step, or an event of a sequentially linear solver.
    pub step: u64,
}

/// The current pose of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Centre, m.
    pub position: DVec3,
    /// Orientation, a unit quaternion (body → world).
    pub orientation: DQuat,
}

/// One phase's parameters: its name and named numbers, opaque to this crate (the solver
/// that writes them names them with their units, e.g. `young_modulus_pa`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseRecord {
    /// The phase's name.
    pub name: String,
    /// Its parameters by name.
    pub parameters: BTreeMap<String, f64>,
}

/// A bonded sample with the whole state of its bonds and elements; see the
/// [module documentation](self).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleState {
    /// The sample in its reference state (its `bond_fields` are not saved).
    pub sample: Sample,
    /// The reference geometry of each bond of `sample.bonds`.
    pub references: Vec<BondReference>,
    /// Whether each bond is alive.
    pub alive: Vec<bool>,
    /// When each broken bond broke (`None` for a live one, or a dead one whose break was
    /// not recorded).
    pub broken: Vec<Option<BondBreak>>,
    /// The current pose of each element.
    pub poses: Vec<Pose>,
    /// The velocity and spin of each element (m/s, rad/s), when kept.
    pub velocities: Option<Vec<[DVec3; 2]>>,
    /// The current deformation of a periodic cell, when it is deformed: the map F from the
    /// sample's cell to the current one (a point `x` of the reference cell is at `F x`).
    pub cell_map: Option<DMat3>,
    /// The temperature change from the reference, K.
    pub delta_t: f64,
    /// The reference (stress-free) temperature, °C, when known.
    pub reference_temperature_c: Option<f64>,
    /// Steps done (time steps or events) when the state was taken.
    pub steps: u64,
    /// The parameters of each phase, indexed by the elements' phase ids.
    pub phases: Vec<PhaseRecord>,
    /// How bonds between phases get their parameters: the solver's name for its rule,
    /// opaque to this crate.
    pub interface: String,
}

impl SampleState {
    /// The state of an undamaged `sample` in its reference pose at the reference
    /// temperature, with the bonds' `references` (one per bond) made by a solver.
    ///
    /// # Errors
    /// [`DomainError::InvalidCount`] when `references` has not one entry per bond.
    pub fn undamaged(
        sample: Sample,
        references: Vec<BondReference>,
        phases: Vec<PhaseRecord>,
        interface: String,
    ) -> Result<Self, DomainError> {
        if references.len() != sample.bonds.len() {
            return Err(DomainError::InvalidCount {
                name: "references",
                value: references.len(),
                reason: "a sample state needs one bond reference per bond",
            });
        }
        let m = sample.bonds.len();
        let poses = sample
            .positions
            .iter()
            .map(|&p| Pose {
                position: p,
                orientation: DQuat::IDENTITY,
            })
            .collect();
        Ok(Self {
            sample,
            references,
            alive: vec![true; m],
            broken: vec![None; m],
            poses,
            velocities: None,
            cell_map: None,
            delta_t: 0.0,
            reference_temperature_c: None,
            steps: 0,
            phases,
            interface,
        })
    }

    /// The surviving-bond mask, and the broken bonds in the order they broke, with their
    /// breaks.
    pub fn broken_in_order(&self) -> Vec<(usize, BondBreak)> {
        let mut v: Vec<(usize, BondBreak)> = self
            .broken
            .iter()
            .enumerate()
            .filter_map(|(b, k)| k.map(|k| (b, k)))
            .collect();
        v.sort_by_key(|(_, k)| k.order);
        v
    }

    /// Checks that every per-element and per-bond array has its length, every number is
    /// finite and every reference is consistent.
    ///
    /// # Errors
    /// [`DomainError::InvalidCount`] for an array of the wrong length,
    /// [`DomainError::InvalidParameter`] for a non-finite value or a live bond with a break.
    pub fn check(&self) -> Result<(), DomainError> {
        let (n, m) = (self.sample.len(), self.sample.bonds.len());
        for (name, len, want) in [
            ("references", self.references.len(), m),
            ("alive", self.alive.len(), m),
            ("broken", self.broken.len(), m),
            ("poses", self.poses.len(), n),
            ("radii", self.sample.radii.len(), n),
            ("phases", self.sample.phases.len(), n),
        ] {
            if len != want {
                return Err(DomainError::InvalidCount {
                    name,
                    value: len,
                    reason: "a sample state needs one entry per element or per bond",
                });
            }
        }
        if let Some(v) = &self.velocities
            && v.len() != n
        {
            return Err(DomainError::InvalidCount {
                name: "velocities",
                value: v.len(),
                reason: "a sample state needs one velocity per element",
            });
        }
        if !self.delta_t.is_finite() {
            return Err(crate::error::invalid(
                "delta_t",
                self.delta_t,
                "must be finite",
            ));
        }
        if let Some(b) = (0..m).find(|&b| self.alive[b] && self.broken[b].is_some()) {
            return Err(crate::error::invalid(
                "broken",
                b as f64,
                "a live bond has no break",
            ));
        }
        Ok(())
    }
}

const ELEMENT_COLUMNS: [&str; 13] = [
    "id", "x_m", "y_m", "z_m", "radius_m", "phase", "pose_x_m", "pose_y_m", "pose_z_m", "q_w",
    "q_x", "q_y", "q_z",
];
const VELOCITY_COLUMNS: [&str; 6] = [
    "v_x_m_s",
    "v_y_m_s",
    "v_z_m_s",
    "w_x_rad_s",
    "w_y_rad_s",
    "w_z_rad_s",
];
const BOND_COLUMNS: [&str; 23] = [
    "i",
    "j",
    "shift_x",
    "shift_y",
    "shift_z",
    "segment_i_m",
    "segment_j_m",
    "direction_i_x",
    "direction_i_y",
    "direction_i_z",
    "direction_j_x",
    "direction_j_y",
    "direction_j_z",
    "torsion_i_x",
    "torsion_i_y",
    "torsion_i_z",
    "torsion_j_x",
    "torsion_j_y",
    "torsion_j_z",
    "alive",
    "broken_order",
    "broken_delta_t_k",
    "broken_step",
];

fn bond_columns() -> &'static [&'static str] {
    &BOND_COLUMNS
}

/// The header file, as serialised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: String,
    version: u32,
    elements: usize,
    bonds: usize,
    velocities: bool,
    delta_t_k: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference_temperature_c: Option<f64>,
    steps: u64,
    interface: String,
    container: ContainerRecord,
    /// F row by row.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cell_map: Option<[[f64; 3]; 3]>,
    phases: Vec<PhaseRecord>,
    inclusions: Vec<InclusionRecord>,
    elements_fnv1a64: String,
    bonds_fnv1a64: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
enum ContainerRecord {
    Cuboid {
        min_m: [f64; 3],
        max_m: [f64; 3],
    },
    Cylinder {
        base_center_m: [f64; 3],
        radius_m: f64,
        height_m: f64,
    },
    Periodic {
        lengths_m: [f64; 3],
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct InclusionRecord {
    center_m: [f64; 3],
    radius_m: f64,
}

/// Just enough of a header to say which format and version it is.
#[derive(Deserialize)]
struct Version {
    format: Option<String>,
    version: Option<u32>,
}

/// FNV-1a, 64 bits, as 16 hex digits: the checksum of a CSV file in the header.
fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn csv_err(file: &str, line: usize, message: impl Into<String>) -> DomainError {
    DomainError::Csv {
        file: file.to_owned(),
        line,
        message: message.into(),
    }
}

/// Writes `state` as its header, elements and bonds files (see the [module
/// documentation](self)).
///
/// # Errors
/// What [`SampleState::check`] finds; [`DomainError::Io`] from the writers.
pub fn write_state<W1: Write, W2: Write, W3: Write>(
    state: &SampleState,
    header: W1,
    elements: W2,
    bonds: W3,
) -> Result<(), DomainError> {
    state.check()?;
    let s = &state.sample;
    let mut e = Vec::with_capacity(200 * s.len());
    e.extend_from_slice(ELEMENT_COLUMNS.join(",").as_bytes());
    if state.velocities.is_some() {
        write!(e, ",{}", VELOCITY_COLUMNS.join(","))?;
    }
    e.push(b'\n');
    for k in 0..s.len() {
        let (p, r, ph) = (s.positions[k], s.radii[k], s.phases[k]);
        let Pose {
            position: x,
            orientation: q,
        } = state.poses[k];
        write!(
            e,
            "{k},{:?},{:?},{:?},{r:?},{ph},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            p.x, p.y, p.z, x.x, x.y, x.z, q.w, q.x, q.y, q.z
        )?;
        if let Some(v) = &state.velocities {
            let [v, w] = v[k];
            write!(
                e,
                ",{:?},{:?},{:?},{:?},{:?},{:?}",
                v.x, v.y, v.z, w.x, w.y, w.z
            )?;
        }
        e.push(b'\n');
    }
    let mut b = Vec::with_capacity(400 * s.bonds.len());
    b.extend_from_slice(bond_columns().join(",").as_bytes());
    b.push(b'\n');
    for (k, bond) in s.bonds.iter().enumerate() {
        let r = &state.references[k];
        let [sx, sy, sz] = bond.shift;
        write!(b, "{},{},{sx},{sy},{sz}", bond.i, bond.j)?;
        write!(b, ",{:?},{:?}", r.segment_lengths[0], r.segment_lengths[1])?;
        for v in r.direction_body.iter().chain(&r.torsion_reference_body) {
            write!(b, ",{:?},{:?},{:?}", v.x, v.y, v.z)?;
        }
        match state.broken[k] {
            Some(x) => write!(
                b,
                ",{},{},{:?},{}",
                u8::from(state.alive[k]),
                x.order,
                x.delta_t,
                x.step
            )?,
            None => write!(b, ",{},,,", u8::from(state.alive[k]))?,
        }
        b.push(b'\n');
    }
    let container = match s.container {
        Container::Cuboid { min, max } => ContainerRecord::Cuboid {
            min_m: min.to_array(),
            max_m: max.to_array(),
        },
        Container::Cylinder {
            base_center,
            radius,
            height,
        } => ContainerRecord::Cylinder {
            base_center_m: base_center.to_array(),
            radius_m: radius,
            height_m: height,
        },
        Container::Periodic(c) => ContainerRecord::Periodic {
            lengths_m: c.lengths().to_array(),
        },
    };
    let h = Header {
        format: STATE_FORMAT.into(),
        version: STATE_VERSION,
        elements: s.len(),
        bonds: s.bonds.len(),
        velocities: state.velocities.is_some(),
        delta_t_k: state.delta_t,
        reference_temperature_c: state.reference_temperature_c,
        steps: state.steps,
        interface: state.interface.clone(),
        container,
        cell_map: state.cell_map.map(|f| {
            [
                f.row(0).to_array(),
                f.row(1).to_array(),
                f.row(2).to_array(),
            ]
        }),
        phases: state.phases.clone(),
        inclusions: s
            .inclusions
            .iter()
            .map(|i| InclusionRecord {
                center_m: i.center.to_array(),
                radius_m: i.radius,
            })
            .collect(),
        elements_fnv1a64: fnv1a64(&e),
        bonds_fnv1a64: fnv1a64(&b),
    };
    let mut text = serde_json::to_vec_pretty(&h).map_err(std::io::Error::other)?;
    text.push(b'\n');
    let mut header = BufWriter::new(header);
    header.write_all(&text)?;
    header.flush()?;
    let mut elements = BufWriter::new(elements);
    elements.write_all(&e)?;
    elements.flush()?;
    let mut bonds = BufWriter::new(bonds);
    bonds.write_all(&b)?;
    bonds.flush()?;
    Ok(())
}

/// The lines of a CSV file after its header, checked against the expected columns: `(line
/// number, fields)`.
fn rows<'a>(
    file: &'static str,
    text: &'a str,
    columns: &[&str],
    count: usize,
) -> Result<Vec<(usize, Vec<&'a str>)>, DomainError> {
    let mut lines = text.split_terminator('\n').enumerate();
    let header = lines.next().map(|(_, l)| l).unwrap_or_default();
    if header != columns.join(",") {
        return Err(csv_err(
            file,
            1,
            format!("header `{header}`, expected `{}`", columns.join(",")),
        ));
    }
    let mut out = Vec::with_capacity(count);
    for (k, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != columns.len() {
            return Err(csv_err(
                file,
                k + 1,
                format!(
                    "{} fields, the header has {} columns",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        out.push((k + 1, fields));
    }
    if out.len() != count {
        return Err(csv_err(
            file,
            out.len() + 2,
            format!(
                "{} rows, the header file says {count}: the file is truncated or was not \
                 written with this header",
                out.len()
            ),
        ));
    }
    if !text.ends_with('\n') {
        return Err(csv_err(
            file,
            out.len() + 1,
            "the last line has no end: the file is truncated",
        ));
    }
    Ok(out)
}

/// One field of a row, parsed.
fn field<T: std::str::FromStr>(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<T, DomainError> {
    fields[c].parse().map_err(|_| {
        csv_err(
            file,
            line,
            format!("column `{}`: cannot parse `{}`", columns[c], fields[c]),
        )
    })
}

/// A finite float field.
fn real(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<f64, DomainError> {
    let v: f64 = field(file, line, columns, fields, c)?;
    if !v.is_finite() {
        return Err(csv_err(
            file,
            line,
            format!("column `{}`: {v} is not finite", columns[c]),
        ));
    }
    Ok(v)
}

fn vec3(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<DVec3, DomainError> {
    Ok(DVec3::new(
        real(file, line, columns, fields, c)?,
        real(file, line, columns, fields, c + 1)?,
        real(file, line, columns, fields, c + 2)?,
    ))
}

/// The 1-based line of byte `offset` of `text`.
fn line_at(text: &[u8], offset: usize) -> usize {
    text[..offset.min(text.len())]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
        + 1
}

/// Reads a state written by [`write_state`].
///
/// # Errors
/// [`DomainError::StateVersion`] for a header of another format or version;
/// [`DomainError::Csv`] naming the file (`state`, `elements` or `bonds`) and the line of a
/// malformed, truncated or inconsistent one; [`DomainError::StateChecksum`] for a CSV file
/// that parses but is not the one its header was written with; [`DomainError::Io`] from
/// the readers.
pub fn read_state<R1: Read, R2: Read, R3: Read>(
    mut header: R1,
    mut elements: R2,
    mut bonds: R3,
) -> Result<SampleState, DomainError> {
    let mut h_bytes = Vec::new();
    header.read_to_end(&mut h_bytes)?;
    let json_err = |e: serde_json::Error| csv_err("state", e.line().max(1), e.to_string());
    let v: Version = serde_json::from_slice(&h_bytes).map_err(json_err)?;
    if v.format.as_deref() != Some(STATE_FORMAT) || v.version != Some(STATE_VERSION) {
        return Err(DomainError::StateVersion {
            format: v.format,
            version: v.version,
            supported: STATE_VERSION,
        });
    }
    let h: Header = serde_json::from_slice(&h_bytes).map_err(json_err)?;
    let text = |r: &mut dyn Read, file: &'static str| -> Result<String, DomainError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)?;
        String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let line = line_at(e.as_bytes(), at);
            csv_err(file, line, "not UTF-8 text")
        })
    };
    let (e_text, b_text) = (text(&mut elements, "elements")?, text(&mut bonds, "bonds")?);

    let n = h.elements;
    let mut columns: Vec<&str> = ELEMENT_COLUMNS.to_vec();
    if h.velocities {
        columns.extend(VELOCITY_COLUMNS);
    }
    let rows_e = rows("elements", &e_text, &columns, n)?;
    let file = "elements";
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    let mut phases = Vec::with_capacity(n);
    let mut poses = Vec::with_capacity(n);
    let mut velocities = h.velocities.then(|| Vec::with_capacity(n));
    for (k, (line, f)) in rows_e.iter().enumerate() {
        let line = *line;
        let id: usize = field(file, line, &columns, f, 0)?;
        if id != k {
            return Err(csv_err(
                file,
                line,
                format!("column `id`: expected {k}, found {id}"),
            ));
        }
        positions.push(vec3(file, line, &columns, f, 1)?);
        let r = real(file, line, &columns, f, 4)?;
        if r <= 0.0 {
            return Err(csv_err(
                file,
                line,
                format!("column `radius_m`: {r} is not > 0"),
            ));
        }
        radii.push(r);
        let ph: u8 = field(file, line, &columns, f, 5)?;
        if !h.phases.is_empty() && ph as usize >= h.phases.len() {
            return Err(csv_err(
                file,
                line,
                format!(
                    "column `phase`: phase {ph}, the header has {} phases",
                    h.phases.len()
                ),
            ));
        }
        phases.push(ph);
        let position = vec3(file, line, &columns, f, 6)?;
        let w = real(file, line, &columns, f, 9)?;
        let [x, y, z] = vec3(file, line, &columns, f, 10)?.to_array();
        poses.push(Pose {
            position,
            orientation: DQuat::from_xyzw(x, y, z, w),
        });
        if let Some(v) = velocities.as_mut() {
            v.push([
                vec3(file, line, &columns, f, 13)?,
                vec3(file, line, &columns, f, 16)?,
            ]);
        }
    }

    let m = h.bonds;
    let columns = bond_columns();
    let rows_b = rows("bonds", &b_text, columns, m)?;
    let file = "bonds";
    let mut list = Vec::with_capacity(m);
    let mut references = Vec::with_capacity(m);
    let mut alive = Vec::with_capacity(m);
    let mut broken = Vec::with_capacity(m);
    for (line, f) in &rows_b {
        let line = *line;
        let i: u32 = field(file, line, columns, f, 0)?;
        let j: u32 = field(file, line, columns, f, 1)?;
        if i >= j || j as usize >= n {
            return Err(csv_err(
                file,
                line,
                format!("columns `i`,`j`: {i}-{j} is not a bond i < j of {n} elements"),
            ));
        }
        let mut shift = [0i8; 3];
        for (a, s) in shift.iter_mut().enumerate() {
            *s = field(file, line, columns, f, 2 + a)?;
        }
        list.push(Bond { i, j, shift });
        references.push(BondReference {
            segment_lengths: [
                real(file, line, columns, f, 5)?,
                real(file, line, columns, f, 6)?,
            ],
            direction_body: [
                vec3(file, line, columns, f, 7)?,
                vec3(file, line, columns, f, 10)?,
            ],
            torsion_reference_body: [
                vec3(file, line, columns, f, 13)?,
                vec3(file, line, columns, f, 16)?,
            ],
        });
        let a = match f[19] {
            "1" => true,
            "0" => false,
            other => {
                return Err(csv_err(
                    file,
                    line,
                    format!("column `alive`: `{other}` is neither 1 nor 0"),
                ));
            }
        };
        alive.push(a);
        let empty = f[20..23].iter().all(|s| s.is_empty());
        broken.push(if empty {
            None
        } else if a {
            return Err(csv_err(
                file,
                line,
                "a live bond (`alive` 1) has a break in `broken_*`",
            ));
        } else {
            Some(BondBreak {
                order: field(file, line, columns, f, 20)?,
                delta_t: real(file, line, columns, f, 21)?,
                step: field(file, line, columns, f, 22)?,
            })
        });
    }
    for (name, bytes, sum) in [
        ("elements", e_text.as_bytes(), &h.elements_fnv1a64),
        ("bonds", b_text.as_bytes(), &h.bonds_fnv1a64),
    ] {
        if fnv1a64(bytes) != *sum {
            return Err(DomainError::StateChecksum { file: name });
        }
    }
    let header_line = |key: &str| {
        let k = format!("\"{key}\"");
        h_bytes
            .windows(k.len())
            .position(|w| w == k.as_bytes())
            .map_or(1, |at| line_at(&h_bytes, at))
    };
    let check3 = |key: &str, v: [f64; 3], positive: bool| -> Result<DVec3, DomainError> {
        if v.iter().all(|x| x.is_finite() && (!positive || *x > 0.0)) {
            Ok(DVec3::from_array(v))
        } else {
            Err(csv_err(
                "state",
                header_line(key),
                format!("`{key}`: {v:?} is not finite (and > 0 where a length)"),
            ))
        }
    };
    let cell_of = |key: &str, v: [f64; 3]| -> Result<PeriodicCell, DomainError> {
        PeriodicCell::new(check3(key, v, true)?)
    };
    let container = match h.container {
        ContainerRecord::Cuboid { min_m, max_m } => Container::Cuboid {
            min: check3("min_m", min_m, false)?,
            max: check3("max_m", max_m, false)?,
        },
        ContainerRecord::Cylinder {
            base_center_m,
            radius_m,
            height_m,
        } => Container::Cylinder {
            base_center: check3("base_center_m", base_center_m, false)?,
            radius: check3("radius_m", [radius_m; 3], true)?.x,
            height: check3("height_m", [height_m; 3], true)?.x,
        },
        ContainerRecord::Periodic { lengths_m } => {
            Container::Periodic(cell_of("lengths_m", lengths_m)?)
        }
    };
    let periodic = matches!(container, Container::Periodic(_));
    if !periodic && let Some(k) = list.iter().position(|b| b.shift != [0; 3]) {
        return Err(csv_err(
            "bonds",
            rows_b[k].0,
            "a bond with an image shift in a sample that is not periodic",
        ));
    }
    let cell_map = match h.cell_map {
        Some(rows) => {
            let r = rows.map(|r| check3("cell_map", r, false));
            let [a, b, c] = r;
            Some(DMat3::from_cols(a?, b?, c?).transpose())
        }
        None => None,
    };
    let mut sample = Sample::new(positions, radii, container);
    sample.phases = phases;
    sample.bonds = list;
    for i in &h.inclusions {
        sample.inclusions.push(Inclusion {
            center: check3("center_m", i.center_m, false)?,
            radius: check3("radius_m", [i.radius_m; 3], true)?.x,
        });
    }
    if !h.delta_t_k.is_finite() {
        return Err(csv_err(
            "state",
            header_line("delta_t_k"),
            "`delta_t_k` is not finite",
        ));
    }
    Ok(SampleState {
        sample,
        references,
        alive,
        broken,
        poses,
        velocities,
        cell_map,
        delta_t: h.delta_t_k,
        reference_temperature_c: h.reference_temperature_c,
        steps: h.steps,
        phases: h.phases,
        interface: h.interface,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_its_reference_values() {
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
    }
}
