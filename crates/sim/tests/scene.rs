//! The scene description (for recordings) and the PNG still.

mod common;

use common::*;
use herd_core::Env;
use herd_sim::{ShapeKind, Task, VecEnv};

#[test]
fn scene_lists_links_fingers_table_objects_and_goals() {
    let mut env = env(Task::Stack);
    env.reset(Some(1));
    let scene = env.scene();
    let names: Vec<&str> = scene.entities.iter().map(|e| e.name.as_str()).collect();
    for name in [
        "panda_link0",
        "panda_link7",
        "panda_hand",
        "panda_leftfinger",
        "panda_rightfinger",
        "table",
        "floor",
        "object_0",
        "object_1",
        "goal_0",
        "goal_1",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    let object = scene
        .entities
        .iter()
        .find(|e| e.name == "object_1")
        .unwrap();
    let p = env.object_positions()[1];
    assert!(
        (0..3).all(|k| (object.translation[k] - p[k]).abs() < 1e-6),
        "object pose {object:?} vs {p:?}"
    );
    assert!(
        matches!(object.kind, ShapeKind::Box { half_extents } if (half_extents[0] - 0.025).abs() < 1e-6)
    );
    // Plain data: it serialises to JSON with tagged shape kinds.
    let json = serde_json::to_string(&scene).unwrap();
    assert!(
        json.contains("\"type\":\"box\"")
            && json.contains("\"type\":\"cylinder\"")
            && json.contains("\"name\":\"goal_0\"")
    );
    // The hand in the scene is where the env says the tool is (TCP 0.1034 m along the hand z).
    let hand = scene
        .entities
        .iter()
        .find(|e| e.name == "panda_hand")
        .unwrap();
    let g = env.gripper_position();
    assert!(
        distance([hand.translation[0], hand.translation[1], g[2]], g) < 0.01,
        "hand {hand:?} vs tool {g:?}"
    );
}

#[test]
fn png_still_is_written_and_shows_the_state() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let mut env = env(Task::PickPlace);
    env.reset(Some(1));
    let first = dir.join("still_a.png");
    env.render_png(&first).unwrap();
    env.reset(Some(2));
    let second = dir.join("still_b.png");
    env.render_png(&second).unwrap();
    let a = std::fs::read(&first).unwrap();
    let b = std::fs::read(&second).unwrap();
    assert_eq!(&a[1..4], b"PNG");
    assert!(a.len() > 2000, "{} bytes", a.len());
    assert_ne!(a, b, "another block position gives another picture");
    let err = env
        .render_png(std::path::Path::new("/nonexistent/dir/x.png"))
        .unwrap_err();
    assert!(err.to_string().contains("/nonexistent/dir/x.png"), "{err}");
}

#[test]
fn vec_env_matches_sequential_envs_whatever_the_thread_count() {
    let config = config(Task::Push);
    let mut one = VecEnv::new(&config, 3, 1).unwrap();
    let mut two = VecEnv::new(&config, 3, 2).unwrap();
    let mut single = herd_sim::ArmEnv::new(config.clone()).unwrap();
    assert_eq!(one.reset_all(10), two.reset_all(10));
    single.reset(Some(11));
    let mut lcg = Lcg(3);
    for _ in 0..20 {
        let actions = lcg.action(12);
        let a = one.step(&actions).unwrap();
        let b = two.step(&actions).unwrap();
        assert_eq!(a, b);
        assert_eq!(single.step(&actions[4..8]), a[1]);
    }
    assert!(one.step(&[0.0; 4]).is_err());
}
