//! Models and solver results as [`SampleState`]s, and back: save a (damaged) sample with
//! the whole state of its bonds, reload it bit for bit, test it again.
//!
//! A state keeps what this crate made of a sample: every beam's reference geometry
//! ([`dem_domain::BondReference`], from [`BeamBond`]), the phases' [`BeamMaterial`]s as
//! named numbers ([`phase_record`]), and the [`InterfaceRule`] by name. A model rebuilt from
//! a state ([`BondedModel::from_state`], [`PeriodicModel::from_state`]) has the very beams
//! of the model that was saved: the reference lengths are not measured again on the
//! current, deformed positions.
//!
//! [`save_state`] gives the state of an undamaged model; [`record_cooling`] and
//! [`record_explicit`] add what a sequentially linear or an explicit run did to it (alive
//! flags, breaks, poses, the cell, the temperature, and the secant stiffness factors of
//! softened bonds). A phase's fracture energy is one of its named numbers,
//! `fracture_energy_j_m2` ([`record_fracture_energies`]), written only when it has one: a
//! state of brittle phases is the file it was before softening existed. The files are dem-domain's
//! ([`dem_domain::write_state`], [`dem_domain::read_state`]).

use std::collections::BTreeMap;

use dem_beam::{BeamBond, BeamMaterial};
use dem_domain::{BondBreak, BondReference, PhaseRecord, Pose, Sample, SampleState};
use rayon::prelude::*;

use crate::model::bond_materials;
use crate::{BondedModel, CoolingResult, ExplicitSim, InterfaceRule, PeriodicModel, SolveError};

/// What makes a sample state unusable as a model here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateProblem {
    /// The state names an interface rule this crate does not have.
    #[error("interface rule `{name}` is none of `series`, `weaker_phase`, `mean`")]
    UnknownInterface {
        /// The name in the state.
        name: String,
    },
    /// A phase lacks a parameter a beam needs.
    #[error("phase `{phase}` has no parameter `{parameter}`")]
    MissingParameter {
        /// The phase's name.
        phase: String,
        /// The parameter.
        parameter: &'static str,
    },
    /// The state's sample is (or is not) periodic, unlike the model asked for.
    #[error("the sample is {found}, a {wanted} model was asked for")]
    WrongContainer {
        /// What the sample is: `periodic` or `not periodic`.
        found: &'static str,
        /// What was asked for.
        wanted: &'static str,
    },
}

const YOUNG: &str = "young_modulus_pa";
const POISSON: &str = "poisson_ratio";
const RADIUS_RATIO: &str = "radius_ratio";
const CTE: &str = "thermal_expansion_per_k";
const STRENGTH: &str = "strength_pa";
/// A phase's fracture energy, written only for a phase that has one (its bonds soften).
const FRACTURE_ENERGY: &str = "fracture_energy_j_m2";

/// Records the fracture energy of each phase (`energies[p]`, J/m²; `None`: brittle) in the
/// phases of `state` (as `fracture_energy_j_m2`, left out for a brittle phase), for
/// [`BondedModel::from_state`] to soften the bonds again.
pub fn record_fracture_energies(state: &mut SampleState, energies: &[Option<f64>]) {
    for (record, g) in state.phases.iter_mut().zip(energies) {
        match g {
            Some(g) => record.parameters.insert(FRACTURE_ENERGY.to_string(), *g),
            None => record.parameters.remove(FRACTURE_ENERGY),
        };
    }
}

/// The fracture energy of each phase of `state` (J/m²; `None` for a brittle phase).
pub fn fracture_energies(state: &SampleState) -> Vec<Option<f64>> {
    state
        .phases
        .iter()
        .map(|r| r.parameters.get(FRACTURE_ENERGY).copied())
        .collect()
}

