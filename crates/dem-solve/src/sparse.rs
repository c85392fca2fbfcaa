//! Block-sparse stiffness matrices with 6×6 blocks (3 translations, 3 rotations per element).
//!
//! The symbolic/numeric split: a [`BlockPattern`] is built once per bond topology (which
//! blocks exist, and where each bond's four blocks live); a [`BlockMatrix`] holds values on it
//! and is refilled whenever the beams change (new parameters, broken bonds) without touching
//! the structure. Rows are stored whole (not only one triangle) so that the product runs in
//! parallel over rows with no write conflicts and a fixed summation order.
//!
//! Each block is stored by columns (the transpose of [`Block`]'s row-major layout), so that
//! the product's inner step, y_i += A_ij x_j, is six column vectors scaled and added: one or
//! two SIMD registers per column instead of six horizontal sums. The kernel is compiled for
//! the best instructions the machine has (pulp's dispatch) and adds each row's six products
//! in the same order with separate multiplies and adds (no fused multiply-add), so its bits
//! do not depend on the instruction set: `y_i[r] += ((A_ir0 x0 + A_ir1 x1) + …) + A_ir5 x5`,
//! exactly as a scalar row-major loop sums it.

use rayon::prelude::*;

use crate::model::BondedModel;

/// One 6×6 block, row-major.
pub type Block = [[f64; 6]; 6];

const ZERO_BLOCK: Block = [[0.0; 6]; 6];

/// Which 6×6 blocks of the global matrix are structurally non-zero.
#[derive(Clone, Debug)]
pub struct BlockPattern {
    n: usize,
    row_start: Vec<usize>,
    cols: Vec<u32>,
    diagonal: Vec<usize>,
    /// Positions of the blocks (i,i), (i,j), (j,i), (j,j) of each pair.
    pair_slots: Vec<[usize; 4]>,
}

impl BlockPattern {
    /// The pattern of `n` elements joined by `pairs` (each a bond or a contact).
    pub fn new(n: usize, pairs: &[[u32; 2]]) -> Self {
        let mut degree = vec![1usize; n];
        for &[i, j] in pairs {
            degree[i as usize] += 1;
            degree[j as usize] += 1;
        }
        let mut neighbours: Vec<Vec<u32>> = (0..n)
            .map(|i| {
                let mut v = Vec::with_capacity(degree[i]);
                v.push(i as u32);
                v
            })
            .collect();
        for &[i, j] in pairs {
            neighbours[i as usize].push(j);
            neighbours[j as usize].push(i);
        }
        let mut row_start = Vec::with_capacity(n + 1);
        let mut cols = Vec::new();
        row_start.push(0);
        for row in &mut neighbours {
            row.sort_unstable();
            row.dedup();
            cols.extend_from_slice(row);
            row_start.push(cols.len());
        }
        let find = |i: usize, j: u32| -> usize {
            let row = &cols[row_start[i]..row_start[i + 1]];
            row_start[i] + row.binary_search(&j).expect("block in pattern")
        };
        let diagonal = (0..n).map(|i| find(i, i as u32)).collect();
        let pair_slots = pairs
            .iter()
            .map(|&[i, j]| {
                let (iu, ju) = (i as usize, j as usize);
                [find(iu, i), find(iu, j), find(ju, i), find(ju, j)]
            })
            .collect();
        Self {
            n,
            row_start,
            cols,
            diagonal,
            pair_slots,
        }
    }

    /// Number of block rows (elements).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the pattern has no rows.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of stored 6×6 blocks.
    pub fn block_count(&self) -> usize {
        self.cols.len()
    }
}

/// A block-sparse symmetric stiffness matrix on a [`BlockPattern`].
#[derive(Clone, Debug)]
pub struct BlockMatrix {
    pattern: BlockPattern,
    /// The stored blocks, each by columns: `columns[k][c][r]` is row r, column c of block k.
    columns: Vec<Block>,
}

