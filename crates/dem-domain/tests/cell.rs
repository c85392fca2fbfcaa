//! Cell-list pairs equal brute-force pairs.

use dem_domain::*;
use glam::DVec3;
use proptest::prelude::*;

fn brute(p: &[DVec3], r: &[f64], c: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let reach = c * (r[i] + r[j]);
            if p[i].distance_squared(p[j]) <= reach * reach {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn pairs_match_brute_force(
        pts in prop::collection::vec(
            ((-10.0f64..10.0, -10.0f64..10.0, -3.0f64..3.0), 0.05f64..1.0), 0..300),
        c in 0.5f64..2.5,
    ) {
        let p: Vec<DVec3> = pts.iter().map(|((x, y, z), _)| DVec3::new(*x, *y, *z)).collect();
        let r: Vec<f64> = pts.iter().map(|(_, r)| *r).collect();
        prop_assert_eq!(neighbour_pairs(&p, &r, c), brute(&p, &r, c));
    }

    #[test]
    fn candidates_cover_the_cell_size(
        pts in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0), 1..200),
        q in (-6.0f64..6.0, -6.0f64..6.0, -6.0f64..6.0),
        h in 0.1f64..3.0,
    ) {
        let p: Vec<DVec3> = pts.iter().map(|(x, y, z)| DVec3::new(*x, *y, *z)).collect();
        let cl = CellList::build(&p, h);
        let q = DVec3::new(q.0, q.1, q.2);
        let mut seen = vec![0u32; p.len()];
        cl.for_each_candidate(q, |j| seen[j as usize] += 1);
        for (j, pj) in p.iter().enumerate() {
            prop_assert!(seen[j] <= 1, "visited twice");
            if pj.distance(q) <= cl.cell_size() {
                prop_assert_eq!(seen[j], 1, "point {} within the cell size missed", j);
            }
        }
        let reach = 0.7 * h;
        let mut within = Vec::new();
        cl.for_each_within(&p, q, reach, |j, d2| {
            assert!((d2 - p[j as usize].distance_squared(q)).abs() < 1e-12);
            within.push(j);
        });
        within.sort_unstable();
        let expect: Vec<u32> =
            (0..p.len() as u32).filter(|&j| p[j as usize].distance(q) <= reach).collect();
        prop_assert_eq!(within, expect);
        // Every point is binned exactly once.
        let mut order = cl.order().to_vec();
        order.sort_unstable();
        prop_assert_eq!(order, (0..p.len() as u32).collect::<Vec<_>>());
    }
}

#[test]
fn coincident_and_single_points() {
    let p = vec![DVec3::ONE; 4];
    let r = vec![0.5; 4];
    assert_eq!(neighbour_pairs(&p, &r, 1.0).len(), 6);
    assert!(neighbour_pairs(&p[..1], &r[..1], 1.0).is_empty());
    assert!(neighbour_pairs(&[], &[], 1.0).is_empty());
}
