//! The static tensile test: one linear solve gives E_M and ν_M of a frozen sample.
//!
//! # Protocol (what a calibration law is only valid for)
//!
//! - Load: a displacement δ = ε·L along the test axis on the elements of the "max" end face,
//!   zero on the "min" end face. [`TensileProtocol::AxialEnds`] prescribes only the axial DOF
//!   (lateral motion and rotations free, as in André et al. 2012); three pins on the min face
//!   remove the remaining rigid modes without loading the sample.
//!   [`TensileProtocol::ClampedEnds`] fixes all six DOFs of both end faces.
//! - Strain: ε = δ / L, with L the distance between the mean axial positions of the two end
//!   sets (element centres).
//! - Stress: σ = F / A, F the axial reaction on the max face, A the cross-section
//!   ([`CrossSection`]): of the bounding box of the spheres for a prism (so a simple cubic
//!   lattice of pitch 2R gets the area 4R² per chain), or the disc (ellipse) inscribed in it
//!   for a cylinder loaded along its axis.
//! - Poisson's ratio: for each lateral axis, ε_lat from the mean lateral displacement of
//!   the two lateral face sets over the distance of their mean positions; ν = −⟨ε_lat⟩/ε.
//!   Only elements whose axial position lies in `lateral_region` (fractions of the sample
//!   length) count, so clamped ends can be kept out of ν.
//!
//! Elements not connected through bonds to *both* end faces (detached clusters, isolated
//! elements, fragments hanging from one face) carry no load and would make K singular: they
//! are excluded (held fixed) and reported.

use std::time::Instant;

use glam::DVec3;

use crate::SolveError;
use crate::cg::{self, CgParams, CgReport};
use crate::model::BondedModel;
use crate::sparse::BlockMatrix;

/// The shape of the section normal to the test axis, from which the stress's area is
/// taken: the spheres' bounding box gives its extents `w₁ × w₂` across the axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CrossSection {
    /// A rectangle, `A = w₁ w₂`: a box, or any prism loaded along an edge.
    #[default]
    Rectangle,
    /// The ellipse inscribed in the bounding rectangle, `A = π w₁ w₂ / 4`: a cylinder
    /// loaded along its axis.
    Disc,
}

impl CrossSection {
    /// The area, m², of the section whose bounding rectangle is `w1 × w2` (m).
    pub fn area(self, w1: f64, w2: f64) -> f64 {
        match self {
            CrossSection::Rectangle => w1 * w2,
            CrossSection::Disc => std::f64::consts::FRAC_PI_4 * w1 * w2,
        }
    }
}

/// How the ends of the sample are held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TensileProtocol {
    /// Axial displacement prescribed on both end faces; lateral DOFs and rotations free.
    #[default]
    AxialEnds,
    /// All six DOFs of both end faces prescribed (lateral contraction blocked at the ends).
    ClampedEnds,
}

/// The six boundary sets of a box-shaped sample, element indices:
/// `[x_min, x_max, y_min, y_max, z_min, z_max]`.
pub type FaceSets = [Vec<u32>; 6];

/// A static tensile test.
#[derive(Clone, Debug, PartialEq)]
pub struct TensileTest {
    /// Test axis: 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Applied axial strain. The problem is linear, so its size only matters against
    /// round-off; 1e-4 is the order of a real elastic test.
    pub strain: f64,
    /// How the ends are held.
    pub protocol: TensileProtocol,
    /// The section's shape (the stress's area). Default [`CrossSection::Rectangle`].
    pub section: CrossSection,
    /// Where the axial strain that E is taken from is measured: `None` (the default), the
    /// applied ε; `Some((a, b))`, the change of distance of two slices of the sample at the
    /// fractions `a < b` of its length (each the elements within 5 % of the length of it),
    /// as an extensometer on the middle of a specimen measures it, clear of the ends.
    pub strain_region: Option<(f64, f64)>,
    /// Thickness of the end layers held (and of the lateral face sets), m: the elements
    /// whose centre lies within it of a face ([`TensileTest::faces`]). `None` (the default):
    /// two mean radii.
    pub end_layer: Option<f64>,
    /// The part of the sample length (as fractions 0..1 along the axis) whose lateral face
    /// elements measure ν. The whole length for free ends; the middle half for clamped ends.
    pub lateral_region: (f64, f64),
    /// Conjugate-gradient settings (the default solver).
    pub cg: CgParams,
    /// Which linear solver.
    pub solver: LinearSolver,
}

