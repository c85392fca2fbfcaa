//! The block kernel against the one-bond law, lane by lane on every instruction set the
//! machine runs.

use super::*;

/// The block kernel is the same force law and failure test as `BeamBond::load` and
/// `failure_ratio`: over small and large deformations (large twists take its atan2 path),
/// one- and two-phase bonds, with and without a temperature change, with equal and different
/// body-frame vectors at the two ends, and a last block that is not full. On every
/// instruction set this machine runs, which agree to the bit.
///
/// The two evaluate the same law in different orders (the block kernel fuses multiply-adds,
/// gathers the twist's factors and takes end 2's torque from the balance of moments), so
/// they agree to the round-off of the terms that cancel in a load: a few ulps of k_n·L for
/// a force and k_n·L² for a moment, not of the load itself, which at a strain of 1e-6 is a
/// millionth of those.
#[test]
fn block_kernel_matches_the_bond_kernel() {
    let (soft, stiff) = (
        BeamMaterial {
            thermal_expansion: 1e-5,
            strength: 2e8,
            ..glass()
        },
        BeamMaterial {
            thermal_expansion: 4e-6,
            strength: 9e8,
            ..BeamMaterial::elastic(3400e9, 0.8)
        },
    );
    let count = 3 * BLOCK + 7;
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let amplitude = [1e-6, 1e-3, 2e-2, 0.3][b % 4];
        let materials = if b % 3 == 0 {
            [&soft, &soft]
        } else {
            [&soft, &stiff]
        };
        let (mut bond, reference, deformed) = random_case(9000 + b as u64, amplitude, materials);
        if b >= 2 * BLOCK {
            // From the third block on, bonds made between elements of the same orientation:
            // the kernel's shared body-vector path; in the last block the identity one (as
            // in a fresh packing), where the kernel derives the torsion reference.
            let orientation = if b >= 3 * BLOCK {
                DQuat::IDENTITY
            } else {
                reference[0].orientation
            };
            let same = [
                ElementPose {
                    orientation,
                    ..reference[0]
                },
                ElementPose {
                    orientation,
                    ..reference[1]
                },
            ];
            bond = BeamBond::new(same, [R, R], materials).unwrap();
            assert_eq!(bond.direction_body[0], bond.direction_body[1]);
        }
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let arrays = BondArrays::new(&bonds, &ends);
    assert_eq!(arrays.blocks(), count.div_ceil(BLOCK));
    assert_eq!(arrays.isa(), KernelIsa::detect());
    // Every instruction set this machine runs, to be compared with the detected one.
    let others: Vec<BondArrays> = [KernelIsa::Generic, KernelIsa::X86V3, KernelIsa::X86V4]
        .into_iter()
        .filter(|&isa| isa.is_available() && isa != arrays.isa())
        .map(|isa| {
            let mut other = arrays.clone();
            other.set_isa(isa);
            assert_eq!(other.isa(), isa);
            other
        })
        .collect();
    let mut out = BlockLoads::default();
    let mut other_out = BlockLoads::default();
    let mut ratios = [[0.0; BLOCK]; 2];
    let criteria = [
        FailureCriterion::MaxNormalStress,
        FailureCriterion::MaxPrincipalStress,
    ];
    let round_off = 8.0 * f64::EPSILON;
    // The force and moment scales of bond b, k_n·L and k_n·L².
    let scale = |b: usize| {
        let length = bonds[b].reference_length();
        let force = bonds[b].axial_stiffness * length;
        (force, force * length)
    };
    let close = |got: DVec3, want: DVec3, scale: f64, what: &str, b: usize| {
        let error = (got - want).length();
        assert!(
            error <= 1e-12 * want.length() + round_off * scale,
            "bond {b} {what}: {got} vs {want} ({:.1} of the round-off bound)",
            error / (1e-12 * want.length() + round_off * scale)
        );
    };
    for dt in [0.0, -300.0] {
        for block in 0..arrays.blocks() {
            arrays.load_block_with_energy(block, &poses, dt, &mut out);
            assert_eq!(out.len, BLOCK.min(count - block * BLOCK));
            for other in &others {
                other.load_block(block, &poses, dt, &mut other_out);
                for c in criteria {
                    let (mut a, mut b) = ([0.0; BLOCK], [0.0; BLOCK]);
                    arrays.failure_ratios(block, &out, c, &mut a);
                    other.failure_ratios(block, &out, c, &mut b);
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{c:?} ratios");
                }
                for l in 0..out.len {
                    let (a, b) = (out.load(l), other_out.load(l));
                    assert_eq!(
                        format!("{a:?}"),
                        format!("{b:?}"),
                        "bond {l} of block {block}, {:?} against {:?}",
                        arrays.isa(),
                        other.isa()
                    );
                }
            }
            for (c, r) in criteria.into_iter().zip(&mut ratios) {
                arrays.failure_ratios(block, &out, c, r);
            }
            for l in 0..out.len {
                let b = block * BLOCK + l;
                let [i, j] = ends[b];
                let want = bonds[b].load([poses[i as usize], poses[j as usize]], dt);
                let got = out.load(l);
                let (force, moment) = scale(b);
                for k in 0..2 {
                    close(got.force[k], want.force[k], force, "force", b);
                    close(got.torque[k], want.torque[k], moment, "torque", b);
                    close(
                        got.end_moments[k],
                        want.end_moments[k],
                        moment,
                        "end moment",
                        b,
                    );
                }
                // A ratio's scale: the ratio of a load of the scales.
                let scaled = BondLoad {
                    axial_force: force,
                    end_moments: [DVec3::new(0.0, moment, 0.0); 2],
                    twist_moment: moment,
                    ..want
                };
                for (g, w, s, what) in [
                    (got.axial_force, want.axial_force, force, "axial force"),
                    (got.twist_moment, want.twist_moment, moment, "twist"),
                    (got.length, want.length, 0.0, "length"),
                    (
                        out.energy[l],
                        bonds[b].energy([poses[i as usize], poses[j as usize]], dt),
                        force * bonds[b].reference_length(),
                        "energy",
                    ),
                    (
                        ratios[0][l],
                        bonds[b].failure_ratio(&want, criteria[0]),
                        bonds[b].failure_ratio(&scaled, criteria[0]),
                        "normal-stress ratio",
                    ),
                    (
                        ratios[1][l],
                        bonds[b].failure_ratio(&want, criteria[1]),
                        bonds[b].failure_ratio(&scaled, criteria[1]),
                        "principal-stress ratio",
                    ),
                ] {
                    assert!(
                        (g - w).abs() <= 1e-12 * w.abs() + round_off * s,
                        "bond {b} {what}: {g} vs {w}"
                    );
                }
            }
        }
    }
}

