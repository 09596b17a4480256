//! The Panda description shipped in `crates/sim/robots/panda.urdf`: forward kinematics against
//! hand-derived values, the Jacobian against finite differences, and IK over the tabletop
//! workspace.

// Small dense matrix code reads best with explicit row/column indices.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::FRAC_PI_4;
use std::path::PathBuf;

use herd_kinematics::{Chain, IkSettings, IkSolver, IkTarget, Pose};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// Tested workspace (arm base frame, m): the table top at the base's height (z = 0), targets
/// from 2 cm to 45 cm above it, 35–65 cm in front of the base, ±20 cm to the sides.
const BOX_MIN: [f64; 3] = [0.35, -0.2, 0.02];
const BOX_MAX: [f64; 3] = [0.65, 0.2, 0.45];

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim/robots/panda.urdf")
}

fn panda() -> Chain {
    Chain::from_urdf_file(&urdf_path(), "panda_link0", "panda_tcp").expect("panda.urdf loads")
}

fn solver() -> IkSolver {
    IkSolver::new(
        panda(),
        IkSettings {
            rest_posture: Some(READY.to_vec()),
            ..IkSettings::default()
        },
    )
}

fn assert_vec_close(found: [f64; 3], expected: [f64; 3], tol: f64, what: &str) {
    for k in 0..3 {
        assert!(
            (found[k] - expected[k]).abs() < tol,
            "{what}: found {found:?}, expected {expected:?}"
        );
    }
}

fn axis(pose: &Pose, index: usize) -> [f64; 3] {
    [
        pose.rotation[0][index],
        pose.rotation[1][index],
        pose.rotation[2][index],
    ]
}

#[test]
fn loads_the_shipped_panda_with_the_reference_limits() {
    let chain = panda();
    assert_eq!(chain.dof(), 7);
    let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    assert_eq!(chain.joint_names(), names.as_slice());
    let expected = [
        (-2.8973, 2.8973, 2.175),
        (-1.7628, 1.7628, 2.175),
        (-2.8973, 2.8973, 2.175),
        (-3.0718, -0.0698, 2.175),
        (-2.8973, 2.8973, 2.61),
        (-0.0175, 3.7525, 2.61),
        (-2.8973, 2.8973, 2.61),
    ];
    for (limit, (lower, upper, velocity)) in chain.limits().iter().zip(expected) {
        assert_eq!(
            (limit.lower, limit.upper, limit.velocity),
            (lower, upper, velocity)
        );
    }
    assert_eq!(chain.joint_index("panda_joint4").unwrap(), 3);
    // The finger chains load too (a prismatic joint on the path).
    let finger = Chain::from_urdf_file(&urdf_path(), "panda_hand", "panda_leftfinger").unwrap();
    assert_eq!(finger.joint_names(), ["panda_finger_joint1"]);
    assert_eq!(finger.limits()[0].upper, 0.04);
    assert_eq!(finger.limits()[0].velocity, 0.2);
    let open = finger.forward(&[0.04]);
    assert_vec_close(
        open.translation,
        [0.0, 0.04, 0.0584],
        1e-12,
        "open left finger",
    );
}

#[test]
fn forward_at_zero_matches_the_known_flange_position() {
    // Known fact: at q = 0 the Panda flange is at (0.088, 0, 0.926) (0.333 + 0.316 + 0.384 -
    // 0.107 up, the 0.088 wrist offset forward) with its z axis down; the hand is turned
    // -π/4 about it and the TCP is 0.1034 further down.
    let chain = panda();
    let tcp = chain.forward(&[0.0; 7]);
    assert_vec_close(tcp.translation, [0.088, 0.0, 0.8226], 1e-12, "tcp at q = 0");
    let h = FRAC_PI_4.cos();
    assert_vec_close(axis(&tcp, 0), [h, h, 0.0], 1e-12, "tcp x");
    assert_vec_close(axis(&tcp, 1), [h, -h, 0.0], 1e-12, "tcp y");
    assert_vec_close(axis(&tcp, 2), [0.0, 0.0, -1.0], 1e-12, "tcp z");
    let poses = chain.link_poses(&[0.0; 7]);
    let names: Vec<&str> = poses.iter().map(|(name, _)| name.as_str()).collect();
    assert_eq!(
        names,
        [
            "panda_link0",
            "panda_link1",
            "panda_link2",
            "panda_link3",
            "panda_link4",
            "panda_link5",
            "panda_link6",
            "panda_link7",
            "panda_link8",
            "panda_hand",
            "panda_tcp"
        ]
    );
    let expected_origins = [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.333],
        [0.0, 0.0, 0.333],
        [0.0, 0.0, 0.649],
        [0.0825, 0.0, 0.649],
        [0.0, 0.0, 1.033],
        [0.0, 0.0, 1.033],
        [0.088, 0.0, 1.033],
        [0.088, 0.0, 0.926],
        [0.088, 0.0, 0.926],
        [0.088, 0.0, 0.8226],
    ];
    for ((name, pose), expected) in poses.iter().zip(expected_origins) {
        assert_vec_close(pose.translation, expected, 1e-12, name);
    }
}