/// A phase's beam material as a state records it: `young_modulus_pa`, `poisson_ratio`,
/// `radius_ratio`, `thermal_expansion_per_k` and `strength_pa` (left out for unbreakable
/// bonds, whose strength is infinite).
pub fn phase_record(name: &str, m: &BeamMaterial) -> PhaseRecord {
    let mut parameters = BTreeMap::from([
        (YOUNG.to_string(), m.young_modulus),
        (POISSON.to_string(), m.poisson_ratio),
        (RADIUS_RATIO.to_string(), m.radius_ratio),
        (CTE.to_string(), m.thermal_expansion),
    ]);
    if m.strength.is_finite() {
        parameters.insert(STRENGTH.to_string(), m.strength);
    }
    PhaseRecord {
        name: name.to_string(),
        parameters,
    }
}

/// The beam material a [`PhaseRecord`] holds ([`phase_record`]'s inverse).
///
/// # Errors
/// [`SolveError::State`] for a missing parameter; [`SolveError::Bond`]-free: the values are
/// checked when the beams are made.
pub fn beam_material(record: &PhaseRecord) -> Result<BeamMaterial, SolveError> {
    let get = |parameter: &'static str| {
        record.parameters.get(parameter).copied().ok_or_else(|| {
            SolveError::State(StateProblem::MissingParameter {
                phase: record.name.clone(),
                parameter,
            })
        })
    };
    Ok(BeamMaterial {
        young_modulus: get(YOUNG)?,
        poisson_ratio: get(POISSON)?,
        radius_ratio: get(RADIUS_RATIO)?,
        thermal_expansion: get(CTE)?,
        strength: record
            .parameters
            .get(STRENGTH)
            .copied()
            .unwrap_or(f64::INFINITY),
    })
}

impl InterfaceRule {
    /// The rule's name in a state file.
    pub fn name(self) -> &'static str {
        match self {
            InterfaceRule::Series => "series",
            InterfaceRule::WeakerPhase => "weaker_phase",
            InterfaceRule::Mean => "mean",
        }
    }

    /// The rule of a name ([`InterfaceRule::name`]'s inverse).
    ///
    /// # Errors
    /// [`SolveError::State`] for an unknown name.
    pub fn from_name(name: &str) -> Result<Self, SolveError> {
        Ok(match name {
            "series" => InterfaceRule::Series,
            "weaker_phase" => InterfaceRule::WeakerPhase,
            "mean" => InterfaceRule::Mean,
            _ => {
                return Err(SolveError::State(StateProblem::UnknownInterface {
                    name: name.to_string(),
                }));
            }
        })
    }
}

/// The reference geometry of each beam.
pub fn bond_references(beams: &[BeamBond]) -> Vec<BondReference> {
    beams
        .iter()
        .map(|b| BondReference {
            segment_lengths: b.segment_lengths,
            direction_body: b.direction_body,
            torsion_reference_body: b.torsion_reference_body,
        })
        .collect()
}

/// The state of the undamaged model made of `sample` with `phases` (name and material of
/// each phase id) and `rule`: the sample in its reference pose, every bond alive, with the
/// reference geometry of `beams` (the model's, one per bond of `sample`).
///
/// # Errors
/// [`SolveError::LengthMismatch`] when `beams` has not one beam per bond.
pub fn save_state(
    sample: &Sample,
    beams: &[BeamBond],
    phases: &[(&str, BeamMaterial)],
    rule: InterfaceRule,
) -> Result<SampleState, SolveError> {
    if beams.len() != sample.bonds.len() {
        return Err(SolveError::LengthMismatch {
            what: "beams",
            expected: sample.bonds.len(),
            got: beams.len(),
        });
    }
    let mut sample = sample.clone();
    sample.bond_fields.clear();
    let phases = phases.iter().map(|(n, m)| phase_record(n, m)).collect();
    let bonds = sample.bonds.len();
    SampleState::undamaged(sample, bond_references(beams), phases, rule.name().into()).map_err(
        |_| {
            SolveError::InvalidModel(crate::ModelDefect::Count {
                what: "bond references",
                got: beams.len(),
                per: "bonds",
                expected: bonds,
            })
        },
    )
}

