//! Spherical inclusions (the alumina phase) placed in a packed sample.
//!
//! # Method
//!
//! Random sequential addition of hard spheres jams near 38 % volume fraction, short of the
//! 45 % the study needs. Instead, `n` inclusion centres are drawn uniformly and the overlap
//! energy of the inclusions (as soft spheres, inflated by 0.1 % for a safety gap) is
//! minimised with the same FIRE engine that packs the elements: below the jamming fraction
//! of equal spheres (≈ 0.64 in bulk) a random start relaxes to a zero-energy,
//! overlap-free configuration, which is then checked exactly (pairwise distances ≥ D and
//! walls). A failure retries from another random start (seeded deterministically), up to
//! [`InclusionParams::attempts`] times.
//!
//! The number of inclusions is chosen so the **element** volume fraction
//! (`Sample::phase_volume_fraction(phase)`) is nearest the target: start from the geometric
//! estimate, measure, correct `n` by the ratio, and keep the best of a few tries. An element
//! belongs to the inclusion when its centre lies inside the inclusion sphere (strictly).
//!
//! # Boundary
//!
//! By default ([`InclusionBoundary::Inside`]) inclusions lie fully inside the container, like
//! particles in a cast composite. [`InclusionBoundary::CutBoundary`] only keeps their
//! centres inside, as in a specimen machined out of a larger block: this reaches higher
//! fractions in small samples where walls exclude a large volume.
//!
//! In a periodic cell there are no walls and the boundary setting does not matter:
//! inclusions wrap across the cell faces (overlaps and membership are decided on minimum
//! images), so the microstructure is itself periodic. An inclusion must then be narrower
//! than half the shortest cell edge, so it cannot meet its own image or two images of
//! another inclusion.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::cell::CellList;
use crate::error::{DomainError, check_positive, invalid};
use crate::relax::Relaxer;
use crate::sample::{Container, Inclusion, Sample};

/// Where inclusions may lie relative to the container walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InclusionBoundary {
    /// Fully inside the container (default).
    #[default]
    Inside,
    /// Centre inside the container; the sphere may be cut by the walls.
    CutBoundary,
}

/// Parameters of [`place_inclusions`].
#[derive(Debug, Clone, PartialEq)]
pub struct InclusionParams {
    /// Inclusion diameter, m (> 0, ≤ the smallest container extent). Default 4 mm: eight
    /// diameters of the default 0.5 mm-radius element, so an inclusion is resolved by
    /// ~200–300 elements.
    pub diameter_m: f64,
    /// Target volume fraction of the inclusion phase, by element volumes, in [0, 0.6].
    /// Default 0.30 (the study uses 0.15, 0.30, 0.45).
    pub volume_fraction: f64,
    /// Accepted |achieved − target| (absolute). Default 0.015.
    pub tolerance: f64,
    /// Phase id given to elements inside an inclusion. Default 1.
    pub phase: u8,
    /// Where inclusions may lie. Default [`InclusionBoundary::Inside`].
    pub boundary: InclusionBoundary,
    /// Seed for the inclusion positions.
    pub seed: u64,
    /// Random starts tried per inclusion count before giving up. Default 6.
    pub attempts: usize,
}

impl Default for InclusionParams {
    fn default() -> Self {
        Self {
            diameter_m: 4e-3,
            volume_fraction: 0.30,
            tolerance: 0.015,
            phase: 1,
            boundary: InclusionBoundary::Inside,
            seed: 0,
            attempts: 6,
        }
    }
}

/// What [`place_inclusions`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct InclusionReport {
    /// Number of inclusions placed.
    pub n_inclusions: usize,
    /// Requested fraction.
    pub target_fraction: f64,
    /// Achieved element volume fraction of the inclusion phase.
    pub achieved_fraction: f64,
    /// `achieved − target`.
    pub error: f64,
    /// Σ inclusion volumes / container volume (counting the whole spheres).
    pub geometric_fraction: f64,
    /// Elements assigned to the inclusion phase.
    pub n_elements_in_inclusions: usize,
}

