//! Periodic cells: the homogenised (bulk) stiffness and free thermal strain of a bonded
//! network without boundaries.
//!
//! # Kinematics
//!
//! A [`PeriodicModel`] lives in a [`PeriodicCell`] of edges L; bond b joins element i to the
//! image of element j shifted by s_b cells, with reference vector d_b = x_j + s_b∘L − x_i
//! (dem-domain's [`Sample::bond_vector`]). Under a macroscopic strain E (symmetric 3×3) the
//! displacements are
//!
//! ```text
//! u_i = E·x_i + ũ_i ,      ũ and the rotations ω periodic (one value per element)
//! ```
//!
//! so the far end of bond b moves by E·(x_j + s_b∘L) + ũ_j, and, because a beam's energy is
//! blind to a common translation of its ends, the bond sees the generalised displacement
//!
//! ```text
//! q_b = (ũ_i, ω_i, ũ_j + E·d_b, ω_j).
//! ```
//!
//! A symmetric E has no macroscopic rotation, so the rotations ω are periodic as they are.
//!
//! # Equilibrium and stress
//!
//! With K_b the 12×12 reference stiffness of dem-beam's [`BeamBond`] (the force law is
//! not re-implemented here), the energy per cell is W = ½ Σ_b q_bᵀ K_b q_b − Σ_b g_b(ΔT)·q_b,
//! g_b(ΔT) the bond's generalised forces at the reference poses after a uniform temperature
//! change (free-length change). Minimising over (ũ, ω) gives one sparse system
//!
//! ```text
//! K (ũ, ω) = Σ_b P_bᵀ [ g_b(ΔT) − K_b (0, 0, E·d_b, 0) ]
//! ```
//!
//! on the usual block pattern (pairs i–j, whatever their shift). Its null space is the three
//! rigid translations of each bond-graph component (a uniform rotation of a periodic network
//! bends every bond, so it is not a rigid mode); they are removed by holding the translation of
//! one element per component. A component that does not wrap around the cell (a cluster with
//! no bond path to its own image: rattlers, detached fragments) carries no macroscopic load
//! and would add rotational rigid modes: it is excluded, its elements held, and reported.
//!
//! The volume-averaged (Love–Weber / virial) stress is the derivative of W with respect to
//! E, which at equilibrium is
//!
//! ```text
//! σ = (1/V) Σ_b F₁,b ⊗ d_b ,     F₁,b = [g_b(ΔT) − K_b q_b]₁  (force of bond b on element i)
//! ```
//!
//! V = L_x L_y L_z. Each bond balances moments, T₁ + T₂ + d_b × F₂ = 0, and each element is in
//! torque equilibrium, so σ is symmetric; its antisymmetric part is reported as a check.
//!
//! # The homogenised stiffness
//!
//! Six unit macro strains in Voigt order (11, 22, 33, 23, 13, 12, engineering shear
//! γ = 2ε), on one assembled matrix (and one factorisation with the Cholesky solver), give
//! the 6×6 stiffness C column by column (σ_Voigt = C·e).
//! From it:
//!
//! - the isotropic projection (the nearest isotropic tensor in the Frobenius norm of Mandel
//!   notation): K = (C₁₁+C₂₂+C₃₃ + 2(C₁₂+C₁₃+C₂₃))/9,
//!   G = (C₁₁+C₂₂+C₃₃ − (C₁₂+C₁₃+C₂₃) + 3(C₄₄+C₅₅+C₆₆))/15, E = 9KG/(3K+G),
//!   ν = (3K−2G)/(2(3K+G));
//! - the anisotropy ‖C − C_iso‖/‖C‖ in the Mandel norm (shear rows and columns × √2), 0 for
//!   an isotropic sample;
//! - directional moduli from the compliance S = C⁻¹: E_a = 1/S_aa, ν_ab = −S_ab/S_aa,
//!   G_a = 1/S_(a+3)(a+3).
//!
//! # Free thermal strain
//!
//! A cell that may deform freely under a uniform ΔT has zero macro stress:
//! σ(E, ΔT) = C·E + σ_T(ΔT) = 0, with σ_T the stress at E = 0, so E = −C⁻¹σ_T. For one phase
//! (every segment with the same α) the answer is E = α ΔT I exactly, with every bond at its
//! free length; a composite gives its effective thermal expansion.

