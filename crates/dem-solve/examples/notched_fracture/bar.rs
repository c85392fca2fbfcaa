//! A notched tension bar pulled to full separation by the explicit solver, and its work of
//! fracture: shared by the `notched_fracture` example (three resolutions) and the tests.
//!
//! The bar is a packed box of 4 × 1 × 1 (x along the length), the same size at every
//! resolution; its notch cuts the bonds that cross the mid-plane x = L/2 within half the
//! width from the y_min face (a single-edge notch, a/W = 1/2). Both end layers are clamped
//! (all six DOFs), the x_min one held, the x_max one pulled along x at a constant slow speed
//! with local damping, until the load has fallen to nothing. The work of fracture is the
//! work done on the bar less what it still holds (elastic and kinetic) and what damping took,
//! over the ligament area (W − a) B.

#![allow(dead_code)]

use dem_beam::{BeamMaterial, FailureCriterion};
use dem_domain::{
    BondingParams, ContainerShape, PackingParams, Sample, bond_to_coordination, pack,
};
use dem_solve::{
    BondedModel, Boundary, Damping, ExplicitParams, ExplicitSim, Failure, InterfaceRule, Motion,
    TensileTest, TimeStep,
};
use glam::DVec3;

/// The bar's edges, m.
pub(crate) const SIZE: [f64; 3] = [4e-3, 1e-3, 1e-3];
/// The beam material: glass-like stiffness, a strength that puts the bar's tensile
/// strength near 70 MPa.
pub(crate) fn material() -> BeamMaterial {
    BeamMaterial {
        strength: 1.0e9,
        ..BeamMaterial::elastic(600e9, 0.45)
    }
}
/// Density, kg/m³.
pub(crate) const DENSITY: f64 = 2500.0;

/// A notched bar of about `n` elements.
pub(crate) struct Bar {
    pub(crate) sample: Sample,
    pub(crate) model: BondedModel,
    /// The bonds the notch cuts.
    pub(crate) notch: Vec<u32>,
    /// The end layers, x_min and x_max.
    pub(crate) ends: [Vec<u32>; 2],
    /// Width W (y), thickness B (z), length L (x) of the spheres' bounding box, m.
    pub(crate) width: f64,
    pub(crate) thickness: f64,
    pub(crate) length: f64,
    /// The notch depth a, m.
    pub(crate) notch_depth: f64,
    /// E and ν of the unnotched bar (static tensile test, axial ends), Pa and 1.
    pub(crate) young_modulus: f64,
    pub(crate) poisson_ratio: f64,
}

impl Bar {
    /// The ligament area (W − a) B, m².
    pub(crate) fn ligament_area(&self) -> f64 {
        (self.width - self.notch_depth) * self.thickness
    }
}

/// Packs and bonds a bar of about `n` elements (`seed`), measures its E and ν, softens its
/// bonds with `fracture_energy` (J/m²) and lists its notch.
pub(crate) fn notched_bar(
    n: usize,
    seed: u64,
    fracture_energy: f64,
) -> Result<Bar, Box<dyn std::error::Error>> {
    // Mean radius for n elements in the bar: the packing sizes its box from the sphere
    // volume at φ ≈ 0.62, and E[r³] = 1.0625 R̄³ for radii uniform in [0.75, 1.25] R̄.
    let volume = SIZE[0] * SIZE[1] * SIZE[2];
    let mean_radius =
        (0.62 * volume / (n as f64 * 4.0 / 3.0 * std::f64::consts::PI * 1.0625)).cbrt();
    let mut sample = pack(&PackingParams {
        n_elements: n,
        seed,
        mean_radius_m: mean_radius,
        container: ContainerShape::Cuboid {
            aspect: DVec3::new(4.0, 1.0, 1.0),
        },
        ..PackingParams::default()
    })?;
    bond_to_coordination(
        &mut sample,
        &BondingParams {
            target_cn: 6.5,
            ..Default::default()
        },
    )?;
    let m = material();
    let mut model = BondedModel::from_sample(&sample, &[m], InterfaceRule::Series)?;
    let test = TensileTest::default();
    let faces = test.faces(&sample);
    let elastic = test.run(&model, &faces)?;
    model.set_fracture_energies(&sample, &[Some(fracture_energy)])?;
    let (lo, hi) = model.bounding_box();
    let mid = 0.5 * (lo.x + hi.x);
    let width = hi.y - lo.y;
    let notch_depth = 0.5 * width;
    let notch = model
        .ends
        .iter()
        .enumerate()
        .filter(|(_, [i, j])| {
            let (p, q) = (model.positions[*i as usize], model.positions[*j as usize]);
            (p.x - mid) * (q.x - mid) < 0.0 && 0.5 * (p.y + q.y) < lo.y + notch_depth
        })
        .map(|(b, _)| b as u32)
        .collect();
    Ok(Bar {
        ends: [faces[0].clone(), faces[1].clone()],
        width,
        thickness: hi.z - lo.z,
        length: hi.x - lo.x,
        notch_depth,
        young_modulus: elastic.young_modulus,
        poisson_ratio: elastic.poisson_ratio,
        sample,
        model,
        notch,
    })
}

