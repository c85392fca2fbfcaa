//! Writes the random packings of `dem bench` (and of `explicit_speed`: cn 6.5) as a LAMMPS
//! data file (`dem_domain::write_lammps_data`, as `dem sample --format lammps`: atom style
//! `bpm/sphere`, here one bond type with the sample's mean cohesive-beam stiffnesses in
//! `params.in`), for the peer timing in `docs/peers/lammps_bpm.in`. The project does not
//! depend on LAMMPS: this only writes a text file.
//!
//! `cargo run --release -p dem-exp --example peer_export -- 10000 /tmp/peer10k`; with
//! `cubic` as the first argument, a simple cubic lattice of N = n × n × 2n elements (the
//! peers' other test), timed here with our explicit solver too (one thread, best of 5).

use dem_beam::BeamMaterial;
use dem_domain::{Bond, Container, Sample};
use dem_solve::{BondedModel, ExplicitParams, ExplicitSim, Failure};
use glam::DVec3;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let cubic = args.first().is_some_and(|a| a == "cubic");
    if cubic {
        args.remove(0);
    }
    let n: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let out = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| format!("/tmp/peer{n}"));
    let m = BeamMaterial::elastic(600e9, 0.5);
    let (sample, model) = if cubic {
        cubic_lattice(n, m)
    } else {
        dem_exp::bench::bench_sample(n).unwrap()
    };
    let density = 2500.0;
    let sim = ExplicitSim::new(
        &model,
        &vec![density; model.len()],
        ExplicitParams::default(),
    )
    .unwrap();
    let nb = model.ends.len() as f64;
    let mean = |f: &dyn Fn(&dem_beam::BeamBond) -> f64| model.beams.iter().map(f).sum::<f64>() / nb;
    // The cohesive beam onto bpm/rotational (`BeamBond::bpm_rotational_coefficients`), one
    // bond type with the sample's mean stiffnesses.
    let kr = mean(&|b| b.bpm_rotational_coefficients()[0]);
    let ks = mean(&|b| b.bpm_rotational_coefficients()[1]);
    let kt = mean(&|b| b.bpm_rotational_coefficients()[2]);
    let kb = mean(&|b| b.bpm_rotational_coefficients()[3]);
    let (lo, hi) = sim.sphere_bounding_box();
    let one_type = vec![1; sample.bonds.len()];
    let mut data = Vec::new();
    dem_domain::write_lammps_data(
        &sample,
        &dem_domain::LammpsOptions {
            density_kg_m3: density,
            bond_types: dem_domain::LammpsBondTypes::PerBond(&one_type),
            title: format!(
                "dem sample, {} elements, {} bonds",
                sample.len(),
                sample.bonds.len()
            ),
            ..Default::default()
        },
        &mut data,
    )
    .unwrap();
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
    if cubic {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        for (name, failure) in [
            ("failure test", Failure::default()),
            ("frozen", Failure::Frozen),
        ] {
            let rate = pool.install(|| {
                let params = ExplicitParams {
                    failure,
                    ..Default::default()
                };
                let mut sim =
                    ExplicitSim::new(&model, &vec![density; model.len()], params).unwrap();
                sim.run_steps(5).unwrap();
                let steps = (4_000_000 / model.ends.len()).clamp(10, 2000) as u64;
                let best = (0..5)
                    .map(|_| {
                        let t = std::time::Instant::now();
                        sim.run_steps(steps).unwrap();
                        t.elapsed().as_secs_f64()
                    })
                    .fold(f64::INFINITY, f64::min);
                (sim.live_bonds() as u64 * steps) as f64 / best
            });
            println!(
                "  dem explicit, 1 thread, {name}: {:.2} M bond-updates/s",
                rate / 1e6
            );
        }
    }
}

/// n × n × 2n elements of radius 0.5 mm, 1 mm apart, each bonded to its six neighbours.
fn cubic_lattice(elements: usize, m: BeamMaterial) -> (Sample, BondedModel) {
    let side = ((elements as f64 / 2.0).cbrt().round() as usize).max(2);
    let (nx, ny, nz) = (side, side, 2 * side);
    let id = |x: usize, y: usize, z: usize| (x + nx * (y + ny * z)) as u32;
    let (mut positions, mut ends) = (vec![], vec![]);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                positions.push(DVec3::new(x as f64, y as f64, z as f64) * 1e-3);
                if x + 1 < nx {
                    ends.push([id(x, y, z), id(x + 1, y, z)]);
                }
                if y + 1 < ny {
                    ends.push([id(x, y, z), id(x, y + 1, z)]);
                }
                if z + 1 < nz {
                    ends.push([id(x, y, z), id(x, y, z + 1)]);
                }
            }
        }
    }
    ends.sort_unstable();
    let radii = vec![0.5e-3; positions.len()];
    let (lo, hi) = (
        DVec3::splat(-0.5e-3),
        DVec3::new(nx as f64, ny as f64, nz as f64) * 1e-3 - DVec3::splat(0.5e-3),
    );
    let mut sample = Sample::new(
        positions.clone(),
        radii.clone(),
        Container::Cuboid { min: lo, max: hi },
    );
    sample.bonds = ends.iter().map(|&[i, j]| Bond::new(i, j)).collect();
    let model = BondedModel::build(positions, radii, ends, |_| [m, m]).unwrap();
    (sample, model)
}
