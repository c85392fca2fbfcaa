//! The explicit step on ~10k- and ~100k-element bonded packings (jittered simple cubic
//! lattice, bonds to all neighbours within 1.3 (R_i + R_j)): bond-updates per second for the
//! stages a scene uses: elastic only, the failure test before any bond broke, failure test +
//! post-failure contacts, and a cooling schedule. Before criterion runs (10k only), the scenes
//! are timed on 1 and 2 rayon threads and printed.
//!
//! `cargo bench -p dem-solve --bench explicit` (`-- --profile-time 5 elastic` for criterion's
//! loop alone, e.g. under perf).

use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group};
use dem_beam::{BeamMaterial, BlockLoads, BondArrays, KernelIsa};
use dem_solve::{BondedModel, CoolingSchedule, Damping, ExplicitParams, ExplicitSim, Failure};
use glam::DVec3;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn packing(n: usize) -> BondedModel {
    let r = 1e-3;
    let mut rng = Rng(5);
    let id = |i: usize, j: usize, k: usize| (i * n + j) * n + k;
    let mut positions = vec![DVec3::ZERO; n * n * n];
    let mut radii = vec![r; n * n * n];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let d = DVec3::new(rng.next(), rng.next(), rng.next()) * 0.24 * r;
                positions[id(i, j, k)] = DVec3::new(i as f64, j as f64, k as f64) * 2.0 * r + d;
                radii[id(i, j, k)] = r * (1.0 + 0.2 * rng.next());
            }
        }
    }
    let mut ends = vec![];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let a = id(i, j, k);
                for (di, dj, dk) in (0..=1usize).flat_map(|di| {
                    (-1i64..=1).flat_map(move |dj| (-1i64..=1).map(move |dk| (di, dj, dk)))
                }) {
                    let (ii, jj, kk) = (i + di, j as i64 + dj, k as i64 + dk);
                    if ii >= n || jj < 0 || kk < 0 || jj >= n as i64 || kk >= n as i64 {
                        continue;
                    }
                    let b = id(ii, jj as usize, kk as usize);
                    if b > a && positions[a].distance(positions[b]) < 1.3 * (radii[a] + radii[b]) {
                        ends.push([a as u32, b as u32]);
                    }
                }
            }
        }
    }
    ends.sort();
    let m = BeamMaterial {
        strength: 1e12,
        ..BeamMaterial::elastic(6e11, 0.5)
    };
    BondedModel::build(positions, radii, ends, |_| [m, m]).unwrap()
}

/// Which stages a scene's step runs.
#[derive(Clone, Copy)]
enum Scene {
    /// Bonds and integration only.
    Elastic,
    /// Plus the failure test (no bond has broken: no contact search yet).
    FailureTest,
    /// Plus 2 % of the bonds broken first, so that contacts are on.
    FailureContacts,
    /// Elastic, under a cooling schedule (temperature update and thermal work).
    Thermal,
}

impl Scene {
    const ALL: [Scene; 4] = [
        Scene::Elastic,
        Scene::FailureTest,
        Scene::FailureContacts,
        Scene::Thermal,
    ];

    fn name(self) -> &'static str {
        match self {
            Scene::Elastic => "elastic",
            Scene::FailureTest => "failure_test",
            Scene::FailureContacts => "failure_contacts",
            Scene::Thermal => "thermal",
        }
    }
}

/// A shaken sample set up for `kind`.
fn scene(model: &BondedModel, kind: Scene) -> ExplicitSim {
    let failure = matches!(kind, Scene::FailureTest | Scene::FailureContacts);
    let params = ExplicitParams {
        damping: Damping::Local { alpha: 0.7 },
        failure: if failure {
            Failure::default()
        } else {
            Failure::Frozen
        },
        ..Default::default()
    };
    let mut sim = ExplicitSim::new(model, &vec![2500.0; model.len()], params).unwrap();
    let mut rng = Rng(9);
    for e in 0..model.len() {
        let v = DVec3::new(rng.next(), rng.next(), rng.next()) * 1e-3;
        sim.set_velocity(e, v, v * 1e3);
    }
    if let Scene::FailureContacts = kind {
        let cut: Vec<u32> = (0..model.ends.len() as u32).step_by(50).collect();
        sim.break_bonds(&cut);
    }
    if let Scene::Thermal = kind {
        // Slow enough that the schedule outlasts every timing.
        sim.set_temperature(CoolingSchedule {
            start: 0.0,
            end: -100.0,
            rate: 1.0,
            reference: 0.0,
        })
        .unwrap();
    }
    sim.run_steps(20).unwrap();
    sim
}

