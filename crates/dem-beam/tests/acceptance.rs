//! Acceptance tests of the beam bond, each against an independent reference: closed-form
//! beam theory, rigid-motion invariance, finite differences and conservation laws.

use dem_beam::{
    BLOCK, BeamBond, BeamMaterial, BlockLoads, BondArrays, BondLoad, ElementPose, FailureCriterion,
    KernelIsa,
};
use glam::{DQuat, DVec3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const E: f64 = 70e9;
const R: f64 = 1.0e-4; // element radius: 0.1 mm, as in a 500 µm inclusion study

fn glass() -> BeamMaterial {
    BeamMaterial::elastic(600e9, 0.5)
}

fn random_unit(rng: &mut Xoshiro256PlusPlus) -> DVec3 {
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

fn random_rotation(rng: &mut Xoshiro256PlusPlus) -> DQuat {
    DQuat::from_axis_angle(
        random_unit(rng),
        rng.random_range(0.0..std::f64::consts::PI),
    )
}

/// Whether degree of freedom `k` of (P₁, ω₁, P₂, ω₂) is a translation.
fn is_translation(k: usize) -> bool {
    (k / 3).is_multiple_of(2)
}

/// Rotates a pose by the world-frame rotation vector `w`: q ← exp(w) q.
fn spin(pose: ElementPose, w: DVec3) -> ElementPose {
    ElementPose {
        position: pose.position,
        orientation: (DQuat::from_scaled_axis(w) * pose.orientation).normalize(),
    }
}

/// Applies a 12-vector of displacements and spins (P₁, ω₁, P₂, ω₂).
fn displace(poses: [ElementPose; 2], u: &[f64; 12]) -> [ElementPose; 2] {
    let v = |k: usize| DVec3::new(u[k], u[k + 1], u[k + 2]);
    let mut out = poses;
    for e in 0..2 {
        out[e].position += v(6 * e);
        out[e] = spin(out[e], v(6 * e + 3));
    }
    out
}

/// The generalised forces (F₁, T₁, F₂, T₂) as a 12-vector.
fn forces(bond: &BeamBond, poses: [ElementPose; 2], dt: f64) -> [f64; 12] {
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
fn random_case(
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
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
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
fn symmetric_eigenvalues<const N: usize>(mut a: [[f64; N]; N]) -> [f64; N] {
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
fn cantilever(bond: &BeamBond, reference: [ElementPose; 2], load: [DVec3; 2]) -> (DVec3, DVec3) {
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
fn oriented_bond(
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

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let err = (got - want).abs() / want.abs();
    assert!(
        err < tol,
        "{what}: got {got:e}, want {want:e}, relative error {err:e}"
    );
}

#[test]
fn cantilever_matches_euler_bernoulli() {
    let m = BeamMaterial {
        poisson_ratio: 0.25,
        ..BeamMaterial::elastic(E, 0.6)
    };
    let (bond, poses, [x, y, z]) = oriented_bond([&m, &m], [R, R]);
    let l = 2.0 * R;
    let r = 0.6 * R;
    let (s, i, j) = (
        std::f64::consts::PI * r * r,
        std::f64::consts::PI * r.powi(4) / 4.0,
        std::f64::consts::PI * r.powi(4) / 2.0,
    );
    let g = E / 2.5;
    // Loads small enough for the linear limit: deflections ~1e-8 of L.
    let f = 1e-8 * E * i / (l * l);
    let moment = f * l;

    let (u, w) = cantilever(&bond, poses, [y * f, DVec3::ZERO]);
    assert_rel(
        u.dot(y),
        f * l.powi(3) / (3.0 * E * i),
        1e-6,
        "tip force: deflection FL³/3EI",
    );
    assert_rel(
        w.dot(z),
        f * l * l / (2.0 * E * i),
        1e-6,
        "tip force: rotation FL²/2EI",
    );

    let (u, w) = cantilever(&bond, poses, [DVec3::ZERO, z * moment]);
    assert_rel(
        u.dot(y),
        moment * l * l / (2.0 * E * i),
        1e-6,
        "tip moment: deflection ML²/2EI",
    );
    assert_rel(
        w.dot(z),
        moment * l / (E * i),
        1e-6,
        "tip moment: rotation ML/EI",
    );

    let axial = 1e-7 * E * s;
    let (u, _) = cantilever(&bond, poses, [x * axial, DVec3::ZERO]);
    assert_rel(u.dot(x), axial * l / (E * s), 1e-6, "axial force: FL/ES");

    let (_, w) = cantilever(&bond, poses, [DVec3::ZERO, x * moment]);
    assert_rel(w.dot(x), moment * l / (g * j), 1e-6, "torque: TL/GJ");
}

#[test]
fn two_phase_cantilever_matches_segment_integrals() {
    // Element radii 1:2, so the segments are L/3 and 2L/3; the second phase 5× stiffer, thicker.
    let soft = BeamMaterial::elastic(E, 0.4);
    let stiff = BeamMaterial::elastic(5.0 * E, 0.7);
    let radii = [R, 2.0 * R];
    let (bond, poses, [x, y, _]) = oriented_bond([&soft, &stiff], radii);
    let l = 3.0 * R;
    let mean = 1.5 * R;
    let (l1, l2) = (l / 3.0, 2.0 * l / 3.0);
    let inertia = |ratio: f64| std::f64::consts::PI * (ratio * mean).powi(4) / 4.0;
    let area = |ratio: f64| std::f64::consts::PI * (ratio * mean).powi(2);
    let (ei1, ei2) = (E * inertia(0.4), 5.0 * E * inertia(0.7));
    let f = 1e-8 * ei1 / (l * l);
    // Clamped at s = 0, tip load F at s = L: δ = ∫ F (L − s)² / EI(s) ds.
    let want = f * ((l.powi(3) - l2.powi(3)) / (3.0 * ei1) + l2.powi(3) / (3.0 * ei2));
    let (u, _) = cantilever(&bond, poses, [y * f, DVec3::ZERO]);
    assert_rel(u.dot(y), want, 1e-6, "segmented beam tip deflection");
    // Axial strain 1e-7: small enough to be linear, large against round-off in positions.
    let f = 1e-7 * E * area(0.4);
    let (u, _) = cantilever(&bond, poses, [x * f, DVec3::ZERO]);
    let want = f * (l1 / (E * area(0.4)) + l2 / (5.0 * E * area(0.7)));
    assert_rel(u.dot(x), want, 1e-6, "segmented beam axial compliance");
}

#[test]
fn failure_stress_of_a_clamped_cantilever() {
    let m = BeamMaterial::elastic(E, 0.5);
    let (bond, poses, [_, y, _]) = oriented_bond([&m, &m], [R, R]);
    let l = 2.0 * R;
    let r = 0.5 * R;
    let i = std::f64::consts::PI * r.powi(4) / 4.0;
    let f = 1e-8 * E * i / (l * l);
    let (u, w) = cantilever(&bond, poses, [y * f, DVec3::ZERO]);
    let mut bent = poses;
    bent[1].position += u;
    bent[1] = spin(bent[1], w);
    let load = bond.load(bent, 0.0);
    let sigma = bond.failure_stress(&load, FailureCriterion::MaxNormalStress);
    // The moment falls linearly from F·L at the clamp to zero at the loaded tip: the
    // clamped half of the beam peaks at the root, the loaded half at mid-length (F·L/2).
    assert_rel(sigma[0], f * l * r / i, 1e-6, "root bending stress FLr/I");
    assert_rel(
        sigma[1],
        0.5 * f * l * r / i,
        1e-6,
        "mid-length bending stress FLr/2I",
    );
    let tension = bond.load(
        [
            poses[0],
            ElementPose {
                position: poses[1].position + (poses[1].position - poses[0].position) * 1e-4,
                ..poses[1]
            },
        ],
        0.0,
    );
    let sigma = bond.failure_stress(&tension, FailureCriterion::MaxPrincipalStress);
    assert_rel(sigma[0], E * 1e-4, 1e-3, "uniaxial stress E·ε");
}

#[test]
fn rigid_motion_is_stress_free() {
    let m = glass();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for seed in 0..20 {
        let (bond, reference, deformed) = random_case(seed, 1e-3, [&m, &m]);
        let loaded = bond.load(deformed, 0.0);
        let scale = loaded.force[1]
            .length()
            .max(loaded.torque[1].length() / bond.reference_length());
        let rotation = DQuat::from_axis_angle(random_unit(&mut rng), std::f64::consts::FRAC_PI_2);
        let shift = DVec3::new(1.0, -2.0, 0.5) * 1e-3;
        let moved = reference.map(|p| ElementPose {
            position: rotation * p.position + shift,
            orientation: rotation * p.orientation,
        });
        let free = bond.load(moved, 0.0);
        for e in 0..2 {
            assert!(
                free.force[e].length() < 1e-10 * scale,
                "force {}",
                free.force[e]
            );
            assert!(free.torque[e].length() < 1e-10 * scale * bond.reference_length());
        }
        // And a deformed state moved rigidly carries its loads along (objectivity).
        let moved = deformed.map(|p| ElementPose {
            position: rotation * p.position + shift,
            orientation: rotation * p.orientation,
        });
        let turned = bond.load(moved, 0.0);
        for e in 0..2 {
            assert!((turned.force[e] - rotation * loaded.force[e]).length() < 1e-9 * scale);
            let t = (turned.torque[e] - rotation * loaded.torque[e]).length();
            assert!(t < 1e-9 * scale * bond.reference_length());
        }
    }
}

#[test]
fn forces_are_minus_the_energy_gradient() {
    let (soft, stiff) = (glass(), BeamMaterial::elastic(3000e9, 0.3));
    for seed in 0..10 {
        let mats = if seed % 2 == 0 {
            [&soft, &soft]
        } else {
            [&soft, &stiff]
        };
        let (bond, _, deformed) = random_case(100 + seed, 2e-3, mats);
        let g = forces(&bond, deformed, -150.0);
        let l0 = bond.reference_length();
        let force_scale = (0..12)
            .map(|k| {
                if is_translation(k) {
                    g[k].abs()
                } else {
                    g[k].abs() / l0
                }
            })
            .fold(0.0, f64::max);
        for k in 0..12 {
            let length_like = is_translation(k);
            let h = if length_like { 1e-6 * l0 } else { 1e-6 };
            let mut up = [0.0; 12];
            up[k] = h;
            let mut down = [0.0; 12];
            down[k] = -h;
            let fd = -(bond.energy(displace(deformed, &up), -150.0)
                - bond.energy(displace(deformed, &down), -150.0))
                / (2.0 * h);
            let (got, scale) = if length_like {
                (g[k], force_scale)
            } else {
                (g[k] / l0, force_scale)
            };
            let fd = if length_like { fd } else { fd / l0 };
            assert!(
                (got - fd).abs() < 1e-6 * scale,
                "seed {seed} dof {k}: force {got:e} vs −dU/du {fd:e}"
            );
        }
    }
}

#[test]
fn stiffness_is_the_jacobian_of_the_forces() {
    let (soft, stiff) = (glass(), BeamMaterial::elastic(3000e9, 0.9));
    for seed in 0..10 {
        let mats = if seed % 2 == 0 {
            [&soft, &soft]
        } else {
            [&soft, &stiff]
        };
        let (bond, _, deformed) = random_case(200 + seed, 2e-3, mats);
        let k = bond.stiffness(deformed, 40.0);
        let l0 = bond.reference_length();
        // Non-dimensionalise: lengths by L0, so every entry is comparable to k_n·L0².
        let unit = |i: usize| if is_translation(i) { 1.0 } else { 1.0 / l0 };
        let scale = (0..12)
            .flat_map(|r| (0..12).map(move |c| (r, c)))
            .map(|(r, c)| (k[r][c] * unit(r) / unit(c)).abs())
            .fold(0.0, f64::max);
        for c in 0..12 {
            let h = 1e-7 / unit(c);
            let mut up = [0.0; 12];
            up[c] = h;
            let mut down = [0.0; 12];
            down[c] = -h;
            let (gp, gm) = (
                forces(&bond, displace(deformed, &up), 40.0),
                forces(&bond, displace(deformed, &down), 40.0),
            );
            for r in 0..12 {
                let fd = -(gp[r] - gm[r]) / (2.0 * h);
                let err = (k[r][c] - fd).abs() * unit(r) / unit(c);
                assert!(
                    err < 1e-6 * scale,
                    "seed {seed} K[{r}][{c}] = {:e}, finite difference {fd:e}",
                    k[r][c]
                );
            }
        }
    }
}

#[test]
fn reference_stiffness_is_symmetric_with_six_rigid_modes() {
    let (soft, stiff) = (glass(), BeamMaterial::elastic(3000e9, 0.9));
    for seed in 0..6 {
        let mats = if seed % 2 == 0 {
            [&soft, &soft]
        } else {
            [&soft, &stiff]
        };
        let (bond, reference, _) = random_case(300 + seed, 0.0, mats);
        let l0 = bond.reference_length();
        let k = bond.stiffness(reference, 0.0);
        // Scale rotations by L0 so translational and rotational entries are commensurate.
        let unit = |i: usize| if is_translation(i) { 1.0 } else { 1.0 / l0 };
        let mut ks = [[0.0; 12]; 12];
        for r in 0..12 {
            for c in 0..12 {
                ks[r][c] = k[r][c] * unit(r) * unit(c);
            }
        }
        let max = ks.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
        for r in 0..12 {
            for c in 0..12 {
                assert!(
                    (ks[r][c] - ks[c][r]).abs() < 1e-12 * max,
                    "asymmetric at {r},{c}"
                );
            }
        }
        let ev = symmetric_eigenvalues(ks);
        for (n, v) in ev.iter().enumerate() {
            if n < 6 {
                assert!(
                    v.abs() < 1e-10 * max,
                    "seed {seed}: eigenvalue {n} = {v:e} should be a rigid mode"
                );
            } else {
                assert!(
                    *v > 1e-8 * max,
                    "seed {seed}: eigenvalue {n} = {v:e} should be positive"
                );
            }
        }
    }
}

#[test]
fn uniform_heating_of_one_phase_is_stress_free() {
    let m = BeamMaterial {
        thermal_expansion: 11.6e-6,
        ..glass()
    };
    let (bond, reference, _) = random_case(400, 0.0, [&m, &m]);
    for dt in [-430.0, 1000.0] {
        // Free expansion: the centres move apart by α ΔT, orientations unchanged.
        let mut expanded = reference;
        let centre = 0.5 * (reference[0].position + reference[1].position);
        for p in &mut expanded {
            p.position = centre + (p.position - centre) * (1.0 + 11.6e-6 * dt);
        }
        let load = bond.load(expanded, dt);
        let scale = bond.axial_stiffness * bond.reference_length() * 11.6e-6 * dt.abs();
        for e in 0..2 {
            assert!(load.force[e].length() < 1e-9 * scale);
            assert!(load.torque[e].length() < 1e-9 * scale * bond.reference_length());
        }
    }
}

#[test]
fn two_phase_thermal_force_worked_by_hand() {
    // Equal radii 1 mm, centres 2 mm apart: each half is 1 mm long. Both halves have the same
    // section (r_m = 0.5 → r_μ = 0.5 mm) and modulus E, so k_n = E·π·(0.5e-3)²/2e-3.
    // Cooling by 100 K with α = 1e-5 and 3e-5: L_f = 1e-3·(1 − 1e-3) + 1e-3·(1 − 3e-3)
    // = 1.996e-3 m, the centres are held 2e-3 apart, so N = k_n · 4e-6 m (tension).
    let a = BeamMaterial {
        thermal_expansion: 1e-5,
        ..BeamMaterial::elastic(E, 0.5)
    };
    let b = BeamMaterial {
        thermal_expansion: 3e-5,
        ..a
    };
    let poses = [
        ElementPose::at(DVec3::ZERO),
        ElementPose::at(DVec3::new(0.0, 2e-3, 0.0)),
    ];
    let bond = BeamBond::new(poses, [1e-3, 1e-3], [&a, &b]).unwrap();
    let kn = E * std::f64::consts::PI * 0.25e-6 / 2e-3;
    let load = bond.load(poses, -100.0);
    assert_rel(load.axial_force, kn * 4e-6, 1e-9, "axial force");
    assert_rel(
        load.force[0].y,
        kn * 4e-6,
        1e-9,
        "element 1 pulled towards element 2",
    );
    assert!(load.torque[0].length() < 1e-12 * kn * 4e-6 * 2e-3);
}

#[test]
fn bad_parameters_are_rejected() {
    let poses = [ElementPose::at(DVec3::ZERO), ElementPose::at(DVec3::X)];
    let good = BeamMaterial::elastic(E, 0.5);
    for bad in [
        BeamMaterial {
            young_modulus: -1.0,
            ..good
        },
        BeamMaterial {
            radius_ratio: 0.0,
            ..good
        },
        BeamMaterial {
            poisson_ratio: 0.5,
            ..good
        },
        BeamMaterial {
            strength: f64::NAN,
            ..good
        },
    ] {
        assert!(BeamBond::new(poses, [0.5, 0.5], [&good, &bad]).is_err());
    }
    assert!(BeamBond::new(poses, [0.5, -0.5], [&good, &good]).is_err());
    assert!(BeamBond::new([poses[0], poses[0]], [0.5, 0.5], [&good, &good]).is_err());
}

/// The block kernel is the same force law and failure test as `BeamBond::load` and
/// `failure_ratio`: over small and large deformations (large twists take its atan2 path),
/// one- and two-phase bonds, with and without a temperature change, with equal and different
/// body-frame vectors at the two ends, and a last block that is not full. On every
/// instruction set this machine runs, which agree to the bit.
///
/// The two evaluate the same law in different orders (the block kernel fuses multiply-adds,
/// gathers the twist's factors and takes end 2's torque from the balance of moments), so
/// they agree to the round-off of the terms that cancel in a load: a few ulps of k_n·L for
/// a force and k_n·L² for a moment, not of the load itself, which at a strain of 1e-6 is a
/// millionth of those.
#[test]
fn block_kernel_matches_the_bond_kernel() {
    let (soft, stiff) = (
        BeamMaterial {
            thermal_expansion: 1e-5,
            strength: 2e8,
            ..glass()
        },
        BeamMaterial {
            thermal_expansion: 4e-6,
            strength: 9e8,
            ..BeamMaterial::elastic(3400e9, 0.8)
        },
    );
    let count = 3 * BLOCK + 7;
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let amplitude = [1e-6, 1e-3, 2e-2, 0.3][b % 4];
        let materials = if b % 3 == 0 {
            [&soft, &soft]
        } else {
            [&soft, &stiff]
        };
        let (mut bond, reference, deformed) = random_case(9000 + b as u64, amplitude, materials);
        if b >= 2 * BLOCK {
            // From the third block on, bonds made between elements of the same orientation:
            // the kernel's shared body-vector path; in the last block the identity one (as
            // in a fresh packing), where the kernel derives the torsion reference.
            let orientation = if b >= 3 * BLOCK {
                DQuat::IDENTITY
            } else {
                reference[0].orientation
            };
            let same = [
                ElementPose {
                    orientation,
                    ..reference[0]
                },
                ElementPose {
                    orientation,
                    ..reference[1]
                },
            ];
            bond = BeamBond::new(same, [R, R], materials).unwrap();
            assert_eq!(bond.direction_body[0], bond.direction_body[1]);
        }
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let arrays = BondArrays::new(&bonds, &ends);
    assert_eq!(arrays.blocks(), count.div_ceil(BLOCK));
    assert_eq!(arrays.isa(), KernelIsa::detect());
    // Every instruction set this machine runs, to be compared with the detected one.
    let others: Vec<BondArrays> = [KernelIsa::Generic, KernelIsa::X86V3, KernelIsa::X86V4]
        .into_iter()
        .filter(|&isa| isa.is_available() && isa != arrays.isa())
        .map(|isa| {
            let mut other = arrays.clone();
            other.set_isa(isa);
            assert_eq!(other.isa(), isa);
            other
        })
        .collect();
    let mut out = BlockLoads::default();
    let mut other_out = BlockLoads::default();
    let mut ratios = [[0.0; BLOCK]; 2];
    let criteria = [
        FailureCriterion::MaxNormalStress,
        FailureCriterion::MaxPrincipalStress,
    ];
    let round_off = 8.0 * f64::EPSILON;
    // The force and moment scales of bond b, k_n·L and k_n·L².
    let scale = |b: usize| {
        let length = bonds[b].reference_length();
        let force = bonds[b].axial_stiffness * length;
        (force, force * length)
    };
    let close = |got: DVec3, want: DVec3, scale: f64, what: &str, b: usize| {
        let error = (got - want).length();
        assert!(
            error <= 1e-12 * want.length() + round_off * scale,
            "bond {b} {what}: {got} vs {want} ({:.1} of the round-off bound)",
            error / (1e-12 * want.length() + round_off * scale)
        );
    };
    for dt in [0.0, -300.0] {
        for block in 0..arrays.blocks() {
            arrays.load_block_with_energy(block, &poses, dt, &mut out);
            assert_eq!(out.len, BLOCK.min(count - block * BLOCK));
            for other in &others {
                other.load_block(block, &poses, dt, &mut other_out);
                for c in criteria {
                    let (mut a, mut b) = ([0.0; BLOCK], [0.0; BLOCK]);
                    arrays.failure_ratios(block, &out, c, &mut a);
                    other.failure_ratios(block, &out, c, &mut b);
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{c:?} ratios");
                }
                for l in 0..out.len {
                    let (a, b) = (out.load(l), other_out.load(l));
                    assert_eq!(
                        format!("{a:?}"),
                        format!("{b:?}"),
                        "bond {l} of block {block}, {:?} against {:?}",
                        arrays.isa(),
                        other.isa()
                    );
                }
            }
            for (c, r) in criteria.into_iter().zip(&mut ratios) {
                arrays.failure_ratios(block, &out, c, r);
            }
            for l in 0..out.len {
                let b = block * BLOCK + l;
                let [i, j] = ends[b];
                let want = bonds[b].load([poses[i as usize], poses[j as usize]], dt);
                let got = out.load(l);
                let (force, moment) = scale(b);
                for k in 0..2 {
                    close(got.force[k], want.force[k], force, "force", b);
                    close(got.torque[k], want.torque[k], moment, "torque", b);
                    close(
                        got.end_moments[k],
                        want.end_moments[k],
                        moment,
                        "end moment",
                        b,
                    );
                }
                // A ratio's scale: the ratio of a load of the scales.
                let scaled = BondLoad {
                    axial_force: force,
                    end_moments: [DVec3::new(0.0, moment, 0.0); 2],
                    twist_moment: moment,
                    ..want
                };
                for (g, w, s, what) in [
                    (got.axial_force, want.axial_force, force, "axial force"),
                    (got.twist_moment, want.twist_moment, moment, "twist"),
                    (got.length, want.length, 0.0, "length"),
                    (
                        out.energy[l],
                        bonds[b].energy([poses[i as usize], poses[j as usize]], dt),
                        force * bonds[b].reference_length(),
                        "energy",
                    ),
                    (
                        ratios[0][l],
                        bonds[b].failure_ratio(&want, criteria[0]),
                        bonds[b].failure_ratio(&scaled, criteria[0]),
                        "normal-stress ratio",
                    ),
                    (
                        ratios[1][l],
                        bonds[b].failure_ratio(&want, criteria[1]),
                        bonds[b].failure_ratio(&scaled, criteria[1]),
                        "principal-stress ratio",
                    ),
                ] {
                    assert!(
                        (g - w).abs() <= 1e-12 * w.abs() + round_off * s,
                        "bond {b} {what}: {g} vs {w}"
                    );
                }
            }
        }
    }
}

/// A bond to a periodic image: with an image offset o on end 2, the block kernel gives what
/// `BeamBond::load` gives with element 2 moved by o (the chord included), and the bonds
/// without an offset are untouched, in full and partial blocks alike.
#[test]
fn block_kernel_adds_the_image_offset_to_end_two() {
    let count = BLOCK + 5;
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let (bond, _, deformed) = random_case(7000 + b as u64, 1e-3, [&glass(), &glass()]);
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let offset = |b: usize| DVec3::new(0.3, -1.2, 2.5) * (b % 3) as f64 * 1e-3;
    // The elements the kernel reads sit an offset away from where the bond wants them.
    let mut shifted = poses.clone();
    for b in 0..count {
        shifted[2 * b + 1].position -= offset(b);
    }
    let mut arrays = BondArrays::new(&bonds, &ends);
    arrays.set_image_offsets((0..count).map(|b| (b, offset(b))));
    let mut out = BlockLoads::default();
    for block in 0..arrays.blocks() {
        arrays.load_block(block, &shifted, -50.0, &mut out);
        for l in 0..out.len {
            let b = block * BLOCK + l;
            let want = bonds[b].load([poses[2 * b], poses[2 * b + 1]], -50.0);
            let got = out.load(l);
            for k in 0..2 {
                assert!((got.force[k] - want.force[k]).length() <= 1e-9 * want.force[k].length());
                assert!(
                    (got.torque[k] - want.torque[k]).length() <= 1e-9 * want.torque[k].length()
                );
            }
            let chord = poses[2 * b + 1].position - poses[2 * b].position;
            assert!((out.chord(l) - chord).length() <= 1e-12 * chord.length());
        }
    }
}

#[test]
fn a_cut_bond_carries_nothing_and_the_others_are_unchanged() {
    // Two-phase bonds, deformed, heated, in one and a half blocks; the last one cut too
    // (its padding lanes copy it).
    let count = BLOCK + BLOCK / 2;
    let stiff = BeamMaterial {
        thermal_expansion: 4e-6,
        ..BeamMaterial::elastic(3400e9, 0.8)
    };
    let soft = BeamMaterial {
        thermal_expansion: 1e-5,
        ..glass()
    };
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let (bond, _, deformed) = random_case(5000 + b as u64, 2e-2, [&soft, &stiff]);
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let whole = BondArrays::new(&bonds, &ends);
    let mut cut = whole.clone();
    let gone = [3, BLOCK + 1, count - 1];
    for b in gone {
        cut.cut(b);
    }
    let (mut a, mut c) = (BlockLoads::default(), BlockLoads::default());
    let mut ratios = [[0.0; BLOCK]; 2];
    for block in 0..whole.blocks() {
        whole.load_block_with_energy(block, &poses, -80.0, &mut a);
        cut.load_block_with_energy(block, &poses, -80.0, &mut c);
        for criterion in [
            FailureCriterion::MaxNormalStress,
            FailureCriterion::MaxPrincipalStress,
        ] {
            whole.failure_ratios(block, &a, criterion, &mut ratios[0]);
            cut.failure_ratios(block, &c, criterion, &mut ratios[1]);
            for l in 0..BLOCK {
                let b = (block * BLOCK + l).min(count - 1);
                if gone.contains(&b) {
                    assert_eq!(ratios[1][l], 0.0, "bond {b}");
                } else {
                    assert_eq!(ratios[0][l].to_bits(), ratios[1][l].to_bits(), "bond {b}");
                }
            }
        }
        for l in 0..BLOCK {
            let b = (block * BLOCK + l).min(count - 1);
            let (got, was) = (c.load(l), a.load(l));
            let values = |x: &BondLoad, e: f64| {
                let mut v = vec![x.axial_force, x.twist_moment, e];
                for k in 0..2 {
                    v.extend(x.force[k].to_array());
                    v.extend(x.torque[k].to_array());
                    v.extend(x.end_moments[k].to_array());
                }
                v
            };
            let (got, was) = (values(&got, c.energy[l]), values(&was, a.energy[l]));
            if gone.contains(&b) {
                assert!(got.iter().all(|&x| x == 0.0), "bond {b}: {got:?}");
                assert!(was.iter().any(|&x| x != 0.0));
            } else {
                assert_eq!(
                    got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    was.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    "bond {b}"
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn momentum_balances_to_round_off(seed in 0u64..1_000_000, amplitude in 1e-6f64..5e-2, dt in -1000.0f64..1000.0) {
        let (soft, stiff) = (BeamMaterial { thermal_expansion: 1e-5, ..glass() }, BeamMaterial { thermal_expansion: 4e-6, ..BeamMaterial::elastic(3400e9, 0.8) });
        let (bond, _, deformed) = random_case(seed, amplitude, [&soft, &stiff]);
        let load = bond.load(deformed, dt);
        let scale = load.force[1].length() * bond.reference_length() + load.torque[0].length() + load.torque[1].length();
        let linear = (load.force[0] + load.force[1]).length();
        prop_assert!(linear <= 1e-14 * load.force[1].length());
        let lever = deformed[1].position - deformed[0].position;
        let angular = load.torque[0] + load.torque[1] + lever.cross(load.force[1]);
        prop_assert!(angular.length() < 1e-12 * scale, "angular imbalance {:e} of {:e}", angular.length(), scale);
    }
}
