//! Sequentially linear cooling of a glass/alumina sample: cost and damage against the event
//! window and the element count (the quasi-static check of the Fig. 7 study).
//!
//! `cargo run --release -p dem-solve --example cooling_study -- <elements> <radius_mm> <fraction> <window>...`
//!
//! Phase parameters are the calibrated ones of the shipped Fig. 7 run (cn 6): glass
//! E_μ 641.7 GPa, r_μ 0.498, σ_μf 1215 MPa, α 11.6e-6/K; alumina 3585 GPa, 0.469,
//! 10879 MPa, 7.6e-6/K.

use std::time::Instant;

use dem_beam::BeamMaterial;
use dem_domain::{
    BondClass, BondingParams, InclusionParams, PackingParams, RadiusDistribution,
    bond_to_coordination, pack, place_inclusions,
};
use dem_solve::{BondedModel, CoolingParams, InterfaceRule, cool_sequentially};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args[0].parse().unwrap();
    let radius_mm: f64 = args[1].parse().unwrap();
    let fraction: f64 = args[2].parse().unwrap();
    let windows: Vec<f64> = args[3..].iter().map(|a| a.parse().unwrap()).collect();
    let t = Instant::now();
    let seed: u64 = std::env::var("SEED").map_or(2001, |v| v.parse().unwrap());
    let mut s = pack(&PackingParams {
        n_elements: n,
        seed,
        mean_radius_m: radius_mm * 1e-3,
        radius_distribution: RadiusDistribution::Uniform {
            max_over_min: 1.6667,
        },
        ..Default::default()
    })
    .unwrap();
    let inc = place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 500e-6,
            volume_fraction: fraction,
            seed,
            ..Default::default()
        },
    )
    .unwrap();
    bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: 6.0,
            ..Default::default()
        },
    )
    .unwrap();
    let glass = BeamMaterial {
        thermal_expansion: 11.6e-6,
        strength: 1215e6,
        ..BeamMaterial::elastic(641.7e9, 0.498)
    };
    let alumina = BeamMaterial {
        thermal_expansion: 7.6e-6,
        strength: 10879e6,
        ..BeamMaterial::elastic(3585e9, 0.469)
    };
    let model = BondedModel::from_sample(&s, &[glass, alumina], InterfaceRule::Series).unwrap();
    eprintln!(
        "{} elements, {} inclusions, {} bonds, built in {:.1} s",
        s.len(),
        inc.n_inclusions,
        s.bonds.len(),
        t.elapsed().as_secs_f64()
    );
    println!(
        "elements,window,events,cascade_events,loose_cascade_events,iterations,multigrid_builds,broken_matrix,broken_inclusion,broken_interface,wall_s"
    );
    for w in windows {
        let r = cool_sequentially(
            &model,
            &CoolingParams {
                window: w,
                // CASCADE_TOL / CASCADE_MARGIN: the loose first solve after a break.
                cascade_tolerance: std::env::var("CASCADE_TOL")
                    .map_or(CoolingParams::default().cascade_tolerance, |v| {
                        v.parse().unwrap()
                    }),
                cascade_margin: std::env::var("CASCADE_MARGIN")
                    .map_or(CoolingParams::default().cascade_margin, |v| {
                        v.parse().unwrap()
                    }),
                cg: dem_solve::CgParams {
                    tolerance: std::env::var("CG_TOL").map_or(1e-6, |v| v.parse().unwrap()),
                    // PRECOND=amg: multigrid instead of the default block-Jacobi.
                    // AMG_DEGREE / AMG_OMEGA / AMG_COARSE: the multigrid's smoother degree,
                    // prolongator weight (0: unsmoothed aggregation) and coarsest size.
                    preconditioner: if std::env::var("PRECOND").as_deref() == Ok("amg") {
                        let env =
                            |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse().unwrap());
                        let d = dem_solve::AmgParams::default();
                        dem_solve::Preconditioning::Multigrid(dem_solve::AmgParams {
                            smoother_degree: env("AMG_DEGREE", d.smoother_degree as f64) as usize,
                            prolongator_weight: env("AMG_OMEGA", d.prolongator_weight),
                            max_coarse_rows: env("AMG_COARSE", d.max_coarse_rows as f64) as usize,
                            ..d
                        })
                    } else {
                        dem_solve::Preconditioning::BlockJacobi
                    },
                    ..Default::default()
                },
                ..Default::default()
            },
        )
        .unwrap();
        let mut by_class = [0; 3];
        for b in &r.broken {
            by_class[match s.bond_class(b.bond) {
                BondClass::Matrix => 0,
                BondClass::Inclusion => 1,
                BondClass::Interface => 2,
            }] += 1;
        }
        println!(
            "{},{w},{},{},{},{},{},{},{},{},{:.1}",
            s.len(),
            r.solves,
            r.cascade_solves,
            r.loose_cascade_solves,
            r.iterations,
            r.multigrid_builds,
            by_class[0],
            by_class[1],
            by_class[2],
            r.wall_seconds
        );
    }
}
