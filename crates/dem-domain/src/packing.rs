//! Dense random packing of polydisperse spheres in a cuboid, a cylinder or a periodic cell.
//!
//! # Algorithm
//!
//! A frictionless soft-sphere jamming protocol (O'Hern et al., PRE 68, 011306, 2003), made
//! cheap by decompressing from above instead of bisecting from below:
//!
//! 1. Radii are drawn from the [`RadiusDistribution`] and centres uniformly inside the
//!    container, with the radii scaled to a container packing fraction of
//!    [`PackingParams::initial_fraction`] (0.70, well above jamming). Elements are then
//!    reordered by grid cell so that neighbours are close in memory.
//! 2. The harmonic overlap energy `Σ ½ δ²` (walls are half-spaces repelling with the same
//!    law, acting on the sphere surface so spheres end up inside) is minimised by FIRE
//!    (Bitzek et al. 2006) over a Verlet list. From random points this is an infinitely fast
//!    quench, which for frictionless spheres lands on the random-close-packing branch
//!    (φ_J ≈ 0.64 in the bulk for monodisperse spheres, a little more when polydisperse).
//! 3. Decompression: all radii are shrunk by
//!    [`decompression_factor`](PackingParams::decompression_factor) (1.5) × the mean
//!    relative overlap of the contacts and the energy is minimised again
//!    ([`relax_steps`](PackingParams::relax_steps) FIRE iterations), until the largest
//!    overlap is below a tenth of the tolerance (typically 5–8 rounds). This converges onto
//!    the jamming point of the basin from above, so the final state is jammed with contacts
//!    just touching (rattlers, elements caged without load-bearing contacts, stay free;
//!    bonding gives them bonds anyway).
//! 4. Clean-up: any pair still overlapping by more than `overlap_tolerance / 5` of the
//!    smaller radius has both radii reduced to touching, and any sphere crossing a wall is
//!    shrunk to fit. These corrections touch very few elements by ≤ 1e-3 R.
//! 5. Units: with a size computed from `n` (cuboid or cylinder aspect), the packing is
//!    scaled so the mean radius is exactly `mean_radius_m`; with a container given in m the
//!    radii are those of jamming and `mean_radius_m` only sets the starting scale.
//!
//! Measured (default distribution, cube): container packing fraction 0.614 at 5k
//! elements, 0.619 at 10k, 0.631 at 100k, 0.635 at 1M; bulk (beyond 4 diameters from the
//! walls) 0.643. Cylinder (h/D = 1): 0.615 at 5k, 0.632 at 100k. Cost: about 2,000 FIRE
//! iterations whatever N, ~15 s CPU for 100k elements.
//!
//! Everything runs in fixed-size chunks with ordered combination, so a seed gives a
//! bit-identical sample on any number of rayon threads.
//!
//! # Periodic cells
//!
//! [`ContainerShape::Periodic`] packs the same way in a [`PeriodicCell`]: no walls, overlaps
//! measured on minimum images (the neighbour list wraps around the cell faces), centres
//! wrapped into `[0, L)`. The result is the bulk packing with no wall layer: measured
//! packing fraction 0.642 at 1k elements and 0.641 at 5k (default distribution, 3 seeds),
//! the bulk value of the walled cubes, which reach 0.59 at 1k and 0.61 at 5k. The cell must
//! be wider than four largest diameters (a few dozen elements).
//!
//! # The wall layer
//!
//! Walls are flat and frictionless, so the spheres along them form an ordered layer whose
//! centres sit one radius from the wall, and the packing is looser there. Measured on
//! 100k-element samples (default distribution, `examples/measure.rs ... profile`: local
//! packing fraction by Monte-Carlo points, binned by distance to the nearest wall, in mean
//! diameters `d`), cube and cylinder alike:
//!
//! | distance to wall | 0–¼ d | ¼–½ d | ½–¾ d | ¾–1¼ d | 1¼–1½ d | 1½–2¼ d | > 2¼ d |
//! |------------------|-------|-------|-------|--------|---------|---------|--------|
//! | local φ          | 0.29  | 0.67  | 0.72  | 0.58   | 0.67    | 0.61–0.65 | 0.643 ± 0.01 |
//!
//! The first mean diameter averages φ ≈ 0.565 against a bulk of 0.643, and the density
//! oscillates (layering) out to about **2–2.5 mean diameters**, beyond which it is bulk.
//! Hence the container packing fraction grows with size: 0.614 at 5k elements (≈ 17
//! diameters across), 0.619 at 10k, 0.631 at 100k. [`Sample::face_set`] takes the
//! elements within one diameter of a face: that is the first layer, the one a platen
//! would touch; strains should be measured from displacements of these sets (or of
//! interior points) rather than assumed from the container, since the layer is softer.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::cell::CellList;
use crate::error::{DomainError, check_positive, invalid};
use crate::periodic::PeriodicCell;
use crate::relax::Relaxer;
use crate::sample::{Container, Sample};

