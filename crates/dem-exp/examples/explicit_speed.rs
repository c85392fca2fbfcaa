//! Explicit-step speed on the random packings of `dem bench` (cn 6.5), without its static
//! tests: best of several timings per figure (the machine may be shared), the kernel alone,
//! the stages of the real step (the solver's counters), and how far apart in memory a bond's
//! two elements are.
//!
//! `cargo run --release -p dem-exp --example explicit_speed -- 10000,100000`
//!
//! `RUN_STEPS=N` times one run of N steps for the run figures instead of the best of five
//! short ones, as the peers' scripts do. `ONE_THREAD=1` skips the two-thread figures: then
//! two builds can run side by side, one pinned to each core (`taskset -c 0 …` and
//! `taskset -c 1 …`, swapped from run to run), so that a before/after comparison sees the
//! same load from the machine's other tenants.
//!
//! `SNAPSHOT_EVERY=N` adds, on one thread, runs with a full snapshot (every field, ASCII and
//! binary) written every N steps into a temporary folder, as `[snapshots] every_steps`
//! does, beside the same run without: the cost of a snapshot.

use std::time::Instant;

use dem_beam::{BlockLoads, BondArrays, ElementPose};
use dem_solve::{ExplicitParams, ExplicitSim, Failure};

fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The kernel alone over every block of `arrays`, `reps` times: loads per second.
fn kernel_rate(arrays: &BondArrays, poses: &[ElementPose], reps: u64, out: &mut BlockLoads) -> f64 {
    let t = best_of(5, || {
        let mut acc = 0.0;
        for _ in 0..reps {
            for k in 0..arrays.blocks() {
                arrays.load_block(k, poses, 0.0, out);
                acc += out.force2[0][0];
            }
        }
        std::hint::black_box(acc);
    });
    (arrays.len() as u64 * reps) as f64 / t
}

