//! Static tensile test against sample size, block-Jacobi against multigrid CG.
//!
//! `cargo run --release -p dem-solve --example static_scaling -- 10000 100000`

use std::time::Instant;

use dem_beam::BeamMaterial;
use dem_solve::{BondedModel, CgParams, InterfaceRule, Preconditioning, TensileTest, face_sets};

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("element counts"))
        .collect();
    println!("elements,bonds,preconditioner,iterations,residual,wall_s,E_gpa,nu");
    for n in sizes {
        let t = Instant::now();
        let s = dem_fixtures::sample(&dem_fixtures::Recipe::new(n, 1, 6.5));
        eprintln!("built {n} in {:.1} s", t.elapsed().as_secs_f64());
        let m = BeamMaterial::elastic(600e9, 0.5);
        let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).unwrap();
        let faces = face_sets(&s);
        if std::env::var("APPLY_COST").is_ok() {
            use dem_solve::cg::Preconditioner;
            let k = dem_solve::sparse::BlockMatrix::beam_stiffness(&model);
            let mut fixed = vec![false; 6 * model.len()];
            for &e in &faces[0] {
                fixed[6 * e as usize..6 * e as usize + 6].fill(true);
            }
            let t = Instant::now();
            let amg =
                dem_solve::Amg::new(&k, &fixed, &model.positions, &Default::default()).unwrap();
            eprintln!(
                "amg setup {:.2} s, {:?}",
                t.elapsed().as_secs_f64(),
                amg.report()
            );
            let r: Vec<f64> = (0..fixed.len())
                .map(|i| {
                    if fixed[i] {
                        0.0
                    } else {
                        (i as f64 * 0.37).sin()
                    }
                })
                .collect();
            let mut z = vec![0.0; r.len()];
            let t = Instant::now();
            for _ in 0..200 {
                amg.apply(&r, &mut z);
            }
            eprintln!(
                "amg apply {:.2} ms",
                t.elapsed().as_secs_f64() / 200.0 * 1e3
            );
            // The fastest of 20 batches: robust to other jobs on the machine.
            let mut best = f64::INFINITY;
            for _ in 0..20 {
                let t = Instant::now();
                for _ in 0..20 {
                    k.multiply(&r, &mut z);
                }
                best = best.min(t.elapsed().as_secs_f64() / 20.0);
            }
            eprintln!("matvec {:.2} ms", best * 1e3);
        }
        for (name, p) in [
            ("multigrid", Preconditioning::Multigrid(Default::default())),
            ("block_jacobi", Preconditioning::BlockJacobi),
        ] {
            if name == "block_jacobi" && n > 200_000 {
                continue;
            }
            let test = TensileTest {
                cg: CgParams {
                    preconditioner: p,
                    ..Default::default()
                },
                ..Default::default()
            };
            let r = test.run(&model, &faces).unwrap();
            println!(
                "{},{},{name},{},{:.2e},{:.3},{:.4},{:.5}",
                model.len(),
                model.ends.len(),
                r.solve.iterations,
                r.solve.relative_residual,
                r.wall_seconds,
                r.young_modulus / 1e9,
                r.poisson_ratio
            );
        }
    }
}
