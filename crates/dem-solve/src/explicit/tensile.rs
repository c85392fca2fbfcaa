//! The quasi-static explicit tensile test: the static [`crate::TensileTest`] protocol, run
//! dynamically to equilibrium, on a fresh or a damaged (cooled) sample.

use super::params::{Boundary, Equilibrium, ExplicitParams, Failure, Motion};
use super::report::RunReport;
use super::sim::ExplicitSim;
use crate::model::BondedModel;
use crate::tensile::{face_centre_pins, lateral_poisson_ratios};
use crate::{CrossSection, FaceSets, SolveError, TensileProtocol};

/// A tensile test run with the explicit solver, with the protocol and measurement
/// definitions of the static [`crate::TensileTest`]:
///
/// - load: axial displacement δ = ε·L on the max end face, zero on the min end face
///   ([`TensileProtocol::AxialEnds`]: only the axial DOF, plus a pin of the lateral
///   translations and the axial spin of the min-face element nearest the face centre;
///   [`TensileProtocol::ClampedEnds`]: all six DOFs), applied along a smooth ramp and held
///   until equilibrium;
/// - strain: the change of the distance of the mean axial positions of the two end sets over
///   that distance; stress: the change of the max-face reaction over the cross-section
///   ([`CrossSection`] of the spheres' bounding box); ν from the mean lateral displacements of the lateral face
///   sets in `lateral_region`;
/// - elements of bond-graph components (live bonds) not reaching both end faces are held
///   fixed and left out of all means.
///
/// On a sample that is not in its reference state (after cooling) everything is incremental:
/// the changes from the equilibrium state the test starts from. Failure is off during the
/// test (the sample is "numerically frozen") and restored afterwards; the boundary sets are
/// released at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitTensileTest {
    /// Test axis: 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Applied axial strain increment.
    pub strain: f64,
    /// How the ends are held.
    pub protocol: TensileProtocol,
    /// The section's shape (the stress's area). Default [`CrossSection::Rectangle`].
    pub section: CrossSection,
    /// Fractions of the sample length whose lateral face elements measure ν.
    pub lateral_region: (f64, f64),
    /// Duration of the displacement ramp, in time steps.
    pub ramp_steps: u64,
    /// When the loaded state counts as converged.
    pub equilibrium: Equilibrium,
}

impl Default for ExplicitTensileTest {
    fn default() -> Self {
        Self {
            axis: 0,
            strain: 1e-4,
            protocol: TensileProtocol::AxialEnds,
            section: CrossSection::Rectangle,
            lateral_region: (0.0, 1.0),
            ramp_steps: 200,
            equilibrium: Equilibrium::default(),
        }
    }
}

/// What an explicit tensile test measured.
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitTensileResult {
    /// Apparent Young's modulus E_M, Pa.
    pub young_modulus: f64,
    /// Apparent Poisson's ratio ν_M (mean of the two lateral directions).
    pub poisson_ratio: f64,
    /// ν_M of each lateral direction (axis order, skipping the test axis).
    pub poisson_ratios: [f64; 2],
    /// Measured axial strain increment.
    pub strain: f64,
    /// Axial stress increment, Pa.
    pub stress: f64,
    /// Axial reaction increments on the min and max end faces, N.
    pub reactions: [f64; 2],
    /// Elements held out as not load-bearing.
    pub excluded_elements: usize,
    /// The equilibrium run.
    pub run: RunReport,
}

impl ExplicitTensileTest {
    /// Runs the test on a fresh simulation of `model` (failure frozen).
    pub fn run(
        &self,
        model: &BondedModel,
        density: &[f64],
        params: ExplicitParams,
        faces: &FaceSets,
    ) -> Result<ExplicitTensileResult, SolveError> {
        let mut sim = ExplicitSim::new(
            model,
            density,
            ExplicitParams {
                failure: Failure::Frozen,
                ..params
            },
        )?;
        self.run_on(&mut sim, faces)
    }

