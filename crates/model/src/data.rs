//! The preallocated workspace that every algorithm writes into.

use faer::{MatMut, MatRef};

use crate::model::Model;
use crate::spatial::{Force, Inertia, Mat6, Motion, Se3, Vec3};

/// Preallocated buffers for every algorithm of this crate.
///
/// Built once per model and per thread with [`Data::new`]; no algorithm
/// allocates afterwards. Fields are documented with the algorithm that fills
/// them; reading a field before running that algorithm gives stale values.
#[derive(Clone, Debug)]
pub struct Data {
    /// `liMi`: placement of body `i` in its parent (kinematic passes).
    pub parent_from_body: Vec<Se3>,
    /// `oMi`: placement of body `i` in the world ([`crate::forward_kinematics`]).
    pub world_from_body: Vec<Se3>,
    /// `oMf`: placement of each frame in the world ([`crate::update_frame_placements`]).
    pub world_from_frame: Vec<Se3>,
    /// `v_i`: spatial velocity of body `i` in its own frame ([`crate::forward_velocity`], [`crate::rnea`]).
    pub velocity: Vec<Motion>,
    /// `a_i`: spatial acceleration of body `i` in its own frame, without
    /// gravity ([`crate::forward_acceleration`]). With `a = 0` this is the
    /// velocity-product (drift) acceleration that `Jdot v` is made of.
    pub acceleration: Vec<Motion>,
    /// `a_i - g`: acceleration including the fictitious gravity acceleration ([`crate::rnea`], [`crate::aba`]).
    pub acceleration_gravity: Vec<Motion>,
    /// `f_i`: spatial force transmitted by joint `i`, in body frame `i` ([`crate::rnea`]).
    pub force: Vec<Force>,
    /// World spatial motion axis (at the world origin) of every motion axis
    /// ([`crate::compute_joint_jacobians`]).
    pub axes_world: Vec<Motion>,
    /// `A`: joint-space inertia matrix, `nv x nv` column-major, both triangles ([`crate::crba`]).
    pub mass_matrix: Vec<f64>,
    /// `L^T D L` factor of `A` (unit lower `L` below the diagonal, `D` on it,
    /// zero above), row-major ([`crate::cholesky_decompose`]).
    pub mass_factor: Vec<f64>,
    /// `sqrt(D)` and `1 / sqrt(D)` of the factor ([`crate::cholesky_decompose`]).
    pub factor_sqrt_d: Vec<f64>,
    /// See `factor_sqrt_d`.
    pub factor_inv_sqrt_d: Vec<f64>,
    /// `D^-1` of the factor ([`crate::cholesky_decompose`]).
    pub factor_inv_d: Vec<f64>,
    /// `A^-1`, `nv x nv` column-major ([`crate::mass_matrix_inverse`]).
    pub mass_matrix_inv: Vec<f64>,
    /// `tau`: generalized forces from [`crate::rnea`].
    pub tau: Vec<f64>,
    /// `b + g`: nonlinear effects from [`crate::nonlinear_effects`].
    pub nonlinear_effects: Vec<f64>,
    /// `g`: generalized gravity from [`crate::gravity_torques`].
    pub gravity_torque: Vec<f64>,
    /// `qdd`: joint accelerations from [`crate::aba`] / [`crate::forward_dynamics`].
    pub ddq: Vec<f64>,
    /// Centre of mass in the world ([`crate::center_of_mass`], [`crate::com_jacobian`]).
    pub com: Vec3,
    /// Centre-of-mass velocity ([`crate::center_of_mass`] with `v`).
    pub com_velocity: Vec3,
    /// `Jdot_com v`: centre-of-mass acceleration for zero joint acceleration ([`crate::com_drift`]).
    pub com_drift: Vec3,
    /// `J_com`: `3 x nv` column-major ([`crate::com_jacobian`]).
    pub com_jacobian: Vec<f64>,
    /// Total moving mass.
    pub mass: f64,
    // Scratch.
    pub(crate) composite: Vec<Inertia>,
    pub(crate) articulated: Vec<Mat6>,
    pub(crate) bias_force: Vec<Force>,
    pub(crate) bias_acc: Vec<Motion>,
    pub(crate) aba_u: Vec<Force>,
    pub(crate) aba_d: Vec<f64>,
    pub(crate) aba_tau: Vec<f64>,
    pub(crate) scratch_nv: Vec<f64>,
    pub(crate) factor_inv: Vec<f64>,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.n_bodies();
        let nv = model.nv;
        let na = model.axis_body.len();
        Data {
            parent_from_body: vec![Se3::IDENTITY; nb],
            world_from_body: vec![Se3::IDENTITY; nb],
            world_from_frame: vec![Se3::IDENTITY; model.frames.len()],
            velocity: vec![Motion::ZERO; nb],
            acceleration: vec![Motion::ZERO; nb],
            acceleration_gravity: vec![Motion::ZERO; nb],
            force: vec![Force::ZERO; nb],
            axes_world: vec![Motion::ZERO; na],
            mass_matrix: vec![0.0; nv * nv],
            mass_factor: vec![0.0; nv * nv],
            mass_matrix_inv: vec![0.0; nv * nv],
            factor_sqrt_d: vec![0.0; nv],
            factor_inv_sqrt_d: vec![0.0; nv],
            factor_inv_d: vec![0.0; nv],
            tau: vec![0.0; nv],
            nonlinear_effects: vec![0.0; nv],
            gravity_torque: vec![0.0; nv],
            ddq: vec![0.0; nv],
            com: Vec3::ZERO,
            com_velocity: Vec3::ZERO,
            com_drift: Vec3::ZERO,
            com_jacobian: vec![0.0; 3 * nv],
            mass: model.total_mass(),
            composite: vec![Inertia::ZERO; nb],
            articulated: vec![Mat6::ZERO; nb],
            bias_force: vec![Force::ZERO; nb],
            bias_acc: vec![Motion::ZERO; nb],
            aba_u: vec![Force::ZERO; na],
            aba_d: vec![0.0; na],
            aba_tau: vec![0.0; na],
            scratch_nv: vec![0.0; nv],
            factor_inv: vec![0.0; nv * nv],
        }
    }

    /// `A` as a faer view (`nv x nv`).
    pub fn mass_matrix(&self) -> MatRef<'_, f64> {
        let nv = self.tau.len();
        MatRef::from_column_major_slice(&self.mass_matrix, nv, nv)
    }
    /// `A^-1` as a faer view (`nv x nv`).
    pub fn mass_matrix_inv(&self) -> MatRef<'_, f64> {
        let nv = self.tau.len();
        MatRef::from_column_major_slice(&self.mass_matrix_inv, nv, nv)
    }
    /// `J_com` as a faer view (`3 x nv`).
    pub fn com_jacobian(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.com_jacobian, 3, self.tau.len())
    }
    /// `J_com` as a mutable faer view (`3 x nv`).
    pub fn com_jacobian_mut(&mut self) -> MatMut<'_, f64> {
        let nv = self.tau.len();
        MatMut::from_column_major_slice_mut(&mut self.com_jacobian, 3, nv)
    }
}
