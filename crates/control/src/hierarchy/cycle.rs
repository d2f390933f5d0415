//! One control cycle, stage by stage, in the order each stage needs:
//!
//! 1. the robot's dynamics at `(q, v)` (`strata_model::update_dynamics`);
//! 2. goals held at the first state ([`super::goals`]), blends stepped,
//!    constraint activation and release ([`super::activation`]);
//! 3. each level in priority order (the nesting of Eq. 20): postures ([`super::postures`]), or its
//!    rows ([`super::rows`]), whitening ([`super::whiten`]), projection onto
//!    the higher levels ([`super::project`]), read-outs
//!    ([`super::readout`]), its Gram ([`super::gram`]), feasibility
//!    ([`super::feasibility`]), the level solve ([`super::solve`]) and the
//!    basis extension ([`super::basis`]);
//! 4. the lower levels' pull on the constraints
//!    ([`super::activation::update_constraint_pressure`]);
//! 5. torques and support forces ([`super::torques`]).

use strata_model::update_dynamics;

use super::validate::finite;
use super::{
    HierarchyData, HierarchyModel, activation, basis, feasibility, goals, gram, postures, project,
    readout, rows, solve, torques, whiten,
};
use crate::error::CycleError;
use crate::probe::{CyclePhase, CycleProbe};
use crate::spec::Category;

/// Runs one cycle at `(q, v)`, blends advanced by `dt`; the result is in
/// `data.output`.
pub(crate) fn run(
    model: &HierarchyModel,
    data: &mut HierarchyData,
    q: &[f64],
    v: &[f64],
    dt: f64,
    probe: &mut dyn CycleProbe,
) -> Result<(), CycleError> {
    let m = &*model.robot;
    if q.len() != m.nq || v.len() != m.nv {
        return Err(CycleError::WrongStateSize);
    }
    if !finite(q) || !finite(v) || !dt.is_finite() {
        return Err(CycleError::NonFiniteState);
    }
    data.q.copy_from_slice(q);
    data.v.copy_from_slice(v);
    data.events.feasibility.clear();
    data.events.activations.clear();

    // Model update: A and its factor, b + g, drift accelerations.
    probe.enter(CyclePhase::Dynamics);
    update_dynamics(m, &mut data.dynamics, q, v);
    probe.enter(CyclePhase::Projections);

    if data.first_cycle {
        goals::hold_current_goals(model, data);
        data.first_cycle = false;
    }
    let blend_time = model.options.blend_time;
    for p in &mut data.primitives {
        p.blend.step(dt, blend_time);
    }
    activation::update_constraint_activation(model, data, dt);

    let ws = &mut data.ws;
    ws.u.fill(0.0);
    ws.basis_rank = 0;
    ws.support_rows = 0;
    ws.lower_levels = 0;
    ws.dir_base = 0;
    ws.posture_desired.fill(0.0);
    ws.posture_desired_white.fill(0.0);
    ws.posture_white_pending = false;
    ws.qdd_current = false;
    let mut have_support = false;
    for li in 0..model.levels.len() {
        let category = model.levels[li].category;
        if category == Category::Posture {
            postures::solve_postures(model, data, li);
        } else {
            let rows = rows::fill_level_rows(model, data, li);
            if rows > 0 {
                if category == Category::Support {
                    have_support = true;
                }
                solve_level(model, data, li, rows, probe);
            }
        }
    }
    activation::update_constraint_pressure(model, data);
    torques::compute_torques(model, data, have_support, probe)
}

/// Solves level `li` of `rows` rows (already filled).
fn solve_level(
    model: &HierarchyModel,
    data: &mut HierarchyData,
    li: usize,
    rows: usize,
    probe: &mut dyn CycleProbe,
) {
    let (m, d) = (&*model.robot, &data.dynamics);
    let nv = m.nv;
    let level = &model.levels[li];
    let is_support = level.category == Category::Support;
    let ws = &mut data.ws;
    ws.qdd_current = false;
    whiten::whiten_rows(m, d, ws, rows);
    project::project_rows(ws, nv, rows);
    readout::keep_level_readouts(ws, nv, &level.primitives, &mut data.primitives);
    if is_support {
        torques::record_support_rows(ws, nv, rows);
    }
    gram::level_gram(ws, nv, rows);
    let any_force = gram::split_force_rows(ws, rows);
    gram::row_scales(ws, rows);
    probe.enter(CyclePhase::Feasibility);
    if !is_support {
        feasibility::primitive_feasibility(
            ws,
            rows,
            &level.primitives,
            &mut data.primitives,
            &model.options,
            &mut data.events,
        );
    }
    probe.enter(CyclePhase::Projections);
    let n = solve::solve_level_rows(ws, rows, is_support, model.options.discard_threshold, probe);
    solve::row_forces(
        ws,
        n,
        any_force,
        is_support,
        &level.primitives,
        &mut data.primitives,
    );
    basis::add_level_acceleration(ws, nv, n);
    basis::extend_basis(ws, nv, n, any_force);
    if level.category == Category::Constraint {
        basis::keep_constraint_directions(ws, nv, rows);
    }
    if !is_support && level.category != Category::Constraint && ws.dir_base > 0 {
        basis::keep_lower_acceleration(ws, nv, rows);
    }
}
