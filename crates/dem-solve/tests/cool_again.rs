//! Coolings and heatings from a saved, damaged sample: a cooling 450 → 20 °C in one go
//! against 450 → 250 °C saved to files, reloaded and cooled 250 → 20 °C, in a box and in a
//! periodic cell; a cooled sample heated back to the stress-free temperature breaks nothing
//! more, and heated past it cracks at positive ΔT only.
//!
//! The split run cannot give the bits of the run in one go: its first solve after the
//! reload starts from zero where the one-go run warm-starts from the previous event, so the
//! two responses differ by the CG tolerance (and, in a cell, its macro strain by the
//! macro-stress tolerance, 1e-4 of the clamped thermal stress). Solved to 1e-10 (and
//! without loose cascade solves), the same bonds break in the same order, the break
//! temperatures agree to 1e-8 relative in a box and 1e-3 in a cell, and the frozen moduli,
//! which depend only on the surviving bonds, have the same bits.

use dem_domain::{SampleState, read_state, write_state};
use dem_fixtures::{Inclusions, Recipe, alumina, glass};
use dem_solve::{
    BondedModel, CgParams, CoolingParams, CoolingResult, InterfaceRule, PeriodicModel,
    PeriodicTest, TensileTest, cool_sequentially, cool_sequentially_from, record_cooling,
    save_state, sequential_start,
};

fn reload(state: &SampleState) -> SampleState {
    let (mut h, mut e, mut b) = (Vec::new(), Vec::new(), Vec::new());
    write_state(state, &mut h, &mut e, &mut b).unwrap();
    read_state(&h[..], &e[..], &b[..]).unwrap()
}

fn sample(periodic: bool, elements: usize) -> dem_domain::Sample {
    dem_fixtures::sample(&Recipe {
        periodic,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(elements, 4, 6.5)
    })
}

/// A glass weak enough to crack well before 20 °C, so that the split lies inside the damage.
fn materials() -> [dem_beam::BeamMaterial; 2] {
    [
        dem_beam::BeamMaterial {
            strength: 5e8,
            ..glass()
        },
        alumina(),
    ]
}

