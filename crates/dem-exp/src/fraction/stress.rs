//! The specimen a cooled sample is measured on, and the pre-failure stresses of the
//! inclusion shells (interface radial stress, matrix hoop stress).

use super::*;

/// One sample's mechanical model, as the study's specimen measures it.
pub(super) enum Cell<'a> {
    Box {
        model: BondedModel,
        faces: dem_solve::FaceSets,
        test: &'a dem_solve::TensileTest,
    },
    Periodic {
        model: PeriodicModel,
        test: &'a dem_solve::PeriodicTest,
    },
}

impl Cell<'_> {
    /// The beams of the model.
    pub(super) fn beams(&self) -> &[dem_beam::BeamBond] {
        match self {
            Cell::Box { model, .. } => &model.beams,
            Cell::Periodic { model, .. } => &model.beams,
        }
    }

    /// (E, ν) with the bonds `active` (all when `None`), Pa; a box's softened bonds by their
    /// secant stiffness, `factors` times the intact one (`None`: all intact).
    pub(super) fn moduli(
        &self,
        active: Option<&[bool]>,
        factors: Option<&[f64]>,
    ) -> Result<(f64, f64), ExpError> {
        Ok(match self {
            Cell::Box { model, faces, test } => {
                let r = match factors {
                    None => test.run_with_bonds(model, faces, active)?,
                    Some(f) => {
                        test.run_with_bonds(&model.with_secant_stiffness(f)?, faces, active)?
                    }
                };
                (r.young_modulus, r.poisson_ratio)
            }
            Cell::Periodic { model, test } => {
                let r = test.stiffness_with_bonds(model, active)?.isotropic;
                (r.young_modulus, r.poisson_ratio)
            }
        })
    }

    pub(super) fn cool(
        &self,
        cooling: &CoolingConfig,
        criterion: FailureCriterion,
        watch: Option<&mut crate::snapshots::Watch<'_>>,
        checkpoint: Option<&CheckpointFile>,
    ) -> Result<Damage, ExpError> {
        match self {
            Cell::Box { model, .. } => cooling.cool(model, criterion, watch, checkpoint),
            Cell::Periodic { model, test } => {
                cooling.cool_periodic(model, test, criterion, watch, checkpoint)
            }
        }
    }
}

/// The stresses around the inclusions after the full temperature change without failure
/// ([`FractionCase`] documents each).
pub(super) struct PreFailureStress {
    pub(super) first_layer: [f64; 2],
    pub(super) interface: f64,
    pub(super) open_interface: (f64, f64),
}

/// Mean radial and hoop virial stress (MPa) of the matrix elements bonded to an inclusion,
/// in that inclusion's radial frame, after the full temperature change with failure off
/// (linear).
pub(super) fn shell_stress(
    model: &BondedModel,
    sample: &dem_domain::Sample,
    delta_t: f64,
    test: &TestConfig,
) -> Result<PreFailureStress, ExpError> {
    let shifted = dem_solve::sequential::mismatch_model(model);
    let model = &shifted;
    let pattern = dem_solve::sparse::BlockPattern::new(model.len(), &model.ends);
    let mut k = dem_solve::sparse::BlockMatrix::zeros(pattern);
    k.refill(model, None);
    let mut u = vec![];
    free_thermal_response(
        model,
        &k,
        None,
        delta_t,
        &mut u,
        &dem_solve::CgParams {
            tolerance: test.cg_tolerance,
            ..Default::default()
        },
    )?;
    let loads: Vec<Option<dem_beam::BondLoad>> = (0..model.ends.len())
        .map(|b| {
            Some(linear_bond_load(
                model,
                b,
                &model.reference_stiffness(b),
                &u,
                delta_t,
            ))
        })
        .collect();
    let stress = dem_solve::virial_stress(model, &loads, sample.packing_fraction());
    // The first matrix layer: glass elements bonded to the alumina of exactly one inclusion
    // (the one holding the alumina element's centre). A wider shell (a < r < 1.5a) at 30 and
    // 45 % mixes in the neighbours' fields, where one inclusion's radial direction is another's
    // hoop; the layer at the interface is where the Selsing field, and damage, start.
    let mut touches: Vec<Option<Option<usize>>> = vec![None; model.len()];
    for &[i, j] in &model.ends {
        let (i, j) = (i as usize, j as usize);
        let (glass, alumina) = match (sample.phases[i], sample.phases[j]) {
            (0, 1) => (i, j),
            (1, 0) => (j, i),
            _ => continue,
        };
        let k = sample.inclusion_of(alumina);
        touches[glass] = match touches[glass] {
            None => Some(k),
            Some(prev) if prev == k => Some(k),
            Some(_) => Some(None),
        };
    }
    // The traction across the interface itself: the mean axial stress N/A of the interface
    // bonds (A on the glass side), which traction continuity makes the radial stress there,
    // free of any averaging over an element's other bonds.
    // Split: interface bonds whose glass element lies within one element diameter of
    // another inclusion's surface (a narrow glass gap between two inclusions, which both
    // stretch across it as it shrinks) and the others (the Selsing-like open interface).
    let (mut traction, mut bonds) = (0.0, 0usize);
    let (mut open_traction, mut open_bonds) = (0.0, 0usize);
    for (b, &[i, j]) in model.ends.iter().enumerate() {
        let (pi, pj) = (sample.phases[i as usize], sample.phases[j as usize]);
        if pi == pj {
            continue;
        }
        let (glass_side, glass, alumina) = if pi == 0 {
            (0, i as usize, j as usize)
        } else {
            (1, j as usize, i as usize)
        };
        let load = loads[b].as_ref().expect("every bond loaded");
        let t = load.axial_force / model.beams[b].sections[glass_side].area;
        traction += t;
        bonds += 1;
        let own = sample.inclusion_of(alumina);
        let p = model.positions[glass];
        let in_gap = sample.inclusions.iter().enumerate().any(|(m, inc)| {
            Some(m) != own && p.distance(inc.center) - inc.radius < 2.0 * model.radii[glass]
        });
        if !in_gap {
            open_traction += t;
            open_bonds += 1;
        }
    }
    let open = (
        open_traction / open_bonds.max(1) as f64 / 1e6,
        open_bonds as f64 / bonds.max(1) as f64,
    );
    let traction = traction / bonds.max(1) as f64 / 1e6;
    let (mut rr, mut tt, mut n) = (0.0, 0.0, 0usize);
    for (e, t) in touches.iter().enumerate() {
        let Some(Some(k)) = t else { continue };
        let inc = &sample.inclusions[*k];
        let p = model.positions[e];
        let r = p.distance(inc.center);
        let radial = (p - inc.center) / r;
        let s = stress[e];
        let srr: f64 = (0..3)
            .flat_map(|a| (0..3).map(move |c| (a, c)))
            .map(|(a, c)| radial[a] * s[a][c] * radial[c])
            .sum();
        let trace = s[0][0] + s[1][1] + s[2][2];
        rr += srr;
        tt += 0.5 * (trace - srr);
        n += 1;
    }
    Ok(PreFailureStress {
        first_layer: [rr / n.max(1) as f64 / 1e6, tt / n.max(1) as f64 / 1e6],
        interface: traction,
        open_interface: open,
    })
}
