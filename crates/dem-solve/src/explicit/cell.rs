//! The deformable periodic cell of an explicit simulation.
//!
//! # Kinematics
//!
//! The cell of reference edges L₀ (dem-domain's [`PeriodicCell`]) is mapped to the world by
//! F = I + E, E the macro strain (symmetric: no macroscopic rotation). Element positions are
//! world positions; bond b joins element i to the image of element j shifted by s_b cells,
//! whose world offset is F·(s_b∘L₀), so its chord is x_j + F·(s_b∘L₀) − x_i. When the cell
//! changes from F to F′ in a step, every position is carried along affinely,
//! x ← F′F⁻¹ x (the reference-frame coordinates are kept), as Yade's periodic cell does:
//! the velocities stay fluctuation velocities and the change of shape adds no kinetic energy.
//!
//! # Macro stress and the free cell
//!
//! The volume-averaged (virial) stress is σ = (1/V) Σ F₁,b ⊗ d_b over bonds and contacts
//! (F₁ the force on the first element, d the chord; tension positive), V = det F · V₀, as in
//! [`crate::periodic`]. The change of shape does work V σ : (F′F⁻¹ − I) on the sample (the
//! first-order change of the bond energies), counted as external work.
//!
//! A free cell ([`CellControl::FreeStress`]) holds σ near zero by a servo on E, applied at
//! every step before the drift:
//!
//! ```text
//! ΔE = ᾱ ΔT_step I − (gain / M) σ
//! ```
//!
//! The first term feeds the expected thermal strain forward: ᾱ is the affine network's
//! expansion coefficient, Σ w_b α_b / Σ w_b with w_b = k_n,b |d_b|² and α_b the bond's
//! length-weighted CTE (exact for one phase, where the cell then follows the temperature with
//! no stress at all). The second removes what the feed-forward misses: M = (1/V₀) Σ k_n,b
//! |d_b|²/5 is the affine axial-network modulus (C₁₁ of a network of springs with isotropic
//! directions), the scale of the stiffness the cell meets at once (the affine response); the
//! relaxation that follows only softens it, so a gain below 1 does not over-correct. The lag
//! this leaves is read with [`super::ExplicitSim::macro_stress`]: see [`DEFAULT_CELL_GAIN`].

use dem_domain::PeriodicCell;
use glam::{DMat3, DVec3};

use super::ExplicitSim;
use super::state::Bonds;

/// How the periodic cell of an explicit simulation deforms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellControl {
    /// The cell keeps its shape (the macro strain is held; the stress is whatever follows).
    Held,
    /// Zero macro stress: the servo of the module doc with this gain per step (0 < gain ≤ 1,
    /// [`DEFAULT_CELL_GAIN`] by default).
    FreeStress {
        /// Fraction of the affine correction applied per step.
        gain: f64,
    },
}

/// The default servo gain. The lag of the macro stress behind zero goes as 1/gain; measured
/// by `cargo run --release -p dem-solve --example cell_servo` (3000-element cell, 30 %
/// alumina in glass, cooled by 430 K over 4000 steps with the damping of a cooling run; the
/// largest |σ| during the ramp over the clamped cell's 675 MPa): 3.9e-3 at gain 0.005,
/// 4.1e-4 at 0.05, 4.3e-5 at 0.5, 2.2e-5 at 1, every gain stable. M counts only the axial
/// springs, so contacts and beam bending can make the cell stiffer than M says: 0.5 keeps a
/// factor 2 from over-correcting.
pub const DEFAULT_CELL_GAIN: f64 = 0.5;

impl Default for CellControl {
    fn default() -> Self {
        CellControl::FreeStress {
            gain: DEFAULT_CELL_GAIN,
        }
    }
}

/// The cell's state inside an [`super::ExplicitSim`].
#[derive(Clone, Debug)]
pub(crate) struct CellState {
    pub(crate) cell: PeriodicCell,
    /// F = I + E.
    pub(crate) map: DMat3,
    /// Bonds that cross a face, with their reference offset s_b∘L₀.
    pub(crate) crossing: Vec<(u32, DVec3)>,
    pub(crate) control: CellControl,
    /// σ of the last force evaluation, Pa (not symmetrised).
    pub(crate) stress: DMat3,
    /// M of the module doc, Pa.
    pub(crate) modulus: f64,
    /// ᾱ of the module doc, 1/K.
    pub(crate) expansion: f64,
}

