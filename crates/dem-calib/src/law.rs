//! The calibration law (eqs. 2–5), its construction from a sweep, and its inverse (eq. 6).

use serde::{Deserialize, Serialize};

use crate::fit::{Fit, cubic, fit_cubic, fit_scaled_cubic, fit_tanh, tanh_law};
use crate::{CalibError, FitDefect, LawDefect, TargetDefect, Unreachable};

/// One virtual tensile test of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    /// The coordination number of the sample (the grid value it was built for).
    pub cn: f64,
    /// Beam Young's modulus E_m, Pa.
    pub micro_young_modulus: f64,
    /// Beam radius ratio r_m.
    pub radius_ratio: f64,
    /// Measured macroscopic Young's modulus E_M, Pa.
    pub young_modulus: f64,
    /// Measured macroscopic Poisson's ratio ν_M.
    pub poisson_ratio: f64,
    /// Which random sample (packing) of the grid point this was measured on.
    pub sample: u32,
}

/// Where a law comes from: enough to rebuild it, and to tell whether it applies.
///
/// A law only holds for the tensile-test protocol it was made with (boundary conditions,
/// measurement region, cn definition, packing): [`CalibrationLaw::protocol_differences`]
/// says what differs when it is applied elsewhere.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Boundary conditions and measurement, e.g. "axial-ends; E from end reaction/bounding-box
    /// area; nu from lateral faces, whole length".
    pub protocol: String,
    /// How cn is counted, e.g. "2·bonds/elements over the whole sample".
    pub cn_definition: String,
    /// Packing algorithm and settings.
    pub packing: String,
    /// Elements per sample.
    pub elements_per_sample: usize,
    /// Random samples per grid point.
    pub samples_per_point: usize,
    /// The packing seeds used.
    pub seeds: Vec<u64>,
    /// Code version that made the law.
    pub code_version: String,
}

/// The 32 coefficients of the law and the range they were fitted on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationLaw {
    /// g1 for a₁, b₁, c₁, d₁: each [A, B, C, D] of A + B tanh(C (cn − 7) + D).
    pub g1: [[f64; 4]; 4],
    /// g2 for a₂, b₂, c₂, d₂: each [A, B, C, D] of A + B cn + C cn² + D cn³.
    pub g2: [[f64; 4]; 4],
    /// The cn range of the sweep.
    pub cn_range: [f64; 2],
    /// The r_m range of the sweep.
    pub radius_ratio_range: [f64; 2],
    /// Where the law comes from.
    pub provenance: Provenance,
}

/// The fits behind a law, for reports and figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFits {
    /// Per cn: f1 (ν_M vs r_m) and f2 (E_M vs E_m, r_m).
    pub per_cn: Vec<PerCnFit>,
    /// g1 fits of a₁..d₁ across cn.
    pub g1: Vec<Fit>,
    /// g2 fits of a₂..d₂ across cn.
    pub g2: Vec<Fit>,
    /// The paper's criteria, checked.
    pub criteria: Criteria,
}

/// f1 and f2 at one cn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerCnFit {
    /// Coordination number.
    pub cn: f64,
    /// ν_M = a₁ + b₁ r + c₁ r² + d₁ r³.
    pub f1: Fit,
    /// E_M = E_m (a₂ + b₂ r + c₂ r² + d₂ r³).
    pub f2: Fit,
    /// Largest relative deviation of E_M/E_m between E_m values at the same (r_m, sample):
    /// how linear E_M is in E_m (measured, not assumed).
    pub linearity_deviation: f64,
}

/// The paper's criteria for the f1 and f2 fits (section IV-A) and the g fits (IV-C).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Criteria {
    /// f1 criteria.
    pub f1: FitCriteria,
    /// f2 criteria.
    pub f2: FitCriteria,
    /// Smallest R² over the eight coefficient laws g1, g2 (criterion IV-C 1: ≥ 0.98).
    pub g_min_r_squared: f64,
}

