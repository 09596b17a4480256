//! The driving track and its hand-coded demonstrator.

use herd_core::{ActionSpace, Env, Policy, Step};
use herd_envs::driving::{
    OBS_RANGE_FINDERS, OBS_SPEED_X, OBS_TRACK_POS, OBSERVATION_DIM, RANGE_MAX, SPEED_SCALE,
};
use herd_envs::{DrivingConfig, DrivingTrack, HandCodedDriver};

/// Runs `policy` for one episode from `reset(Some(seed))`; returns the steps.
fn run(env: &mut DrivingTrack, policy: &mut dyn Policy, seed: u64) -> Vec<Step> {
    let mut obs = env.reset(Some(seed));
    policy.reset();
    let mut action = [0.0f32; 3];
    let mut steps = Vec::new();
    loop {
        policy.act(&obs, &mut action);
        let step = env.step(&action);
        obs = step.obs.clone();
        let done = step.done();
        steps.push(step);
        if done {
            return steps;
        }
    }
}

struct Constant([f32; 3]);
impl Policy for Constant {
    fn act(&mut self, _obs: &herd_core::GoalObs, action: &mut [f32]) {
        action.copy_from_slice(&self.0);
    }
}

#[test]
fn spec_and_observation_dimensions() {
    let mut env = DrivingTrack::new(DrivingConfig::default(), 0).unwrap();
    assert_eq!(env.spec().observation_dim, OBSERVATION_DIM);
    assert_eq!(env.spec().goal_dim, 0);
    assert_eq!(
        env.spec().action,
        ActionSpace::Continuous { dim: 3, max_u: 1.0 }
    );
    assert_eq!(env.spec().max_episode_steps, 1000);
    let obs = env.reset(Some(1));
    assert_eq!(obs.observation.len(), OBSERVATION_DIM);
    assert!(obs.achieved_goal.is_empty() && obs.desired_goal.is_empty());
    assert!(
        obs.observation
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-6)
    );
    // The outermost range finders (right, left) span the track width on the straight.
    let width = obs.observation[OBS_RANGE_FINDERS] + obs.observation[OBS_RANGE_FINDERS + 18];
    let heading_error = env.car().heading.abs();
    assert!(
        (f64::from(width) * RANGE_MAX * heading_error.cos() - 12.0).abs() < 1e-3,
        "{width}"
    );
    assert!((f64::from(obs.observation[OBS_SPEED_X]) * SPEED_SCALE - 8.0).abs() < 1e-5);
}

#[test]
fn demonstrator_completes_a_lap_on_its_side_at_low_speed() {
    let config = DrivingConfig::default();
    let mut env = DrivingTrack::new(config, 0).unwrap();
    let mut driver = HandCodedDriver::new(&config);
    let steps = run(&mut env, &mut driver, 3);
    let last = steps.last().unwrap();
    assert!(
        !steps.iter().any(|s| s.terminated),
        "the demonstrator left the track or stalled"
    );
    assert!(last.truncated && steps.len() == config.max_steps);
    assert!(
        last.info.is_success && env.laps() >= 1.0,
        "laps {}",
        env.laps()
    );
    let lap_step = steps.iter().position(|s| s.info.is_success).unwrap();
    // Lane preference: on the target side for the whole run after settling.
    let positions: Vec<f32> = steps[50..]
        .iter()
        .map(|s| s.obs.observation[OBS_TRACK_POS])
        .collect();
    let mean = positions.iter().sum::<f32>() / positions.len() as f32;
    assert!((mean - 0.5).abs() < 0.1, "mean track position {mean}");
    assert!(
        positions.iter().all(|&p| p > 0.2 && p < 0.8),
        "left its side"
    );
    // Low speed: within 1 km/h of 40 km/h after accelerating.
    for step in &steps[100..] {
        let kmh = f64::from(step.obs.observation[OBS_SPEED_X]) * SPEED_SCALE * 3.6;
        assert!((kmh - 40.0).abs() < 1.0, "{kmh} km/h");
    }
    eprintln!(
        "demonstrator: lap after {lap_step} steps, return {:.1}, mean track position {mean:.3}",
        steps.iter().map(|s| s.reward).sum::<f32>()
    );
}

