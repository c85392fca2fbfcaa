//! Softening bonds in the explicit solver against analytic references: a single bond pulled
//! apart dissipates exactly its work to failure (the fracture energy times its crack area),
//! in tension and in bending alike, and the solver's account of it balances the work done;
//! a tiny notched bar gives back the fracture energy its bonds were given.

use dem_beam::{BeamMaterial, FailureCriterion};
use dem_solve::{
    BondedModel, Boundary, Damping, ExplicitParams, ExplicitSim, Failure, Motion, TimeStep,
};
use glam::DVec3;

#[path = "../examples/notched_fracture/bar.rs"]
mod bar;

const R: f64 = 1e-4;
const E: f64 = 70e9;
const STRENGTH: f64 = 50e6;

/// One bond between two elements along x, with a work to failure of `ultimate` times the
/// elastic energy it holds at its strength in pure tension.
fn one_bond(ultimate: f64) -> (BondedModel, f64) {
    let m = BeamMaterial {
        strength: STRENGTH,
        ..BeamMaterial::elastic(E, 0.5)
    };
    let mut model = BondedModel::build(
        vec![DVec3::ZERO, DVec3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
        vec![[0, 1]],
        |_| [m, m],
    )
    .unwrap();
    let beam = &model.beams[0];
    let section = beam.sections[0].area;
    // N_f²/(2 k_n) = σ_f² S L/(2E) for this uniform bond.
    let held = 0.5 * (STRENGTH * section).powi(2) / beam.axial_stiffness;
    assert!((held / (STRENGTH * STRENGTH * section * 2.0 * R / (2.0 * E)) - 1.0).abs() < 1e-12);
    // The fracture energy G_f whose work over the bond's crack area (its section) is that.
    let g = ultimate * held / section;
    model.fracture_work = vec![g * section];
    (model, g * section)
}

/// Pulls element 1 of `model` away from element 0 (held) along `direction` at a constant
/// speed until the bond breaks; returns (energy the law dissipated, work done, released).
fn pull_apart(model: &BondedModel, direction: DVec3, reach: f64) -> (f64, f64, f64) {
    let params = ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.2 },
        damping: Damping::None,
        failure: Failure::Brittle {
            criterion: FailureCriterion::MaxNormalStress,
            max_per_step: None,
        },
        ..ExplicitParams::default()
    };
    let mut sim = ExplicitSim::new(model, &[2500.0; 2], params).unwrap();
    assert!(sim.fracture_softens());
    sim.prescribe(Boundary::fixed(vec![0])).unwrap();
    // `reach` (m) in 20 000 steps.
    let v = direction * reach / (20_000.0 * sim.time_step());
    sim.prescribe(Boundary {
        elements: vec![1],
        dofs: [true; 6],
        motion: Motion::Velocity([v.x, v.y, v.z, 0.0, 0.0, 0.0]),
    })
    .unwrap();
    let mut softened = false;
    for _ in 0..400 {
        sim.run_steps(100).unwrap();
        softened |= sim.softening_bonds() == 1;
        if sim.live_bonds() == 0 {
            break;
        }
    }
    assert!(softened, "the bond softened before it broke");
    assert_eq!(sim.live_bonds(), 0, "the bond broke");
    assert_eq!(sim.stiffness_factors(), vec![0.0]);
    let e = sim.energies();
    assert_eq!(e.bonds, 0.0, "{e:?}");
    // The work done on the bond: what the pulled element carries away is not.
    let work = e.external_work - e.mechanical();
    (sim.fracture_dissipation(), work, e.released)
}

#[test]
fn a_bond_pulled_apart_dissipates_the_fracture_energy_of_its_crack_area() {
    for ultimate in [2.0, 8.0] {
        let (model, work) = one_bond(ultimate);
        // Tension: failure at elongation ρ_u σ_f L/E.
        let reach = 1.2 * ultimate * STRENGTH * 2.0 * R / E;
        let (law, external, released) = pull_apart(&model, DVec3::X, reach);
        let rel = |a: f64| (a / work - 1.0).abs();
        assert!(
            rel(law) < 2e-3,
            "tension ρ_u {ultimate}: {law} against {work}"
        );
        assert!(rel(external) < 2e-3, "work done {external} against {work}");
        assert_eq!(law, released, "all the released energy is the law's");
        // Bending and shear (a sideways pull): the same energy, as the equivalent ratio
        // follows the bond's energy, not the stress that starts it.
        let (law, external, _) = pull_apart(&model, DVec3::Y, 10.0 * reach);
        assert!(
            rel(law) < 2e-3,
            "sideways ρ_u {ultimate}: {law} against {work}"
        );
        assert!(rel(external) < 2e-3, "work done {external} against {work}");
    }
}

