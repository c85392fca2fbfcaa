//! Checkpoints of explicit coolings: a run that writes them has the bits of one that does
//! not, and a run restored from any of them ends with the bits of the uninterrupted run
//! (poses, velocities, damage history, energies, report), in a box and in a periodic cell,
//! on one and two threads; a truncated or corrupted checkpoint is refused.

use std::sync::{Arc, Mutex};

use dem_fixtures::{Inclusions, Recipe, alumina, glass};
use dem_solve::{
    BondedModel, CheckpointProblem, Checkpointing, Equilibrium, ExplicitParams, ExplicitSim,
    Failure, InterfaceRule, PeriodicModel, RunReport, SolveError, TimeStep,
};

/// A two-phase sample of `elements` elements (15 % inclusions) that cracks on cooling, and
/// the weak glass that lets it.
fn cracking(periodic: bool, elements: usize) -> (dem_domain::Sample, dem_beam::BeamMaterial) {
    let s = dem_fixtures::sample(&Recipe {
        periodic,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(elements, 4, 6.5)
    });
    let weak = dem_beam::BeamMaterial {
        strength: 5e8,
        ..glass()
    };
    (s, weak)
}

/// A two-phase sample that cracks on cooling.
fn sim(periodic: bool) -> ExplicitSim {
    let (s, weak) = cracking(periodic, 400);
    let params = ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.5 },
        failure: Failure::Brittle {
            criterion: Default::default(),
            max_per_step: None,
        },
        ..Default::default()
    };
    let density = vec![2500.0; s.len()];
    let mut sim = if periodic {
        let m = PeriodicModel::from_sample(&s, &[weak, alumina()], InterfaceRule::Series).unwrap();
        ExplicitSim::periodic(&m, &density, params).unwrap()
    } else {
        let m = BondedModel::from_sample(&s, &[weak, alumina()], InterfaceRule::Series).unwrap();
        ExplicitSim::new(&m, &density, params).unwrap()
    };
    sim.set_quasi_static_cooling(450.0, 20.0, 1000).unwrap();
    sim
}

const STOP: Equilibrium = Equilibrium {
    kinetic_ratio: 1e-6,
    force_ratio: 1e-3,
    max_steps: 100_000,
};

/// Everything a run ends with, as bits.
fn end(sim: &mut ExplicitSim, report: &RunReport) -> Vec<u64> {
    let mut v = vec![
        sim.steps(),
        report.steps,
        report.broken as u64,
        sim.time().to_bits(),
    ];
    for p in sim.poses() {
        v.extend(p.position.to_array().map(f64::to_bits));
        v.extend(p.orientation.to_array().map(f64::to_bits));
    }
    for (a, b) in sim.velocities().iter().zip(sim.spins()) {
        v.extend(a.to_array().map(f64::to_bits));
        v.extend(b.to_array().map(f64::to_bits));
    }
    for b in sim.broken_bonds() {
        v.extend([
            b.bond as u64,
            b.step,
            b.delta_t.to_bits(),
            b.energy.to_bits(),
        ]);
    }
    let e = sim.energies();
    v.extend(
        [
            e.bonds,
            e.contacts,
            e.dissipated,
            e.released,
            e.thermal_work,
            e.external_work,
        ]
        .map(f64::to_bits),
    );
    if let Some(m) = sim.cell_strain() {
        v.extend(m.to_cols_array().map(f64::to_bits));
    }
    v
}

fn on_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

fn restart_gives_the_same_bits(periodic: bool) {
    let (want, broken) = on_threads(1, || {
        let mut a = sim(periodic);
        let r = a.run_schedule(&STOP).unwrap();
        (end(&mut a, &r), a.broken_bonds().len())
    });
    assert!(broken > 0, "the cooling must crack the sample");
    for threads in [1, 2] {
        let saved: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
        let got = on_threads(threads, || {
            let mut b = sim(periodic);
            let sink = saved.clone();
            b.set_checkpointing(Checkpointing {
                every_steps: Some(400),
                every_seconds: None,
                sink: Box::new(move |bytes| {
                    sink.lock().unwrap().push(bytes.to_vec());
                    Ok(())
                }),
            });
            let r = b.run_schedule(&STOP).unwrap();
            end(&mut b, &r)
        });
        assert!(
            got == want,
            "checkpointing changed the run ({threads} threads)"
        );
        let saved = saved.lock().unwrap();
        assert!(saved.len() >= 3, "{} checkpoints", saved.len());
        // From the first (in the ramp) and the last (in the equilibrium phase).
        for k in [0, saved.len() - 1] {
            let got = on_threads(threads, || {
                let mut c = sim(periodic);
                c.restore(&saved[k]).unwrap();
                let r = c
                    .run_schedule(&STOP)
                    .unwrap_or_else(|e| panic!("from checkpoint {k} of {}: {e:?}", saved.len()));
                end(&mut c, &r)
            });
            assert!(
                got == want,
                "restored from checkpoint {k} of {} ({threads} threads, periodic {periodic})",
                saved.len()
            );
        }
    }
}