#[test]
fn a_faster_driver_beats_the_demonstrator() {
    let config = DrivingConfig::default();
    let mut env = DrivingTrack::new(config, 0).unwrap();
    let demo_return: f32 = run(&mut env, &mut HandCodedDriver::new(&config), 4)
        .iter()
        .map(|s| s.reward)
        .sum();
    let mut fast = HandCodedDriver {
        target_speed: 60.0 / 3.6,
        target_track_pos: 0.0,
        ..HandCodedDriver::new(&config)
    };
    let fast_steps = run(&mut env, &mut fast, 4);
    assert!(!fast_steps.iter().any(|s| s.terminated));
    let fast_return: f32 = fast_steps.iter().map(|s| s.reward).sum();
    assert!(
        fast_return > 1.3 * demo_return,
        "fast {fast_return} vs demonstrator {demo_return}"
    );
}

#[test]
fn driving_straight_into_the_wall_terminates() {
    let mut env = DrivingTrack::new(DrivingConfig::default(), 0).unwrap();
    let steps = run(&mut env, &mut Constant([0.0, 1.0, -1.0]), 5);
    let last = steps.last().unwrap();
    assert!(last.terminated && !last.truncated);
    assert!(last.obs.observation[OBS_TRACK_POS].abs() > 1.0);
    assert!(steps.len() < 200, "{} steps", steps.len());
    // The penalty lands on the terminating step.
    assert!(last.reward < -5.0);
    assert!(!last.info.is_success);
}

#[test]
fn stopping_terminates_after_the_grace_period() {
    let config = DrivingConfig::default();
    let mut env = DrivingTrack::new(config, 0).unwrap();
    let steps = run(&mut env, &mut Constant([0.0, -1.0, 1.0]), 6);
    let last = steps.last().unwrap();
    assert!(last.terminated);
    assert_eq!(
        steps.len(),
        config.grace_steps + 1,
        "8 m/s stops within the 2 s grace period"
    );
    assert!(last.obs.observation[OBS_TRACK_POS].abs() <= 1.0);
    assert_eq!(env.car().speed, 0.0);
}

#[test]
fn same_seed_same_trajectory() {
    let config = DrivingConfig {
        random_start_position: true,
        ..DrivingConfig::default()
    };
    let trajectory = |seed| {
        let mut env = DrivingTrack::new(config, 42).unwrap();
        let mut observations = vec![env.reset(Some(seed)).observation];
        for t in 0..200 {
            let step = env.step(&[(t as f32 * 0.05).sin() * 0.3, 0.2, -1.0]);
            let done = step.done();
            observations.push(step.obs.observation);
            if done {
                break;
            }
        }
        observations
    };
    assert_eq!(trajectory(7), trajectory(7));
    assert_ne!(trajectory(7), trajectory(8));
}

#[test]
fn non_finite_actions_are_harmless() {
    let mut nan = DrivingTrack::new(DrivingConfig::default(), 0).unwrap();
    let mut released = nan.clone();
    nan.reset(Some(9));
    released.reset(Some(9));
    for _ in 0..10 {
        let a = nan.step(&[f32::NAN, f32::INFINITY, f32::NAN]);
        let b = released.step(&[0.0, -1.0, -1.0]);
        assert_eq!(a, b);
        assert!(a.obs.observation.iter().all(|v| v.is_finite()));
    }
    let short = nan.step(&[]);
    assert!(short.obs.observation.iter().all(|v| v.is_finite()));
    assert!(
        DrivingTrack::new(
            DrivingConfig {
                dt: f64::NAN,
                ..DrivingConfig::default()
            },
            0
        )
        .is_err()
    );
    let narrow = DrivingConfig {
        track: herd_envs::TrackGeometry {
            corner_radius: 5.0,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(DrivingTrack::new(narrow, 0).is_err());
}
