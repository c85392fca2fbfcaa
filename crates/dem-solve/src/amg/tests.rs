//! The multigrid preconditioner against the Cholesky solve and its own invariants.

use super::*;
use crate::cg::{self, CgParams, Preconditioning};
use crate::direct::Cholesky;
use crate::model::{BondedModel, InterfaceRule};
use dem_beam::BeamMaterial;

/// A random packing of `n` elements at cn 6.5, bottom face (z min) clamped, pulled
/// by a body load; `broken` bonds removed (every k-th one).
fn problem(
    n: usize,
    break_every: Option<usize>,
) -> (BondedModel, BlockMatrix, Vec<bool>, Vec<f64>) {
    let s = dem_fixtures::sample(&dem_fixtures::Recipe::new(n, 7, 6.5));
    let m = BeamMaterial::elastic(600e9, 0.5);
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
    let active: Vec<bool> = (0..model.ends.len())
        .map(|b| break_every.is_none_or(|k| b % k != 0))
        .collect();
    let mut k = BlockMatrix::zeros(crate::sparse::BlockPattern::new(model.len(), &model.ends));
    k.refill(&model, Some(&active));
    // Clamp the bottom layer, and every element no longer tied to it.
    let zmin = model
        .positions
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    let (component, count) = model.active_components(Some(&active));
    let mut anchored = vec![false; count];
    let mut fixed = vec![false; 6 * model.len()];
    for (e, p) in model.positions.iter().enumerate() {
        if p.z < zmin + 1.5e-4 {
            fixed[6 * e..6 * e + 6].fill(true);
            anchored[component[e] as usize] = true;
        }
    }
    for e in 0..model.len() {
        if !anchored[component[e] as usize] {
            fixed[6 * e..6 * e + 6].fill(true);
        }
    }
    let f: Vec<f64> = (0..6 * model.len())
        .map(|d| {
            if fixed[d] {
                0.0
            } else {
                ((d as f64) * 0.731).sin() * if d % 6 < 3 { 1.0 } else { 1e-4 }
            }
        })
        .collect();
    (model, k, fixed, f)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[test]
fn cycle_is_symmetric_and_positive_on_the_free_dofs() {
    let (model, k, fixed, _) = problem(3000, None);
    let amg = Amg::new(&k, &fixed, &model.positions, &AmgParams::default()).unwrap();
    assert!(
        amg.report().rows.len() >= 2,
        "a real hierarchy: {:?}",
        amg.report()
    );
    let vector = |seed: f64| -> Vec<f64> {
        (0..fixed.len())
            .map(|d| {
                if fixed[d] {
                    0.0
                } else {
                    ((d as f64) * seed).sin()
                }
            })
            .collect()
    };
    let (x, y) = (vector(0.37), vector(1.91));
    let (mut mx, mut my) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    amg.apply(&x, &mut mx);
    amg.apply(&y, &mut my);
    let (xmy, ymx) = (dot(&x, &my), dot(&y, &mx));
    let scale = dot(&x, &mx).sqrt() * dot(&y, &my).sqrt();
    assert!(
        (xmy - ymx).abs() < 1e-10 * scale,
        "xᵀMy {xmy} vs yᵀMx {ymx}"
    );
    assert!(dot(&x, &mx) > 0.0 && dot(&y, &my) > 0.0);
    // Prescribed DOFs stay untouched.
    assert!(mx.iter().zip(&fixed).all(|(v, &f)| !f || *v == 0.0));
}

#[test]
fn multigrid_cg_matches_the_direct_solver_and_needs_few_iterations() {
    for break_every in [None, Some(7)] {
        let (model, k, fixed, f) = problem(3000, break_every);
        let exact = {
            let mut u = vec![0.0; f.len()];
            Cholesky::new(&k, &fixed).unwrap().solve(&k, &f, &mut u);
            u
        };
        let mut iterations = vec![];
        for p in [
            Preconditioning::Multigrid(AmgParams::default()),
            Preconditioning::BlockJacobi,
        ] {
            let mut u = vec![0.0; f.len()];
            let params = CgParams {
                tolerance: 1e-11,
                preconditioner: p,
                ..Default::default()
            };
            let report = cg::solve(&k, &fixed, &model.positions, &f, &mut u, &params).unwrap();
            let err = u
                .iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let norm = exact.iter().map(|a| a * a).sum::<f64>().sqrt();
            assert!(
                err < 1e-7 * norm,
                "{p:?}, broken every {break_every:?}: error {}",
                err / norm
            );
            iterations.push(report.iterations);
        }
        // Multigrid's point: far fewer iterations than block-Jacobi on the same system.
        assert!(
            5 * iterations[0] < iterations[1],
            "multigrid {} vs block-Jacobi {} iterations",
            iterations[0],
            iterations[1]
        );
    }
}

#[test]
fn hierarchy_and_solution_do_not_depend_on_the_thread_count() {
    let (model, k, fixed, f) = problem(2500, Some(11));
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut u = vec![0.0; f.len()];
                let params = CgParams {
                    preconditioner: Preconditioning::Multigrid(AmgParams::default()),
                    ..Default::default()
                };
                let r = cg::solve(&k, &fixed, &model.positions, &f, &mut u, &params).unwrap();
                (r.iterations, u)
            })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

