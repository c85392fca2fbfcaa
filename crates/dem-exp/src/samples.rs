//! Making samples from experiment settings: packing, bonding, CSV samples made elsewhere.

use std::path::Path;

use dem_domain::{BondingParams, ContainerShape, PackingParams, RadiusDistribution, Sample};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::ExpError;
use crate::config::{SampleConfig, Shape, Source};

/// What was made, for summaries.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SampleInfo {
    /// Packing seed.
    pub seed: u64,
    /// Elements.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// Requested cn.
    pub target_cn: f64,
    /// Achieved cn (2·bonds/elements).
    pub cn: f64,
    /// Packing fraction of the container.
    pub packing_fraction: f64,
    /// Elements that had < 3 bonds before the bonding fixed them.
    pub low_coordination_fixed: usize,
    /// Longest bond over (R_i + R_j) (NaN for a sample read from files).
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub max_bond_length_ratio: f64,
}

/// Packs the `k`-th sample of a series (seed = `cfg.seed + k`), without bonds.
pub fn pack(cfg: &SampleConfig, k: u64) -> Result<Sample, ExpError> {
    let params = PackingParams {
        n_elements: cfg.elements,
        container: match cfg.shape {
            Shape::Periodic => ContainerShape::periodic_cube(),
            Shape::Cylinder => ContainerShape::Cylinder {
                height_over_diameter: 2.0,
            },
            Shape::Cube => ContainerShape::Cuboid { aspect: DVec3::ONE },
        },
        radius_distribution: if cfg.radius_max_over_min == 1.0 {
            RadiusDistribution::Monodisperse
        } else {
            RadiusDistribution::Uniform {
                max_over_min: cfg.radius_max_over_min,
            }
        },
        mean_radius_m: cfg.element_radius_mm * 1e-3,
        seed: cfg.seed + k,
        ..Default::default()
    };
    Ok(dem_domain::pack(&params)?)
}

/// Bonds a packed sample to `cn`.
pub fn bond(sample: &mut Sample, cn: f64, seed: u64) -> Result<SampleInfo, ExpError> {
    let report = dem_domain::bond_to_coordination(
        sample,
        &BondingParams {
            target_cn: cn,
            ..Default::default()
        },
    )?;
    Ok(SampleInfo {
        seed,
        elements: sample.len(),
        bonds: sample.bonds.len(),
        target_cn: cn,
        cn: sample.coordination_number(),
        packing_fraction: sample.packing_fraction(),
        low_coordination_fixed: report.n_low_coordination,
        max_bond_length_ratio: report.max_normalised_length,
    })
}

/// Loads a sample from element and bond CSV files named relative to the experiment file.
pub fn load_csv(source: &Source, elements: &Path, bonds: &Path) -> Result<Sample, ExpError> {
    let base = source.path.parent().unwrap_or(Path::new("."));
    let open = |p: &Path| {
        let full = base.join(p);
        std::fs::File::open(&full)
            .map(std::io::BufReader::new)
            .map_err(|e| ExpError::io(&full, e))
    };
    let (e, b) = (open(elements)?, open(bonds)?);
    let in_file = |err: dem_domain::DomainError| {
        use dem_domain::{DomainError, SampleDefect};
        let bonds_file = match &err {
            DomainError::Csv { file, .. } => file == "bonds",
            DomainError::Implausible(d) => matches!(**d, SampleDefect::BondTooLong { .. }),
            _ => false,
        };
        ExpError::SampleFile {
            path: base.join(if bonds_file { bonds } else { elements }),
            source: err,
        }
    };
    let sample = dem_domain::read_csv(e, b).map_err(in_file)?;
    // A sample of another code, or edited by hand, may not be a bonded packing at all:
    // refused here rather than measured.
    sample
        .check_plausible(&dem_domain::PlausibleLimits::default())
        .map_err(in_file)?;
    Ok(sample)
}
