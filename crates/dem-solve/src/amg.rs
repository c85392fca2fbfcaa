//! Smoothed-aggregation algebraic multigrid (SA-AMG) on 6×6 blocks, as a CG preconditioner.
//!
//! Block-Jacobi CG needs O(N^{1/3}) iterations on a 3-D beam lattice (~600 at 10k elements,
//! ~1300 at 100k): every iteration moves information one bond further. A multigrid cycle
//! removes the smooth error on coarse grids instead, so the iteration count stays nearly
//! flat with N. The method is Vaněk, Mandel & Brezina (1996):
//!
//! - **Near-null space.** The rigid-body modes of an element set: translation t gives
//!   (u, ω) = (t, 0); rotation θ about the aggregate centroid c gives
//!   (u, ω) = (θ × (x − c), θ). Six per aggregate, so every coarse level keeps 6×6 blocks:
//!   a coarse "node" is an aggregate with its six rigid modes.
//! - **Aggregation.** The classic three passes on the block graph (strength: the Jacobi-
//!   scaled block norm ‖D_i^{-1/2} A_ij D_j^{-1/2}‖_F ≥ θ·√(‖·‖_ii‖·‖_jj), θ = 0 by default,
//!   since every bond carries load): seed aggregates from nodes whose neighbours are all
//!   free, attach leftovers to a neighbouring aggregate, group the rest. Serial, in node
//!   order: the hierarchy never depends on the thread count.
//! - **Tentative prolongator.** Per aggregate, a thin QR (modified Gram–Schmidt) of its
//!   rigid-mode rows B = Q R: T holds Q, the coarse near-null space is R. Columns that are
//!   dependent (an aggregate with prescribed DOFs) are dropped to zero, and the zero rows
//!   they leave in the coarse matrix get a unit diagonal so it stays non-singular.
//! - **Smoothed prolongator** P = (I − ω/ρ · D⁻¹A) T with D the 6×6 block diagonal,
//!   ω = 4/3 and ρ ≈ ρ(D⁻¹A) from power iterations; coarse matrix A_c = Pᵀ A P.
//! - **Cycle.** A V-cycle with the same Chebyshev polynomial in D⁻¹A before and after the
//!   coarse correction (symmetric, so CG may use it) and a dense Cholesky on the coarsest
//!   level.
//!
//! Memory: the set-up holds the fine matrix, P and one coarse level at a time. P is formed in
//! the storage of A T; Pᵀ is never stored (an index of P's blocks by column reads them
//! transposed); A_c = Pᵀ A P is formed a coarse row at a time, so Pᵀ A is never held whole.
//!
//! Prescribed DOFs enter as identity rows and columns: the residual CG hands over is zero
//! there, and the near-null space is zero there, so the cycle never moves them.
//!
//! Units: translations (m) and rotations (rad) have stiffnesses ~10⁸ apart; the block
//! diagonal inverse and the scaled strength measure are invariant to that scaling, and the
//! QR only has to span the rigid modes, which it does in any units.

use std::sync::Mutex;

use glam::DVec3;
use rayon::prelude::*;

use crate::SolveError;
use crate::cg::{Preconditioner, invert6};
use crate::par;
use crate::sparse::{Block, BlockMatrix, mul_block_vec, transpose};

mod aggregate;

use aggregate::{aggregate, tentative_prolongator};

const ZERO: Block = [[0.0; 6]; 6];

/// A marker array's "no slot here".
const UNSET: u32 = u32::MAX;

/// Settings of the multigrid hierarchy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmgParams {
    /// Strength-of-connection threshold θ on the Jacobi-scaled block norms. 0 by default:
    /// in a bond network every link carries load, and a broken bond is an exact zero block.
    pub strength_threshold: f64,
    /// Prolongator smoothing weight ω (times 1/ρ(D⁻¹A)). 4/3 is the classic choice that
    /// minimises the energy of the smoothed basis for a spectrum in (0, ρ].
    pub prolongator_weight: f64,
    /// Degree of the Chebyshev smoother before and after each coarse correction. 2 costs
    /// two matrix products per side; degree 3 was not faster overall on beam lattices.
    pub smoother_degree: usize,
    /// Stop coarsening at or below this many block rows and solve densely there. 150 rows
    /// (900 DOFs) factor in about 0.1 s.
    pub max_coarse_rows: usize,
    /// Deepest hierarchy allowed.
    pub max_levels: usize,
}

