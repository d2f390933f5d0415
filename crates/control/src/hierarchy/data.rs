//! The `Data` half of a hierarchy: everything the cycle writes, allocated
//! once by [`super::build`] (as Pinocchio's `Data`). Each [`Workspace`]
//! buffer has one meaning, given with its symbol.

use strata_model::Data;
use strata_model::spatial::Vec3;

use super::{CycleEvents, CycleOutput, MAX_LEVEL_ROWS, Primitive};
use crate::contact::ContactRows;
use crate::geometry::{Proximity, Shape};
use crate::ramp::Ramp;

/// What the cycle writes, and the goals, gains and obstacles set between
/// cycles: every buffer is allocated when the hierarchy is built.
#[derive(Clone, Debug)]
pub(crate) struct HierarchyData {
    /// Kinematics and dynamics of the last cycle's state (`A`, its factor
    /// `R`, `b + g`, frame placements and drifts).
    pub(crate) dynamics: Data,
    /// The primitives: their goals, gains, blends, constraint rows and
    /// read-outs (indexed as [`super::HierarchyModel::resolved`]).
    pub(crate) primitives: Vec<Primitive>,
    /// The world obstacles.
    pub(crate) obstacles: Vec<Shape>,
    /// Their linear velocities (world): each reference point's
    /// ([`crate::geometry::reference_point`]).
    pub(crate) obstacle_velocity: Vec<Vec3>,
    /// Their angular velocities (world axes) about their reference points.
    pub(crate) obstacle_angular_velocity: Vec<Vec3>,
    /// The cycle's buffers.
    pub(crate) ws: Workspace,
    /// The last cycle's result.
    pub(crate) output: CycleOutput,
    /// The last cycle's events.
    pub(crate) events: CycleEvents,
    /// Whether no cycle has run yet (unset goals then hold the first state).
    pub(crate) first_cycle: bool,
    /// The last cycle's configuration `q` (nq).
    pub(crate) q: Vec<f64>,
    /// The last cycle's velocity `v` (nv).
    pub(crate) v: Vec<f64>,
}

/// Blend state of a primitive or a constraint row: `w` of the crate docs'
/// blending, a smoothstep of a linear ramp `alpha` (the crate's one
/// [`Ramp`]).
pub(crate) type Blend = Ramp;

/// One distance-type constraint row (a joint-limit side, an obstacle pair,
/// a self-collision pair).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ConstraintRow {
    /// Its release blend.
    pub(crate) blend: Blend,
    /// Its distance to the limit (m or rad; negative past it).
    pub(crate) distance: f64,
    /// Positive when the lower levels would move away from the limit.
    pub(crate) pressure: f64,
    /// Last cycle's desired distance acceleration from the constraint law
    /// (positive while it brakes an approach or pushes back).
    pub(crate) demand: f64,
    /// The distance rate the constraint law damped when the row was last
    /// live (m/s or rad/s).
    pub(crate) rate: f64,
    /// Its index among the cycle's constraint directions
    /// ([`Workspace::dirs`]), when live.
    pub(crate) row: Option<usize>,
    /// Distance rows (obstacles, self-collision): this cycle's closest
    /// points, found once by the activation test and reused for the row.
    pub(crate) proximity: Proximity,
    /// Whether the row has a row in its level (see
    /// [`super::activation::update_row_activation`]).
    pub(crate) engaged: bool,
}

impl ConstraintRow {
    /// Far away, blended out, not engaged.
    pub(crate) fn new() -> Self {
        ConstraintRow {
            blend: Blend::new(false),
            distance: f64::INFINITY,
            pressure: 0.0,
            demand: 0.0,
            rate: 0.0,
            row: None,
            proximity: Proximity {
                distance: f64::INFINITY,
                point_robot: Vec3::ZERO,
                point_other: Vec3::ZERO,
                normal: Vec3::new(0.0, 0.0, 1.0),
            },
            engaged: false,
        }
    }
}

