//! The static solver and the sequentially linear damage, each against an independent check:
//! equilibrium residuals, reaction balance, a second (explicit) measure of the residual,
//! thermal-expansion invariance, and the physics of a misfitting inclusion.

use dem_beam::BeamMaterial;
use dem_domain::Sample;
use dem_fixtures::{Inclusions, Recipe};
use dem_solve::sequential::{free_thermal_response, linear_bond_load, thermal_load};
use dem_solve::sparse::BlockMatrix;
use dem_solve::{
    BondedModel, CgParams, CoolingParams, InterfaceRule, TensileTest, cool_sequentially, face_sets,
};

fn sample(n: usize, cn: f64, seed: u64) -> Sample {
    dem_fixtures::sample(&Recipe::new(n, seed, cn))
}

#[test]
fn random_packing_is_in_equilibrium_and_reactions_balance() {
    let s = sample(1500, 6.5, 1);
    let m = BeamMaterial::elastic(600e9, 0.5);
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let test = TensileTest {
        cg: CgParams {
            tolerance: 1e-11,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = test.run(&model, &face_sets(&s)).unwrap();
    assert!(
        r.solve.relative_residual < 1e-10,
        "residual {}",
        r.solve.relative_residual
    );
    // Independent residual: the nonlinear force law at the displaced state. At strain 1e-4
    // geometric terms are O(1e-4) of the loads, so the unbalanced force on free elements must
    // be that small against the face reaction.
    let faces = face_sets(&s);
    let held: std::collections::HashSet<u32> = faces[0].iter().chain(&faces[1]).copied().collect();
    let mut net = vec![glam::DVec3::ZERO; model.len()];
    for (b, &[i, j]) in model.ends.iter().enumerate() {
        let pose = |e: u32| dem_beam::ElementPose {
            position: model.positions[e as usize] + r.displacement[e as usize],
            orientation: glam::DQuat::from_scaled_axis(r.rotation[e as usize]),
        };
        let l = model.beams[b].load([pose(i), pose(j)], 0.0);
        net[i as usize] += l.force[0];
        net[j as usize] += l.force[1];
    }
    let worst = (0..model.len() as u32)
        .filter(|e| !held.contains(e))
        .map(|e| net[e as usize].length())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-3 * r.reactions[1].abs() / faces[1].len() as f64,
        "unbalanced {worst:e} vs reaction per element {:e}",
        r.reactions[1] / faces[1].len() as f64
    );
    assert!(
        (r.reactions[0] + r.reactions[1]).abs() < 1e-9 * r.reactions[1].abs(),
        "reactions {:?}",
        r.reactions
    );
    assert!(r.young_modulus > 0.0 && r.poisson_ratio > 0.0 && r.poisson_ratio < 0.5);
}

#[test]
fn cholesky_and_conjugate_gradients_agree() {
    let s = sample(1200, 7.0, 5);
    let m = BeamMaterial::elastic(600e9, 0.6);
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let cg = TensileTest {
        cg: CgParams {
            tolerance: 1e-12,
            ..Default::default()
        },
        ..Default::default()
    }
    .run(&model, &face_sets(&s))
    .unwrap();
    let direct = TensileTest {
        solver: dem_solve::LinearSolver::Cholesky,
        ..Default::default()
    }
    .run(&model, &face_sets(&s))
    .unwrap();
    assert!(
        direct.solve.relative_residual < 1e-10,
        "Cholesky residual {}",
        direct.solve.relative_residual
    );
    assert!(
        (direct.young_modulus / cg.young_modulus - 1.0).abs() < 1e-9,
        "{} vs {}",
        direct.young_modulus,
        cg.young_modulus
    );
    assert!((direct.poisson_ratio - cg.poisson_ratio).abs() < 1e-9);
}

#[test]
fn detached_clusters_and_isolated_elements_are_excluded_and_reported() {
    let mut s = sample(1200, 6.0, 2);
    // Cut every bond of a few elements (isolated), and every bond crossing a small ball
    // (a detached cluster).
    let centre = s.positions[600];
    let radius = 4.0 * s.mean_radius();
    let inside = |p: glam::DVec3| p.distance(centre) < radius;
    let isolated = [10u32, 20, 30];
    let keep: Vec<bool> = s
        .bonds
        .iter()
        .map(|b| {
            !isolated.contains(&b.i)
                && !isolated.contains(&b.j)
                && inside(s.positions[b.i as usize]) == inside(s.positions[b.j as usize])
        })
        .collect();
    let cluster = (0..s.len()).filter(|&e| inside(s.positions[e])).count();
    let m = BeamMaterial::elastic(600e9, 0.5);
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let r = TensileTest::default()
        .run_with_bonds(&model, &face_sets(&s), Some(&keep))
        .unwrap();
    assert_eq!(
        r.excluded_elements,
        cluster + isolated.len(),
        "excluded {}",
        r.excluded_elements
    );
    assert_eq!(r.excluded_components, 1 + isolated.len());
    assert!(r.solve.relative_residual < 1e-8);
    s.bonds.clear();
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    assert_eq!(
        TensileTest::default()
            .run(&model, &face_sets(&s))
            .unwrap_err(),
        dem_solve::SolveError::NoLoadPath
    );
}

#[test]
fn uniform_cooling_of_one_phase_is_stress_free_and_breaks_nothing() {
    let s = sample(1000, 6.5, 3);
    let m = BeamMaterial {
        thermal_expansion: 11.6e-6,
        strength: 1e6,
        ..BeamMaterial::elastic(600e9, 0.5)
    };
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let r = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t: -430.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        r.broken.is_empty(),
        "{} bonds broke in a stress-free cooling",
        r.broken.len()
    );
    assert!(
        r.final_max_ratio < 1e-6,
        "largest failure ratio {}",
        r.final_max_ratio
    );
    // And the free response is the uniform contraction α ΔT (the paper's eq. 1: α_M = α_μ).
    let k = BlockMatrix::beam_stiffness(&model);
    let mut u = vec![];
    free_thermal_response(&model, &k, None, -430.0, &mut u, &CgParams::default()).unwrap();
    let (lo, hi) = s.bounding_box();
    let span = |set: &[u32], axis: usize| {
        set.iter().map(|&e| u[6 * e as usize + axis]).sum::<f64>() / set.len() as f64
    };
    let faces = face_sets(&s);
    let pos = |set: &[u32], axis: usize| {
        set.iter()
            .map(|&e| s.positions[e as usize][axis])
            .sum::<f64>()
            / set.len() as f64
    };
    for axis in 0..3 {
        let strain = (span(&faces[2 * axis + 1], axis) - span(&faces[2 * axis], axis))
            / (pos(&faces[2 * axis + 1], axis) - pos(&faces[2 * axis], axis));
        assert!(
            (strain / (-430.0 * 11.6e-6) - 1.0).abs() < 1e-6,
            "axis {axis}: strain {strain:e}"
        );
    }
    let _ = (lo, hi);
}

