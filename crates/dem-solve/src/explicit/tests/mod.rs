//! Acceptance tests of the explicit solver, each against something independent: analytic
//! lattice moduli, energy conservation, the static solver, the beam strength.

use dem_beam::{BeamMaterial, ElementPose};
use glam::{DMat3, DQuat, DVec3};

use super::*;
use crate::{BondedModel, FaceSets, SolveError, TensileTest};

mod contacts;
mod dynamics;
mod same_bits;
mod setup;
mod thermal;

/// A deterministic uniform generator in [-1, 1) (SplitMix64).
pub(super) struct Lcg(u64);

impl Lcg {
    pub(super) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A lattice sample: n³ elements at pitch 2R (jittered by `jitter`·2R, radii R(1 ± spread)),
/// bonded to all neighbours within `reach`·(R_i + R_j); face sets by lattice layer.
pub(super) struct Sample {
    pub(super) positions: Vec<DVec3>,
    pub(super) radii: Vec<f64>,
    pub(super) ends: Vec<[u32; 2]>,
    pub(super) faces: FaceSets,
    pub(super) n: usize,
}

pub(super) fn lattice(n: usize, r: f64, jitter: f64, spread: f64, reach: f64, seed: u64) -> Sample {
    let mut rng = Lcg(seed);
    let id = |i: usize, j: usize, k: usize| (i * n + j) * n + k;
    let mut positions = vec![DVec3::ZERO; n * n * n];
    let mut radii = vec![r; n * n * n];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let p = DVec3::new(i as f64, j as f64, k as f64) * 2.0 * r;
                let d = DVec3::new(rng.next(), rng.next(), rng.next()) * jitter * 2.0 * r;
                positions[id(i, j, k)] = p + d;
                radii[id(i, j, k)] = r * (1.0 + spread * rng.next());
            }
        }
    }
    let mut ends = vec![];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let a = id(i, j, k);
                for di in 0..=1usize {
                    for dj in -1i64..=1 {
                        for dk in -1i64..=1 {
                            let (ii, jj, kk) = (i + di, j as i64 + dj, k as i64 + dk);
                            if ii >= n || jj < 0 || kk < 0 || jj >= n as i64 || kk >= n as i64 {
                                continue;
                            }
                            let b = id(ii, jj as usize, kk as usize);
                            if b <= a {
                                continue;
                            }
                            let reach_ab = reach * (radii[a] + radii[b]);
                            if positions[a].distance(positions[b]) < reach_ab {
                                ends.push([a as u32, b as u32]);
                            }
                        }
                    }
                }
            }
        }
    }
    ends.sort();
    let layer = |axis: usize, value: usize| -> Vec<u32> {
        (0..n * n * n)
            .filter(|&e| [e / (n * n), (e / n) % n, e % n][axis] == value)
            .map(|e| e as u32)
            .collect()
    };
    let faces = [
        layer(0, 0),
        layer(0, n - 1),
        layer(1, 0),
        layer(1, n - 1),
        layer(2, 0),
        layer(2, n - 1),
    ];
    Sample {
        positions,
        radii,
        ends,
        faces,
        n,
    }
}

pub(super) fn build(
    s: &Sample,
    material: impl Fn(usize) -> [BeamMaterial; 2] + Sync,
) -> BondedModel {
    BondedModel::build(
        s.positions.clone(),
        s.radii.clone(),
        s.ends.clone(),
        material,
    )
    .unwrap()
}

/// Quasi-static runs only need the equilibrium: a larger fraction of the stability limit.
pub(super) fn quasi_static() -> ExplicitParams {
    ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.5 },
        ..Default::default()
    }
}

pub(super) fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Random initial velocities excite every mode, the highest included.
pub(super) fn shake(sim: &mut ExplicitSim, seed: u64, speed: f64) {
    let mut rng = Lcg(seed);
    for e in 0..sim.poses().len() {
        let v = DVec3::new(rng.next(), rng.next(), rng.next()) * speed;
        let w = DVec3::new(rng.next(), rng.next(), rng.next()) * speed / 1e-3;
        sim.set_velocity(e, v, w);
    }
}

/// A glass-like matrix around one stiffer, less expanding spherical inclusion (the elements
/// within `radius` of `centre`), with bond strengths `[matrix, inclusion]`. Returns the model
/// and which elements are inclusion.
pub(super) fn one_inclusion(
    s: &Sample,
    centre: DVec3,
    radius: f64,
    strength: [f64; 2],
) -> (BondedModel, Vec<bool>) {
    let inclusion: Vec<bool> = s
        .positions
        .iter()
        .map(|p| p.distance(centre) < radius)
        .collect();
    let matrix = BeamMaterial {
        thermal_expansion: 11.6e-6,
        strength: strength[0],
        ..BeamMaterial::elastic(6e11, 0.5)
    };
    let incl = BeamMaterial {
        thermal_expansion: 7.6e-6,
        strength: strength[1],
        ..BeamMaterial::elastic(2.8e12, 0.5)
    };
    let phase = |e: u32| if inclusion[e as usize] { incl } else { matrix };
    let model = build(s, |b| [phase(s.ends[b][0]), phase(s.ends[b][1])]);
    (model, inclusion)
}