/// The transpose of a 6×6 block.
pub(crate) fn transpose(a: &Block) -> Block {
    std::array::from_fn(|r| std::array::from_fn(|c| a[c][r]))
}

/// Bonds per parallel work unit during assembly: the 12×12 matrices of one unit are
/// computed in parallel, then scattered in bond order, so the sums never depend on threads.
const ASSEMBLY_CHUNK: usize = 16_384;

impl BlockMatrix {
    /// A zero matrix on `pattern`.
    pub fn zeros(pattern: BlockPattern) -> Self {
        let columns = vec![ZERO_BLOCK; pattern.cols.len()];
        Self { pattern, columns }
    }

    /// The pattern of the model's bonds, filled with their stiffness about the reference
    /// state.
    pub fn beam_stiffness(model: &BondedModel) -> Self {
        let mut m = Self::zeros(BlockPattern::new(model.len(), &model.ends));
        m.refill(model, None);
        m
    }

    /// The structure.
    pub fn pattern(&self) -> &BlockPattern {
        &self.pattern
    }

    /// Refills the values from the model's beams about the reference state. Bonds with
    /// `active[b] == false` (broken) contribute nothing; the structure is kept.
    pub fn refill(&mut self, model: &BondedModel, active: Option<&[bool]>) {
        assert_eq!(
            model.ends.len(),
            self.pattern.pair_slots.len(),
            "pattern built for another topology"
        );
        self.columns.fill(ZERO_BLOCK);
        let bonds: Vec<usize> = (0..model.ends.len())
            .filter(|&b| active.is_none_or(|a| a[b]))
            .collect();
        for chunk in bonds.chunks(ASSEMBLY_CHUNK) {
            let local: Vec<[[f64; 12]; 12]> = chunk
                .par_iter()
                .map(|&b| model.reference_stiffness(b))
                .collect();
            for (k, &b) in local.iter().zip(chunk) {
                self.add_pair(b, k);
            }
        }
    }

    /// Adds a pair's 12×12 matrix (DOF order P₁, ω₁, P₂, ω₂) to its four blocks.
    pub fn add_pair(&mut self, pair: usize, k: &[[f64; 12]; 12]) {
        let slots = self.pattern.pair_slots[pair];
        for (s, (br, bc)) in slots.iter().zip([(0, 0), (0, 6), (6, 0), (6, 6)]) {
            let block = &mut self.columns[*s];
            for r in 0..6 {
                for c in 0..6 {
                    block[c][r] += k[br + r][bc + c];
                }
            }
        }
    }

    /// Visits every stored block as (block row, block column, values), row by row.
    pub fn for_each_block(&self, mut f: impl FnMut(usize, usize, &Block)) {
        let p = &self.pattern;
        for i in 0..p.n {
            for k in p.row_start[i]..p.row_start[i + 1] {
                f(i, p.cols[k] as usize, &transpose(&self.columns[k]));
            }
        }
    }

    /// The diagonal block of element `i`.
    pub fn diagonal_block(&self, i: usize) -> Block {
        transpose(&self.columns[self.pattern.diagonal[i]])
    }

    /// y = A x, over fixed chunks of block rows (parallel for long vectors).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        self.multiply_dot(x, y, |_, _| 0.0);
    }

    /// y = A x, then `post(y chunk, its DOF range)` on each chunk while it is still in
    /// cache; returns the chunk results added in order (a fused reduction such as xᵀy).
    pub(crate) fn multiply_dot(
        &self,
        x: &[f64],
        y: &mut [f64],
        post: impl Fn(&mut [f64], std::ops::Range<usize>) -> f64 + Sync + Send,
    ) -> f64 {
        let p = &self.pattern;
        debug_assert_eq!(x.len(), 6 * p.n);
        crate::par::fill_chunks(y, |out, range| {
            pulp::Arch::new().dispatch(RowProducts {
                pattern: p,
                columns: &self.columns,
                x,
                first: range.start / 6,
                out,
            });
            post(out, range)
        })
    }
}

