//! Periodic cells: minimum-image geometry, packing, bonding across the faces and wrapped
//! inclusions, each checked against a brute-force search over the 27 nearest images (which
//! does not use the minimum-image formula under test).

use dem_domain::*;
use glam::DVec3;

/// All 27 image offsets `s ∈ {−1, 0, 1}³`.
fn images() -> impl Iterator<Item = [i8; 3]> {
    (-1..=1).flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| [x, y, z])))
}

fn offset(l: DVec3, s: [i8; 3]) -> DVec3 {
    DVec3::new(s[0] as f64, s[1] as f64, s[2] as f64) * l
}

/// The nearest image of `b` seen from `a` by trying all 27: (distance, shift).
fn nearest_image(l: DVec3, a: DVec3, b: DVec3) -> (f64, [i8; 3]) {
    images()
        .map(|s| ((b + offset(l, s) - a).length(), s))
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .unwrap()
}

fn periodic_sample(n: usize, seed: u64) -> Sample {
    pack(&PackingParams {
        n_elements: n,
        container: ContainerShape::periodic_cube(),
        seed,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn cell_geometry() {
    let cell = PeriodicCell::new(DVec3::new(2.0, 3.0, 5.0)).unwrap();
    let l = cell.lengths();
    assert_eq!(cell.volume(), 30.0);
    for &p in &[
        DVec3::new(-0.1, 7.2, 12.4),
        DVec3::new(1.999_999_999, -3.0, 0.0),
        DVec3::new(-1e-300, 3.0, -5.0),
    ] {
        let w = cell.wrap(p);
        for a in 0..3 {
            assert!(w[a] >= 0.0 && w[a] < l[a], "{p} wraps to {w}");
            // Same point modulo L.
            let k = (p[a] - w[a]) / l[a];
            assert!((k - k.round()).abs() < 1e-9, "{p} wraps to {w}");
        }
    }
    let a = DVec3::new(0.1, 0.2, 0.3);
    let b = DVec3::new(1.9, 2.9, 4.9);
    let (dist, s) = nearest_image(l, a, b);
    assert_eq!(cell.image_shift(a, b), s);
    assert!((cell.separation(a, b).length() - dist).abs() < 1e-12);
    assert!((b + cell.offset(s) - a - cell.separation(a, b)).length() < 1e-12);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            PeriodicCell::new(DVec3::new(1.0, bad, 1.0)),
            Err(DomainError::InvalidParameter { .. })
        ));
    }
    assert!(cell.check_reach(0.99).is_ok());
    assert!(matches!(
        cell.check_reach(1.0),
        Err(DomainError::PeriodicCellTooSmall { .. })
    ));
}

#[test]
fn bond_with_shift_is_canonical() {
    let b = Bond::with_shift(5, 2, [1, 0, -1]);
    assert_eq!((b.i, b.j, b.shift), (2, 5, [-1, 0, 1]));
    assert_eq!(Bond::with_shift(2, 5, [-1, 0, 1]), b);
    assert_eq!(Bond::new(3, 1).shift, [0; 3]);
}

#[test]
fn periodic_packing_is_dense_and_overlap_free_through_the_faces() {
    let s = periodic_sample(600, 4);
    let cell = *s.periodic_cell().expect("a periodic sample");
    let l = cell.lengths();
    assert!(
        (s.packing_fraction()
            - s.radii.iter().map(|r| r.powi(3)).sum::<f64>() * 4.0 / 3.0 * std::f64::consts::PI
                / (l.x * l.y * l.z))
            .abs()
            < 1e-12
    );
    for p in &s.positions {
        for a in 0..3 {
            assert!(p[a] >= 0.0 && p[a] < l[a]);
        }
    }
    // Brute force over all 27 images: no pair overlaps through any face.
    let mut across = 0;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let (d, sh) = nearest_image(l, s.positions[i], s.positions[j]);
            let ov = s.radii[i] + s.radii[j] - d;
            assert!(
                ov <= 1e-3 * s.radii[i].min(s.radii[j]),
                "{i}-{j} overlap {ov}"
            );
            if ov > -1e-3 * s.radii[i] && sh != [0; 3] {
                across += 1;
            }
        }
    }
    // Contacts through the faces exist: the packing is jammed against its own images.
    assert!(across > 20, "only {across} contacts across the faces");
    // Without walls the whole cell packs like a bulk region (walled cubes: 0.61 at 5k).
    assert!(s.packing_fraction() > 0.625, "φ = {}", s.packing_fraction());
}

#[test]
fn periodic_packing_same_on_1_and_2_threads() {
    let build = || periodic_sample(3000, 9);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(build);
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(build);
    assert_eq!(one, two);
}

#[test]
fn bonds_across_faces_are_the_closest_pairs_of_all_images() {
    for aspect in [DVec3::ONE, DVec3::new(1.6, 1.0, 0.8)] {
        let s = pack(&PackingParams {
            n_elements: 400,
            container: ContainerShape::Periodic { aspect },
            seed: 2,
            ..Default::default()
        })
        .unwrap();
        let l = s.periodic_cell().unwrap().lengths();
        assert!((l.x / l.y - aspect.x / aspect.y).abs() < 1e-12);
        closest_pairs_across_faces(s);
    }
}

