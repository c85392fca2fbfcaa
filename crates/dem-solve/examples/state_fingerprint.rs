//! A hash of every bit two explicit scenes leave, printed, for a change that must keep the
//! same bits: run it before and after and compare the lines. It asserts nothing (the hashes
//! are the code's own output); the tests hold the bits to independent references.
//!
//! The scenes: a 3000-element box of glass with 15 % alumina, cooled 450 → 20 °C and pulled
//! with brittle failure and contacts, and a 2000-element periodic cell of the same materials
//! cooled with failure; each as one run and as single steps, on one and two threads. The hash
//! covers poses, velocities, spins, broken bonds, live flags, energies, element stresses,
//! the cell's strain and stress, time and time step.
//!
//! `cargo run --release -p dem-solve --example state_fingerprint`

use std::hash::{DefaultHasher, Hash, Hasher};

use dem_domain::{
    BondingParams, InclusionParams, PackingParams, bond_to_coordination, pack, place_inclusions,
};
use dem_fixtures::{Inclusions, Recipe, alumina, glass};
use dem_solve::{
    BondedModel, Boundary, ExplicitParams, ExplicitSim, InterfaceRule, Motion, PeriodicModel,
    TimeStep, face_sets,
};

fn fp(sim: &mut ExplicitSim) -> u64 {
    let mut h = DefaultHasher::new();
    for p in sim.poses() {
        p.position.to_array().map(f64::to_bits).hash(&mut h);
        p.orientation.to_array().map(f64::to_bits).hash(&mut h);
    }
    for v in sim.velocities().iter().chain(sim.spins()) {
        v.to_array().map(f64::to_bits).hash(&mut h);
    }
    for b in sim.broken_bonds() {
        (b.bond, b.step, b.ratio.to_bits(), b.energy.to_bits()).hash(&mut h);
    }
    sim.alive().hash(&mut h);
    sim.energies().to_array().map(f64::to_bits).hash(&mut h);
    for s in sim.element_stress() {
        s.to_cols_array().map(f64::to_bits).hash(&mut h);
    }
    if let Some(m) = sim.macro_stress() {
        m.to_cols_array().map(f64::to_bits).hash(&mut h);
    }
    if let Some(m) = sim.cell_strain() {
        m.to_cols_array().map(f64::to_bits).hash(&mut h);
    }
    sim.time().to_bits().hash(&mut h);
    sim.time_step().to_bits().hash(&mut h);
    h.finish()
}

/// `m` with bond strength `s`, Pa: weak enough that the scenes crack.
fn weak(mut m: dem_beam::BeamMaterial, s: f64) -> dem_beam::BeamMaterial {
    m.strength = s;
    m
}

/// The parameters of a quasi-static cooling run.
fn quasi_static() -> ExplicitParams {
    ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.5 },
        ..Default::default()
    }
}

/// The damping of a cooling run, and a cooling 450 → 20 °C over 1500 steps.
fn damp_and_cool(sim: &mut ExplicitSim) {
    sim.set_quasi_static_cooling(450.0, 20.0, 1500).unwrap();
}

/// 2000 steps, as one run or as single steps; the hash and the broken-bond count.
fn finish(mut sim: ExplicitSim, run: bool) -> (u64, usize) {
    if run {
        sim.run_steps(2000).unwrap();
    } else {
        for _ in 0..2000 {
            sim.advance().unwrap();
        }
    }
    let n = sim.broken_bonds().len();
    (fp(&mut sim), n)
}

fn box_scene(run: bool) -> (u64, usize) {
    let mut s = pack(&PackingParams {
        n_elements: 3000,
        seed: 5,
        mean_radius_m: 5e-5,
        ..Default::default()
    })
    .unwrap();
    place_inclusions(
        &mut s,
        &InclusionParams {
            diameter_m: 4e-4,
            volume_fraction: 0.15,
            tolerance: 0.05,
            seed: 2,
            ..Default::default()
        },
    )
    .unwrap();
    bond_to_coordination(
        &mut s,
        &BondingParams {
            target_cn: 6.5,
            ..Default::default()
        },
    )
    .unwrap();
    let model =
        BondedModel::from_sample(&s, &[weak(glass(), 4e8), alumina()], InterfaceRule::Series)
            .unwrap();
    let faces = face_sets(&s);
    let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], quasi_static()).unwrap();
    damp_and_cool(&mut sim);
    sim.set_strain_gauge(0, faces[0].clone(), faces[1].clone());
    sim.prescribe(Boundary {
        elements: faces[0].clone(),
        dofs: [true, false, false, false, false, false],
        motion: Motion::Velocity([0.0; 6]),
    })
    .unwrap();
    sim.prescribe(Boundary {
        elements: faces[1].clone(),
        dofs: [true, false, false, false, false, false],
        motion: Motion::Velocity([2e-5 / (2000.0 * sim.time_step()), 0.0, 0.0, 0.0, 0.0, 0.0]),
    })
    .unwrap();
    finish(sim, run)
}

fn cell_scene(run: bool) -> (u64, usize) {
    let s = dem_fixtures::sample(&Recipe {
        periodic: true,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(2000, 3, 6.5)
    });
    let model =
        PeriodicModel::from_sample(&s, &[weak(glass(), 3e8), alumina()], InterfaceRule::Series)
            .unwrap();
    let mut sim =
        ExplicitSim::periodic(&model, &vec![2500.0; model.len()], quasi_static()).unwrap();
    damp_and_cool(&mut sim);
    finish(sim, run)
}

fn main() {
    let mut out = String::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for run in [true, false] {
            let b = pool.install(|| box_scene(run));
            let c = pool.install(|| cell_scene(run));
            out += &format!(
                "threads {threads} run {run}: box {:016x} ({} broken) cell {:016x} ({} broken)\n",
                b.0, b.1, c.0, c.1
            );
        }
    }
    print!("{out}");
}
