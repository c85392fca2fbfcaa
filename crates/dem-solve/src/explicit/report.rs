//! What an explicit simulation reports: runs, the energy account, broken bonds.

/// What a run did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunReport {
    /// Steps done in this run.
    pub steps: u64,
    /// Simulated time at the end, s.
    pub time: f64,
    /// Kinetic energy over the largest elastic energy seen (last check).
    pub kinetic_ratio: f64,
    /// √Σ_free(|F_i|² + |T_i|²/R_i²) of the unbalanced loads over the same norm of the
    /// internal loads (incident bond and contact forces), the latter at its largest over the
    /// run, and never below the loads of every bond strained by 1e-8 (a stress-free state
    /// reaches equilibrium instead of comparing round-off with round-off) (last check).
    pub force_ratio: f64,
    /// Bonds broken during the run.
    pub broken: usize,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// Live bond loads computed per wall second.
    pub bond_updates_per_second: f64,
}

/// Energy account, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energies {
    /// Translational kinetic energy.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy.
    pub kinetic_rotational: f64,
    /// Elastic energy of the live bonds.
    pub bonds: f64,
    /// Elastic energy of the contacts.
    pub contacts: f64,
    /// Dissipated by damping.
    pub dissipated: f64,
    /// Released by breakage (bond energies when removed).
    pub released: f64,
    /// Work of the prescribed DOFs.
    pub external_work: f64,
    /// Work of the temperature change on the bonds.
    pub thermal_work: f64,
    /// Mechanical energy at the start of the account.
    pub initial: f64,
}

impl Energies {
    /// The nine terms in field order (kinetic translational and rotational, bonds,
    /// contacts, dissipated, released, external work, thermal work, initial): the one list
    /// a checkpoint or a fingerprint writes.
    pub fn to_array(&self) -> [f64; 9] {
        [
            self.kinetic_translational,
            self.kinetic_rotational,
            self.bonds,
            self.contacts,
            self.dissipated,
            self.released,
            self.external_work,
            self.thermal_work,
            self.initial,
        ]
    }

    /// The account of [`Energies::to_array`]'s nine terms.
    pub fn from_array(v: [f64; 9]) -> Self {
        let [
            kinetic_translational,
            kinetic_rotational,
            bonds,
            contacts,
            dissipated,
            released,
            external_work,
            thermal_work,
            initial,
        ] = v;
        Self {
            kinetic_translational,
            kinetic_rotational,
            bonds,
            contacts,
            dissipated,
            released,
            external_work,
            thermal_work,
            initial,
        }
    }

    /// Kinetic + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational + self.kinetic_rotational + self.bonds + self.contacts
    }

    /// (E_k + U + D + B) − (E_0 + W_ext + W_th), J.
    pub fn balance_error(&self) -> f64 {
        self.mechanical() + self.dissipated + self.released
            - (self.initial + self.external_work + self.thermal_work)
    }

    /// The balance error over the largest term of the account.
    pub fn relative_balance_error(&self) -> f64 {
        let scale = [
            self.mechanical(),
            self.dissipated,
            self.released,
            self.initial,
            self.external_work.abs(),
            self.thermal_work.abs(),
        ]
        .into_iter()
        .fold(0.0, f64::max);
        if scale > 0.0 {
            self.balance_error().abs() / scale
        } else {
            0.0
        }
    }
}

/// One broken bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrokenBond {
    /// Bond index.
    pub bond: u32,
    /// Step at which it broke.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Temperature change from the reference, K.
    pub delta_t: f64,
    /// Applied strain from the strain gauge, if one is set.
    pub strain: Option<f64>,
    /// Failure ratio when it broke (> 1; 1 for bonds removed by hand).
    pub ratio: f64,
    /// Its elastic energy, J (counted as released).
    pub energy: f64,
}