/// A bond to a periodic image: with an image offset o on end 2, the block kernel gives what
/// `BeamBond::load` gives with element 2 moved by o (the chord included), and the bonds
/// without an offset are untouched, in full and partial blocks alike.
#[test]
fn block_kernel_adds_the_image_offset_to_end_two() {
    let count = BLOCK + 5;
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let (bond, _, deformed) = random_case(7000 + b as u64, 1e-3, [&glass(), &glass()]);
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let offset = |b: usize| DVec3::new(0.3, -1.2, 2.5) * (b % 3) as f64 * 1e-3;
    // The elements the kernel reads sit an offset away from where the bond wants them.
    let mut shifted = poses.clone();
    for b in 0..count {
        shifted[2 * b + 1].position -= offset(b);
    }
    let mut arrays = BondArrays::new(&bonds, &ends);
    arrays.set_image_offsets((0..count).map(|b| (b, offset(b))));
    let mut out = BlockLoads::default();
    for block in 0..arrays.blocks() {
        arrays.load_block(block, &shifted, -50.0, &mut out);
        for l in 0..out.len {
            let b = block * BLOCK + l;
            let want = bonds[b].load([poses[2 * b], poses[2 * b + 1]], -50.0);
            let got = out.load(l);
            for k in 0..2 {
                assert!((got.force[k] - want.force[k]).length() <= 1e-9 * want.force[k].length());
                assert!(
                    (got.torque[k] - want.torque[k]).length() <= 1e-9 * want.torque[k].length()
                );
            }
            let chord = poses[2 * b + 1].position - poses[2 * b].position;
            assert!((out.chord(l) - chord).length() <= 1e-12 * chord.length());
        }
    }
}

#[test]
fn a_cut_bond_carries_nothing_and_the_others_are_unchanged() {
    // Two-phase bonds, deformed, heated, in one and a half blocks; the last one cut too
    // (its padding lanes copy it).
    let count = BLOCK + BLOCK / 2;
    let stiff = BeamMaterial {
        thermal_expansion: 4e-6,
        ..BeamMaterial::elastic(3400e9, 0.8)
    };
    let soft = BeamMaterial {
        thermal_expansion: 1e-5,
        ..glass()
    };
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let (bond, _, deformed) = random_case(5000 + b as u64, 2e-2, [&soft, &stiff]);
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let whole = BondArrays::new(&bonds, &ends);
    let mut cut = whole.clone();
    let gone = [3, BLOCK + 1, count - 1];
    for b in gone {
        cut.cut(b);
    }
    let (mut a, mut c) = (BlockLoads::default(), BlockLoads::default());
    let mut ratios = [[0.0; BLOCK]; 2];
    for block in 0..whole.blocks() {
        whole.load_block_with_energy(block, &poses, -80.0, &mut a);
        cut.load_block_with_energy(block, &poses, -80.0, &mut c);
        for criterion in [
            FailureCriterion::MaxNormalStress,
            FailureCriterion::MaxPrincipalStress,
        ] {
            whole.failure_ratios(block, &a, criterion, &mut ratios[0]);
            cut.failure_ratios(block, &c, criterion, &mut ratios[1]);
            for l in 0..BLOCK {
                let b = (block * BLOCK + l).min(count - 1);
                if gone.contains(&b) {
                    assert_eq!(ratios[1][l], 0.0, "bond {b}");
                } else {
                    assert_eq!(ratios[0][l].to_bits(), ratios[1][l].to_bits(), "bond {b}");
                }
            }
        }
        for l in 0..BLOCK {
            let b = (block * BLOCK + l).min(count - 1);
            let (got, was) = (c.load(l), a.load(l));
            let values = |x: &BondLoad, e: f64| {
                let mut v = vec![x.axial_force, x.twist_moment, e];
                for k in 0..2 {
                    v.extend(x.force[k].to_array());
                    v.extend(x.torque[k].to_array());
                    v.extend(x.end_moments[k].to_array());
                }
                v
            };
            let (got, was) = (values(&got, c.energy[l]), values(&was, a.energy[l]));
            if gone.contains(&b) {
                assert!(got.iter().all(|&x| x == 0.0), "bond {b}: {got:?}");
                assert!(was.iter().any(|&x| x != 0.0));
            } else {
                assert_eq!(
                    got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    was.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    "bond {b}"
                );
            }
        }
    }
}