impl Default for AmgParams {
    fn default() -> Self {
        Self {
            strength_threshold: 0.0,
            prolongator_weight: 4.0 / 3.0,
            smoother_degree: 2,
            max_coarse_rows: 150,
            max_levels: 12,
        }
    }
}

/// Block compressed sparse rows: `rows` × `cols` blocks of 6×6.
#[derive(Clone, Debug)]
struct BlockCsr {
    rows: usize,
    cols: usize,
    row_start: Vec<usize>,
    col: Vec<u32>,
    val: Vec<Block>,
}

fn mul_block(a: &Block, b: &Block) -> Block {
    let mut c = ZERO;
    for i in 0..6 {
        for k in 0..6 {
            let aik = a[i][k];
            if aik != 0.0 {
                for j in 0..6 {
                    c[i][j] += aik * b[k][j];
                }
            }
        }
    }
    c
}

fn add_block(a: &mut Block, b: &Block) {
    for i in 0..6 {
        for j in 0..6 {
            a[i][j] += b[i][j];
        }
    }
}

impl BlockCsr {
    fn from_rows(cols: usize, rows: Vec<(Vec<u32>, Vec<Block>)>) -> Self {
        let mut row_start = Vec::with_capacity(rows.len() + 1);
        row_start.push(0);
        let nnz = rows.iter().map(|r| r.0.len()).sum();
        let mut col = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        let n = rows.len();
        for (c, v) in rows {
            col.extend_from_slice(&c);
            val.extend_from_slice(&v);
            row_start.push(col.len());
        }
        Self {
            rows: n,
            cols,
            row_start,
            col,
            val,
        }
    }

    fn row(&self, i: usize) -> (&[u32], &[Block]) {
        let s = self.row_start[i]..self.row_start[i + 1];
        (&self.col[s.clone()], &self.val[s])
    }