/// Records a sequentially linear cooling's damage in `state`: the alive flags, and each
/// broken bond's order, ΔT and event; the state's temperature change becomes `delta_t`
/// (the cooling's, K) and its step count the cooling's solves. The poses stay: the
/// sequentially linear solver keeps the reference ones.
///
/// # Errors
/// [`SolveError::LengthMismatch`] when the result is not of the state's bonds.
pub fn record_cooling(
    state: &mut SampleState,
    result: &CoolingResult,
    delta_t: f64,
) -> Result<(), SolveError> {
    if result.active.len() != state.alive.len() {
        return Err(SolveError::LengthMismatch {
            what: "alive flags",
            expected: state.alive.len(),
            got: result.active.len(),
        });
    }
    state.alive.clone_from(&result.active);
    state.broken.iter_mut().for_each(|b| *b = None);
    for (order, b) in result.broken.iter().enumerate() {
        state.broken[b.bond] = Some(BondBreak {
            order: order as u32,
            delta_t: b.delta_t,
            step: b.event as u64,
        });
    }
    state.delta_t = delta_t;
    state.steps = result.solves as u64;
    Ok(())
}

/// Where a sequentially linear cooling of `state`'s sample starts
/// ([`crate::sequential::cool_sequentially_from`]): its temperature change, alive flags,
/// breaks in their order and step count. Its poses are not used: the frozen model is
/// linear from the stress-free state.
pub fn sequential_start(state: &SampleState) -> crate::sequential::SequentialStart {
    let mut broken: Vec<(u32, crate::sequential::BrokenBond)> = state
        .broken
        .iter()
        .enumerate()
        .filter_map(|(bond, b)| {
            b.map(|b| {
                (
                    b.order,
                    crate::sequential::BrokenBond {
                        bond,
                        delta_t: b.delta_t,
                        event: b.step as usize,
                    },
                )
            })
        })
        .collect();
    broken.sort_by_key(|(order, b)| (*order, b.bond));
    crate::sequential::SequentialStart {
        delta_t: state.delta_t,
        active: state.alive.clone(),
        broken: broken.into_iter().map(|(_, b)| b).collect(),
        events: state.steps as usize,
    }
}

/// Records the state of an explicit run in `state` (the state of the model the run was
/// made from): poses, velocities and spins, alive flags and breaks, the temperature change,
/// the step count and, in a periodic cell, the current cell.
///
/// # Errors
/// [`SolveError::LengthMismatch`] when the run is not of the state's elements and bonds.
pub fn record_explicit(state: &mut SampleState, sim: &ExplicitSim) -> Result<(), SolveError> {
    let (n, m) = (state.sample.len(), state.alive.len());
    if sim.poses().len() != n || sim.alive().len() != m {
        return Err(SolveError::LengthMismatch {
            what: "elements and bonds of the run",
            expected: n + m,
            got: sim.poses().len() + sim.alive().len(),
        });
    }
    state.poses = sim
        .poses()
        .iter()
        .map(|p| Pose {
            position: p.position,
            orientation: p.orientation,
        })
        .collect();
    state.velocities = Some(
        sim.velocities()
            .iter()
            .zip(sim.spins())
            .map(|(&v, &w)| [v, w])
            .collect(),
    );
    state.alive = sim.alive().to_vec();
    state.stiffness_factors = sim.fracture_softens().then(|| sim.stiffness_factors());
    state.broken.iter_mut().for_each(|b| *b = None);
    for (order, b) in sim.broken_bonds().iter().enumerate() {
        state.broken[b.bond as usize] = Some(BondBreak {
            order: order as u32,
            delta_t: b.delta_t,
            step: b.step,
        });
    }
    state.delta_t = sim.delta_t();
    state.steps = sim.steps();
    state.cell_map = sim.cell_strain().map(|e| e + glam::DMat3::IDENTITY);
    Ok(())
}

