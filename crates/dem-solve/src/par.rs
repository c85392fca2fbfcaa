//! Deterministic parallel reductions.
//!
//! rayon's `sum()` splits work where the scheduler likes, so a floating-point sum can differ
//! in its last bit between runs and thread counts. Every reduction whose result matters goes
//! through fixed chunks here: each chunk is summed in order, then the partial sums in order.

use rayon::prelude::*;

/// Elements per chunk: large enough to amortise task overhead, small enough to balance.
pub(crate) const CHUNK: usize = 4096;

/// Σ aᵢ bᵢ, identical on any number of threads.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let partial: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>())
        .collect();
    partial.iter().sum()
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
            .sum();
        assert_eq!(one.1, serial);
    }
}
