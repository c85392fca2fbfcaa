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
    Fit(String),
    /// The target is not a physical material.
    #[error("invalid target: {0}")]
    Target(String),
    /// The law cannot reach the target.
    #[error("unreachable target: {0}")]
    Unreachable(String),
    /// The law itself cannot be used ([`CalibrationLaw::check`]).
    #[error("unusable law: {0}")]
    Law(#[from] LawDefect),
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
