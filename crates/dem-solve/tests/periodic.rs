//! Periodic homogenisation against independent references: the analytic stiffness of a
//! simple cubic beam lattice, exact thermal expansion of one phase, tiling invariance, the
//! affine (Voigt) energy bound, a second linear solver, and isotropy of a random packing.

mod common;

use dem_beam::BeamMaterial;
use dem_domain::{PackingParams, PeriodicCell, Sample, pack};
use dem_solve::periodic::{VOIGT, Voigt6, isotropic_projection};
use dem_solve::{CgParams, InterfaceRule, LinearSolver, PeriodicModel, PeriodicTest, SolveError};
use glam::DVec3;
use std::f64::consts::PI;

const E_MU: f64 = 100e9;

/// A periodic simple cubic lattice of `n[a]` elements along each axis, pitch 2R, bonded to
/// its six neighbours (through the faces where it wraps).
fn cubic_lattice(n: [usize; 3], r: f64, m: BeamMaterial) -> PeriodicModel {
    let a = 2.0 * r;
    let id = |p: [usize; 3]| ((p[0] * n[1] + p[1]) * n[2] + p[2]) as u32;
    let (mut pos, mut ends, mut shifts) = (vec![], vec![], vec![]);
    for x in 0..n[0] {
        for y in 0..n[1] {
            for z in 0..n[2] {
                let p = [x, y, z];
                pos.push(DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) * a);
                for ax in 0..3 {
                    let mut q = p;
                    q[ax] = (p[ax] + 1) % n[ax];
                    let mut s = [0i8; 3];
                    if q[ax] == 0 {
                        s[ax] = 1;
                    }
                    ends.push([id(p), id(q)]);
                    shifts.push(s);
                }
            }
        }
    }
    let cell = PeriodicCell::new(DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64) * a).unwrap();
    let count = pos.len();
    PeriodicModel::build(cell, pos, vec![r; count], ends, shifts, |_| [m, m]).unwrap()
}