fn closest_pairs_across_faces(mut s: Sample) {
    let report = bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: 6.0,
            // The plain closest-pairs rule, without the rattler fix-up.
            low_coordination: LowCoordination::Keep,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(report.bonds_added, 0, "{report:?}");
    let l = s.periodic_cell().unwrap().lengths();
    // Brute force: the round(cn N / 2) shortest normalised distances over all images.
    let mut all: Vec<(f64, u32, u32, [i8; 3])> = vec![];
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let (d, sh) = nearest_image(l, s.positions[i], s.positions[j]);
            all.push((d / (s.radii[i] + s.radii[j]), i as u32, j as u32, sh));
        }
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let m = (6.0 * s.len() as f64 / 2.0).round() as usize;
    let mut expected: Vec<Bond> = all[..m]
        .iter()
        .map(|&(_, i, j, sh)| Bond::with_shift(i, j, sh))
        .collect();
    expected.sort();
    assert_eq!(s.bonds, expected);
    let crossing = s.bonds.iter().filter(|b| b.shift != [0; 3]).count();
    assert!(crossing > 50, "{crossing} bonds cross the faces");
    // Every bond is a near-contact: its length is the contact distance, to a few percent.
    for b in 0..s.bonds.len() {
        let g = s.bond_normalised_length(b);
        assert!((0.998..1.06).contains(&g), "bond {b}: {g}");
    }
    assert!(
        s.fabric_deviator_max() < 0.05,
        "{}",
        s.fabric_deviator_max()
    );
}

#[test]
fn no_boundary_layer_in_the_bond_network() {
    // In a walled cube the elements of the first layer have fewer bonds (cn 6 overall is
    // ~6.6 inside); in a periodic cell the elements next to the cell planes are bulk ones.
    let mut s = periodic_sample(2000, 5);
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    let deg = s.degrees();
    let band = 2.0 * s.mean_radius();
    let l = s.periodic_cell().unwrap().lengths();
    let near = |p: DVec3| (0..3).any(|a| p[a] < band || l[a] - p[a] < band);
    let (mut a, mut na, mut b, mut nb) = (0.0, 0.0, 0.0, 0.0);
    for (p, &d) in s.positions.iter().zip(&deg) {
        if near(*p) {
            a += d as f64;
            na += 1.0;
        } else {
            b += d as f64;
            nb += 1.0;
        }
    }
    let (near_cn, inner_cn) = (a / na, b / nb);
    assert!((near_cn - inner_cn).abs() < 0.15, "{near_cn} vs {inner_cn}");
}

#[test]
fn cell_too_small_for_the_reach_is_an_error() {
    assert!(matches!(
        pack(&PackingParams {
            n_elements: 10,
            container: ContainerShape::periodic_cube(),
            ..Default::default()
        }),
        Err(DomainError::InvalidCount { .. })
    ));
    let mut s = periodic_sample(100, 1);
    let r = bond_to_coordination(
        &mut s,
        &BondingParams {
            cutoff_factor: 3.0,
            ..Default::default()
        },
    );
    assert!(
        matches!(r, Err(DomainError::PeriodicCellTooSmall { .. })),
        "{r:?}"
    );
}

#[test]
fn inclusions_wrap_across_the_faces() {
    let mut s = periodic_sample(4000, 3);
    let l = s.periodic_cell().unwrap().lengths();
    let d = 0.3 * l.x;
    let rep = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: d,
            volume_fraction: 0.30,
            tolerance: 0.03,
            seed: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert!((rep.achieved_fraction - 0.30).abs() <= 0.03, "{rep:?}");
    let r = 0.5 * d;
    // No two inclusions overlap through any face; some are cut by the cell planes.
    let mut wrapped = 0;
    for (k, a) in s.inclusions.iter().enumerate() {
        for b in &s.inclusions[k + 1..] {
            assert!(nearest_image(l, a.center, b.center).0 >= 2.0 * r);
        }
        if (0..3).any(|ax| a.center[ax] < r || l[ax] - a.center[ax] < r) {
            wrapped += 1;
        }
    }
    assert!(wrapped > 0, "no inclusion crosses a face");
    // Membership by brute force over all images.
    for (p, &ph) in s.positions.iter().zip(&s.phases) {
        let inside = s
            .inclusions
            .iter()
            .any(|inc| nearest_image(l, *p, inc.center).0 < r);
        assert_eq!(inside, ph == 1);
    }
    // Too large to be told from its own image.
    assert!(matches!(
        place_inclusions(
            &mut s,
            &InclusionParams {
                diameter_m: 0.5 * l.x,
                ..Default::default()
            }
        ),
        Err(DomainError::InclusionTooLarge { .. })
    ));
}

#[test]
fn periodic_csv_round_trip_keeps_the_shifts() {
    let mut s = periodic_sample(300, 6);
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    let cell = *s.periodic_cell().unwrap();
    let (mut e, mut b) = (Vec::new(), Vec::new());
    write_csv(&s, &mut e, &mut b).unwrap();
    let back = read_csv_periodic(&e[..], &b[..], cell).unwrap();
    assert_eq!(back.positions, s.positions);
    assert_eq!(back.bonds, s.bonds);
    assert_eq!(back.container, s.container);
    // Without the cell the shifts would join the wrong images: refused.
    assert!(matches!(
        read_csv(&e[..], &b[..]),
        Err(DomainError::Csv { .. })
    ));
}
