//! Cohesive Euler–Bernoulli beam bonds between spherical discrete elements (André et al. 2012,
//! GranOO's cohesive beam model).
//!
//! # What this crate owns
//!
//! One bond at a time: its parameters ([`BeamMaterial`], [`Section`]), its construction from
//! two element poses ([`BeamBond::new`]), and, for any later pose of the two elements, its
//! energy, forces and torques ([`BeamBond::load`]), tangent stiffness
//! ([`BeamBond::stiffness`]), thermal free length and failure stress
//! ([`BeamBond::failure_stress`]). The model and its sign conventions are stated in the
//! [`bond`] module. Beside it, the same law for many bonds at once ([`block`]), and the
//! poses' rotation by rotation vectors, one or many at once ([`rotation`]): kinematics, with
//! no notion of time or mass. And the softening law of a bond after its strength, regularised
//! by a fracture energy ([`softening`]), with its saw-tooth form.
//!
//! # Architecture invariant
//!
//! dem-beam knows nothing of samples, files, configs, time integration or solvers: plain
//! values in, plain values out, no allocation. Which bonds exist, how elements move, when a
//! bond breaks and what happens after are the callers' business (dem-domain, dem-solve).
//!
//! # Example
//!
//! A steel-like beam between two unit-radius elements, pulled apart by 0.1 %:
//!
//! ```
//! use dem_beam::{BeamBond, BeamMaterial, ElementPose};
//! use glam::DVec3;
//!
//! let steel = BeamMaterial::elastic(200e9, 0.5);
//! let (a, b) = (ElementPose::at(DVec3::ZERO), ElementPose::at(DVec3::new(2.0, 0.0, 0.0)));
//! let bond = BeamBond::new([a, b], [1.0, 1.0], [&steel, &steel]).unwrap();
//! let stretched = ElementPose::at(DVec3::new(2.002, 0.0, 0.0));
//! let load = bond.load([a, stretched], 0.0);
//! // N = E·S·ΔL/L with S = π (0.5 · 1)²
//! let expected = 200e9 * std::f64::consts::PI * 0.25 * 0.002 / 2.0;
//! assert!((load.axial_force - expected).abs() < 1e-9 * expected);
//! assert!((load.force[0].x - expected).abs() < 1e-9 * expected); // element 1 pulled towards 2
//! ```

pub mod block;
pub mod bond;
mod lanes;
mod material;
mod real;
pub mod rotation;
pub mod softening;
mod vec3;

pub use block::{BLOCK, BlockLoads, BondArrays, KernelIsa};
pub use bond::{BeamBond, BondLoad, ElementPose, FailureCriterion};
pub use material::{BeamMaterial, DEFAULT_BEAM_POISSON_RATIO, Section};
pub use softening::{Softening, Tooth};

/// What can go wrong when a bond is made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BeamError {
    /// A parameter is outside its physical range.
    #[error("invalid beam parameter {name} = {value}: expected {allowed}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A bond too long to soften by its fracture energy: its stress would have to fall faster
    /// than its elastic unloading (snap-back).
    #[error(
        "a bond {length} m long cannot soften by its fracture energy: bonds must be shorter than {longest} m (2 E g/σ_f²); use smaller elements"
    )]
    SnapBack {
        /// The bond's length, m.
        length: f64,
        /// The longest that can soften, m.
        longest: f64,
    },
    /// The two elements are at the same place: a bond needs a direction.
    #[error("cannot bond two elements {length} m apart: the centres must be distinct")]
    DegenerateBond {
        /// Centre distance, m.
        length: f64,
    },
}