/// Criteria 1–5 of section IV-A for one family of per-cn fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitCriteria {
    /// 1) smallest R² over cn (≥ 0.98 required).
    pub min_r_squared: f64,
    /// 2) largest relative residual over cn (< 1 % required), as a fraction.
    pub max_rel_residual: f64,
    /// 3) criteria 1 and 2 hold at every cn.
    pub holds_for_all_cn: bool,
    /// 4) whether a quadratic (one coefficient fewer) would also satisfy 1–3: if so, the
    ///    cubic is not the smallest form (the paper's form is kept either way).
    pub quadratic_suffices: bool,
    /// 5) the coefficients evolve smoothly with cn: their g laws reach R² ≥ 0.98.
    pub smooth_in_cn: bool,
}

/// What the inverse returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MicroParameters {
    /// Beam Young's modulus E_m, Pa.
    pub micro_young_modulus: f64,
    /// Beam radius ratio r_m.
    pub radius_ratio: f64,
    /// Non-fatal remarks (extrapolation).
    pub warnings: Vec<String>,
}

const R2_MIN: f64 = 0.98;
const RESIDUAL_MAX: f64 = 0.01;

impl CalibrationLaw {
    /// (a₁, b₁, c₁, d₁) at `cn`.
    pub fn f1_coefficients(&self, cn: f64) -> [f64; 4] {
        self.g1.map(|p| tanh_law(&p, cn))
    }

    /// (a₂, b₂, c₂, d₂) at `cn`.
    pub fn f2_coefficients(&self, cn: f64) -> [f64; 4] {
        self.g2.map(|p| cubic(&p, cn))
    }

    /// ν_M predicted at (cn, r_m).
    pub fn poisson_ratio(&self, cn: f64, radius_ratio: f64) -> f64 {
        cubic(&self.f1_coefficients(cn), radius_ratio)
    }

    /// E_M predicted at (cn, E_m, r_m), Pa.
    pub fn young_modulus(&self, cn: f64, micro_young_modulus: f64, radius_ratio: f64) -> f64 {
        micro_young_modulus * cubic(&self.f2_coefficients(cn), radius_ratio)
    }

