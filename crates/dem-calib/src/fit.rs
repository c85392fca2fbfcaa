//! The fits: linear least squares for the cubics, Levenberg–Marquardt for the tanh law.
//!
//! - f1 (per cn): ν_M = a₁ + b₁ r + c₁ r² + d₁ r³ — linear least squares.
//! - f2 (per cn): E_M = E_m (a₂ + b₂ r + c₂ r² + d₂ r³) — linear least squares on the
//!   design columns E_m·rᵏ (the literal form of the paper's eq. 3), weighted by 1/E_M so
//!   the relative residual is what is minimised.
//! - g1 (across cn): coe = A + B tanh(C (cn − 7) + D) — nonlinear. For fixed (C, D) the
//!   model is linear in (A, B), so a grid over (C, D) with (A, B) solved exactly (variable
//!   projection) gives a start near the global minimum; Levenberg–Marquardt on all four
//!   parameters then polishes it. C is kept positive without loss of generality:
//!   B tanh(Cx + D) = (−B) tanh(−Cx − D).
//! - g2 (across cn): coe = A + B cn + C cn² + D cn³ — linear least squares.
//!
//! Every fit reports R², the largest absolute and relative residuals, and 95 % confidence
//! half-widths of its parameters from the Student t quantile and the covariance
//! s² (JᵀJ)⁻¹ (J the design matrix, or the Jacobian at the optimum).

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::linalg::{gram, invert, least_squares};
use crate::{CalibError, FitDefect};

/// Goodness of one fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitStats {
    /// Number of data points.
    pub points: usize,
    /// Coefficient of determination 1 − SS_res/SS_tot.
    pub r_squared: f64,
    /// Largest |y − ŷ|.
    pub max_abs_residual: f64,
    /// Largest |y − ŷ| / |y| (the paper's "residual", as a fraction).
    pub max_rel_residual: f64,
    /// Root-mean-square residual.
    pub rms_residual: f64,
    /// 95 % confidence half-width of each parameter (NaN with no degrees of freedom left).
    pub ci95: Vec<f64>,
}

/// A fitted model: its parameters and how well it fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// The parameters, in the order of the model's formula.
    pub params: Vec<f64>,
    /// Goodness of fit.
    pub stats: FitStats,
}

/// The value of a cubic a + b x + c x² + d x³.
pub fn cubic(c: &[f64; 4], x: f64) -> f64 {
    c[0] + x * (c[1] + x * (c[2] + x * c[3]))
}

/// The value of the tanh law A + B tanh(C (cn − 7) + D).
pub fn tanh_law(p: &[f64; 4], cn: f64) -> f64 {
    p[0] + p[1] * (p[2] * (cn - 7.0) + p[3]).tanh()
}

fn stats(y: &[f64], fitted: &[f64], jacobian: &[f64], params: usize) -> FitStats {
    let n = y.len();
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let res: Vec<f64> = y.iter().zip(fitted).map(|(a, b)| a - b).collect();
    let ss_res: f64 = res.iter().map(|r| r * r).sum();
    let max_abs_residual = res.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let max_rel_residual = res
        .iter()
        .zip(y)
        .fold(0.0f64, |m, (r, y)| m.max(r.abs() / y.abs()));
    let dof = n.saturating_sub(params);
    let ci95 = if dof == 0 {
        vec![f64::NAN; params]
    } else {
        let s2 = ss_res / dof as f64;
        let t = StudentsT::new(0.0, 1.0, dof as f64)
            .map(|d| d.inverse_cdf(0.975))
            .unwrap_or(f64::NAN);
        match invert(&gram(jacobian, n, params), params) {
            Some(cov) => (0..params)
                .map(|k| t * (s2 * cov[k * params + k]).max(0.0).sqrt())
                .collect(),
            None => vec![f64::INFINITY; params],
        }
    };
    FitStats {
        points: n,
        // A fit exact to round-off is perfect even when the data are constant.
        r_squared: if ss_res <= 1e-28 * y.iter().map(|v| v * v).sum::<f64>() {
            1.0
        } else {
            1.0 - ss_res / ss_tot
        },
        max_abs_residual,
        max_rel_residual,
        rms_residual: (ss_res / n as f64).sqrt(),
        ci95,
    }
}

/// Linear least squares y ≈ Σ_k p_k · design(x)_k.
fn linear_fit(
    rows: usize,
    cols: usize,
    design: &[f64],
    y: &[f64],
    what: &'static str,
) -> Result<Fit, CalibError> {
    let params = least_squares(design, rows, cols, y).ok_or(FitDefect::RankDeficient {
        what,
        points: rows,
        coefficients: cols,
    })?;
    let fitted: Vec<f64> = (0..rows)
        .map(|r| (0..cols).map(|c| design[r * cols + c] * params[c]).sum())
        .collect();
    let stats = stats(y, &fitted, design, cols);
    Ok(Fit { params, stats })
}