use std::time::Instant;

use dem_beam::{BeamBond, BeamMaterial, ElementPose};
use dem_domain::{ImageShift, PeriodicCell, Sample};
use glam::DVec3;
use rayon::prelude::*;

use crate::cg::{self, CgParams, CgReport, invert6};
use crate::direct::Cholesky;
use crate::model::{InterfaceRule, bond_components, bond_materials};
use crate::sparse::{BlockMatrix, BlockPattern};
use crate::{LinearSolver, SolveError};

mod cooling;
mod elasticity;
mod system;

pub use cooling::PeriodicCooling;
use elasticity::solve6;
pub use elasticity::{anisotropy, directional_moduli, isotropic_projection, isotropic_stiffness};
use system::*;

/// A 3×3 tensor, row-major.
pub type Tensor3 = [[f64; 3]; 3];

/// A 6×6 matrix in Voigt order (11, 22, 33, 23, 13, 12), engineering shear strains.
pub type Voigt6 = [[f64; 6]; 6];

/// The tensor indices of each Voigt component.
pub const VOIGT: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

/// Bonds per parallel work unit when the bond stiffnesses are made: fixed, so the result
/// never depends on the thread count.
const CHUNK: usize = 4096;

/// Elements and beams in a periodic cell: a bonded network without boundaries.
///
/// Bond b joins element `ends[b][0]` at x_i to the image of element `ends[b][1]` at
/// x_j + `shifts[b]`∘L; its beam was made between those two points.
#[derive(Clone, Debug)]
pub struct PeriodicModel {
    /// The periodic cell.
    pub cell: PeriodicCell,
    /// Reference centres, m.
    pub positions: Vec<DVec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// The two elements of each bond.
    pub ends: Vec<[u32; 2]>,
    /// The image shift of each bond's second element.
    pub shifts: Vec<ImageShift>,
    /// The beam of each bond, made in the reference state.
    pub beams: Vec<BeamBond>,
}

