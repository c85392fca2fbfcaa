//! The explicit thermo-mechanical solver: dynamics of a bonded sample under prescribed
//! motions and a uniform temperature history, with brittle bond failure and post-failure
//! contacts.
//!
//! # Scheme
//!
//! - Translation: velocity Verlet (half kick, drift, forces, half kick).
//! - Rotation: world-frame spins ω, orientation by the exponential map on unit quaternions,
//!   `q ← normalise(exp(ω dt) q)`; spheres have the isotropic inertia I = 2/5 m R², so there is
//!   no gyroscopic term and the half kicks are the same as for translation.
//!   The rotation update runs in SIMD lanes over each chunk of elements
//!   ([`dem_beam::KernelIsa::rotate_poses`], the scalar code's bits).
//! - Mass m = s·ρ·4/3 π R³ from per-element densities ρ (kg/m³) and a mass-scaling factor s
//!   (quasi-static runs: s only changes the time scale, not the equilibrium).
//! - Velocity-dependent damping is evaluated with the mid-step velocity v_{n+1/2}.
//!
//! # Time step
//!
//! [`critical_time_step`] bounds the largest eigenvalue of M^{-1/2} K M^{-1/2} (K the tangent
//! stiffness of all bonds in the reference state, translations *and* rotations) by Gershgorin
//! row sums of each bond's 12×12 stiffness, |k_rc|/√(M_r M_c), accumulated per element DOF:
//! ω_max ≤ √(max row sum), and dt = safety · 2/ω_max. Velocity Verlet is stable for
//! ω_max dt < 2. Velocity Verlet with the exact isotropic free rotation is a symplectic
//! splitting: the energy error does not drift but oscillates, with an amplitude ∝ (ω dt)².
//! Measured on a jittered 5³ cluster (r_m 0.5, smooth breathing + bending initial velocity,
//! 5e4 steps): worst relative energy error 5.8e-3, 2.0e-3, 8.7e-4, 2.2e-4 at safety 0.5, 0.3,
//! 0.2, 0.1; on the coarser 4³ cluster of the `energy_is_conserved_without_damping` test
//! (1e5 steps) 1.7e-3 at 0.15 and 7.6e-4 at 0.1. The default
//! [`DEFAULT_TIME_STEP_SAFETY`] = 0.1 (GranOO's customary ratio) is the largest of these
//! that keeps a free vibration within 1e-3, and leaves room for the stiffening by contacts
//! and pre-stress. Quasi-static runs, where only the equilibrium matters, can use 0.5
//! (stable with margin: the Gershgorin bound over-estimates ω_max), 5× fewer steps.
//!
//! Contacts add stiffness the reference bonds did not have: under [`TimeStep::Auto`] each
//! contact-list refresh adds the contacts' Gershgorin rows to the bonds' and lowers the step
//! if needed ([`ExplicitSim::time_step_reductions`] counts it).
//!
//! # Stages a step runs
//!
//! Only what the scene uses: kick/drift, temperature (only with a schedule), the bond pass
//! (forces, plus failure ratios only when failure is on, plus thermal work only while the
//! temperature changes), breakage (only when failure is on), contacts (only once a bond has
//! broken), gather and kick. Each parallel pass works on fixed chunks and writes per-chunk
//! partial sums that are added in chunk order, so results do not depend on the number of
//! threads. A step that breaks no bond allocates nothing; only the contact list (a refresh
//! after an element has moved half the search margin) does. A step that breaks bonds also
//! grows the damage log, lists the broken pairs and sums their elements again, with buffers
//! the size of the breaks.
//!
//! The bond pass evaluates the force law (and the failure ratios) 16 bonds at a time with
//! dem-beam's block kernel ([`dem_beam::BondArrays`]), on one AVX-512 or AVX2 register of
//! eight or four bonds where the machine has it (chosen at run time: the same bits on every
//! instruction set); it is tested against [`dem_beam::BeamBond::load`] to round-off. It runs
//! on one thread, adding each bond's loads straight into its two elements' sums in bond
//! order, or on more ([`Par`]) split into ranges of bonds, a few per thread, whose loads go
//! into each range's window of elements, the loads on an earlier window's elements added after
//! the join in the same order (module `split`); both give the same bits (tested on one to four
//! threads). A step that breaks bonds sums its broken bonds' elements again from the live
//! bonds (and in a cell the virial of their chunks), as a pass over all bonds would. A pass
//! that writes per-bond slots, which a gather sums per element in that same order, serves
//! the measured and softening steps that break bonds, the element stresses and the report
//! of a non-finite load. A measured step (every
//! `check_interval`) takes the bonds' elastic energy from the same pass. Inside a run
//! (`run_steps`, the run loops), a step in a box without contacts also finishes each
//! element in the bond pass itself: an element's sums are complete once the pass is past its
//! last bond (a count per block of bonds, made once); its gather and the next step's kick and
//! drift then run while its data are in cache, into double buffers that replace the state
//! only if no bond went over its strength (such a step breaks bonds and starts its gather
//! over, as without it). The same operations in the same order: `run_steps` gives the bits of
//! as many `advance` calls (tested). The elastic pass streams 80 bytes per bond for bonds
//! made at the identity orientation (ends, one body-frame direction, the torsion reference
//! being derived from it, five stiffnesses and the rest length); the failure test 40 more for
//! a bond inside one phase.
//!
//! Inside, the bonds run by their larger end, then their smaller: the pass then streams the
//! larger ends' poses and sums in order and finds the smaller ends' behind them, still in
//! cache, where the model's order (by first end) sends the second ends ahead of the pass into
//! memory not yet read. The API speaks the model's bond indices (`alive`, `ends`,
//! `broken_bonds`, `break_bonds`, the errors). A broken bond stays in the bond pass with zero
//! stiffnesses ([`dem_beam::BondArrays::cut`]): its zero loads leave the sums as they were,
//! and the pass tests no bond for being alive.
//!
//! [`ExplicitSim::enable_counters`] times each stage of the real step ([`Counters`]);
//! `cargo run --release -p dem-exp --example explicit_speed` prints them per bond update, and
//! `docs/performance.md` holds the measured speeds with their hosts.
//!
//! # Code map
//!
//! The state is a set of components, each owning its arrays (`state` and the modules that
//! own the rest), so that each stage borrows the parts it reads and writes:
//!
//! | module | what it holds |
//! |---|---|
//! | `params` | [`ExplicitParams`] and the scene's parameters, with their `validate` |
//! | `report` | [`RunReport`], [`Energies`], [`BrokenBond`] |
//! | `state` | the components: elements, bonds (pass order and index maps), pass sums, boundaries, temperature, clock, scratch |
//! | `sim` | [`ExplicitSim`]: building it from a model, what it reports, setting up a scene |
//! | `step` | the run loops, one step, the force evaluation's stages |
//! | `bond_pass` | the two bond-pass variants and what a pass sums |
//! | `sweep` | the serial pass's update of the elements it completes |
//! | `gather` | the gather, damping and second half kick; what follows from the partial sums |
//! | `update` | one element's damping, kicks and drift (one code for the three passes above) |
//! | `failure` | breaking the bonds over their strength; the damage record |
//! | `contacts` | post-failure contacts (their grid in `contact`) |
//! | `energy` | the energy account and the stability check |
//! | `cell` | the deformable periodic cell and its servo |
//! | `counters` | the stage timers |
//! | `timestep`, `tensile` | the Gershgorin time step; the explicit tensile test |