/// y ≈ a + b x + c x² + d x³.
pub fn fit_cubic(x: &[f64], y: &[f64]) -> Result<Fit, CalibError> {
    check_points(x.len(), y.len(), 4, "cubic")?;
    let design: Vec<f64> = x.iter().flat_map(|&x| [1.0, x, x * x, x * x * x]).collect();
    linear_fit(x.len(), 4, &design, y, "cubic")
}

/// y ≈ s (a + b x + c x² + d x³): the f2 form, with s = E_m, fitted in *relative* residual.
///
/// Each equation is divided by its y, so the fit minimises Σ ((y − ŷ)/y)². E_M/E_m spans
/// two decades over the r_m grid (~0.01 at r_m = 0.1, ~2 at 1.0): an unweighted fit spends
/// its freedom on the large values and leaves errors of several per cent at small r_m,
/// where the paper's criterion (a relative residual) and the stiff-material rows of
/// Table 4 sit. For exact cubic data both weightings give the same coefficients.
pub fn fit_scaled_cubic(x: &[f64], s: &[f64], y: &[f64]) -> Result<Fit, CalibError> {
    check_points(x.len(), y.len(), 4, "scaled cubic")?;
    check_points(s.len(), y.len(), 4, "scaled cubic")?;
    if let Some(v) = y.iter().find(|v| !(v.is_finite() && **v != 0.0)) {
        return Err(FitDefect::BadWeight {
            what: "scaled cubic",
            value: *v,
        }
        .into());
    }
    let design: Vec<f64> = x
        .iter()
        .zip(s)
        .flat_map(|(&x, &s)| [s, s * x, s * x * x, s * x * x * x])
        .collect();
    let weighted: Vec<f64> = design
        .chunks(4)
        .zip(y)
        .flat_map(|(row, y)| row.iter().map(move |v| v / y.abs()).collect::<Vec<_>>())
        .collect();
    let ones: Vec<f64> = y.iter().map(|v| v.signum()).collect();
    // Coefficients and confidence intervals from the weighted problem; R² and residuals
    // reported on the data as measured.
    let relative = linear_fit(x.len(), 4, &weighted, &ones, "scaled cubic")?;
    let fitted: Vec<f64> = design
        .chunks(4)
        .map(|row| row.iter().zip(&relative.params).map(|(d, p)| d * p).sum())
        .collect();
    let mut stats = stats(y, &fitted, &design, 4);
    stats.ci95 = relative.stats.ci95;
    Ok(Fit {
        params: relative.params,
        stats,
    })
}

fn check_points(n: usize, m: usize, params: usize, what: &'static str) -> Result<(), CalibError> {
    if n != m {
        return Err(FitDefect::CountMismatch {
            what,
            abscissae: n,
            values: m,
        }
        .into());
    }
    if n < params {
        return Err(FitDefect::TooFewPoints {
            what,
            points: n,
            coefficients: params,
        }
        .into());
    }
    Ok(())
}

/// y ≈ A + B tanh(C (cn − 7) + D), by a variable-projection grid start and
/// Levenberg–Marquardt.
pub fn fit_tanh(cn: &[f64], y: &[f64]) -> Result<Fit, CalibError> {
    check_points(cn.len(), y.len(), 4, "tanh law")?;
    let n = cn.len();
    // Grid start: (A, B) exact for each (C, D).
    let mut best: Option<(f64, [f64; 4])> = None;
    for ic in 0..60 {
        let c = 0.01 * (500.0f64).powf(ic as f64 / 59.0); // 0.01 … 5
        for id in 0..41 {
            let d = -4.0 + 0.2 * id as f64;
            let design: Vec<f64> = cn
                .iter()
                .flat_map(|&x| [1.0, (c * (x - 7.0) + d).tanh()])
                .collect();
            if let Some(ab) = least_squares(&design, n, 2, y) {
                let p = [ab[0], ab[1], c, d];
                let sse: f64 = cn
                    .iter()
                    .zip(y)
                    .map(|(&x, &v)| (v - tanh_law(&p, x)).powi(2))
                    .sum();
                if best.is_none_or(|(b, _)| sse < b) {
                    best = Some((sse, p));
                }
            }
        }
    }
    let (_, start) = best.ok_or(FitDefect::NoTanhStart)?;
    let params = levenberg_marquardt(start, cn, y);
    let fitted: Vec<f64> = cn.iter().map(|&x| tanh_law(&params, x)).collect();
    let jac: Vec<f64> = cn.iter().flat_map(|&x| tanh_jacobian(&params, x)).collect();
    Ok(Fit {
        params: params.to_vec(),
        stats: stats(y, &fitted, &jac, 4),
    })
}

fn tanh_jacobian(p: &[f64; 4], cn: f64) -> [f64; 4] {
    let t = (p[2] * (cn - 7.0) + p[3]).tanh();
    let sech2 = 1.0 - t * t;
    [1.0, t, p[1] * sech2 * (cn - 7.0), p[1] * sech2]
}

