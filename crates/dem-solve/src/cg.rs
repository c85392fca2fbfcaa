//! Preconditioned conjugate gradients on a [`BlockMatrix`] with prescribed degrees of freedom.
//!
//! Prescribed DOFs are eliminated by masking: the iteration runs on the free DOFs of
//! K_ff u_f = f_f − K_fp u_p, with the prescribed values held in `u` throughout. Two
//! preconditioners ([`Preconditioning`]): block-Jacobi, the inverse of each element's 6×6
//! diagonal block (with its prescribed rows and columns replaced by the identity), which
//! also removes the scale gap between translational (N/m) and rotational (N·m/rad)
//! stiffness; and smoothed-aggregation multigrid ([`crate::amg`]) built on the same blocks.
//!
//! Convergence is measured as ‖r_f‖ / ‖f_f − K_fp u_p‖, the free-DOF residual relative to the
//! effective load, so a warm start does not change what "converged" means; and, because
//! that norm mixes forces with much smaller torques, also in the preconditioned (energy)
//! norm √(rᵀM⁻¹r) against its value for the same load: both must meet the tolerance.

use glam::DVec3;
use rayon::prelude::*;

use crate::SolveError;
use crate::amg::{Amg, AmgParams};
use crate::par;
use crate::sparse::{Block, BlockMatrix};

/// Settings of the conjugate-gradient solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgParams {
    /// Relative residual at which the solve stops. 1e-10 by default: E_M and ν_M are then
    /// converged far beyond the 1e-4 the calibration needs, at ~30 % more iterations than 1e-6.
    pub tolerance: f64,
    /// Iteration cap; reaching it is an error, not a silent result.
    pub max_iterations: usize,
    /// The preconditioner.
    pub preconditioner: Preconditioning,
}

/// Which preconditioner a conjugate-gradient solve uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Preconditioning {
    /// Inverse 6×6 diagonal blocks: no setup, but iterations grow like N^{1/3}.
    BlockJacobi,
    /// Smoothed-aggregation multigrid ([`crate::amg`]): a setup of a few matrix products,
    /// then an iteration count nearly independent of N.
    Multigrid(AmgParams),
    /// Multigrid from `min_elements` elements up, block-Jacobi below (where the setup
    /// costs more than the iterations it saves).
    Auto {
        /// Smallest system that gets multigrid.
        min_elements: usize,
    },
}

impl Preconditioning {
    /// The default: multigrid from 2000 elements up.
    pub const AUTO: Self = Self::Auto { min_elements: 2000 };

    /// Whether a system of `elements` elements gets multigrid.
    pub fn uses_multigrid(&self, elements: usize) -> Option<AmgParams> {
        match *self {
            Self::BlockJacobi => None,
            Self::Multigrid(p) => Some(p),
            Self::Auto { min_elements } => (elements >= min_elements).then(AmgParams::default),
        }
    }

    /// Builds the preconditioner for `a` with DOFs `fixed` prescribed.
    pub fn build(
        &self,
        a: &BlockMatrix,
        fixed: &[bool],
        positions: &[DVec3],
    ) -> Result<Box<dyn Preconditioner>, SolveError> {
        Ok(match self.uses_multigrid(a.pattern().len()) {
            Some(p) => Box::new(Amg::new(a, fixed, positions, &p)?),
            None => Box::new(BlockJacobi::new(a, fixed)?),
        })
    }
}

impl Default for CgParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 50_000,
            preconditioner: Preconditioning::AUTO,
        }
    }
}

/// How a solve went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgReport {
    /// Iterations taken.
    pub iterations: usize,
    /// Final ‖r_f‖ / ‖f_f − K_fp u_p‖.
    pub relative_residual: f64,
}

/// The block-Jacobi preconditioner: one inverted 6×6 block per element.
pub struct BlockJacobi {
    inverse: Vec<Block>,
}

