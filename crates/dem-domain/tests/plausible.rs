//! `Sample::check_plausible` on samples this crate makes (which must pass: they are what
//! the limits describe) and on the same samples with one defect put in by hand.

use dem_domain::*;
use glam::DVec3;

fn bonded(container: ContainerShape) -> Sample {
    let mut s = pack(&PackingParams {
        n_elements: 500,
        seed: 9,
        container,
        ..Default::default()
    })
    .unwrap();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    s
}

fn defect(s: &Sample) -> SampleDefect {
    match s.check_plausible(&PlausibleLimits::default()) {
        Err(DomainError::Implausible(d)) => *d,
        other => panic!("expected a defect, got {other:?}"),
    }
}

#[test]
fn packed_and_bonded_samples_are_plausible() {
    for shape in [
        ContainerShape::cube(),
        ContainerShape::Cylinder {
            height_over_diameter: 2.0,
        },
        ContainerShape::periodic_cube(),
    ] {
        let s = bonded(shape);
        s.check_plausible(&PlausibleLimits::default())
            .unwrap_or_else(|e| panic!("{shape:?}: {e}"));
        // The limits have a margin over what the packing gives (the overlap by brute force).
        assert!(s.max_overlap_brute_force() < 0.1, "{shape:?}");
    }
}

#[test]
fn an_element_moved_far_away_is_named() {
    let mut s = bonded(ContainerShape::cube());
    // Moved 1000 m away: its bonds span the distance, and it lies outside the others.
    s.positions[17] += DVec3::new(1000.0, 0.0, 0.0);
    let d = defect(&s);
    assert!(
        matches!(d, SampleDefect::FarAway { element: 17, .. }),
        "{d:?}"
    );
    assert!(d.to_string().contains("element 17"), "{d}");
}

#[test]
fn a_bond_between_distant_elements_is_refused() {
    let mut s = bonded(ContainerShape::cube());
    // Bond the two elements farthest apart along x: both inside the sample, far apart.
    let by_x = |k: &usize| s.positions[*k].x;
    let a = (0..s.len())
        .min_by(|p, q| by_x(p).total_cmp(&by_x(q)))
        .unwrap();
    let b = (0..s.len())
        .max_by(|p, q| by_x(p).total_cmp(&by_x(q)))
        .unwrap();
    s.bonds.push(Bond::new(a as u32, b as u32));
    let d = defect(&s);
    let SampleDefect::BondTooLong { factor, .. } = d else {
        panic!("{d:?}");
    };
    let expected = (s.positions[a] - s.positions[b]).length() / (s.radii[a] + s.radii[b]);
    assert!((factor - expected).abs() <= 1e-12 * expected);
}

#[test]
fn two_elements_on_top_of_each_other_are_refused() {
    let mut s = bonded(ContainerShape::periodic_cube());
    // Element 1, unbonded, put at element 0's centre: d = 0, so the overlap is
    // (R_0 + R_1) / min(R_0, R_1) ≥ 2.
    s.bonds.retain(|b| b.i != 1 && b.j != 1);
    s.positions[1] = s.positions[0];
    let d = defect(&s);
    let SampleDefect::Overlap { i, j, overlap, .. } = d else {
        panic!("{d:?}");
    };
    assert_eq!((i, j), (0, 1));
    let expected = (s.radii[0] + s.radii[1]) / s.radii[0].min(s.radii[1]);
    assert!((overlap - expected).abs() <= 1e-12 * expected);
}

#[test]
fn non_finite_or_zero_sizes_are_refused() {
    let mut s = bonded(ContainerShape::cube());
    s.radii[3] = 0.0;
    assert!(matches!(
        defect(&s),
        SampleDefect::BadElement { element: 3, .. }
    ));
    let mut s = bonded(ContainerShape::cube());
    s.positions[4].y = f64::NAN;
    assert!(matches!(
        defect(&s),
        SampleDefect::BadElement { element: 4, .. }
    ));
}
