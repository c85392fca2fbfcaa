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
