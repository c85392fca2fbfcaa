//! The microscopic parameters of one phase and the cross-section they give a beam.

use crate::BeamError;

/// The default beam Poisson ratio ν_μ.
///
/// André et al. (2012) found that ν_μ has a negligible effect on the macroscopic response
/// (it only enters the torsion stiffness through G_μ = E_μ / 2(1+ν_μ)); GranOO's beam
/// conversion takes only E_μ and the radius ratio, so it fixes ν_μ to a default. 0.3 is that
/// customary value. Changing it moves ν_M by well under 0.001.
pub const DEFAULT_BEAM_POISSON_RATIO: f64 = 0.3;

/// The microscopic ("m") parameters of one phase: what every beam end in that phase uses.
///
/// These are *calibrated* values, not the material's macroscopic E, ν and strength: the
/// calibration laws turn the latter into the former.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamMaterial {
    /// Beam Young's modulus E_μ, Pa.
    pub young_modulus: f64,
    /// Beam Poisson ratio ν_μ (torsion only), dimensionless; see [`DEFAULT_BEAM_POISSON_RATIO`].
    pub poisson_ratio: f64,
    /// Radius ratio r_m = r_μ / R̄, with R̄ the mean radius of the two bonded elements.
    pub radius_ratio: f64,
    /// Linear thermal expansion coefficient α_μ, 1/K (the paper's eq. 1: α_μ = α_M).
    pub thermal_expansion: f64,
    /// Failure stress σ_μf of the beam section, Pa. `f64::INFINITY` for unbreakable bonds.
    pub strength: f64,
}

impl BeamMaterial {
    /// An elastic, unbreakable, non-expanding material with the default ν_μ.
    pub fn elastic(young_modulus: f64, radius_ratio: f64) -> Self {
        Self {
            young_modulus,
            poisson_ratio: DEFAULT_BEAM_POISSON_RATIO,
            radius_ratio,
            thermal_expansion: 0.0,
            strength: f64::INFINITY,
        }
    }

    /// Beam shear modulus G_μ = E_μ / 2(1+ν_μ), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Checks the parameters are physically meaningful.
    pub fn validate(&self) -> Result<(), BeamError> {
        let bad = |name: &'static str, value: f64, allowed: &'static str| {
            Err(BeamError::InvalidParameter {
                name,
                value,
                allowed,
            })
        };
        if !(self.young_modulus.is_finite() && self.young_modulus > 0.0) {
            return bad("young_modulus", self.young_modulus, "a finite value > 0 Pa");
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return bad("poisson_ratio", self.poisson_ratio, "-1 < ν < 0.5");
        }
        if !(self.radius_ratio.is_finite() && self.radius_ratio > 0.0) {
            return bad("radius_ratio", self.radius_ratio, "a finite value > 0");
        }
        if !self.thermal_expansion.is_finite() {
            return bad(
                "thermal_expansion",
                self.thermal_expansion,
                "a finite value in 1/K",
            );
        }
        if self.strength.is_nan() || self.strength <= 0.0 {
            return bad("strength", self.strength, "a value > 0 Pa (or infinity)");
        }
        Ok(())
    }
}

/// A solid circular beam cross-section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Beam radius r_μ, m.
    pub radius: f64,
    /// Area S = π r², m².
    pub area: f64,
    /// Second moment of area about a diameter, I = π r⁴ / 4, m⁴.
    pub inertia: f64,
    /// Polar moment J = π r⁴ / 2, m⁴.
    pub polar: f64,
}

impl Section {
    /// The solid circular section of radius `radius` (m).
    pub fn circular(radius: f64) -> Self {
        let r2 = radius * radius;
        Self {
            radius,
            area: std::f64::consts::PI * r2,
            inertia: std::f64::consts::FRAC_PI_4 * r2 * r2,
            polar: std::f64::consts::FRAC_PI_2 * r2 * r2,
        }
    }
}
