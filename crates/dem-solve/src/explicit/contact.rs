//! Neighbour search for post-failure contacts: a small, deterministic uniform cell grid.
//!
//! Private on purpose: it is named [`CellGrid`] and has two entry points,
//! [`CellGrid::pairs_within`] and its periodic form [`CellGrid::periodic_pairs_within`], so a
//! shared cell list from another crate can replace it.

use dem_domain::PeriodicCell;
use glam::{DMat3, DVec3};

/// A uniform grid of cubic cells over the bounding box of the centres, counting-sorted so
/// that each cell lists its elements in increasing index order.
#[derive(Debug, Default)]
pub(crate) struct CellGrid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl CellGrid {
    /// Calls `visit(i, j)` (i < j) for every pair whose centre distance is below
    /// `R_i + R_j + margin`, in a deterministic order (by i, then by cell, then by j).
    /// Buffers are reused between calls.
    pub(crate) fn pairs_within(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        margin: f64,
        mut visit: impl FnMut(u32, u32),
    ) {
        let n = positions.len();
        if n < 2 {
            return;
        }
        let max_r = radii.iter().copied().fold(0.0, f64::max);
        let (lo, hi) = positions.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let extent = (hi - lo).max(DVec3::splat(1e-300));
        let mut cell = 2.0 * max_r + margin;
        // Keep the grid at most ~2 cells per element (scattered fragments).
        loop {
            let q = (extent / cell).floor();
            let dims = [q.x as usize + 1, q.y as usize + 1, q.z as usize + 1];
            if dims[0] * dims[1] * dims[2] <= 2 * n + 8 {
                self.dims = dims;
                break;
            }
            cell *= 1.5;
        }
        self.origin = lo;
        self.cell = cell;
        let [nx, ny, nz] = self.dims;
        let cell_of: Vec<u32> = positions
            .iter()
            .map(|p| self.cell_index(*p) as u32)
            .collect();
        self.bin(nx * ny * nz, cell_of);
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            let (cx, cy, cz) = (c % nx, (c / nx) % ny, c / (nx * ny));
            for dz in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
                for dy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    for dx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                        let d = dx + nx * (dy + ny * dz);
                        for &j in &self.items[self.start[d] as usize..self.start[d + 1] as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            let reach = radii[i] + radii[j as usize] + margin;
                            if positions[i].distance_squared(positions[j as usize]) < reach * reach
                            {
                                visit(i as u32, j);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The periodic form of [`CellGrid::pairs_within`]: the elements at world positions
    /// `positions` live in `cell` mapped to the world by `map` (F = I + E); each pair
    /// `(i, j)`, i < j, whose nearest images are within `r_i + r_j + margin` is visited once,
    /// with the reference offset k∘L₀ (k integer) that makes x_j + F·(k∘L₀) − x_i that
    /// nearest image's chord.
    ///
    /// The search runs in the reference frame ξ = F⁻¹x, wrapped into the cell, on a grid whose
    /// cells are at least the reach stretched by 1/(1 − ‖E‖) (so no pair within reach is
    /// missed) and whose neighbours wrap around the faces. A pair has one nearest image while
    /// the reach is below half the smallest edge (dem-domain's `PeriodicCell::max_reach`).
    pub(crate) fn periodic_pairs_within(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        margin: f64,
        cell: &PeriodicCell,
        map: DMat3,
        mut visit: impl FnMut(u32, u32, DVec3),
    ) {
        let n = positions.len();
        if n < 2 {
            return;
        }
        let lengths = cell.lengths();
        let inverse = map.inverse();
        let strain = map - DMat3::IDENTITY;
        let norm = (strain.x_axis.length_squared()
            + strain.y_axis.length_squared()
            + strain.z_axis.length_squared())
        .sqrt();
        let max_r = radii.iter().copied().fold(0.0, f64::max);
        let size = (2.0 * max_r + margin) / (1.0 - norm).max(0.5);
        let dims = [0, 1, 2].map(|a| ((lengths[a] / size).floor() as usize).max(1));
        let [nx, ny, nz] = dims;
        // Wrapped reference coordinates and the whole cells taken off.
        let mut wrapped = Vec::with_capacity(n);
        let mut whole = Vec::with_capacity(n);
        for &x in positions {
            let xi = inverse * x;
            let w = (xi / lengths).floor();
            wrapped.push(xi - w * lengths);
            whole.push(w);
        }
        let index = |p: DVec3| -> [usize; 3] {
            std::array::from_fn(|a| {
                (((p[a] / lengths[a]) * dims[a] as f64) as usize).min(dims[a] - 1)
            })
        };
        let cell_of: Vec<u32> = wrapped
            .iter()
            .map(|&p| {
                let [cx, cy, cz] = index(p);
                (cx + nx * (cy + ny * cz)) as u32
            })
            .collect();
        self.bin(nx * ny * nz, cell_of);
        let wrap = |c: usize, d: usize, n: usize| (c + n + d - 1) % n;
        let mut around = Vec::with_capacity(27);
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            let (cx, cy, cz) = (c % nx, (c / nx) % ny, c / (nx * ny));
            around.clear();
            for dz in 0..3 {
                for dy in 0..3 {
                    for dx in 0..3 {
                        around.push(
                            wrap(cx, dx, nx) + nx * (wrap(cy, dy, ny) + ny * wrap(cz, dz, nz)),
                        );
                    }
                }
            }
            // A grid with fewer than three cells along an axis reaches a cell twice.
            around.sort_unstable();
            around.dedup();
            for &d in &around {
                for &j in &self.items[self.start[d] as usize..self.start[d + 1] as usize] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let shift = cell.image_shift(wrapped[i], wrapped[j]);
                    let chord = wrapped[j] + cell.offset(shift) - wrapped[i];
                    let reach = radii[i] + radii[j] + margin;
                    if (map * chord).length_squared() < reach * reach {
                        let k = DVec3::new(
                            f64::from(shift[0]),
                            f64::from(shift[1]),
                            f64::from(shift[2]),
                        ) + whole[i]
                            - whole[j];
                        visit(i as u32, j as u32, k * lengths);
                    }
                }
            }
        }
    }

    /// Counting-sorts the points into `cells` cells by their cell `cell_of`: each cell lists
    /// its points in increasing index order.
    fn bin(&mut self, cells: usize, cell_of: Vec<u32>) {
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for &c in &cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(cell_of.len(), 0);
        let mut fill: Vec<u32> = self.start[..cells].to_vec();
        for (e, &c) in cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = e as u32;
            fill[c as usize] += 1;
        }
        self.cell_of = cell_of;
    }

