//! What checkpoints of explicit runs cost: runs with and without them, alternated, on the
//! random packing of `dem bench`, and the time to take, write and restore one checkpoint of
//! a larger sample.
//!
//! `cargo run --release -p dem-exp --example checkpoint_cost -- [RUN_ELEMENTS] [WRITE_ELEMENTS] [STEPS] [INTERVAL_S] [DIR]`
//!
//! Defaults: 20000 elements for the runs (STEPS = 8000 steps of a cooling ramp with the
//! failure test, checkpoints every INTERVAL_S = 5 s), 100000 for the write time, checkpoint
//! files in DIR (default: a folder in the system's temporary folder, removed at the end).

use std::path::{Path, PathBuf};
use std::time::Instant;

use dem_solve::{CoolingSchedule, Equilibrium, ExplicitParams, ExplicitSim, Failure};

/// A cooling-like run: a ramp of `steps` steps with the failure test on, stopped at the first
/// equilibrium check after it.
fn run(
    model: &dem_solve::BondedModel,
    steps: u64,
    checkpoint: Option<(f64, PathBuf)>,
) -> (f64, u64) {
    let mut sim = scene(model);
    let dt = sim.time_step();
    sim.set_temperature(CoolingSchedule {
        start: 450.0,
        end: 20.0,
        rate: 430.0 / (steps as f64 * dt),
        reference: 450.0,
    })
    .unwrap();
    if let Some((seconds, path)) = checkpoint {
        sim.set_checkpointing(dem_solve::Checkpointing {
            every_steps: None,
            every_seconds: Some(seconds),
            sink: Box::new(move |bytes| {
                write_atomic(&path, bytes);
                Ok(())
            }),
        });
    }
    let start = Instant::now();
    let _ = sim.run_schedule(&Equilibrium {
        kinetic_ratio: f64::INFINITY,
        force_ratio: f64::INFINITY,
        max_steps: steps + 200,
    });
    (start.elapsed().as_secs_f64(), sim.checkpoints_written())
}

fn scene(model: &dem_solve::BondedModel) -> ExplicitSim {
    ExplicitSim::new(
        model,
        &vec![2500.0; model.len()],
        ExplicitParams {
            failure: Failure::Brittle {
                criterion: Default::default(),
                max_per_step: None,
            },
            ..Default::default()
        },
    )
    .unwrap()
}

/// What `dem` does with a checkpoint: a temporary file, renamed over the last.
fn write_atomic(path: &Path, bytes: &[u8]) {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: f64| args.get(k).map_or(default, |a| a.parse().unwrap());
    let (run_n, write_n) = (arg(0, 20000.0) as usize, arg(1, 100000.0) as usize);
    let (steps, interval) = (arg(2, 8000.0) as u64, arg(3, 5.0));
    let temporary = args.get(4).is_none();
    let dir = args.get(4).map_or_else(
        || std::env::temp_dir().join(format!("dem-checkpoint-cost-{}", std::process::id())),
        PathBuf::from,
    );
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.ckpt");

    let (_, model) = dem_exp::bench::bench_sample(run_n).unwrap();
    println!(
        "runs: {run_n} elements, {} bonds, {steps} ramp steps, failure test on, checkpoints every {interval} s",
        model.ends.len()
    );
    let (mut off, mut on) = (vec![], vec![]);
    for k in 0..3 {
        let a = run(&model, steps, None).0;
        let (b, written) = run(&model, steps, Some((interval, file.clone())));
        println!("pair {k}: off {a:.2} s, on {b:.2} s ({written} checkpoints)");
        off.push(a);
        on.push((b, written));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let off_mean = mean(&off);
    let on_mean = mean(&on.iter().map(|x| x.0).collect::<Vec<_>>());
    let per_run = mean(&on.iter().map(|x| x.1 as f64).collect::<Vec<_>>());
    println!(
        "mean: off {off_mean:.2} s, on {on_mean:.2} s: {:+.2} % with {per_run:.1} checkpoints a run",
        100.0 * (on_mean / off_mean - 1.0)
    );

    for n in [run_n, write_n] {
        let (_, model) = dem_exp::bench::bench_sample(n).unwrap();
        let mut sim = scene(&model);
        sim.run_steps(20).unwrap();
        let t = Instant::now();
        let bytes = sim.checkpoint().unwrap();
        let take = t.elapsed().as_secs_f64();
        let t = Instant::now();
        write_atomic(&dir.join("big.ckpt"), &bytes);
        let write = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let read = std::fs::read(dir.join("big.ckpt")).unwrap();
        let mut fresh = scene(&model);
        fresh.restore(&read).unwrap();
        let restore = t.elapsed().as_secs_f64();
        println!(
            "{n} elements, {} bonds: checkpoint {:.1} MB, taken in {take:.3} s, written in {write:.3} s, read and restored in {restore:.3} s; at the default 5-minute interval {:.3} % of a run",
            model.ends.len(),
            bytes.len() as f64 / 1e6,
            100.0 * (take + write) / 300.0
        );
    }
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
