//! Small dense least squares: Householder QR for tall systems of a few columns.
//!
//! The fits here have at most four unknowns and a few hundred rows, so a hand-written QR is
//! exact enough (it never forms the normal equations) and avoids a dense-algebra dependency.

/// Solves min ‖A x − b‖₂ for a tall `rows × cols` matrix stored row-major in `a`.
/// Returns `None` when A is rank deficient.
pub(crate) fn least_squares(a: &[f64], rows: usize, cols: usize, b: &[f64]) -> Option<Vec<f64>> {
    assert_eq!(a.len(), rows * cols);
    assert_eq!(b.len(), rows);
    if rows < cols {
        return None;
    }
    let mut r = a.to_vec();
    let mut y = b.to_vec();
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 0..cols {
        let norm = (k..rows)
            .map(|i| r[i * cols + k].powi(2))
            .sum::<f64>()
            .sqrt();
        if norm <= 1e-13 * scale * (rows as f64).sqrt() {
            return None;
        }
        let alpha = if r[k * cols + k] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (k..rows).map(|i| r[i * cols + k]).collect();
        v[0] -= alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        if vnorm2 == 0.0 {
            continue;
        }
        for c in k..cols {
            let dot: f64 = (k..rows).map(|i| v[i - k] * r[i * cols + c]).sum();
            let f = 2.0 * dot / vnorm2;
            for i in k..rows {
                r[i * cols + c] -= f * v[i - k];
            }
        }
        let dot: f64 = (k..rows).map(|i| v[i - k] * y[i]).sum();
        let f = 2.0 * dot / vnorm2;
        for i in k..rows {
            y[i] -= f * v[i - k];
        }
    }
    let mut x = vec![0.0; cols];
    for k in (0..cols).rev() {
        let s: f64 = (k + 1..cols).map(|c| r[k * cols + c] * x[c]).sum();
        x[k] = (y[k] - s) / r[k * cols + k];
    }
    Some(x)
}

/// Inverse of a small symmetric positive-definite matrix (row-major) by Gauss–Jordan.
pub(crate) fn invert(m: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut a = m.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i * n + c].abs().total_cmp(&a[j * n + c].abs()))?;
        if a[p * n + c] == 0.0 {
            return None;
        }
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
            inv.swap(c * n + k, p * n + k);
        }
        let d = 1.0 / a[c * n + c];
        for k in 0..n {
            a[c * n + k] *= d;
            inv[c * n + k] *= d;
        }
        for r in 0..n {
            if r != c {
                let f = a[r * n + c];
                for k in 0..n {
                    a[r * n + k] -= f * a[c * n + k];
                    inv[r * n + k] -= f * inv[c * n + k];
                }
            }
        }
    }
    Some(inv)
}

/// JᵀJ of a row-major `rows × cols` matrix.
pub(crate) fn gram(j: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut g = vec![0.0; cols * cols];
    for r in 0..rows {
        for a in 0..cols {
            for b in 0..cols {
                g[a * cols + b] += j[r * cols + a] * j[r * cols + b];
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_an_exact_fit() {
        // y = 1 − 2x + 0.5x² on 7 points, with an exactly representable answer.
        let xs = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
        let a: Vec<f64> = xs.iter().flat_map(|&x| [1.0, x, x * x]).collect();
        let b: Vec<f64> = xs.iter().map(|&x| 1.0 - 2.0 * x + 0.5 * x * x).collect();
        let c = least_squares(&a, 7, 3, &b).unwrap();
        for (got, want) in c.iter().zip([1.0, -2.0, 0.5]) {
            assert!((got - want).abs() < 1e-13);
        }
        // Rank deficient: two equal columns.
        let a: Vec<f64> = xs.iter().flat_map(|&x| [x, x]).collect();
        assert!(least_squares(&a, 7, 2, &b).is_none());
    }

    #[test]
    fn invert_inverts() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let inv = invert(&m, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| m[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((v - f64::from(i == j)).abs() < 1e-14);
            }
        }
    }
}