    /// y = A x, in parallel over block rows (each row summed in a fixed order).
    fn multiply(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, false);
    }

    /// y += A x.
    fn multiply_add(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, true);
    }

    /// r = b − A x.
    fn residual(&self, x: &[f64], b: &[f64], r: &mut [f64]) {
        self.multiply(x, r);
        par::fill_chunks(r, |r, range| {
            for (r, b) in r.iter_mut().zip(&b[range]) {
                *r = b - *r;
            }
            0.0
        });
    }

    fn product(&self, x: &[f64], y: &mut [f64], add: bool) {
        par::fill_chunks(y, |out, range| {
            for (k, yi) in out.chunks_mut(6).enumerate() {
                let (cols, vals) = self.row(range.start / 6 + k);
                let mut acc = [0.0; 6];
                for (&j, a) in cols.iter().zip(vals) {
                    let j = j as usize;
                    mul_block_vec(a, &x[6 * j..6 * j + 6], &mut acc);
                }
                for (y, a) in yi.iter_mut().zip(acc) {
                    *y = if add { *y + a } else { a };
                }
            }
            0.0
        });
    }

    /// C = A B, rows in parallel, in two phases: a symbolic one that finds each row's
    /// sorted columns, and a numeric one that sums the products straight into C's arrays
    /// (so C is never held twice, as per-row vectors and packed). Each output block is summed
    /// in the order its products are generated (A's row order, then B's), whatever the thread
    /// count; a per-worker marker array maps columns to slots so no row sorts its products.
    fn matmul(&self, b: &BlockCsr) -> BlockCsr {
        debug_assert_eq!(self.cols, b.rows);
        let pattern: Vec<Vec<u32>> = (0..self.rows)
            .into_par_iter()
            .map_init(
                || vec![UNSET; b.cols],
                |slot, i| {
                    let mut cols = vec![];
                    row_union(self.row(i).0, b, slot, &mut cols);
                    cols
                },
            )
            .collect();
        let mut c = BlockCsr::with_pattern(b.cols, pattern);
        c.rows_mut().into_par_iter().enumerate().for_each_init(
            || (vec![UNSET; b.cols], Vec::new()),
            |(slot, touched), (i, (cols, out))| {
                for (k, &j) in cols.iter().enumerate() {
                    slot[j as usize] = k as u32;
                }
                touched.clear();
                touched.resize(cols.len(), false);
                let (acols, avals) = self.row(i);
                for (&k, a) in acols.iter().zip(avals) {
                    let (bcols, bvals) = b.row(k as usize);
                    for (&j, bb) in bcols.iter().zip(bvals) {
                        let s = slot[j as usize] as usize;
                        accumulate(&mut out[s], &mut touched[s], mul_block(a, bb));
                    }
                }
                for &j in cols {
                    slot[j as usize] = UNSET;
                }
            },
        );
        c
    }

    /// The matrix of `pattern` (each row's sorted block columns) over `cols` block columns,
    /// its blocks zero.
    fn with_pattern(cols: usize, pattern: Vec<Vec<u32>>) -> Self {
        let mut row_start = Vec::with_capacity(pattern.len() + 1);
        row_start.push(0);
        for c in &pattern {
            row_start.push(row_start.last().copied().unwrap_or(0) + c.len());
        }
        let (rows, nnz) = (pattern.len(), row_start[pattern.len()]);
        let mut col = Vec::with_capacity(nnz);
        for c in &pattern {
            col.extend_from_slice(c);
        }
        // The per-row lists go before the blocks are allocated.
        drop(pattern);
        Self {
            rows,
            cols,
            row_start,
            col,
            val: vec![ZERO; nnz],
        }
    }

    /// Each row's block columns and its blocks, to be filled row by row in parallel.
    fn rows_mut(&mut self) -> Vec<(&[u32], &mut [Block])> {
        let mut rows = Vec::with_capacity(self.rows);
        let mut rest = &mut self.val[..];
        for i in 0..self.rows {
            let s = self.row_start[i]..self.row_start[i + 1];
            let (row, tail) = rest.split_at_mut(s.len());
            rows.push((&self.col[s], row));
            rest = tail;
        }
        rows
    }

    fn diagonal(&self, i: usize) -> Block {
        let (cols, vals) = self.row(i);
        cols.binary_search(&(i as u32)).map_or(ZERO, |k| vals[k])
    }
}

/// Where the blocks of Pᵀ live in P: for each column c of P (a row of Pᵀ), the rows of P
/// that store a block in it, in increasing order, and that block's slot in P's arrays.
/// The restriction R = Pᵀ is applied through it instead of being stored: 12 bytes a block
/// against the 288 of a transposed copy, which at 10⁶ elements is about 2 GB.
struct Transpose {
    row_start: Vec<usize>,
    col: Vec<u32>,
    slot: Vec<usize>,
}

impl Transpose {
    fn of(p: &BlockCsr) -> Self {
        let mut count = vec![0usize; p.cols];
        for &j in &p.col {
            count[j as usize] += 1;
        }
        let mut row_start = vec![0usize; p.cols + 1];
        for j in 0..p.cols {
            row_start[j + 1] = row_start[j] + count[j];
        }
        let mut next = row_start[..p.cols].to_vec();
        let mut col = vec![0u32; p.col.len()];
        let mut slot = vec![0usize; p.col.len()];
        // P's rows in increasing order, so each row of Pᵀ comes out sorted.
        for i in 0..p.rows {
            for k in p.row_start[i]..p.row_start[i + 1] {
                let j = p.col[k] as usize;
                col[next[j]] = i as u32;
                slot[next[j]] = k;
                next[j] += 1;
            }
        }
        Self {
            row_start,
            col,
            slot,
        }
    }
}

