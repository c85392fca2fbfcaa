//! Prints the bonding and inclusion figures quoted in the docs: cn accuracy for the study's
//! targets and inclusion fractions at 15/30/45 %.
//!
//! `cargo run --release -p dem-domain --example study`

use dem_domain::*;

fn main() {
    let s0 = pack(&PackingParams {
        n_elements: 5000,
        seed: 9,
        ..Default::default()
    })
    .unwrap();
    for cn in [5.5, 6.0, 8.0, 10.0, 13.0] {
        let mut s = s0.clone();
        let r = bond_to_coordination(
            &mut s,
            &BondingParams {
                target_cn: cn,
                ..Default::default()
            },
        )
        .unwrap();
        println!(
            "cn target {cn:>4}: achieved {:.4}, <3 bonds before fix {}, added {}, removed {}, \
             cutoff {:.3}, longest bond {:.3} (R_i+R_j), fabric dev {:.4}, min degree {}",
            r.achieved_cn,
            r.n_low_coordination,
            r.bonds_added,
            r.bonds_removed,
            r.cutoff_factor,
            r.max_normalised_length,
            s.fabric_deviator_max(),
            r.histogram.iter().position(|&c| c > 0).unwrap_or(0)
        );
    }
    let r = 0.5e-3;
    let s0 = pack(&PackingParams {
        n_elements: 25_000,
        mean_radius_m: r,
        seed: 4,
        ..Default::default()
    })
    .unwrap();
    for boundary in [InclusionBoundary::Inside, InclusionBoundary::CutBoundary] {
        for f in [0.15, 0.30, 0.45] {
            let mut s = s0.clone();
            let t = std::time::Instant::now();
            let rep = place_inclusions(
                &mut s,
                &InclusionParams {
                    diameter_m: 16.0 * r,
                    volume_fraction: f,
                    boundary,
                    ..Default::default()
                },
            )
            .unwrap();
            println!(
                "{boundary:?} target {f}: {} inclusions (8 element diameters), element fraction \
                 {:.4} (error {:+.4}), geometric {:.4}, {:.2}s",
                rep.n_inclusions,
                rep.achieved_fraction,
                rep.error,
                rep.geometric_fraction,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