#[test]
fn a_misfitting_inclusion_puts_the_matrix_in_hoop_tension_and_cracks_it_there() {
    let s = dem_fixtures::sample(&Recipe {
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.45,
            volume_fraction: 0.09,
            seed: 1,
        }),
        ..Recipe::new(3000, 4, 6.5)
    });
    let (glass, alumina) = (dem_fixtures::glass(), dem_fixtures::alumina());
    let model = BondedModel::from_sample(&s, &[glass, alumina], InterfaceRule::Series).unwrap();
    // Before any break: hoop stress tensile, radial compressive in the first matrix shell.
    let k = BlockMatrix::beam_stiffness(&model);
    let mut u = vec![];
    free_thermal_response(
        &model,
        &k,
        None,
        -430.0,
        &mut u,
        &CgParams {
            tolerance: 1e-10,
            ..Default::default()
        },
    )
    .unwrap();
    let loads: Vec<_> = (0..model.ends.len())
        .map(|b| {
            Some(linear_bond_load(
                &model,
                b,
                &model.reference_stiffness(b),
                &u,
                -430.0,
            ))
        })
        .collect();
    let stress = dem_solve::virial_stress(&model, &loads, s.packing_fraction());
    let inc = s.inclusions[0];
    let (mut rr, mut tt, mut n) = (0.0, 0.0, 0);
    for e in 0..s.len() {
        let d = s.positions[e] - inc.center;
        let r = d.length();
        if s.phases[e] == 0 && r > inc.radius && r < 1.3 * inc.radius {
            let n_r = d / r;
            let t = stress[e];
            let srr: f64 = (0..3)
                .map(|a| (0..3).map(|c| n_r[a] * t[a][c] * n_r[c]).sum::<f64>())
                .sum();
            rr += srr;
            tt += 0.5 * (t[0][0] + t[1][1] + t[2][2] - srr);
            n += 1;
        }
    }
    assert!(n > 50, "shell of {n} elements");
    assert!(
        rr / (n as f64) < 0.0,
        "radial stress {} should be compressive",
        rr / n as f64
    );
    assert!(
        tt / (n as f64) > 0.0,
        "hoop stress {} should be tensile",
        tt / n as f64
    );
    // The thermal load is self-equilibrated (no net force).
    let f = thermal_load(&model, None, -430.0);
    let net: f64 = (0..3)
        .map(|a| (0..model.len()).map(|e| f[6 * e + a]).sum::<f64>().abs())
        .sum();
    assert!(net < 1e-9 * f.iter().map(|v| v.abs()).sum::<f64>());
    // Cooling breaks bonds in the matrix and at the interface, none inside the alumina.
    let r = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t: -430.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        !r.broken.is_empty(),
        "a 430 K cooling of this misfit must crack the glass"
    );
    let inside = r
        .broken
        .iter()
        .filter(|b| s.bond_class(b.bond) == dem_domain::BondClass::Inclusion)
        .count();
    assert_eq!(inside, 0, "bonds broke inside the alumina");
    // The survivors are all below strength at the end (the sequence is complete).
    assert!(r.final_max_ratio <= 1.0 + 1e-9);
    // Against every event solved tightly: the loose cascade steps must not move the onset
    // (the first solve is tight either way) nor, beyond the path's own scatter, the damage.
    let tight = CoolingParams::default().cg.tolerance;
    let exact = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t: -430.0,
            cascade_tolerance: tight,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(exact.loose_cascade_solves, 0);
    assert!(
        r.loose_cascade_solves > 0,
        "no cascade step was decided loosely"
    );
    let onset = |c: &dem_solve::CoolingResult| c.broken[0].delta_t;
    assert!((onset(&r) - onset(&exact)).abs() < 1e-6 * onset(&exact).abs());
    let (a, b) = (r.broken.len() as f64, exact.broken.len() as f64);
    assert!(
        (a / b - 1.0).abs() < 0.1,
        "{a} bonds broken with loose cascade steps, {b} with every event tight"
    );
    // Heating instead: the glass expands more, the matrix hoop stress turns compressive; it
    // runs and reports its own damage.
    let h = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t: 430.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(h.final_max_ratio <= 1.0 + 1e-9);
    // An event budget too small for the damage stops with an error that says so.
    let short = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t: -430.0,
            max_events: 3,
            ..Default::default()
        },
    );
    match short {
        Err(e @ dem_solve::SolveError::EventBudgetUsed { events: 3, .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("after 3 events") && m.contains("max_events"),
                "{m}"
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bridges_between_inclusions_are_made_of_the_matrix() {
    let s = dem_fixtures::sample(&Recipe {
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.3,
            volume_fraction: 0.45,
            seed: 3,
        }),
        ..Recipe::new(2000, 4, 6.5)
    });
    let (glass, alumina) = (
        dem_fixtures::elastic_glass(),
        dem_fixtures::elastic_alumina(),
    );
    let model = BondedModel::from_sample(&s, &[glass, alumina], InterfaceRule::Series).unwrap();
    let mut bridges = 0;
    for b in 0..s.bonds.len() {
        let (i, j) = (s.bonds[b].i as usize, s.bonds[b].j as usize);
        let expect = if s.is_bridge(b) {
            bridges += 1;
            [glass.thermal_expansion; 2]
        } else {
            [i, j].map(|e| [glass, alumina][s.phases[e] as usize].thermal_expansion)
        };
        assert_eq!(model.beams[b].thermal_expansion, expect, "bond {b}");
    }
    assert!(bridges > 0, "45 % inclusions touch somewhere");
}

#[test]
fn the_mid_region_strain_sees_through_clamped_ends() {
    use dem_solve::{TensileProtocol, face_layers};
    let s = sample(3000, 6.5, 4);
    let model = BondedModel::from_sample(
        &s,
        &[BeamMaterial::elastic(600e9, 0.5)],
        InterfaceRule::Series,
    )
    .unwrap();
    let run = |protocol, strain_region, layer: f64| {
        let test = TensileTest {
            protocol,
            strain_region,
            ..Default::default()
        };
        test.run(&model, &face_layers(&s, layer * s.mean_radius()))
            .unwrap()
    };
    let free = run(TensileProtocol::AxialEnds, None, 2.0);
    // Free ends: the bar strains uniformly, so a gauge in its middle measures what the ends
    // apply, up to the sample's heterogeneity.
    let gauge = run(TensileProtocol::AxialEnds, Some((0.3, 0.7)), 2.0);
    assert!(
        (gauge.young_modulus / free.young_modulus - 1.0).abs() < 0.05,
        "{} vs {}",
        gauge.young_modulus,
        free.young_modulus
    );
    // Clamped ends hold the lateral contraction: over the whole length the sample looks
    // stiffer, and the more so the thicker the held layers; a gauge in the middle, away from
    // them, comes back towards the free-end modulus.
    let clamped = run(TensileProtocol::ClampedEnds, None, 2.0);
    let thick = run(TensileProtocol::ClampedEnds, None, 6.0);
    let clamped_gauge = run(TensileProtocol::ClampedEnds, Some((0.3, 0.7)), 2.0);
    assert!(clamped.young_modulus > free.young_modulus);
    assert!(thick.young_modulus > clamped.young_modulus);
    assert!(
        (clamped_gauge.young_modulus - free.young_modulus).abs()
            < (clamped.young_modulus - free.young_modulus).abs(),
        "gauge {} clamped {} free {}",
        clamped_gauge.young_modulus,
        clamped.young_modulus,
        free.young_modulus
    );
}

/// A warm start from the field of a test whose beams were all half as stiff is the exact
/// answer (the system scales, its solution does not): it is taken with no iteration and gives
/// E twice as large; a warm start from another radius ratio's field is not the answer, and
/// iterates to what a cold start gives. Reference: the Cholesky solve of each model.
#[test]
fn a_warm_start_that_solves_the_system_is_taken_and_one_that_does_not_iterates() {
    let s = sample(2500, 6.5, 3);
    let faces = face_sets(&s);
    let test = TensileTest::default();
    let direct = TensileTest {
        solver: dem_solve::LinearSolver::Cholesky,
        ..Default::default()
    };
    let model = |e: f64, r: f64| {
        BondedModel::from_sample(&s, &[BeamMaterial::elastic(e, r)], InterfaceRule::Series).unwrap()
    };
    let soft = test.run(&model(300e9, 0.5), &faces).unwrap();
    assert!(soft.solve.iterations > 0);
    let stiff = model(600e9, 0.5);
    let warm = test.run_from(&stiff, &faces, &soft).unwrap();
    let exact = direct.run(&stiff, &faces).unwrap();
    assert_eq!(warm.solve.iterations, 0);
    assert!(warm.solve.relative_residual < test.cg.tolerance);
    assert!((warm.young_modulus / exact.young_modulus - 1.0).abs() < 1e-8);
    assert!((warm.young_modulus / soft.young_modulus - 2.0).abs() < 1e-8);
    assert!((warm.poisson_ratio - exact.poisson_ratio).abs() < 1e-8);

    let other = model(600e9, 0.8);
    let from_other = test.run_from(&other, &faces, &soft).unwrap();
    let exact = direct.run(&other, &faces).unwrap();
    assert!(from_other.solve.iterations > 0);
    assert!((from_other.young_modulus / exact.young_modulus - 1.0).abs() < 1e-8);
    assert!((from_other.poisson_ratio - exact.poisson_ratio).abs() < 1e-8);

    let wrong = BondedModel::from_sample(
        &sample(1000, 6.5, 3),
        &[BeamMaterial::elastic(600e9, 0.5)],
        InterfaceRule::Series,
    )
    .unwrap();
    assert!(matches!(
        test.run_from(&wrong, &face_sets(&sample(1000, 6.5, 3)), &soft),
        Err(dem_solve::SolveError::LengthMismatch { .. })
    ));
}