/// Pᵀ, read from P's blocks through a [`Transpose`] index, each block transposed as it is
/// read.
struct TransposeOf<'a> {
    p: &'a BlockCsr,
    index: &'a Transpose,
}

impl TransposeOf<'_> {
    /// y = Pᵀ x, in parallel over the rows of Pᵀ, each summed in increasing row order of P.
    fn multiply(&self, x: &[f64], y: &mut [f64]) {
        par::fill_chunks(y, |out, range| {
            for (k, yi) in out.chunks_mut(6).enumerate() {
                let c = range.start / 6 + k;
                let mut acc = [0.0; 6];
                for e in self.index.row_start[c]..self.index.row_start[c + 1] {
                    let i = self.index.col[e] as usize;
                    mul_block_transpose_vec(
                        &self.p.val[self.index.slot[e]],
                        &x[6 * i..6 * i + 6],
                        &mut acc,
                    );
                }
                yi.copy_from_slice(&acc);
            }
            0.0
        });
    }
}

/// Adds a block product into `out`: the first one is stored, not added to zero, so that a
/// block's sum is its products in the order they come and nothing else.
fn accumulate(out: &mut Block, touched: &mut bool, product: Block) {
    if *touched {
        add_block(out, &product);
    } else {
        *out = product;
        *touched = true;
    }
}

/// Into `out`, sorted: the distinct columns of the rows `of` of `b`, the pattern of a row of
/// a product whose left row has the columns `of`. `marker` has an entry per column of `b`,
/// all `u32::MAX`, and is left so.
fn row_union(of: &[u32], b: &BlockCsr, marker: &mut [u32], out: &mut Vec<u32>) {
    out.clear();
    for &k in of {
        for &j in b.row(k as usize).0 {
            if marker[j as usize] == UNSET {
                marker[j as usize] = 0;
                out.push(j);
            }
        }
    }
    for &j in out.iter() {
        marker[j as usize] = UNSET;
    }
    out.sort_unstable();
}

/// A_c = Pᵀ A P, a coarse row at a time: row c of Pᵀ A is formed in a per-worker buffer and
/// multiplied by P at once, so Pᵀ A (the largest matrix of the set-up, about 1.3 times the
/// fine A) is never held whole. Each block is summed in the order of the two-step product
/// (Pᵀ A first, its row in increasing column order, then with P), whatever the thread count.
fn galerkin_product(p: &BlockCsr, pt: &Transpose, a: &BlockCsr) -> BlockCsr {
    let coarse_rows = p.cols;
    // The columns of row c of Pᵀ A: those of the rows of A that column c of P touches.
    let fine_columns = |c: usize, marker: &mut [u32], cols: &mut Vec<u32>| {
        row_union(
            &pt.col[pt.row_start[c]..pt.row_start[c + 1]],
            a,
            marker,
            cols,
        );
    };
    let pattern: Vec<Vec<u32>> = (0..coarse_rows)
        .into_par_iter()
        .map_init(
            || (vec![UNSET; a.cols], vec![UNSET; p.cols], Vec::new()),
            |(fine_marker, coarse_marker, ra_cols), c| {
                fine_columns(c, fine_marker, ra_cols);
                let mut cols = vec![];
                row_union(ra_cols, p, coarse_marker, &mut cols);
                cols
            },
        )
        .collect();
    let mut coarse = BlockCsr::with_pattern(p.cols, pattern);
    coarse.rows_mut().into_par_iter().enumerate().for_each_init(
        || {
            (
                vec![UNSET; a.cols],
                vec![UNSET; p.cols],
                Vec::new(),
                Vec::new(),
                Vec::new(),
            )
        },
        |(fine_marker, coarse_marker, ra_cols, ra_vals, touched), (c, (cols, out))| {
            fine_columns(c, fine_marker, ra_cols);
            for (s, &k) in ra_cols.iter().enumerate() {
                fine_marker[k as usize] = s as u32;
            }
            ra_vals.clear();
            ra_vals.resize(ra_cols.len(), ZERO);
            touched.clear();
            touched.resize(ra_cols.len(), false);
            for e in pt.row_start[c]..pt.row_start[c + 1] {
                let left = transpose(&p.val[pt.slot[e]]);
                let (acols, avals) = a.row(pt.col[e] as usize);
                for (&k, ab) in acols.iter().zip(avals) {
                    let s = fine_marker[k as usize] as usize;
                    accumulate(&mut ra_vals[s], &mut touched[s], mul_block(&left, ab));
                }
            }
            for &k in ra_cols.iter() {
                fine_marker[k as usize] = UNSET;
            }
            for (s, &j) in cols.iter().enumerate() {
                coarse_marker[j as usize] = s as u32;
            }
            touched.clear();
            touched.resize(cols.len(), false);
            for (&k, left) in ra_cols.iter().zip(ra_vals.iter()) {
                let (pcols, pvals) = p.row(k as usize);
                for (&j, pb) in pcols.iter().zip(pvals) {
                    let s = coarse_marker[j as usize] as usize;
                    accumulate(&mut out[s], &mut touched[s], mul_block(left, pb));
                }
            }
            for &j in cols {
                coarse_marker[j as usize] = UNSET;
            }
        },
    );
    coarse
}