#[test]
fn a_bond_too_long_for_its_fracture_energy_is_refused_with_the_smallest_that_works() {
    let s = bar::notched_bar(300, 3, 200.0).unwrap();
    let mut model = s.model.clone();
    let err = model
        .set_fracture_energies(&s.sample, &[Some(1.0)])
        .unwrap_err();
    let dem_solve::SolveError::SnapBack {
        phase, smallest, ..
    } = err
    else {
        panic!("{err}");
    };
    assert_eq!(phase, 0);
    assert!(
        model
            .set_fracture_energies(&s.sample, &[Some(1.01 * smallest)])
            .is_ok()
    );
    assert!(
        model
            .set_fracture_energies(&s.sample, &[Some(0.99 * smallest)])
            .is_err()
    );
}

/// A notched bar of a few hundred elements pulled apart (`examples/notched_fracture`, where
/// the same bar at 2000 to 15 000 elements is the resolution study): the work done on it
/// balances what the softening law dissipated and what damping took, and its work of
/// fracture over the ligament is the fracture energy its bonds were given, to the
/// tolerance of a ligament a few elements wide.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "about a minute in a debug build: cargo test --release -p dem-solve --test softening"
)]
fn a_tiny_notched_bar_gives_back_its_fracture_energy() {
    let g = 200.0;
    let bar = bar::notched_bar(500, 2, g).unwrap();
    let f = bar::pull(&bar, 40.0, 0.4).unwrap();
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    // The load–displacement curve's work is the solver's external work.
    assert!(rel(f.work, f.external_work) < 1e-2, "{f:?}");
    // Work done = dissipated by the law + by damping + still held.
    let fracture = f.external_work - f.left - f.damped;
    assert!(rel(fracture, f.law_dissipation) < 1e-3, "{f:?}");
    let per_area = fracture / bar.ligament_area();
    assert!(
        rel(per_area, g) < 0.25,
        "work of fracture {per_area} J/m² for G_f = {g}"
    );
}

/// The softening step gives the same bits on one thread (the serial bond pass and its sweep)
/// and on two (the slot pass and the gather), through onsets, softening and breaks.
#[test]
fn softening_gives_the_same_bits_on_one_and_two_threads() {
    let bar = bar::notched_bar(300, 4, 200.0).unwrap();
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let (mut sim, _, _) = bar::pulled_bar(&bar, 400.0, 0.4).unwrap();
                sim.run_steps(3000).unwrap();
                let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
                (
                    sim.poses()
                        .iter()
                        .flat_map(|p| p.position.to_array())
                        .map(f64::to_bits)
                        .collect::<Vec<_>>(),
                    bits(sim.stiffness_factors()),
                    sim.fracture_dissipation().to_bits(),
                    sim.broken_bonds().len(),
                    sim.softening_bonds(),
                )
            })
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.3 > bar.notch.len() && one.4 > 0,
        "the scene breaks and softens bonds: {} broken, {} softening",
        one.3,
        one.4
    );
    assert!(one == two, "softening runs differ between 1 and 2 threads");
}

/// A checkpoint taken while bonds soften holds their state: a simulation set up the same
/// way and restored from it goes on to the same bits.
#[test]
fn a_restored_softening_run_goes_on_to_the_same_bits() {
    let bar = bar::notched_bar(300, 4, 200.0).unwrap();
    let (mut sim, _, _) = bar::pulled_bar(&bar, 400.0, 0.4).unwrap();
    sim.run_steps(1500).unwrap();
    assert!(sim.softening_bonds() > 0, "bonds soften at the checkpoint");
    let checkpoint = sim.checkpoint().unwrap();
    sim.run_steps(1500).unwrap();
    let (mut restored, _, _) = bar::pulled_bar(&bar, 400.0, 0.4).unwrap();
    restored.restore(&checkpoint).unwrap();
    restored.run_steps(1500).unwrap();
    let bits = |s: &ExplicitSim| {
        let mut v: Vec<u64> = s
            .poses()
            .iter()
            .flat_map(|p| p.position.to_array())
            .map(f64::to_bits)
            .collect();
        v.extend(s.stiffness_factors().into_iter().map(f64::to_bits));
        v.push(s.fracture_dissipation().to_bits());
        v
    };
    assert!(bits(&sim) == bits(&restored), "the restored run differs");
}