#[test]
fn a_softened_bond_carries_its_factor_of_the_intact_loads_and_no_ratio() {
    // Two-phase bonds, deformed and heated, in one and a half blocks; the last one softened
    // too (its padding lanes copy it).
    let count = BLOCK + BLOCK / 2;
    let stiff = BeamMaterial {
        thermal_expansion: 4e-6,
        ..BeamMaterial::elastic(3400e9, 0.8)
    };
    let soft = BeamMaterial {
        thermal_expansion: 1e-5,
        ..glass()
    };
    let (mut bonds, mut poses, mut ends) = (vec![], vec![], vec![]);
    for b in 0..count {
        let (bond, _, deformed) = random_case(7000 + b as u64, 2e-2, [&soft, &stiff]);
        bonds.push(bond);
        ends.push([poses.len() as u32, poses.len() as u32 + 1]);
        poses.extend(deformed);
    }
    let whole = BondArrays::new(&bonds, &ends);
    let mut softened = whole.clone();
    let factors = [(2, 0.6), (BLOCK + 3, 0.05), (count - 1, 0.3)];
    for (b, f) in factors {
        softened.soften(b, &bonds[b], f);
    }
    let (mut a, mut c) = (BlockLoads::default(), BlockLoads::default());
    let mut ratios = [[0.0; BLOCK]; 2];
    for block in 0..whole.blocks() {
        whole.load_block_with_energy(block, &poses, -80.0, &mut a);
        softened.load_block_with_energy(block, &poses, -80.0, &mut c);
        whole.failure_ratios(block, &a, FailureCriterion::MaxNormalStress, &mut ratios[0]);
        softened.failure_ratios(block, &c, FailureCriterion::MaxNormalStress, &mut ratios[1]);
        for l in 0..BLOCK {
            let b = (block * BLOCK + l).min(count - 1);
            let factor = factors.iter().find(|(k, _)| *k == b).map(|(_, f)| *f);
            let (got, was) = (c.load(l), a.load(l));
            match factor {
                None => {
                    assert_eq!(ratios[0][l].to_bits(), ratios[1][l].to_bits(), "bond {b}");
                    assert_eq!(got.axial_force.to_bits(), was.axial_force.to_bits());
                }
                Some(f) => {
                    assert_eq!(ratios[1][l], 0.0, "bond {b}");
                    assert_rel(got.axial_force, f * was.axial_force, 1e-9, "axial force");
                    assert_rel(c.energy[l], f * a.energy[l], 1e-9, "energy");
                    for k in 0..2 {
                        let (g, w) = (got.force[k], was.force[k] * f);
                        assert!((g - w).length() <= 1e-9 * w.length(), "bond {b}: {g} {w}");
                        let (g, w) = (got.torque[k], was.torque[k] * f);
                        assert!((g - w).length() <= 1e-9 * w.length(), "bond {b}: {g} {w}");
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn momentum_balances_to_round_off(seed in 0u64..1_000_000, amplitude in 1e-6f64..5e-2, dt in -1000.0f64..1000.0) {
        let (soft, stiff) = (BeamMaterial { thermal_expansion: 1e-5, ..glass() }, BeamMaterial { thermal_expansion: 4e-6, ..BeamMaterial::elastic(3400e9, 0.8) });
        let (bond, _, deformed) = random_case(seed, amplitude, [&soft, &stiff]);
        let load = bond.load(deformed, dt);
        let scale = load.force[1].length() * bond.reference_length() + load.torque[0].length() + load.torque[1].length();
        let linear = (load.force[0] + load.force[1]).length();
        prop_assert!(linear <= 1e-14 * load.force[1].length());
        let lever = deformed[1].position - deformed[0].position;
        let angular = load.torque[0] + load.torque[1] + lever.cross(load.force[1]);
        prop_assert!(angular.length() < 1e-12 * scale, "angular imbalance {:e} of {:e}", angular.length(), scale);
    }
}