    fn cell_index(&self, p: DVec3) -> usize {
        let [nx, ny, nz] = self.dims;
        let q = ((p - self.origin) / self.cell).floor();
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        clamp(q.x, nx) + nx * (clamp(q.y, ny) + ny * clamp(q.z, nz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_finds_the_same_pairs_as_brute_force() {
        let positions: Vec<DVec3> = (0..300)
            .map(|i| {
                let f = i as f64;
                DVec3::new(
                    (f * 0.731).sin() * 5.0,
                    (f * 1.37).cos() * 5.0,
                    (f * 0.29).sin() * 3.0,
                )
            })
            .collect();
        let radii: Vec<f64> = (0..300)
            .map(|i| 0.3 + 0.2 * ((i as f64) * 0.5).sin().abs())
            .collect();
        let mut found = vec![];
        CellGrid::default().pairs_within(&positions, &radii, 0.1, |i, j| found.push([i, j]));
        found.sort();
        let mut brute = vec![];
        for i in 0..300 {
            for j in i + 1..300 {
                let reach = radii[i] + radii[j] + 0.1;
                if positions[i].distance_squared(positions[j]) < reach * reach {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(found, brute);
        assert!(!brute.is_empty());
    }

    #[test]
    fn periodic_grid_finds_the_nearest_images_of_a_brute_force_search() {
        let cell = PeriodicCell::new(DVec3::new(6.0, 5.0, 4.0)).unwrap();
        let map = DMat3::from_cols_array(&[1.01, 0.002, 0.0, 0.002, 0.995, 0.001, 0.0, 0.001, 1.0]);
        // Positions spread over the cell and a little outside it (elements drift).
        let positions: Vec<DVec3> = (0..400)
            .map(|i| {
                let f = i as f64;
                map * DVec3::new(
                    3.0 + 3.4 * (f * 0.731).sin(),
                    2.5 + 2.8 * (f * 1.37).cos(),
                    2.0 + 2.2 * (f * 0.29).sin(),
                )
            })
            .collect();
        let radii: Vec<f64> = (0..400)
            .map(|i| 0.2 + 0.15 * ((i as f64) * 0.5).sin().abs())
            .collect();
        let mut found = vec![];
        CellGrid::default().periodic_pairs_within(
            &positions,
            &radii,
            0.05,
            &cell,
            map,
            |i, j, k| {
                let d = positions[j as usize] + map * k - positions[i as usize];
                found.push((i, j, (d * 1e9).round().to_array().map(|v| v as i64)));
            },
        );
        found.sort();
        let mut brute = vec![];
        let inverse = map.inverse();
        for i in 0..400 {
            for j in i + 1..400 {
                let reach = radii[i] + radii[j] + 0.05;
                let xi = inverse * (positions[j] - positions[i]);
                let d = map * cell.minimum_image(xi);
                if d.length() < reach {
                    brute.push((
                        i as u32,
                        j as u32,
                        (d * 1e9).round().to_array().map(|v| v as i64),
                    ));
                }
            }
        }
        assert_eq!(found, brute);
        assert!(brute.len() > 100);
    }
}
