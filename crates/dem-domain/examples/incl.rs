//! Inclusion placement check.
use dem_domain::*;
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(25_000);
    let cut = std::env::args().nth(2).is_some_and(|s| s == "cut");
    let p = PackingParams {
        n_elements: n,
        ..Default::default()
    };
    let s0 = pack(&p).unwrap();
    for f in [0.15, 0.30, 0.45] {
        let mut s = s0.clone();
        let t = Instant::now();
        let ip = InclusionParams {
            diameter_m: 16.0 * p.mean_radius_m,
            volume_fraction: f,
            boundary: if cut {
                InclusionBoundary::CutBoundary
            } else {
                InclusionBoundary::Inside
            },
            ..Default::default()
        };
        match place_inclusions(&mut s, &ip) {
            Ok(r) => println!("f={f}: {r:?} in {:.2}s", t.elapsed().as_secs_f64()),
            Err(e) => println!("f={f}: error {e} in {:.2}s", t.elapsed().as_secs_f64()),
        }
    }
}