/// What pulling a bar apart gave.
#[derive(Clone, Debug)]
pub(crate) struct Fracture {
    /// (end displacement, m; axial load, N), every `record` steps.
    pub(crate) curve: Vec<(f64, f64)>,
    /// The largest load, N.
    pub(crate) peak_load: f64,
    /// The work done on the bar, from the load–displacement curve (trapezoids), J.
    pub(crate) work: f64,
    /// The same from the solver's account of the external work, J.
    pub(crate) external_work: f64,
    /// What the bar still holds at the end (elastic + kinetic), J, and what damping took, J.
    pub(crate) left: f64,
    pub(crate) damped: f64,
    /// The energy the softening law dissipated, J.
    pub(crate) law_dissipation: f64,
    /// Energy balance error of the run, relative.
    pub(crate) balance: f64,
    /// Each bond's secant factor at the end (0: broken by softening).
    pub(crate) factors: Vec<f64>,
    /// Bonds broken (notch included) and time steps.
    pub(crate) broken: usize,
    pub(crate) steps: u64,
}

/// Pulls `bar` along x at `strain_rate` (1/s of the bar length) until its load has stayed
/// below 1 % of the peak over a quarter of the displacement it first fell there at.
pub(crate) fn pull(
    bar: &Bar,
    strain_rate: f64,
    safety: f64,
) -> Result<Fracture, Box<dyn std::error::Error>> {
    let (mut sim, pulled, speed) = pulled_bar(bar, strain_rate, safety)?;
    let record = 50;
    let mut curve = vec![(0.0, 0.0)];
    let (mut peak, mut below_since) = (0.0f64, None::<f64>);
    let t0 = sim.time();
    loop {
        sim.run_steps(record)?;
        let delta = speed * (sim.time() - t0);
        let load = sim.reaction(pulled)[0];
        curve.push((delta, load));
        peak = peak.max(load);
        if peak > 0.0 && load < 0.01 * peak {
            let since = *below_since.get_or_insert(delta);
            if delta > 1.25 * since {
                break;
            }
        } else {
            below_since = None;
        }
        if delta > 0.05 * bar.length {
            return Err("the bar did not separate at 5 % strain".into());
        }
    }
    let work = curve
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    let e = sim.energies();
    Ok(Fracture {
        peak_load: peak,
        work,
        external_work: e.external_work,
        left: e.mechanical(),
        damped: e.dissipated,
        law_dissipation: sim.fracture_dissipation(),
        balance: e.relative_balance_error(),
        broken: sim.broken_bonds().len(),
        factors: sim.stiffness_factors(),
        steps: sim.steps(),
        curve,
    })
}

/// The simulation of `bar` with its notch cut and its ends held, the x_max one moving at
/// `strain_rate` times the bar length per second: (simulation, the pulled set, the speed).
pub(crate) fn pulled_bar(
    bar: &Bar,
    strain_rate: f64,
    safety: f64,
) -> Result<(ExplicitSim, usize, f64), Box<dyn std::error::Error>> {
    let params = ExplicitParams {
        time_step: TimeStep::Auto { safety },
        damping: Damping::Local { alpha: 0.7 },
        failure: Failure::Brittle {
            criterion: FailureCriterion::MaxNormalStress,
            max_per_step: None,
        },
        ..ExplicitParams::default()
    };
    let density = vec![DENSITY; bar.model.len()];
    let mut sim = ExplicitSim::new(&bar.model, &density, params)?;
    sim.break_bonds(&bar.notch);
    sim.prescribe(Boundary::fixed(bar.ends[0].clone()))?;
    let speed = strain_rate * bar.length;
    let pulled = sim.prescribe(Boundary {
        elements: bar.ends[1].clone(),
        dofs: [true; 6],
        motion: Motion::Velocity([speed, 0.0, 0.0, 0.0, 0.0, 0.0]),
    })?;
    Ok((sim, pulled, speed))
}

/// The peak load of linear elastic fracture mechanics for the bar's single-edge notch in
/// tension with ends free to rotate (Tada, Paris & Irwin, The Stress Analysis of Cracks
/// Handbook, edge-cracked strip): K_I = σ √(πa) F(a/W), F(α) = √(2/(πα) tan(πα/2))
/// [0.752 + 2.02α + 0.37(1 − sin(πα/2))³]/cos(πα/2), at K_I = K_IC = √(G_f E/(1 − ν²)).
pub(crate) fn lefm_peak_load(bar: &Bar, fracture_energy: f64) -> f64 {
    use std::f64::consts::PI;
    let alpha = bar.notch_depth / bar.width;
    let h = 0.5 * PI * alpha;
    let f = (2.0 / (PI * alpha) * h.tan()).sqrt()
        * (0.752 + 2.02 * alpha + 0.37 * (1.0 - h.sin()).powi(3))
        / h.cos();
    let k_ic = (fracture_energy * bar.young_modulus / (1.0 - bar.poisson_ratio.powi(2))).sqrt();
    k_ic / ((PI * bar.notch_depth).sqrt() * f) * bar.width * bar.thickness
}
