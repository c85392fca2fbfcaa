//! Every bad input gives its typed error.

use dem_domain::*;

fn sample() -> Sample {
    pack(&PackingParams {
        n_elements: 300,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn bad_packing_inputs() {
    let p = |f: fn(&mut PackingParams)| {
        let mut p = PackingParams::default();
        f(&mut p);
        pack(&p).unwrap_err()
    };
    assert!(matches!(
        p(|p| p.n_elements = 0),
        DomainError::InvalidCount {
            name: "n_elements",
            ..
        }
    ));
    assert!(matches!(
        p(|p| p.mean_radius_m = 0.0),
        DomainError::InvalidParameter {
            name: "mean_radius_m",
            ..
        }
    ));
    assert!(matches!(
        p(|p| p.mean_radius_m = -1e-3),
        DomainError::InvalidParameter { .. }
    ));
    assert!(matches!(
        p(|p| p.mean_radius_m = f64::NAN),
        DomainError::InvalidParameter { .. }
    ));
    assert!(matches!(
        p(|p| p.radius_distribution = RadiusDistribution::Uniform { max_over_min: 0.5 }),
        DomainError::InvalidParameter { .. }
    ));
    assert!(matches!(
        p(|p| p.container = ContainerShape::Cylinder {
            height_over_diameter: -2.0
        }),
        DomainError::InvalidParameter { .. }
    ));
    assert!(matches!(
        p(
            |p| p.container = ContainerShape::Given(Container::Cylinder {
                base_center: glam::DVec3::ZERO,
                radius: 0.0,
                height: 1.0
            })
        ),
        DomainError::InvalidParameter { .. }
    ));
}

#[test]
fn bad_coordination_targets() {
    let mut s = sample();
    for cn in [2.0, 40.0, f64::NAN, -6.0] {
        let e = bond_to_coordination(
            &mut s,
            &BondingParams {
                target_cn: cn,
                ..Default::default()
            },
        )
        .unwrap_err();
        match e {
            DomainError::CoordinationOutOfRange { min, max, .. } => {
                assert_eq!((min, max), (MIN_CN, MAX_CN));
                assert!(e.to_string().contains("[3, 20]"), "{e}");
            }
            other => panic!("cn {cn}: {other:?}"),
        }
    }
    // Reachable range but a cutoff too small to find the candidates.
    let e = bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: 12.0,
            cutoff_factor: 1.0,
            max_cutoff_factor: 1.05,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, DomainError::CoordinationUnreachable { .. }),
        "{e:?}"
    );
    // Too few elements.
    let mut tiny = pack(&PackingParams {
        n_elements: 3,
        ..Default::default()
    })
    .unwrap();
    let e = bond_to_coordination(&mut tiny, &BondingParams::default()).unwrap_err();
    assert!(matches!(e, DomainError::InvalidCount { .. }));
}

#[test]
fn bad_inclusions() {
    let mut s = sample();
    let side = s.container.min_extent();
    let e = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 1.5 * side,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, DomainError::InclusionTooLarge { .. }), "{e:?}");
    for d in [0.0, -1e-3] {
        let e = place_inclusions(
            &mut s,
            &InclusionParams {
                diameter_m: d,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(matches!(
            e,
            DomainError::InvalidParameter {
                name: "diameter_m",
                ..
            }
        ));
    }
    // Above what equal spheres can reach at all.
    let e = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 0.3 * side,
            volume_fraction: 0.7,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, DomainError::FractionUnreachable { .. }),
        "{e:?}"
    );
    // Reachable in bulk, not with big spheres that must stay inside: 55 % of spheres of
    // 0.45 side (at most 8 fit in the cube: 38 %).
    let e = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 0.45 * side,
            volume_fraction: 0.55,
            ..Default::default()
        },
    )
    .unwrap_err();
    match &e {
        DomainError::FractionUnreachable { limit, .. } => {
            assert!(*limit < 0.55, "{e}");
            assert!(e.to_string().contains("achievable limit"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        place_inclusions(
            &mut s,
            &InclusionParams {
                volume_fraction: -0.1,
                ..Default::default()
            }
        ),
        Err(DomainError::InvalidParameter { .. })
    ));
}

#[test]
fn unknown_set_lists_valid_names() {
    let s = sample();
    let e = s.named_set("xmin").unwrap_err();
    let msg = e.to_string();
    for n in SET_NAMES {
        assert!(msg.contains(n), "{msg}");
    }
    assert!(matches!(e, DomainError::UnknownSet { .. }));
}
