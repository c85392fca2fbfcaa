//! The automatic time step: a Gershgorin bound on the highest angular frequency.

use dem_beam::{BeamBond, ElementPose};
use rayon::prelude::*;

/// What bounds the time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalStep {
    /// Upper bound on the highest angular frequency ω_max, rad/s.
    pub omega_max: f64,
    /// Velocity-Verlet stability limit 2/ω_max, s.
    pub limit: f64,
    /// The element whose Gershgorin row gives ω_max.
    pub element: usize,
    /// Whether that row is a rotational DOF (true) or a translational one (false).
    pub rotational: bool,
}

/// The Gershgorin bound on ω_max² = λ_max(M^{-1/2} K M^{-1/2}) of the bonds `ends`/`beams`
/// at the given poses, with per-element mass and isotropic inertia.
///
/// Each bond's 12×12 tangent stiffness (DOF order P₁, ω₁, P₂, ω₂) contributes
/// Σ_c |k_rc| / √(M_r M_c) to the row sum of each of its 12 DOFs; the global row sums are at
/// least the true ones (triangle inequality), so their maximum bounds λ_max. Bonds flagged
/// dead in `alive` are skipped. Returns `None` if there is no live bond.
pub fn critical_time_step(
    poses: &[ElementPose],
    mass: &[f64],
    inertia: &[f64],
    ends: &[[u32; 2]],
    beams: &[BeamBond],
    alive: Option<&[bool]>,
    delta_t: f64,
) -> Option<CriticalStep> {
    let pair = |b: usize| ends[b].map(|e| poses[e as usize]);
    let rows = gershgorin_rows(
        poses.len(),
        pair,
        mass,
        inertia,
        ends,
        beams,
        alive,
        delta_t,
    );
    let any = (0..ends.len()).any(|b| alive.is_none_or(|a| a[b]));
    if !any {
        return None;
    }
    Some(bound_from_rows(&rows))
}

/// The per-element Gershgorin row sums (3 translational, 3 rotational DOFs) of the bonds
/// over `n` elements, bond b's stiffness taken at the poses `pair(b)` (its second end at
/// the image the bond joins, in a periodic cell).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gershgorin_rows(
    n: usize,
    pair: impl Fn(usize) -> [ElementPose; 2] + Sync,
    mass: &[f64],
    inertia: &[f64],
    ends: &[[u32; 2]],
    beams: &[BeamBond],
    alive: Option<&[bool]>,
    delta_t: f64,
) -> Vec<[f64; 6]> {
    let rows: Vec<[f64; 12]> = ends
        .par_iter()
        .zip(beams)
        .enumerate()
        .map(|(b, (&[i, j], beam))| {
            if alive.is_some_and(|a| !a[b]) {
                return [0.0; 12];
            }
            let (i, j) = (i as usize, j as usize);
            let k = beam.stiffness(pair(b), delta_t);
            let m = |d: usize| -> f64 {
                let (e, local) = if d < 6 { (i, d) } else { (j, d - 6) };
                if local < 3 { mass[e] } else { inertia[e] }
            };
            let sq: [f64; 12] = std::array::from_fn(|d| m(d).sqrt());
            std::array::from_fn(|r| (0..12).map(|c| k[r][c].abs() / (sq[r] * sq[c])).sum())
        })
        .collect();
    let mut sum = vec![[0.0f64; 6]; n];
    for (b, &[i, j]) in ends.iter().enumerate() {
        for d in 0..6 {
            sum[i as usize][d] += rows[b][d];
            sum[j as usize][d] += rows[b][6 + d];
        }
    }
    sum
}

/// ω_max and the governing DOF from per-element row sums.
pub(crate) fn bound_from_rows(rows: &[[f64; 6]]) -> CriticalStep {
    let mut best = (0.0, 0usize, false);
    for (e, s) in rows.iter().enumerate() {
        for (d, &v) in s.iter().enumerate() {
            if v > best.0 {
                best = (v, e, d >= 3);
            }
        }
    }
    let omega_max = best.0.sqrt();
    CriticalStep {
        omega_max,
        limit: 2.0 / omega_max,
        element: best.1,
        rotational: best.2,
    }
}

/// The stiffest live bond incident to `element` (largest k_n), for error messages.
pub(crate) fn stiffest_bond(
    element: usize,
    incidence: &[u32],
    start: &[u32],
    beams: &[BeamBond],
) -> Option<usize> {
    incidence[start[element] as usize..start[element + 1] as usize]
        .iter()
        .map(|&code| (code >> 1) as usize)
        .max_by(|&a, &b| {
            beams[a]
                .axial_stiffness
                .total_cmp(&beams[b].axial_stiffness)
                .then(b.cmp(&a))
        })
}
