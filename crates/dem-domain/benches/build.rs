//! Pack + bond benchmarks.
//!
//! `cargo bench -p dem-domain --bench build` runs 10k elements; set `DEM_BENCH_LARGE=1` to
//! add 100k (about 10–15 s per iteration on 2 cores).

use criterion::{Criterion, criterion_group, criterion_main};
use dem_domain::{BondingParams, PackingParams, bond_to_coordination, neighbour_pairs, pack};

fn build(n: usize) -> usize {
    let mut s = pack(&PackingParams {
        n_elements: n,
        ..Default::default()
    })
    .expect("pack");
    bond_to_coordination(&mut s, &BondingParams::default()).expect("bond");
    s.bonds.len()
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    g.bench_function("pack_bond_10k", |b| b.iter(|| build(10_000)));
    let s = pack(&PackingParams {
        n_elements: 10_000,
        ..Default::default()
    })
    .expect("pack");
    g.bench_function("neighbour_pairs_10k", |b| {
        b.iter(|| neighbour_pairs(&s.positions, &s.radii, 1.5).len())
    });
    if std::env::var_os("DEM_BENCH_LARGE").is_some() {
        g.bench_function("pack_bond_100k", |b| b.iter(|| build(100_000)));
    }
    g.finish();
}

criterion_group!(build_benches, benches);
criterion_main!(build_benches);
