//! The sequentially linear cooling of a free periodic cell: the cell strain follows the
//! damage so that the macro stress stays zero.

use super::*;

/// What a sequentially linear cooling of a free periodic cell did.
#[derive(Clone, Debug)]
pub struct PeriodicCooling {
    /// Damage and cost, as for a box ([`crate::cool_sequentially`]).
    pub damage: crate::CoolingResult,
    /// The macro strain of the free cell at the end of the schedule (its thermal strain,
    /// including the mean dilation α_ref·ΔT).
    pub final_strain: Tensor3,
    /// Largest |macro stress| left at any event after its correction, relative to the
    /// clamped cell's thermal stress: how free the cell was.
    pub worst_macro_stress: f64,
}

impl PeriodicTest {
    /// Cools (or heats) a free periodic cell (zero macro stress) by `params.delta_t`,
    /// breaking bonds sequentially linearly, as [`crate::cool_sequentially`] does a box.
    ///
    /// The cell strain is an unknown too. For a fixed set of bonds the free response to the
    /// unit load is u(E) with E = −C⁻¹σ_T; as bonds break, C softens and E must follow. Each
    /// event solves for the fluctuations at the current E, measures the macro stress σ it
    /// leaves, and corrects E ← E − C₀⁻¹σ with the intact stiffness C₀ (the damaged C is
    /// softer, so the iteration contracts) until |σ| ≤ 1e-4 of the clamped thermal stress;
    /// one break changes σ little, so one solve per event is the rule. Failure loads are
    /// then read at that (u, E). Components that stop wrapping the cell (fragments) are
    /// held as free bodies, by one element's six DOFs: they carry no macro load.
    ///
    /// Every event is solved to `params.cg.tolerance` (the loose cascade steps of the box
    /// solver are not used here), with block-Jacobi CG.
    ///
    /// # Errors
    /// As [`crate::cool_sequentially`], and as [`PeriodicTest::stiffness`].
    pub fn cool_sequentially(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched(model, params, None, None)
    }

    /// [`PeriodicTest::cool_sequentially`], showing `observer` the states it asks for after
    /// each event and at the end ([`crate::observe`]).
    pub fn cool_sequentially_observed(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        observer: &mut dyn crate::EventObserver,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched(model, params, Some(observer), None)
    }

    /// [`PeriodicTest::cool_sequentially`], writing checkpoints on `checkpoints`' schedule
    /// and going on from its `resume` checkpoint, to the bits of the run in one go (as
    /// [`crate::cool_sequentially_with`] does a box). A checkpoint holds, beside the damage
    /// and the warm start, the cell's macro strain at the unit load and the worst macro
    /// stress left so far.
    ///
    /// # Errors
    /// As [`PeriodicTest::cool_sequentially`], and [`SolveError::Checkpoint`] for a
    /// checkpoint that is not whole or not of this cooling (a box's included).
    pub fn cool_sequentially_with(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        checkpoints: Option<crate::SequentialCheckpointing>,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched(model, params, None, checkpoints)
    }

    /// [`PeriodicTest::cool_sequentially`] with an observer and checkpoints, either or both.
    ///
    /// # Errors
    /// As [`PeriodicTest::cool_sequentially_with`].
    pub fn cool_sequentially_observed_with(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        observer: Option<&mut dyn crate::EventObserver>,
        checkpoints: Option<crate::SequentialCheckpointing>,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched(model, params, observer, checkpoints)
    }

    /// [`PeriodicTest::cool_sequentially`] from `start` (a damaged cell at a temperature
    /// change, [`crate::sequential::SequentialStart`]) to `params.delta_t`, which may be 0
    /// here, with an observer and checkpoints, either or both. The cell's macro strain
    /// starts from the damaged cell's free response.
    ///
    /// # Errors
    /// As [`PeriodicTest::cool_sequentially_with`], and [`SolveError::LengthMismatch`]
    /// when `start` is not of the model's bonds.
    pub fn cool_sequentially_from(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        start: &crate::sequential::SequentialStart,
        observer: Option<&mut dyn crate::EventObserver>,
        checkpoints: Option<crate::SequentialCheckpointing>,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched_from(model, params, observer, checkpoints, Some(start))
    }