impl PeriodicModel {
    /// Makes a beam for every bond `ends[b]` with image shift `shifts[b]`; `materials(b)`
    /// gives the parameters of its two segments (element `ends[b][0]`'s side first).
    ///
    /// # Errors
    /// [`SolveError::InvalidModel`] for arrays of different lengths, an index out of range or
    /// a bond from an element to itself; [`SolveError::Bond`] when a beam cannot be made.
    pub fn build(
        cell: PeriodicCell,
        positions: Vec<DVec3>,
        radii: Vec<f64>,
        ends: Vec<[u32; 2]>,
        shifts: Vec<ImageShift>,
        materials: impl Fn(usize) -> [BeamMaterial; 2] + Sync,
    ) -> Result<Self, SolveError> {
        crate::model::check_topology(&positions, &radii, &ends)?;
        if ends.len() != shifts.len() {
            return Err(SolveError::InvalidModel(crate::ModelDefect::Count {
                what: "image shifts",
                got: shifts.len(),
                per: "bonds",
                expected: ends.len(),
            }));
        }
        let beams = ends
            .par_iter()
            .zip(shifts.par_iter())
            .enumerate()
            .map(|(b, (&[i, j], &s))| {
                let (i, j) = (i as usize, j as usize);
                let [m1, m2] = materials(b);
                BeamBond::new(
                    [
                        ElementPose::at(positions[i]),
                        ElementPose::at(positions[j] + cell.offset(s)),
                    ],
                    [radii[i], radii[j]],
                    [&m1, &m2],
                )
                .map_err(|source| SolveError::Bond { bond: b, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            cell,
            positions,
            radii,
            ends,
            shifts,
            beams,
        })
    }

    /// The mechanical model of a bonded periodic sample: phase `p` uses `phases[p]`, bonds
    /// between phases follow `rule` (as [`crate::BondedModel::from_sample`]).
    ///
    /// # Errors
    /// [`SolveError::InvalidModel`] when the sample is not periodic or has a phase without
    /// material; [`SolveError::Bond`] when a beam cannot be made.
    pub fn from_sample(
        sample: &Sample,
        phases: &[BeamMaterial],
        rule: InterfaceRule,
    ) -> Result<Self, SolveError> {
        let Some(cell) = sample.periodic_cell() else {
            return Err(SolveError::InvalidModel(crate::ModelDefect::NotPeriodic));
        };
        let pair = bond_materials(sample, phases, rule)?;
        Self::build(
            *cell,
            sample.positions.clone(),
            sample.radii.clone(),
            sample.bonds.iter().map(|b| [b.i, b.j]).collect(),
            sample.bonds.iter().map(|b| b.shift).collect(),
            pair,
        )
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the model has no elements.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Cell volume V, m³.
    pub fn volume(&self) -> f64 {
        self.cell.volume()
    }

    /// Reference vector d_b = x_j + s_b∘L − x_i of bond `b`, m.
    pub fn bond_vector(&self, b: usize) -> DVec3 {
        let [i, j] = self.ends[b];
        self.positions[j as usize] + self.cell.offset(self.shifts[b]) - self.positions[i as usize]
    }

    /// The reference poses of bond `b`'s two ends: element i, and the image of element j.
    pub fn reference_poses(&self, b: usize) -> [ElementPose; 2] {
        let [i, j] = self.ends[b];
        [
            ElementPose::at(self.positions[i as usize]),
            ElementPose::at(self.positions[j as usize] + self.cell.offset(self.shifts[b])),
        ]
    }

    /// The 12×12 tangent stiffness of bond `b` about the reference state (P₁, ω₁, P₂, ω₂).
    pub fn reference_stiffness(&self, b: usize) -> [[f64; 12]; 12] {
        self.beams[b].stiffness(self.reference_poses(b), 0.0)
    }
}

/// A homogenisation test on a periodic cell: the linear response to macro strains and a
/// uniform temperature change, with the periodic fluctuations solved for.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicTest {
    /// The linear solver. Default [`LinearSolver::ConjugateGradient`] (six CG solves on one
    /// preconditioner, multigrid from 2000 elements up): faster than one Cholesky
    /// factorisation for all six strains from a few thousand elements on, as the factor's
    /// fill grows fast in a periodic network (measured per 5k / 20k-element cell with
    /// block-Jacobi CG: 4 s / 19 s, against 6 s / 83–116 s with Cholesky, the same E to
    /// 1e-5). [`LinearSolver::Cholesky`] is exact to round-off.
    pub solver: LinearSolver,
    /// Conjugate-gradient settings, when `solver` is [`LinearSolver::ConjugateGradient`].
    pub cg: CgParams,
}

impl Default for PeriodicTest {
    fn default() -> Self {
        Self {
            solver: LinearSolver::ConjugateGradient,
            cg: CgParams::default(),
        }
    }
}

/// The response of a periodic cell to one macro strain and temperature change.
#[derive(Clone, Debug)]
pub struct PeriodicResponse {
    /// The imposed macro strain E.
    pub strain: Tensor3,
    /// The imposed uniform temperature change ΔT, K.
    pub delta_t: f64,
    /// Volume-averaged stress (symmetric part), Pa.
    pub stress: Tensor3,
    /// max |σ_ab − σ_ba| / max |σ_ab|: zero at exact equilibrium (moment balance).
    pub stress_asymmetry: f64,
    /// Periodic displacement fluctuation ũ of each element, m.
    pub fluctuation: Vec<DVec3>,
    /// Rotation of each element, rad.
    pub rotation: Vec<DVec3>,
    /// Linear solve report (iterations 0 for Cholesky).
    pub solve: CgReport,
}

/// The isotropic part of a stiffness tensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IsotropicElasticity {
    /// Bulk modulus K, Pa.
    pub bulk_modulus: f64,
    /// Shear modulus G, Pa.
    pub shear_modulus: f64,
    /// Young's modulus 9KG/(3K+G), Pa.
    pub young_modulus: f64,
    /// Poisson's ratio (3K−2G)/(2(3K+G)).
    pub poisson_ratio: f64,
}

/// Moduli along the cell axes, from the compliance S = C⁻¹.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalModuli {
    /// E_a = 1/S_aa for a = x, y, z, Pa.
    pub young_moduli: [f64; 3],
    /// ν_ab = −S_ab/S_aa: lateral contraction along b under uniaxial stress along a
    /// (diagonal 0).
    pub poisson_ratios: [[f64; 3]; 3],
    /// G_yz, G_xz, G_xy = 1/S_44, 1/S_55, 1/S_66, Pa.
    pub shear_moduli: [f64; 3],
}