/// Nanoseconds this thread has run on a CPU (Linux), if known: on a shared machine the
/// one-thread figure per on-CPU second is what the code costs, whatever else runs.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Bond-updates per timing (at most 60 steps), and timings per figure (the best is kept: the
/// machine is shared).
const UPDATES: usize = 2_500_000;
const REPEATS: usize = 7;

/// Best wall and on-CPU seconds of `REPEATS` calls of `f`.
fn best_of(mut f: impl FnMut()) -> (f64, f64) {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..REPEATS {
        let c = thread_cpu_ns();
        let start = Instant::now();
        f();
        wall = wall.min(start.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (c, thread_cpu_ns()) {
            cpu = cpu.min((b - a) as f64 * 1e-9);
        }
    }
    (wall, cpu)
}

fn thread_report(model: &BondedModel) {
    let steps = (UPDATES / model.ends.len()).clamp(5, 60);
    println!(
        "explicit step, {} elements, {} bonds:",
        model.len(),
        model.ends.len()
    );
    // The beam kernels alone over the same bonds and poses, one thread: what the step costs
    // at least.
    {
        let sim = scene(model, Scene::Elastic);
        let poses = sim.poses();
        let mut arrays = BondArrays::new(&model.beams, &model.ends);
        let mut out = BlockLoads::default();
        let scalar = best_of(|| {
            let mut acc = DVec3::ZERO;
            for _ in 0..steps {
                for (b, &[i, j]) in model.ends.iter().enumerate() {
                    let load = model.beams[b].load([poses[i as usize], poses[j as usize]], 0.0);
                    acc += load.force[1] + load.torque[0];
                }
            }
            std::hint::black_box(acc);
        });
        let mut blocks = |arrays: &BondArrays, range: std::ops::Range<usize>, reps: usize| {
            best_of(|| {
                let mut acc = 0.0;
                for _ in 0..reps {
                    for k in range.clone() {
                        arrays.load_block(k, poses, 0.0, &mut out);
                        acc += out.force2[0][0] + out.torque1[1][out.len - 1];
                    }
                }
                std::hint::black_box(acc);
            })
        };
        let block = blocks(&arrays, 0..arrays.blocks(), steps);
        let isa = arrays.isa();
        // What the machine's instruction set is worth (the same bits either way).
        arrays.set_isa(KernelIsa::Generic);
        let generic = blocks(&arrays, 0..arrays.blocks(), steps);
        let block_name = format!("load_block ({isa:?})");
        for (name, (wall, cpu)) in [
            ("BeamBond::load", scalar),
            (block_name.as_str(), block),
            ("load_block (Generic)", generic),
        ] {
            println!(
                "  kernel alone, {name:<24}: {:6.2} M loads/s ({:.2} per on-CPU second)",
                (steps * model.ends.len()) as f64 / wall / 1e6,
                (steps * model.ends.len()) as f64 / cpu / 1e6
            );
        }
    }
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for kind in Scene::ALL {
            let (rate, cpu_rate) = pool.install(|| {
                let mut sim = scene(model, kind);
                let (wall, cpu) = best_of(|| {
                    sim.run_steps(steps as u64).unwrap();
                });
                let updates = sim.live_bonds() as f64 * steps as f64;
                (updates / wall, updates / cpu)
            });
            let on_cpu = if threads == 1 && cpu_rate.is_finite() {
                format!(", {:.2} M/s per on-CPU second", cpu_rate / 1e6)
            } else {
                String::new()
            };
            println!(
                "  {threads} thread(s), {:<16}: {:6.2} M bond-updates/s ({:.2} M/s per thread{on_cpu})",
                kind.name(),
                rate / 1e6,
                rate / 1e6 / threads as f64
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    let model = packing(22);
    let mut group = c.benchmark_group("explicit_step");
    // Ten steps a sample: steps inside a run may run the next one's kick and drift in their
    // bond pass (one thread), which single `advance` calls never do.
    const STEPS: u64 = 10;
    for kind in Scene::ALL {
        let mut sim = scene(&model, kind);
        group.throughput(Throughput::Elements(sim.live_bonds() as u64 * STEPS));
        group.bench_function(kind.name(), |b| b.iter(|| sim.run_steps(STEPS).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);

fn main() {
    // 22³ = 10 648 and 47³ = 103 823 elements (EXPLICIT_BENCH_SIZES="22,47" to choose);
    // not when profiling criterion's loop.
    if !std::env::args().any(|a| a == "--profile-time") {
        let sizes = std::env::var("EXPLICIT_BENCH_SIZES").unwrap_or_else(|_| "22,47".into());
        for n in sizes.split(',').filter_map(|n| n.trim().parse().ok()) {
            thread_report(&packing(n));
        }
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
