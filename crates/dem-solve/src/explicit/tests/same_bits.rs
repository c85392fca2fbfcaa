//! Bit identity: between thread counts, bond-pass variants, a run and single steps, and
//! the model's bond indices against the solver's internal order.

use super::*;
use crate::explicit::split::PassPlan;

/// A two-phase sample cooled with failure on, then pulled: the whole pipeline.
/// The state after a pull and cooling that break bonds, and the element stresses (which read
/// the bond slots that a one-thread step does not write); `steps` runs the 800 steps.
fn damage_scene(steps: fn(&mut ExplicitSim, u64)) -> DamageState {
    damage_scene_with(steps, [3e8, 3e9], Par::default())
}

/// [`damage_scene`] with the strengths of its matrix and inclusion bonds, Pa, and the
/// parallelism `par`.
fn damage_scene_with(
    steps: fn(&mut ExplicitSim, u64),
    strengths: [f64; 2],
    par: Par,
) -> DamageState {
    damage_scene_of(10, steps, strengths, par)
}

/// [`damage_scene_with`] on a lattice of `side`³ elements.
pub(super) fn damage_scene_of(
    side: usize,
    steps: fn(&mut ExplicitSim, u64),
    strengths: [f64; 2],
    par: Par,
) -> DamageState {
    let s = lattice(side, 1e-3, 0.1, 0.2, 1.3, 21);
    let n = s.n;
    let centre = DVec3::splat((n - 1) as f64 * 1e-3);
    let (model, _) = one_inclusion(&s, centre, 3.5e-3, strengths);
    let mut sim = ExplicitSim::new(
        &model,
        &vec![2500.0; model.len()],
        ExplicitParams {
            par,
            ..Default::default()
        },
    )
    .unwrap();
    let dt = sim.time_step();
    sim.set_temperature(CoolingSchedule {
        start: 450.0,
        end: 20.0,
        rate: 430.0 / (600.0 * dt),
        reference: 450.0,
    })
    .unwrap();
    sim.set_strain_gauge(0, s.faces[0].clone(), s.faces[1].clone());
    // Pulled while it cools: prescribed velocity on x_max, x_min held axially.
    sim.prescribe(Boundary {
        elements: s.faces[0].clone(),
        dofs: [true, false, false, false, false, false],
        motion: Motion::Velocity([0.0; 6]),
    })
    .unwrap();
    let pull = sim
        .prescribe(Boundary {
            elements: s.faces[1].clone(),
            dofs: [true, false, false, false, false, false],
            motion: Motion::Velocity([1e-3 * 2e-2 / (800.0 * dt), 0.0, 0.0, 0.0, 0.0, 0.0]),
        })
        .unwrap();
    steps(&mut sim, 800);
    assert!(sim.reaction(pull)[0].is_finite());
    assert!(sim.broken_bonds().iter().all(|b| b.strain.is_some()));
    let broken = sim.broken_bonds().len();
    let e = sim.energies();
    let stress = sim.element_stress();
    let internal = (0..model.len() as u32)
        .map(|e| sim.internal_load(&[e]))
        .collect();
    DamageState {
        positions: sim.poses().iter().map(|p| p.position).collect(),
        orientations: sim.poses().iter().map(|p| p.orientation).collect(),
        velocities: sim.velocities().to_vec(),
        spins: sim.spins().to_vec(),
        broken,
        energies: e,
        stress,
        internal,
    }
}

/// What [`damage_scene`] leaves, to be compared bit for bit between thread counts.
#[derive(Debug, PartialEq)]
pub(super) struct DamageState {
    positions: Vec<DVec3>,
    orientations: Vec<DQuat>,
    velocities: Vec<DVec3>,
    spins: Vec<DVec3>,
    pub(super) broken: usize,
    energies: Energies,
    stress: Vec<DMat3>,
    /// Each element's internal load (bonds and contacts): what reactions are made of.
    internal: Vec<(DVec3, DVec3)>,
}

#[test]
fn same_bits_on_one_and_two_threads() {
    let run = |k| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .unwrap()
            .install(|| damage_scene(in_one_run))
    };
    let one = run(1);
    let two = run(2);
    println!("thread test: {} bonds broke while cooling", one.broken);
    assert!(
        one.broken > 0,
        "the scene must exercise failure and contacts"
    );
    assert_eq!(one.broken, two.broken);
    assert!(
        one.positions == two.positions && one.orientations == two.orientations,
        "states differ between 1 and 2 threads"
    );
    assert_eq!(one.energies, two.energies);
    assert!(
        one.stress == two.stress,
        "element stresses differ between 1 and 2 threads"
    );
    assert!(
        one.internal == two.internal,
        "internal forces (with the contacts') differ between 1 and 2 threads"
    );
    assert!(
        one == two,
        "velocities or spins differ between 1 and 2 threads"
    );
}