/// The homogenised stiffness of a periodic cell.
#[derive(Clone, Debug)]
pub struct PeriodicStiffness {
    /// The 6×6 stiffness C (Voigt, engineering shear), Pa: σ = C·e.
    pub stiffness: Voigt6,
    /// Its isotropic projection.
    pub isotropic: IsotropicElasticity,
    /// ‖C − C_iso‖ / ‖C‖ in the Mandel norm: 0 for an isotropic sample.
    pub anisotropy: f64,
    /// max |C_ab − C_ba| / max |C_ab|: zero up to the solver's accuracy.
    pub major_asymmetry: f64,
    /// Moduli along the cell axes.
    pub directional: DirectionalModuli,
    /// Largest stress asymmetry over the six load cases.
    pub stress_asymmetry: f64,
    /// One solve report per load case.
    pub solves: Vec<CgReport>,
    /// Elements excluded as not load-bearing (in components that do not wrap the cell).
    pub excluded_elements: usize,
    /// Bond-graph components excluded.
    pub excluded_components: usize,
    /// Wall time of assembly, factorisation and solves, s.
    pub wall_seconds: f64,
}

/// The free (zero macro stress) response of a periodic cell to a uniform ΔT.
#[derive(Clone, Debug)]
pub struct FreeThermalResponse {
    /// The temperature change ΔT, K.
    pub delta_t: f64,
    /// The macro strain of the free cell.
    pub strain: Tensor3,
    /// Effective (volumetric) thermal expansion tr(E)/(3ΔT), 1/K.
    pub thermal_expansion: f64,
    /// The stress re-measured at that strain and ΔT by a separate solve: zero up to the
    /// solver's accuracy, Pa.
    pub residual_stress: Tensor3,
    /// The stress of the clamped cell (E = 0) at ΔT, Pa.
    pub clamped_stress: Tensor3,
    /// The cell's homogenised stiffness, which the strain was solved with.
    pub stiffness: PeriodicStiffness,
}

enum Factor {
    Cholesky(Cholesky),
    /// CG with its preconditioner built once for the six load cases. (Multigrid's rotation
    /// modes use the wrapped positions, so an aggregate cut by a cell face gets poor ones:
    /// the preconditioner stays valid, only less sharp there.)
    Cg(CgParams, Box<dyn cg::Preconditioner>),
}

/// One assembled and factorised periodic system, shared by all load cases.
struct System<'a> {
    model: &'a PeriodicModel,
    active: Vec<bool>,
    stiffness: Vec<[[f64; 12]; 12]>,
    matrix: BlockMatrix,
    fixed: Vec<bool>,
    factor: Factor,
    excluded_elements: usize,
    excluded_components: usize,
}

impl PeriodicTest {
    /// The homogenised 6×6 stiffness of `model`.
    ///
    /// # Errors
    /// [`SolveError::NoLoadPath`] when no bond-graph component wraps around the cell;
    /// [`SolveError::NotPositiveDefinite`] / [`SolveError::NotConverged`] from the solver.
    pub fn stiffness(&self, model: &PeriodicModel) -> Result<PeriodicStiffness, SolveError> {
        self.stiffness_with_bonds(model, None)
    }

    /// [`PeriodicTest::stiffness`] with only the bonds `active[b] == true` (a damaged,
    /// frozen sample).
    ///
    /// # Errors
    /// As [`PeriodicTest::stiffness`], and [`SolveError::InvalidModel`] for a mask of the
    /// wrong length.
    pub fn stiffness_with_bonds(
        &self,
        model: &PeriodicModel,
        active: Option<&[bool]>,
    ) -> Result<PeriodicStiffness, SolveError> {
        let start = Instant::now();
        let system = System::new(model, active, self)?;
        system.stiffness(start)
    }

    /// The response to macro strain `strain` (symmetrised) and uniform temperature change
    /// `delta_t` (K).
    ///
    /// # Errors
    /// As [`PeriodicTest::stiffness_with_bonds`], and [`SolveError::OutOfRange`] for a
    /// non-finite strain or ΔT.
    pub fn response(
        &self,
        model: &PeriodicModel,
        active: Option<&[bool]>,
        strain: Tensor3,
        delta_t: f64,
    ) -> Result<PeriodicResponse, SolveError> {
        check_load(&strain, delta_t)?;
        System::new(model, active, self)?.solve_case(&symmetrised(&strain), delta_t)
    }

