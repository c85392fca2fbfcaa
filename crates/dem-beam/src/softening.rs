//! Softening of a bond after its strength, regularised by a fracture energy: the bond law that
//! makes damage independent of the element size.
//!
//! # Why
//!
//! A bond that breaks at its strength σ_f and drops to zero at once dissipates its elastic
//! energy, ~σ_f² V/(2E) for a bond of volume V ∝ h³ at element size h, over a crack area ∝ h²:
//! the energy per unit crack area shrinks with h, so a finer sample cracks more under the same
//! load. Crack-band theory (Bažant & Oh, Matériaux et Constructions 16 (1983) 155–177) ties the
//! energy each element dissipates to the material's fracture energy instead; lattice and
//! particle models that do so (Schlangen & van Mier 1992; Cusatis' LDPM 2011) converge with
//! resolution.
//!
//! # The law
//!
//! The bond's failure ratio ρ (its failure stress over its strength, [`crate::BeamBond::failure_stress`],
//! positively homogeneous of degree one in the deformation) is taken for the *undamaged* bond at
//! the current deformation; ρ_max is the largest it has been. Up to ρ = 1 the bond is elastic.
//! Beyond, every stiffness of the bond is scaled by the secant factor φ = 1 − D, so that its
//! stress follows a straight softening line from σ_f at ρ = 1 to zero at the ultimate ratio ρ_u:
//!
//! ```text
//!   σ/σ_f = 1 − (ρ − 1)/(ρ_u − 1),    φ(ρ_max) = [1 − (ρ_max − 1)/(ρ_u − 1)] / ρ_max,
//! ```
//!
//! φ = 1 below ρ = 1 and 0 from ρ_u on (the bond is broken). Unloading follows the secant
//! (φ fixed) back to the origin; a frozen test of a damaged sample uses the secant stiffness.
//!
//! In pure tension of a bond of length L, section S and beam modulus E, ρ = E δ/(σ_f L) at
//! elongation δ, and the energy dissipated to full failure is ½ σ_f S δ_u with
//! δ_u = ρ_u σ_f L/E. Asking for g per unit of bond section gives
//!
//! ```text
//!   ρ_u = 2 g E/(σ_f² L),    δ_u = 2 g/σ_f,
//! ```
//!
//! a crack opening at full failure that does not depend on the element size (the bond is a
//! cohesive crack of linear softening plus an elastic length that shrinks with L). The law needs
//! ρ_u > 1, i.e. L < 2 E g/σ_f² (twice the bond's Irwin length): a longer bond would snap back,
//! and is refused. The g of a bond stands for the material's fracture energy G_f through the
//! share of a crack plane that bond sections cover, which a notched fracture test calibrates,
//! as a tensile test to failure calibrates the strength.
//!
//! # Saw teeth, for the sequentially linear solver
//!
//! An event-by-event solver cannot follow a softening line; it replaces it by teeth (Rots,
//! Belletti & Invernizzi, Eng. Fract. Mech. 75 (2008) 1145–1166): tooth k is a bond of stiffness
//! factor φ_k that fails when its own stress ratio reaches s_k, and then becomes tooth k + 1.
//! The strengths fall in equal steps, s_k = 1 − k/N (k = 0 … N − 1, tooth 0 the intact bond),
//! each (φ_k, s_k) on the softening line of some ρ_u′. An event at fixed elongation
//! ρ_k = s_k/φ_k releases ½ ρ_k² (φ_k − φ_{k+1}) (in units of σ_f² S L/E, φ_N = 0); ρ_u′ is
//! chosen so that the teeth release exactly the ½ ρ_u of the line they stand for (the
//! energy-equivalent, "regularised" saw tooth of Rots & Invernizzi), so that the dissipated
//! energy does not depend on N either.
//!
//! Written here by hand: it is a few lines of closed-form algebra and one bisection, and no
//! crate offers bond softening laws.

use crate::BeamError;

/// Linear softening after the strength, from ρ = 1 to the ultimate ratio ρ_u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Softening {
    ultimate_ratio: f64,
}

/// One tooth of a saw-tooth softening: a bond of `stiffness_factor` φ times the intact
/// stiffness that fails again when its stress ratio reaches `strength_ratio` s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tooth {
    /// φ_k, the bond's stiffness over the intact one.
    pub stiffness_factor: f64,
    /// s_k, the failure ratio at which this tooth ends, over the intact strength.
    pub strength_ratio: f64,
}

impl Softening {
    /// The law that ends at failure ratio `ultimate_ratio` (> 1).
    ///
    /// # Errors
    /// [`BeamError::InvalidParameter`] when it is not a finite number above 1.
    pub fn new(ultimate_ratio: f64) -> Result<Self, BeamError> {
        if !(ultimate_ratio.is_finite() && ultimate_ratio > 1.0) {
            return Err(BeamError::InvalidParameter {
                name: "ultimate failure ratio",
                value: ultimate_ratio,
                allowed: "finite and > 1 (a softening that ends after it starts)",
            });
        }
        Ok(Self { ultimate_ratio })
    }