/// y_i = Σ_j A_ij x_j for the block rows `first..` that `out` holds.
struct RowProducts<'a> {
    pattern: &'a BlockPattern,
    columns: &'a [Block],
    x: &'a [f64],
    first: usize,
    out: &'a mut [f64],
}

impl pulp::WithSimd for RowProducts<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let p = self.pattern;
        for (k, yi) in self.out.chunks_mut(6).enumerate() {
            let i = self.first + k;
            let mut acc = [0.0; 6];
            for b in p.row_start[i]..p.row_start[i + 1] {
                let j = p.cols[b] as usize;
                mul_columns_vec(&self.columns[b], &self.x[6 * j..6 * j + 6], &mut acc);
            }
            yi.copy_from_slice(&acc);
        }
    }
}

/// acc += a x for one 6×6 block stored by columns, each row summed as [`mul_block_vec`]
/// sums it: the six products of a row added left to right, then to `acc`.
#[inline(always)]
fn mul_columns_vec(a: &Block, x: &[f64], acc: &mut [f64; 6]) {
    let mut t = [0.0; 6];
    for (t, a) in t.iter_mut().zip(&a[0]) {
        *t = a * x[0];
    }
    for (column, &xc) in a.iter().zip(x).skip(1) {
        for (t, a) in t.iter_mut().zip(column) {
            *t += a * xc;
        }
    }
    for (acc, t) in acc.iter_mut().zip(t) {
        *acc += t;
    }
}

/// acc += a x for one 6×6 block, each row summed in a fixed order. Inlined: called once per
/// stored block, the call alone cost more than the arithmetic (60 % of a cooling profile).
#[inline(always)]
pub(crate) fn mul_block_vec(a: &Block, x: &[f64], acc: &mut [f64; 6]) {
    for (r, row) in a.iter().enumerate() {
        acc[r] += row[0] * x[0]
            + row[1] * x[1]
            + row[2] * x[2]
            + row[3] * x[3]
            + row[4] * x[4]
            + row[5] * x[5];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The product, dispatched to the machine's best instructions and run over chunks,
    /// against a plain row-major loop over the blocks `for_each_block` shows: the same bits,
    /// on a random pattern with random 12×12 pair matrices (several pairs share a block).
    #[test]
    fn the_product_has_the_bits_of_a_scalar_row_major_loop() {
        let mut seed = 11u64;
        let mut draw = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 2500;
        let pairs: Vec<[u32; 2]> = (0..4 * n)
            .map(|_| {
                let i = (draw() * n as f64) as u32;
                let j = (i + 1 + (draw() * 40.0) as u32) % n as u32;
                [i, j]
            })
            .filter(|[i, j]| i != j)
            .collect();
        let mut a = BlockMatrix::zeros(BlockPattern::new(n, &pairs));
        for b in 0..pairs.len() {
            let k: [[f64; 12]; 12] =
                std::array::from_fn(|_| std::array::from_fn(|_| 2.0 * draw() - 1.0));
            a.add_pair(b, &k);
        }
        let x: Vec<f64> = (0..6 * n).map(|_| 2.0 * draw() - 1.0).collect();
        let mut y = vec![0.0; 6 * n];
        a.multiply(&x, &mut y);
        let mut expected = vec![0.0; 6 * n];
        a.for_each_block(|i, j, block| {
            let mut acc: [f64; 6] = expected[6 * i..6 * i + 6].try_into().expect("six");
            mul_block_vec(block, &x[6 * j..6 * j + 6], &mut acc);
            expected[6 * i..6 * i + 6].copy_from_slice(&acc);
        });
        for (d, (y, e)) in y.iter().zip(&expected).enumerate() {
            assert_eq!(y.to_bits(), e.to_bits(), "DOF {d}: {y} against {e}");
        }
    }
}