/// acc += aᵀ x for one 6×6 block, in the order [`mul_block_vec`] sums a stored transpose.
#[inline(always)]
fn mul_block_transpose_vec(a: &Block, x: &[f64], acc: &mut [f64; 6]) {
    for (r, acc) in acc.iter_mut().enumerate() {
        *acc += a[0][r] * x[0]
            + a[1][r] * x[1]
            + a[2][r] * x[2]
            + a[3][r] * x[3]
            + a[4][r] * x[4]
            + a[5][r] * x[5];
    }
}

/// One smoothed level of the hierarchy (every level but the coarsest, which is solved
/// directly): its matrix, smoother data and the prolongator to it from the next coarser
/// level.
struct Level {
    a: BlockCsr,
    /// Inverse 6×6 diagonal blocks.
    diagonal_inverse: Vec<Block>,
    /// Estimate of ρ(D⁻¹A).
    spectral_radius: f64,
    /// Fine × coarse prolongator; the restriction is its transpose, read through `pt`.
    p: BlockCsr,
    pt: Transpose,
}

impl Level {
    fn restriction(&self) -> TransposeOf<'_> {
        TransposeOf {
            p: &self.p,
            index: &self.pt,
        }
    }
}

/// Work vectors of one level, reused by every cycle.
#[derive(Default)]
struct Scratch {
    x: Vec<f64>,
    b: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    ad: Vec<f64>,
}

/// A smoothed-aggregation multigrid hierarchy: build once per matrix, apply once per CG
/// iteration.
pub struct Amg {
    levels: Vec<Level>,
    coarse: DenseCholesky,
    /// Block rows and stored blocks of the coarsest level.
    coarse_size: (usize, usize),
    degree: usize,
    scratch: Mutex<Vec<Scratch>>,
}

/// Summary of a hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct AmgReport {
    /// Block rows per level, finest first (the last is solved densely).
    pub rows: Vec<usize>,
    /// Stored blocks per level.
    pub blocks: Vec<usize>,
}