    /// Checks that the law can be used as it stands: every coefficient finite, both fitted
    /// ranges finite, positive and ordered, and on a grid over the fitted (cn, r_m) domain a
    /// Poisson's ratio inside (−1, 0.5) and a stiffness ratio E_M/E_m that is positive and
    /// grows with r_m (a thicker beam cannot make the sample softer; the inverse relies on
    /// it). A law read from a file that someone edited, truncated or filled with NaN fails
    /// here, with the coefficient or the point named, before anything is computed from it.
    ///
    /// # Errors
    /// [`CalibError::Law`] with the first [`LawDefect`] found.
    pub fn check(&self) -> Result<(), CalibError> {
        const ROWS: [&str; 4] = ["a", "b", "c", "d"];
        for (family, rows) in [("g1", &self.g1), ("g2", &self.g2)] {
            for (row, values) in rows.iter().enumerate() {
                for (column, &value) in values.iter().enumerate() {
                    if !value.is_finite() {
                        return Err(LawDefect::NonFiniteCoefficient {
                            family,
                            row: ROWS[row],
                            column,
                            value,
                        }
                        .into());
                    }
                }
            }
        }
        for (name, [lo, hi]) in [
            ("cn_range", self.cn_range),
            ("radius_ratio_range", self.radius_ratio_range),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
                return Err(LawDefect::BadRange { name, lo, hi }.into());
            }
        }
        // Fine enough to see a fitted cubic turn inside the range (it has at most two
        // turning points), cheap enough to run on every read.
        const GRID: usize = 32;
        let at = |[lo, hi]: [f64; 2], k: usize| lo + (hi - lo) * k as f64 / GRID as f64;
        for i in 0..=GRID {
            let cn = at(self.cn_range, i);
            let (f1, f2) = (self.f1_coefficients(cn), self.f2_coefficients(cn));
            let mut previous: Option<(f64, f64)> = None;
            for k in 0..=GRID {
                let r = at(self.radius_ratio_range, k);
                let nu = cubic(&f1, r);
                if !(nu > -1.0 && nu < 0.5) {
                    return Err(LawDefect::PoissonRatioOutOfRange {
                        cn,
                        radius_ratio: r,
                        poisson_ratio: nu,
                    }
                    .into());
                }
                let ratio = cubic(&f2, r);
                if !(ratio > 0.0 && ratio.is_finite()) {
                    return Err(LawDefect::StiffnessNotPositive {
                        cn,
                        radius_ratio: r,
                        ratio,
                    }
                    .into());
                }
                if let Some((r_before, before)) = previous
                    && ratio < before
                {
                    return Err(LawDefect::StiffnessFallsWithRadius {
                        cn,
                        radius_ratios: [r_before, r],
                        ratios: [before, ratio],
                    }
                    .into());
                }
                previous = Some((r, ratio));
            }
        }
        Ok(())
    }

    /// Eq. 6: the (E_m, r_m) that give `young_modulus` (Pa) and `poisson_ratio` at `cn`.
    ///
    /// The root of f1(r) = ν is searched only inside the fitted r_m range (bracketed, then
    /// bisected to round-off), so it cannot wander. A cn outside the fitted range, or a ν the
    /// law cannot reach there, is an error stating the reachable range, unless `extrapolate`
    /// is set — then the r_m search widens to [0.5·r_min, 1.5·r_max] and a warning says so.
    pub fn inverse(
        &self,
        young_modulus: f64,
        poisson_ratio: f64,
        cn: f64,
        extrapolate: bool,
    ) -> Result<MicroParameters, CalibError> {
        if !(young_modulus.is_finite() && young_modulus > 0.0) {
            return Err(TargetDefect::YoungModulus { young_modulus }.into());
        }
        if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
            return Err(TargetDefect::PoissonRatio { poisson_ratio }.into());
        }
        let mut warnings = vec![];
        let [cn_lo, cn_hi] = self.cn_range;
        if !(cn_lo..=cn_hi).contains(&cn) {
            if !extrapolate {
                return Err(Unreachable::CoordinationOutsideRange {
                    cn,
                    range: self.cn_range,
                }
                .into());
            }
            warnings.push(format!(
                "cn = {cn} extrapolated beyond the fitted range [{cn_lo}, {cn_hi}]"
            ));
        }
        let [r_lo, r_hi] = self.radius_ratio_range;
        let (lo, hi) = if extrapolate {
            (0.5 * r_lo, 1.5 * r_hi)
        } else {
            (r_lo, r_hi)
        };
        let f1 = self.f1_coefficients(cn);
        let g = |r: f64| cubic(&f1, r) - poisson_ratio;
        // Bracket on a fine grid, take the root nearest the middle of the range if several.
        const SAMPLES: usize = 400;
        let grid: Vec<f64> = (0..=SAMPLES)
            .map(|k| lo + (hi - lo) * k as f64 / SAMPLES as f64)
            .collect();
        let mut brackets = vec![];
        for w in grid.windows(2) {
            let (ga, gb) = (g(w[0]), g(w[1]));
            if ga == 0.0 || ga.signum() != gb.signum() {
                brackets.push((w[0], w[1]));
            }
        }
        if g(hi) == 0.0 {
            brackets.push((hi, hi));
        }
        let Some(&(mut a, mut b)) = brackets.iter().min_by(|x, y| {
            let mid = 0.5 * (lo + hi);
            (x.0 - mid).abs().total_cmp(&(y.0 - mid).abs())
        }) else {
            let values: Vec<f64> = grid.iter().map(|&r| cubic(&f1, r)).collect();
            let (vmin, vmax) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            return Err(Unreachable::PoissonRatio {
                poisson_ratio,
                cn,
                reachable: [vmin, vmax],
                radius_ratios: [lo, hi],
            }
            .into());
        };
        if brackets.len() > 1 {
            warnings.push(format!("f1(r_m) = {poisson_ratio} has {} roots at cn = {cn}; took r_m nearest the middle of the range", brackets.len()));
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if g(a).signum() == g(m).signum() && g(m) != 0.0 {
                a = m;
            } else {
                b = m;
            }
        }
        let r = if g(a).abs() <= g(b).abs() { a } else { b };
        if !(r_lo..=r_hi).contains(&r) {
            warnings.push(format!(
                "r_m = {r:.4} extrapolated beyond the fitted range [{r_lo}, {r_hi}]"
            ));
        }
        let ratio = cubic(&self.f2_coefficients(cn), r);
        if ratio.is_nan() || ratio <= 0.0 {
            return Err(Unreachable::ModulusRatio {
                ratio,
                cn,
                radius_ratio: r,
            }
            .into());
        }
        Ok(MicroParameters {
            micro_young_modulus: young_modulus / ratio,
            radius_ratio: r,
            warnings,
        })
    }

    /// What differs between this law's provenance and the protocol it is applied with;
    /// empty when they match.
    pub fn protocol_differences(&self, protocol: &str, cn_definition: &str) -> Vec<String> {
        let mut out = vec![];
        if self.provenance.protocol != protocol {
            out.push(format!(
                "the law was made with protocol \"{}\" but is applied with \"{protocol}\"",
                self.provenance.protocol
            ));
        }
        if self.provenance.cn_definition != cn_definition {
            out.push(format!(
                "the law counts cn as \"{}\" but the sample as \"{cn_definition}\"",
                self.provenance.cn_definition
            ));
        }
        out
    }
}