/// Shape (and optionally size) of the container to pack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContainerShape {
    /// Axis-aligned box with edge lengths proportional to `aspect`; its size follows from
    /// `n_elements` and `mean_radius_m`. A cube is `aspect = (1, 1, 1)`.
    Cuboid {
        /// Relative edge lengths (x, y, z), all > 0.
        aspect: DVec3,
    },
    /// Cylinder with its axis along z; its size follows from `n_elements` and
    /// `mean_radius_m`.
    Cylinder {
        /// Height / diameter, > 0 (2 for a standard compression specimen).
        height_over_diameter: f64,
    },
    /// A periodic cell with edge lengths proportional to `aspect`, sized from
    /// `n_elements` and `mean_radius_m`: a packing without walls (the bulk), whose
    /// elements touch across the cell faces. Needs enough elements for the cell to be
    /// wider than four largest diameters (a few dozen at least).
    Periodic {
        /// Relative edge lengths (x, y, z), all > 0.
        aspect: DVec3,
    },
    /// A container of fixed size in m; the radii are scaled to jam it, so the final mean
    /// radius is an output and `mean_radius_m` only sets the starting scale.
    Given(Container),
}

impl ContainerShape {
    /// A cube whose size follows from the number of elements.
    pub fn cube() -> Self {
        ContainerShape::Cuboid { aspect: DVec3::ONE }
    }

    /// A cubic periodic cell whose size follows from the number of elements.
    pub fn periodic_cube() -> Self {
        ContainerShape::Periodic { aspect: DVec3::ONE }
    }
}

impl Default for ContainerShape {
    fn default() -> Self {
        Self::cube()
    }
}

/// Distribution of element radii, relative to the mean radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusDistribution {
    /// All radii equal. Prone to crystallisation along walls; prefer mild polydispersity.
    Monodisperse,
    /// Radii uniform in `[r_min, r_max]` with `r_max / r_min = max_over_min` (≥ 1) and mean
    /// radius 1: `r_min = 2/(1+ρ)`, `r_max = 2ρ/(1+ρ)`.
    Uniform {
        /// Ratio of the largest to the smallest radius.
        max_over_min: f64,
    },
}

impl Default for RadiusDistribution {
    /// Uniform in `[0.75, 1.25]` × mean (`max_over_min = 5/3`): mild polydispersity is
    /// enough to prevent crystallisation while keeping elements of similar size, so a bond
    /// stiffness calibrated on the mean radius applies to all.
    fn default() -> Self {
        RadiusDistribution::Uniform {
            max_over_min: 5.0 / 3.0,
        }
    }
}

impl RadiusDistribution {
    /// `(min, max)` radius over mean radius.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            RadiusDistribution::Monodisperse => (1.0, 1.0),
            RadiusDistribution::Uniform { max_over_min: r } => {
                (2.0 / (1.0 + r), 2.0 * r / (1.0 + r))
            }
        }
    }
}

/// Parameters of [`pack`].
#[derive(Debug, Clone, PartialEq)]
pub struct PackingParams {
    /// Number of elements, ≥ 1. Default 10 000: enough for a representative cube
    /// (≈ 18 diameters across) while packing in about a second.
    pub n_elements: usize,
    /// Container shape and size. Default: a cube sized from `n_elements`.
    pub container: ContainerShape,
    /// Radius distribution. Default: uniform in `[0.75, 1.25]` × mean.
    pub radius_distribution: RadiusDistribution,
    /// Mean element radius, m (> 0). Default 0.5 mm; elements are numerical, so this only
    /// sets the length scale.
    pub mean_radius_m: f64,
    /// Seed of the random generator (Xoshiro256++). Same seed, same sample, bit for bit.
    pub seed: u64,
    /// Container packing fraction of the initial random (overlapping) configuration, in
    /// (0, 0.9]. Default 0.70: above jamming, so the quench lands on a jammed state and
    /// decompression only has to remove the overlaps.
    pub initial_fraction: f64,
    /// Largest accepted pair overlap in the result, relative to the smaller radius.
    /// Default 1e-3; the clean-up actually leaves at most a fifth of it.
    pub overlap_tolerance: f64,
    /// FIRE iterations of the initial quench. Default 500: enough to resolve the random
    /// overlaps into a jammed network; converging it further changes φ by < 0.005 and
    /// costs several times more.
    pub quench_steps: usize,
    /// FIRE iterations per decompression round. Default 200 (typically 5–8 rounds).
    pub relax_steps: usize,
    /// Radii shrink per round by this factor × the mean relative contact overlap.
    /// Default 1.5: 1 converges onto the jamming point more slowly (φ +0.003, 2–3× the
    /// time); 2 overshoots below it (φ −0.007).
    pub decompression_factor: f64,
}

