//! Periodic cuboid cells: the one place where minimum-image geometry lives.
//!
//! A [`PeriodicCell`] is the box `[0, L_x) × [0, L_y) × [0, L_z)` tiled through all of
//! space. An element at `x` stands for all its images `x + s∘L`, `s ∈ ℤ³` (`∘` the
//! component-wise product). Every periodic computation of the workspace goes through the
//! three functions here:
//!
//! * [`PeriodicCell::wrap`] maps a point into the cell, `x − L∘⌊x/L⌋`;
//! * [`PeriodicCell::minimum_image`] maps a separation onto its shortest image,
//!   `d − L∘round(d/L)` (each component in `[−L/2, L/2]`);
//! * [`PeriodicCell::image_shift`] gives the integer cell offset `s` of that image, so a bond
//!   from `i` to `j` has the vector `x_j + s∘L − x_i` ([`PeriodicCell::offset`]).
//!
//! The minimum image is the right neighbour only for separations shorter than half the
//! cell: with every interaction reach `r < min(L)/2` a pair has at most one image within
//! reach, so a bond is fixed by its two elements and its shift. Builders check this and
//! fail with [`DomainError::PeriodicCellTooSmall`] rather than miss or double a neighbour.

use glam::DVec3;

use crate::error::{DomainError, check_positive};

/// Integer cell offset of a bond's far end: the bond from `i` to `j` joins `x_i` to the
/// image `x_j + s∘L`. Zero in a non-periodic sample; each component in −1..=1 for
/// positions inside the cell and bonds shorter than half the cell.
pub type ImageShift = [i8; 3];

/// A periodic cuboid cell `[0, L_x) × [0, L_y) × [0, L_z)`, SI (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicCell {
    lengths: DVec3,
}

impl PeriodicCell {
    /// A cell with edge lengths `lengths` (m, all finite and > 0).
    ///
    /// # Errors
    /// [`DomainError::InvalidParameter`] for a non-positive or non-finite length.
    pub fn new(lengths: DVec3) -> Result<Self, DomainError> {
        for v in lengths.to_array() {
            check_positive("periodic cell length", v)?;
        }
        Ok(Self { lengths })
    }

    /// A cubic cell of edge `edge` (m).
    ///
    /// # Errors
    /// As [`PeriodicCell::new`].
    pub fn cube(edge: f64) -> Result<Self, DomainError> {
        Self::new(DVec3::splat(edge))
    }

    /// Edge lengths `(L_x, L_y, L_z)`, m.
    pub fn lengths(&self) -> DVec3 {
        self.lengths
    }

    /// Cell volume, m³.
    pub fn volume(&self) -> f64 {
        self.lengths.x * self.lengths.y * self.lengths.z
    }

    /// The shortest edge, m.
    pub fn min_length(&self) -> f64 {
        self.lengths.min_element()
    }

    /// The longest interaction reach for which minimum images are unique: half the
    /// shortest edge.
    pub fn max_reach(&self) -> f64 {
        0.5 * self.min_length()
    }

    /// Fails with [`DomainError::PeriodicCellTooSmall`] unless `reach < max_reach()`.
    pub fn check_reach(&self, reach: f64) -> Result<(), DomainError> {
        if reach < self.max_reach() {
            Ok(())
        } else {
            Err(DomainError::PeriodicCellTooSmall {
                reach_m: reach,
                min_length_m: self.min_length(),
            })
        }
    }

    /// The image of `p` inside the cell, each component in `[0, L)`.
    pub fn wrap(&self, p: DVec3) -> DVec3 {
        let mut q = p - self.lengths * (p / self.lengths).floor();
        // `x − L⌊x/L⌋` can round up to exactly L for x just below a multiple of L.
        for a in 0..3 {
            if !(0.0..self.lengths[a]).contains(&q[a]) {
                q[a] = 0.0;
            }
        }
        q
    }

    /// The shortest image of the separation `d`: `d − L∘round(d/L)`.
    #[inline]
    pub fn minimum_image(&self, d: DVec3) -> DVec3 {
        d - self.lengths * (d / self.lengths).round()
    }

    /// The minimum-image vector from `from` to `to`.
    #[inline]
    pub fn separation(&self, from: DVec3, to: DVec3) -> DVec3 {
        self.minimum_image(to - from)
    }

    /// The shift `s` with `to + s∘L − from` the minimum image of `to − from`
    /// (saturating at ±127, far beyond any point of a wrapped sample).
    pub fn image_shift(&self, from: DVec3, to: DVec3) -> ImageShift {
        let s = -((to - from) / self.lengths).round();
        [s.x as i8, s.y as i8, s.z as i8]
    }

    /// The translation `s∘L` of a shift, m.
    #[inline]
    pub fn offset(&self, shift: ImageShift) -> DVec3 {
        DVec3::new(
            f64::from(shift[0]),
            f64::from(shift[1]),
            f64::from(shift[2]),
        ) * self.lengths
    }

    /// The cell scaled by `s` (> 0).
    pub(crate) fn scaled(&self, s: f64) -> PeriodicCell {
        PeriodicCell {
            lengths: self.lengths * s,
        }
    }
}
