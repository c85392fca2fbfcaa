//! Neighbour search for post-failure contacts: a small, deterministic uniform cell grid.
//!
//! Private on purpose: it is named [`CellGrid`] and has one entry point,
//! [`CellGrid::pairs_within`], so a shared cell list from another crate can replace it.

use glam::DVec3;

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
        let cells = nx * ny * nz;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        self.cell_of.clear();
        for p in positions {
            let c = self.cell_index(*p);
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        let mut fill: Vec<u32> = self.start[..cells].to_vec();
        for (e, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = e as u32;
            fill[c as usize] += 1;
        }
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
}
