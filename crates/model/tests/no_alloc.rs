//! After `Data::new`, no algorithm of strata-model touches the heap
//! (DESIGN.md §2, the real-time rule): the counting allocator of
//! strata-heap-count sees every allocation, reallocation and free made on
//! the current thread while counting is switched on (other test threads are
//! not counted); this file is its own test binary so that the allocator
//! wraps nothing else.

mod common;

use common::*;
use faer::Mat;
use strata_heap_count::{CountingAllocator, heap_ops};
use strata_model::*;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Heap operations (allocations, reallocations, frees) `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    heap_ops(f).0
}

#[test]
fn the_counter_sees_allocations() {
    // Without this, a broken counter would make the real test pass vacuously.
    let n = allocations(|| {
        let v: Vec<u64> = Vec::with_capacity(16);
        std::hint::black_box(&v);
    });
    assert_eq!(n, 2, "an allocation and its free");
    let n = allocations(|| {
        let mut v: Vec<u64> = Vec::with_capacity(1);
        v.extend([1, 2, 3, 4, 5]);
        std::hint::black_box(&v);
    });
    assert!(n >= 2, "allocation and growth: {n}");
    assert_eq!(allocations(|| std::hint::black_box(())), 0);
}

/// Runs every algorithm on `model` and returns the names of those that allocated.
fn allocating_algorithms(model: &Model) -> Vec<(&'static str, usize)> {
    // Everything the algorithms read is prepared before counting starts.
    let mut rng = SplitMix64(301);
    let q = random_q(model, &mut rng);
    let v = random_vec(model.nv, &mut rng, 1.0);
    let a = random_vec(model.nv, &mut rng, 1.0);
    let tau = random_vec(model.nv, &mut rng, 1.0);
    let mut q_out = vec![0.0; model.nq];
    let mut v_out = vec![0.0; model.nv];
    let mut x = random_vec(model.nv, &mut rng, 1.0);
    let mut j = Mat::<f64>::zeros(6, model.nv);
    let mut b = Mat::<f64>::zeros(model.nv, 3);
    let f = model
        .frame("R_WRIST_Y_S")
        .or_else(|_| model.frame("link7"))
        .unwrap();
    let mut data = Data::new(model);
    let mut found: Vec<(&'static str, usize)> = Vec::with_capacity(64);

    macro_rules! check {
        ($name:literal, $body:expr) => {{
            let n = allocations(|| {
                std::hint::black_box($body);
            });
            if n > 0 {
                found.push(($name, n));
            }
        }};
    }

    check!(
        "forward_kinematics",
        forward_kinematics(model, &mut data, &q)
    );
    check!(
        "forward_velocity",
        forward_velocity(model, &mut data, &q, &v)
    );
    check!(
        "forward_acceleration",
        forward_acceleration(model, &mut data, &q, &v, &a)
    );
    check!(
        "update_frame_placements",
        update_frame_placements(model, &mut data)
    );
    check!(
        "frames_forward_kinematics",
        frames_forward_kinematics(model, &mut data, &q)
    );
    check!(
        "frame_velocity",
        frame_velocity(model, &data, f, Reference::LocalWorldAligned)
    );
    check!(
        "frame_acceleration",
        frame_acceleration(model, &data, f, Reference::Local)
    );
    check!(
        "frame_classical_acceleration",
        frame_classical_acceleration(model, &data, f, Reference::LocalWorldAligned)
    );
    check!(
        "compute_joint_jacobians",
        compute_joint_jacobians(model, &mut data, &q)
    );
    for (name, r) in [
        (
            "frame_jacobian (LocalWorldAligned)",
            Reference::LocalWorldAligned,
        ),
        ("frame_jacobian (Local)", Reference::Local),
        ("frame_jacobian (World)", Reference::World),
    ] {
        let n = allocations(|| frame_jacobian(model, &data, f, r, j.as_mut()));
        if n > 0 {
            found.push((name, n));
        }
    }
    check!("crba", crba(model, &mut data, &q));
    check!("cholesky_decompose", cholesky_decompose(model, &mut data));
    check!("cholesky_solve", cholesky_solve(model, &data, &mut x));
    let shift = vec![0.5; model.nv];
    check!(
        "cholesky_decompose_shifted",
        cholesky_decompose_shifted(model, &mut data, &shift)
    );
    check!("cholesky_lt_solve", cholesky_lt_solve(model, &data, &mut x));
    check!("cholesky_l_solve", cholesky_l_solve(model, &data, &mut x));
    let support: Vec<usize> = (0..model.nv).collect();
    check!(
        "cholesky_lt_solve_sparse",
        cholesky_lt_solve_sparse(model, &data, &mut x, &support)
    );
    let (mut x1, mut x2) = (x.clone(), x.clone());
    check!(
        "cholesky_lt_solve_sparse3",
        cholesky_lt_solve_sparse3(model, &data, [&mut x, &mut x1, &mut x2], &support)
    );
    check!(
        "cholesky_solve_columns",
        cholesky_solve_columns(model, &data, b.as_mut())
    );
    check!("mass_matrix_inverse", mass_matrix_inverse(model, &mut data));
    check!("rnea", {
        rnea(model, &mut data, &q, &v, &a);
    });
    check!("nonlinear_effects", {
        nonlinear_effects(model, &mut data, &q, &v);
    });
    check!("gravity_torques", {
        gravity_torques(model, &mut data, &q);
    });
    check!("aba", {
        aba(model, &mut data, &q, &v, &tau);
    });
    check!("forward_dynamics", {
        forward_dynamics(model, &mut data, &q, &v, &tau);
    });
    check!("forward_dynamics_cholesky", {
        forward_dynamics_cholesky(model, &mut data, &q, &v, &tau);
    });
    check!(
        "center_of_mass",
        center_of_mass(model, &mut data, &q, Some(&v))
    );
    check!("com_jacobian", com_jacobian(model, &mut data, &q));
    check!("com_drift", com_drift(model, &mut data, &q, &v));
    check!("kinetic_energy", kinetic_energy(model, &data));
    check!("potential_energy", potential_energy(model, &data));
    check!("integrate", integrate(model, &q, &v, &mut q_out));
    check!("difference", difference(model, &q, &q_out, &mut v_out));
    check!("normalize", normalize(model, &mut q_out));
    found
}

#[test]
fn no_algorithm_allocates_after_data_new() {
    // All in one test so that the allocator's thread-local flag is only ever
    // set on this thread, one kernel at a time.
    for (name, model) in [
        ("jvrc1 floating", jvrc1()),
        ("xarm7", xarm7()),
        (
            "jvrc1 floating with honoured mimic joints",
            ModelBuilder::new()
                .floating(true)
                .honour_mimic(true)
                .build_from_file(robot_path("jvrc1"))
                .unwrap(),
        ),
    ] {
        let found = allocating_algorithms(&model);
        assert!(
            found.is_empty(),
            "{name}: these allocate (name, allocations): {found:?}"
        );
    }
}
