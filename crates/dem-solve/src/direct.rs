//! Sparse Cholesky (faer, AMD ordering) of the free-DOF stiffness: an exact second solver
//! beside conjugate gradients, for checking it and for many right-hand sides on one matrix.
//!
//! (Used as the preconditioner of the sequentially linear cooling it was measured 3.7×
//! slower than block-Jacobi CG: every event breaks new bonds and the factor goes stale.)

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

use crate::SolveError;
use crate::sparse::BlockMatrix;

/// A Cholesky factorisation of K_ff (the free-DOF block) of a [`BlockMatrix`].
pub struct Cholesky {
    free_dofs: Vec<usize>,
    factor: Llt<usize, f64>,
}

fn lower_triplets(a: &BlockMatrix, free_index: &[usize]) -> Vec<Triplet<usize, usize, f64>> {
    let mut t = vec![];
    a.for_each_block(|i, j, block| {
        for r in 0..6 {
            let gr = free_index[6 * i + r];
            if gr == usize::MAX {
                continue;
            }
            for c in 0..6 {
                let gc = free_index[6 * j + c];
                // Lower triangle only (faer reads one side); keep structural zeros too, so the
                // pattern does not depend on the values.
                if gc != usize::MAX && gc <= gr {
                    t.push(Triplet::new(gr, gc, block[r][c]));
                }
            }
        }
    });
    t
}

impl Cholesky {
    /// Analyses and factorises K_ff of `a` with the DOFs `fixed` prescribed.
    pub fn new(a: &BlockMatrix, fixed: &[bool]) -> Result<Self, SolveError> {
        let mut free_index = vec![usize::MAX; fixed.len()];
        let mut free_dofs = vec![];
        for (d, &fx) in fixed.iter().enumerate() {
            if !fx {
                free_index[d] = free_dofs.len();
                free_dofs.push(d);
            }
        }
        let n = free_dofs.len();
        let matrix = SparseColMat::try_new_from_triplets(n, n, &lower_triplets(a, &free_index))
            .map_err(|_| SolveError::DirectSolverTooLarge {
                stage: "build the sparse matrix",
            })?;
        let symbolic = SymbolicLlt::try_new(matrix.symbolic(), Side::Lower).map_err(|_| {
            SolveError::DirectSolverTooLarge {
                stage: "order and analyse the matrix",
            }
        })?;
        let factor = Llt::try_new_with_symbolic(symbolic, matrix.as_ref(), Side::Lower)
            .map_err(|_| SolveError::NotPositiveDefinite { iteration: 0 })?;
        Ok(Self { free_dofs, factor })
    }

    /// z_f = K_ff⁻¹ r_f on the free DOFs; prescribed entries of `z` are set to zero.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut rhs = Mat::<f64>::zeros(self.free_dofs.len(), 1);
        for (k, &d) in self.free_dofs.iter().enumerate() {
            rhs[(k, 0)] = r[d];
        }
        self.factor.solve_in_place(rhs.as_mut());
        z.fill(0.0);
        for (k, &d) in self.free_dofs.iter().enumerate() {
            z[d] = rhs[(k, 0)];
        }
    }

    /// Solves K u = f on the free DOFs directly; `u` holds the prescribed values on entry.
    pub fn solve(&self, a: &BlockMatrix, f: &[f64], u: &mut [f64]) {
        let mut prescribed = u.to_vec();
        for &d in &self.free_dofs {
            prescribed[d] = 0.0;
        }
        let mut ku = vec![0.0; u.len()];
        a.multiply(&prescribed, &mut ku);
        let r: Vec<f64> = f.iter().zip(&ku).map(|(f, k)| f - k).collect();
        let mut z = vec![0.0; u.len()];
        self.apply(&r, &mut z);
        for &d in &self.free_dofs {
            u[d] = z[d];
        }
    }
}