    /// The macro strain of a free cell (zero macro stress) after a uniform temperature
    /// change `delta_t` (K), with the stress re-measured there as a check.
    ///
    /// # Errors
    /// As [`PeriodicTest::response`].
    pub fn free_thermal_response(
        &self,
        model: &PeriodicModel,
        active: Option<&[bool]>,
        delta_t: f64,
    ) -> Result<FreeThermalResponse, SolveError> {
        let start = Instant::now();
        check_load(&[[0.0; 3]; 3], delta_t)?;
        let system = System::new(model, active, self)?;
        let stiffness = system.stiffness(start)?;
        let clamped = system.solve_case(&[[0.0; 3]; 3], delta_t)?;
        let rhs: [f64; 6] = VOIGT.map(|(a, b)| -clamped.stress[a][b]);
        let e = solve6(&stiffness.stiffness, &rhs)
            .ok_or(SolveError::NotPositiveDefinite { iteration: 0 })?;
        let mut strain = [[0.0; 3]; 3];
        for (k, &(a, b)) in VOIGT.iter().enumerate() {
            // Engineering shear in Voigt, tensor components here.
            let v = if a == b { e[k] } else { 0.5 * e[k] };
            strain[a][b] = v;
            strain[b][a] = v;
        }
        let check = system.solve_case(&strain, delta_t)?;
        let trace = strain[0][0] + strain[1][1] + strain[2][2];
        Ok(FreeThermalResponse {
            delta_t,
            strain,
            thermal_expansion: if delta_t != 0.0 {
                trace / (3.0 * delta_t)
            } else {
                0.0
            },
            residual_stress: check.stress,
            clamped_stress: clamped.stress,
            stiffness,
        })
    }
}

fn check_load(strain: &Tensor3, delta_t: f64) -> Result<(), SolveError> {
    if let Some(&value) = strain.iter().flatten().find(|v| !v.is_finite()) {
        return Err(SolveError::OutOfRange {
            name: "macro strain",
            value,
            expected: "finite",
        });
    }
    if !delta_t.is_finite() {
        return Err(SolveError::OutOfRange {
            name: "temperature change",
            value: delta_t,
            expected: "finite",
        });
    }
    Ok(())
}

fn symmetrised(e: &Tensor3) -> Tensor3 {
    let mut s = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            s[a][b] = 0.5 * (e[a][b] + e[b][a]);
        }
    }
    s
}

/// For each bond-graph component (of the bonds with `active`), whether it wraps around the
/// cell: whether some cycle of bonds adds up to a non-zero cell shift. Walks each component
/// from its smallest element, giving every element the image index it is reached at; a bond
/// to an element already reached at another image closes such a cycle.
fn wrapping(model: &PeriodicModel, active: &[bool], component: &[u32], count: usize) -> Vec<bool> {
    let n = model.len();
    let mut start = vec![0usize; n + 1];
    for (b, &[i, j]) in model.ends.iter().enumerate() {
        if active[b] {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut adj = vec![(0u32, [0i32; 3]); start[n]];
    let mut cursor = start.clone();
    for (b, &[i, j]) in model.ends.iter().enumerate() {
        if active[b] {
            let s = model.shifts[b].map(i32::from);
            adj[cursor[i as usize]] = (j, s);
            cursor[i as usize] += 1;
            adj[cursor[j as usize]] = (i, s.map(|v| -v));
            cursor[j as usize] += 1;
        }
    }
    let mut image: Vec<Option<[i32; 3]>> = vec![None; n];
    let mut wraps = vec![false; count];
    let mut stack = Vec::new();
    for root in 0..n {
        if image[root].is_some() {
            continue;
        }
        image[root] = Some([0; 3]);
        stack.push(root);
        while let Some(e) = stack.pop() {
            let here = image[e].expect("visited");
            for &(f, s) in &adj[start[e]..start[e + 1]] {
                let want = [here[0] + s[0], here[1] + s[1], here[2] + s[2]];
                match image[f as usize] {
                    None => {
                        image[f as usize] = Some(want);
                        stack.push(f as usize);
                    }
                    Some(seen) if seen != want => wraps[component[e] as usize] = true,
                    Some(_) => {}
                }
            }
        }
    }
    wraps
}