/// With q1 = q3 = q5 = 0 the Panda is a planar arm in the x-z plane: joints 2, 4 and 6 turn
/// about the world y axis (+y, -y, -y), and every offset of the URDF becomes a 2-D step along
/// the current "up" `(sin φ, cos φ)` or "forward" `(cos φ, -sin φ)` direction.
fn planar_tcp(q2: f64, q4: f64, q6: f64) -> ([f64; 2], [f64; 2]) {
    let up = |phi: f64| [phi.sin(), phi.cos()];
    let forward = |phi: f64| [phi.cos(), -phi.sin()];
    let step = |p: [f64; 2], d: [f64; 2], length: f64| [p[0] + length * d[0], p[1] + length * d[1]];
    let shoulder = [0.0, 0.333];
    let upper_arm = step(shoulder, up(q2), 0.316);
    let elbow = step(upper_arm, forward(q2), 0.0825);
    let phi4 = q2 - q4;
    let wrist = step(step(elbow, forward(phi4), -0.0825), up(phi4), 0.384);
    let phi6 = phi4 - q6;
    let link7 = step(wrist, forward(phi6), 0.088);
    let tcp = step(link7, up(phi6), -(0.107 + 0.1034));
    (tcp, [-up(phi6)[0], -up(phi6)[1]])
}

#[test]
fn forward_at_ready_pose_matches_planar_derivation() {
    let chain = panda();
    let tcp = chain.forward(&READY);
    let (planar, tool_axis) = planar_tcp(READY[1], READY[3], READY[5]);
    assert_vec_close(
        tcp.translation,
        [planar[0], 0.0, planar[1]],
        1e-9,
        "tcp at ready",
    );
    // The published figure for this pose: TCP about (0.307, 0, 0.487).
    assert_vec_close(
        tcp.translation,
        [0.307, 0.0, 0.487],
        1e-3,
        "tcp at ready (rounded)",
    );
    assert_vec_close(
        axis(&tcp, 2),
        [tool_axis[0], 0.0, tool_axis[1]],
        1e-9,
        "tool axis",
    );
    // Yaw of the hand x axis: +π/4 at q7 = 0, turned back by q7 about the downward link7 axis.
    let yaw = FRAC_PI_4 - READY[6];
    assert_vec_close(axis(&tcp, 0), [yaw.cos(), yaw.sin(), 0.0], 1e-6, "tcp x");
    // And at another planar pose.
    let q = [0.0, 0.4, 0.0, -1.2, 0.0, 2.2, 0.0];
    let (planar, tool_axis) = planar_tcp(q[1], q[3], q[5]);
    let tcp = chain.forward(&q);
    assert_vec_close(
        tcp.translation,
        [planar[0], 0.0, planar[1]],
        1e-9,
        "planar pose",
    );
    assert_vec_close(
        axis(&tcp, 2),
        [tool_axis[0], 0.0, tool_axis[1]],
        1e-9,
        "planar axis",
    );
    // Joint 1 turns the whole planar solution about z.
    let mut turned = q;
    turned[0] = 0.7;
    let tcp = chain.forward(&turned);
    let (s, c) = 0.7_f64.sin_cos();
    assert_vec_close(
        tcp.translation,
        [c * planar[0], s * planar[0], planar[1]],
        1e-9,
        "turned planar pose",
    );
}

