//! Measures packing quality and timings.
use dem_domain::*;
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let cyl = std::env::args().nth(2).is_some_and(|s| s == "cyl");
    let mut p = PackingParams {
        n_elements: n,
        ..Default::default()
    };
    if cyl {
        p.container = ContainerShape::Cylinder {
            height_over_diameter: 1.0,
        };
    }
    let t = Instant::now();
    let s = pack(&p).unwrap();
    let tp = t.elapsed().as_secs_f64();
    let mut s = s;
    let t2 = Instant::now();
    let rep = bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    println!(
        "bond in {:.2}s (total {:.2}s): cn {} low {} added {} maxlen {:.3} fabric dev {:.4} hist {:?}",
        t2.elapsed().as_secs_f64(),
        t.elapsed().as_secs_f64(),
        rep.achieved_cn,
        rep.n_low_coordination,
        rep.bonds_added,
        rep.max_normalised_length,
        s.fabric_deviator_max(),
        rep.histogram
    );
    println!("pack n={n} in {:.2}s phi={:.4}", tp, s.packing_fraction());
}
