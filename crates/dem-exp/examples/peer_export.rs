//! Writes the random packings of `dem bench` (and of `explicit_speed`: cn 6.5) as a LAMMPS
//! data file (atom style `bpm/sphere`, one bond type with the sample's mean cohesive-beam
//! stiffnesses), for the peer timing in `docs/peers/lammps_bpm.in`. The project does not
//! depend on LAMMPS: this only writes a text file.
//!
//! `cargo run --release -p dem-exp --example peer_export -- 10000 /tmp/peer10k`

use std::fmt::Write as _;

use dem_beam::BeamMaterial;
use dem_exp::config::SampleConfig;
use dem_solve::{BondedModel, ExplicitParams, ExplicitSim, InterfaceRule};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let out = args.next().unwrap_or_else(|| format!("/tmp/peer{n}"));
    let cfg = SampleConfig {
        elements: n,
        coordination: Some(6.5),
        ..Default::default()
    };
    let mut sample = dem_exp::samples::pack(&cfg, 0).unwrap();
    dem_exp::samples::bond(&mut sample, 6.5, cfg.seed).unwrap();
    let m = BeamMaterial::elastic(600e9, 0.5);
    let model = BondedModel::from_sample(&sample, &[m], InterfaceRule::Series).unwrap();
    let density = 2500.0;
    let sim = ExplicitSim::new(
        &model,
        &vec![density; model.len()],
        ExplicitParams::default(),
    )
    .unwrap();
    let nb = model.ends.len() as f64;
    let mean = |f: &dyn Fn(&dem_beam::BeamBond) -> f64| model.beams.iter().map(f).sum::<f64>() / nb;
    // Cohesive beam onto bpm/rotational (stack notes): Kr = k_n, Ks = 12 E I / L³ (the end
    // displacement stiffness), Kt = k_t, Kb = K₁₁ − K₁₂ (the end-rotation stiffness of a
    // bending moment at both ends).
    let kr = mean(&|b| b.axial_stiffness);
    let kt = mean(&|b| b.torsion_stiffness);
    let kb = mean(&|b| b.bending_stiffness[0] - b.bending_stiffness[1]);
    let ks = mean(&|b| {
        let l = b.reference_length();
        (b.bending_stiffness[0] + b.bending_stiffness[1]) * 2.0 / (l * l)
    });
    let (lo, hi) = sim.sphere_bounding_box();
    let mut data = String::new();
    writeln!(
        data,
        "dem random packing, {} elements, {} bonds\n",
        model.len(),
        model.ends.len()
    )
    .unwrap();
    writeln!(
        data,
        "{} atoms\n1 atom types\n{} bonds\n1 bond types\n",
        model.len(),
        model.ends.len()
    )
    .unwrap();
    let pad = 0.1 * (hi - lo).max_element();
    for (c, name) in ["x", "y", "z"].iter().enumerate() {
        writeln!(data, "{} {} {name}lo {name}hi", lo[c] - pad, hi[c] + pad).unwrap();
    }
    writeln!(data, "\nAtoms # bpm/sphere\n").unwrap();
    for (e, (p, r)) in model.positions.iter().zip(&model.radii).enumerate() {
        writeln!(
            data,
            "{} 1 1 {:e} {density} {:e} {:e} {:e}",
            e + 1,
            2.0 * r,
            p.x,
            p.y,
            p.z
        )
        .unwrap();
    }
    writeln!(data, "\nBonds\n").unwrap();
    for (b, [i, j]) in model.ends.iter().enumerate() {
        writeln!(data, "{} 1 {} {}", b + 1, i + 1, j + 1).unwrap();
    }
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(format!("{out}/data.lmp"), data).unwrap();
    let params = format!(
        "variable kr equal {kr:e}\nvariable ks equal {ks:e}\nvariable kt equal {kt:e}\nvariable kb equal {kb:e}\nvariable dt equal {:e}\nvariable zlo equal {:e}\nvariable zhi equal {:e}\nvariable rmax equal {:e}\n",
        sim.time_step(),
        lo.z,
        hi.z,
        model.radii.iter().copied().fold(0.0, f64::max)
    );
    std::fs::write(format!("{out}/params.in"), params).unwrap();
    println!(
        "{out}: {} atoms, {} bonds, dt {:e} s",
        model.len(),
        model.ends.len(),
        sim.time_step()
    );
}