fn random_posture(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain
        .limits()
        .iter()
        .map(|limit| rng.random_range(limit.lower..limit.upper))
        .collect()
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let chain = panda();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let h = 1e-6;
    for _ in 0..50 {
        let q = random_posture(&chain, &mut rng);
        let jacobian = chain.jacobian(&q);
        assert_eq!(jacobian.len(), 7);
        for (i, column) in jacobian.iter().enumerate() {
            let mut plus = q.clone();
            let mut minus = q.clone();
            plus[i] += h;
            minus[i] -= h;
            let (a, b) = (chain.forward(&plus), chain.forward(&minus));
            let mut numeric = [0.0; 6];
            for k in 0..3 {
                numeric[k] = (a.translation[k] - b.translation[k]) / (2.0 * h);
            }
            // Angular velocity from the small rotation R(q+h) R(q-h)ᵀ ≈ I + [2h ω]ₓ.
            let mut relative = [[0.0; 3]; 3];
            for r in 0..3 {
                for c in 0..3 {
                    relative[r][c] = (0..3).map(|k| a.rotation[r][k] * b.rotation[c][k]).sum();
                }
            }
            numeric[3] = (relative[2][1] - relative[1][2]) / (4.0 * h);
            numeric[4] = (relative[0][2] - relative[2][0]) / (4.0 * h);
            numeric[5] = (relative[1][0] - relative[0][1]) / (4.0 * h);
            for k in 0..6 {
                assert!(
                    (column[k] - numeric[k]).abs() < 1e-6,
                    "q {q:?} joint {i} row {k}: analytic {} numeric {}",
                    column[k],
                    numeric[k]
                );
            }
        }
    }
}

fn within_limits(chain: &Chain, q: &[f64]) -> bool {
    q.iter()
        .zip(chain.limits())
        .all(|(v, limit)| v.is_finite() && *v >= limit.lower && *v <= limit.upper)
}

fn tilt(pose: &Pose) -> f64 {
    // Angle between the tool z axis and the world -z.
    (-pose.rotation[2][2]).clamp(-1.0, 1.0).acos()
}