//! # Periodic cells
//!
//! [`ExplicitSim::periodic`] runs a [`crate::PeriodicModel`]: bond b joins element i to the
//! image of element j shifted by s_b cells, at the world offset F·(s_b∘L₀), with F = I + E the
//! cell's map (E the macro strain, symmetric). The block kernel adds that offset to the second
//! end's position, contacts are searched with the nearest image across the faces, and the
//! macro (virial) stress σ = (1/V) Σ F₁ ⊗ d over bonds and contacts is summed in the bond
//! pass, in fixed chunks. A change of shape F → F′ carries every position along,
//! x ← F′F⁻¹x (the velocities stay fluctuation velocities), and does the work V σ:(F′F⁻¹ − I),
//! counted as external work. [`CellControl::Held`] keeps F; [`CellControl::FreeStress`]
//! (the default) keeps σ ≈ 0 by the servo, each step
//! ΔE = ᾱ ΔT_step I − (gain/M) σ: ᾱ the expansion coefficient of the affine network
//! (Σ w_b α_b / Σ w_b, w_b = k_n,b |d_b|², α_b the bond's length-weighted CTE; exact for one
//! phase), M = (1/V₀) Σ k_n,b |d_b|²/5 the affine axial-network modulus. See
//! [`DEFAULT_CELL_GAIN`] for the lag it leaves.
//!
//! # Post-failure contact
//!
//! Once a bond has broken, elements within `R_i + R_j + margin` that are not joined by a
//! live bond (crack faces, and any other unbonded neighbours found by a small cell search)
//! interact through a frictionless, normal-only penalty contact
//! f = k_c · max(0, d₀ − d) along the centre line. A contact is born unloaded:
//! d₀ = min(R_i + R_j, d at its first listing), kept while the pair stays listed, so pairs
//! that overlapped in the packing, or were brought closer by thermal shrinkage, are not
//! pushed apart when a neighbouring bond breaks (an injection of energy otherwise). The rest
//! distance follows the temperature as the elements do, d₀(ΔT) = d₀(0)(1 + ᾱ ΔT) with ᾱ the
//! radius-weighted CTE of the pair (each element's from its bonds' segments): crack faces
//! shrink with their elements, so a uniform cooling loads no contact; contacts with a fixed
//! rest distance would resist the shrinkage and break more bonds than the sequentially linear
//! cooling does (`docs/model.md`). The contacts' share of the thermal work is counted like
//! the bonds'. k_c is
//! the axial stiffness k_n of the broken bond for a broken pair, and otherwise the mean of
//! the two elements' mean bond k_n (the stiffness of a bond in those elements' materials),
//! times [`ContactParams::stiffness_scale`].
//!
//! The list is made from the cell search at the first break and whenever an element has
//! moved half the margin since the last search; between searches, the pairs of the bonds a
//! step breaks are merged into it, each as a search would list it, and whatever its
//! distance (the motion test that lets a search leave out pairs beyond reach counts from
//! that search, not from the break). A cooling that cracks breaks bonds in most of its
//! steps: one search per such step was most of its run time.
//!
//! # Energies
//!
//! Kinetic (translational + rotational), elastic (bonds + contacts), dissipated by damping
//! (−Σ F_d·v_{n+1} dt, exact for the velocity-Verlet impulse), released by breakage (the
//! bond's energy when removed), external work of the prescribed DOFs (trapezoidal
//! ∫R·du, with R the force the constraint supplies) and thermal work (the change of bond
//! energy caused by the free-length change, trapezoidal −∫Σ N dL_f). Balance:
//! `E_k + U + D + B = E_0 + W_ext + W_th`.
//!
//! # Example
//!
//! A simple cubic lattice pulled quasi-statically to equilibrium gives the analytic
//! E_M = E_μ π r_m²/4, like the static [`crate::TensileTest`]:
//!
//! ```
//! use dem_beam::BeamMaterial;
//! use dem_solve::{BondedModel, ExplicitParams, ExplicitTensileTest, TimeStep};
//! use glam::DVec3;
//!
//! let (n, r) = (3usize, 1e-3);
//! let id = |i: usize, j: usize, k: usize| ((i * n + j) * n + k) as u32;
//! let (mut positions, mut ends) = (vec![], vec![]);
//! for i in 0..n { for j in 0..n { for k in 0..n {
//!     positions.push(DVec3::new(i as f64, j as f64, k as f64) * 2.0 * r);
//!     if i + 1 < n { ends.push([id(i, j, k), id(i + 1, j, k)]); }
//!     if j + 1 < n { ends.push([id(i, j, k), id(i, j + 1, k)]); }
//!     if k + 1 < n { ends.push([id(i, j, k), id(i, j, k + 1)]); }
//! }}}
//! let m = BeamMaterial::elastic(100e9, 0.5);
//! let model = BondedModel::build(positions, vec![r; n * n * n], ends, |_| [m, m]).unwrap();
//! let layer = |axis: usize, value: usize| -> Vec<u32> {
//!     (0..n * n * n).filter(|&e| [e / (n * n), (e / n) % n, e % n][axis] == value).map(|e| e as u32).collect()
//! };
//! let faces = [layer(0, 0), layer(0, n - 1), layer(1, 0), layer(1, n - 1), layer(2, 0), layer(2, n - 1)];
//! // Quasi-static: only the equilibrium matters, so half the stability limit is fine.
//! let params = ExplicitParams { time_step: TimeStep::Auto { safety: 0.5 }, ..Default::default() };
//! let result = ExplicitTensileTest::default()
//!     .run(&model, &vec![2500.0; model.len()], params, &faces)
//!     .unwrap();
//! let analytic = 100e9 * std::f64::consts::PI * 0.25 / 4.0;
//! assert!((result.young_modulus / analytic - 1.0).abs() < 1e-4);
//! assert!(result.poisson_ratio.abs() < 1e-6);
//! ```