/// The linear solver of a static test.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinearSolver {
    /// Block-Jacobi preconditioned conjugate gradients (default: least memory, parallel).
    #[default]
    ConjugateGradient,
    /// faer's sparse Cholesky (AMD ordering): exact to round-off, more memory; pays off
    /// for many right-hand sides on one matrix.
    Cholesky,
}

impl Default for TensileTest {
    fn default() -> Self {
        Self {
            axis: 0,
            strain: 1e-4,
            protocol: TensileProtocol::AxialEnds,
            section: CrossSection::Rectangle,
            strain_region: None,
            end_layer: None,
            lateral_region: (0.0, 1.0),
            cg: CgParams::default(),
            solver: LinearSolver::ConjugateGradient,
        }
    }
}

/// What a tensile test measured.
#[derive(Clone, Debug)]
pub struct TensileResult {
    /// Apparent Young's modulus E_M, Pa.
    pub young_modulus: f64,
    /// Apparent Poisson's ratio ν_M (mean of the two lateral directions).
    pub poisson_ratio: f64,
    /// ν_M of each lateral direction (in axis order, skipping the test axis).
    pub poisson_ratios: [f64; 2],
    /// Axial strain ε: the applied one, or the one measured in `strain_region`.
    pub strain: f64,
    /// Axial stress σ, Pa.
    pub stress: f64,
    /// Axial reactions on the min and max end faces, N (equal and opposite at equilibrium).
    pub reactions: [f64; 2],
    /// Linear solve report.
    pub solve: CgReport,
    /// Elements excluded as not load-bearing.
    pub excluded_elements: usize,
    /// Bond-graph components excluded.
    pub excluded_components: usize,
    /// Displacement of each element, m.
    pub displacement: Vec<DVec3>,
    /// Rotation vector of each element, rad.
    pub rotation: Vec<DVec3>,
    /// Wall time of assembly and solve, s.
    pub wall_seconds: f64,
}

impl TensileTest {
    /// The face sets of `sample` this test holds and measures: layers of `end_layer`.
    pub fn faces(&self, sample: &dem_domain::Sample) -> FaceSets {
        let thickness = self.end_layer.unwrap_or(2.0 * sample.mean_radius());
        crate::model::face_layers(sample, thickness)
    }

    /// Runs the test on `model` with boundary sets `faces`.
    pub fn run(&self, model: &BondedModel, faces: &FaceSets) -> Result<TensileResult, SolveError> {
        self.run_with_bonds(model, faces, None)
    }

    /// Runs the test with only the bonds `active[b] == true` (a damaged, frozen sample).
    pub fn run_with_bonds(
        &self,
        model: &BondedModel,
        faces: &FaceSets,
        bond_active: Option<&[bool]>,
    ) -> Result<TensileResult, SolveError> {
        self.run_started(model, faces, bond_active, None)
    }

    /// [`TensileTest::run`] with the free DOFs starting from the field of `earlier`, a test of
    /// the same elements and faces: a warm start. When only the stiffness scale changed (a
    /// beam modulus E_m times a constant, the bonds and radius ratio kept), that field is
    /// already the answer: if it meets the tolerance on this model's own system, the test
    /// takes no CG iteration and builds no multigrid hierarchy ([`crate::cg::solve_from_start`]).
    ///
    /// # Errors
    /// As [`TensileTest::run`], and [`SolveError::LengthMismatch`] when `earlier` is not of
    /// this model's elements.
    pub fn run_from(
        &self,
        model: &BondedModel,
        faces: &FaceSets,
        earlier: &TensileResult,
    ) -> Result<TensileResult, SolveError> {
        for (what, got) in [
            ("earlier displacements", earlier.displacement.len()),
            ("earlier rotations", earlier.rotation.len()),
        ] {
            if got != model.len() {
                return Err(SolveError::LengthMismatch {
                    what,
                    expected: model.len(),
                    got,
                });
            }
        }
        self.run_started(model, faces, None, Some(earlier))
    }