/// Places non-overlapping spherical inclusions in `sample` and assigns the elements whose
/// centre lies inside one to `params.phase` (all others to phase 0). Replaces
/// `sample.inclusions`. See the [module documentation](self).
///
/// # Errors
/// [`DomainError::InclusionTooLarge`] when the diameter exceeds the smallest container
/// extent, [`DomainError::FractionUnreachable`] when the fraction cannot be placed or met
/// within the tolerance (with the achievable limit), [`DomainError::InvalidParameter`] for
/// a non-positive diameter or a fraction outside [0, 0.6].
pub fn place_inclusions(
    sample: &mut Sample,
    params: &InclusionParams,
) -> Result<InclusionReport, DomainError> {
    check_positive("diameter_m", params.diameter_m)?;
    let f = params.volume_fraction;
    if !(0.0..=1.0).contains(&f) {
        return Err(invalid("volume_fraction", f, "must be in [0, 1]"));
    }
    check_positive("tolerance", params.tolerance)?;
    if sample.is_empty() {
        return Err(DomainError::InvalidCount {
            name: "elements",
            value: 0,
            reason: "the sample is empty",
        });
    }
    let (max, fits) = match sample.periodic_cell() {
        Some(cell) => {
            // The soft spheres of the placement are inflated by 0.1 %.
            let max = 0.5 * cell.min_length() / INFLATE;
            (max, params.diameter_m < max)
        }
        None => {
            let max = sample.container.min_extent();
            (max, params.diameter_m <= max)
        }
    };
    if !fits {
        return Err(DomainError::InclusionTooLarge {
            diameter_m: params.diameter_m,
            max_m: max,
        });
    }
    if f > 0.6 {
        return Err(DomainError::FractionUnreachable {
            target: f,
            limit: 0.6,
            reason: "equal spheres jam at ≈ 0.64 in bulk, less in a container".into(),
        });
    }
    let r = 0.5 * params.diameter_m;
    let v_inc = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let vc = sample.container.volume();
    let mut n = (f * vc / v_inc).round() as usize;
    let mut best: Option<(f64, Vec<DVec3>)> = None;
    let mut tried = Vec::new();
    let mut best_limit = 0.0f64;
    for _iter in 0..6 {
        if n == 0 {
            let fr = 0.0;
            if best
                .as_ref()
                .is_none_or(|b| (b.0 - f).abs() > (fr - f).abs())
            {
                best = Some((fr, Vec::new()));
            }
            if tried.contains(&1) || f * vc / v_inc < 0.5 {
                break;
            }
            n = 1;
        }
        tried.push(n);
        let Some(centres) = try_place(&sample.container, n, r, params) else {
            // Too many: go down until something fits, to say where the limit is.
            if best.is_some() {
                break;
            }
            let mut m = n;
            while m > 1 {
                m = ((m as f64) * 0.92).floor() as usize;
                if let Some(c) = try_place(&sample.container, m, r, params) {
                    best_limit = element_fraction(sample, &c, r);
                    break;
                }
            }
            return Err(DomainError::FractionUnreachable {
                target: f,
                limit: best_limit,
                reason: format!(
                    "{n} non-overlapping inclusions of diameter {} m could not be placed",
                    params.diameter_m
                ),
            });
        };
        let fr = element_fraction(sample, &centres, r);
        best_limit = best_limit.max(fr);
        let share = fr / n as f64;
        if best
            .as_ref()
            .is_none_or(|b| (b.0 - f).abs() > (fr - f).abs())
        {
            best = Some((fr, centres));
        }
        if (fr - f).abs() <= 0.5 * share {
            break;
        }
        let mut next = ((n as f64) * f / fr.max(1e-12)).round() as usize;
        if next == n {
            next = if fr < f { n + 1 } else { n - 1 };
        }
        if tried.contains(&next) {
            break;
        }
        n = next;
    }
    let (fr, centres) = best.unwrap_or((0.0, Vec::new()));
    if (fr - f).abs() > params.tolerance {
        return Err(DomainError::FractionUnreachable {
            target: f,
            limit: best_limit,
            reason: format!(
                "the nearest inclusion count gives {fr:.4} (tolerance ±{}); \
                 use smaller inclusions or a larger sample",
                params.tolerance
            ),
        });
    }
    assign(sample, &centres, r, params.phase);
    sample.inclusions = centres
        .iter()
        .map(|&c| Inclusion {
            center: c,
            radius: r,
        })
        .collect();
    let achieved = sample.phase_volume_fraction(params.phase);
    Ok(InclusionReport {
        n_inclusions: centres.len(),
        target_fraction: f,
        achieved_fraction: achieved,
        error: achieved - f,
        geometric_fraction: centres.len() as f64 * v_inc / vc,
        n_elements_in_inclusions: sample.phases.iter().filter(|&&p| p == params.phase).count(),
    })
}

