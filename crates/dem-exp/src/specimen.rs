//! The specimen a calibration or validation measures E_M and ν_M on: a box with faces
//! (a static tensile test) or a periodic cell (homogenisation, no faces).
//!
//! One place decides how a bonded sample becomes (E_M, ν_M), so the calibration sweep and
//! the validation rows can never measure under different protocols.

use dem_beam::BeamMaterial;
use dem_domain::Sample;
use dem_solve::periodic::{PeriodicModel, PeriodicTest};
use dem_solve::{BondedModel, InterfaceRule, TensileResult, TensileTest};

use crate::ExpError;

/// How E_M and ν_M are measured.
#[derive(Clone, Debug)]
pub enum Specimen {
    /// A static tensile test of a box-shaped sample (its protocol inside).
    Box(TensileTest),
    /// The isotropic projection of a periodic cell's homogenised 6×6 stiffness.
    Periodic(PeriodicTest),
}

/// One measurement.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    /// E_M, Pa.
    pub young_modulus: f64,
    /// ν_M.
    pub poisson_ratio: f64,
    /// CG iterations (summed over the load cases of a periodic cell).
    pub iterations: usize,
    /// Largest relative residual of the solves.
    pub residual: f64,
    /// Wall time, s.
    pub wall_seconds: f64,
}

impl Specimen {
    /// Measures `sample` with one beam material per phase (interfaces in series).
    pub fn measure(
        &self,
        sample: &Sample,
        materials: &[BeamMaterial],
    ) -> Result<Measurement, ExpError> {
        Ok(self.measure_from(sample, materials, None)?.0)
    }

    /// [`Specimen::measure`], a box's test warm-started from the field of an `earlier` test
    /// of the same sample ([`TensileTest::run_from`]); returns the field for the next one
    /// (None for a periodic cell, whose solves always start from zero).
    pub fn measure_from(
        &self,
        sample: &Sample,
        materials: &[BeamMaterial],
        earlier: Option<&TensileResult>,
    ) -> Result<(Measurement, Option<TensileResult>), ExpError> {
        Ok(match self {
            Self::Box(test) => {
                let model = BondedModel::from_sample(sample, materials, InterfaceRule::Series)?;
                let faces = test.faces(sample);
                let r = match earlier {
                    Some(e) => test.run_from(&model, &faces, e)?,
                    None => test.run(&model, &faces)?,
                };
                let m = Measurement {
                    young_modulus: r.young_modulus,
                    poisson_ratio: r.poisson_ratio,
                    iterations: r.solve.iterations,
                    residual: r.solve.relative_residual,
                    wall_seconds: r.wall_seconds,
                };
                (m, Some(r))
            }
            Self::Periodic(test) => {
                let model = PeriodicModel::from_sample(sample, materials, InterfaceRule::Series)?;
                let r = test.stiffness(&model)?;
                let m = Measurement {
                    young_modulus: r.isotropic.young_modulus,
                    poisson_ratio: r.isotropic.poisson_ratio,
                    iterations: r.solves.iter().map(|s| s.iterations).sum(),
                    residual: r
                        .solves
                        .iter()
                        .map(|s| s.relative_residual)
                        .fold(0.0, f64::max),
                    wall_seconds: r.wall_seconds,
                };
                (m, None)
            }
        })
    }
}
