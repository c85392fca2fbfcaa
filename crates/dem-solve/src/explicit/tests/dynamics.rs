//! Dynamics against independent references: energy conservation, analytic lattice moduli
//! and stresses, the static solver, the stability limit, the energy balance, the stage
//! counters.

use super::*;

#[test]
fn energy_is_conserved_without_damping() {
    // 4×4×4 jittered cluster, bonds to all neighbours within 1.3 (R_i+R_j), r_m = 0.5.
    let s = lattice(4, 1e-3, 0.08, 0.15, 1.3, 7);
    let m = BeamMaterial::elastic(1e11, 0.5);
    let model = build(&s, |_| [m, m]);
    let params = ExplicitParams {
        damping: Damping::None,
        failure: Failure::Frozen,
        check_interval: 1000,
        ..Default::default()
    };
    let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], params).unwrap();
    // Smooth initial deformation (a bending-like displacement) and velocity (a breathing
    // field plus a bending wave).
    let l = 8e-3;
    let c = DVec3::splat(3e-3);
    for e in 0..model.len() {
        let p = model.positions[e];
        let u = DVec3::new(0.0, 1e-6 * (std::f64::consts::PI * p.x / l).sin(), 0.0);
        sim.set_pose(e, ElementPose::at(p + u));
        let v =
            DVec3::new(0.0, 0.0, 0.05 * (std::f64::consts::PI * p.x / l).cos()) + (p - c) * 10.0;
        sim.set_velocity(e, v, DVec3::ZERO);
    }
    let e0 = sim.energies();
    assert!(e0.bonds > 0.0 && e0.kinetic_translational > 0.0);
    let total0 = e0.mechanical();
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        sim.run_steps(1000).unwrap();
        let e = sim.energies();
        worst = worst.max((e.mechanical() - total0).abs() / total0);
    }
    println!(
        "energy: 1e5 steps at dt = {:e} s (limit {:e} s): worst relative drift {worst:e}",
        sim.time_step(),
        sim.critical_step().unwrap().limit
    );
    assert!(worst < 1e-3, "energy drift {worst}");
}

#[test]
fn simple_cubic_lattice_in_tension_is_analytic() {
    let (young, rm) = (1e11, 0.5);
    let s = lattice(5, 1e-3, 0.0, 0.0, 1.05, 1);
    let m = BeamMaterial::elastic(young, rm);
    let model = build(&s, |_| [m, m]);
    let test = ExplicitTensileTest {
        equilibrium: Equilibrium {
            kinetic_ratio: 1e-12,
            force_ratio: 1e-8,
            max_steps: 200_000,
        },
        ..Default::default()
    };
    let r = test
        .run(&model, &vec![2500.0; model.len()], quasi_static(), &s.faces)
        .unwrap();
    let analytic = young * std::f64::consts::PI * rm * rm / 4.0;
    println!(
        "SC lattice: E_M/E_analytic - 1 = {:e}, nu_M = {:e}, {} steps",
        r.young_modulus / analytic - 1.0,
        r.poisson_ratio,
        r.run.steps
    );
    assert!(rel(r.young_modulus, analytic) < 1e-4);
    assert!(r.poisson_ratio.abs() < 1e-6);
}

#[test]
fn explicit_tensile_test_matches_the_static_solver() {
    let s = lattice(11, 1e-3, 0.12, 0.2, 1.3, 11);
    let m = BeamMaterial::elastic(2e11, 0.4);
    let model = build(&s, |_| [m, m]);
    let stat = TensileTest::default().run(&model, &s.faces).unwrap();
    let test = ExplicitTensileTest {
        equilibrium: Equilibrium {
            kinetic_ratio: 1e-10,
            force_ratio: 1e-5,
            max_steps: 200_000,
        },
        ..Default::default()
    };
    let r = test
        .run(&model, &vec![2500.0; model.len()], quasi_static(), &s.faces)
        .unwrap();
    println!(
        "vs static ({} elements, {} bonds): E {:e} vs {:e} (rel {:e}), nu {:.5} vs {:.5}, {} steps, {:.2} s, {:.3e} bond-updates/s",
        model.len(),
        model.ends.len(),
        r.young_modulus,
        stat.young_modulus,
        rel(r.young_modulus, stat.young_modulus),
        r.poisson_ratio,
        stat.poisson_ratio,
        r.run.steps,
        r.run.wall_seconds,
        r.run.bond_updates_per_second
    );
    assert!(rel(r.young_modulus, stat.young_modulus) < 5e-3);
    assert!((r.poisson_ratio - stat.poisson_ratio).abs() < 5e-3);
}