/// A random block-sparse matrix: `rows` × `cols` blocks, each row with `per_row` distinct
/// columns (sorted), entries in (−1, 1).
fn random_csr(rows: usize, cols: usize, per_row: usize, seed: &mut u64) -> BlockCsr {
    let mut draw = || {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let rows_data = (0..rows)
        .map(|_| {
            let mut c: Vec<u32> = (0..per_row)
                .map(|_| (draw() * cols as f64) as u32)
                .collect();
            c.sort_unstable();
            c.dedup();
            let v = c
                .iter()
                .map(|_| std::array::from_fn(|_| std::array::from_fn(|_| 2.0 * draw() - 1.0)))
                .collect();
            (c, v)
        })
        .collect();
    BlockCsr::from_rows(cols, rows_data)
}

fn dense(m: &BlockCsr) -> Vec<Vec<f64>> {
    let mut d = vec![vec![0.0; 6 * m.cols]; 6 * m.rows];
    for i in 0..m.rows {
        let (cols, vals) = m.row(i);
        for (&j, b) in cols.iter().zip(vals) {
            for r in 0..6 {
                for c in 0..6 {
                    d[6 * i + r][6 * j as usize + c] = b[r][c];
                }
            }
        }
    }
    d
}

#[test]
fn galerkin_product_and_restriction_match_dense_products() {
    let mut seed = 7u64;
    let (fine, coarse) = (40, 9);
    let a = random_csr(fine, fine, 5, &mut seed);
    let p = random_csr(fine, coarse, 3, &mut seed);
    let pt = Transpose::of(&p);
    let ac = dense(&galerkin_product(&p, &pt, &a));
    let (ad, pd) = (dense(&a), dense(&p));
    let scale = 6.0 * fine as f64 * 6.0 * fine as f64;
    for r in 0..6 * coarse {
        for c in 0..6 * coarse {
            let mut expected = 0.0;
            for i in 0..6 * fine {
                for k in 0..6 * fine {
                    expected += pd[i][r] * ad[i][k] * pd[k][c];
                }
            }
            assert!(
                (ac[r][c] - expected).abs() <= 1e-13 * scale,
                "({r},{c}): {} vs {expected}",
                ac[r][c]
            );
        }
    }
    let x: Vec<f64> = (0..6 * fine).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut y = vec![0.0; 6 * coarse];
    TransposeOf { p: &p, index: &pt }.multiply(&x, &mut y);
    for (c, y) in y.iter().enumerate() {
        let expected: f64 = (0..6 * fine).map(|i| pd[i][c] * x[i]).sum();
        assert!(
            (y - expected).abs() <= 1e-13 * fine as f64,
            "{c}: {y} vs {expected}"
        );
    }
}
