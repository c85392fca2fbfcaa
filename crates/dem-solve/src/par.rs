//! Deterministic parallel passes over vectors.
//!
//! rayon's `sum()` splits work where the scheduler likes, so a floating-point sum can differ
//! in its last bit between runs and thread counts. Every reduction whose result matters goes
//! through fixed chunks here: each chunk is summed in order, then the partial sums in order.
//!
//! Small vectors are not worth a thread hand-off: a parallel pass started from outside the
//! pool wakes a worker and sleeps on a latch (tens of µs), which at a few thousand elements
//! cost more than the pass itself (measured: 55 % of a 1500-element cooling in futex
//! wake-ups). Below `PARALLEL_MIN_LEN` entries the same chunks run in order on the calling
//! thread, so the result is the same either way.

use std::ops::Range;

use rayon::prelude::*;

/// Entries per chunk: a multiple of 6 (one element's DOFs), so a chunk holds whole elements;
/// large enough to amortise task overhead, small enough to balance.
pub(crate) const CHUNK: usize = 6 * 1024;

/// Vectors shorter than this (6 DOFs × 16k elements) are processed on the calling thread.
pub(crate) const PARALLEL_MIN_LEN: usize = 6 * 16 * 1024;

fn ranges(len: usize) -> impl IndexedParallelIterator<Item = Range<usize>> {
    (0..len.div_ceil(CHUNK))
        .into_par_iter()
        .map(move |c| c * CHUNK..((c + 1) * CHUNK).min(len))
}

fn in_order(partial: impl Iterator<Item = f64>) -> f64 {
    partial.fold(0.0, |acc, x| acc + x)
}

/// Σ over fixed chunks of `body(range)`, added in chunk order.
pub(crate) fn sum_chunks(len: usize, body: impl Fn(Range<usize>) -> f64 + Sync + Send) -> f64 {
    if len < PARALLEL_MIN_LEN {
        in_order((0..len.div_ceil(CHUNK)).map(|c| body(c * CHUNK..((c + 1) * CHUNK).min(len))))
    } else {
        let partial: Vec<f64> = ranges(len).map(body).collect();
        in_order(partial.into_iter())
    }
}

/// Fills `out` chunk by chunk with `body(chunk of out, its range)` and returns the chunk
/// results added in order.
pub(crate) fn fill_chunks(
    out: &mut [f64],
    body: impl Fn(&mut [f64], Range<usize>) -> f64 + Sync + Send,
) -> f64 {
    let len = out.len();
    let at = |c: usize| c * CHUNK..((c + 1) * CHUNK).min(len);
    if len < PARALLEL_MIN_LEN {
        in_order(
            out.chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, o)| body(o, at(c))),
        )
    } else {
        let partial: Vec<f64> = out
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, o)| body(o, at(c)))
            .collect();
        in_order(partial.into_iter())
    }
}

/// [`fill_chunks`] for two outputs of the same length at once.
pub(crate) fn fill_chunks2(
    a: &mut [f64],
    b: &mut [f64],
    body: impl Fn(&mut [f64], &mut [f64], Range<usize>) -> f64 + Sync + Send,
) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let len = a.len();
    let at = |c: usize| c * CHUNK..((c + 1) * CHUNK).min(len);
    if len < PARALLEL_MIN_LEN {
        in_order(
            a.chunks_mut(CHUNK)
                .zip(b.chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, (x, y))| body(x, y, at(c))),
        )
    } else {
        let partial: Vec<f64> = a
            .par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (x, y))| body(x, y, at(c)))
            .collect();
        in_order(partial.into_iter())
    }
}

/// Σ aᵢ bᵢ, identical on any number of threads.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    sum_chunks(a.len(), |r| {
        a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x * y).sum()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reductions_do_not_depend_on_thread_count() {
        let a: Vec<f64> = (0..100_003)
            .map(|i| ((i as f64) * 0.37).sin() * 1e3)
            .collect();
        let b: Vec<f64> = (0..100_003).map(|i| ((i as f64) * 0.11).cos()).collect();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| (dot(&a, &b), dot(&a, &a)))
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(3));
        let serial: f64 = a
            .chunks(CHUNK)
            .map(|c| c.iter().map(|x| x * x).sum::<f64>())
            .fold(0.0, |acc, x| acc + x);
        assert_eq!(one.1, serial);
        // Long enough for the parallel path, and the same partial sums as the serial one.
        let long: Vec<f64> = (0..PARALLEL_MIN_LEN + 12_345)
            .map(|i| ((i as f64) * 0.37).sin())
            .collect();
        let serial = long
            .chunks(CHUNK)
            .map(|c| c.iter().map(|x| x * x).sum::<f64>())
            .fold(0.0, |acc, x| acc + x);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| dot(&long, &long))
        };
        assert_eq!(run(1), serial);
        assert_eq!(run(2), serial);
    }
}