#[test]
fn stable_at_the_automatic_step_over_the_parameter_range() {
    // r_m, E_μ, radius ratio of neighbours, phase contrast.
    let cases: &[(f64, f64, f64, f64)] = &[
        (0.05, 1e11, 1.0, 1.0),
        (0.2, 1e11, 1.0, 1.0),
        (1.0, 1e11, 1.0, 1.0),
        (1.0, 1e13, 1.0, 1.0),
        (0.5, 1e11, 4.0, 1.0),
        (0.5, 1e10, 1.0, 1e3),
        (1.0, 1e13, 4.0, 1e3),
    ];
    for &(rm, young, ratio, contrast) in cases {
        let mut s = lattice(6, 1e-3, 0.05, 0.0, 1.3, 5);
        // Checkerboard radii R·2/(1+q) and R·2q/(1+q): neighbours in the ratio 1:q, touching.
        let n = s.n;
        for e in 0..n * n * n {
            let parity = (e / (n * n) + (e / n) % n + e % n) % 2;
            s.radii[e] = 1e-3
                * if parity == 0 {
                    2.0 / (1.0 + ratio)
                } else {
                    2.0 * ratio / (1.0 + ratio)
                };
        }
        let soft = BeamMaterial::elastic(young / contrast, rm);
        let stiff = BeamMaterial::elastic(young, rm);
        let phase = |e: u32| {
            if (e as usize) < n * n * n / 2 {
                soft
            } else {
                stiff
            }
        };
        let ends = s.ends.clone();
        let model = build(&s, |b| [phase(ends[b][0]), phase(ends[b][1])]);
        let params = ExplicitParams {
            damping: Damping::None,
            failure: Failure::Frozen,
            check_interval: 100,
            ..Default::default()
        };
        let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], params).unwrap();
        shake(&mut sim, 9, 1e-3);
        let e0 = sim.energies().mechanical();
        sim.run_steps(5000).unwrap();
        let e = sim.energies();
        let drift = (e.mechanical() - e0).abs() / e0;
        assert!(sim.poses().iter().all(|p| p.position.is_finite()));
        println!(
            "r_m {rm}, E {young:e}, ratio 1:{ratio}, contrast {contrast:e}: dt {:e} s, governing {} DOF, drift over 5000 steps {drift:e}",
            sim.time_step(),
            if sim.critical_step().unwrap().rotational {
                "rotational"
            } else {
                "translational"
            }
        );
        assert!(drift < 0.05, "energy not bounded: {drift}");
    }
}

#[test]
fn too_large_a_time_step_is_a_clear_error() {
    let s = lattice(4, 1e-3, 0.05, 0.1, 1.3, 2);
    let m = BeamMaterial::elastic(1e11, 1.0);
    let model = build(&s, |_| [m, m]);
    let probe = ExplicitSim::new(
        &model,
        &vec![2500.0; model.len()],
        ExplicitParams::default(),
    )
    .unwrap();
    let limit = probe.critical_step().unwrap().limit;
    let params = ExplicitParams {
        time_step: TimeStep::Fixed(3.0 * limit),
        damping: Damping::None,
        failure: Failure::Frozen,
        ..Default::default()
    };
    let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], params).unwrap();
    shake(&mut sim, 3, 1e-3);
    match sim.run_steps(100_000) {
        Err(SolveError::Unstable { element, cause, .. }) => {
            assert!(element.is_some());
            assert!(cause.limit.is_some_and(|l| cause.time_step > l), "{cause}");
            assert!(cause.to_string().contains("time step"), "{cause}");
        }
        other => panic!("expected an instability error, got {other:?}"),
    }
}

#[test]
fn energy_account_balances_under_load_with_either_damping() {
    let s = lattice(5, 1e-3, 0.1, 0.2, 1.3, 17);
    let m = BeamMaterial::elastic(1e11, 0.5);
    let model = build(&s, |_| [m, m]);
    let mut moduli = vec![];
    for damping in [
        Damping::Local { alpha: 0.7 },
        Damping::Viscous { coefficient: 0.0 },
    ] {
        let mut sim = ExplicitSim::new(
            &model,
            &vec![2500.0; model.len()],
            ExplicitParams {
                failure: Failure::Frozen,
                ..quasi_static()
            },
        )
        .unwrap();
        // Viscous: c a few percent of ω_max damps the low modes within a few thousand steps.
        let damping = match damping {
            Damping::Viscous { .. } => Damping::Viscous {
                coefficient: 0.01 * sim.critical_step().unwrap().omega_max,
            },
            d => d,
        };
        sim.set_damping(damping).unwrap();
        let r = ExplicitTensileTest {
            equilibrium: Equilibrium {
                kinetic_ratio: 1e-12,
                force_ratio: 1e-7,
                max_steps: 200_000,
            },
            ..Default::default()
        }
        .run_on(&mut sim, &s.faces)
        .unwrap();
        let e = sim.energies();
        println!(
            "{damping:?}: E_M {:e} in {} steps; work {:e} J, elastic {:e} J, dissipated {:e} J, balance error {:e}",
            r.young_modulus,
            r.run.steps,
            e.external_work,
            e.bonds,
            e.dissipated,
            e.relative_balance_error()
        );
        assert!(e.dissipated > 0.0 && e.external_work > 0.0);
        assert!(e.relative_balance_error() < 1e-3, "{e:?}");
        moduli.push(r.young_modulus);
    }
    assert!(rel(moduli[0], moduli[1]) < 1e-4, "{moduli:?}");
}

