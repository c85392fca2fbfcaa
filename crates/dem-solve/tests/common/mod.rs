//! Samples and materials shared by the periodic-cell tests (each test binary uses a part).
#![allow(dead_code)]

use dem_beam::BeamMaterial;
use dem_domain::{
    BondingParams, ContainerShape, InclusionParams, PackingParams, Sample, bond_to_coordination,
    pack, place_inclusions,
};

pub(crate) const ALPHA_GLASS: f64 = 11.6e-6;
pub(crate) const ALPHA_ALUMINA: f64 = 7.6e-6;

/// The matrix of the cooling tests: a glass-like beam material.
pub(crate) fn glass() -> BeamMaterial {
    BeamMaterial {
        thermal_expansion: ALPHA_GLASS,
        strength: 2e9,
        ..BeamMaterial::elastic(600e9, 0.45)
    }
}

/// The inclusions of the cooling tests: an alumina-like beam material.
pub(crate) fn alumina() -> BeamMaterial {
    BeamMaterial {
        thermal_expansion: ALPHA_ALUMINA,
        strength: 2e10,
        ..BeamMaterial::elastic(3500e9, 0.42)
    }
}

/// A periodic cubic cell of `n` elements (mean radius 50 µm) bonded to `cn`; with
/// `inclusions`, 15 % of it in inclusions of 0.4 cell edges that wrap across the faces.
pub(crate) fn periodic_sample(n: usize, cn: f64, seed: u64, inclusions: bool) -> Sample {
    let mut s = pack(&PackingParams {
        n_elements: n,
        container: ContainerShape::periodic_cube(),
        mean_radius_m: 5e-5,
        seed,
        ..Default::default()
    })
    .unwrap();
    if inclusions {
        let edge = s.periodic_cell().unwrap().lengths().x;
        place_inclusions(
            &mut s,
            &InclusionParams {
                diameter_m: 0.4 * edge,
                volume_fraction: 0.15,
                tolerance: 0.05,
                seed: 2,
                ..Default::default()
            },
        )
        .unwrap();
    }
    bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: cn,
            ..Default::default()
        },
    )
    .unwrap();
    s
}
