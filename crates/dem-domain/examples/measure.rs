//! Measures a packing: time, packing fraction, wall-layer profile, bonding, fabric.
//!
//! `cargo run --release -p dem-domain --example measure -- N [cube|cyl|cyl2] [profile]`

use std::time::Instant;

use dem_domain::*;
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let cyl = args.iter().any(|a| a == "cyl" || a == "cyl2");
    let hd = if args.iter().any(|a| a == "cyl2") {
        2.0
    } else {
        1.0
    };
    let profile = args.iter().any(|a| a == "profile");
    let mut p = PackingParams {
        n_elements: n,
        ..Default::default()
    };
    // Optional overrides to explore the protocol's cost/density trade-off.
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("DEM_QUENCH") {
        p.quench_steps = v as usize;
    }
    if let Some(v) = env("DEM_RELAX") {
        p.relax_steps = v as usize;
    }
    if let Some(v) = env("DEM_DECOMP") {
        p.decompression_factor = v;
    }
    if cyl {
        p.container = ContainerShape::Cylinder {
            height_over_diameter: hd,
        };
    }
    let t = Instant::now();
    let mut s = pack(&p).unwrap();
    let tp = t.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let rep = bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    let tb = t2.elapsed().as_secs_f64();
    let d = 2.0 * s.mean_radius();
    let side = s.container.min_extent() / d;
    println!(
        "n={n} {} ({side:.1} diameters across): pack {tp:.2}s bond {tb:.2}s total {:.2}s",
        if cyl {
            format!("cylinder h/D={hd}")
        } else {
            "cube".to_string()
        },
        tp + tb
    );
    println!(
        "  phi(container)={:.4} cn={:.4} (target 6) low<3={} added={} max_len={:.3} fabric_dev_max={:.4}",
        s.packing_fraction(),
        rep.achieved_cn,
        rep.n_low_coordination,
        rep.bonds_added,
        rep.max_normalised_length,
        s.fabric_deviator_max()
    );
    if profile {
        wall_profile(&s, d);
    }
}

/// Local packing fraction vs distance to the nearest wall, by Monte Carlo points.
fn wall_profile(s: &Sample, d: f64) {
    let rmax = s.radii.iter().copied().fold(0.0, f64::max);
    let cl = CellList::build(&s.positions, 2.0 * rmax);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let (lo, hi) = s.container.aabb();
    let bin = 0.25 * d;
    let nb = 16;
    let mut hit = vec![0usize; nb + 1];
    let mut all = vec![0usize; nb + 1];
    for _ in 0..4_000_000 {
        let q = DVec3::new(
            lo.x + rng.random::<f64>() * (hi.x - lo.x),
            lo.y + rng.random::<f64>() * (hi.y - lo.y),
            lo.z + rng.random::<f64>() * (hi.z - lo.z),
        );
        let w = s.container.wall_distance(q);
        if w < 0.0 {
            continue;
        }
        let k = ((w / bin) as usize).min(nb);
        let mut inside = false;
        cl.for_each_candidate(q, |j| {
            let j = j as usize;
            inside |= q.distance_squared(s.positions[j]) < s.radii[j] * s.radii[j];
        });
        all[k] += 1;
        hit[k] += inside as usize;
    }
    println!("  local packing fraction vs distance to the nearest wall (mean diameters):");
    let mut cum = (0usize, 0usize);
    for k in 0..=nb {
        cum.0 += hit[k];
        cum.1 += all[k];
        let label = if k == nb {
            format!(">= {:.2}", k as f64 * 0.25)
        } else {
            format!("{:.2}-{:.2}", k as f64 * 0.25, (k + 1) as f64 * 0.25)
        };
        println!(
            "    {label:>10}: {:.3}   (cumulative from the wall {:.3})",
            hit[k] as f64 / all[k].max(1) as f64,
            cum.0 as f64 / cum.1.max(1) as f64
        );
    }
}