fn phases() -> [(&'static str, dem_beam::BeamMaterial); 2] {
    let [g, a] = materials();
    [("glass", g), ("alumina", a)]
}

/// Every event solved tightly, to 1e-10.
fn params(delta_t: f64) -> CoolingParams {
    let d = CoolingParams::default();
    CoolingParams {
        delta_t,
        cascade_tolerance: 1e-10,
        cg: CgParams {
            tolerance: 1e-10,
            ..d.cg
        },
        ..d
    }
}

/// The one-go and split coolings break the same bonds in the same order at the same ΔT.
/// `tolerance`: of the break temperatures, relative.
fn same_damage(whole: &CoolingResult, split: &CoolingResult, at: f64, tolerance: f64) {
    assert_eq!(whole.active, split.active, "the surviving bonds differ");
    let order = |r: &CoolingResult| r.broken.iter().map(|b| b.bond).collect::<Vec<_>>();
    assert_eq!(
        order(whole),
        order(split),
        "the bonds broke in another order"
    );
    let before = whole.broken.iter().filter(|b| b.delta_t > at).count();
    assert!(
        before > 0 && before < whole.broken.len(),
        "the split at {at} K must lie inside the damage: {before} of {} broken before",
        whole.broken.len()
    );
    for (a, b) in whole.broken.iter().zip(&split.broken) {
        assert!(
            (a.delta_t - b.delta_t).abs() <= tolerance * a.delta_t.abs(),
            "bond {}: {} K in one go, {} K split",
            a.bond,
            a.delta_t,
            b.delta_t
        );
    }
    // The breaks before the split are the saved ones, to the bit.
    for (a, b) in whole.broken.iter().zip(&split.broken).take(before) {
        assert_eq!(a.delta_t.to_bits(), b.delta_t.to_bits());
    }
}

const SPLIT: f64 = -200.0;

#[test]
fn a_box_cooled_in_two_goes_through_its_files_breaks_what_one_go_breaks() {
    let s = sample(false, 700);
    let model = BondedModel::from_sample(&s, &materials(), InterfaceRule::Series).unwrap();
    let whole = cool_sequentially(&model, &params(-430.0)).unwrap();
    let first = cool_sequentially(&model, &params(SPLIT)).unwrap();
    let mut state = save_state(&s, &model.beams, &phases(), InterfaceRule::Series).unwrap();
    record_cooling(&mut state, &first, SPLIT).unwrap();
    let back = reload(&state);
    let (loaded, _) = BondedModel::from_state(&back).unwrap();
    let start = sequential_start(&back);
    assert_eq!(start.delta_t, SPLIT);
    let split = cool_sequentially_from(&loaded, &params(-430.0), &start, None, None).unwrap();
    same_damage(&whole, &split, SPLIT, 1e-8);
    // The events go on from the saved ones.
    let fresh = split.broken.iter().find(|b| b.delta_t <= SPLIT).unwrap();
    assert!(fresh.event >= first.solves, "event {}", fresh.event);

    let test = TensileTest::default();
    let e = |m: &BondedModel, smp: &dem_domain::Sample, active: &[bool]| {
        let r = test
            .run_with_bonds(m, &test.faces(smp), Some(active))
            .unwrap();
        [r.young_modulus.to_bits(), r.poisson_ratio.to_bits()]
    };
    assert_eq!(
        e(&model, &s, &whole.active),
        e(&loaded, &back.sample, &split.active)
    );
}

#[test]
fn a_cell_cooled_in_two_goes_through_its_files_breaks_what_one_go_breaks() {
    let s = sample(true, 500);
    let model = PeriodicModel::from_sample(&s, &materials(), InterfaceRule::Series).unwrap();
    let test = PeriodicTest::default();
    let whole = test.cool_sequentially(&model, &params(-430.0)).unwrap();
    let first = test.cool_sequentially(&model, &params(SPLIT)).unwrap();
    let mut state = save_state(&s, &model.beams, &phases(), InterfaceRule::Series).unwrap();
    record_cooling(&mut state, &first.damage, SPLIT).unwrap();
    let back = reload(&state);
    let (loaded, _) = PeriodicModel::from_state(&back).unwrap();
    let split = test
        .cool_sequentially_from(
            &loaded,
            &params(-430.0),
            &sequential_start(&back),
            None,
            None,
        )
        .unwrap();
    // The cell's strain follows the damage to a macro stress of 1e-4 of the clamped
    // thermal stress, not to the CG tolerance: the restarted cell's strain, from another
    // first guess, differs by about that, and so do its failure loads.
    same_damage(&whole.damage, &split.damage, SPLIT, 1e-3);
    // The free cell ends at the same strain, to the macro-stress tolerance of the solver.
    let scale = whole.final_strain[0][0].abs();
    for (a, b) in whole
        .final_strain
        .iter()
        .flatten()
        .zip(split.final_strain.iter().flatten())
    {
        assert!((a - b).abs() <= 1e-3 * scale, "strain {a} against {b}");
    }
    let k = |m: &PeriodicModel, active: &[bool]| -> Vec<u64> {
        let st = test.stiffness_with_bonds(m, Some(active)).unwrap();
        st.stiffness.iter().flatten().map(|v| v.to_bits()).collect()
    };
    assert_eq!(
        k(&model, &whole.damage.active),
        k(&loaded, &split.damage.active)
    );
}

#[test]
fn a_cooled_box_heated_back_breaks_nothing_more_and_past_its_stress_free_state_cracks_hot() {
    let s = sample(false, 500);
    let model = BondedModel::from_sample(&s, &materials(), InterfaceRule::Series).unwrap();
    let cooled = cool_sequentially(&model, &params(-430.0)).unwrap();
    assert!(!cooled.broken.is_empty());
    let mut state = save_state(&s, &model.beams, &phases(), InterfaceRule::Series).unwrap();
    record_cooling(&mut state, &cooled, -430.0).unwrap();
    let back = reload(&state);
    let (loaded, _) = BondedModel::from_state(&back).unwrap();
    let start = sequential_start(&back);
    // Back to the stress-free temperature, and half-way there: the load only falls.
    for to in [0.0, -215.0] {
        let r = cool_sequentially_from(&loaded, &params(to), &start, None, None).unwrap();
        assert_eq!(r.active, cooled.active, "heated to ΔT {to} K");
        assert_eq!(r.broken, cooled.broken);
        assert_eq!(r.solves, 1);
        // Every survivor failed beyond 430 K: at 215 K it is at most half-way to failure,
        // and at the stress-free state unloaded.
        let bound = if to == 0.0 { 0.0 } else { 0.5 };
        assert!(
            r.final_max_ratio <= bound,
            "{} at {to} K",
            r.final_max_ratio
        );
    }
    // Past it: the glass now expands more than the alumina, and what breaks breaks hot.
    let hot = cool_sequentially_from(&loaded, &params(600.0), &start, None, None).unwrap();
    let fresh = &hot.broken[cooled.broken.len()..];
    assert_eq!(&hot.broken[..cooled.broken.len()], &cooled.broken[..]);
    assert!(!fresh.is_empty(), "600 K of heating must crack the sample");
    assert!(fresh.iter().all(|b| b.delta_t > 0.0 && b.delta_t <= 600.0));
    assert!(hot.final_max_ratio <= 1.0 + 1e-9);
}
