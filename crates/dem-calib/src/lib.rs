//! Calibration laws linking the beam parameters (E_m, r_m) and the coordination number cn to
//! the macroscopic E_M and ν_M of a bonded DEM sample (Nguyen, André & Huger 2019; the seed
//! paper's section IV).
//!
//! # What this crate owns
//!
//! The fits of eqs. 2–5 ([`fit`]), the law with its 32 coefficients and provenance
//! ([`CalibrationLaw`]), its construction from a sweep ([`calibrate`]) with the paper's
//! criteria checked, and the inverse of eq. 6 ([`CalibrationLaw::inverse`]).
//!
//! # Architecture invariant
//!
//! dem-calib is pure numerics on plain data: it knows nothing of samples, solvers, files or
//! TOML (the law derives serde traits; dem-exp writes it). It runs no tensile test: the sweep
//! that produces [`CalibrationPoint`]s is the experiment runner's job.
//!
//! # Example
//!
//! Synthetic sweep data from a known law, fitted back and inverted:
//!
//! ```
//! use dem_calib::{calibrate, CalibrationPoint, Provenance};
//!
//! let mut points = vec![];
//! for i in 0..16 {
//!     let cn = 5.5 + 0.5 * i as f64;
//!     for r in [0.2, 0.4, 0.6, 0.8, 1.0] {
//!         let nu = 0.25 - 0.1 * r * (1.0 + 0.05 * (cn - 7.0)).tanh() - 0.01 * r * r * r;
//!         let ratio = 0.01 * cn * r * r + 0.002 * r;
//!         for em in [500e9, 1500e9] {
//!             points.push(CalibrationPoint { cn, micro_young_modulus: em, radius_ratio: r,
//!                 young_modulus: em * ratio, poisson_ratio: nu, sample: 0 });
//!         }
//!     }
//! }
//! let (law, fits) = calibrate(&points, Provenance::default()).unwrap();
//! assert!(fits.criteria.f2.holds_for_all_cn);
//! let micro = law.inverse(72e9, 0.2, 7.0, false).unwrap();
//! assert!((law.poisson_ratio(7.0, micro.radius_ratio) - 0.2).abs() < 1e-10);
//! ```

pub mod direct;
pub mod fit;
mod law;
mod linalg;

pub use direct::{DirectCalibration, Probe, calibrate_directly};
pub use fit::{Fit, FitStats};
pub use law::{
    CalibrationFits, CalibrationLaw, CalibrationPoint, Criteria, FitCriteria, MicroParameters,
    PerCnFit, Provenance, calibrate,
};

/// What can go wrong in a fit or an inversion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    /// The data cannot be fitted.
    #[error("fit failed: {0}")]
    Fit(#[from] FitDefect),
    /// The target is not a physical material.
    #[error("invalid target: {0}")]
    Target(#[from] TargetDefect),
    /// The law cannot reach the target.
    #[error("unreachable target: {0}")]
    Unreachable(#[from] Unreachable),
    /// The law itself cannot be used ([`CalibrationLaw::check`]).
    #[error("unusable law: {0}")]
    Law(#[from] LawDefect),
}

/// Why data cannot be fitted ([`CalibError::Fit`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitDefect {
    /// No calibration point at all.
    #[error("no calibration points")]
    NoPoints,
    /// A point with a NaN or infinite value.
    #[error("a calibration point is not finite: {0:?}")]
    NonFinitePoint(CalibrationPoint),
    /// Fewer coordination numbers than the cn laws have coefficients, plus one for a residual.
    #[error(
        "{distinct} distinct cn values cannot determine the 4-parameter g laws with a residual (need ≥ 5)"
    )]
    TooFewCoordinations {
        /// Distinct cn values in the data.
        distinct: usize,
    },
    /// Abscissae and values of different counts.
    #[error("{what}: {abscissae} abscissae but {values} values")]
    CountMismatch {
        /// The fit.
        what: &'static str,
        /// Abscissae given.
        abscissae: usize,
        /// Values given.
        values: usize,
    },
    /// Fewer points than coefficients.
    #[error("{what}: {points} points cannot determine {coefficients} coefficients")]
    TooFewPoints {
        /// The fit.
        what: &'static str,
        /// Points given.
        points: usize,
        /// Coefficients of the form.
        coefficients: usize,
    },
    /// Points that do not determine the coefficients (collinear, repeated).
    #[error(
        "{what}: the data cannot determine {coefficients} coefficients from {points} points (rank deficient)"
    )]
    RankDeficient {
        /// The fit.
        what: &'static str,
        /// Points given.
        points: usize,
        /// Coefficients of the form.
        coefficients: usize,
    },
    /// A value that cannot weigh a relative residual (zero or not finite).
    #[error("{what}: a value {value} cannot weigh a relative residual")]
    BadWeight {
        /// The fit.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// No start of the tanh search fits the data.
    #[error("tanh law: no starting point fits the data")]
    NoTanhStart,
}

/// Why a target is not a physical material, or a search not a usable one
/// ([`CalibError::Target`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TargetDefect {
    /// E_M that is not a positive number.
    #[error("Young's modulus {young_modulus} Pa must be positive")]
    YoungModulus {
        /// The value, Pa.
        young_modulus: f64,
    },
    /// ν_M outside (−1, 0.5).
    #[error("Poisson's ratio {poisson_ratio} must lie in (-1, 0.5)")]
    PoissonRatio {
        /// The value.
        poisson_ratio: f64,
    },
    /// A direct calibration whose start or bounds are not usable.
    #[error("r_m start {start} must lie in the bounds [{}, {}] with 0 < lo < hi", bounds.0, bounds.1)]
    SearchStart {
        /// The start, r_m.
        start: f64,
        /// The bounds, r_m.
        bounds: (f64, f64),
    },
}

