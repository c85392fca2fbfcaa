//! Direct calibration on one sample: hit a target (E_M, ν_M) in a handful of tensile tests.
//!
//! ν_M depends on r_m only (not on E_m) and E_M is proportional to E_m, so the problem
//! splits: a secant iteration on r_m solves ν_M(r_m) = ν_target, and E_m then follows by a
//! linear rescale, E_m = E_target / (E_M/E_m)(r_m). The caller supplies the measurement (a
//! tensile test on its own sample), so the result holds exactly for that sample and protocol
//! — no law, no sample-to-sample scatter.

use serde::{Deserialize, Serialize};

use crate::{CalibError, TargetDefect, Unreachable};

/// One measurement of the iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// r_m tested.
    pub radius_ratio: f64,
    /// Measured E_M / E_m.
    pub modulus_ratio: f64,
    /// Measured ν_M.
    pub poisson_ratio: f64,
}

/// The outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DirectCalibration {
    /// Calibrated r_m.
    pub radius_ratio: f64,
    /// Calibrated E_m, Pa.
    pub micro_young_modulus: f64,
    /// Every measurement, in order (the last is at the calibrated r_m).
    pub probes: Vec<Probe>,
    /// |ν_M − target| / target of the last probe.
    pub poisson_residual: f64,
}

/// Finds (E_m, r_m) with `measure(r_m) = (E_M/E_m, ν_M)` hitting the targets, to a relative
/// ν tolerance `tolerance`, starting from `start` (e.g. the law's inverse, or 0.5), within
/// `bounds` for r_m.
pub fn calibrate_directly<E>(
    young_modulus: f64,
    poisson_ratio: f64,
    start: f64,
    bounds: (f64, f64),
    tolerance: f64,
    max_probes: usize,
    mut measure: impl FnMut(f64) -> Result<(f64, f64), E>,
) -> Result<Result<DirectCalibration, CalibError>, E> {
    let (lo, hi) = bounds;
    if !(lo > 0.0 && hi > lo && (lo..=hi).contains(&start)) {
        return Ok(Err(TargetDefect::SearchStart { start, bounds }.into()));
    }
    let mut probes: Vec<Probe> = vec![];
    let mut probe = |r: f64, probes: &mut Vec<Probe>| -> Result<Probe, E> {
        let (modulus_ratio, nu) = measure(r)?;
        let p = Probe {
            radius_ratio: r,
            modulus_ratio,
            poisson_ratio: nu,
        };
        probes.push(p);
        Ok(p)
    };
    let mut a = probe(start, &mut probes)?;
    let second = if start * 1.1 <= hi {
        start * 1.1
    } else {
        start / 1.1
    };
    let mut b = probe(second, &mut probes)?;
    loop {
        let residual = (b.poisson_ratio - poisson_ratio).abs() / poisson_ratio.abs();
        if residual <= tolerance {
            return Ok(Ok(DirectCalibration {
                radius_ratio: b.radius_ratio,
                micro_young_modulus: young_modulus / b.modulus_ratio,
                probes,
                poisson_residual: residual,
            }));
        }
        if probes.len() >= max_probes {
            return Ok(Err(Unreachable::ProbesUsed {
                poisson_ratio,
                probes: max_probes,
                last_poisson_ratio: b.poisson_ratio,
                last_radius_ratio: b.radius_ratio,
            }
            .into()));
        }
        let slope = (b.poisson_ratio - a.poisson_ratio) / (b.radius_ratio - a.radius_ratio);
        if !(slope.is_finite() && slope != 0.0) {
            return Ok(Err(Unreachable::FlatPoissonRatio {
                poisson_ratio,
                radius_ratio: b.radius_ratio,
            }
            .into()));
        }
        let next = b.radius_ratio + (poisson_ratio - b.poisson_ratio) / slope;
        if !(lo..=hi).contains(&next) {
            let (vmin, vmax) = (
                a.poisson_ratio.min(b.poisson_ratio),
                a.poisson_ratio.max(b.poisson_ratio),
            );
            return Ok(Err(Unreachable::OutsideBounds {
                poisson_ratio,
                needs: next,
                bounds,
                near: [vmin, vmax],
            }
            .into()));
        }
        a = b;
        b = probe(next, &mut probes)?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secant_hits_a_smooth_target_in_a_few_probes() {
        // A ν(r) and E/E_m(r) shaped like a cohesive-beam network's.
        let model = |r: f64| -> Result<(f64, f64), ()> {
            Ok((0.02 + 0.3 * r * r, 0.27 - 0.2 * r + 0.03 * r * r))
        };
        let c = calibrate_directly(72e9, 0.23, 0.5, (0.05, 1.5), 1e-3, 10, model)
            .unwrap()
            .unwrap();
        assert!(c.probes.len() <= 5, "{} probes", c.probes.len());
        let (ratio, nu) = model(c.radius_ratio).unwrap();
        assert!((nu / 0.23 - 1.0).abs() <= 1e-3);
        assert!((c.micro_young_modulus * ratio / 72e9 - 1.0).abs() < 1e-12);
        let err = calibrate_directly(72e9, 0.40, 0.5, (0.05, 1.5), 1e-3, 10, model)
            .unwrap()
            .unwrap_err();
        assert!(err.to_string().contains("outside"), "{err}");
    }
}
