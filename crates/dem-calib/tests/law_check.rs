//! `CalibrationLaw::check` against laws whose defects are known by construction: a law
//! fitted to a synthetic sweep of a physical material passes, and each edit that makes it
//! unusable is refused with the coefficient or the point named.

use dem_calib::{CalibError, CalibrationLaw, CalibrationPoint, LawDefect, Provenance, calibrate};

/// A law fitted to a sweep whose ν_M falls and E_M/E_m grows with r_m at every cn.
fn physical_law() -> CalibrationLaw {
    let mut points = vec![];
    for i in 0..16 {
        let cn = 5.5 + 0.5 * i as f64;
        for r in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let nu = 0.25 - 0.1 * r * (1.0 + 0.05 * (cn - 7.0)).tanh() - 0.01 * r * r * r;
            let ratio = 0.01 * cn * r * r + 0.002 * r;
            for em in [500e9, 1500e9] {
                points.push(CalibrationPoint {
                    cn,
                    micro_young_modulus: em,
                    radius_ratio: r,
                    young_modulus: em * ratio,
                    poisson_ratio: nu,
                    sample: 0,
                });
            }
        }
    }
    calibrate(&points, Provenance::default()).unwrap().0
}

fn defect(law: &CalibrationLaw) -> LawDefect {
    match law.check() {
        Err(CalibError::Law(d)) => d,
        other => panic!("expected a law defect, got {other:?}"),
    }
}

#[test]
fn a_law_of_a_physical_sweep_passes() {
    physical_law().check().unwrap();
}

#[test]
fn a_non_finite_coefficient_is_named() {
    let mut law = physical_law();
    law.g2[1][3] = f64::NAN;
    let d = defect(&law);
    assert!(matches!(
        d,
        LawDefect::NonFiniteCoefficient {
            family: "g2",
            row: "b",
            column: 3,
            ..
        }
    ));
    assert!(d.to_string().contains("g2 row b"), "{d}");
    law.g2[1][3] = 0.0;
    law.g1[0][0] = f64::INFINITY;
    assert!(matches!(
        defect(&law),
        LawDefect::NonFiniteCoefficient {
            family: "g1",
            row: "a",
            column: 0,
            ..
        }
    ));
}

#[test]
fn ranges_must_be_finite_positive_and_ordered() {
    for (cn, r) in [
        ([9.0, 5.5], [0.2, 1.0]),
        ([5.5, 9.0], [1.0, 0.2]),
        ([5.5, f64::NAN], [0.2, 1.0]),
        ([5.5, 9.0], [0.0, 1.0]),
    ] {
        let mut law = physical_law();
        law.cn_range = cn;
        law.radius_ratio_range = r;
        assert!(
            matches!(defect(&law), LawDefect::BadRange { .. }),
            "{cn:?} {r:?}"
        );
    }
}

#[test]
fn a_stiffness_that_is_negative_or_falls_with_the_beam_is_refused() {
    // E_M/E_m = a2 + b2 r + …: lowering a2 by far more than the ratio makes it negative.
    let mut law = physical_law();
    law.g2[0][0] -= 1.0;
    assert!(matches!(
        defect(&law),
        LawDefect::StiffnessNotPositive { .. }
    ));
    // A large positive a2 with b2 made strongly negative: positive but falling in r.
    let mut law = physical_law();
    law.g2[0][0] += 1.0;
    law.g2[1][0] -= 0.5;
    let d = defect(&law);
    let LawDefect::StiffnessFallsWithRadius {
        ratios,
        radius_ratios,
        ..
    } = d
    else {
        panic!("{d:?}");
    };
    assert!(ratios[1] < ratios[0] && radius_ratios[1] > radius_ratios[0]);
}

#[test]
fn a_poisson_ratio_out_of_range_is_refused() {
    let mut law = physical_law();
    // a1 = A + B tanh(…): raising A by 1 lifts ν_M by 1 everywhere.
    law.g1[0][0] += 1.0;
    let d = defect(&law);
    let LawDefect::PoissonRatioOutOfRange { poisson_ratio, .. } = d else {
        panic!("{d:?}");
    };
    assert!(poisson_ratio >= 0.5);
}