#[test]
fn virial_stress_of_a_simple_cubic_lattice_is_the_macroscopic_stress() {
    // With φ = π/6 an element's volume is its lattice cell (2R)³, so the Love–Weber stress of
    // an interior element is N/(4R²): the face reaction over the face area.
    let s = lattice(5, 1e-3, 0.0, 0.0, 1.05, 1);
    let m = BeamMaterial::elastic(1e11, 0.5);
    let model = build(&s, |_| [m, m]);
    let mut sim = ExplicitSim::new(
        &model,
        &vec![2500.0; model.len()],
        ExplicitParams {
            packing_fraction: std::f64::consts::PI / 6.0,
            ..quasi_static()
        },
    )
    .unwrap();
    let r = ExplicitTensileTest {
        equilibrium: Equilibrium {
            kinetic_ratio: 1e-14,
            force_ratio: 1e-9,
            max_steps: 100_000,
        },
        ..Default::default()
    }
    .run_on(&mut sim, &s.faces)
    .unwrap();
    let sigma = sim.element_stress();
    let centre = (2 * 5 + 2) * 5 + 2;
    let sxx = sigma[centre].x_axis.x;
    // The virial uses the current branch vectors, (1 + ε)R: it is the true stress.
    let expected = r.stress * (1.0 + r.strain);
    println!("virial: sigma_xx {sxx:e} vs F/A (1+eps) {expected:e}");
    assert!(rel(sxx, expected) < 1e-6);
    let off = sigma[centre].y_axis.y.abs() + sigma[centre].x_axis.y.abs();
    assert!(off < 1e-6 * sxx);
}

#[test]
fn prescribed_rotation_gives_the_torsion_reaction() {
    let m = BeamMaterial::elastic(1e10, 0.5);
    let r = 1e-3;
    let model = BondedModel::build(
        vec![DVec3::ZERO, DVec3::new(2.0 * r, 0.0, 0.0)],
        vec![r, r],
        vec![[0, 1]],
        |_| [m, m],
    )
    .unwrap();
    let mut sim = ExplicitSim::new(&model, &[2500.0; 2], ExplicitParams::default()).unwrap();
    let held = sim.prescribe(Boundary::fixed(vec![0])).unwrap();
    let theta = 1e-3;
    let twisted = sim
        .prescribe(Boundary {
            elements: vec![1],
            dofs: [true; 6],
            motion: Motion::Displacement {
                target: [0.0, 0.0, 0.0, theta, 0.0, 0.0],
                ramp_time: 100.0 * sim.time_step(),
            },
        })
        .unwrap();
    sim.run_steps(200).unwrap();
    let kt = model.beams[0].torsion_stiffness;
    let [t0, t1] = [sim.reaction(held)[3], sim.reaction(twisted)[3]];
    println!("torsion: reaction {t1:e} vs k_t θ {:e}", kt * theta);
    assert!(rel(t1, kt * theta) < 1e-6);
    assert!(rel(-t0, kt * theta) < 1e-6);
    // The work of the prescribed rotation is the stored torsion energy.
    let e = sim.energies();
    assert!(
        rel(e.external_work, 0.5 * kt * theta * theta) < 1e-4,
        "{e:?}"
    );
}

/// The counters time the stages of the steps only when enabled, and count each step and its
/// live bonds once.
#[test]
fn counters_count_the_steps_they_are_enabled_for() {
    let s = lattice(5, 1e-3, 0.1, 0.2, 1.3, 8);
    let model = build(&s, |_| [BeamMaterial::elastic(1e11, 0.4); 2]);
    let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], quasi_static()).unwrap();
    shake(&mut sim, 3, 1e-3);
    sim.run_steps(20).unwrap();
    assert_eq!(sim.counters(), &Counters::default(), "off by default");
    sim.enable_counters();
    sim.run_steps(30).unwrap();
    sim.advance().unwrap();
    let c = sim.counters().clone();
    assert!(c.enabled());
    assert_eq!(c.steps, 31);
    assert_eq!(c.bond_updates, 31 * model.ends.len() as u64);
    sim.disable_counters();
    sim.run_steps(5).unwrap();
    assert_eq!(sim.counters().steps, 31, "not counted while disabled");
    sim.reset_counters();
    assert_eq!(sim.counters().steps, 0);
    assert_eq!(sim.counters().total(), std::time::Duration::ZERO);
}