impl BlockJacobi {
    /// Inverts the diagonal blocks of `a`, with prescribed DOFs (`fixed`) decoupled.
    pub fn new(a: &BlockMatrix, fixed: &[bool]) -> Result<Self, SolveError> {
        let n = a.pattern().len();
        let inverse = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut b = a.diagonal_block(i);
                for d in 0..6 {
                    if fixed[6 * i + d] {
                        for k in 0..6 {
                            b[d][k] = 0.0;
                            b[k][d] = 0.0;
                        }
                        b[d][d] = 1.0;
                    }
                }
                invert6(&b).ok_or(SolveError::SingularElement { element: i })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { inverse })
    }
}

/// Something that approximates K⁻¹ on the free DOFs.
pub trait Preconditioner: Sync + Send {
    /// z ≈ K⁻¹ r (prescribed entries of `z` are masked by the caller).
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

impl Preconditioner for BlockJacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        par::fill_chunks(z, |out, range| {
            let first = range.start / 6;
            for (k, zi) in out.chunks_mut(6).enumerate() {
                let m = &self.inverse[first + k];
                let ri = &r[6 * (first + k)..6 * (first + k) + 6];
                for a in 0..6 {
                    zi[a] = (0..6).map(|b| m[a][b] * ri[b]).sum();
                }
            }
            0.0
        });
    }
}

/// Solves K u = f on the free DOFs with the preconditioner `params` names (`positions`, the
/// element centres, give multigrid its rigid-body modes); `u` holds the prescribed values on
/// entry (and a warm start on the free DOFs) and the solution on exit.
pub fn solve(
    a: &BlockMatrix,
    fixed: &[bool],
    positions: &[DVec3],
    f: &[f64],
    u: &mut [f64],
    params: &CgParams,
) -> Result<CgReport, SolveError> {
    let precond = params.preconditioner.build(a, fixed, positions)?;
    solve_with(a, fixed, f, u, params, precond.as_ref())
}

/// [`solve`] for a warm start that may already be the answer (a test repeated with every
/// stiffness scaled): if `u` meets the tolerance as it is (in the plain norm and in
/// block-Jacobi's energy norm), it is returned with no iteration and no multigrid hierarchy
/// built, whose set-up costs about as much as 20 iterations; otherwise [`solve`] goes on from
/// it. Under block-Jacobi, [`solve`] makes that check itself.
pub fn solve_from_start(
    a: &BlockMatrix,
    fixed: &[bool],
    positions: &[DVec3],
    f: &[f64],
    u: &mut [f64],
    params: &CgParams,
) -> Result<CgReport, SolveError> {
    if params
        .preconditioner
        .uses_multigrid(a.pattern().len())
        .is_some()
    {
        let check = CgParams {
            max_iterations: 0,
            ..*params
        };
        match solve_with(a, fixed, f, u, &check, &BlockJacobi::new(a, fixed)?) {
            Err(SolveError::NotConverged { iterations: 0, .. }) => {}
            done => return done,
        }
    }
    solve(a, fixed, positions, f, u, params)
}

