//! Element sets and descriptors on known geometry.

use dem_domain::*;
use glam::DVec3;

#[test]
fn cuboid_face_sets() {
    let s = pack(&PackingParams {
        n_elements: 2000,
        seed: 8,
        ..Default::default()
    })
    .unwrap();
    let Container::Cuboid { min, max } = s.container else {
        panic!()
    };
    let d = 2.0 * s.radii.iter().sum::<f64>() / s.len() as f64;
    let check = |name: &str, f: &dyn Fn(DVec3) -> bool| {
        let set = s.named_set(name).unwrap();
        let expect: Vec<u32> = (0..s.len() as u32)
            .filter(|&i| f(s.positions[i as usize]))
            .collect();
        assert_eq!(set, expect, "{name}");
        assert!(
            !set.is_empty() && set.len() < s.len() / 3,
            "{name}: {}",
            set.len()
        );
    };
    check("x_min", &|p| p.x - min.x <= d);
    check("x_max", &|p| max.x - p.x <= d);
    check("y_min", &|p| p.y - min.y <= d);
    check("y_max", &|p| max.y - p.y <= d);
    check("z_min", &|p| p.z - min.z <= d);
    check("z_max", &|p| max.z - p.z <= d);
    assert_eq!(s.named_set("bottom").unwrap(), s.face_set(Face::ZMin));
    assert_eq!(s.named_set("all").unwrap().len(), s.len());
}

#[test]
fn cylinder_face_sets() {
    let s = pack(&PackingParams {
        n_elements: 2000,
        container: ContainerShape::Cylinder {
            height_over_diameter: 2.0,
        },
        ..Default::default()
    })
    .unwrap();
    let Container::Cylinder {
        base_center: c,
        radius,
        height,
    } = s.container
    else {
        panic!()
    };
    let d = 2.0 * s.mean_radius();
    let lateral = s.face_set(Face::Lateral);
    let expect: Vec<u32> = (0..s.len() as u32)
        .filter(|&i| {
            let p = s.positions[i as usize] - c;
            radius - p.truncate().length() <= d
        })
        .collect();
    assert_eq!(lateral, expect);
    let top = s.face_set(Face::Top);
    assert!(
        top.iter()
            .all(|&i| c.z + height - s.positions[i as usize].z <= d)
    );
    assert!(!top.is_empty());
}

#[test]
fn descriptors_on_a_hand_made_sample() {
    // Four elements: a tetrahedron-like star, radii 1 and 2, two phases.
    let mut s = Sample::new(
        vec![DVec3::ZERO, DVec3::X * 2.0, DVec3::Y * 2.0, DVec3::Z * 3.0],
        vec![1.0, 1.0, 1.0, 2.0],
        Container::Cuboid {
            min: DVec3::splat(-1.0),
            max: DVec3::splat(5.0),
        },
    );
    s.phases = vec![0, 0, 1, 1];
    s.bonds = vec![
        Bond::new(0, 1),
        Bond::new(0, 2),
        Bond::new(0, 3),
        Bond::new(3, 2),
    ];
    s.bonds.sort();
    assert_eq!(s.coordination_number(), 2.0);
    assert_eq!(s.coordination_histogram(), vec![0, 1, 2, 1]);
    assert_eq!(s.phase_volume_fraction(1), 9.0 / 11.0);
    let classes: Vec<BondClass> = (0..4).map(|b| s.bond_class(b)).collect();
    assert_eq!(
        classes,
        vec![
            BondClass::Matrix,
            BondClass::Interface,
            BondClass::Interface,
            BondClass::Inclusion
        ]
    );
    let (lo, hi) = s.bounding_box();
    assert_eq!(lo, DVec3::new(-2.0, -2.0, -1.0));
    assert_eq!(hi, DVec3::new(3.0, 3.0, 5.0));
    // Bonds along x, y, z and one from element 2 to 3: (0, -2, 3)/√13.
    let f = s.fabric_tensor();
    let h = 13.0_f64.sqrt();
    let n = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -2.0 / h, 3.0 / h],
    ];
    for a in 0..3 {
        for c in 0..3 {
            let e: f64 = n.iter().map(|v| v[a] * v[c]).sum::<f64>() / 4.0;
            approx::assert_abs_diff_eq!(f[a][c], e, epsilon = 1e-15);
        }
    }
    let empty = Sample::new(vec![], vec![], s.container);
    assert!(empty.is_empty());
    assert_eq!(empty.coordination_number(), 0.0);
    assert_eq!(empty.fabric_tensor(), [[0.0; 3]; 3]);
}