/// Why a law or a search cannot reach a target ([`CalibError::Unreachable`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unreachable {
    /// A cn beyond the law's range, without extrapolation.
    #[error(
        "cn = {cn} lies outside the fitted range [{}, {}] (pass the extrapolate option to go beyond it)",
        range[0], range[1]
    )]
    CoordinationOutsideRange {
        /// The cn asked.
        cn: f64,
        /// The fitted range.
        range: [f64; 2],
    },
    /// ν_M that f1 does not take at this cn.
    #[error(
        "ν_M = {poisson_ratio} cannot be reached at cn = {cn}: the law gives ν_M in [{:.4}, {:.4}] for r_m in [{}, {}]",
        reachable[0], reachable[1], radius_ratios[0], radius_ratios[1]
    )]
    PoissonRatio {
        /// The target ν_M.
        poisson_ratio: f64,
        /// The cn.
        cn: f64,
        /// The ν_M the law gives over the searched r_m.
        reachable: [f64; 2],
        /// The r_m searched.
        radius_ratios: [f64; 2],
    },
    /// f2 not positive at the r_m found.
    #[error("the law gives E_M/E_m = {ratio} ≤ 0 at cn = {cn}, r_m = {radius_ratio}")]
    ModulusRatio {
        /// The ratio.
        ratio: f64,
        /// The cn.
        cn: f64,
        /// The r_m.
        radius_ratio: f64,
    },
    /// A direct calibration that used its tensile tests.
    #[error(
        "ν_M = {poisson_ratio} not reached within {probes} tensile tests (last ν_M = {last_poisson_ratio:.5} at r_m = {last_radius_ratio:.5})"
    )]
    ProbesUsed {
        /// The target ν_M.
        poisson_ratio: f64,
        /// Tests allowed.
        probes: usize,
        /// ν_M of the last test.
        last_poisson_ratio: f64,
        /// r_m of the last test.
        last_radius_ratio: f64,
    },
    /// A direct calibration where ν_M does not move with r_m.
    #[error("ν_M does not change with r_m near {radius_ratio:.4}: cannot aim for {poisson_ratio}")]
    FlatPoissonRatio {
        /// The target ν_M.
        poisson_ratio: f64,
        /// r_m of the last test.
        radius_ratio: f64,
    },
    /// A direct calibration whose next step leaves the bounds.
    #[error(
        "ν_M = {poisson_ratio} needs r_m = {needs:.4}, outside [{}, {}] (ν_M near the last probes: {:.4}–{:.4})",
        bounds.0, bounds.1, near[0], near[1]
    )]
    OutsideBounds {
        /// The target ν_M.
        poisson_ratio: f64,
        /// The r_m the secant asks for.
        needs: f64,
        /// The bounds, r_m.
        bounds: (f64, f64),
        /// ν_M of the last two tests, low then high.
        near: [f64; 2],
    },
}

/// What makes a calibration law unusable ([`CalibrationLaw::check`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LawDefect {
    /// A coefficient is NaN or infinite.
    #[error("coefficient {family} row {row} (the {row}{n} law), entry {column}, is {value}", n = if *family == "g1" { 1 } else { 2 })]
    NonFiniteCoefficient {
        /// `g1` or `g2`.
        family: &'static str,
        /// Which of the per-cn coefficients the row gives: `a`, `b`, `c` or `d`.
        row: &'static str,
        /// The entry of the row, 0..4.
        column: usize,
        /// What it holds.
        value: f64,
    },
    /// A fitted range is not finite, not positive, or not ordered.
    #[error("{name} = [{lo}, {hi}] must be two finite positive numbers, the smaller first")]
    BadRange {
        /// `cn_range` or `radius_ratio_range`.
        name: &'static str,
        /// Its first entry.
        lo: f64,
        /// Its second entry.
        hi: f64,
    },
    /// ν_M leaves (−1, 0.5) inside the fitted domain.
    #[error(
        "the law gives nu_M = {poisson_ratio} at cn = {cn}, r_m = {radius_ratio}, outside (-1, 0.5)"
    )]
    PoissonRatioOutOfRange {
        /// Where, cn.
        cn: f64,
        /// Where, r_m.
        radius_ratio: f64,
        /// What the law gives.
        poisson_ratio: f64,
    },
    /// E_M/E_m is not positive inside the fitted domain.
    #[error(
        "the law gives E_M/E_m = {ratio} at cn = {cn}, r_m = {radius_ratio}: it must be positive"
    )]
    StiffnessNotPositive {
        /// Where, cn.
        cn: f64,
        /// Where, r_m.
        radius_ratio: f64,
        /// What the law gives.
        ratio: f64,
    },
    /// E_M/E_m falls as r_m grows inside the fitted domain.
    #[error("the law's E_M/E_m falls from {} to {} as r_m grows from {} to {} at cn = {cn}: it must grow with the beam radius", ratios[0], ratios[1], radius_ratios[0], radius_ratios[1])]
    StiffnessFallsWithRadius {
        /// Where, cn.
        cn: f64,
        /// The two neighbouring r_m of the check's grid.
        radius_ratios: [f64; 2],
        /// E_M/E_m at each.
        ratios: [f64; 2],
    },
}