/// A primitive's rows of the last cycle (row-major, `rows x nv`), for
/// [`crate::Controller::jacobians`] and [`crate::Controller::effective_masses`].
#[derive(Clone, Debug, Default)]
pub(crate) struct RowsReadout {
    /// Number of rows kept.
    pub(crate) rows: usize,
    /// `J`.
    pub(crate) jacobian: Vec<f64>,
    /// `J_{k|prev}` (Eq. 4, 5, 25).
    pub(crate) prioritized: Vec<f64>,
    /// `Ĵ = J R^-1`.
    pub(crate) white: Vec<f64>,
    /// `Ĵ_{k|prev} = Ĵ P_prev`.
    pub(crate) white_prioritized: Vec<f64>,
    /// `Jdot v`.
    pub(crate) drift: Vec<f64>,
    /// One past the last non-zero DoF of each kept row.
    pub(crate) hi: Vec<usize>,
}

impl RowsReadout {
    /// Room for `rows` rows of `nv` entries.
    pub(crate) fn new(rows: usize, nv: usize) -> Self {
        RowsReadout {
            rows: 0,
            jacobian: vec![0.0; rows * nv],
            prioritized: vec![0.0; rows * nv],
            white: vec![0.0; rows * nv],
            white_prioritized: vec![0.0; rows * nv],
            drift: vec![0.0; rows],
            hi: vec![nv; rows],
        }
    }
}

/// The sizes a [`Workspace`] is allocated for.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WorkspaceSizes {
    /// DoFs `nv`.
    pub(crate) nv: usize,
    /// Bodies.
    pub(crate) bodies: usize,
    /// Levels (solved, after splitting).
    pub(crate) levels: usize,
    /// Most rows of one level (at least 6).
    pub(crate) max_rows: usize,
    /// Most directions of every level together (at most `nv`).
    pub(crate) total_rank: usize,
    /// Most constraint rows of every constraint level together.
    pub(crate) constraint_rows: usize,
    /// Most support rows of every support level together (at least 1).
    pub(crate) support_rows: usize,
}