/// Fits f1 and f2 per cn, then g1 and g2 across cn: the law and the fits behind it.
pub fn calibrate(
    points: &[CalibrationPoint],
    provenance: Provenance,
) -> Result<(CalibrationLaw, CalibrationFits), CalibError> {
    if points.is_empty() {
        return Err(FitDefect::NoPoints.into());
    }
    if let Some(p) = points.iter().find(|p| {
        ![
            p.cn,
            p.micro_young_modulus,
            p.radius_ratio,
            p.young_modulus,
            p.poisson_ratio,
        ]
        .iter()
        .all(|v| v.is_finite())
    }) {
        return Err(FitDefect::NonFinitePoint(*p).into());
    }
    let mut cns: Vec<f64> = points.iter().map(|p| p.cn).collect();
    cns.sort_by(f64::total_cmp);
    cns.dedup();
    if cns.len() < 5 {
        return Err(FitDefect::TooFewCoordinations {
            distinct: cns.len(),
        }
        .into());
    }
    let mut per_cn = vec![];
    let mut quadratic_ok = [true, true];
    for &cn in &cns {
        let at: Vec<&CalibrationPoint> = points.iter().filter(|p| p.cn == cn).collect();
        let r: Vec<f64> = at.iter().map(|p| p.radius_ratio).collect();
        let nu: Vec<f64> = at.iter().map(|p| p.poisson_ratio).collect();
        let em: Vec<f64> = at.iter().map(|p| p.micro_young_modulus).collect();
        let e: Vec<f64> = at.iter().map(|p| p.young_modulus).collect();
        let f1 = fit_cubic(&r, &nu)?;
        let f2 = fit_scaled_cubic(&r, &em, &e)?;
        // Criterion 4: would one coefficient fewer do?
        let q1 = fit_cubic_with_zero_top(&r, &nu, None)?;
        let q2 = fit_cubic_with_zero_top(&r, &e, Some(&em))?;
        quadratic_ok[0] &= q1.0 >= R2_MIN && q1.1 < RESIDUAL_MAX;
        quadratic_ok[1] &= q2.0 >= R2_MIN && q2.1 < RESIDUAL_MAX;
        // Linearity in E_m: on one sample at one r_m, E_M/E_m should not depend on E_m.
        let mut linearity_deviation: f64 = 0.0;
        for p in &at {
            for q in &at {
                if p.sample == q.sample && p.radius_ratio == q.radius_ratio {
                    let (a, b) = (
                        p.young_modulus / p.micro_young_modulus,
                        q.young_modulus / q.micro_young_modulus,
                    );
                    linearity_deviation = linearity_deviation.max((a - b).abs() / a.abs());
                }
            }
        }
        per_cn.push(PerCnFit {
            cn,
            f1,
            f2,
            linearity_deviation,
        });
    }
    let coeff = |which: usize, k: usize| -> Vec<f64> {
        per_cn
            .iter()
            .map(|f| {
                if which == 1 {
                    f.f1.params[k]
                } else {
                    f.f2.params[k]
                }
            })
            .collect()
    };
    let g1: Vec<Fit> = (0..4)
        .map(|k| fit_tanh(&cns, &coeff(1, k)))
        .collect::<Result<_, _>>()?;
    let g2: Vec<Fit> = (0..4)
        .map(|k| fit_cubic(&cns, &coeff(2, k)))
        .collect::<Result<_, _>>()?;
    let family = |which: usize, g: &[Fit]| {
        let fits: Vec<&Fit> = per_cn
            .iter()
            .map(|f| if which == 1 { &f.f1 } else { &f.f2 })
            .collect();
        let min_r_squared = fits
            .iter()
            .map(|f| f.stats.r_squared)
            .fold(f64::INFINITY, f64::min);
        let max_rel_residual = fits
            .iter()
            .map(|f| f.stats.max_rel_residual)
            .fold(0.0, f64::max);
        FitCriteria {
            min_r_squared,
            max_rel_residual,
            holds_for_all_cn: min_r_squared >= R2_MIN && max_rel_residual < RESIDUAL_MAX,
            quadratic_suffices: quadratic_ok[which - 1],
            smooth_in_cn: g.iter().all(|f| f.stats.r_squared >= R2_MIN),
        }
    };
    let criteria = Criteria {
        f1: family(1, &g1),
        f2: family(2, &g2),
        g_min_r_squared: g1
            .iter()
            .chain(&g2)
            .map(|f| f.stats.r_squared)
            .fold(f64::INFINITY, f64::min),
    };
    let to4 = |f: &Fit| [f.params[0], f.params[1], f.params[2], f.params[3]];
    let r_lo = points
        .iter()
        .map(|p| p.radius_ratio)
        .fold(f64::INFINITY, f64::min);
    let r_hi = points
        .iter()
        .map(|p| p.radius_ratio)
        .fold(f64::NEG_INFINITY, f64::max);
    let law = CalibrationLaw {
        g1: [to4(&g1[0]), to4(&g1[1]), to4(&g1[2]), to4(&g1[3])],
        g2: [to4(&g2[0]), to4(&g2[1]), to4(&g2[2]), to4(&g2[3])],
        cn_range: [cns[0], cns[cns.len() - 1]],
        radius_ratio_range: [r_lo, r_hi],
        provenance,
    };
    Ok((
        law,
        CalibrationFits {
            per_cn,
            g1,
            g2,
            criteria,
        },
    ))
}

