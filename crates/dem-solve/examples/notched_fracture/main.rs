//! The work of fracture of a notched tension bar at three resolutions against the fracture
//! energy its bonds were given, and its peak load against linear elastic fracture mechanics.
//!
//! `cargo run --release -p dem-solve --example notched_fracture [-- N1 N2 ...]` (default
//! 2000, 6000 and 15000 elements; the bar is the same 4 × 1 × 1 mm at each, see `bar.rs`).
//! `RATE` (the strain rate, 1/s, default 40) and `SAFETY` (the time step over its bound,
//! default 0.4) in the environment change the loading.

mod bar;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let sizes = if sizes.is_empty() {
        vec![2000, 6000, 15000]
    } else {
        sizes
    };
    let g = 200.0;
    println!("G_f = {g} J/m²");
    println!(
        "elements  bonds  E_GPa   nu     W_mm  h_mm   steps  peak_N  LEFM_N  peak/LEFM  W_f/A  law/A  (W_f/A)/G_f  balance  wall_s"
    );
    for n in sizes {
        let start = std::time::Instant::now();
        let bar = bar::notched_bar(n, 1, g)?;
        let rate: f64 = std::env::var("RATE")
            .ok()
            .and_then(|r| r.parse().ok())
            .unwrap_or(40.0);
        let safety: f64 = std::env::var("SAFETY")
            .ok()
            .and_then(|r| r.parse().ok())
            .unwrap_or(0.4);
        let f = bar::pull(&bar, rate, safety)?;
        let area = bar.ligament_area();
        let fracture = f.external_work - f.left - f.damped;
        let lefm = bar::lefm_peak_load(&bar, g);
        println!(
            "{:8} {:6} {:6.1} {:6.3} {:5.3} {:5.3} {:7} {:7.1} {:7.1} {:9.3} {:6.1} {:6.1} {:10.3} {:8.1e} {:7.1}",
            bar.model.len(),
            bar.model.ends.len(),
            bar.young_modulus / 1e9,
            bar.poisson_ratio,
            bar.width * 1e3,
            2.0 * bar.sample.mean_radius() * 1e3,
            f.steps,
            f.peak_load,
            lefm,
            f.peak_load / lefm,
            fracture / area,
            f.law_dissipation / area,
            fracture / area / g,
            f.balance,
            start.elapsed().as_secs_f64()
        );
        println!(
            "    work from the curve {:.4e} J, external work {:.4e} J, left {:.2e} J, damped {:.3e} J, broken {}",
            f.work, f.external_work, f.left, f.damped, f.broken
        );
        // Where the energy went: the bonds the softening broke, against those that cross
        // the ligament's plane.
        let (lo, hi) = bar.model.bounding_box();
        let mid = 0.5 * (lo.x + hi.x);
        let m = &bar.model;
        let crossing = (0..m.ends.len())
            .filter(|&b| {
                let [i, j] = m.ends[b];
                let (p, q) = (m.positions[i as usize], m.positions[j as usize]);
                (p.x - mid) * (q.x - mid) < 0.0 && !bar.notch.contains(&(b as u32))
            })
            .collect::<Vec<_>>();
        let broken: Vec<usize> = (0..m.ends.len()).filter(|&b| f.factors[b] == 0.0).collect();
        let work_of = |set: &[usize]| set.iter().map(|&b| m.fracture_work[b]).sum::<f64>();
        let partial: f64 = (0..m.ends.len())
            .filter(|&b| f.factors[b] > 0.0 && f.factors[b] < 1.0)
            .count() as f64;
        println!(
            "    broken by softening {} (their work {:.1} J/m² of ligament), crossing the ligament plane {} (their work {:.1} J/m²), partly softened {}",
            broken.len(),
            work_of(&broken) / area,
            crossing.len(),
            work_of(&crossing) / area,
            partial
        );
        let at_peak = f
            .curve
            .iter()
            .find(|p| p.1 == f.peak_load)
            .map_or(0.0, |p| p.0);
        println!(
            "    container/spheres volume {:.4}, displacement at the peak {:.3e} m, at the end {:.3e} m",
            bar.sample.container.volume() / (hi - lo).element_product(),
            at_peak,
            f.curve.last().map_or(0.0, |p| p.0)
        );
    }
    Ok(())
}