    fn run_started(
        &self,
        model: &BondedModel,
        faces: &FaceSets,
        bond_active: Option<&[bool]>,
        earlier: Option<&TensileResult>,
    ) -> Result<TensileResult, SolveError> {
        let start = Instant::now();
        if self.axis > 2 {
            return Err(SolveError::OutOfRange {
                name: "TensileTest::axis",
                value: self.axis as f64,
                expected: "0, 1 or 2",
            });
        }
        if !(self.strain.is_finite() && self.strain != 0.0) {
            return Err(SolveError::OutOfRange {
                name: "TensileTest::strain",
                value: self.strain,
                expected: "finite and non-zero",
            });
        }
        let n = model.len();
        let a = self.axis;
        let lateral = [(a + 1) % 3, (a + 2) % 3];
        let [lo_face, hi_face] = [&faces[2 * a], &faces[2 * a + 1]];
        if lo_face.is_empty() || hi_face.is_empty() {
            return Err(SolveError::EmptySet {
                what: "an end face set",
            });
        }

        // Keep the bond-graph components that reach both end faces.
        let (component, count) = model.active_components(bond_active);
        let kept = crate::tensile::load_bearing(&component, count, lo_face, hi_face)?;
        let active = |e: u32| kept[component[e as usize] as usize];
        let excluded_elements = (0..n as u32).filter(|&e| !active(e)).count();
        let excluded_components = kept.iter().filter(|&&k| !k).count();

        let axial_pos = |e: u32| model.positions[e as usize][a];
        let mean = |set: &[u32], f: &dyn Fn(u32) -> f64| {
            let v: Vec<f64> = set.iter().copied().filter(|&e| active(e)).map(f).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let length = mean(hi_face, &axial_pos) - mean(lo_face, &axial_pos);
        let delta = self.strain * length;

        // Prescribed DOFs and values. The free DOFs start from the affine field of a
        // homogeneous bar (axial strain ε, lateral −ν₀ε about the centroid): most of the
        // answer, so CG only has to find the fluctuation.
        let mut fixed = vec![false; 6 * n];
        let mut u = vec![0.0; 6 * n];
        let x0 = mean(lo_face, &axial_pos);
        let centroid = model.positions.iter().sum::<DVec3>() / n as f64;
        const NU_GUESS: f64 = 0.2;
        for e in 0..n as u32 {
            let d = 6 * e as usize;
            if !active(e) {
                fixed[d..d + 6].fill(true);
                continue;
            }
            if let Some(r) = earlier {
                let (du, dw) = (r.displacement[e as usize], r.rotation[e as usize]);
                u[d..d + 6].copy_from_slice(&[du.x, du.y, du.z, dw.x, dw.y, dw.z]);
                continue;
            }
            let p = model.positions[e as usize];
            u[d + a] = self.strain * (p[a] - x0);
            for &l in &lateral {
                u[d + l] = -NU_GUESS * self.strain * (p[l] - centroid[l]);
            }
        }
        for (face, value) in [(lo_face, 0.0), (hi_face, delta)] {
            for &e in face.iter().filter(|&&e| active(e)) {
                let d = 6 * e as usize;
                match self.protocol {
                    TensileProtocol::AxialEnds => fixed[d + a] = true,
                    TensileProtocol::ClampedEnds => {
                        fixed[d..d + 6].fill(true);
                        u[d..d + 6].fill(0.0);
                    }
                }
                u[d + a] = value;
            }
        }
        if self.protocol == TensileProtocol::AxialEnds {
            // Only the axial DOF is held at the ends, so each kept component could still
            // translate laterally and spin about the axis: hold those three DOFs of one
            // element of its min face. The beams tie every other element to it, so that
            // removes exactly those modes and loads nothing.
            for centre in face_centre_pins(lo_face, &component, &kept, &model.positions, a) {
                let d = 6 * centre as usize;
                fixed[d + lateral[0]] = true;
                fixed[d + lateral[1]] = true;
                fixed[d + 3 + a] = true;
            }
        }

        let mut k = BlockMatrix::zeros(crate::sparse::BlockPattern::new(n, &model.ends));
        k.refill(model, bond_active);
        let f = vec![0.0; 6 * n];
        let solve = match self.solver {
            LinearSolver::ConjugateGradient if earlier.is_some() => {
                cg::solve_from_start(&k, &fixed, &model.positions, &f, &mut u, &self.cg)?
            }
            LinearSolver::ConjugateGradient => {
                cg::solve(&k, &fixed, &model.positions, &f, &mut u, &self.cg)?
            }
            LinearSolver::Cholesky => {
                crate::direct::Cholesky::new(&k, &fixed)?.solve(&k, &f, &mut u);
                CgReport {
                    iterations: 0,
                    relative_residual: cg::relative_residual(&k, &fixed, &f, &u),
                }
            }
        };

        // Reactions: the internal forces on the prescribed faces.
        let mut ku = vec![0.0; 6 * n];
        k.multiply(&u, &mut ku);
        let reaction = |face: &[u32]| -> f64 {
            face.iter()
                .copied()
                .filter(|&e| active(e))
                .map(|e| ku[6 * e as usize + a])
                .sum()
        };
        let reactions = [reaction(lo_face), reaction(hi_face)];
        let (bb_lo, bb_hi) = model.bounding_box();
        let extent = bb_hi - bb_lo;
        let area = self.section.area(extent[lateral[0]], extent[lateral[1]]);
        let stress = reactions[1] / area;

        let strain = match self.strain_region {
            None => self.strain,
            Some((fa, fb)) => {
                let slice = |f: f64| -> Result<Vec<u32>, SolveError> {
                    let set: Vec<u32> = (0..n as u32)
                        .filter(|&e| {
                            let s = (model.positions[e as usize][a] - bb_lo[a]) / extent[a];
                            active(e) && (s - f).abs() <= 0.05
                        })
                        .collect();
                    if set.is_empty() {
                        return Err(SolveError::EmptyStrainSlice { at: f });
                    }
                    Ok(set)
                };
                let (lo, hi) = (slice(fa)?, slice(fb)?);
                let gauge = mean(&hi, &axial_pos) - mean(&lo, &axial_pos);
                let opening =
                    mean(&hi, &|e| u[6 * e as usize + a]) - mean(&lo, &|e| u[6 * e as usize + a]);
                opening / gauge
            }
        };
        let measured = |e: u32| {
            let s = (model.positions[e as usize][a] - bb_lo[a]) / extent[a];
            active(e) && s >= self.lateral_region.0 && s <= self.lateral_region.1
        };
        let poisson_ratios = lateral_poisson_ratios(
            faces,
            a,
            measured,
            &model.positions,
            |set, l| mean(set, &|e| u[6 * e as usize + l]),
            strain,
        )?;
        let displacement = (0..n)
            .map(|e| DVec3::new(u[6 * e], u[6 * e + 1], u[6 * e + 2]))
            .collect();
        let rotation = (0..n)
            .map(|e| DVec3::new(u[6 * e + 3], u[6 * e + 4], u[6 * e + 5]))
            .collect();
        Ok(TensileResult {
            young_modulus: stress / strain,
            poisson_ratio: 0.5 * (poisson_ratios[0] + poisson_ratios[1]),
            poisson_ratios,
            strain,
            stress,
            reactions,
            solve,
            excluded_elements,
            excluded_components,
            displacement,
            rotation,
            wall_seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// For each kept component of the bond graph (`component`: each element's, `kept`: by
/// component), the element of `lo_face` nearest the face centre across `axis` (lowest
/// index on a tie): the one whose lateral and axial-spin DOFs a test with axial-only ends
/// holds.
pub(crate) fn face_centre_pins(
    lo_face: &[u32],
    component: &[u32],
    kept: &[bool],
    positions: &[DVec3],
    axis: usize,
) -> Vec<u32> {
    let lateral = [(axis + 1) % 3, (axis + 2) % 3];
    let mut pins = vec![];
    for (c, _) in kept.iter().enumerate().filter(|(_, k)| **k) {
        let members: Vec<u32> = lo_face
            .iter()
            .copied()
            .filter(|&e| component[e as usize] as usize == c)
            .collect();
        let centroid = members
            .iter()
            .map(|&e| positions[e as usize])
            .sum::<DVec3>()
            / members.len() as f64;
        let off_axis = |e: u32| {
            let d = positions[e as usize] - centroid;
            d[lateral[0]].hypot(d[lateral[1]])
        };
        if let Some(centre) = members
            .iter()
            .copied()
            .min_by(|&i, &j| off_axis(i).total_cmp(&off_axis(j)).then(i.cmp(&j)))
        {
            pins.push(centre);
        }
    }
    pins
}

/// ν_M across each lateral direction of a test along `axis` under axial `strain`: the
/// opening of the two lateral faces over their width, from the elements `measured` keeps.
/// `positions` are the unloaded ones; `mean_displacement(set, l)` is the mean displacement
/// of `set` along `l`.
///
/// # Errors
/// [`SolveError::EmptySet`] when a lateral face has no measured element.
pub(crate) fn lateral_poisson_ratios(
    faces: &FaceSets,
    axis: usize,
    measured: impl Fn(u32) -> bool,
    positions: &[DVec3],
    mean_displacement: impl Fn(&[u32], usize) -> f64,
    strain: f64,
) -> Result<[f64; 2], SolveError> {
    let lateral = [(axis + 1) % 3, (axis + 2) % 3];
    let mut poisson_ratios = [0.0; 2];
    for (k, &l) in lateral.iter().enumerate() {
        let set =
            |face: &[u32]| -> Vec<u32> { face.iter().copied().filter(|&e| measured(e)).collect() };
        let (lo, hi) = (set(&faces[2 * l]), set(&faces[2 * l + 1]));
        if lo.is_empty() || hi.is_empty() {
            return Err(SolveError::EmptySet {
                what: "a lateral face set in the measurement region",
            });
        }
        let mean_position = |set: &[u32]| {
            set.iter().map(|&e| positions[e as usize][l]).sum::<f64>() / set.len() as f64
        };
        let width = mean_position(&hi) - mean_position(&lo);
        let opening = mean_displacement(&hi, l) - mean_displacement(&lo, l);
        poisson_ratios[k] = -(opening / width) / strain;
    }
    Ok(poisson_ratios)
}

/// Which of the `count` bond-graph components (`component`: each element's) reach both end
/// faces `lo_face` and `hi_face`, and so carry the load of a tensile test.
///
/// # Errors
/// [`SolveError::NoLoadPath`] when none does.
pub(crate) fn load_bearing(
    component: &[u32],
    count: usize,
    lo_face: &[u32],
    hi_face: &[u32],
) -> Result<Vec<bool>, SolveError> {
    let mut touches = vec![[false; 2]; count];
    for (side, face) in [lo_face, hi_face].into_iter().enumerate() {
        for &e in face {
            touches[component[e as usize] as usize][side] = true;
        }
    }
    let kept: Vec<bool> = touches.iter().map(|t| t[0] && t[1]).collect();
    if !kept.iter().any(|&k| k) {
        return Err(SolveError::NoLoadPath);
    }
    Ok(kept)
}