/// Preallocated per-cycle buffers. Rows are row-major, `rows x nv`; a
/// level's row `i` is the `i`-th row the level's primitives filled.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    // --- The level's rows (see `rows`) ---
    /// `J`: raw Jacobian rows of the current level (world-aligned).
    pub(crate) jac: Vec<f64>,
    /// `Jdot v` per row.
    pub(crate) drift: Vec<f64>,
    /// `F*` per row, from the control laws (Eq. 11, 13, 14).
    pub(crate) fstar: Vec<f64>,
    /// `w_i`: blend weight of each row.
    pub(crate) weight: Vec<f64>,
    /// Hybrid control: the commanded force `f_i` of a force-controlled row
    /// (NaN for every other row).
    pub(crate) force_row: Vec<f64>,
    /// Normalisation block of each row: rows of one primitive with the same
    /// units (linear or angular) share a scale.
    pub(crate) block: Vec<usize>,
    /// 6 x nv: the current primitive's frame Jacobian (world-aligned, at
    /// the frame origin, then shifted to the controlled point).
    pub(crate) frame_j: Vec<f64>,
    /// nv: a self-collision pair's second point Jacobian row, `n . J_p2`.
    pub(crate) point_row: Vec<f64>,
    // --- Whitening (see `whiten`) ---
    /// `Ĵ = J R^-1`: whitened rows (`ĵ = R^-T j^T`).
    pub(crate) white: Vec<f64>,
    /// One past the last non-zero entry of each whitened row.
    pub(crate) white_hi: Vec<usize>,
    /// `diag(Ĵ Ĵ^T)`: each row's unprioritized inverse inertia.
    pub(crate) unprioritized_diag: Vec<f64>,
    /// `r = F* - Jdot v - Ĵ u`: what each row still needs after the higher
    /// levels, less the force rows' share `G_mf f` for a motion row (Eq. 13).
    pub(crate) residual: Vec<f64>,
    // --- Projection onto the higher levels (see `project`) ---
    /// `Ĵ_{k|prev} = Ĵ P_prev`: projected whitened rows.
    pub(crate) proj: Vec<f64>,
    /// `J_{k|prev} = Ĵ_{k|prev} R`: the same projections of the raw rows.
    pub(crate) raw_proj: Vec<f64>,
    /// One past the last non-zero entry of each projected row.
    pub(crate) row_hi: Vec<usize>,
    // --- The level's Gram (see `gram`) ---
    /// `Lambda*^-1 = Ĵ_{k|prev} Ĵ_{k|prev}^T` (rows x rows, Eq. 7).
    pub(crate) gram: Vec<f64>,
    /// `s_i`: each row's scale, the inverse square root of its block's
    /// largest unprioritized diagonal.
    pub(crate) row_scale: Vec<f64>,
    /// `w'_i`: the weight a row has in the level solve (`w_i`; 0 for a
    /// force row, which is not solved for).
    pub(crate) solve_weight: Vec<f64>,
    // --- Feasibility of each primitive (see `feasibility`) ---
    /// `S G S` of one primitive's rows (`n x n`; the eigen-decomposition
    /// destroys it).
    pub(crate) block_gram: Vec<f64>,
    /// `L`: Cholesky factor of `block_gram`.
    pub(crate) block_factor: Vec<f64>,
    /// Eigenvalues of `block_gram`, increasing (ill-conditioned blocks).
    pub(crate) block_values: Vec<f64>,
    /// Eigenvectors of `block_gram` (columns).
    pub(crate) block_vectors: Vec<f64>,
    /// The `LDL^T` of `block_gram - tau I` that counts its damped directions.
    pub(crate) inertia_scratch: Vec<f64>,
    // --- The level solve (see `solve`) ---
    /// `omega_i = w'_i s_i`.
    pub(crate) omega: Vec<f64>,
    /// `Gn = Omega G Omega + diag(1 - w')` (`n x n`; the eigen-decomposition
    /// destroys it).
    pub(crate) level_gram: Vec<f64>,
    /// `Omega r`.
    pub(crate) weighted_residual: Vec<f64>,
    /// Cholesky factor of `Gn - tau I` (the test for the exact solve).
    pub(crate) shifted_factor: Vec<f64>,
    /// `L`: Cholesky factor of `Gn`.
    pub(crate) level_factor: Vec<f64>,
    /// `lambda_k`: eigenvalues of `Gn` (filtered solve).
    pub(crate) level_values: Vec<f64>,
    /// `V`: eigenvectors of `Gn` (columns).
    pub(crate) level_vectors: Vec<f64>,
    /// `y = Gn^+ Omega r`, exact above `tau`, damped below.
    pub(crate) solution: Vec<f64>,
    /// `T`: row `k` is the level's direction `k` as a combination of the
    /// weighted projected rows `omega_i proj_i` (`n x n`).
    pub(crate) directions: Vec<f64>,
    /// `g_k`: the projection weight of direction `k` in [0, 1].
    pub(crate) keep: Vec<f64>,
    /// `C = diag(g) - T (I - W) T^T`, rows in transit (`n x n`; destroyed
    /// by its eigen-decomposition).
    pub(crate) transit_image: Vec<f64>,
    /// `U`: eigenvectors of `C` (columns).
    pub(crate) transit_vectors: Vec<f64>,
    /// `U^T T`: the rows-in-transit directions before they replace `T`.
    pub(crate) transit_directions: Vec<f64>,
    /// `c_i`: the level's row forces, `Lambda* r` as `omega_i y_i` for a
    /// motion row, `w_i f_i` for a force row, within `max_force`.
    pub(crate) row_force: Vec<f64>,
    // --- The higher levels' directions (see `basis`) ---
    /// `u = R qdd`: the whitened acceleration so far (nv).
    pub(crate) u: Vec<f64>,
    /// `Q`: orthonormal basis of the higher levels' whitened directions (rows).
    pub(crate) basis: Vec<f64>,
    /// `g_k` of each basis direction.
    pub(crate) basis_keep: Vec<f64>,
    /// One past the last non-zero entry of each basis vector.
    pub(crate) basis_hi: Vec<usize>,
    /// Number of basis directions.
    pub(crate) basis_rank: usize,
    /// `B = Q R`: the basis directions as joint-space rows `R^T q_k`.
    pub(crate) held_jac: Vec<f64>,
    // --- Release of constraint rows (see `release`) ---
    /// Normalised projected whitened directions of live constraint rows.
    pub(crate) dirs: Vec<f64>,
    /// Constraint directions filled so far this cycle.
    pub(crate) dir_base: usize,
    /// `u_l = Ĵ^T (Ĵ Ĵ^T)^-1 (F* - Jdot v)` of each lower level on its own.
    pub(crate) lower_u: Vec<f64>,
    /// Lower levels with a `lower_u` so far this cycle.
    pub(crate) lower_levels: usize,
    /// `Ĵ Ĵ^T + eps I` of a lower level (`n x n`, then its `LDL^T`).
    pub(crate) free_gram: Vec<f64>,
    /// `(Ĵ Ĵ^T + eps I)^-1 (F* - Jdot v)`, solved in place from `F* - Jdot v`.
    pub(crate) free_coef: Vec<f64>,
    // --- Postures (see `postures`) ---
    /// `R^-1 u`: the higher levels' `qdd` (nv).
    pub(crate) qdd_higher: Vec<f64>,
    /// `D`: the last posture level's desired joint-acceleration change (nv).
    pub(crate) posture_desired: Vec<f64>,
    /// `R D`, formed when a constraint row first asks for it.
    pub(crate) posture_desired_white: Vec<f64>,
    /// Whether `posture_desired_white` is still to be formed this cycle.
    pub(crate) posture_white_pending: bool,
    /// `D'`: `D` with the higher levels' directions removed (nv).
    pub(crate) posture_change: Vec<f64>,
    /// `R D'`: what the posture adds to `u` (nv).
    pub(crate) posture_change_white: Vec<f64>,
    /// `M = B B^T` in decreasing weight order, then its factor.
    pub(crate) held_gram: Vec<f64>,
    /// `B D` in that order, then the solved coefficients.
    pub(crate) held_coef: Vec<f64>,
    /// The basis in decreasing projection weight.
    pub(crate) held_order: Vec<usize>,
    /// `g_(k)`: the projection weights in that order.
    pub(crate) held_weight: Vec<f64>,
    /// Whether `CycleOutput::qdd` already holds `R^-1 u` (set by a posture
    /// level, cleared by any level after it).
    pub(crate) qdd_current: bool,
    /// Subtree masses (effort posture).
    pub(crate) subtree_mass: Vec<f64>,
    /// Subtree first moments (world), `sum m_i c_i`.
    pub(crate) subtree_moment: Vec<Vec3>,
    /// Gradient of the effort posture's cost (nv).
    pub(crate) grad: Vec<f64>,
    // --- Supports (see `torques`) ---
    /// `J_s`: the support rows of every support level (raw, row-major).
    pub(crate) support_jac: Vec<f64>,
    /// Support rows so far this cycle.
    pub(crate) support_rows: usize,
    /// Blend weight of each support row.
    pub(crate) support_weight: Vec<f64>,
    /// One past the last non-zero DoF of each support row (at least 6).
    pub(crate) support_end: Vec<usize>,
    /// The least-torque KKT matrix `[H J_b; J_b^T 0]`.
    pub(crate) kkt: Vec<f64>,
    /// Its `LDL^T` factor (reused by the contact inequalities).
    pub(crate) kkt_factor: Vec<f64>,
    /// `LDL^T` scratch (one row).
    pub(crate) ldl: Vec<f64>,
    /// `lambda`: the support forces, solved in place from the KKT right side.
    pub(crate) support_force: Vec<f64>,
    /// Contact inequalities of the support forces.
    pub(crate) contact: ContactRows,
}

