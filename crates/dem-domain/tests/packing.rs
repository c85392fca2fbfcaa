//! Packing quality: overlaps, density, containment, determinism.

use dem_domain::*;
use glam::DVec3;

fn params(n: usize, container: ContainerShape, seed: u64) -> PackingParams {
    PackingParams {
        n_elements: n,
        container,
        seed,
        ..Default::default()
    }
}

fn cylinder() -> ContainerShape {
    ContainerShape::Cylinder {
        height_over_diameter: 2.0,
    }
}

/// Independent brute-force check: every pair, against the smaller radius.
fn assert_no_overlap(s: &Sample) {
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let d = s.positions[i].distance(s.positions[j]);
            let ov = s.radii[i] + s.radii[j] - d;
            let rmin = s.radii[i].min(s.radii[j]);
            assert!(
                ov <= 1e-3 * rmin,
                "pair {i}-{j} overlaps by {} R",
                ov / rmin
            );
        }
    }
}

fn assert_inside(s: &Sample) {
    for (p, r) in s.positions.iter().zip(&s.radii) {
        assert!(
            s.container.wall_distance(*p) >= r * (1.0 - 1e-3),
            "sphere at {p} crosses the wall"
        );
    }
}

#[test]
fn no_overlaps_small_samples() {
    for (k, shape) in [ContainerShape::cube(), cylinder()].into_iter().enumerate() {
        for dist in [
            RadiusDistribution::default(),
            RadiusDistribution::Monodisperse,
        ] {
            let mut p = params(1500, shape, 11 + k as u64);
            p.radius_distribution = dist;
            let s = pack(&p).unwrap();
            assert_eq!(s.len(), 1500);
            assert_no_overlap(&s);
            assert_inside(&s);
        }
    }
}

#[test]
fn radii_follow_distribution_and_mean() {
    let s = pack(&params(3000, ContainerShape::cube(), 3)).unwrap();
    let mean = s.radii.iter().sum::<f64>() / s.len() as f64;
    assert!(
        (mean - 0.5e-3).abs() < 1e-12 * 0.5e-3 * 1e3,
        "mean radius {mean}"
    );
    let lo = s.radii.iter().copied().fold(f64::INFINITY, f64::min) / mean;
    let hi = s.radii.iter().copied().fold(0.0, f64::max) / mean;
    // Uniform in [0.75, 1.25] x mean, up to the few-per-mille clean-up and sampling noise.
    assert!(lo > 0.74 && lo < 0.76, "min radius ratio {lo}");
    assert!(hi > 1.24 && hi < 1.26, "max radius ratio {hi}");
}

#[test]
fn dense_cube_and_cylinder_at_5000() {
    for shape in [ContainerShape::cube(), cylinder()] {
        let s = pack(&params(5000, shape, 1)).unwrap();
        // Independent recomputation of the packing fraction over the container volume.
        let v: f64 = s
            .radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum();
        let vc = match s.container {
            Container::Cuboid { min, max } => {
                let e = max - min;
                e.x * e.y * e.z
            }
            Container::Cylinder { radius, height, .. } => {
                std::f64::consts::PI * radius * radius * height
            }
            Container::Periodic(_) => unreachable!("not packed in a periodic cell"),
        };
        let phi = v / vc;
        assert!(phi >= 0.60, "{shape:?}: packing fraction {phi}");
        assert_inside(&s);
    }
}

#[test]
fn given_container_is_kept() {
    let c = Container::Cuboid {
        min: DVec3::new(-1e-2, 0.0, 0.0),
        max: DVec3::new(1e-2, 1e-2, 2e-2),
    };
    let s = pack(&params(2000, ContainerShape::Given(c), 5)).unwrap();
    assert_eq!(s.container, c);
    assert_inside(&s);
    assert!(s.packing_fraction() > 0.58);
}

fn build(seed: u64) -> Sample {
    // 5000 elements: several fixed chunks of work, so the 2-thread run really splits.
    let mut s = pack(&params(5000, ContainerShape::cube(), seed)).unwrap();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 8.0 * 0.5e-3,
            volume_fraction: 0.3,
            seed,
            ..Default::default()
        },
    )
    .unwrap();
    s
}

#[test]
fn same_seed_same_sample_on_1_and_2_threads() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let a = one.install(|| build(42));
    let b = two.install(|| build(42));
    // Bit-identical: compare the bit patterns, not approximately.
    let bits = |s: &Sample| -> Vec<u64> {
        s.positions
            .iter()
            .flat_map(|p| p.to_array())
            .chain(s.radii.iter().copied())
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.bonds, b.bonds);
    assert_eq!(a.phases, b.phases);
    assert_eq!(a, b);
    let c = two.install(|| build(43));
    assert_ne!(
        bits(&a),
        bits(&c),
        "a different seed gives a different sample"
    );
}
