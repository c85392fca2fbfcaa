//! The experiment runner: TOML experiment files, the `dem` command line, tables, figures.
//!
//! # What this crate owns
//!
//! Everything that touches the outside world: reading and validating experiment files
//! ([`config`]), running experiments ([`calibration`], [`validation`], …) into an output
//! folder with results written atomically and sweeps that resume and shard ([`store`],
//! [`run`]), snapshots and logs written while coolings run ([`snapshots`]), calibration-law
//! files ([`law_file`]), Hashin–Shtrikman bounds for the reports
//! ([`bounds`]), and `dem bench` with the sample it times ([`mod@bench`]). The studies of the code
//! that only the xtasks run (accuracy, stability, size dependence) live in dem-studies.
//!
//! # Architecture invariant
//!
//! This is the only product crate that opens files, parses TOML or reads the command line
//! (dem-studies, which the xtasks run, builds on it). It holds no physics of its own beyond
//! bookkeeping: packings come from dem-domain, mechanics from dem-solve and dem-beam, fits
//! from dem-calib. The `dem` binary is a thin shell over it.
//!
//! # Example
//!
//! Hashin–Shtrikman bounds for the study's glass and alumina at 30 % alumina:
//!
//! ```
//! use dem_exp::bounds::{hashin_shtrikman, Isotropic};
//! let glass = Isotropic { young_modulus: 72e9, poisson_ratio: 0.23 };
//! let alumina = Isotropic { young_modulus: 340e9, poisson_ratio: 0.24 };
//! let b = hashin_shtrikman(glass, alumina, 0.30);
//! assert!((b.lower.young_modulus / 1e9 - 106.89).abs() < 0.01);
//! ```

pub mod bench;
pub mod bounds;
pub mod calibration;
pub mod config;
mod error;
pub mod experiment;
pub mod footprint;
pub mod fraction;
pub mod law_file;
pub mod merge;
pub mod plot;
pub mod protocol;
pub mod provenance;
pub mod reproduce;
pub mod run;
pub mod runtime;
pub mod samples;
pub mod saved;
pub mod snapshots;
pub mod specimen;
pub mod store;
pub mod tensile;
pub mod validation;

/// The code version recorded in every result.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub use error::{Allowed, CsvProblem, ExpError, Problem};
