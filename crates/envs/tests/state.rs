//! Exported states continue bit for bit, and states that do not fit are refused.

use herd_core::Env;
use herd_envs::{BitFlip, DrivingConfig, DrivingTrack, EnvState, Pendulum};

/// Runs `episodes` episodes of `steps` fixed actions and returns every observation value.
fn trace(env: &mut dyn Env, action: &[f32], episodes: usize, steps: usize) -> Vec<f32> {
    let mut out = Vec::new();
    for _ in 0..episodes {
        out.extend(env.reset(None).observation);
        for _ in 0..steps {
            let step = env.step(action);
            let done = step.done();
            out.push(step.reward);
            out.extend(step.obs.observation);
            if done {
                break;
            }
        }
    }
    out
}

#[test]
fn an_imported_state_continues_exactly_as_the_original() {
    // Mid-episode exports: the continuation (this episode's rest, then new episodes drawn
    // from the generator) must be identical.
    let mut a = Pendulum::new(3);
    a.reset(None);
    a.step(&[0.5]);
    let state = a.export_state();
    let mut b = Pendulum::new(99);
    b.import_state(&state).unwrap();
    assert_eq!(trace(&mut a, &[1.0], 3, 20), trace(&mut b, &[1.0], 3, 20));

    let mut a = BitFlip::new(7, 1).unwrap();
    a.reset(None);
    a.step(&[2.0]);
    let mut b = BitFlip::new(7, 50).unwrap();
    b.import_state(&a.export_state()).unwrap();
    assert_eq!(trace(&mut a, &[3.0], 4, 7), trace(&mut b, &[3.0], 4, 7));

    let config = DrivingConfig {
        max_steps: 30,
        ..DrivingConfig::default()
    };
    let mut a = DrivingTrack::new(config, 4).unwrap();
    a.reset(None);
    a.step(&[0.1, 0.5, 0.0]);
    let mut b = DrivingTrack::new(config, 8).unwrap();
    b.import_state(&a.export_state()).unwrap();
    let action = [0.2, 0.6, 0.0];
    assert_eq!(trace(&mut a, &action, 2, 30), trace(&mut b, &action, 2, 30));
}

#[test]
fn states_that_do_not_fit_are_refused_naming_the_environment() {
    let good = BitFlip::new(4, 0).unwrap().export_state();
    let mut env = BitFlip::new(5, 0).unwrap();
    let err = env.import_state(&good).unwrap_err().to_string();
    assert!(
        err.contains("bit_flip") && err.contains("expected 10"),
        "{err}"
    );
    let mut env = BitFlip::new(4, 0).unwrap();
    let mut not_a_bit = good.clone();
    not_a_bit.values[2] = 0.5;
    assert!(env.import_state(&not_a_bit).is_err());

    let mut pendulum = Pendulum::new(0);
    let nan = EnvState {
        values: vec![f64::NAN, 0.0],
        ..pendulum.export_state()
    };
    let err = pendulum.import_state(&nan).unwrap_err().to_string();
    assert!(
        err.contains("pendulum") && err.contains("not finite"),
        "{err}"
    );
    let long = EnvState {
        steps: 10_000,
        ..pendulum.export_state()
    };
    assert!(pendulum.import_state(&long).is_err());

    let mut car = DrivingTrack::new(DrivingConfig::default(), 0).unwrap();
    let mut reverse = car.export_state();
    reverse.values[3] = -1.0;
    let err = car.import_state(&reverse).unwrap_err().to_string();
    assert!(
        err.contains("driving_track") && err.contains("negative"),
        "{err}"
    );
}