impl Amg {
    /// Builds the hierarchy for `a` with the DOFs `fixed` prescribed; `positions` are the
    /// element centres (for the rotation modes).
    pub fn new(
        a: &BlockMatrix,
        fixed: &[bool],
        positions: &[DVec3],
        params: &AmgParams,
    ) -> Result<Self, SolveError> {
        let n = a.pattern().len();
        assert_eq!(fixed.len(), 6 * n, "one flag per DOF");
        assert_eq!(positions.len(), n, "one position per element");
        // The fine matrix with prescribed rows and columns replaced by the identity, copied
        // once: `for_each_block` visits the rows in order, each in column order.
        let mut matrix = BlockCsr {
            rows: n,
            cols: n,
            row_start: Vec::with_capacity(n + 1),
            col: Vec::with_capacity(a.pattern().block_count()),
            val: Vec::with_capacity(a.pattern().block_count()),
        };
        matrix.row_start.push(0);
        a.for_each_block(|i, j, block| {
            while matrix.row_start.len() <= i {
                matrix.row_start.push(matrix.col.len());
            }
            let mut b = *block;
            for r in 0..6 {
                for c in 0..6 {
                    if fixed[6 * i + r] || fixed[6 * j + c] {
                        b[r][c] = if i == j && r == c { 1.0 } else { 0.0 };
                    }
                }
            }
            matrix.col.push(j as u32);
            matrix.val.push(b);
        });
        while matrix.row_start.len() <= n {
            matrix.row_start.push(matrix.col.len());
        }
        // Rigid-body modes per element, in the global frame; the aggregation recentres them.
        let mut modes: Vec<Block> = (0..n)
            .map(|e| {
                let mut b = ZERO;
                for d in 0..6 {
                    if !fixed[6 * e + d] {
                        b[d][d] = 1.0;
                    }
                }
                b
            })
            .collect();
        let mut centres: Vec<DVec3> = positions.to_vec();
        let mut first = true;

        let mut levels = vec![];
        loop {
            let coarsen =
                matrix.rows > params.max_coarse_rows && levels.len() + 1 < params.max_levels;
            let aggregates = if coarsen {
                let agg = aggregate(&matrix, params.strength_threshold);
                let count = agg
                    .iter()
                    .filter(|a| **a != u32::MAX)
                    .map(|&a| a as usize + 1)
                    .max()
                    .unwrap_or(0);
                // Coarsening that does not shrink the problem is no use: solve here.
                (count > 0 && 2 * count <= matrix.rows).then_some((agg, count))
            } else {
                None
            };
            let Some((aggregate, count)) = aggregates else {
                let sizes = levels.iter().map(|l: &Level| l.a.rows).chain([matrix.rows]);
                let scratch = sizes
                    .map(|rows| {
                        let m = 6 * rows;
                        Scratch {
                            x: vec![0.0; m],
                            b: vec![0.0; m],
                            r: vec![0.0; m],
                            d: vec![0.0; m],
                            ad: vec![0.0; m],
                        }
                    })
                    .collect();
                return Ok(Self {
                    levels,
                    coarse: dense_cholesky(&matrix)?,
                    coarse_size: (matrix.rows, matrix.col.len()),
                    degree: params.smoother_degree.max(1),
                    scratch: Mutex::new(scratch),
                });
            };
            let dinv = block_diagonal_inverse(&matrix)?;
            let rho = spectral_radius(&matrix, &dinv);
            let (tentative, coarse_modes, coarse_centres) =
                tentative_prolongator(&aggregate, count, &modes, &centres, first);
            first = false;
            // P = T − (ω/ρ) D⁻¹ A T, formed in the storage of A T: its pattern holds T's,
            // since every row of A has its diagonal block.
            let mut p = matrix.matmul(&tentative);
            let weight = params.prolongator_weight / rho;
            p.rows_mut()
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (cols, vals))| {
                    for v in vals.iter_mut() {
                        let mut s = mul_block(&dinv[i], v);
                        s.iter_mut().flatten().for_each(|x| *x *= -weight);
                        *v = s;
                    }
                    let (tcols, tvals) = tentative.row(i);
                    for (&j, t) in tcols.iter().zip(tvals) {
                        let k = cols.binary_search(&j).expect("A T holds the pattern of T");
                        add_block(&mut vals[k], t);
                    }
                });
            drop(tentative);
            let pt = Transpose::of(&p);
            let mut coarse = galerkin_product(&p, &pt, &matrix);
            // Dropped modes leave empty rows: give them a unit diagonal (decoupled DOFs).
            for i in 0..coarse.rows {
                let k = coarse.row_start[i]
                    + coarse
                        .row(i)
                        .0
                        .binary_search(&(i as u32))
                        .expect("aggregates couple to themselves");
                let block = &mut coarse.val[k];
                for d in 0..6 {
                    let empty = (0..6).all(|c| block[d][c] == 0.0 && block[c][d] == 0.0);
                    if empty {
                        block[d][d] = 1.0;
                    }
                }
            }
            levels.push(Level {
                a: std::mem::replace(&mut matrix, coarse),
                diagonal_inverse: dinv,
                spectral_radius: rho,
                p,
                pt,
            });
            modes = coarse_modes;
            centres = coarse_centres;
        }
    }

    /// Sizes of the hierarchy.
    pub fn report(&self) -> AmgReport {
        AmgReport {
            rows: self
                .levels
                .iter()
                .map(|l| l.a.rows)
                .chain([self.coarse_size.0])
                .collect(),
            blocks: self
                .levels
                .iter()
                .map(|l| l.a.col.len())
                .chain([self.coarse_size.1])
                .collect(),
        }
    }

    fn cycle(&self, level: usize, scratch: &mut [Scratch]) {
        let (this, rest) = scratch.split_first_mut().expect("one scratch per level");
        let Some(l) = self.levels.get(level) else {
            this.x.copy_from_slice(&this.b);
            self.coarse.solve_in_place(&mut this.x);
            return;
        };
        this.x.fill(0.0);
        chebyshev(l, self.degree, this, true);
        // Restrict the residual.
        l.a.residual(&this.x, &this.b, &mut this.r);
        let next = &mut rest[0];
        l.restriction().multiply(&this.r, &mut next.b);
        self.cycle(level + 1, rest);
        l.p.multiply_add(&rest[0].x, &mut this.x);
        chebyshev(l, self.degree, this, false);
    }
}

