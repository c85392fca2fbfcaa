//! `dem bench`: how fast this machine builds, solves and steps a sample of a given size.
//!
//! Wall-clock numbers for the reader's own machine; the criterion benches of each crate are
//! the regression measure. Nothing here is asserted by tests.

use std::time::Instant;

use dem_beam::BeamMaterial;
use dem_domain::Sample;
use dem_solve::{
    BondedModel, ExplicitParams, ExplicitSim, InterfaceRule, LinearSolver, TensileTest, face_sets,
};
use serde::Serialize;

use crate::ExpError;
use crate::config::SampleConfig;

/// One benchmark run's figures.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Elements.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// rayon threads.
    pub threads: usize,
    /// Packing and bonding, s.
    pub build_s: f64,
    /// Static tensile test with CG (assembly + solve), s.
    pub static_cg_s: f64,
    /// Its CG iterations.
    pub cg_iterations: usize,
    /// Static tensile test with sparse Cholesky, s (if asked for).
    pub static_cholesky_s: Option<f64>,
    /// Explicit steps run.
    pub explicit_steps: u64,
    /// Explicit bond-updates per second (elastic-only scene).
    pub explicit_bond_updates_per_s: f64,
    /// The instructions the bond kernel ran on (`X86V4` = AVX-512, `X86V3` = AVX2,
    /// `Generic`): the same numbers on each, at different speeds.
    pub kernel_isa: String,
    /// E_M of the static test, GPa (a sanity value).
    pub young_modulus_gpa: f64,
}

/// The sample `dem bench` times (and the speed examples and peer runs use): an
/// `elements`-element random packing in a cube, bonded to cn 6.5, one phase (E_μ 600 GPa,
/// r_μ 0.5); the packing and its model.
pub fn bench_sample(elements: usize) -> Result<(Sample, BondedModel), ExpError> {
    let cfg = SampleConfig {
        elements,
        coordination: Some(6.5),
        ..Default::default()
    };
    let mut sample = crate::samples::pack(&cfg, 0)?;
    crate::samples::bond(&mut sample, 6.5, cfg.seed)?;
    let m = BeamMaterial::elastic(600e9, 0.5);
    let model = BondedModel::from_sample(&sample, &[m], InterfaceRule::Series)?;
    Ok((sample, model))
}

/// Builds an `elements`-element cube at cn 6.5 and times the stages.
pub fn bench(
    elements: usize,
    cholesky: bool,
    explicit_steps: u64,
) -> Result<BenchReport, ExpError> {
    let t = Instant::now();
    let (sample, model) = bench_sample(elements)?;
    let build_s = t.elapsed().as_secs_f64();
    let faces = face_sets(&sample);
    let t = Instant::now();
    let r = TensileTest::default().run(&model, &faces)?;
    let static_cg_s = t.elapsed().as_secs_f64();
    let static_cholesky_s = if cholesky {
        let t = Instant::now();
        TensileTest {
            solver: LinearSolver::Cholesky,
            ..Default::default()
        }
        .run(&model, &faces)?;
        Some(t.elapsed().as_secs_f64())
    } else {
        None
    };
    let density = vec![2500.0; model.len()];
    let mut sim = ExplicitSim::new(&model, &density, ExplicitParams::default())?;
    let run = sim.run_steps(explicit_steps)?;
    Ok(BenchReport {
        elements: sample.len(),
        bonds: sample.bonds.len(),
        threads: rayon::current_num_threads(),
        build_s,
        static_cg_s,
        cg_iterations: r.solve.iterations,
        static_cholesky_s,
        explicit_steps,
        explicit_bond_updates_per_s: run.bond_updates_per_second,
        kernel_isa: format!("{:?}", dem_beam::KernelIsa::detect()),
        young_modulus_gpa: r.young_modulus / 1e9,
    })
}
