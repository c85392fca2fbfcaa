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
//!   `broken_delta_t_k`, `broken_step` (empty for a live one), and, when a solver softened
//!   bonds (the header's `stiffness_factors` is `true`), `stiffness_factor` (in [0, 1]).
//!
//! A state without softened bonds is written as before softening existed, without the
//! header key and the column: files of version 1 written before it read unchanged, and
//! those that have it are refused by a reader that predates it (unknown header key).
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

mod read;
pub use read::read_state;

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
    /// Each bond's stiffness factor (a softened bond's secant over its intact stiffness, in
    /// [0, 1]), when a solver softened bonds; `None`: every live bond is intact.
    pub stiffness_factors: Option<Vec<f64>>,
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
            stiffness_factors: None,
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
        if let Some(f) = &self.stiffness_factors {
            if f.len() != m {
                return Err(DomainError::InvalidCount {
                    name: "stiffness_factors",
                    value: f.len(),
                    reason: "a sample state needs one stiffness factor per bond",
                });
            }
            if let Some(&phi) = f.iter().find(|phi| !(0.0..=1.0).contains(*phi)) {
                return Err(crate::error::invalid(
                    "stiffness_factors",
                    phi,
                    "must be in [0, 1]",
                ));
            }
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

/// The bonds' optional last column ([`SampleState::stiffness_factors`]).
const FACTOR_COLUMN: &str = "stiffness_factor";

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
    /// Whether bonds.csv has the `stiffness_factor` column.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    stiffness_factors: bool,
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
    if state.stiffness_factors.is_some() {
        b.extend_from_slice(b",");
        b.extend_from_slice(FACTOR_COLUMN.as_bytes());
    }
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
        if let Some(f) = &state.stiffness_factors {
            write!(b, ",{:?}", f[k])?;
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
        stiffness_factors: state.stiffness_factors.is_some(),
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