impl Preconditioner for Amg {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut scratch = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        scratch[0].b.copy_from_slice(r);
        self.cycle(0, &mut scratch);
        z.copy_from_slice(&scratch[0].x);
    }
}

/// `degree` steps of Chebyshev iteration on A x = b, preconditioned by D⁻¹, for the
/// eigenvalues of D⁻¹A in [ρ/30, 1.1ρ] (the upper end is over-estimated on purpose: power
/// iterations approach ρ from below). `from_zero` skips the first residual.
fn chebyshev(l: &Level, degree: usize, s: &mut Scratch, from_zero: bool) {
    let upper = 1.1 * l.spectral_radius;
    let lower = upper / 30.0;
    let theta = 0.5 * (upper + lower);
    let delta = 0.5 * (upper - lower);
    let sigma = theta / delta;
    let mut rho_old = 1.0 / sigma;
    if from_zero {
        s.r.copy_from_slice(&s.b);
    } else {
        l.a.residual(&s.x, &s.b, &mut s.r);
    }
    apply_block_diagonal(&l.diagonal_inverse, &s.r, &mut s.d, 1.0 / theta, 0.0);
    for k in 0..degree {
        par::fill_chunks(&mut s.x, |x, range| {
            x.iter_mut().zip(&s.d[range]).for_each(|(x, d)| *x += d);
            0.0
        });
        if k + 1 == degree {
            break;
        }
        l.a.multiply(&s.d, &mut s.ad);
        par::fill_chunks(&mut s.r, |r, range| {
            r.iter_mut().zip(&s.ad[range]).for_each(|(r, ad)| *r -= ad);
            0.0
        });
        let rho_new = 1.0 / (2.0 * sigma - rho_old);
        apply_block_diagonal(
            &l.diagonal_inverse,
            &s.r,
            &mut s.d,
            2.0 * rho_new / delta,
            rho_new * rho_old,
        );
        rho_old = rho_new;
    }
}