/// [`solve`] with any preconditioner.
pub fn solve_with(
    a: &BlockMatrix,
    fixed: &[bool],
    f: &[f64],
    u: &mut [f64],
    params: &CgParams,
    precond: &(impl Preconditioner + ?Sized),
) -> Result<CgReport, SolveError> {
    let n = u.len();
    // Each pass below runs over par's fixed chunks and fuses what it can (the product with
    // its dot, both updates with ‖r‖²), so an iteration reads each vector about twice and
    // small systems never pay a thread hand-off.
    let mask_chunk = |v: &mut [f64], range: std::ops::Range<usize>| {
        for (x, &fx) in v.iter_mut().zip(&fixed[range]) {
            if fx {
                *x = 0.0;
            }
        }
    };
    let residual = |u: &[f64], r: &mut [f64]| {
        a.multiply_dot(u, r, |r, range| {
            for (r, f) in r.iter_mut().zip(&f[range.clone()]) {
                *r = f - *r;
            }
            mask_chunk(r, range);
            0.0
        });
    };
    // z = M⁻¹ r, masked; returns rᵀz.
    let precondition = |r: &[f64], z: &mut [f64]| {
        precond.apply(r, z);
        par::fill_chunks(z, |z, range| {
            mask_chunk(z, range.clone());
            z.iter().zip(&r[range]).map(|(z, r)| z * r).sum()
        })
    };

    // Reference norm: the effective load with the free DOFs at zero.
    let mut r = vec![0.0; n];
    let prescribed: Vec<f64> = u
        .iter()
        .zip(fixed)
        .map(|(v, &fx)| if fx { *v } else { 0.0 })
        .collect();
    residual(&prescribed, &mut r);
    let reference = par::dot(&r, &r).sqrt();
    let mut z = vec![0.0; n];
    // The plain norm is dominated by forces (N) over torques (N·m, smaller by a length
    // scale), so it alone would stop with rotations unconverged; the preconditioned norm
    // √(rᵀM⁻¹r) weighs both like energy. Both must fall below the tolerance.
    let reference_energy = precondition(&r, &mut z).max(0.0).sqrt();
    residual(u, &mut r);
    if reference == 0.0 {
        return Ok(CgReport {
            iterations: 0,
            relative_residual: 0.0,
        });
    }

    let mut rz = precondition(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rel = par::dot(&r, &r).sqrt() / reference;
    let mut iterations = 0;
    let energy_rel = |rz: f64| rz.max(0.0).sqrt() / reference_energy;
    while rel > params.tolerance || energy_rel(rz) > params.tolerance {
        if iterations >= params.max_iterations {
            return Err(SolveError::NotConverged {
                iterations,
                relative_residual: rel,
            });
        }
        let pq = a.multiply_dot(&p, &mut q, |q, range| {
            mask_chunk(q, range.clone());
            q.iter().zip(&p[range]).map(|(q, p)| q * p).sum()
        });
        if pq.is_nan() || pq <= 0.0 {
            return Err(SolveError::NotPositiveDefinite {
                iteration: iterations,
            });
        }
        let alpha = rz / pq;
        let rr = par::fill_chunks2(u, &mut r, |u, r, range| {
            for (u, p) in u.iter_mut().zip(&p[range.clone()]) {
                *u += alpha * p;
            }
            let mut rr = 0.0;
            for (r, q) in r.iter_mut().zip(&q[range]) {
                *r -= alpha * q;
                rr += *r * *r;
            }
            rr
        });
        iterations += 1;
        // Recompute the true residual now and then: the recurrence drifts at tight tolerances.
        rel = if iterations % 500 == 0 {
            residual(u, &mut r);
            par::dot(&r, &r).sqrt() / reference
        } else {
            rr.sqrt() / reference
        };
        let rz_new = precondition(&r, &mut z);
        let beta = rz_new / rz;
        rz = rz_new;
        par::fill_chunks(&mut p, |p, range| {
            for (p, z) in p.iter_mut().zip(&z[range]) {
                *p = z + beta * *p;
            }
            0.0
        });
        if !rel.is_finite() {
            return Err(SolveError::NotConverged {
                iterations,
                relative_residual: rel,
            });
        }
    }
    // Report the true residual, not the recurrence's.
    residual(u, &mut r);
    let relative_residual = par::dot(&r, &r).sqrt() / reference;
    Ok(CgReport {
        iterations,
        relative_residual,
    })
}

/// ‖f_f − (K u)_f‖ / ‖f_f − K_fp u_p‖ for a solution `u` (with its prescribed values).
pub fn relative_residual(a: &BlockMatrix, fixed: &[bool], f: &[f64], u: &[f64]) -> f64 {
    let free_norm = |v: &[f64]| -> f64 {
        v.iter()
            .zip(fixed)
            .filter(|(_, fx)| !**fx)
            .map(|(x, _)| x * x)
            .sum::<f64>()
            .sqrt()
    };
    let mut ku = vec![0.0; u.len()];
    a.multiply(u, &mut ku);
    let r: Vec<f64> = f.iter().zip(&ku).map(|(f, k)| f - k).collect();
    let prescribed: Vec<f64> = u
        .iter()
        .zip(fixed)
        .map(|(v, &fx)| if fx { *v } else { 0.0 })
        .collect();
    a.multiply(&prescribed, &mut ku);
    let r0: Vec<f64> = f.iter().zip(&ku).map(|(f, k)| f - k).collect();
    free_norm(&r) / free_norm(&r0)
}

/// Inverse of a 6×6 matrix by Gauss–Jordan elimination with partial pivoting; `None` when a
/// pivot vanishes against the matrix's scale or is not a number.
///
/// The crate's one small dense inverse: the preconditioners' element blocks and the
/// periodic cell's stiffness in Voigt form ([`crate::periodic::Voigt6`]) are both 6×6.
pub(crate) fn invert6(m: &Block) -> Option<Block> {
    let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return None;
    }
    let mut a = *m;
    let mut inv = [[0.0; 6]; 6];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for c in 0..6 {
        let p = (c..6).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        // `f64::max` skips NaN entries in `scale`, so a NaN pivot is caught here.
        if a[p][c].abs().partial_cmp(&(1e-14 * scale)) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        a.swap(c, p);
        inv.swap(c, p);
        let d = 1.0 / a[c][c];
        for k in 0..6 {
            a[c][k] *= d;
            inv[c][k] *= d;
        }
        for r in 0..6 {
            if r != c {
                let f = a[r][c];
                if f != 0.0 {
                    for k in 0..6 {
                        a[r][k] -= f * a[c][k];
                        inv[r][k] -= f * inv[c][k];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform draw in [-1, 1) from a xorshift64 state (no generator crate for one test).
    fn draw(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn product(a: &Block, b: &Block) -> Block {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|k| a[i][k] * b[k][j]).sum()))
    }

    #[test]
    fn invert6_inverts_random_well_conditioned_matrices() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200 {
            // Diagonally dominant with a random sign pattern and scale: well conditioned,
            // pivoting exercised by the off-diagonal terms of either sign.
            let scale = 10f64.powf(6.0 * draw(&mut rng));
            let mut m: Block =
                std::array::from_fn(|_| std::array::from_fn(|_| draw(&mut rng) * scale));
            for i in 0..6 {
                m[i][i] += 7.0 * scale * draw(&mut rng).signum();
            }
            let inv = invert6(&m).unwrap();
            for (left, right) in [(&m, &inv), (&inv, &m)] {
                let p = product(left, right);
                for i in 0..6 {
                    for j in 0..6 {
                        let e = if i == j { 1.0 } else { 0.0 };
                        assert!((p[i][j] - e).abs() < 1e-12, "{p:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn invert6_knows_a_permutation_and_a_diagonal() {
        // The inverse of a scaled permutation P·D is D⁻¹·Pᵀ, exactly in binary fractions.
        let d = [2.0, -4.0, 0.5, 8.0, -0.25, 1.0];
        let perm = [3, 0, 5, 1, 4, 2];
        let mut m = [[0.0; 6]; 6];
        let mut expected = [[0.0; 6]; 6];
        for i in 0..6 {
            m[i][perm[i]] = d[i];
            expected[perm[i]][i] = 1.0 / d[i];
        }
        assert_eq!(invert6(&m).unwrap(), expected);
    }

    #[test]
    fn invert6_rejects_singular_and_non_finite_matrices() {
        assert!(invert6(&[[0.0; 6]; 6]).is_none());
        // Rank 5: the last row is the sum of two others.
        let mut m = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                m[i][j] = 1.0 / (1.0 + i as f64 + j as f64) + if i == j { 2.0 } else { 0.0 };
            }
        }
        m[5] = std::array::from_fn(|j| m[1][j] + m[3][j]);
        assert!(invert6(&m).is_none());
        let mut nan = [[0.0; 6]; 6];
        for i in 0..6 {
            nan[i][i] = 1.0;
        }
        nan[2][2] = f64::NAN;
        assert!(invert6(&nan).is_none());
        nan[2][2] = f64::INFINITY;
        assert!(invert6(&nan).is_none());
    }
}