impl CellState {
    /// The cell `cell` of a sample at `positions` in its reference state, free (the default
    /// [`CellControl`]), with `crossing` the bonds that cross a face: the affine network's
    /// modulus and expansion of the module doc come from `bonds`.
    pub(crate) fn new(
        cell: PeriodicCell,
        crossing: Vec<(u32, DVec3)>,
        bonds: &Bonds,
        positions: &[DVec3],
    ) -> Self {
        let (mut modulus, mut weighted, mut weights) = (0.0, 0.0, 0.0);
        for (b, beam) in bonds.beams.iter().enumerate() {
            let [i, j] = bonds.ends[b];
            let d = positions[j as usize] + bonds.arrays.image_offset(b) - positions[i as usize];
            let w = beam.axial_stiffness * d.length_squared();
            let [l1, l2] = beam.segment_lengths;
            let [a1, a2] = beam.thermal_expansion;
            modulus += w / 5.0;
            weighted += w * (l1 * a1 + l2 * a2) / (l1 + l2);
            weights += w;
        }
        Self {
            cell,
            map: DMat3::IDENTITY,
            crossing,
            control: CellControl::default(),
            stress: DMat3::ZERO,
            modulus: (modulus / cell.volume()).max(f64::MIN_POSITIVE),
            expansion: if weights > 0.0 {
                weighted / weights
            } else {
                0.0
            },
        }
    }

    /// The current volume det F · V₀, m³.
    pub(crate) fn volume(&self) -> f64 {
        self.map.determinant() * self.cell.volume()
    }

    /// The macro strain E = F − I.
    pub(crate) fn strain(&self) -> DMat3 {
        self.map - DMat3::IDENTITY
    }

    /// σ symmetrised (the antisymmetric part is round-off at equilibrium), Pa.
    pub(crate) fn symmetric_stress(&self) -> DMat3 {
        (self.stress + self.stress.transpose()) * 0.5
    }

    /// The servo's strain increment for a step that changes ΔT by `d_delta_t` (module doc).
    pub(crate) fn increment(&self, d_delta_t: f64) -> DMat3 {
        let mut de = DMat3::from_diagonal(DVec3::splat(self.expansion * d_delta_t));
        if let CellControl::FreeStress { gain } = self.control {
            de -= self.symmetric_stress() * (gain / self.modulus);
        }
        de
    }
}

/// A·B summed over both indices.
pub(crate) fn double_dot(a: &DMat3, b: &DMat3) -> f64 {
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// f ⊗ d as a matrix (row index from f, column from d).
#[inline(always)]
pub(crate) fn outer(f: DVec3, d: DVec3) -> DMat3 {
    DMat3::from_cols(f * d.x, f * d.y, f * d.z)
}

impl ExplicitSim {
    /// Moves a periodic cell by the servo's increment for a step that changes ΔT by
    /// `d_delta_t` (module documentation, "Periodic cells"): updates F and the bonds' image
    /// offsets, counts the work of the change of shape, and returns the map F′F⁻¹ that
    /// carries the positions along (`None` when nothing moves).
    pub(super) fn deform_cell(&mut self, d_delta_t: f64) -> Option<DMat3> {
        let cell = self.cell.as_mut()?;
        let increment = cell.increment(d_delta_t);
        if increment == DMat3::ZERO {
            return None;
        }
        let map = cell.map + increment;
        let step_map = map * cell.map.inverse();
        self.account.energy.external_work +=
            cell.volume() * double_dot(&cell.stress, &(step_map - DMat3::IDENTITY));
        cell.map = map;
        self.bonds.arrays.set_image_offsets(
            cell.crossing
                .iter()
                .map(|&(b, reference)| (b as usize, map * reference)),
        );
        Some(step_map)
    }
}

impl CellState {
    /// The cell's map and stress, for a checkpoint ([`super::checkpoint`]).
    pub(super) fn save(&self, w: &mut super::checkpoint::Writer) {
        w.mat3(self.map);
        w.mat3(self.stress);
    }

    pub(super) fn load(
        &mut self,
        r: &mut super::checkpoint::Reader<'_>,
    ) -> Result<(), crate::SolveError> {
        self.map = r.mat3()?;
        self.stress = r.mat3()?;
        Ok(())
    }
}
