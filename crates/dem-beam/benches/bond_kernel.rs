//! The bond kernel alone: forces and torques of many deformed bonds, one core; and the
//! elements' rotation update ([`KernelIsa::rotate_poses`]) against one pose at a time.
//!
//! Reports bond-updates per second (criterion's element throughput). The states are stored
//! struct-of-arrays, as a solver keeps them, and visited in bond order.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem_beam::{
    BLOCK, BeamBond, BeamMaterial, BlockLoads, BondArrays, ElementPose, FailureCriterion, KernelIsa,
};
use glam::{DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

struct Bonds {
    bonds: Vec<BeamBond>,
    ends: Vec<[u32; 2]>,
    positions: Vec<DVec3>,
    orientations: Vec<DQuat>,
}

fn setup(n: usize) -> Bonds {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let m = BeamMaterial::elastic(600e9, 0.5);
    let (mut bonds, mut ends, mut positions, mut orientations) = (vec![], vec![], vec![], vec![]);
    for b in 0..n {
        let p1 = DVec3::new(rng.random_range(0.0..1.0), 0.0, 0.0);
        let dir = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            1.0,
        )
        .normalize();
        let poses = [ElementPose::at(p1), ElementPose::at(p1 + dir * 2e-3)];
        bonds.push(BeamBond::new(poses, [1e-3, 1e-3], [&m, &m]).unwrap());
        ends.push([2 * b as u32, 2 * b as u32 + 1]);
        for p in poses {
            let jitter = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            positions.push(p.position + jitter * 1e-6);
            orientations.push(DQuat::from_scaled_axis(jitter * 1e-3));
        }
    }
    Bonds {
        bonds,
        ends,
        positions,
        orientations,
    }
}

fn kernel(c: &mut Criterion) {
    let n = 10_000;
    let s = setup(n);
    let pose = |i: u32| ElementPose {
        position: s.positions[i as usize],
        orientation: s.orientations[i as usize],
    };
    let mut group = c.benchmark_group("bond_kernel");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("load", |b| {
        b.iter(|| {
            let mut acc = DVec3::ZERO;
            for (bond, [i, j]) in s.bonds.iter().zip(&s.ends) {
                let l = bond.load([pose(*i), pose(*j)], 0.0);
                acc += l.force[0] + l.torque[1];
            }
            black_box(acc)
        })
    });
    let poses: Vec<ElementPose> = (0..s.positions.len() as u32).map(pose).collect();
    for isa in [KernelIsa::Generic, KernelIsa::X86V3, KernelIsa::X86V4] {
        if !isa.is_available() {
            continue;
        }
        let mut arrays = BondArrays::new(&s.bonds, &s.ends);
        arrays.set_isa(isa);
        group.bench_function(format!("load_block/{isa:?}"), |b| {
            let mut out = BlockLoads::default();
            b.iter(|| {
                let mut acc = 0.0;
                for block in 0..arrays.blocks() {
                    arrays.load_block(block, &poses, 0.0, &mut out);
                    acc += out.force2[0][0] + out.torque1[1][out.len - 1];
                }
                black_box(acc)
            })
        });
    }
    let arrays = BondArrays::new(&s.bonds, &s.ends);
    for criterion in [
        FailureCriterion::MaxNormalStress,
        FailureCriterion::MaxPrincipalStress,
    ] {
        group.bench_function(format!("failure_ratios/{criterion:?}"), |b| {
            let mut out = BlockLoads::default();
            arrays.load_block(0, &poses, -100.0, &mut out);
            let mut ratios = [0.0; BLOCK];
            b.iter(|| {
                let mut acc = 0.0;
                for block in 0..arrays.blocks() {
                    arrays.failure_ratios(block, &out, criterion, &mut ratios);
                    acc += ratios[3];
                }
                black_box(acc)
            })
        });
    }
    group.bench_function("load_and_failure_check", |b| {
        b.iter(|| {
            let mut broken = 0usize;
            for (bond, [i, j]) in s.bonds.iter().zip(&s.ends) {
                let l = bond.load([pose(*i), pose(*j)], -100.0);
                broken +=
                    (bond.failure_ratio(&l, FailureCriterion::MaxNormalStress) > 1e-3) as usize;
            }
            black_box(broken)
        })
    });
    group.throughput(Throughput::Elements(1000));
    group.bench_function("stiffness_12x12", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (bond, [i, j]) in s.bonds.iter().zip(&s.ends).take(1000) {
                acc += bond.stiffness([pose(*i), pose(*j)], 0.0)[0][0];
            }
            black_box(acc)
        })
    });
    group.finish();
}

/// One element chunk of the explicit solver (512 poses, in cache), turned by a step's
/// rotation vectors.
fn rotation(c: &mut Criterion) {
    let n = 512;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut unit = || DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
    let mut poses: Vec<ElementPose> = (0..n)
        .map(|_| ElementPose {
            position: DVec3::ZERO,
            orientation: DQuat::from_scaled_axis(unit() * 6.0),
        })
        .collect();
    let spins: Vec<DVec3> = (0..n).map(|_| unit() * 100.0).collect();
    let dt = 1e-6;
    let mut group = c.benchmark_group("rotate_poses");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("one_at_a_time", |b| {
        b.iter(|| {
            for (p, w) in poses.iter_mut().zip(&spins) {
                p.orientation = dem_beam::rotation::rotate(p.orientation, *w * dt);
            }
            black_box(&poses);
        })
    });
    for isa in [KernelIsa::Generic, KernelIsa::X86V3, KernelIsa::X86V4] {
        if !isa.is_available() {
            continue;
        }
        group.bench_function(format!("{isa:?}"), |b| {
            b.iter(|| {
                isa.rotate_poses(&mut poses, &spins, dt);
                black_box(&poses);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kernel, rotation);
criterion_main!(benches);