impl Default for PackingParams {
    fn default() -> Self {
        Self {
            n_elements: 10_000,
            container: ContainerShape::default(),
            radius_distribution: RadiusDistribution::default(),
            mean_radius_m: 0.5e-3,
            seed: 0,
            initial_fraction: 0.70,
            overlap_tolerance: 1e-3,
            quench_steps: 500,
            relax_steps: 200,
            decompression_factor: 1.5,
        }
    }
}

impl PackingParams {
    fn validate(&self) -> Result<(), DomainError> {
        if self.n_elements == 0 {
            return Err(DomainError::InvalidCount {
                name: "n_elements",
                value: 0,
                reason: "a sample needs at least one element",
            });
        }
        if self.n_elements > u32::MAX as usize / 2 {
            return Err(DomainError::InvalidCount {
                name: "n_elements",
                value: self.n_elements,
                reason: "element indices are u32",
            });
        }
        check_positive("mean_radius_m", self.mean_radius_m)?;
        if let RadiusDistribution::Uniform { max_over_min } = self.radius_distribution
            && !(max_over_min.is_finite() && max_over_min >= 1.0)
        {
            return Err(invalid("max_over_min", max_over_min, "must be ≥ 1"));
        }
        if !(self.initial_fraction > 0.0 && self.initial_fraction <= 0.9) {
            return Err(invalid(
                "initial_fraction",
                self.initial_fraction,
                "must be in (0, 0.9]",
            ));
        }
        check_positive("overlap_tolerance", self.overlap_tolerance)?;
        check_positive("decompression_factor", self.decompression_factor)?;
        match self.container {
            ContainerShape::Cuboid { aspect } | ContainerShape::Periodic { aspect } => {
                for v in aspect.to_array() {
                    check_positive("aspect", v)?;
                }
            }
            ContainerShape::Cylinder {
                height_over_diameter,
            } => check_positive("height_over_diameter", height_over_diameter)?,
            ContainerShape::Given(c) => match c {
                Container::Cuboid { min, max } => {
                    for v in (max - min).to_array() {
                        check_positive("container edge (max - min)", v)?;
                    }
                }
                Container::Cylinder { radius, height, .. } => {
                    check_positive("container radius", radius)?;
                    check_positive("container height", height)?;
                }
                // A `PeriodicCell` is valid by construction.
                Container::Periodic(_) => {}
            },
        }
        Ok(())
    }
}

fn sphere_volume_sum(radii: &[f64]) -> f64 {
    radii.iter().map(|r| r * r * r).sum::<f64>() * 4.0 / 3.0 * std::f64::consts::PI
}

/// Random point uniformly inside `c`, at least `margin` from its walls when possible.
fn random_point(c: &Container, margin: f64, rng: &mut Xoshiro256PlusPlus) -> DVec3 {
    match *c {
        Container::Periodic(cell) => {
            let l = cell.lengths();
            DVec3::new(
                rng.random::<f64>() * l.x,
                rng.random::<f64>() * l.y,
                rng.random::<f64>() * l.z,
            )
        }
        Container::Cuboid { min, max } => {
            let mut p = DVec3::ZERO;
            for a in 0..3 {
                let (lo, hi) = (min[a] + margin, max[a] - margin);
                p[a] = if hi > lo {
                    lo + rng.random::<f64>() * (hi - lo)
                } else {
                    0.5 * (min[a] + max[a])
                };
            }
            p
        }
        Container::Cylinder {
            base_center,
            radius,
            height,
        } => {
            let rr = (radius - margin).max(0.0);
            let (zlo, zhi) = if height > 2.0 * margin {
                (margin, height - margin)
            } else {
                (0.5 * height, 0.5 * height)
            };
            loop {
                let x = 2.0 * rng.random::<f64>() - 1.0;
                let y = 2.0 * rng.random::<f64>() - 1.0;
                let z = zlo + rng.random::<f64>() * (zhi - zlo);
                if x * x + y * y <= 1.0 {
                    return base_center + DVec3::new(x * rr, y * rr, z);
                }
            }
        }
    }
}

