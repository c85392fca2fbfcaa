//! Saved sample states: a model reloaded from its state has the very beams saved; a
//! damaged sample reloaded and tested gives the bits of the test in the process that
//! damaged it; a sample cooled without failure and reloaded carries no stress.

use dem_beam::BeamMaterial;
use dem_domain::{SampleState, read_state, write_state};
use dem_fixtures::{Inclusions, Recipe, alumina, glass};
use dem_solve::{
    BondedModel, CoolingParams, CoolingSchedule, Equilibrium, ExplicitParams, ExplicitSim,
    InterfaceRule, PeriodicModel, PeriodicTest, TensileTest, cool_sequentially, record_cooling,
    record_explicit, save_state,
};

/// Through the files and back.
fn reload(state: &SampleState) -> SampleState {
    let (mut h, mut e, mut b) = (Vec::new(), Vec::new(), Vec::new());
    write_state(state, &mut h, &mut e, &mut b).unwrap();
    let back = read_state(&h[..], &e[..], &b[..]).unwrap();
    let (mut h2, mut e2, mut b2) = (Vec::new(), Vec::new(), Vec::new());
    write_state(&back, &mut h2, &mut e2, &mut b2).unwrap();
    assert_eq!(
        (h, e, b),
        (h2, e2, b2),
        "save → load → save changed the files"
    );
    back
}

fn two_phase(periodic: bool) -> dem_domain::Sample {
    dem_fixtures::sample(&Recipe {
        periodic,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(700, 4, 6.5)
    })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_reloaded_damaged_box_tests_to_the_same_bits() {
    let s = two_phase(false);
    let phases = [("glass", glass()), ("alumina", alumina())];
    let materials = [glass(), alumina()];
    let model = BondedModel::from_sample(&s, &materials, InterfaceRule::Series).unwrap();
    let delta_t = -430.0;
    let cooled = cool_sequentially(
        &model,
        &CoolingParams {
            delta_t,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!cooled.broken.is_empty(), "the misfit must crack the glass");
    let test = TensileTest::default();
    let faces = test.faces(&s);
    let here = test
        .run_with_bonds(&model, &faces, Some(&cooled.active))
        .unwrap();

    let mut state = save_state(&s, &model.beams, &phases, InterfaceRule::Series).unwrap();
    record_cooling(&mut state, &cooled, delta_t).unwrap();
    let back = reload(&state);
    let (loaded, loaded_materials) = BondedModel::from_state(&back).unwrap();
    assert_eq!(format!("{:?}", loaded.beams), format!("{:?}", model.beams));
    assert_eq!(loaded_materials, materials);
    assert_eq!(back.alive, cooled.active);
    let order: Vec<usize> = back.broken_in_order().iter().map(|b| b.0).collect();
    let want: Vec<usize> = cooled.broken.iter().map(|b| b.bond).collect();
    assert_eq!(order, want);
    let there = test
        .run_with_bonds(&loaded, &test.faces(&back.sample), Some(&back.alive))
        .unwrap();
    assert_eq!(
        bits(&[here.young_modulus, here.poisson_ratio]),
        bits(&[there.young_modulus, there.poisson_ratio])
    );
    assert!(there.young_modulus < test.run(&loaded, &faces).unwrap().young_modulus);
}

#[test]
fn a_reloaded_damaged_cell_has_the_same_stiffness_bits() {
    let s = two_phase(true);
    let phases = [("glass", glass()), ("alumina", alumina())];
    let model =
        PeriodicModel::from_sample(&s, &[glass(), alumina()], InterfaceRule::Series).unwrap();
    let delta_t = -430.0;
    let test = PeriodicTest::default();
    let cooled = test
        .cool_sequentially(
            &model,
            &CoolingParams {
                delta_t,
                ..Default::default()
            },
        )
        .unwrap()
        .damage;
    assert!(!cooled.broken.is_empty());
    let here = test
        .stiffness_with_bonds(&model, Some(&cooled.active))
        .unwrap();
    let mut state = save_state(&s, &model.beams, &phases, InterfaceRule::Series).unwrap();
    record_cooling(&mut state, &cooled, delta_t).unwrap();
    let back = reload(&state);
    assert!(BondedModel::from_state(&back).is_err(), "a cell is no box");
    let (loaded, _) = PeriodicModel::from_state(&back).unwrap();
    assert_eq!(format!("{:?}", loaded.beams), format!("{:?}", model.beams));
    assert_eq!(loaded.shifts, model.shifts);
    let there = test
        .stiffness_with_bonds(&loaded, Some(&back.alive))
        .unwrap();
    let flat = |k: &dem_solve::PeriodicStiffness| -> Vec<f64> {
        k.stiffness.iter().flatten().copied().collect()
    };
    assert_eq!(bits(&flat(&here)), bits(&flat(&there)));
}

#[test]
fn a_one_phase_sample_cooled_and_reloaded_carries_no_stress() {
    let s = dem_fixtures::sample(&Recipe::new(400, 6, 6.5));
    let glass = BeamMaterial {
        strength: f64::INFINITY,
        ..glass()
    };
    let model = BondedModel::from_sample(&s, &[glass], InterfaceRule::Series).unwrap();
    let mut sim =
        ExplicitSim::new(&model, &vec![2500.0; s.len()], ExplicitParams::default()).unwrap();
    let dt = sim.time_step();
    sim.set_temperature(CoolingSchedule {
        start: 450.0,
        end: 20.0,
        rate: 430.0 / (2000.0 * dt),
        reference: 450.0,
    })
    .unwrap();
    sim.run_schedule(&Equilibrium {
        max_steps: 100_000,
        ..Default::default()
    })
    .unwrap();
    let mut state =
        save_state(&s, &model.beams, &[("glass", glass)], InterfaceRule::Series).unwrap();
    record_explicit(&mut state, &sim).unwrap();
    let back = reload(&state);
    assert_eq!(back.delta_t, -430.0);
    let (loaded, _) = BondedModel::from_state(&back).unwrap();
    // The beams' own force law at the saved poses and ΔT: the bonds' axial forces against
    // those a rebuild from the cooled positions (new reference lengths) would give.
    let pose = |e: u32| {
        let p = back.poses[e as usize];
        dem_beam::ElementPose {
            position: p.position,
            orientation: p.orientation,
        }
    };
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for (b, beam) in loaded.beams.iter().enumerate() {
        let [i, j] = loaded.ends[b];
        let load = beam.load([pose(i), pose(j)], back.delta_t);
        worst = worst.max(load.axial_force.abs());
        let rebuilt = beam.axial_stiffness * (beam.reference_length() - beam.free_length(-430.0));
        scale = scale.max(rebuilt.abs());
    }
    println!("cooled and reloaded: max |N| = {worst:e} N against {scale:e} N rebuilt");
    assert!(
        worst < 1e-3 * scale,
        "max |N| {worst:e} N: the reload must keep the reference lengths ({scale:e} N if not)"
    );
}