mod bond_pass;
mod cell;
pub(crate) mod checkpoint;
mod contact;
mod contacts;
mod counters;
mod energy;
mod failure;
mod gather;
mod params;
mod report;
mod sim;
mod softening;
mod split;
mod state;
mod step;
mod sweep;
mod tensile;
mod timestep;
mod update;

#[cfg(test)]
mod tests;

pub use cell::{CellControl, DEFAULT_CELL_GAIN};
pub use checkpoint::{CHECKPOINT_VERSION, CheckpointProblem, CheckpointSink, Checkpointing};
pub use counters::Counters;
pub use params::{
    Boundary, ContactParams, CoolingSchedule, Damping, Equilibrium, ExplicitParams, Failure,
    Motion, Par, TimeStep,
};
pub use report::{BrokenBond, Energies, RunReport};
pub use sim::ExplicitSim;
pub use tensile::{ExplicitTensileResult, ExplicitTensileTest};
pub use timestep::{CriticalStep, critical_time_step};

/// Elements per parallel work unit (fixed: the partial sums do not depend on threads).
const ELEMENT_CHUNK: usize = 512;
/// Bonds (or contacts) per parallel work unit; whole kernel blocks.
const BOND_CHUNK: usize = 1024;
const _: () = assert!(BOND_CHUNK.is_multiple_of(dem_beam::BLOCK));

/// Default Cundall local damping coefficient α.
pub const DEFAULT_LOCAL_DAMPING: f64 = 0.7;

/// Default safety factor on the automatic time step (fraction of the Verlet stability limit
/// 2/ω_max); see the module documentation for its justification.
pub const DEFAULT_TIME_STEP_SAFETY: f64 = 0.1;

/// Default packing fraction dividing the sphere volume in the Love–Weber stress: the volume
/// an element represents is V_i = 4/3 π R_i³ / φ. 0.63 is the compacity of the random
/// compact packings of André et al. (2012); use 0.5236 (π/6) for a simple cubic lattice.
pub const DEFAULT_PACKING_FRACTION: f64 = 0.63;
