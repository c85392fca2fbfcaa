//! The linear system of a periodic cell: assembly of the fluctuation problem for a set of
//! live bonds, its solves for a macro strain and a temperature change, and the bond
//! kinematics and macro stress they are made of.

use super::*;

impl<'a> System<'a> {
    pub(super) fn new(
        model: &'a PeriodicModel,
        active: Option<&[bool]>,
        test: &PeriodicTest,
    ) -> Result<Self, SolveError> {
        let n = model.len();
        let nb = model.ends.len();
        if let Some(a) = active
            && a.len() != nb
        {
            return Err(SolveError::InvalidModel(crate::ModelDefect::Count {
                what: "bond flags",
                got: a.len(),
                per: "bonds",
                expected: nb,
            }));
        }
        let given: Vec<bool> = (0..nb).map(|b| active.is_none_or(|a| a[b])).collect();
        let (component, count) = bond_components(n, &model.ends, Some(&given));
        let wraps = wrapping(model, &given, &component, count);
        if !wraps.iter().any(|&w| w) {
            return Err(SolveError::NoLoadPath);
        }
        let kept = |e: u32| wraps[component[e as usize] as usize];
        let active: Vec<bool> = (0..nb)
            .map(|b| given[b] && kept(model.ends[b][0]))
            .collect();
        let excluded_elements = (0..n as u32).filter(|&e| !kept(e)).count();
        let excluded_components = wraps.iter().filter(|&&w| !w).count();

        // Held: every DOF of an excluded element; the translation of the first element of
        // each kept component (its rigid translation).
        let mut fixed = vec![false; 6 * n];
        let mut anchored = vec![false; count];
        for e in 0..n {
            let c = component[e] as usize;
            if !wraps[c] {
                fixed[6 * e..6 * e + 6].fill(true);
            } else if !anchored[c] {
                anchored[c] = true;
                fixed[6 * e..6 * e + 3].fill(true);
            }
        }

        let mut stiffness = vec![[[0.0; 12]; 12]; nb];
        stiffness
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, ch)| {
                for (k, kb) in ch.iter_mut().enumerate() {
                    let b = c * CHUNK + k;
                    if active[b] {
                        *kb = model.reference_stiffness(b);
                    }
                }
            });
        let mut matrix = BlockMatrix::zeros(BlockPattern::new(n, &model.ends));
        for (b, kb) in stiffness.iter().enumerate() {
            if active[b] {
                matrix.add_pair(b, kb);
            }
        }
        let factor = match test.solver {
            LinearSolver::Cholesky => Factor::Cholesky(Cholesky::new(&matrix, &fixed)?),
            LinearSolver::ConjugateGradient => Factor::Cg(
                test.cg,
                test.cg
                    .preconditioner
                    .build(&matrix, &fixed, &model.positions)?,
            ),
        };
        Ok(Self {
            model,
            active,
            stiffness,
            matrix,
            fixed,
            factor,
            excluded_elements,
            excluded_components,
        })
    }

    pub(super) fn solve_case(
        &self,
        strain: &Tensor3,
        delta_t: f64,
    ) -> Result<PeriodicResponse, SolveError> {
        let model = self.model;
        let n = model.len();
        let thermal = thermal_forces(model, &self.active, delta_t);
        let f = fluctuation_load(model, &self.active, &self.stiffness, strain, &thermal);
        let mut u = vec![0.0; 6 * n];
        let solve = match &self.factor {
            Factor::Cholesky(ch) => {
                ch.solve(&self.matrix, &f, &mut u);
                CgReport {
                    iterations: 0,
                    relative_residual: cg::relative_residual(&self.matrix, &self.fixed, &f, &u),
                }
            }
            Factor::Cg(params, precond) => cg::solve_with(
                &self.matrix,
                &self.fixed,
                &f,
                &mut u,
                params,
                precond.as_ref(),
            )?,
        };

        let sigma = macro_stress(model, &self.active, &self.stiffness, &u, strain, &thermal);
        let (mut scale, mut skew) = (0.0f64, 0.0f64);
        for a in 0..3 {
            for b in 0..3 {
                scale = scale.max(sigma[a][b].abs());
                skew = skew.max((sigma[a][b] - sigma[b][a]).abs());
            }
        }
        Ok(PeriodicResponse {
            strain: *strain,
            delta_t,
            stress: symmetrised(&sigma),
            stress_asymmetry: if scale > 0.0 { skew / scale } else { 0.0 },
            fluctuation: (0..n)
                .map(|e| DVec3::new(u[6 * e], u[6 * e + 1], u[6 * e + 2]))
                .collect(),
            rotation: (0..n)
                .map(|e| DVec3::new(u[6 * e + 3], u[6 * e + 4], u[6 * e + 5]))
                .collect(),
            solve,
        })
    }

    pub(super) fn stiffness(&self, start: Instant) -> Result<PeriodicStiffness, SolveError> {
        let mut c = [[0.0; 6]; 6];
        let mut solves = Vec::with_capacity(6);
        let mut stress_asymmetry = 0.0f64;
        for (k, &(a, b)) in VOIGT.iter().enumerate() {
            // Unit engineering strain e_k: tensor shear components are ½.
            let mut e = [[0.0; 3]; 3];
            let v = if a == b { 1.0 } else { 0.5 };
            e[a][b] = v;
            e[b][a] = v;
            let r = self.solve_case(&e, 0.0)?;
            for (row, &(p, q)) in VOIGT.iter().enumerate() {
                c[row][k] = r.stress[p][q];
            }
            stress_asymmetry = stress_asymmetry.max(r.stress_asymmetry);
            solves.push(r.solve);
        }
        let (mut scale, mut skew) = (0.0f64, 0.0f64);
        for a in 0..6 {
            for b in 0..6 {
                scale = scale.max(c[a][b].abs());
                skew = skew.max((c[a][b] - c[b][a]).abs());
            }
        }
        Ok(PeriodicStiffness {
            stiffness: c,
            isotropic: isotropic_projection(&c),
            anisotropy: anisotropy(&c),
            major_asymmetry: if scale > 0.0 { skew / scale } else { 0.0 },
            directional: directional_moduli(&c)
                .ok_or(SolveError::NotPositiveDefinite { iteration: 0 })?,
            stress_asymmetry,
            solves,
            excluded_elements: self.excluded_elements,
            excluded_components: self.excluded_components,
            wall_seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// The generalised forces g_b(ΔT) of every active bond at its reference poses (zero for
/// the others); empty at ΔT = 0, where they all vanish.
pub(super) fn thermal_forces(
    model: &PeriodicModel,
    active: &[bool],
    delta_t: f64,
) -> Vec<[f64; 12]> {
    if delta_t == 0.0 {
        return vec![];
    }
    (0..model.ends.len())
        .into_par_iter()
        .map(|b| match active[b] {
            true => generalised(&model.beams[b].load(model.reference_poses(b), delta_t)),
            false => [0.0; 12],
        })
        .collect()
}

/// E·d_b: how far the macro strain `e` moves bond b's far end relative to its near one.
pub(super) fn affine(model: &PeriodicModel, b: usize, e: &Tensor3) -> DVec3 {
    let d = model.bond_vector(b);
    DVec3::new(
        e[0][0] * d.x + e[0][1] * d.y + e[0][2] * d.z,
        e[1][0] * d.x + e[1][1] * d.y + e[1][2] * d.z,
        e[2][0] * d.x + e[2][1] * d.y + e[2][2] * d.z,
    )
}

/// The generalised displacement q_b = (ũ_i, ω_i, ũ_j + E·d_b, ω_j) of bond b.
pub(super) fn bond_displacement(
    model: &PeriodicModel,
    b: usize,
    u: &[f64],
    e: &Tensor3,
) -> [f64; 12] {
    let [i, j] = model.ends[b];
    let mut q = [0.0; 12];
    q[..6].copy_from_slice(&u[6 * i as usize..6 * i as usize + 6]);
    q[6..].copy_from_slice(&u[6 * j as usize..6 * j as usize + 6]);
    let a = affine(model, b, e);
    q[6] += a.x;
    q[7] += a.y;
    q[8] += a.z;
    q
}

/// The right-hand side Σ_b P_bᵀ [g_b(ΔT) − K_b (0, 0, E·d_b, 0)] of the fluctuation problem
/// over the active bonds, in bond order (`thermal` as [`thermal_forces`] gives it).
pub(super) fn fluctuation_load(
    model: &PeriodicModel,
    active: &[bool],
    stiffness: &[[[f64; 12]; 12]],
    strain: &Tensor3,
    thermal: &[[f64; 12]],
) -> Vec<f64> {
    let mut f = vec![0.0; 6 * model.len()];
    for b in (0..model.ends.len()).filter(|&b| active[b]) {
        let kb = &stiffness[b];
        let a = affine(model, b, strain);
        let mut g = thermal.get(b).copied().unwrap_or([0.0; 12]);
        for (r, gr) in g.iter_mut().enumerate() {
            *gr -= kb[r][6] * a.x + kb[r][7] * a.y + kb[r][8] * a.z;
        }
        let [i, j] = model.ends[b];
        for r in 0..6 {
            f[6 * i as usize + r] += g[r];
            f[6 * j as usize + r] += g[6 + r];
        }
    }
    f
}

/// The volume-averaged stress σ = (1/V) Σ_b F₁,b ⊗ d_b, F_b = g_b(ΔT) − K_b q_b, of the
/// fluctuations `u` under the macro strain `strain` (not symmetrised).
pub(super) fn macro_stress(
    model: &PeriodicModel,
    active: &[bool],
    stiffness: &[[[f64; 12]; 12]],
    u: &[f64],
    strain: &Tensor3,
    thermal: &[[f64; 12]],
) -> Tensor3 {
    let mut sigma = [[0.0; 3]; 3];
    for b in (0..model.ends.len()).filter(|&b| active[b]) {
        let kb = &stiffness[b];
        let q = bond_displacement(model, b, u, strain);
        let g = thermal.get(b).copied().unwrap_or([0.0; 12]);
        let d = model.bond_vector(b).to_array();
        for k in 0..3 {
            let f1 = g[k] - (0..12).map(|c| kb[k][c] * q[c]).sum::<f64>();
            for l in 0..3 {
                sigma[k][l] += f1 * d[l];
            }
        }
    }
    let v = model.volume();
    for row in &mut sigma {
        for x in row {
            *x /= v;
        }
    }
    sigma
}

/// A bond load's generalised forces (F₁, T₁, F₂, T₂) as one 12-vector.
pub(super) fn generalised(l: &dem_beam::BondLoad) -> [f64; 12] {
    let mut g = [0.0; 12];
    for c in 0..3 {
        g[c] = l.force[0][c];
        g[3 + c] = l.torque[0][c];
        g[6 + c] = l.force[1][c];
        g[9 + c] = l.torque[1][c];
    }
    g
}

/// Supports of a free periodic cell with the bonds `active`: the translation of one element
/// per component that wraps the cell (its rigid translation), all six DOFs of one element
/// per component that does not (a free body, which a uniform rotation also moves rigidly).
pub(super) fn periodic_supports(model: &PeriodicModel, active: &[bool]) -> Vec<bool> {
    let n = model.len();
    let (component, count) = bond_components(n, &model.ends, Some(active));
    let wraps = wrapping(model, active, &component, count);
    crate::model::hold_first_of_each(&component, count, |c| if wraps[c] { 3 } else { 6 })
}