/// R² and largest relative residual of the quadratic (d = 0) version of f1 or f2.
fn fit_cubic_with_zero_top(
    r: &[f64],
    y: &[f64],
    scale: Option<&[f64]>,
) -> Result<(f64, f64), CalibError> {
    let n = r.len();
    let s = |i: usize| scale.map_or(1.0, |s| s[i]);
    let design: Vec<f64> = (0..n)
        .flat_map(|i| [s(i), s(i) * r[i], s(i) * r[i] * r[i]])
        .collect();
    let c = crate::linalg::least_squares(&design, n, 3, y).ok_or(FitDefect::RankDeficient {
        what: "quadratic check",
        points: n,
        coefficients: 3,
    })?;
    let fitted: Vec<f64> = (0..n)
        .map(|i| (0..3).map(|k| design[i * 3 + k] * c[k]).sum())
        .collect();
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_res: f64 = y.iter().zip(&fitted).map(|(a, b)| (a - b).powi(2)).sum();
    let rel = y
        .iter()
        .zip(&fitted)
        .map(|(a, b)| ((a - b) / a).abs())
        .fold(0.0, f64::max);
    Ok((
        if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            1.0
        },
        rel,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A law shaped like the cohesive-beam data: ν falls with r_m, E_M/E_m grows.
    fn law() -> CalibrationLaw {
        CalibrationLaw {
            g1: [
                [0.26, 0.01, 0.5, 0.0],
                [-0.05, -0.02, 0.4, 0.1],
                [-0.08, 0.01, 0.6, 0.0],
                [0.02, 0.005, 0.5, 0.2],
            ],
            g2: [
                [0.001, 0.0001, 0.0, 0.0],
                [0.002, 0.0005, 0.0, 0.0],
                [0.05, 0.03, -0.001, 0.0],
                [-0.01, 0.001, 0.0, 0.0],
            ],
            cn_range: [5.5, 13.0],
            radius_ratio_range: [0.2, 1.0],
            provenance: Provenance::default(),
        }
    }

    #[test]
    fn inverse_round_trips_through_the_law() {
        let law = law();
        for cn in [5.5, 6.0, 7.3, 10.0, 13.0] {
            for r in [0.21, 0.35, 0.5, 0.77, 0.99] {
                let nu = law.poisson_ratio(cn, r);
                let e = law.young_modulus(cn, 600e9, r);
                let micro = law.inverse(e, nu, cn, false).unwrap();
                assert!(
                    (micro.radius_ratio - r).abs() < 1e-10,
                    "cn {cn}: r {} vs {r}",
                    micro.radius_ratio
                );
                assert!((micro.micro_young_modulus / 600e9 - 1.0).abs() < 1e-10);
                assert!((law.poisson_ratio(cn, micro.radius_ratio) - nu).abs() < 1e-12);
                assert!(micro.warnings.is_empty());
            }
        }
    }

    #[test]
    fn unreachable_targets_name_the_reachable_range() {
        let law = law();
        let err = law.inverse(72e9, 0.45, 7.0, false).unwrap_err();
        assert!(
            matches!(
                err,
                CalibError::Unreachable(Unreachable::PoissonRatio { .. })
            ) && err.to_string().contains("the law gives ν_M in ["),
            "{err}"
        );
        let err = law.inverse(72e9, 0.23, 16.0, false).unwrap_err();
        assert!(
            err.to_string()
                .contains("outside the fitted range [5.5, 13]"),
            "{err}"
        );
        let ok = law
            .inverse(72e9, law.poisson_ratio(16.0, 0.5), 16.0, true)
            .unwrap();
        assert!(ok.warnings.iter().any(|w| w.contains("extrapolated")));
        assert!(law.inverse(-1.0, 0.2, 7.0, false).is_err());
        assert!(law.inverse(72e9, 0.5, 7.0, false).is_err());
    }

    #[test]
    fn calibrate_recovers_a_known_law() {
        let truth = law();
        let mut points = vec![];
        for i in 0..16 {
            let cn = 5.5 + 0.5 * i as f64;
            for r in [0.2, 0.4, 0.6, 0.8, 1.0] {
                for (s, em) in [500e9, 1000e9, 2500e9].into_iter().enumerate() {
                    points.push(CalibrationPoint {
                        cn,
                        micro_young_modulus: em,
                        radius_ratio: r,
                        young_modulus: truth.young_modulus(cn, em, r),
                        poisson_ratio: truth.poisson_ratio(cn, r),
                        sample: s as u32,
                    });
                }
            }
        }
        let (law, fits) = calibrate(&points, Provenance::default()).unwrap();
        assert!(fits.criteria.f1.holds_for_all_cn && fits.criteria.f2.holds_for_all_cn);
        assert!(
            fits.criteria.g_min_r_squared > 0.999_999,
            "{:?}",
            fits.g2
                .iter()
                .map(|f| (f.params.clone(), f.stats.r_squared))
                .collect::<Vec<_>>()
        );
        for cn in [5.5, 8.25, 13.0] {
            for r in [0.2, 0.6, 1.0] {
                assert!((law.poisson_ratio(cn, r) - truth.poisson_ratio(cn, r)).abs() < 1e-8);
                assert!(
                    (law.young_modulus(cn, 1e9, r) / truth.young_modulus(cn, 1e9, r) - 1.0).abs()
                        < 1e-8
                );
            }
        }
        assert_eq!(law.cn_range, [5.5, 13.0]);
    }
}