/// Relative inflation of the inclusions during placement: a safety gap between them.
const INFLATE: f64 = 1.0 + 1e-3;

/// Tries to place `n` spheres of radius `r`; `None` if every attempt leaves an overlap.
fn try_place(c: &Container, n: usize, r: f64, params: &InclusionParams) -> Option<Vec<DVec3>> {
    // Work in units of the inclusion radius.
    let cu = c.scaled(1.0 / r);
    let inflate = INFLATE;
    let wall_factor = match params.boundary {
        InclusionBoundary::Inside => 1.0,
        InclusionBoundary::CutBoundary => 0.0,
    };
    for attempt in 0..params.attempts.max(1) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(
            params.seed ^ (n as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((attempt as u64) << 48),
        );
        let (lo, hi) = cu.aabb();
        let pos: Vec<DVec3> = (0..n)
            .map(|_| {
                loop {
                    let p = DVec3::new(
                        lo.x + rng.random::<f64>() * (hi.x - lo.x),
                        lo.y + rng.random::<f64>() * (hi.y - lo.y),
                        lo.z + rng.random::<f64>() * (hi.z - lo.z),
                    );
                    if cu.wall_distance(p) >= wall_factor * inflate.min(0.5 * cu.min_extent()) {
                        break p;
                    }
                }
            })
            .collect();
        let mut relax = Relaxer::new(pos, vec![inflate; n], cu, wall_factor);
        relax.fire(30_000, 1e-13);
        let mut pos: Vec<DVec3> = relax.pos.iter().map(|&p| p * r).collect();
        if let Some(cell) = c.periodic_cell() {
            pos.iter_mut().for_each(|p| *p = cell.wrap(*p));
        }
        if valid(c, &pos, r, wall_factor) {
            return Some(pos);
        }
    }
    None
}

/// Exact check: no two spheres closer than `2r` (minimum images in a periodic cell), and
/// inside the walls.
fn valid(c: &Container, pos: &[DVec3], r: f64, wall_factor: f64) -> bool {
    for (i, p) in pos.iter().enumerate() {
        if c.wall_distance(*p) < wall_factor * r {
            return false;
        }
        for q in &pos[i + 1..] {
            if separation2(c, *p, *q) < 4.0 * r * r {
                return false;
            }
        }
    }
    true
}

/// Squared distance between `a` and `b` in `c` (minimum image in a periodic cell).
fn separation2(c: &Container, a: DVec3, b: DVec3) -> f64 {
    match c.periodic_cell() {
        Some(cell) => cell.separation(a, b).length_squared(),
        None => a.distance_squared(b),
    }
}

/// Calls `f(element, inside)` for every element.
fn membership(sample: &Sample, centres: &[DVec3], r: f64) -> Vec<bool> {
    if centres.is_empty() {
        return vec![false; sample.len()];
    }
    let c = &sample.container;
    let cl = match c.periodic_cell() {
        Some(cell) => CellList::build_periodic(centres, cell, 2.0 * r),
        None => CellList::build(centres, 2.0 * r),
    };
    sample
        .positions
        .iter()
        .map(|&p| {
            let mut inside = false;
            cl.for_each_candidate(p, |k| {
                inside |= separation2(c, p, centres[k as usize]) < r * r;
            });
            inside
        })
        .collect()
}