    fn cool_watched(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        observer: Option<&mut dyn crate::EventObserver>,
        checkpoints: Option<crate::SequentialCheckpointing>,
    ) -> Result<PeriodicCooling, SolveError> {
        self.cool_watched_from(model, params, observer, checkpoints, None)
    }

    fn cool_watched_from(
        &self,
        model: &PeriodicModel,
        params: &crate::CoolingParams,
        mut observer: Option<&mut dyn crate::EventObserver>,
        mut checkpoints: Option<crate::SequentialCheckpointing>,
        start: Option<&crate::sequential::SequentialStart>,
    ) -> Result<PeriodicCooling, SolveError> {
        let mut state = crate::sequential::Breaking::starting(model.ends.len(), params, start)?;
        let sign = state.sign();
        let target = state.target();
        let mut shifted = model.clone();
        let alpha_ref = crate::sequential::shift_thermal_expansion(&mut shifted.beams);
        let model = &shifted;
        let n = model.len();
        let nb = model.ends.len();
        // The intact cell: C₀ and the free strain at the unit load.
        let free = self.free_thermal_response(model, None, sign)?;
        let c0 = free.stiffness.stiffness;
        let mut strain = match start {
            None => free.strain,
            Some(s) => {
                self.free_thermal_response(model, Some(&s.active), sign)?
                    .strain
            }
        };
        let stress_scale = free
            .clamped_stress
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);