#[test]
fn ik_reaches_a_grid_over_the_tabletop_workspace_with_the_tool_down() {
    let mut solver = solver();
    let per_axis = 5;
    let mut worst = (0.0_f64, 0.0_f64);
    for i in 0..per_axis {
        for j in 0..per_axis {
            for k in 0..per_axis {
                let fraction = |n: usize| n as f64 / (per_axis - 1) as f64;
                let position = [
                    BOX_MIN[0] + (BOX_MAX[0] - BOX_MIN[0]) * fraction(i),
                    BOX_MIN[1] + (BOX_MAX[1] - BOX_MIN[1]) * fraction(j),
                    BOX_MIN[2] + (BOX_MAX[2] - BOX_MIN[2]) * fraction(k),
                ];
                let target = IkTarget::tool_down(position);
                let solution = solver.solve(&READY, &target).unwrap();
                // Check the answer independently of the solver's own error figures.
                let tip = solver.chain().forward(&solution.q);
                let distance = (0..3)
                    .map(|a| (tip.translation[a] - position[a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(solution.converged, "{position:?}: {solution:?}");
                assert!(distance < 0.002, "{position:?}: {distance} m");
                assert!(
                    tilt(&tip) < 1f64.to_radians(),
                    "{position:?}: tilt {}",
                    tilt(&tip)
                );
                assert!((distance - solution.position_error).abs() < 1e-9);
                assert!(
                    within_limits(solver.chain(), &solution.q),
                    "{:?}",
                    solution.q
                );
                worst = (worst.0.max(distance), worst.1.max(tilt(&tip)));
            }
        }
    }
    eprintln!(
        "worst over {} targets: {:.2e} m, {:.2e} rad",
        per_axis.pow(3),
        worst.0,
        worst.1
    );
}

#[test]
fn ik_tracks_a_random_target_sequence_warm_started_like_a_controller() {
    let mut solver = solver();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut q = READY.to_vec();
    for _ in 0..40 {
        let position: [f64; 3] = std::array::from_fn(|a| rng.random_range(BOX_MIN[a]..BOX_MAX[a]));
        let yaw = rng.random_range(-1.0..1.0);
        let target = IkTarget {
            position,
            tool_down: true,
            yaw: Some(yaw),
        };
        let solution = solver.solve(&q, &target).unwrap();
        assert!(solution.converged, "{target:?} from {q:?}: {solution:?}");
        let tip = solver.chain().forward(&solution.q);
        assert!(tilt(&tip) < 1f64.to_radians());
        let x_axis = axis(&tip, 0);
        let yaw_found = x_axis[1].atan2(x_axis[0]);
        assert!(
            (yaw_found - yaw).abs() < 1f64.to_radians(),
            "yaw {yaw_found} vs {yaw}"
        );
        assert!(within_limits(solver.chain(), &solution.q));
        q = solution.q;
    }
}

#[test]
fn unreachable_target_gives_the_closest_finite_pose_within_limits() {
    let mut solver = solver();
    let target = IkTarget::tool_down([2.0, 0.3, 0.4]);
    let start_error = {
        let tip = solver.chain().forward(&READY);
        (0..3)
            .map(|a| (tip.translation[a] - target.position[a]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let solution = solver.solve(&READY, &target).unwrap();
    assert!(!solution.converged);
    assert!(solution.q.iter().all(|v| v.is_finite()));
    assert!(solution.position_error.is_finite() && solution.orientation_error.is_finite());
    assert!(
        within_limits(solver.chain(), &solution.q),
        "{:?}",
        solution.q
    );
    // The arm reaches out: the TCP ends up at most ~0.86 m from the base axis (0.088 wrist
    // offset + the 0.7194 m shoulder-to-wrist maximum + slack), so the error cannot be below
    // |target| - 0.86 - 0.333 (shoulder height), and it must beat the start pose by far.
    let distance_to_target = (2.0_f64.powi(2) + 0.3_f64.powi(2)).sqrt();
    assert!(solution.position_error > distance_to_target - 1.2);
    assert!(
        solution.position_error < start_error - 0.3,
        "start {start_error} final {}",
        solution.position_error
    );
    let tip = solver.chain().forward(&solution.q);
    assert!(tip.translation[0] > 0.6, "tcp {:?}", tip.translation);
    // A target straight through the table far below stays finite as well.
    let below = solver
        .solve(&READY, &IkTarget::tool_down([0.5, 0.0, -3.0]))
        .unwrap();
    assert!(!below.converged && below.q.iter().all(|v| v.is_finite()));
    assert!(within_limits(solver.chain(), &below.q));
}

#[test]
fn solver_rejects_bad_inputs() {
    use herd_kinematics::KinematicsError;
    let mut solver = solver();
    let target = IkTarget::tool_down([0.5, 0.0, 0.2]);
    assert!(matches!(
        solver.solve(&[0.0; 6], &target),
        Err(KinematicsError::DimensionMismatch {
            expected: 7,
            found: 6,
            ..
        })
    ));
    let mut q = READY;
    q[2] = f64::NAN;
    assert!(matches!(
        solver.step(&q, &target),
        Err(KinematicsError::NonFinite { index: 2, .. })
    ));
    let bad = IkTarget::tool_down([0.5, f64::INFINITY, 0.2]);
    assert!(matches!(
        solver.solve(&READY, &bad),
        Err(KinematicsError::NonFinite { index: 1, .. })
    ));
    solver.set_settings(IkSettings {
        rest_posture: Some(vec![0.0; 3]),
        ..IkSettings::default()
    });
    let error = solver.solve(&READY, &target).unwrap_err();
    assert!(error.to_string().contains("rest_posture"), "{error}");
    solver.set_settings(IkSettings {
        dt: 0.0,
        ..IkSettings::default()
    });
    assert!(matches!(
        solver.step(&READY, &target),
        Err(KinematicsError::InvalidSetting { field: "dt", .. })
    ));
}

#[test]
fn step_respects_velocity_and_position_limits() {
    let mut solver = solver();
    let chain = solver.chain().clone();
    let dt = solver.settings().dt;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..30 {
        let q = random_posture(&chain, &mut rng);
        let position = [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.5..1.5),
        ];
        let dq = solver.step(&q, &IkTarget::tool_down(position)).unwrap();
        for (i, limit) in chain.limits().iter().enumerate() {
            let margin = solver.settings().limit_margin;
            let bound = limit.velocity * dt;
            let next = q[i] + dq[i];
            // Either inside the margined range, or (if the random start lay in the margin)
            // moving toward it.
            let inside = next >= limit.lower + margin - 1e-9 && next <= limit.upper - margin + 1e-9;
            let recovering = (q[i] < limit.lower + margin && dq[i] >= -1e-9)
                || (q[i] > limit.upper - margin && dq[i] <= 1e-9);
            assert!(inside || recovering, "joint {i}: q {} dq {}", q[i], dq[i]);
            assert!(
                dq[i].abs() <= bound + 1e-6,
                "joint {i}: |dq| {} > {bound}",
                dq[i]
            );
        }
    }
}

#[test]
fn bench_functions_report_converged_timings() {
    use herd_kinematics::bench::{grid_targets, ik_solve_time, ik_tracking_time, tracking_targets};
    let mut solver = solver();
    let report = ik_solve_time(&mut solver, &READY, &grid_targets(BOX_MIN, BOX_MAX, 2)).unwrap();
    assert_eq!((report.targets, report.converged), (8, 8));
    assert!(report.median_solve_us > 0.0 && report.p90_solve_us >= report.median_solve_us);
    assert!(report.max_position_error <= solver.settings().position_tolerance);
    let path = tracking_targets(BOX_MIN, BOX_MAX, 50, 0.02);
    let tracking = ik_tracking_time(&mut solver, &READY, &path).unwrap();
    assert_eq!(tracking.converged, 50);
    // Warm-started 2 cm moves need few steps.
    assert!(tracking.median_iterations <= 3.0, "{tracking:?}");
}

#[test]
fn results_do_not_depend_on_solver_history_and_solver_is_send_and_clone() {
    fn assert_send<T: Send>(_: &T) {}
    let mut used = solver();
    assert_send(&used);
    let target = IkTarget::tool_down([0.5, 0.1, 0.2]);
    for position in [[0.4, -0.2, 0.4], [0.6, 0.2, 0.05], [2.0, 0.0, 0.0]] {
        used.solve(&READY, &IkTarget::tool_down(position)).unwrap();
    }
    let after_history = used.solve(&READY, &target).unwrap();
    let fresh = solver().solve(&READY, &target).unwrap();
    let cloned = used.clone().solve(&READY, &target).unwrap();
    // Bit-identical: the environment's snapshot / restore determinism relies on it.
    assert_eq!(after_history, fresh);
    assert_eq!(cloned, fresh);
    let step_a = used.step(&READY, &target).unwrap();
    let step_b = solver().step(&READY, &target).unwrap();
    assert_eq!(step_a, step_b);
}

/// A necessary condition for a tool-down target to be reachable: link7's origin is 0.2104 m
/// above the TCP and the wrist centre 0.088 m from it horizontally, so the shoulder (0.333 m
/// up) to wrist distance is at least |(r − 0.088, z + 0.2104 − 0.333)|, with r the TCP's
/// distance from the base axis; the arm cannot make it longer than
/// |(0.316, 0.0825)| + |(0.0825, 0.384)| = 0.7194 m.
fn provably_unreachable(position: [f64; 3]) -> bool {
    let r = position[0].hypot(position[1]);
    let needed = (r - 0.088).hypot(position[2] + 0.2104 - 0.333);
    needed > 0.316_f64.hypot(0.0825) + 0.0825_f64.hypot(0.384)
}

#[test]
fn over_the_larger_fetch_like_box_every_target_converges_unless_provably_out_of_reach() {
    // x ∈ [0.35, 0.75], y ∈ [-0.3, 0.3], z ∈ [0.02, 0.45]: the far corners are beyond the
    // Panda's reach with the tool down; everything else must converge.
    let mut solver = solver();
    let (min, max) = ([0.35, -0.3, 0.02], [0.75, 0.3, 0.45]);
    let (mut converged, mut out_of_reach) = (0, 0);
    for target in herd_kinematics::bench::grid_targets(min, max, 6) {
        let solution = solver.solve(&READY, &target).unwrap();
        assert!(solution.q.iter().all(|v| v.is_finite()));
        assert!(within_limits(solver.chain(), &solution.q));
        if solution.converged {
            converged += 1;
            assert!(solution.position_error < 0.002 && solution.orientation_error < 0.0175);
        } else {
            out_of_reach += 1;
            assert!(
                provably_unreachable(target.position),
                "reachable target {:?} not converged: {solution:?}",
                target.position
            );
            // The closest pose is close: the far corners miss by centimetres, not decimetres.
            assert!(solution.position_error < 0.1, "{solution:?}");
        }
    }
    eprintln!("{converged} converged, {out_of_reach} provably out of reach");
    assert!(converged > 150);
}
