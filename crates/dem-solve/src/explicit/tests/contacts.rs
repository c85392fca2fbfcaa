//! The contact list against a search of every pair: whatever the list was made from (a
//! refresh of the grid, or the pairs of bonds broken since), no pair that touches is left out.

use super::same_bits::damage_scene_of;
use super::*;

/// Steps one at a time and, after each step, checks every pair of elements not joined by a
/// live bond: one closer than R_i + R_j (grown with the temperature as its contact's rest
/// distance would be) must be listed, or it would go on unloaded inside its partner.
fn steps_checking_the_list(sim: &mut ExplicitSim, steps: u64) {
    let n = sim.props.radii.len();
    let mut bonded = std::collections::HashSet::new();
    let mut listed = std::collections::HashSet::new();
    let mut checked = 0;
    for _ in 0..steps {
        sim.advance().unwrap();
        if !sim.contacts.on {
            continue;
        }
        bonded.clear();
        for (b, &[i, j]) in sim.bonds.ends.iter().enumerate() {
            if sim.bonds.alive[b] {
                bonded.insert([i.min(j), i.max(j)]);
            }
        }
        listed.clear();
        listed.extend(sim.contacts.pairs.iter().map(|c| c.ends));
        let (radii, expansion) = (&sim.props.radii, &sim.contacts.element_expansion);
        let delta_t = sim.thermal.delta_t;
        for i in 0..n {
            for j in i + 1..n {
                let (ri, rj) = (radii[i], radii[j]);
                let alpha = (ri * expansion[i] + rj * expansion[j]) / (ri + rj);
                let dist = sim.state.poses[i]
                    .position
                    .distance(sim.state.poses[j].position);
                let key = [i as u32, j as u32];
                if dist < (ri + rj) * (1.0 + alpha * delta_t) && !bonded.contains(&key) {
                    assert!(
                        listed.contains(&key),
                        "step {}: pair {key:?} touches unlisted",
                        sim.clock.step
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked > 0,
        "the scene must bring unbonded elements into touch"
    );
}

/// Cooled and pulled until bonds break over many steps: the pairs of the bonds each step
/// breaks are listed without a refresh of the grid.
#[test]
fn every_touching_pair_is_listed_as_bonds_break() {
    let state = damage_scene_of(10, steps_checking_the_list, [3e8, 3e9], Par::Auto);
    assert!(state.broken > 100, "{} bonds broke", state.broken);
}

/// The same in a free periodic cell cooled until its glass cracks: every pair whose nearest
/// image touches (found by a search of its own, within R_i + R_j) is listed with that image.
#[test]
fn every_touching_pair_of_a_cracking_cell_is_listed_with_its_image() {
    use dem_fixtures::{Inclusions, Recipe, alumina, glass};
    let sample = dem_fixtures::sample(&Recipe {
        periodic: true,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.4,
            volume_fraction: 0.15,
            seed: 2,
        }),
        ..Recipe::new(1500, 5, 6.5)
    });
    let model = crate::PeriodicModel::from_sample(
        &sample,
        // A weak glass, so that the cooling cracks it all over, across the faces too.
        &[
            dem_beam::BeamMaterial {
                strength: 5e8,
                ..glass()
            },
            alumina(),
        ],
        crate::InterfaceRule::Series,
    )
    .unwrap();
    let params = ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.5 },
        failure: Failure::Brittle {
            criterion: dem_beam::FailureCriterion::default(),
            max_per_step: None,
        },
        ..Default::default()
    };
    let mut sim = ExplicitSim::periodic(&model, &vec![2500.0; model.len()], params).unwrap();
    let omega = sim.critical_step().unwrap().omega_max;
    sim.set_damping(Damping::Combined {
        alpha: 0.7,
        coefficient: 2e-3 * omega,
    })
    .unwrap();
    let ramp = 1500;
    let dt = sim.time_step();
    sim.set_temperature(CoolingSchedule {
        start: 450.0,
        end: 20.0,
        rate: 430.0 / (ramp as f64 * dt),
        reference: 450.0,
    })
    .unwrap();
    let mut search = dem_domain::ContactSearch::default();
    let mut checked = 0;
    for step in 0..3 * ramp {
        sim.advance().unwrap();
        if !sim.contacts.on || step % 20 != 0 {
            continue;
        }
        let listed: std::collections::HashMap<[u32; 2], DVec3> = sim
            .contacts
            .pairs
            .iter()
            .map(|c| (c.ends, c.image))
            .collect();
        let positions: Vec<DVec3> = sim.state.poses.iter().map(|p| p.position).collect();
        let cell = sim.cell.as_deref().unwrap();
        let (radii, expansion) = (&sim.props.radii, &sim.contacts.element_expansion);
        let (bonds, delta_t, map) = (&sim.bonds, sim.thermal.delta_t, cell.map);
        search.periodic_pairs_within(&positions, radii, 0.0, &cell.cell, map, |i, j, image| {
            let (a, b) = (i as usize, j as usize);
            let bonded = bonds.incidence
                [bonds.inc_start[a] as usize..bonds.inc_start[a + 1] as usize]
                .iter()
                .any(|&code| {
                    let k = (code >> 1) as usize;
                    bonds.alive[k] && bonds.ends[k][1 - (code & 1) as usize] == j
                });
            let (ri, rj) = (radii[a], radii[b]);
            let alpha = (ri * expansion[a] + rj * expansion[b]) / (ri + rj);
            let dist = (positions[b] - positions[a] + map * image).length();
            if !bonded && dist < (ri + rj) * (1.0 + alpha * delta_t) {
                let listed_image = listed.get(&[i, j]);
                assert!(
                    listed_image.is_some_and(|&l| (l - image).length() < 1e-9 * ri),
                    "step {step}: pair {i}-{j} touches by image {image}, listed {listed_image:?}"
                );
                checked += 1;
            }
        });
    }
    let crossing = sim
        .damage
        .broken
        .iter()
        .filter(|b| {
            let k = sim.bonds.index.position_of[b.bond as usize];
            sim.cell
                .as_deref()
                .unwrap()
                .crossing
                .iter()
                .any(|c| c.0 == k)
        })
        .count();
    assert!(
        crossing > 0,
        "bonds across the faces must break ({} broke)",
        sim.damage.broken.len()
    );
    assert!(
        checked > 0,
        "the cooling must bring unbonded elements into touch"
    );
}
