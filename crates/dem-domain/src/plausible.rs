//! Whether a sample read from files can be what it claims: a bonded packing of the spheres
//! it lists. A sample this crate packs and bonds always is; one imported from another code,
//! or edited by hand, may not be, and a solver would then return numbers that look like a
//! result (an element moved far away, still bonded, gives a Poisson's ratio of 1e10).
//!
//! The limits follow from how samples are made here: a bond joins two elements no farther
//! apart than [`crate::BondingParams::max_cutoff_factor`] times the sum of their radii
//! (3 by default, beyond which bonds are not local), a jammed packing overlaps its spheres
//! by a small part of a radius, and every element sits among the others.

use glam::DVec3;

use crate::cell::CellList;
use crate::error::DomainError;
use crate::sample::Sample;

/// What a plausible sample keeps within. The defaults are those of the samples this crate
/// makes, with a wide margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlausibleLimits {
    /// The longest bond, as a multiple of `R_i + R_j` of its elements. Default 3, the
    /// bonding's largest candidate cutoff.
    pub max_bond_length_factor: f64,
    /// The deepest overlap of two elements, `R_i + R_j − d`, as a fraction of the smaller
    /// radius. Default 0.5: one element half inside another.
    pub max_overlap: f64,
    /// How far an element may lie outside the box that holds the central 90 % of the
    /// elements along each axis, as a multiple of that box's extent (plus two of the
    /// largest diameters). Default 1.
    pub max_outlier_distance: f64,
}

impl Default for PlausibleLimits {
    fn default() -> Self {
        Self {
            max_bond_length_factor: 3.0,
            max_overlap: 0.5,
            max_outlier_distance: 1.0,
        }
    }
}

/// What makes a sample implausible ([`Sample::check_plausible`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleDefect {
    /// A position or radius is not finite, or a radius not positive.
    #[error(
        "element {element} has position {position} and radius {radius} m: both must be finite and the radius positive"
    )]
    BadElement {
        /// The element.
        element: usize,
        /// Its centre, m.
        position: DVec3,
        /// Its radius, m.
        radius: f64,
    },
    /// A bond far longer than its elements' radii allow.
    #[error(
        "bond {bond} (elements {i} and {j}) is {length:.4e} m long, {factor:.3} x (R_i + R_j); a bond longer than {limit} x (R_i + R_j) is not local"
    )]
    BondTooLong {
        /// The bond.
        bond: usize,
        /// Its elements.
        i: u32,
        /// Its elements.
        j: u32,
        /// Its length, m.
        length: f64,
        /// Its length over `R_i + R_j`.
        factor: f64,
        /// The limit.
        limit: f64,
    },
    /// Two elements overlap by more than the limit.
    #[error(
        "elements {i} and {j} overlap by {overlap:.3} of the smaller radius (at most {limit} is plausible)"
    )]
    Overlap {
        /// The elements.
        i: u32,
        /// The elements.
        j: u32,
        /// `R_i + R_j − d` over the smaller radius.
        overlap: f64,
        /// The limit.
        limit: f64,
    },
    /// An element far outside where the others are.
    #[error(
        "element {element} at {position} m lies {distance:.4e} m outside the box [{lo}, {hi}] m that holds the other elements"
    )]
    FarAway {
        /// The element.
        element: usize,
        /// Its centre, m.
        position: DVec3,
        /// How far outside the box, m.
        distance: f64,
        /// The box: lower corner, m.
        lo: DVec3,
        /// The box: upper corner, m.
        hi: DVec3,
    },
}

impl Sample {
    /// Checks the sample against `limits`: finite elements with positive radii, then no
    /// element far from the others, no bond longer than the limit, and no two elements
    /// overlapping more than the limit (minimum images in a periodic cell). Linear in the
    /// sample size (a cell list for the overlaps, once the outliers are ruled out).
    ///
    /// # Errors
    /// [`DomainError::Implausible`] with the first defect found.
    pub fn check_plausible(&self, limits: &PlausibleLimits) -> Result<(), DomainError> {
        let defect = |d: SampleDefect| Err(DomainError::Implausible(Box::new(d)));
        for (element, (&position, &radius)) in self.positions.iter().zip(&self.radii).enumerate() {
            if !(position.is_finite() && radius.is_finite() && radius > 0.0) {
                return defect(SampleDefect::BadElement {
                    element,
                    position,
                    radius,
                });
            }
        }
        if self.is_empty() {
            return Ok(());
        }
        let r_max = self.radii.iter().copied().fold(0.0, f64::max);
        if self.periodic_cell().is_none()
            && let Some(d) = self.outlier(limits.max_outlier_distance, r_max)
        {
            return defect(d);
        }
        for (b, bond) in self.bonds.iter().enumerate() {
            let (i, j) = (bond.i as usize, bond.j as usize);
            let length = self.bond_vector(b).length();
            let factor = length / (self.radii[i] + self.radii[j]);
            // (Finite: the positions and radii are checked above.)
            if factor > limits.max_bond_length_factor {
                return defect(SampleDefect::BondTooLong {
                    bond: b,
                    i: bond.i,
                    j: bond.j,
                    length,
                    factor,
                    limit: limits.max_bond_length_factor,
                });
            }
        }
        let grid = match self.periodic_cell() {
            Some(cell) => CellList::build_periodic(&self.positions, cell, 2.0 * r_max),
            None => CellList::build(&self.positions, 2.0 * r_max),
        };
        for (i, j) in grid.pairs_within(&self.positions, &self.radii, 1.0) {
            let (iu, ju) = (i as usize, j as usize);
            let d = self.separation(iu, ju).length();
            let overlap =
                (self.radii[iu] + self.radii[ju] - d) / self.radii[iu].min(self.radii[ju]);
            if overlap > limits.max_overlap {
                return defect(SampleDefect::Overlap {
                    i,
                    j,
                    overlap,
                    limit: limits.max_overlap,
                });
            }
        }
        Ok(())
    }

    /// The first element farther than `factor` extents (plus two largest diameters)
    /// outside the box of the central 90 % of the elements along each axis. Robust to the
    /// outliers it looks for: a quantile box, not the bounding box.
    fn outlier(&self, factor: f64, r_max: f64) -> Option<SampleDefect> {
        let n = self.len();
        let mut lo = DVec3::ZERO;
        let mut hi = DVec3::ZERO;
        let mut values = Vec::with_capacity(n);
        for axis in 0..3 {
            values.clear();
            values.extend(self.positions.iter().map(|p| p[axis]));
            values.sort_unstable_by(f64::total_cmp);
            let q = |f: f64| values[((n - 1) as f64 * f).round() as usize];
            let (a, b) = (q(0.05), q(0.95));
            let reach = factor * (b - a) + 4.0 * r_max;
            lo[axis] = a - reach;
            hi[axis] = b + reach;
        }
        self.positions.iter().enumerate().find_map(|(element, &p)| {
            let outside = (lo - p).max(p - hi).max(DVec3::ZERO);
            (outside != DVec3::ZERO).then(|| SampleDefect::FarAway {
                element,
                position: p,
                distance: outside.length(),
                lo,
                hi,
            })
        })
    }
}