fn element_fraction(sample: &Sample, centres: &[DVec3], r: f64) -> f64 {
    let m = membership(sample, centres, r);
    let (mut num, mut den) = (0.0, 0.0);
    for (k, rr) in sample.radii.iter().enumerate() {
        let v = rr * rr * rr;
        den += v;
        if m[k] {
            num += v;
        }
    }
    num / den
}

fn assign(sample: &mut Sample, centres: &[DVec3], r: f64, phase: u8) {
    let m = membership(sample, centres, r);
    for (p, inside) in sample.phases.iter_mut().zip(m) {
        *p = if inside { phase } else { 0 };
    }
}

/// Puts the given inclusions (centre and radius each, m) in `sample` and assigns the
/// elements whose centre lies strictly inside one to `phase` (all others to phase 0), as
/// [`place_inclusions`] does for the ones it places: a scene built by hand, such as one
/// inclusion at the centre of the sample. Replaces `sample.inclusions`; an empty list gives
/// the matrix alone.
///
/// The inclusions may not overlap (minimum images in a periodic cell, where each must also
/// be narrower than half the shortest cell edge) and each centre must lie inside the
/// container; a sphere may be cut by the walls, as in a specimen machined out of a block.
///
/// # Errors
/// [`DomainError::InvalidParameter`] for a non-positive radius, a non-finite centre, a
/// centre outside the container or two overlapping inclusions;
/// [`DomainError::InclusionTooLarge`] for one too wide for the periodic cell;
/// [`DomainError::InvalidCount`] for an empty sample or phase 0 (the matrix).
pub fn set_inclusions(
    sample: &mut Sample,
    inclusions: &[Inclusion],
    phase: u8,
) -> Result<InclusionReport, DomainError> {
    if sample.is_empty() {
        return Err(DomainError::InvalidCount {
            name: "elements",
            value: 0,
            reason: "the sample is empty",
        });
    }
    if phase == 0 {
        return Err(DomainError::InvalidCount {
            name: "phase",
            value: 0,
            reason: "phase 0 is the matrix; inclusions need another",
        });
    }
    let c = sample.container;
    for (k, inc) in inclusions.iter().enumerate() {
        check_positive("inclusion radius", inc.radius)?;
        for v in inc.center.to_array() {
            if !v.is_finite() {
                return Err(invalid("inclusion centre", v, "must be finite"));
            }
        }
        if let Some(cell) = c.periodic_cell() {
            if 2.0 * inc.radius >= cell.min_length() * 0.5 {
                return Err(DomainError::InclusionTooLarge {
                    diameter_m: 2.0 * inc.radius,
                    max_m: 0.5 * cell.min_length(),
                });
            }
        } else if c.wall_distance(inc.center) < 0.0 {
            return Err(invalid(
                "inclusion centre",
                c.wall_distance(inc.center),
                format!(
                    "inclusion {k} at {:?} m lies outside the container (distance to its wall, m)",
                    inc.center.to_array()
                ),
            ));
        }
        for other in &inclusions[..k] {
            let d = separation2(&c, inc.center, other.center).sqrt();
            if d < inc.radius + other.radius {
                return Err(invalid(
                    "inclusion centre distance",
                    d,
                    format!(
                        "inclusion {k} overlaps an earlier one: centres closer than the sum of the radii, {} m",
                        inc.radius + other.radius
                    ),
                ));
            }
        }
    }
    for (e, p) in sample.phases.iter_mut().enumerate() {
        let x = sample.positions[e];
        let inside = inclusions
            .iter()
            .any(|inc| separation2(&c, x, inc.center) < inc.radius * inc.radius);
        *p = if inside { phase } else { 0 };
    }
    sample.inclusions = inclusions.to_vec();
    let achieved = sample.phase_volume_fraction(phase);
    let v_inc: f64 = inclusions
        .iter()
        .map(|i| 4.0 / 3.0 * std::f64::consts::PI * i.radius.powi(3))
        .sum();
    Ok(InclusionReport {
        n_inclusions: inclusions.len(),
        target_fraction: achieved,
        achieved_fraction: achieved,
        error: 0.0,
        geometric_fraction: v_inc / c.volume(),
        n_elements_in_inclusions: sample.phases.iter().filter(|&&p| p == phase).count(),
    })
}