    /// The law of a bond of `length` (m) and beam modulus `young_modulus` (Pa) with strength
    /// `strength` (Pa) that dissipates `energy_per_section` (J/m² of its section) to full
    /// failure: ρ_u = 2 g E/(σ_f² L).
    ///
    /// # Errors
    /// [`BeamError::InvalidParameter`] for a value that is not finite and positive, and
    /// [`BeamError::SnapBack`] for a bond too long to soften (ρ_u ≤ 1).
    pub fn regularised(
        energy_per_section: f64,
        strength: f64,
        young_modulus: f64,
        length: f64,
    ) -> Result<Self, BeamError> {
        for (name, value) in [
            ("fracture energy per bond section", energy_per_section),
            ("strength", strength),
            ("beam Young's modulus", young_modulus),
            ("bond length", length),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(BeamError::InvalidParameter {
                    name,
                    value,
                    allowed: "finite and > 0",
                });
            }
        }
        let longest = 2.0 * young_modulus * energy_per_section / (strength * strength);
        if length >= longest {
            return Err(BeamError::SnapBack { length, longest });
        }
        Self::new(longest / length)
    }

    /// ρ_u: the failure ratio at which the bond carries nothing.
    pub fn ultimate_ratio(&self) -> f64 {
        self.ultimate_ratio
    }

    /// φ(ρ_max): the bond's secant stiffness over the intact one after its failure ratio has
    /// reached `peak_ratio`; 1 below 1, 0 from ρ_u on.
    pub fn stiffness_factor(&self, peak_ratio: f64) -> f64 {
        if peak_ratio <= 1.0 {
            return 1.0;
        }
        if peak_ratio >= self.ultimate_ratio {
            return 0.0;
        }
        self.stress_on_line(peak_ratio) / peak_ratio
    }

    /// σ/σ_f on the softening line at ratio ρ ≥ 1.
    fn stress_on_line(&self, ratio: f64) -> f64 {
        1.0 - (ratio - 1.0) / (self.ultimate_ratio - 1.0)
    }

    /// The energy the law dissipates to full failure, in units of σ_f² S L/E: ½ ρ_u.
    pub fn dissipated(&self) -> f64 {
        0.5 * self.ultimate_ratio
    }

    /// `teeth` teeth of equal strength steps whose events release exactly
    /// [`Softening::dissipated`] (see the module doc).
    ///
    /// # Errors
    /// [`BeamError::InvalidParameter`] for fewer than 2 teeth: one tooth is the brittle bond,
    /// whose energy the strength alone sets.
    pub fn saw_teeth(&self, teeth: usize) -> Result<Vec<Tooth>, BeamError> {
        if teeth < 2 {
            return Err(BeamError::InvalidParameter {
                name: "saw teeth",
                value: teeth as f64,
                allowed: "at least 2",
            });
        }
        let target = self.dissipated();
        // The released energy grows with ρ_u′ (each tooth's elongation does); bracket the ρ_u′
        // whose teeth release the target, then bisect to the last bit.
        let released = |u: f64| released_energy(&teeth_on_line(u, teeth));
        let (mut lo, mut hi) = (1.0, self.ultimate_ratio);
        while released(hi) < target {
            lo = hi;
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if released(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(teeth_on_line(hi, teeth))
    }
}

/// Teeth of strengths 1 − k/N on the softening line that ends at `ultimate_ratio`.
fn teeth_on_line(ultimate_ratio: f64, teeth: usize) -> Vec<Tooth> {
    (0..teeth)
        .map(|k| {
            let s = 1.0 - k as f64 / teeth as f64;
            // The point of the line at stress s: ρ = ρ_u − s (ρ_u − 1), φ = s/ρ.
            let ratio = ultimate_ratio - s * (ultimate_ratio - 1.0);
            Tooth {
                stiffness_factor: s / ratio,
                strength_ratio: s,
            }
        })
        .collect()
}

/// The energy that events at fixed elongation release through `teeth` to full failure, in
/// units of σ_f² S L/E: Σ ½ ρ_k² (φ_k − φ_{k+1}), ρ_k = s_k/φ_k, φ after the last tooth 0.
pub fn released_energy(teeth: &[Tooth]) -> f64 {
    teeth
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let next = teeth.get(k + 1).map_or(0.0, |n| n.stiffness_factor);
            let ratio = t.strength_ratio / t.stiffness_factor;
            0.5 * ratio * ratio * (t.stiffness_factor - next)
        })
        .sum()
}