/// The beams of `state`'s bonds from their saved reference geometry, with the materials of
/// its phases and interface rule.
fn beams_of(state: &SampleState) -> Result<(Vec<BeamBond>, Vec<BeamMaterial>), SolveError> {
    let phases: Vec<BeamMaterial> = state
        .phases
        .iter()
        .map(beam_material)
        .collect::<Result<_, _>>()?;
    let rule = InterfaceRule::from_name(&state.interface)?;
    let s = &state.sample;
    if state.references.len() != s.bonds.len() {
        return Err(SolveError::LengthMismatch {
            what: "bond references",
            expected: s.bonds.len(),
            got: state.references.len(),
        });
    }
    let beams = beams_from(state, &phases, rule)?;
    Ok((beams, phases))
}

fn beams_from(
    state: &SampleState,
    phases: &[BeamMaterial],
    rule: InterfaceRule,
) -> Result<Vec<BeamBond>, SolveError> {
    let s = &state.sample;
    let pair = bond_materials(s, phases, rule)?;
    state
        .references
        .par_iter()
        .zip(s.bonds.par_iter())
        .enumerate()
        .map(|(b, (r, bond))| {
            let [m1, m2] = pair(b);
            BeamBond::from_reference(
                r.segment_lengths,
                r.direction_body,
                r.torsion_reference_body,
                [s.radii[bond.i as usize], s.radii[bond.j as usize]],
                [&m1, &m2],
            )
            .map_err(|source| SolveError::Bond { bond: b, source })
        })
        .collect::<Result<Vec<_>, _>>()
}

impl BondedModel {
    /// The model a state was saved from, with its phases' materials: the beams from the
    /// saved reference geometry, bit for bit those of the model saved.
    ///
    /// # Errors
    /// [`SolveError::State`] for a periodic sample, an unknown interface rule or a missing
    /// phase parameter; [`SolveError::Bond`] for a beam that cannot be made.
    pub fn from_state(state: &SampleState) -> Result<(Self, Vec<BeamMaterial>), SolveError> {
        if state.sample.periodic_cell().is_some() {
            return Err(SolveError::State(StateProblem::WrongContainer {
                found: "periodic",
                wanted: "box (BondedModel)",
            }));
        }
        let (beams, phases) = beams_of(state)?;
        let s = &state.sample;
        crate::model::check_topology(&s.positions, &s.radii, &ends(s))?;
        let mut model = Self {
            positions: s.positions.clone(),
            radii: s.radii.clone(),
            ends: ends(s),
            beams,
            fracture_work: Vec::new(),
        };
        let energies = fracture_energies(state);
        if energies.iter().any(Option::is_some) {
            model.set_fracture_energies(s, &energies)?;
        }
        Ok((model, phases))
    }
}

impl PeriodicModel {
    /// As [`BondedModel::from_state`], for a periodic sample (in its reference cell).
    ///
    /// # Errors
    /// As [`BondedModel::from_state`], and [`SolveError::State`] for a sample that is not
    /// periodic.
    pub fn from_state(state: &SampleState) -> Result<(Self, Vec<BeamMaterial>), SolveError> {
        let Some(cell) = state.sample.periodic_cell().copied() else {
            return Err(SolveError::State(StateProblem::WrongContainer {
                found: "not periodic",
                wanted: "periodic",
            }));
        };
        let (beams, phases) = beams_of(state)?;
        let s = &state.sample;
        crate::model::check_topology(&s.positions, &s.radii, &ends(s))?;
        Ok((
            Self {
                cell,
                positions: s.positions.clone(),
                radii: s.radii.clone(),
                ends: ends(s),
                shifts: s.bonds.iter().map(|b| b.shift).collect(),
                beams,
            },
            phases,
        ))
    }
}

fn ends(s: &Sample) -> Vec<[u32; 2]> {
    s.bonds.iter().map(|b| [b.i, b.j]).collect()
}