impl Workspace {
    /// Every buffer, sized for `s`.
    pub(crate) fn new(s: WorkspaceSizes) -> Self {
        let (nv, max_rows) = (s.nv, s.max_rows);
        let rank = s.total_rank.max(1);
        let dim2 = MAX_LEVEL_ROWS * MAX_LEVEL_ROWS;
        let ns = s.support_rows;
        Workspace {
            jac: vec![0.0; max_rows * nv],
            drift: vec![0.0; max_rows],
            fstar: vec![0.0; max_rows],
            weight: vec![0.0; max_rows],
            force_row: vec![f64::NAN; max_rows],
            block: vec![0; max_rows],
            frame_j: vec![0.0; 6 * nv],
            point_row: vec![0.0; nv],
            white: vec![0.0; max_rows * nv],
            white_hi: vec![0; max_rows],
            unprioritized_diag: vec![0.0; max_rows],
            residual: vec![0.0; max_rows],
            proj: vec![0.0; max_rows * nv],
            raw_proj: vec![0.0; max_rows * nv],
            row_hi: vec![0; max_rows],
            gram: vec![0.0; max_rows * max_rows],
            row_scale: vec![0.0; max_rows],
            solve_weight: vec![0.0; max_rows],
            block_gram: vec![0.0; dim2],
            block_factor: vec![0.0; dim2],
            block_values: vec![0.0; MAX_LEVEL_ROWS],
            block_vectors: vec![0.0; dim2],
            inertia_scratch: vec![0.0; dim2],
            omega: vec![0.0; max_rows],
            level_gram: vec![0.0; dim2],
            weighted_residual: vec![0.0; max_rows],
            shifted_factor: vec![0.0; dim2],
            level_factor: vec![0.0; dim2],
            level_values: vec![0.0; MAX_LEVEL_ROWS],
            level_vectors: vec![0.0; dim2],
            solution: vec![0.0; max_rows],
            directions: vec![0.0; dim2],
            keep: vec![0.0; MAX_LEVEL_ROWS],
            transit_image: vec![0.0; dim2],
            transit_vectors: vec![0.0; dim2],
            transit_directions: vec![0.0; dim2],
            row_force: vec![0.0; max_rows],
            u: vec![0.0; nv],
            basis: vec![0.0; rank * nv],
            basis_keep: vec![0.0; rank],
            basis_hi: vec![0; rank],
            basis_rank: 0,
            held_jac: vec![0.0; rank * nv],
            dirs: vec![0.0; s.constraint_rows.max(1) * nv],
            dir_base: 0,
            lower_u: vec![0.0; s.levels * nv],
            lower_levels: 0,
            free_gram: vec![0.0; dim2],
            free_coef: vec![0.0; max_rows],
            qdd_higher: vec![0.0; nv],
            posture_desired: vec![0.0; nv],
            posture_desired_white: vec![0.0; nv],
            posture_white_pending: false,
            posture_change: vec![0.0; nv],
            posture_change_white: vec![0.0; nv],
            held_gram: vec![0.0; rank * rank],
            held_coef: vec![0.0; rank],
            held_order: vec![0; rank],
            held_weight: vec![0.0; rank],
            qdd_current: false,
            subtree_mass: vec![0.0; s.bodies],
            subtree_moment: vec![Vec3::ZERO; s.bodies],
            grad: vec![0.0; nv],
            support_jac: vec![0.0; ns * nv],
            support_rows: 0,
            support_weight: vec![0.0; ns],
            support_end: vec![0; ns],
            kkt: vec![0.0; (ns + 6) * (ns + 6)],
            kkt_factor: vec![0.0; (ns + 6) * (ns + 6)],
            ldl: vec![0.0; (ns + 6).max(MAX_LEVEL_ROWS)],
            support_force: vec![0.0; ns + 6],
            contact: ContactRows::new(ContactRows::max_rows(ns), ns),
        }
    }
}
