//! Inclusion placement.

use std::sync::OnceLock;

use dem_domain::*;

const R: f64 = 0.5e-3;

fn packed() -> &'static Sample {
    static S: OnceLock<Sample> = OnceLock::new();
    S.get_or_init(|| {
        pack(&PackingParams {
            n_elements: 25_000,
            mean_radius_m: R,
            seed: 4,
            ..Default::default()
        })
        .unwrap()
    })
}

#[test]
fn fractions_15_30_45_percent() {
    for f in [0.15, 0.30, 0.45] {
        let mut s = packed().clone();
        let d = 16.0 * R; // 8 element diameters
        let rep = place_inclusions(
            &mut s,
            &InclusionParams {
                diameter_m: d,
                volume_fraction: f,
                seed: 1,
                ..Default::default()
            },
        )
        .unwrap();
        // Independent measure of the element volume fraction, from the inclusion list.
        let inside = |p: glam::DVec3| s.inclusions.iter().any(|c| p.distance(c.center) < c.radius);
        let (mut num, mut den) = (0.0, 0.0);
        for (k, (p, r)) in s.positions.iter().zip(&s.radii).enumerate() {
            let v = r * r * r;
            den += v;
            assert_eq!(s.phases[k] == 1, inside(*p), "phase of element {k}");
            if inside(*p) {
                num += v;
            }
        }
        let frac = num / den;
        assert!(
            (frac - f).abs() <= 0.015,
            "target {f}: element fraction {frac}"
        );
        assert!((rep.achieved_fraction - frac).abs() < 1e-12);
        assert!((10..=60).contains(&s.inclusions.len()));
        // Non-overlapping and fully inside the container.
        for (a, ia) in s.inclusions.iter().enumerate() {
            approx::assert_relative_eq!(ia.radius, 0.5 * d);
            assert!(s.container.wall_distance(ia.center) >= ia.radius);
            for ib in &s.inclusions[a + 1..] {
                assert!(ia.center.distance(ib.center) >= ia.radius + ib.radius);
            }
        }
        // Bond classes follow the phases, and a bond between two different inclusions (found
        // here by brute force: the inclusion whose sphere holds the centre) is a bridge.
        bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
        let holder = |e: usize| {
            s.inclusions
                .iter()
                .position(|inc| s.positions[e].distance(inc.center) <= inc.radius)
        };
        let mut bridges = 0;
        for b in 0..s.bonds.len() {
            let (i, j) = (s.bonds[b].i as usize, s.bonds[b].j as usize);
            let expect = match (s.phases[i], s.phases[j]) {
                (0, 0) => BondClass::Matrix,
                (1, 1) if holder(i) == holder(j) => BondClass::Inclusion,
                (1, 1) => {
                    bridges += 1;
                    BondClass::Interface
                }
                _ => BondClass::Interface,
            };
            assert_eq!(s.bond_class(b), expect);
            assert_eq!(
                s.is_bridge(b),
                expect == BondClass::Interface && s.phases[i] == s.phases[j]
            );
        }
        if f >= 0.45 {
            assert!(bridges > 0, "inclusions this crowded touch somewhere");
        }
    }
}

#[test]
fn cut_boundary_keeps_centres_inside() {
    let mut s = packed().clone();
    place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 16.0 * R,
            volume_fraction: 0.45,
            boundary: InclusionBoundary::CutBoundary,
            ..Default::default()
        },
    )
    .unwrap();
    assert!((s.phase_volume_fraction(1) - 0.45).abs() <= 0.015);
    for c in &s.inclusions {
        assert!(s.container.wall_distance(c.center) >= 0.0);
    }
}

#[test]
fn inclusions_in_a_cylinder() {
    let mut s = pack(&PackingParams {
        n_elements: 6000,
        mean_radius_m: R,
        container: ContainerShape::Cylinder {
            height_over_diameter: 1.5,
        },
        seed: 12,
        ..Default::default()
    })
    .unwrap();
    let rep = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 10.0 * R,
            volume_fraction: 0.30,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        (s.phase_volume_fraction(1) - 0.30).abs() <= 0.015,
        "{rep:?}"
    );
    let Container::Cylinder {
        base_center,
        radius,
        height,
    } = s.container
    else {
        panic!("cylinder expected")
    };
    for (a, ia) in s.inclusions.iter().enumerate() {
        let d = ia.center - base_center;
        assert!(d.truncate().length() + ia.radius <= radius);
        assert!(d.z >= ia.radius && d.z + ia.radius <= height);
        for ib in &s.inclusions[a + 1..] {
            assert!(ia.center.distance(ib.center) >= 2.0 * ia.radius);
        }
    }
}
