//! Convergence with the element count N of E_M and ν_M: a periodic cell (homogenised 6×6,
//! isotropic projection) against the free-faced cube's static tensile test, mean ± std over
//! seeds, and the isotropy of the periodic 6×6.
//!
//! ```text
//! cargo run --release -p dem-solve --example periodic_convergence -- [N ...] [--seeds S]
//!     [--cn CN] [--rm RM] [--cholesky]
//! ```
//!
//! `--cholesky` solves the periodic cells on one exact Cholesky factorisation instead of six
//! block-Jacobi CG solves (the default); its fill grows fast with N: per 20k-element cell
//! 83–116 s against 19 s with CG, the same E to 1e-5.
//!
//! Defaults: N = 1000 2000 5000 10000, 3 seeds, cn 6, r_m 0.5. Moduli are printed as
//! E_M / E_μ (the problem is linear in E_μ).

use std::time::Instant;

use dem_beam::BeamMaterial;
use dem_domain::{BondingParams, ContainerShape, PackingParams, bond_to_coordination, pack};
use dem_solve::{
    BondedModel, InterfaceRule, LinearSolver, PeriodicModel, PeriodicTest, TensileTest, face_sets,
};

const E_MU: f64 = 1e11;

struct Row {
    e: f64,
    nu: f64,
    aniso: f64,
    e_spread: f64,
    phi: f64,
    /// Mean bonds per element farther than two mean diameters from the walls.
    inner_cn: f64,
    seconds: f64,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, s)
}

fn sample(n: usize, seed: u64, cn: f64, periodic: bool) -> dem_domain::Sample {
    let mut s = pack(&PackingParams {
        n_elements: n,
        container: if periodic {
            ContainerShape::periodic_cube()
        } else {
            ContainerShape::cube()
        },
        seed,
        ..Default::default()
    })
    .expect("packing");
    bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: cn,
            ..Default::default()
        },
    )
    .expect("bonding");
    s
}

fn periodic_row(n: usize, seed: u64, cn: f64, m: BeamMaterial, test: &PeriodicTest) -> Row {
    let t = Instant::now();
    let s = sample(n, seed, cn, true);
    let model = PeriodicModel::from_sample(&s, &[m], InterfaceRule::Series).expect("model");
    let st = test.stiffness(&model).expect("homogenisation");
    let ey = st.directional.young_moduli;
    let emax = ey.iter().copied().fold(f64::MIN, f64::max);
    let emin = ey.iter().copied().fold(f64::MAX, f64::min);
    Row {
        e: st.isotropic.young_modulus / E_MU,
        nu: st.isotropic.poisson_ratio,
        aniso: st.anisotropy,
        e_spread: (emax - emin) / st.isotropic.young_modulus,
        phi: s.packing_fraction(),
        inner_cn: s.coordination_number(),
        seconds: t.elapsed().as_secs_f64(),
    }
}

fn cube_row(n: usize, seed: u64, cn: f64, m: BeamMaterial) -> Row {
    let t = Instant::now();
    let s = sample(n, seed, cn, false);
    let model = BondedModel::from_sample(&s, &[m], InterfaceRule::Series).expect("model");
    let r = TensileTest::default()
        .run(&model, &face_sets(&s))
        .expect("tensile test");
    let deg = s.degrees();
    let band = 4.0 * s.mean_radius();
    let inner: Vec<f64> = s
        .positions
        .iter()
        .zip(&deg)
        .filter(|(p, _)| s.container.wall_distance(**p) > band)
        .map(|(_, &d)| f64::from(d))
        .collect();
    Row {
        e: r.young_modulus / E_MU,
        nu: r.poisson_ratio,
        aniso: f64::NAN,
        e_spread: f64::NAN,
        phi: s.packing_fraction(),
        inner_cn: inner.iter().sum::<f64>() / inner.len().max(1) as f64,
        seconds: t.elapsed().as_secs_f64(),
    }
}

fn main() {
    let mut sizes = vec![];
    let (mut seeds, mut cn, mut rm) = (3u64, 6.0, 0.5);
    let mut test = PeriodicTest::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().expect("a value after the flag");
        match a.as_str() {
            "--seeds" => seeds = value().parse().expect("--seeds S"),
            "--cn" => cn = value().parse().expect("--cn CN"),
            "--rm" => rm = value().parse().expect("--rm RM"),
            "--cholesky" => test.solver = LinearSolver::Cholesky,
            n => sizes.push(n.parse::<usize>().expect("element counts")),
        }
    }
    if sizes.is_empty() {
        sizes = vec![1000, 2000, 5000, 10_000];
    }
    let m = BeamMaterial::elastic(E_MU, rm);
    println!(
        "cn = {cn}, r_m = {rm}, {seeds} seeds; E as E_M/E_μ; cube: TensileTest default (axial ends, x)"
    );
    println!(
        "| N | periodic E | periodic ν | anisotropy (max) | E_x,y,z spread | φ | cube E | cube ν | φ | cube inner cn | s per sample (per., cube) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for &n in &sizes {
        let per: Vec<Row> = (1..=seeds)
            .map(|s| periodic_row(n, s, cn, m, &test))
            .collect();
        let cub: Vec<Row> = (1..=seeds).map(|s| cube_row(n, s, cn, m)).collect();
        let col = |rows: &[Row], f: &dyn Fn(&Row) -> f64| {
            mean_std(&rows.iter().map(f).collect::<Vec<_>>())
        };
        let (pe, pes) = col(&per, &|r| r.e);
        let (pn, pns) = col(&per, &|r| r.nu);
        let (pa, _) = col(&per, &|r| r.aniso);
        let amax = per.iter().map(|r| r.aniso).fold(0.0, f64::max);
        let (sp, _) = col(&per, &|r| r.e_spread);
        let (pphi, _) = col(&per, &|r| r.phi);
        let (ce, ces) = col(&cub, &|r| r.e);
        let (cnu, cnus) = col(&cub, &|r| r.nu);
        let (cphi, _) = col(&cub, &|r| r.phi);
        let (icn, _) = col(&cub, &|r| r.inner_cn);
        let (pt, _) = col(&per, &|r| r.seconds);
        let (ct, _) = col(&cub, &|r| r.seconds);
        println!(
            "| {n} | {pe:.5} ± {pes:.5} | {pn:.4} ± {pns:.4} | {pa:.3} ({amax:.3}) | {sp:.3} | {pphi:.3} | {ce:.5} ± {ces:.5} | {cnu:.4} ± {cnus:.4} | {cphi:.3} | {icn:.2} | {pt:.1}, {ct:.1} |"
        );
    }
}