    /// Runs the test on `sim` from its current state (which should be at equilibrium).
    pub fn run_on(
        &self,
        sim: &mut ExplicitSim,
        faces: &FaceSets,
    ) -> Result<ExplicitTensileResult, SolveError> {
        let a = self.axis;
        if a > 2 {
            return Err(SolveError::OutOfRange {
                name: "ExplicitTensileTest::axis",
                value: a as f64,
                expected: "0, 1 or 2",
            });
        }
        if !(self.strain.is_finite() && self.strain != 0.0) {
            return Err(SolveError::OutOfRange {
                name: "ExplicitTensileTest::strain",
                value: self.strain,
                expected: "finite and non-zero",
            });
        }
        let lateral = [(a + 1) % 3, (a + 2) % 3];
        let [lo_face, hi_face] = [&faces[2 * a], &faces[2 * a + 1]];
        if lo_face.is_empty() || hi_face.is_empty() {
            return Err(SolveError::EmptySet {
                what: "an end face set",
            });
        }
        let n = sim.poses().len();
        let (component, count) = sim.live_components();
        let kept = crate::tensile::load_bearing(&component, count, lo_face, hi_face)?;
        let active = |e: u32| kept[component[e as usize] as usize];
        let excluded: Vec<u32> = (0..n as u32).filter(|&e| !active(e)).collect();
        let filter =
            |set: &[u32]| -> Vec<u32> { set.iter().copied().filter(|&e| active(e)).collect() };
        let (lo, hi) = (filter(lo_face), filter(hi_face));

        let base: Vec<glam::DVec3> = sim.poses().iter().map(|p| p.position).collect();
        let mean = |set: &[u32], axis: usize, pos: &[glam::DVec3]| {
            set.iter().map(|&e| pos[e as usize][axis]).sum::<f64>() / set.len() as f64
        };
        let length = mean(&hi, a, &base) - mean(&lo, a, &base);
        let delta = self.strain * length;
        let (bb_lo, bb_hi) = sim.sphere_bounding_box();
        let extent = bb_hi - bb_lo;
        let area = self.section.area(extent[lateral[0]], extent[lateral[1]]);

        let saved_failure = sim.failure();
        sim.set_failure(Failure::Frozen)?;
        sim.clear_boundaries();
        let ramp_time = self.ramp_steps as f64 * sim.time_step();
        let mut axial = [false; 6];
        axial[a] = true;
        let dofs = match self.protocol {
            TensileProtocol::AxialEnds => axial,
            TensileProtocol::ClampedEnds => [true; 6],
        };
        let motion = |value: f64| {
            let mut target = [0.0; 6];
            target[a] = value;
            Motion::Displacement { target, ramp_time }
        };
        // The pin (AxialEnds only): lateral translations and axial spin of the min-face
        // element nearest the face centre, for each kept component.
        let pins = match self.protocol {
            TensileProtocol::AxialEnds => face_centre_pins(&lo, &component, &kept, &base, a),
            TensileProtocol::ClampedEnds => vec![],
        };
        let lo_rest: Vec<u32> = lo.iter().copied().filter(|e| !pins.contains(e)).collect();
        let result = (|| {
            let lo_set = sim.prescribe(Boundary {
                elements: lo_rest,
                dofs,
                motion: motion(0.0),
            })?;
            let pin_set = if pins.is_empty() {
                None
            } else {
                let mut pd = axial;
                pd[lateral[0]] = true;
                pd[lateral[1]] = true;
                pd[3 + a] = true;
                Some(sim.prescribe(Boundary {
                    elements: pins.clone(),
                    dofs: pd,
                    motion: motion(0.0),
                })?)
            };
            let hi_set = sim.prescribe(Boundary {
                elements: hi.clone(),
                dofs,
                motion: motion(delta),
            })?;
            if !excluded.is_empty() {
                sim.prescribe(Boundary::fixed(excluded.clone()))?;
            }
            let lo_reaction = |sim: &ExplicitSim| {
                sim.reaction(lo_set)[a] + pin_set.map_or(0.0, |p| sim.reaction(p)[a])
            };
            // Baseline: the force the faces carry before loading (the reactions now would
            // also hold the ramp's initial m·ü).
            let r0 = [-sim.internal_load(&lo).0[a], -sim.internal_load(&hi).0[a]];
            let run = sim.run_to_equilibrium(&self.equilibrium)?;
            let reactions = [lo_reaction(sim) - r0[0], sim.reaction(hi_set)[a] - r0[1]];
            let now: Vec<glam::DVec3> = sim.poses().iter().map(|p| p.position).collect();
            let strain = (mean(&hi, a, &now) - mean(&lo, a, &now)) / length - 1.0;
            let measured = |e: u32| {
                let s = (base[e as usize][a] - bb_lo[a]) / extent[a];
                active(e) && s >= self.lateral_region.0 && s <= self.lateral_region.1
            };
            let poisson_ratios = lateral_poisson_ratios(
                faces,
                a,
                measured,
                &base,
                |set, l| mean(set, l, &now) - mean(set, l, &base),
                strain,
            )?;
            let stress = reactions[1] / area;
            Ok(ExplicitTensileResult {
                young_modulus: stress / strain,
                poisson_ratio: 0.5 * (poisson_ratios[0] + poisson_ratios[1]),
                poisson_ratios,
                strain,
                stress,
                reactions,
                excluded_elements: excluded.len(),
                run,
            })
        })();
        sim.clear_boundaries();
        sim.set_failure(saved_failure)?;
        result
    }
}
