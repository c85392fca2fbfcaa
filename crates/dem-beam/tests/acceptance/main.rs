//! Acceptance tests of the beam bond, each against an independent reference: closed-form
//! beam theory, rigid-motion invariance, finite differences and conservation laws. The
//! one-bond law is tested in `beam`, the block kernel against it in `block`; the functions
//! they share are here.

use dem_beam::{
    BLOCK, BeamBond, BeamMaterial, BlockLoads, BondArrays, BondLoad, ElementPose, FailureCriterion,
    KernelIsa,
};
use glam::{DQuat, DVec3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

mod beam;
mod block;
mod softening;

pub(crate) const E: f64 = 70e9;
pub(crate) const R: f64 = 1.0e-4; // element radius: 0.1 mm, as in a 500 µm inclusion study

pub(crate) fn glass() -> BeamMaterial {
    BeamMaterial::elastic(600e9, 0.5)
}

pub(crate) fn random_unit(rng: &mut Xoshiro256PlusPlus) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.length();
        if n > 0.1 && n < 1.0 {
            return v / n;
        }
    }
}

pub(crate) fn random_rotation(rng: &mut Xoshiro256PlusPlus) -> DQuat {
    DQuat::from_axis_angle(
        random_unit(rng),
        rng.random_range(0.0..std::f64::consts::PI),
    )
}

/// Whether degree of freedom `k` of (P₁, ω₁, P₂, ω₂) is a translation.
pub(crate) fn is_translation(k: usize) -> bool {
    (k / 3).is_multiple_of(2)
}

/// Rotates a pose by the world-frame rotation vector `w`: q ← exp(w) q.
pub(crate) fn spin(pose: ElementPose, w: DVec3) -> ElementPose {
    ElementPose {
        position: pose.position,
        orientation: (DQuat::from_scaled_axis(w) * pose.orientation).normalize(),
    }
}

/// Applies a 12-vector of displacements and spins (P₁, ω₁, P₂, ω₂).
pub(crate) fn displace(poses: [ElementPose; 2], u: &[f64; 12]) -> [ElementPose; 2] {
    let v = |k: usize| DVec3::new(u[k], u[k + 1], u[k + 2]);
    let mut out = poses;
    for e in 0..2 {
        out[e].position += v(6 * e);
        out[e] = spin(out[e], v(6 * e + 3));
    }
    out
}

/// The generalised forces (F₁, T₁, F₂, T₂) as a 12-vector.
pub(crate) fn forces(bond: &BeamBond, poses: [ElementPose; 2], dt: f64) -> [f64; 12] {
    let l = bond.load(poses, dt);
    let mut g = [0.0; 12];
    for e in 0..2 {
        g[6 * e..6 * e + 3].copy_from_slice(&l.force[e].to_array());
        g[6 * e + 3..6 * e + 6].copy_from_slice(&l.torque[e].to_array());
    }
    g
}

/// A bond in a random orientation between elements of random orientations, and a
/// random deformation of it with strains and rotations of order `amplitude`.
pub(crate) fn random_case(
    seed: u64,
    amplitude: f64,
    materials: [&BeamMaterial; 2],
) -> (BeamBond, [ElementPose; 2], [ElementPose; 2]) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let radii = [
        R * rng.random_range(0.5..1.5),
        R * rng.random_range(0.5..1.5),
    ];
    let dir = random_unit(&mut rng);
    let gap = rng.random_range(1.0..1.3);
    let p1 = DVec3::new(1e-3, -2e-3, 5e-4);
    let reference = [
        ElementPose {
            position: p1,
            orientation: random_rotation(&mut rng),
        },
        ElementPose {
            position: p1 + dir * (radii[0] + radii[1]) * gap,
            orientation: random_rotation(&mut rng),
        },
    ];
    let bond = BeamBond::new(reference, radii, materials).unwrap();
    let l0 = bond.reference_length();
    let mut u = [0.0; 12];
    for k in 0..12 {
        let scale = if is_translation(k) { l0 } else { 1.0 };
        u[k] = amplitude * scale * rng.random_range(-1.0..1.0);
    }
    let deformed = displace(reference, &u);
    (bond, reference, deformed)
}

/// Solves the dense system `a x = b` by Gaussian elimination with partial pivoting.
pub(crate) fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for c in 0..N {
        let p = (c..N)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..N {
            let f = a[r][c] / a[c][c];
            for k in c..N {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations.
pub(crate) fn symmetric_eigenvalues<const N: usize>(mut a: [[f64; N]; N]) -> [f64; N] {
    for _sweep in 0..100 {
        let off: f64 = (0..N)
            .flat_map(|i| (0..N).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..N).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut ev = [0.0; N];
    for i in 0..N {
        ev[i] = a[i][i];
    }
    ev.sort_by(f64::total_cmp);
    ev
}

/// Static equilibrium of element 2 under an external load (force, moment) with element 1
/// clamped, by Newton's method on the nonlinear force law; returns (displacement, rotation).
pub(crate) fn cantilever(
    bond: &BeamBond,
    reference: [ElementPose; 2],
    load: [DVec3; 2],
) -> (DVec3, DVec3) {
    let mut poses = reference;
    let mut rotation = DVec3::ZERO;
    for _ in 0..20 {
        let g = forces(bond, poses, 0.0);
        let mut residual = [0.0; 6];
        for k in 0..3 {
            residual[k] = g[6 + k] + load[0][k];
            residual[3 + k] = g[9 + k] + load[1][k];
        }
        let k12 = bond.stiffness(poses, 0.0);
        let mut k22 = [[0.0; 6]; 6];
        for r in 0..6 {
            for c in 0..6 {
                k22[r][c] = k12[6 + r][6 + c];
            }
        }
        let du = solve(k22, residual);
        poses[1].position += DVec3::new(du[0], du[1], du[2]);
        let w = DVec3::new(du[3], du[4], du[5]);
        poses[1] = spin(poses[1], w);
        rotation += w;
        if du.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-22 {
            break;
        }
    }
    (poses[1].position - reference[1].position, rotation)
}

/// A reference bond along a random direction: returns the bond, its poses, the unit axis
/// and two unit transverse directions.
pub(crate) fn oriented_bond(
    materials: [&BeamMaterial; 2],
    radii: [f64; 2],
) -> (BeamBond, [ElementPose; 2], [DVec3; 3]) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let x = random_unit(&mut rng);
    let y = x.any_orthonormal_vector();
    let z = x.cross(y);
    let p1 = DVec3::new(0.3, 0.1, -0.2) * 1e-3;
    let poses = [
        ElementPose {
            position: p1,
            orientation: random_rotation(&mut rng),
        },
        ElementPose {
            position: p1 + x * (radii[0] + radii[1]),
            orientation: random_rotation(&mut rng),
        },
    ];
    (
        BeamBond::new(poses, radii, materials).unwrap(),
        poses,
        [x, y, z],
    )
}

pub(crate) fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let err = (got - want).abs() / want.abs();
    assert!(
        err < tol,
        "{what}: got {got:e}, want {want:e}, relative error {err:e}"
    );
}