/// The exact (Cholesky) solver: the references below hold to round-off.
fn exact() -> PeriodicTest {
    PeriodicTest {
        solver: LinearSolver::Cholesky,
        ..Default::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn max_abs(c: &Voigt6) -> f64 {
    c.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
}

#[test]
fn simple_cubic_lattice_has_the_analytic_stiffness_tensor() {
    // Derivation (pitch a = 2R, beam radius r_μ = r_m R, S = π r_μ², I = π r_μ⁴/4, L = a):
    // - axial: an x-chain per a² of section, each bond stretched by ε a:
    //   C11 = (E S / a)·a / a² = E π r_m² / 4; the y- and z-bonds do not stretch, C12 = 0.
    // - shear ε23: the z-bonds see a transverse offset ε23·a, the y-bonds the same; by symmetry
    //   the elements do not rotate, so each bond bends with both end rotations δ/L relative to
    //   its chord: shear force 12 E I δ / L³, stress σ23 = 12 E I ε23 / a⁴, and with γ = 2ε23
    //   C44 = 6 E I / a⁴ = 3π E r_m⁴ / 32.
    for (dims, rm) in [([4, 4, 4], 0.5), ([3, 4, 5], 0.3)] {
        let r = 1e-3;
        let m = BeamMaterial::elastic(E_MU, rm);
        let model = cubic_lattice(dims, r, m);
        let c11 = E_MU * PI * rm * rm / 4.0;
        let c44 = 3.0 * PI * E_MU * rm.powi(4) / 32.0;
        let mut expected = [[0.0; 6]; 6];
        for a in 0..3 {
            expected[a][a] = c11;
            expected[3 + a][3 + a] = c44;
        }
        let st = exact().stiffness(&model).unwrap();
        for a in 0..6 {
            for b in 0..6 {
                assert!(
                    (st.stiffness[a][b] - expected[a][b]).abs() < 1e-9 * c11,
                    "{dims:?} C[{a}][{b}] = {} expected {}",
                    st.stiffness[a][b],
                    expected[a][b]
                );
            }
        }
        // Uniaxial stress along an axis: the cube's E_M = E_μ π r_m² / 4, ν = 0.
        for a in 0..3 {
            assert!(rel(st.directional.young_moduli[a], c11) < 1e-9);
            for b in 0..3 {
                assert!(st.directional.poisson_ratios[a][b].abs() < 1e-9);
            }
        }
        assert_eq!(st.excluded_elements, 0);
    }
}

#[test]
fn one_phase_cell_expands_freely_by_alpha_delta_t() {
    let alpha = 1.16e-5;
    let dt = -430.0;
    let m = BeamMaterial {
        thermal_expansion: alpha,
        ..BeamMaterial::elastic(E_MU, 0.5)
    };
    let lattice = cubic_lattice([3, 3, 3], 1e-3, m);
    let s = random_sample(600, 6.5, 3);
    let random = PeriodicModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    for model in [lattice, random] {
        let r = exact().free_thermal_response(&model, None, dt).unwrap();
        let e_iso = r.stiffness.isotropic.young_modulus;
        for a in 0..3 {
            for b in 0..3 {
                let want = if a == b { alpha * dt } else { 0.0 };
                assert!(
                    (r.strain[a][b] - want).abs() < 1e-9 * (alpha * dt).abs(),
                    "strain[{a}][{b}] = {:e}",
                    r.strain[a][b]
                );
                // Zero macro stress, against the stress scale of the clamped cell.
                assert!(
                    r.residual_stress[a][b].abs() < 1e-9 * e_iso * (alpha * dt).abs(),
                    "σ[{a}][{b}] = {:e}",
                    r.residual_stress[a][b]
                );
            }
        }
        assert!(rel(r.thermal_expansion, alpha) < 1e-9);
        // The clamped cell is in hydrostatic compression of about E α ΔT/(1−2ν) (heating
        // would be tension): a real load was balanced, not a trivial zero.
        let iso = r.stiffness.isotropic;
        let p = 3.0 * iso.bulk_modulus * alpha * dt;
        for a in 0..3 {
            assert!(
                rel(-r.clamped_stress[a][a], p) < 0.2,
                "{:?}",
                r.clamped_stress
            );
        }
    }
}

fn random_sample(n: usize, cn: f64, seed: u64) -> Sample {
    common::periodic_sample(n, cn, seed, false)
}

/// The sample tiled twice along x as a periodic sample of its own: the same material, so
/// the same stiffness. Built here from the bonds' shifts, independently of the library.
fn tiled_twice_along_x(model: &PeriodicModel, m: BeamMaterial) -> PeriodicModel {
    let n = model.len() as u32;
    let l = model.cell.lengths();
    let cell = PeriodicCell::new(DVec3::new(2.0 * l.x, l.y, l.z)).unwrap();
    let mut pos = model.positions.clone();
    pos.extend(
        model
            .positions
            .iter()
            .map(|p| *p + DVec3::new(l.x, 0.0, 0.0)),
    );
    let mut radii = model.radii.clone();
    radii.extend_from_slice(&model.radii);
    let (mut ends, mut shifts) = (vec![], vec![]);
    for copy in 0..2i32 {
        for (b, &[i, j]) in model.ends.iter().enumerate() {
            let s = model.shifts[b];
            // x_j + s_x L_x + copy L_x = x_j + k L_x + s'_x (2 L_x).
            let t = copy + s[0] as i32;
            let k = t.rem_euclid(2) as u32;
            let sx = t.div_euclid(2) as i8;
            ends.push([i + copy as u32 * n, j + k * n]);
            shifts.push([sx, s[1], s[2]]);
        }
    }
    PeriodicModel::build(cell, pos, radii, ends, shifts, |_| [m, m]).unwrap()
}

#[test]
fn random_cell_stiffness_is_symmetric_tiling_invariant_and_below_the_affine_bound() {
    let m = BeamMaterial::elastic(E_MU, 0.6);
    let s = random_sample(500, 7.0, 11);
    let model = PeriodicModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let st = exact().stiffness(&model).unwrap();
    let scale = max_abs(&st.stiffness);
    assert!(st.major_asymmetry < 1e-9, "{}", st.major_asymmetry);
    assert!(st.stress_asymmetry < 1e-9, "{}", st.stress_asymmetry);

    let big = tiled_twice_along_x(&model, m);
    let st2 = exact().stiffness(&big).unwrap();
    for a in 0..6 {
        for b in 0..6 {
            assert!(
                (st.stiffness[a][b] - st2.stiffness[a][b]).abs() < 1e-9 * scale,
                "C[{a}][{b}]: {} vs tiled {}",
                st.stiffness[a][b],
                st2.stiffness[a][b]
            );
        }
    }

    // Affine field (no fluctuation, no rotation): σ = (1/V) Σ F₁ ⊗ d with F = −K_b (0,0,E d,0).
    // Relaxing the fluctuation can only lower the energy, so C_kk ≤ C_aff,kk, and the
    // network is far from affine in shear (bending-dominated), less so in tension.
    for (k, &(a, b)) in VOIGT.iter().enumerate() {
        let mut e = [[0.0; 3]; 3];
        let v = if a == b { 1.0 } else { 0.5 };
        e[a][b] = v;
        e[b][a] = v;
        let mut sig = [[0.0; 3]; 3];
        for bond in 0..model.ends.len() {
            let kb = model.reference_stiffness(bond);
            let d = model.bond_vector(bond).to_array();
            let ed: Vec<f64> = (0..3)
                .map(|p| (0..3).map(|q| e[p][q] * d[q]).sum())
                .collect();
            for p in 0..3 {
                let f1 = -(0..3).map(|c| kb[p][6 + c] * ed[c]).sum::<f64>();
                for q in 0..3 {
                    sig[p][q] += f1 * d[q] / model.volume();
                }
            }
        }
        let affine = sig[a][b];
        assert!(st.stiffness[k][k] > 0.0);
        assert!(
            st.stiffness[k][k] < affine,
            "C[{k}][{k}] = {} above the affine bound {affine}",
            st.stiffness[k][k]
        );
    }
}

#[test]
fn conjugate_gradients_agree_with_cholesky() {
    let m = BeamMaterial::elastic(E_MU, 0.4);
    let s = random_sample(800, 6.0, 2);
    let model = PeriodicModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let direct = exact().stiffness(&model).unwrap();
    let iterative = PeriodicTest {
        solver: LinearSolver::ConjugateGradient,
        cg: CgParams {
            tolerance: 1e-11,
            ..Default::default()
        },
    }
    .stiffness(&model)
    .unwrap();
    let scale = max_abs(&direct.stiffness);
    for a in 0..6 {
        for b in 0..6 {
            assert!(
                (direct.stiffness[a][b] - iterative.stiffness[a][b]).abs() < 1e-7 * scale,
                "C[{a}][{b}]"
            );
        }
    }
    assert!(iterative.solves.iter().all(|r| r.iterations > 0));
}

#[test]
fn small_random_cell_is_nearly_isotropic() {
    // 3000 elements: the 6×6 is within ~10 % of isotropic (the study's ≤ 5 % at N ≥ 5000 is
    // measured in examples/periodic_convergence.rs).
    let m = BeamMaterial::elastic(E_MU, 0.5);
    let s = random_sample(3000, 6.0, 1);
    let model = PeriodicModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let st = exact().stiffness(&model).unwrap();
    assert!(st.anisotropy < 0.10, "anisotropy {}", st.anisotropy);
    let iso = st.isotropic;
    for a in 0..3 {
        assert!(rel(st.directional.young_moduli[a], iso.young_modulus) < 0.10);
    }
    assert!(
        iso.poisson_ratio > 0.0 && iso.poisson_ratio < 0.3,
        "{iso:?}"
    );
    // The isotropic projection of an isotropic tensor is itself.
    let back = isotropic_projection(&dem_solve::periodic::isotropic_stiffness(
        iso.bulk_modulus,
        iso.shear_modulus,
    ));
    assert!(rel(back.young_modulus, iso.young_modulus) < 1e-12);
}

#[test]
fn detached_elements_are_excluded_and_change_nothing() {
    let m = BeamMaterial::elastic(E_MU, 0.5);
    let model = cubic_lattice([3, 3, 3], 1e-3, m);
    let reference = exact().stiffness(&model).unwrap();
    // Two extra elements bonded only to each other: a cluster that does not wrap.
    let mut pos = model.positions.clone();
    let n = pos.len() as u32;
    pos.push(DVec3::new(0.1e-3, 0.1e-3, 0.1e-3));
    pos.push(DVec3::new(0.1e-3, 0.1e-3, 2.1e-3));
    let mut radii = model.radii.clone();
    radii.extend([1e-3, 1e-3]);
    let mut ends = model.ends.clone();
    ends.push([n, n + 1]);
    let mut shifts = model.shifts.clone();
    shifts.push([0; 3]);
    let with = PeriodicModel::build(model.cell, pos, radii, ends, shifts, |_| [m, m]).unwrap();
    let st = exact().stiffness(&with).unwrap();
    assert_eq!((st.excluded_elements, st.excluded_components), (2, 1));
    for a in 0..6 {
        for b in 0..6 {
            assert!((st.stiffness[a][b] - reference.stiffness[a][b]).abs() < 1e-6);
        }
    }
    // Nothing wraps: no load path.
    let lone = PeriodicModel::build(
        model.cell,
        vec![DVec3::ZERO, DVec3::new(2e-3, 0.0, 0.0)],
        vec![1e-3; 2],
        vec![[0, 1]],
        vec![[0; 3]],
        |_| [m, m],
    )
    .unwrap();
    assert!(matches!(
        exact().stiffness(&lone),
        Err(SolveError::NoLoadPath)
    ));
}

#[test]
fn periodic_samples_need_the_periodic_model() {
    let s = random_sample(200, 6.0, 4);
    let m = BeamMaterial::elastic(E_MU, 0.5);
    assert!(matches!(
        dem_solve::BondedModel::from_sample(&s, &[m], InterfaceRule::Series),
        Err(SolveError::InvalidModel(_))
    ));
    let cube = pack(&PackingParams {
        n_elements: 200,
        ..Default::default()
    })
    .unwrap();
    assert!(matches!(
        PeriodicModel::from_sample(&cube, &[m], InterfaceRule::Series),
        Err(SolveError::InvalidModel(_))
    ));
}

#[test]
fn a_free_cell_cooled_sequentially_cracks_the_glass_and_stays_stress_free() {
    use dem_solve::CoolingParams;
    let alpha = common::ALPHA_GLASS;
    let glass = common::glass();
    // One phase: stress-free at any ΔT, nothing breaks, the cell shrinks by α ΔT.
    let s = random_sample(600, 6.5, 3);
    let one = PeriodicModel::from_sample(&s, &[glass], InterfaceRule::Series).unwrap();
    let params = CoolingParams {
        delta_t: -430.0,
        ..Default::default()
    };
    let r = PeriodicTest::default()
        .cool_sequentially(&one, &params)
        .unwrap();
    assert!(r.damage.broken.is_empty());
    for a in 0..3 {
        for b in 0..3 {
            let want = if a == b { alpha * -430.0 } else { 0.0 };
            assert!((r.final_strain[a][b] - want).abs() < 1e-6 * (alpha * 430.0));
        }
    }

    // Alumina inclusions that wrap across the faces: the glass cracks, the alumina does not,
    // and the damaged cell, re-measured by the independent homogenisation path at the strain
    // the cooling ended with, carries no macro stress and is softer.
    let s = common::periodic_sample(1500, 6.5, 5, true);
    let alumina = common::alumina();
    let model = PeriodicModel::from_sample(&s, &[glass, alumina], InterfaceRule::Series).unwrap();
    let r = PeriodicTest::default()
        .cool_sequentially(&model, &params)
        .unwrap();
    assert!(
        !r.damage.broken.is_empty(),
        "the misfit must crack the glass"
    );
    let inside = r
        .damage
        .broken
        .iter()
        .filter(|b| s.bond_class(b.bond) == dem_domain::BondClass::Inclusion)
        .count();
    assert_eq!(inside, 0, "bonds broke inside the alumina");
    assert!(r.damage.final_max_ratio <= 1.0 + 1e-9);
    assert!(r.worst_macro_stress <= 1e-4);
    let check = exact()
        .response(&model, Some(&r.damage.active), r.final_strain, -430.0)
        .unwrap();
    let intact = exact().stiffness(&model).unwrap();
    let scale = intact.isotropic.young_modulus * (alpha - common::ALPHA_ALUMINA) * 430.0;
    let residual = check
        .stress
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        residual < 1e-3 * scale,
        "macro stress {residual:e} Pa left in the free cell (scale {scale:e})"
    );
    let damaged = exact()
        .stiffness_with_bonds(&model, Some(&r.damage.active))
        .unwrap();
    assert!(damaged.isotropic.young_modulus < intact.isotropic.young_modulus);
}