/// d ← a·D⁻¹r + c·d.
fn apply_block_diagonal(dinv: &[Block], r: &[f64], d: &mut [f64], a: f64, c: f64) {
    par::fill_chunks(d, |out, range| {
        for (k, di) in out.chunks_mut(6).enumerate() {
            let i = range.start / 6 + k;
            let mut acc = [0.0; 6];
            mul_block_vec(&dinv[i], &r[6 * i..6 * i + 6], &mut acc);
            for (d, v) in di.iter_mut().zip(acc) {
                *d = a * v + c * *d;
            }
        }
        0.0
    });
}

fn block_diagonal_inverse(a: &BlockCsr) -> Result<Vec<Block>, SolveError> {
    (0..a.rows)
        .into_par_iter()
        .map(|i| invert6(&a.diagonal(i)).ok_or(SolveError::SingularElement { element: i }))
        .collect()
}

/// ρ(D⁻¹A) by power iteration from a fixed vector (deterministic). D⁻¹A is similar to the
/// symmetric D^{-1/2} A D^{-1/2}, so its eigenvalues are real and positive; 20 steps get
/// within a few per cent, which the 1.1 margin of the smoother and the 4/3 weight absorb.
fn spectral_radius(a: &BlockCsr, dinv: &[Block]) -> f64 {
    let m = 6 * a.rows;
    let mut x: Vec<f64> = (0..m)
        .map(|i| 1.0 + 0.5 * ((i as f64) * 0.618_033_988_749_895).fract())
        .collect();
    let mut y = vec![0.0; m];
    let mut z = vec![0.0; m];
    let mut rho = 1.0;
    for _ in 0..20 {
        let norm = par::dot(&x, &x).sqrt();
        if norm == 0.0 {
            break;
        }
        x.par_iter_mut().for_each(|v| *v /= norm);
        a.multiply(&x, &mut y);
        apply_block_diagonal(dinv, &y, &mut z, 1.0, 0.0);
        // Rayleigh quotient in the A-inner product is ≤ ρ; the norm ratio converges too.
        rho = par::dot(&z, &z).sqrt();
        std::mem::swap(&mut x, &mut z);
    }
    rho
}

/// A dense Cholesky factor L (row-major lower triangle) of the coarsest level, written out
/// rather than taken from faer: faer's dense kernels split work by the global thread count,
/// which would make the last bits of the solution depend on it. The coarsest level has at
/// most a few hundred block rows, so the O(n³/3) factorisation costs milliseconds.
struct DenseCholesky {
    n: usize,
    l: Vec<f64>,
}

impl DenseCholesky {
    fn solve_in_place(&self, x: &mut [f64]) {
        let (n, l) = (self.n, &self.l);
        for i in 0..n {
            let row = &l[i * n..i * n + i];
            let s: f64 = row.iter().zip(&x[..i]).map(|(a, b)| a * b).sum();
            x[i] = (x[i] - s) / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
    }
}

fn dense_cholesky(a: &BlockCsr) -> Result<DenseCholesky, SolveError> {
    let n = 6 * a.rows;
    let mut l = vec![0.0; n * n];
    for i in 0..a.rows {
        let (cols, vals) = a.row(i);
        for (&j, v) in cols.iter().zip(vals) {
            for r in 0..6 {
                for c in 0..6 {
                    l[(6 * i + r) * n + 6 * j as usize + c] = v[r][c];
                }
            }
        }
    }
    // Row-oriented (Cholesky–Banachiewicz): row i of L from rows 0..i.
    for i in 0..n {
        for j in 0..=i {
            let (ri, rj) = (i * n, j * n);
            let s: f64 = (0..j).map(|k| l[ri + k] * l[rj + k]).sum();
            let v = l[ri + j] - s;
            if i == j {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(SolveError::CoarsestLevelNotPositiveDefinite { dofs: n, pivot: i });
                }
                l[ri + i] = v.sqrt();
            } else {
                l[ri + j] = v / l[rj + j];
            }
        }
        l[i * n + i + 1..(i + 1) * n].fill(0.0);
    }
    Ok(DenseCholesky { n, l })
}

#[cfg(test)]
mod tests;