#[test]
fn a_box_restored_from_a_checkpoint_ends_with_the_same_bits() {
    restart_gives_the_same_bits(false);
}

#[test]
fn a_cell_restored_from_a_checkpoint_ends_with_the_same_bits() {
    restart_gives_the_same_bits(true);
}

#[test]
fn a_bad_checkpoint_is_refused() {
    let mut a = sim(false);
    a.run_steps(50).unwrap();
    let bytes = a.checkpoint().unwrap();
    let refused = |b: &[u8]| match sim(false).restore(b) {
        Err(SolveError::Checkpoint(p)) => p,
        r => panic!("refused expected, got {r:?}"),
    };
    for cut in [0, 7, 19, bytes.len() / 2, bytes.len() - 1] {
        let p = refused(&bytes[..cut]);
        assert!(
            matches!(
                p,
                CheckpointProblem::NotACheckpoint | CheckpointProblem::Truncated { .. }
            ),
            "{cut}: {p}"
        );
    }
    let mut bad = bytes.clone();
    bad[100] ^= 1;
    assert_eq!(refused(&bad), CheckpointProblem::Checksum);
    let mut other = bytes.clone();
    let next = dem_solve::explicit::CHECKPOINT_VERSION + 1;
    other[8..12].copy_from_slice(&next.to_le_bytes());
    assert!(matches!(
        refused(&other),
        CheckpointProblem::Version { found, .. } if found == next
    ));
    // Of another simulation: a cell's checkpoint into a box.
    let mut cell = sim(true);
    cell.run_steps(10).unwrap();
    let p = refused(&cell.checkpoint().unwrap());
    assert!(matches!(p, CheckpointProblem::Mismatch { .. }), "{p}");
    // A good one still restores.
    sim(false).restore(&bytes).unwrap();
}

/// Everything a sequentially linear cooling gives, as bits (but its wall time).
fn cooled(r: &dem_solve::CoolingResult) -> Vec<u64> {
    let mut v: Vec<u64> = r.active.iter().map(|&a| a as u64).collect();
    for b in &r.broken {
        v.extend([b.bond as u64, b.delta_t.to_bits(), b.event as u64]);
    }
    v.extend([
        r.solves as u64,
        r.cascade_solves as u64,
        r.loose_cascade_solves as u64,
        r.iterations as u64,
        r.multigrid_builds as u64,
        r.final_max_ratio.to_bits(),
    ]);
    v
}

#[test]
fn a_sequential_cooling_restored_from_a_checkpoint_ends_with_the_same_bits() {
    use dem_solve::{CoolingParams, Preconditioning, SequentialCheckpointing};
    let (s, weak) = cracking(false, 700);
    let model = BondedModel::from_sample(&s, &[weak, alumina()], InterfaceRule::Series).unwrap();
    for preconditioner in [
        Preconditioning::BlockJacobi,
        Preconditioning::Multigrid(CoolingParams::multigrid()),
    ] {
        let mut params = CoolingParams::default();
        params.cg.preconditioner = preconditioner;
        let want = cooled(&dem_solve::cool_sequentially(&model, &params).unwrap());
        let saved: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
        let sink = saved.clone();
        let with = dem_solve::cool_sequentially_with(
            &model,
            &params,
            Some(SequentialCheckpointing {
                every_events: Some(3),
                every_seconds: None,
                sink: Box::new(move |b| {
                    sink.lock().unwrap().push(b.to_vec());
                    Ok(())
                }),
                resume: None,
            }),
        )
        .unwrap();
        assert!(cooled(&with) == want, "checkpointing changed the cooling");
        let saved = saved.lock().unwrap();
        // With multigrid, only where the hierarchy is rebuilt.
        assert!(
            !saved.is_empty(),
            "{} checkpoints, {} events ({preconditioner:?})",
            saved.len(),
            with.solves
        );
        for k in [0, saved.len() / 2, saved.len() - 1] {
            let r = dem_solve::cool_sequentially_with(
                &model,
                &params,
                Some(SequentialCheckpointing {
                    every_events: None,
                    every_seconds: None,
                    sink: Box::new(|_| Ok(())),
                    resume: Some(saved[k].clone()),
                }),
            )
            .unwrap();
            assert!(
                cooled(&r) == want,
                "restored from checkpoint {k} of {} ({preconditioner:?})",
                saved.len()
            );
        }
        // Another cooling's checkpoint is refused.
        let other = CoolingParams {
            window: 0.01,
            ..params
        };
        let err = dem_solve::cool_sequentially_with(
            &model,
            &other,
            Some(SequentialCheckpointing {
                every_events: None,
                every_seconds: None,
                sink: Box::new(|_| Ok(())),
                resume: Some(saved[0].clone()),
            }),
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                SolveError::Checkpoint(CheckpointProblem::Mismatch { .. })
            ),
            "{err}"
        );
    }
}