/// Levenberg–Marquardt with Marquardt's diagonal scaling, for the tanh law.
pub(crate) fn levenberg_marquardt(start: [f64; 4], cn: &[f64], y: &[f64]) -> [f64; 4] {
    let n = cn.len();
    let sse = |p: &[f64; 4]| -> f64 {
        cn.iter()
            .zip(y)
            .map(|(&x, &v)| (v - tanh_law(p, x)).powi(2))
            .sum()
    };
    let mut p = start;
    let mut cost = sse(&p);
    let mut lambda = 1e-3;
    for _ in 0..1000 {
        let jac: Vec<f64> = cn.iter().flat_map(|&x| tanh_jacobian(&p, x)).collect();
        let jtj = gram(&jac, n, 4);
        let mut jtr = [0.0; 4];
        for (r, (&x, &v)) in cn.iter().zip(y).enumerate() {
            let res = v - tanh_law(&p, x);
            for k in 0..4 {
                jtr[k] += jac[r * 4 + k] * res;
            }
        }
        let mut improved = false;
        while lambda < 1e16 {
            let mut a = jtj.clone();
            for k in 0..4 {
                a[k * 4 + k] += lambda * jtj[k * 4 + k].max(1e-300);
            }
            let Some(inv) = invert(&a, 4) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = p;
            for k in 0..4 {
                trial[k] += (0..4).map(|m| inv[k * 4 + m] * jtr[m]).sum::<f64>();
            }
            let c = sse(&trial);
            if c.is_finite() && c < cost {
                let step: f64 = (0..4)
                    .map(|k| ((trial[k] - p[k]) / p[k].abs().max(1e-12)).abs())
                    .fold(0.0, f64::max);
                p = trial;
                let relative_drop = (cost - c) / cost.max(1e-300);
                cost = c;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                if step < 1e-15 || relative_drop < 1e-15 {
                    return p;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_fits_recover_known_coefficients() {
        let truth = [0.26, -0.05, 0.02, -0.03];
        let r: Vec<f64> = (0..20).map(|i| 0.2 + 0.04 * i as f64).collect();
        let nu: Vec<f64> = r.iter().map(|&x| cubic(&truth, x)).collect();
        let fit = fit_cubic(&r, &nu).unwrap();
        for (got, want) in fit.params.iter().zip(truth) {
            assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        }
        assert!((fit.stats.r_squared - 1.0).abs() < 1e-12);

        let em: Vec<f64> = (0..20).map(|i| 5e11 + 1e11 * (i % 5) as f64).collect();
        let truth2 = [0.01, 0.1, 0.3, -0.05];
        let e: Vec<f64> = r
            .iter()
            .zip(&em)
            .map(|(&x, &s)| s * cubic(&truth2, x))
            .collect();
        let fit = fit_scaled_cubic(&r, &em, &e).unwrap();
        for (got, want) in fit.params.iter().zip(truth2) {
            assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        }
    }

    #[test]
    fn lm_recovers_tanh_parameters_from_a_poor_start() {
        let truth = [0.21, -0.04, 0.6, 0.3];
        let cn: Vec<f64> = (0..16).map(|i| 5.5 + 0.5 * i as f64).collect();
        let y: Vec<f64> = cn.iter().map(|&c| tanh_law(&truth, c)).collect();
        // Directly from a poor start, without the grid.
        let p = levenberg_marquardt([0.0, 1.0, 3.0, -2.0], &cn, &y);
        let fitted: Vec<f64> = cn.iter().map(|&c| tanh_law(&p, c)).collect();
        let worst = y
            .iter()
            .zip(&fitted)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-10,
            "LM from a poor start: residual {worst:e}, params {p:?}"
        );
        // And through the public fit (grid start): the parameters themselves.
        let fit = fit_tanh(&cn, &y).unwrap();
        for (got, want) in fit.params.iter().zip(truth) {
            assert!((got - want).abs() < 1e-8, "{:?} vs {truth:?}", fit.params);
        }
    }

    #[test]
    fn confidence_intervals_cover_the_truth() {
        // Noisy cubic: the 95 % interval must contain the true coefficients in ~95 % of draws.
        let truth = [1.0, -0.5, 0.25, 0.1];
        let x: Vec<f64> = (0..30).map(|i| i as f64 / 29.0).collect();
        let mut covered = 0;
        let mut state = 12345u64;
        let mut noise = || {
            // Box–Muller on a 64-bit LCG: enough for a coverage check.
            let mut u = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos() * 0.01
        };
        let trials = 400;
        for _ in 0..trials {
            let y: Vec<f64> = x.iter().map(|&x| cubic(&truth, x) + noise()).collect();
            let fit = fit_cubic(&x, &y).unwrap();
            if (0..4).all(|k| (fit.params[k] - truth[k]).abs() <= fit.stats.ci95[k]) {
                covered += 1;
            }
        }
        // Four intervals at 95 % each: joint coverage between ~0.81 (independent) and 0.95.
        let rate = covered as f64 / trials as f64;
        assert!(rate > 0.75 && rate < 0.99, "joint coverage {rate}");
    }
}
