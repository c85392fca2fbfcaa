//! The regularised softening law against its own definition, integrated by hand: the work
//! done on a real bond pulled to full failure is the fracture energy asked for, whatever the
//! bond's length, and the saw teeth release the same energy for any number of teeth.

use dem_beam::softening::released_energy;
use dem_beam::{BeamError, Softening};

use super::*;

/// The work done on `bond` pulled apart along its axis until it carries nothing, with its
/// force the intact one times φ(ρ_max) (ρ from the bond's own failure stress over `strength`),
/// by the trapezoidal rule over `steps` increments; and the bond's section.
fn work_to_failure(
    bond: &BeamBond,
    poses: [ElementPose; 2],
    law: &Softening,
    strength: f64,
) -> (f64, f64) {
    let axis = poses[1].position - poses[0].position;
    let length = axis.length();
    let at = |delta: f64| {
        let mut moved = poses;
        moved[1].position += axis / length * delta;
        let load = bond.load(moved, 0.0);
        let ratio = bond.failure_stress(&load, FailureCriterion::MaxNormalStress)[0] / strength;
        (load.axial_force, ratio)
    };
    // The elongation at which the ratio reaches ρ_u, with a margin past it.
    let (_, unit) = at(1e-9 * length);
    let end = 1.05 * law.ultimate_ratio() / unit * 1e-9 * length;
    let steps = 200_000;
    let (mut work, mut peak, mut last) = (0.0, 0.0f64, 0.0);
    for k in 1..=steps {
        let delta = end * k as f64 / steps as f64;
        let (force, ratio) = at(delta);
        peak = peak.max(ratio);
        let softened = law.stiffness_factor(peak) * force;
        work += 0.5 * (last + softened) * end / steps as f64;
        last = softened;
    }
    (work, bond.sections[0].area)
}

#[test]
fn a_bond_pulled_to_failure_dissipates_its_fracture_energy_at_any_length() {
    let m = BeamMaterial::elastic(E, 0.5);
    let (strength, g) = (50e6, 8.0);
    for radius in [R, 0.5 * R, 0.25 * R] {
        let (bond, poses, _) = oriented_bond([&m, &m], [radius, radius]);
        let length = (poses[1].position - poses[0].position).length();
        let law = Softening::regularised(g, strength, E, length).unwrap();
        assert_rel(
            law.ultimate_ratio(),
            2.0 * g * E / (strength * strength * length),
            1e-12,
            "ρ_u = 2gE/(σ_f² L)",
        );
        let (work, section) = work_to_failure(&bond, poses, &law, strength);
        assert_rel(work / section, g, 1e-4, "work per unit section, J/m²");
    }
}

#[test]
fn the_secant_factor_is_one_then_falls_to_zero_along_the_line() {
    let law = Softening::new(5.0).unwrap();
    assert_eq!(law.stiffness_factor(0.3), 1.0);
    assert_eq!(law.stiffness_factor(1.0), 1.0);
    assert_eq!(law.stiffness_factor(5.0), 0.0);
    assert_eq!(law.stiffness_factor(7.0), 0.0);
    let mut last = 1.0;
    for k in 1..400 {
        let rho = 1.0 + 4.0 * k as f64 / 400.0;
        let phi = law.stiffness_factor(rho);
        assert!(phi < last, "φ falls: {phi} at ρ = {rho}");
        // Its stress, φ ρ, is on the line from (1, 1) to (ρ_u, 0).
        assert_rel(
            phi * rho,
            1.0 - (rho - 1.0) / 4.0,
            1e-12,
            "stress on the softening line",
        );
        last = phi;
    }
}

#[test]
fn saw_teeth_release_the_energy_of_the_line_for_any_count() {
    for u in [1.5, 4.0, 30.0] {
        let law = Softening::new(u).unwrap();
        for n in [2, 3, 5, 10, 40, 160] {
            let teeth = law.saw_teeth(n).unwrap();
            assert_eq!(teeth.len(), n);
            assert_eq!(teeth[0].strength_ratio, 1.0);
            assert_rel(
                released_energy(&teeth),
                law.dissipated(),
                1e-12,
                "released energy ½ρ_u",
            );
            for w in teeth.windows(2) {
                assert!(w[1].stiffness_factor < w[0].stiffness_factor);
                assert!(w[1].strength_ratio < w[0].strength_ratio);
            }
        }
        // The line the teeth are placed on ends past ρ_u (teeth release less than the line
        // they sit on) and closes on it like 1/N: quadrupling the teeth cuts the gap by ~4.
        let placed_end = |n: usize| {
            let last = law.saw_teeth(n).unwrap()[n - 1];
            let rho = last.strength_ratio / last.stiffness_factor;
            (rho - last.strength_ratio) / (1.0 - last.strength_ratio)
        };
        let gaps: Vec<f64> = [10, 40, 160]
            .iter()
            .map(|&n| placed_end(n) / u - 1.0)
            .collect();
        assert!(gaps[0] > 0.0, "{u}: {gaps:?}");
        for w in gaps.windows(2) {
            assert!(w[1] < w[0] / 3.5, "{u}: {gaps:?}");
        }
    }
}

#[test]
fn a_bond_too_long_to_soften_and_bad_values_are_refused() {
    let (g, s) = (8.0, 50e6);
    let longest = 2.0 * E * g / (s * s);
    assert!(matches!(
        Softening::regularised(g, s, E, 1.01 * longest),
        Err(BeamError::SnapBack { .. })
    ));
    assert!(Softening::regularised(g, s, E, 0.99 * longest).is_ok());
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(Softening::regularised(bad, s, E, 1e-4).is_err());
        assert!(Softening::regularised(g, bad, E, 1e-4).is_err());
    }
    assert!(Softening::new(1.0).is_err());
    assert!(Softening::new(2.0).unwrap().saw_teeth(1).is_err());
}