/// Everything a sequentially linear cooling of a cell gives, as bits (but its wall time).
fn cell_cooled(r: &dem_solve::PeriodicCooling) -> Vec<u64> {
    let mut v = cooled(&r.damage);
    v.extend(r.final_strain.iter().flatten().map(|x| x.to_bits()));
    v.push(r.worst_macro_stress.to_bits());
    v
}

#[test]
fn a_sequential_cell_cooling_restored_from_a_checkpoint_ends_with_the_same_bits() {
    use dem_solve::{CoolingParams, PeriodicTest, SequentialCheckpointing};
    let (s, weak) = cracking(true, 500);
    let model = PeriodicModel::from_sample(&s, &[weak, alumina()], InterfaceRule::Series).unwrap();
    let test = PeriodicTest::default();
    let params = CoolingParams::default();
    let want = on_threads(1, || {
        cell_cooled(&test.cool_sequentially(&model, &params).unwrap())
    });
    let resume_from = |bytes: Vec<u8>, p: &CoolingParams| {
        test.cool_sequentially_with(
            &model,
            p,
            Some(SequentialCheckpointing {
                every_events: None,
                every_seconds: None,
                sink: Box::new(|_| Ok(())),
                resume: Some(bytes),
            }),
        )
    };
    for threads in [1, 2] {
        let saved: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
        let sink = saved.clone();
        let with = on_threads(threads, || {
            test.cool_sequentially_with(
                &model,
                &params,
                Some(SequentialCheckpointing {
                    every_events: Some(3),
                    every_seconds: None,
                    sink: Box::new(move |b| {
                        sink.lock().unwrap().push(b.to_vec());
                        Ok(())
                    }),
                    resume: None,
                }),
            )
            .unwrap()
        });
        assert!(
            with.damage.broken.len() > 3,
            "the cooling must crack the cell: {} bonds",
            with.damage.broken.len()
        );
        assert!(
            cell_cooled(&with) == want,
            "checkpointing changed the cooling ({threads} threads)"
        );
        let saved = saved.lock().unwrap();
        assert!(saved.len() >= 3, "{} checkpoints", saved.len());
        for k in [0, saved.len() / 2, saved.len() - 1] {
            let r = on_threads(threads, || resume_from(saved[k].clone(), &params).unwrap());
            assert_eq!(r.damage.resumed_from_event, Some(3 * (k + 1)));
            assert!(
                cell_cooled(&r) == want,
                "restored from checkpoint {k} of {} ({threads} threads)",
                saved.len()
            );
        }
        // A truncated one, another cooling's, and a box's are refused.
        let last = saved[saved.len() - 1].clone();
        let p = refused_cell(resume_from(last[..last.len() / 2].to_vec(), &params));
        assert!(matches!(p, CheckpointProblem::Truncated { .. }), "{p}");
        let other = CoolingParams {
            window: 0.01,
            ..params
        };
        let p = refused_cell(resume_from(last.clone(), &other));
        assert!(matches!(p, CheckpointProblem::Mismatch { .. }), "{p}");
    }
    let cube = dem_fixtures::sample(&Recipe {
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(300, 4, 6.5)
    });
    let box_model =
        BondedModel::from_sample(&cube, &[weak, alumina()], InterfaceRule::Series).unwrap();
    let saved: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
    let sink = saved.clone();
    dem_solve::cool_sequentially_with(
        &box_model,
        &params,
        Some(SequentialCheckpointing {
            every_events: Some(1),
            every_seconds: None,
            sink: Box::new(move |b| {
                sink.lock().unwrap().push(b.to_vec());
                Ok(())
            }),
            resume: None,
        }),
    )
    .unwrap();
    let boxed = saved.lock().unwrap()[0].clone();
    let p = refused_cell(resume_from(boxed, &params));
    assert!(matches!(p, CheckpointProblem::Mismatch { .. }), "{p}");
}

fn refused_cell(r: Result<dem_solve::PeriodicCooling, SolveError>) -> CheckpointProblem {
    match r {
        Err(SolveError::Checkpoint(p)) => p,
        r => panic!("refused expected, got {:?}", r.map(|c| c.damage.solves)),
    }
}
