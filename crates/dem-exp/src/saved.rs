//! Experiments on a saved sample (`[sample] state`): the frozen tensile test of a cooled,
//! damaged sample along one or more axes, with the beams, damage and materials the state
//! holds ("cool once, test many").

use std::path::Path;

use dem_solve::{BondedModel, PeriodicModel};
use serde::{Deserialize, Serialize};

use crate::config::{Axis, Shape, Source};
use crate::run::{RunOptions, Stopwatch};
use crate::samples::{self, SampleInfo};
use crate::store::write_json;
use crate::tensile::{TensileExperiment, TensileOutcome};
use crate::{ExpError, Problem};

/// E and ν of a saved sample along one axis.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AxisModulus {
    /// The load axis.
    pub axis: Axis,
    /// E along it, GPa.
    pub young_modulus_gpa: f64,
    /// ν: the test's (a box), or the mean of the two lateral ν_ab (a periodic cell).
    pub poisson_ratio: f64,
}

/// What a saved sample had been through.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedDamage {
    /// Bonds broken.
    pub broken_bonds: usize,
    /// Bonds in all.
    pub bonds: usize,
    /// The temperature change from the stress-free state when it was saved, K.
    pub delta_t_k: f64,
    /// The stress-free temperature, °C, when the state records it.
    pub reference_temperature_c: Option<f64>,
}

/// The shape a sample state's container is, for the test protocol's checks.
pub(crate) fn shape_of(state: &dem_domain::SampleState) -> Shape {
    match state.sample.container {
        dem_domain::Container::Cylinder { .. } => Shape::Cylinder,
        dem_domain::Container::Periodic(_) => Shape::Periodic,
        dem_domain::Container::Cuboid { .. } => Shape::Cube,
    }
}

/// A saved sample with a tensile experiment's settings: no `[beam]` or `[target]` (the
/// state holds its materials), and the axes are distinct.
pub(crate) fn validate(e: &TensileExperiment, source: &Source) -> Result<(), ExpError> {
    if e.beam.is_some() || e.target.is_some() {
        let key = if e.beam.is_some() { "beam" } else { "target" };
        return Err(source.invalid(key, Problem::StateHasMaterials));
    }
    for (k, a) in e.axes.iter().enumerate() {
        if e.axes[..k].contains(a) {
            return Err(source.invalid(
                "axes",
                Problem::Repeated {
                    what: "load axis",
                    value: a.index() as f64,
                    first: e.axes.iter().position(|b| b == a).unwrap_or(0) + 1,
                    second: k + 1,
                    decimals: 0,
                },
            ));
        }
    }
    Ok(())
}

/// The frozen tensile test of the saved sample `header` along each axis of `e.axes` (the
/// `[test]` axis when empty), with the surviving bonds.
pub(crate) fn tensile(
    e: &TensileExperiment,
    source: &Source,
    options: &RunOptions,
    header: &Path,
) -> Result<TensileOutcome, ExpError> {
    let clock = Stopwatch::start();
    let base = source.path.parent().unwrap_or(Path::new("."));
    let state = samples::read_state(&base.join(header))?;
    let shape = shape_of(&state);
    let axes = if e.axes.is_empty() {
        vec![e.test.axis(shape)]
    } else {
        e.axes.clone()
    };
    let s = &state.sample;
    let info = SampleInfo::of(s, 0, s.coordination_number(), 0, f64::NAN);
    let mut stages = vec![clock.stage("sample")];
    let alive = Some(&state.alive[..]);
    let mut by_axis = Vec::with_capacity(axes.len());
    let (materials, first) = if shape == Shape::Periodic {
        let (model, materials) = PeriodicModel::from_state(&state)?;
        let test = dem_solve::PeriodicTest {
            cg: dem_solve::CgParams {
                tolerance: e.test.cg_tolerance,
                ..Default::default()
            },
            ..Default::default()
        };
        let k = test.stiffness_with_bonds(&model, alive)?;
        let d = &k.directional;
        for &a in &axes {
            let i = a.index();
            let lateral: f64 = (0..3)
                .filter(|&b| b != i)
                .map(|b| d.poisson_ratios[i][b])
                .sum();
            by_axis.push(AxisModulus {
                axis: a,
                young_modulus_gpa: d.young_moduli[i] / 1e9,
                poisson_ratio: 0.5 * lateral,
            });
        }
        let residual = k
            .solves
            .iter()
            .map(|r| r.relative_residual)
            .fold(0.0, f64::max);
        let iterations = k.solves.iter().map(|r| r.iterations).sum();
        let first = (residual, iterations, 0.0, k.excluded_elements);
        (materials, first)
    } else {
        let (model, materials) = BondedModel::from_state(&state)?;
        // Softened bonds take part by their secant stiffness, as in the cooling's own test.
        let model = match &state.stiffness_factors {
            Some(f) => model.with_secant_stiffness(f)?,
            None => model,
        };
        let mut first = None;
        for &a in &axes {
            let cfg = crate::config::TestConfig {
                load_axis: Some(a),
                ..e.test.clone()
            };
            let test = cfg.resolve(source, "test", shape)?;
            let r = test.run_with_bonds(&model, &test.faces(s), alive)?;
            by_axis.push(AxisModulus {
                axis: a,
                young_modulus_gpa: r.young_modulus / 1e9,
                poisson_ratio: r.poisson_ratio,
            });
            first.get_or_insert((
                r.solve.relative_residual,
                r.solve.iterations,
                (r.reactions[0] + r.reactions[1]).abs() / r.reactions[1].abs(),
                r.excluded_elements,
            ));
        }
        (materials, first.expect("at least one axis"))
    };
    stages.push(clock.stage("tensile test"));
    let outcome = TensileOutcome {
        sample: info,
        e_m_gpa: materials[0].young_modulus / 1e9,
        r_m: materials[0].radius_ratio,
        direct: None,
        failure: None,
        young_modulus_gpa: by_axis[0].young_modulus_gpa,
        poisson_ratio: by_axis[0].poisson_ratio,
        residual: first.0,
        iterations: first.1,
        reaction_balance: first.2,
        excluded_elements: first.3,
        axes: by_axis,
        damage: Some(SavedDamage {
            broken_bonds: state.alive.iter().filter(|a| !**a).count(),
            bonds: state.alive.len(),
            delta_t_k: state.delta_t,
            reference_temperature_c: state.reference_temperature_c,
        }),
        stages,
    };
    write_json(&options.out.join("result.json"), &outcome)?;
    Ok(outcome)
}