        let stiffness: Vec<[[f64; 12]; 12]> = (0..nb)
            .into_par_iter()
            .map(|b| model.reference_stiffness(b))
            .collect();
        let base: Vec<dem_beam::BondLoad> = (0..nb)
            .into_par_iter()
            .map(|b| model.beams[b].load(model.reference_poses(b), sign))
            .collect();
        let thermal: Vec<[f64; 12]> = base.iter().map(generalised).collect();
        let axis: Vec<DVec3> = (0..nb).map(|b| model.bond_vector(b).normalize()).collect();
        let mut matrix = BlockMatrix::zeros(BlockPattern::new(n, &model.ends));
        for (b, k) in stiffness.iter().enumerate() {
            matrix.add_pair(b, k);
        }
        for b in state.start_broken(start) {
            let mut minus = stiffness[b];
            minus.iter_mut().flatten().for_each(|v| *v = -*v);
            matrix.add_pair(b, &minus);
        }
        let mut u = vec![0.0; 6 * n];
        let mut worst_macro_stress = 0.0f64;
        let cg_params = CgParams {
            preconditioner: cg::Preconditioning::BlockJacobi,
            ..params.cg
        };
        // Displacements (fluctuation and affine part E·x) and rotations at |ΔT| = λ.
        let response = |u: &[f64], strain: &Tensor3, lambda: f64| {
            let e = glam::DMat3::from_cols_array_2d(strain).transpose() * lambda;
            let (d, r) = (0..n)
                .map(|k| {
                    let at =
                        |c: usize| DVec3::new(u[6 * k + c], u[6 * k + c + 1], u[6 * k + c + 2]);
                    (at(0) * lambda + e * model.positions[k], at(3) * lambda)
                })
                .unzip();
            (d, r, Some(e))
        };
        // A cell's checkpoint is told from a box's by what its parameters are hashed with.
        let hash = crate::sequential::start_hash(params, start);
        let hash = || crate::explicit::checkpoint::debug_hash(&("periodic cell", hash));
        let mut last_checkpoint = (0, std::time::Instant::now());
        if let Some(bytes) = checkpoints.as_mut().and_then(|c| c.resume.take()) {
            state.restore(&bytes, hash(), &mut u, |r| {
                for row in &mut strain {
                    for v in row {
                        *v = r.f64()?;
                    }
                }
                worst_macro_stress = r.f64()?;
                Ok(())
            })?;
            if u.len() != 6 * n {
                return Err(SolveError::Checkpoint(
                    crate::explicit::CheckpointProblem::Mismatch {
                        what: "element count",
                    },
                ));
            }
            for b in state.broken_bonds() {
                let mut minus = stiffness[b];
                minus.iter_mut().flatten().for_each(|v| *v = -*v);
                matrix.add_pair(b, &minus);
            }
            last_checkpoint.0 = state.solves;
        }
        loop {
            state.observe(&mut observer, None, |l| response(&u, &strain, l))?;
            // The one checkpoint spot: between two events.
            if let Some(c) = checkpoints.as_mut()
                && state.checkpoint_due(c, &last_checkpoint)
            {
                let bytes = state.checkpoint(hash(), &u, false, 0, |w| {
                    strain.iter().flatten().for_each(|&v| w.f64(v));
                    w.f64(worst_macro_stress);
                });
                (c.sink)(&bytes)?;
                last_checkpoint = (state.solves, std::time::Instant::now());
            }
            let fixed = periodic_supports(model, &state.active);
            let jacobi = cg::BlockJacobi::new(&matrix, &fixed)?;
            let mut corrections = 0;
            loop {
                let f = fluctuation_load(model, &state.active, &stiffness, &strain, &thermal);
                for (x, &fx) in u.iter_mut().zip(&fixed) {
                    if fx {
                        *x = 0.0;
                    }
                }
                let report = cg::solve_with(&matrix, &fixed, &f, &mut u, &cg_params, &jacobi)?;
                state.iterations += report.iterations;
                let sigma = macro_stress(model, &state.active, &stiffness, &u, &strain, &thermal);
                let sigma = symmetrised(&sigma);
                let size = sigma.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
                if size <= 1e-4 * stress_scale || corrections >= 20 {
                    worst_macro_stress = worst_macro_stress.max(size / stress_scale);
                    break;
                }
                let rhs: [f64; 6] = VOIGT.map(|(a, b)| -sigma[a][b]);
                let de =
                    solve6(&c0, &rhs).ok_or(SolveError::NotPositiveDefinite { iteration: 0 })?;
                for (k, &(a, b)) in VOIGT.iter().enumerate() {
                    let v = if a == b { de[k] } else { 0.5 * de[k] };
                    strain[a][b] += v;
                    if a != b {
                        strain[b][a] += v;
                    }
                }
                corrections += 1;
            }
            state.solves += 1;
            let failure_at: Vec<f64> = (0..nb)
                .into_par_iter()
                .map(|b| {
                    if !state.active[b] {
                        return f64::INFINITY;
                    }
                    let q = bond_displacement(model, b, &u, &strain);
                    let load = crate::sequential::bond_load_from(
                        &base[b],
                        &stiffness[b],
                        &q,
                        axis[b],
                        model.beams[b].reference_length(),
                    );
                    let ratio = model.beams[b].failure_ratio(&load, params.criterion);
                    if ratio > 0.0 {
                        1.0 / ratio
                    } else {
                        f64::INFINITY
                    }
                })
                .collect();
            if let Some(damage) =
                state.next_event(&failure_at, params, &stiffness, &mut matrix, 0)?
            {
                state.observe(&mut observer, Some(&damage), |l| response(&u, &strain, l))?;
                let mut final_strain = strain;
                for (a, row) in final_strain.iter_mut().enumerate() {
                    for v in row.iter_mut() {
                        *v *= target;
                    }
                    row[a] += alpha_ref * sign * target;
                }
                return Ok(PeriodicCooling {
                    damage,
                    final_strain,
                    worst_macro_stress,
                });
            }
        }
    }
}