/// Packs `params.n_elements` spheres densely and randomly in the container (no bonds).
///
/// See the [module documentation](self) for the algorithm and the wall layer.
///
/// # Errors
/// [`DomainError::InvalidCount`] for `n_elements = 0`, [`DomainError::InvalidParameter`]
/// for a non-positive radius, aspect, size or tolerance.
pub fn pack(params: &PackingParams) -> Result<Sample, DomainError> {
    params.validate()?;
    let n = params.n_elements;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(params.seed);

    // Radii in units of the mean radius.
    let (rlo, rhi) = params.radius_distribution.bounds();
    let mut radii: Vec<f64> = (0..n)
        .map(|_| rlo + (rhi - rlo) * rng.random::<f64>())
        .collect();

    // Container in the same units.
    let vs = sphere_volume_sum(&radii);
    let nominal_v = vs / 0.62;
    let container = match params.container {
        ContainerShape::Cuboid { aspect } => {
            let s = (nominal_v / (aspect.x * aspect.y * aspect.z)).cbrt();
            Container::Cuboid {
                min: DVec3::ZERO,
                max: aspect * s,
            }
        }
        ContainerShape::Cylinder {
            height_over_diameter: q,
        } => {
            let r = (nominal_v / (2.0 * std::f64::consts::PI * q)).cbrt();
            Container::Cylinder {
                base_center: DVec3::ZERO,
                radius: r,
                height: 2.0 * r * q,
            }
        }
        ContainerShape::Periodic { aspect } => {
            let s = (nominal_v / (aspect.x * aspect.y * aspect.z)).cbrt();
            Container::Periodic(PeriodicCell::new(aspect * s)?)
        }
        ContainerShape::Given(c) => c.scaled(1.0 / params.mean_radius_m),
    };
    let s0 = (params.initial_fraction * container.volume() / vs).cbrt();
    radii.iter_mut().for_each(|r| *r *= s0);
    if let Some(cell) = container.periodic_cell() {
        // Overlaps are resolved through minimum images, so no contact may reach half the
        // cell (radii only shrink from here on).
        let rmax = radii.iter().copied().fold(0.0, f64::max);
        cell.check_reach(2.0 * rmax)
            .map_err(|_| DomainError::InvalidCount {
                name: "n_elements",
                value: n,
                reason: "too few elements for a periodic cell: it must be wider than four \
                         largest diameters",
            })?;
    }

    let mut positions: Vec<DVec3> = radii
        .iter()
        .map(|&r| random_point(&container, r, &mut rng))
        .collect();

    // Reorder by cell for memory locality (a deterministic permutation).
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let cl = CellList::build(&positions, 2.0 * rmax);
    let order = cl.order().to_vec();
    positions = order.iter().map(|&i| positions[i as usize]).collect();
    radii = order.iter().map(|&i| radii[i as usize]).collect();

    let mut relax = Relaxer::new(positions, radii, container, 1.0);
    let tol = params.overlap_tolerance;
    let mut ftol = 1e-4;
    let (steps0, steps, epsfac) = (
        params.quench_steps,
        params.relax_steps,
        params.decompression_factor,
    );
    relax.fire(steps0, ftol);
    for _round in 0..60 {
        let st = relax.overlap_stats();
        if st.max_pair < 0.1 * tol && st.max_wall < 0.1 * tol {
            break;
        }
        let eps = (epsfac * st.mean_pair).max(0.02 * tol);
        relax.scale_radii(1.0 - eps);
        ftol = (0.02 * eps).max(1e-8);
        relax.fire(steps, ftol);
    }
    cleanup(&mut relax, 0.2 * tol);

    let Relaxer {
        pos: mut positions,
        mut radii,
        ..
    } = relax;
    // Back to SI.
    let scale = match params.container {
        ContainerShape::Given(_) => params.mean_radius_m,
        _ => params.mean_radius_m * n as f64 / radii.iter().sum::<f64>(),
    };
    positions.iter_mut().for_each(|p| *p *= scale);
    radii.iter_mut().for_each(|r| *r *= scale);
    let container = match params.container {
        ContainerShape::Given(c) => c,
        _ => container.scaled(scale),
    };
    if let Some(cell) = container.periodic_cell() {
        positions.iter_mut().for_each(|p| *p = cell.wrap(*p));
    }
    Ok(Sample::new(positions, radii, container))
}

/// Shrinks radii so no pair overlaps by more than `tol` × the smaller radius and no sphere
/// crosses a wall.
fn cleanup(relax: &mut Relaxer, tol: f64) {
    for _ in 0..10 {
        let pairs = relax.overlapping_pairs();
        let mut changed = false;
        for (i, j, _) in pairs {
            let (i, j) = (i as usize, j as usize);
            let ov = relax.radii[i] + relax.radii[j] - relax.distance(i, j);
            if ov > tol * relax.radii[i].min(relax.radii[j]) {
                relax.radii[i] -= 0.5 * ov;
                relax.radii[j] -= 0.5 * ov;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let c = *relax.container();
    for i in 0..relax.pos.len() {
        let d = c.wall_distance(relax.pos[i]);
        if d < relax.radii[i] {
            relax.radii[i] = d.max(1e-3 * relax.radii[i]);
        }
    }
}