fn main() {
    let sizes = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "10000,100000".into());
    for n in sizes.split(',').filter_map(|s| s.trim().parse().ok()) {
        let (sample, model) = dem_exp::bench::bench_sample(n).unwrap();
        let nb = model.ends.len();
        let gap = model
            .ends
            .iter()
            .map(|&[i, j]| (j as f64 - i as f64).abs())
            .sum::<f64>()
            / nb as f64;
        println!(
            "{} elements, {nb} bonds, mean |j − i| {gap:.0}",
            model.len()
        );
        let steps = (4_000_000 / nb).clamp(10, 200) as u64;
        let density = vec![2500.0; model.len()];
        {
            let sim = ExplicitSim::new(&model, &density, ExplicitParams::default()).unwrap();
            // In the model's order (the solver's own order is by larger end: its counters
            // below time the pass as it runs).
            let arrays = BondArrays::new(&model.beams, &model.ends);
            let mut out = BlockLoads::default();
            let poses = sim.poses();
            println!(
                "  kernel alone: {:.2} M loads/s",
                kernel_rate(&arrays, poses, steps, &mut out) / 1e6
            );
            let mut ratios = [0.0; 16];
            let t = best_of(5, || {
                let mut acc = 0.0;
                for _ in 0..steps {
                    for k in 0..arrays.blocks() {
                        arrays.failure_ratios(
                            k,
                            &out,
                            dem_beam::FailureCriterion::MaxNormalStress,
                            &mut ratios,
                        );
                        acc += ratios[3];
                    }
                }
                std::hint::black_box(acc);
            });
            println!(
                "  failure ratios alone: {:.2} ns per bond",
                t / (nb as u64 * steps) as f64 * 1e9
            );
            if std::env::var("REPLICATE").is_ok() {
                // Ten copies of the sample side by side in memory: the bond stream of ten
                // samples with the gathers of one.
                let ne = model.len() as u32;
                let beams: Vec<_> = (0..10).flat_map(|_| model.beams.iter().copied()).collect();
                let ends: Vec<_> = (0..10u32)
                    .flat_map(|c| {
                        model
                            .ends
                            .iter()
                            .map(move |&[i, j]| [i + c * ne, j + c * ne])
                    })
                    .collect();
                let big: Vec<_> = (0..10).flat_map(|_| poses.iter().copied()).collect();
                let arrays = BondArrays::new(&beams, &ends);
                println!(
                    "  kernel alone on ten copies: {:.2} M loads/s",
                    kernel_rate(&arrays, &big, steps.div_ceil(10), &mut out) / 1e6
                );
                // The same bond stream on one copy of the poses.
                let ends: Vec<_> = (0..10).flat_map(|_| model.ends.iter().copied()).collect();
                let arrays = BondArrays::new(&beams, &ends);
                println!(
                    "  kernel alone, ten copies of the bonds on one of the poses: {:.2} M loads/s",
                    kernel_rate(&arrays, poses, steps.div_ceil(10), &mut out) / 1e6
                );
            }
        }
        {
            // The stages of the real step inside a run, from the solver's counters (the sweep
            // runs the gather and the next kick and drift inside the bond pass), on one thread
            // and on two.
            for (threads, name, failure) in [
                (1, "failure test", Failure::default()),
                (1, "frozen", Failure::Frozen),
                (2, "failure test", Failure::default()),
                (2, "frozen", Failure::Frozen),
            ] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let c = pool.install(|| {
                    let params = ExplicitParams {
                        failure,
                        ..Default::default()
                    };
                    let mut sim = ExplicitSim::new(&model, &density, params).unwrap();
                    sim.run_steps(5).unwrap();
                    sim.enable_counters();
                    let start = Instant::now();
                    sim.run_steps(steps).unwrap();
                    (sim.counters().clone(), start.elapsed())
                });
                let (c, wall) = c;
                let ns = |t: std::time::Duration| t.as_secs_f64() / c.bond_updates as f64 * 1e9;
                println!(
                    "  {threads} thread(s), {name}, per bond-update: kick/drift {:.1} ns, bond pass {:.1} ns, failure {:.1} ns, gather {:.1} ns, energy check {:.1} ns; the run {:.1} ns",
                    ns(c.kick_drift),
                    ns(c.bond_pass),
                    ns(c.failure),
                    ns(c.gather),
                    ns(c.energy_check),
                    ns(wall)
                );
            }
        }
        if let Some(every) = std::env::var("SNAPSHOT_EVERY")
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
        {
            snapshot_cost(&sample, &model, &density, every, steps.max(2 * every));
        }
        // The run figures: best of five runs of `steps`, or one timed run of RUN_STEPS (the
        // peers' scripts time one run).
        let (run, reps) = match std::env::var("RUN_STEPS").ok().and_then(|s| s.parse().ok()) {
            Some(n) => (n, 1),
            None => (steps, 5),
        };
        let counts: &[usize] = if std::env::var("ONE_THREAD").is_ok() {
            &[1]
        } else {
            &[1, 2]
        };
        for &threads in counts {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for (name, failure) in [
                ("default (failure test)", Failure::default()),
                ("frozen", Failure::Frozen),
            ] {
                let params = ExplicitParams {
                    failure,
                    ..Default::default()
                };
                let rate = pool.install(|| {
                    let mut sim = ExplicitSim::new(&model, &density, params).unwrap();
                    sim.run_steps(5).unwrap();
                    let t = best_of(reps, || {
                        sim.run_steps(run).unwrap();
                    });
                    (sim.live_bonds() as u64 * run) as f64 / t
                });
                println!(
                    "  {threads} thread(s), {name:<22}: {:.2} M bond-updates/s",
                    rate / 1e6
                );
            }
        }
    }
}

/// One thread: `steps` steps without an observer, then with a snapshot every `every` steps
/// (ASCII, then binary), best of three each.
fn snapshot_cost(
    sample: &dem_domain::Sample,
    model: &dem_solve::BondedModel,
    density: &[f64],
    every: u64,
    steps: u64,
) {
    use dem_exp::snapshots::{Encoding, SnapshotConfig, Watch};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let dir = std::env::temp_dir().join(format!("explicit_speed_snapshots_{}", std::process::id()));
    let time = |config: Option<&SnapshotConfig>| -> (f64, usize) {
        pool.install(|| {
            let mut sim = ExplicitSim::new(model, density, ExplicitParams::default()).unwrap();
            sim.run_steps(5).unwrap();
            let mut written = 0;
            let t = best_of(3, || match config {
                None => {
                    sim.run_steps(steps).unwrap();
                }
                Some(c) => {
                    let mut w = Watch::new(
                        sample,
                        Some(c),
                        None,
                        dir.clone(),
                        20.0,
                        dem_beam::FailureCriterion::MaxNormalStress,
                    );
                    sim.run_steps_observed(steps, &mut w).unwrap();
                    written = w.entries().len() / 4;
                }
            });
            (t, written)
        })
    };
    let (plain, _) = time(None);
    for encoding in [Encoding::Ascii, Encoding::Binary] {
        let config = SnapshotConfig {
            every_steps: Some(every),
            encoding,
            ..Default::default()
        };
        let (t, k) = time(Some(&config));
        println!(
            "  1 thread, snapshot every {every} steps ({encoding:?}): {steps} steps {:.3} s against {plain:.3} s without, {:.1} ms per snapshot ({k} written), {:.0} % slower",
            t,
            (t - plain) / k.max(1) as f64 * 1e3,
            (t / plain - 1.0) * 100.0
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