/// The serial bond pass (with its sweep inside runs) on one thread, and the split pass on
/// two, three and four, give the same bits; [`Par::Seq`] keeps the serial pass on any pool.
#[test]
fn every_bond_pass_variant_gives_the_same_bits() {
    let in_pool = |threads, par| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| damage_scene_with(in_one_run, [3e8, 3e9], par))
    };
    let reference = in_pool(1, Par::Auto);
    assert!(reference.broken > 0, "the scene must exercise failure");
    for threads in [1, 2, 3, 4] {
        for par in [Par::Seq, Par::Rayon] {
            assert!(
                in_pool(threads, par) == reference,
                "{par:?} on {threads} thread(s) differs from the default on one"
            );
        }
    }
}

/// On a sample of 4096 elements the split pass's windows hold elements it sweeps inside
/// its parts as well as ones it sweeps after the overflow: both give the serial bits.
#[test]
fn a_split_pass_gives_the_serial_bits_on_a_larger_sample() {
    let s = lattice(16, 1e-3, 0.1, 0.2, 1.3, 21);
    let (model, _) = one_inclusion(&s, DVec3::splat(15e-3), 3.5e-3, [3e8, 3e9]);
    let sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], Default::default()).unwrap();
    for threads in [2, 3] {
        let plan = PassPlan::for_threads(threads, model.len(), &sim.bonds.ends);
        let (pure, overflow) = plan.split.as_ref().expect("a split plan").shape();
        assert!(
            pure > 0 && pure < model.len() && overflow > 0,
            "{threads} threads"
        );
    }
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| damage_scene_of(16, in_one_run, [3e8, 3e9], Par::Auto))
    };
    let reference = in_pool(1);
    assert!(reference.broken > 0, "the scene must exercise failure");
    for threads in [2, 3] {
        assert!(in_pool(threads) == reference, "{threads} threads");
    }
}

fn in_one_run(sim: &mut ExplicitSim, steps: u64) {
    sim.run_steps(steps).unwrap();
}

fn step_by_step(sim: &mut ExplicitSim, steps: u64) {
    for _ in 0..steps {
        sim.advance().unwrap();
    }
}

/// Inside a run, a one-thread step may end with the next step's kick and drift (the bond
/// pass sweeping the elements); `advance` alone never does: the two must give the same bits,
/// with prescribed motions, cooling, failure and contacts, on one thread and on two. The
/// stronger scenes sweep for a few hundred steps before the first step that breaks bonds,
/// which the sweep must give up and start over as a single step would.
#[test]
fn a_run_gives_the_bits_of_single_steps() {
    for strengths in [[3e8, 3e9], [4e9, 4e10], [8e9, 8e10]] {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let run = pool.install(|| damage_scene_with(in_one_run, strengths, Par::Auto));
            let single = pool.install(|| damage_scene_with(step_by_step, strengths, Par::Auto));
            assert!(
                run.broken > 0,
                "the scene must exercise failure and contacts"
            );
            assert_eq!(run.broken, single.broken, "{threads} thread(s)");
            assert!(
                run == single,
                "a run and single steps differ on {threads} thread(s), strengths {strengths:?}"
            );
        }
    }
}

/// The bonds run in an order of their own inside (by their larger end, for the bond pass's
/// memory traffic); the API speaks the model's bond indices. Bonds broken by hand are the
/// model's bonds of those indices: the flags and the broken list name them, and the sample
/// moves, bit for bit, as the model without them does.
#[test]
fn bonds_are_named_by_the_model_index() {
    let s = lattice(6, 1e-3, 0.1, 0.2, 1.3, 4);
    let model = build(&s, |_| [BeamMaterial::elastic(1e11, 0.4); 2]);
    let density = vec![2500.0; model.len()];
    let dt = ExplicitSim::new(&model, &density, ExplicitParams::default())
        .unwrap()
        .time_step();
    let params = ExplicitParams {
        time_step: TimeStep::Fixed(dt),
        ..Default::default()
    };
    let nb = model.ends.len();
    let cut = [1u32, (nb / 2) as u32, (nb - 3) as u32];
    let mut without = model.clone();
    for &b in cut.iter().rev() {
        without.ends.remove(b as usize);
        without.beams.remove(b as usize);
    }
    let pulled = |model: &BondedModel, cut: &[u32]| {
        let mut sim = ExplicitSim::new(model, &density, params).unwrap();
        sim.break_bonds(cut);
        sim.prescribe(Boundary::fixed(s.faces[0].clone())).unwrap();
        sim.prescribe(Boundary {
            elements: s.faces[1].clone(),
            dofs: [true, false, false, false, false, false],
            motion: Motion::Velocity([1e-4 * 5e-3 / (300.0 * dt), 0.0, 0.0, 0.0, 0.0, 0.0]),
        })
        .unwrap();
        sim.run_steps(300).unwrap();
        sim
    };
    let (a, b) = (pulled(&model, &cut), pulled(&without, &[]));
    let off: Vec<u32> = (0..nb as u32).filter(|&k| !a.alive()[k as usize]).collect();
    assert_eq!(off, cut);
    let named: Vec<u32> = a.broken_bonds().iter().map(|b| b.bond).collect();
    assert_eq!(named, cut);
    assert_eq!(a.ends(), &model.ends[..]);
    assert!(
        a.poses()
            .iter()
            .map(|p| p.position)
            .eq(b.poses().iter().map(|p| p.position)),
        "the sample without the bonds moves otherwise"
    );
}
