//! Bonding to a target coordination number.

use std::sync::OnceLock;

use dem_domain::*;

fn packed() -> &'static Sample {
    static S: OnceLock<Sample> = OnceLock::new();
    S.get_or_init(|| {
        pack(&PackingParams {
            n_elements: 5000,
            seed: 9,
            ..Default::default()
        })
        .unwrap()
    })
}

fn degrees(s: &Sample) -> Vec<usize> {
    let mut d = vec![0; s.len()];
    for b in &s.bonds {
        d[b.i as usize] += 1;
        d[b.j as usize] += 1;
    }
    d
}

fn assert_canonical(s: &Sample) {
    for w in s.bonds.windows(2) {
        assert!(w[0] < w[1], "bonds sorted and unique");
    }
    for b in &s.bonds {
        assert!(b.i < b.j && (b.j as usize) < s.len());
    }
}

#[test]
fn cn_on_target_and_at_least_three_bonds() {
    for cn in [5.5, 6.0, 8.0, 10.0, 13.0] {
        let mut s = packed().clone();
        let rep = bond_to_coordination(
            &mut s,
            &BondingParams {
                target_cn: cn,
                ..Default::default()
            },
        )
        .unwrap();
        let achieved = 2.0 * s.bonds.len() as f64 / s.len() as f64;
        assert!((achieved - cn).abs() <= 0.02, "target {cn}: got {achieved}");
        assert!((rep.achieved_cn - achieved).abs() < 1e-12);
        let d = degrees(&s);
        assert!(
            d.iter().all(|&k| k >= 3),
            "target {cn}: element with < 3 bonds"
        );
        assert_canonical(&s);
        // The histogram agrees with an independent count.
        let h = s.coordination_histogram();
        assert_eq!(h.iter().sum::<usize>(), s.len());
        for (k, &c) in h.iter().enumerate() {
            assert_eq!(c, d.iter().filter(|&&x| x == k).count());
        }
        assert_eq!(rep.histogram, h);
        assert!(rep.max_normalised_length < rep.cutoff_factor + 1e-12);
        assert!(rep.max_normalised_length >= 1.0 - 1e-3);
    }
}

#[test]
fn fabric_is_isotropic_at_cn6() {
    let mut s = packed().clone();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    // Independent fabric computation.
    let mut f = [[0.0; 3]; 3];
    for b in &s.bonds {
        let n = (s.positions[b.j as usize] - s.positions[b.i as usize]).normalize();
        let n = n.to_array();
        for a in 0..3 {
            for c in 0..3 {
                f[a][c] += n[a] * n[c] / s.bonds.len() as f64;
            }
        }
    }
    let g = s.fabric_tensor();
    let mut dev: f64 = 0.0;
    for a in 0..3 {
        for c in 0..3 {
            approx::assert_abs_diff_eq!(f[a][c], g[a][c], epsilon = 1e-12);
            let iso = if a == c { 1.0 / 3.0 } else { 0.0 };
            dev = dev.max((f[a][c] - iso).abs());
        }
    }
    assert!(dev < 0.05, "fabric deviator {dev}");
}

#[test]
fn shortest_pairs_are_bonded() {
    // Every candidate shorter than the shortest unbonded pair among the bonded ones is
    // bonded: check that no unbonded pair is shorter than the median bond.
    let mut s = packed().clone();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    let mut lens: Vec<f64> = (0..s.bonds.len())
        .map(|b| s.bond_normalised_length(b))
        .collect();
    lens.sort_by(f64::total_cmp);
    let median = lens[lens.len() / 2];
    let bonded: std::collections::HashSet<(u32, u32)> =
        s.bonds.iter().map(|b| (b.i, b.j)).collect();
    for (i, j) in neighbour_pairs(&s.positions, &s.radii, median) {
        assert!(
            bonded.contains(&(i, j)),
            "pair {i}-{j} shorter than the median is unbonded"
        );
    }
}

#[test]
fn remove_policy_removes_low_coordination_elements() {
    let mut s = packed().clone();
    let n0 = s.len();
    let rep = bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: 5.5,
            low_coordination: LowCoordination::Remove,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        rep.n_low_coordination > 0,
        "the test needs some low-coordination elements"
    );
    assert_eq!(s.len(), n0 - rep.elements_removed);
    assert!(degrees(&s).iter().all(|&k| k >= 3));
    assert!((s.coordination_number() - 5.5).abs() <= 0.02);
    assert_canonical(&s);
}
