//! This machine's memory bandwidth, the ceiling of a memory-bound explicit step: the STREAM
//! triad a[i] = b[i] + s·c[i] (24 bytes moved per element: two reads, one write; the write's
//! read-for-ownership not counted, as STREAM does) over arrays far larger than the caches, on
//! one thread and on every thread of the rayon pool, best of several passes.
//!
//! `cargo run --release -p dem-solve --example memory_bandwidth [MB per array]` prints
//! `threads N: X GB/s` lines that `cargo xtask bench` reads.

use std::time::Instant;

use rayon::prelude::*;

fn main() {
    let mb: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let n = mb * (1 << 20) / 8;
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let mut a = vec![0.0f64; n];
    let chunk = 1 << 16;
    let best = |a: &mut [f64], parallel: bool| {
        let mut best = f64::INFINITY;
        for pass in 0..7 {
            let s = 1.0 + pass as f64 * 1e-3;
            let start = Instant::now();
            if parallel {
                a.par_chunks_mut(chunk)
                    .zip(b.par_chunks(chunk))
                    .zip(c.par_chunks(chunk))
                    .for_each(|((a, b), c)| triad(a, b, c, s));
            } else {
                triad(a, &b, &c, s);
            }
            best = best.min(start.elapsed().as_secs_f64());
        }
        24.0 * n as f64 / best / 1e9
    };
    let one = best(&mut a, false);
    let all = best(&mut a, true);
    // Keeps the stores observable.
    let check: f64 = a.iter().step_by(4096).sum();
    println!("arrays of {mb} MB (check {check:.1})");
    println!("threads 1: {one:.2} GB/s");
    println!("threads {}: {all:.2} GB/s", rayon::current_num_threads());
}

fn triad(a: &mut [f64], b: &[f64], c: &[f64], s: f64) {
    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}
