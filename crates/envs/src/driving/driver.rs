//! The hand-coded driver: Zuo et al.'s one-side, low-speed demonstrator (docs/zuo.md).

use herd_core::{GoalObs, Policy};

use super::env::{DrivingConfig, OBS_ANGLE, OBS_SPEED_X, OBS_TRACK_POS, SPEED_SCALE};

/// Zuo et al.'s imperfect demonstrator: a hand-coded driver that keeps to one side of the lane
/// at a low speed, reading only the observation of [`super::DrivingTrack`].
///
/// Steering aims the car at a point `lookahead` metres ahead on the target line
/// `target_track_pos` (positive: left of the axis, the inside of this counter-clockwise track):
/// steer angle = `steer_gain` × (atan(lateral error / lookahead) + angle to the track axis).
/// Speed is held at `target_speed` with a proportional pedal. Deterministic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandCodedDriver {
    /// Target track position in `[-1, 1]`. Default 0.5 (left half of the lane).
    pub target_track_pos: f64,
    /// Target speed, m/s. Default 40 km/h (11.1 m/s), well below what the track allows.
    pub target_speed: f64,
    /// Look-ahead distance of the steering, m. Default 10.
    pub lookahead: f64,
    /// Steering gain, rad of steer per rad of heading error. Default 1.5.
    pub steer_gain: f64,
    /// Pedal per m/s of speed error. Default 0.5.
    pub speed_gain: f64,
    /// Steering angle at steer = 1 and half width of the track, from the environment's config.
    pub max_steer: f64,
    /// Half width of the track, m, from the environment's config (see `max_steer`).
    pub half_width: f64,
}

impl HandCodedDriver {
    /// The default driver for an environment built with `config`.
    pub fn new(config: &DrivingConfig) -> Self {
        HandCodedDriver {
            target_track_pos: 0.5,
            target_speed: 40.0 / 3.6,
            lookahead: 10.0,
            steer_gain: 1.5,
            speed_gain: 0.5,
            max_steer: config.max_steer,
            half_width: config.track.half_width(),
        }
    }
}

impl Default for HandCodedDriver {
    fn default() -> Self {
        Self::new(&DrivingConfig::default())
    }
}

impl Policy for HandCodedDriver {
    fn act(&mut self, obs: &GoalObs, action: &mut [f32]) {
        let read = |index: usize| obs.observation.get(index).map_or(0.0, |&v| f64::from(v));
        let angle = read(OBS_ANGLE) * std::f64::consts::PI;
        let track_pos = read(OBS_TRACK_POS);
        let speed = read(OBS_SPEED_X) * SPEED_SCALE;
        let lateral_error = (self.target_track_pos - track_pos) * self.half_width;
        let heading_error = (lateral_error / self.lookahead).atan() + angle;
        let steer = (self.steer_gain * heading_error / self.max_steer).clamp(-1.0, 1.0);
        let pedal = self.speed_gain * (self.target_speed - speed);
        let throttle = pedal.clamp(0.0, 1.0);
        let brake = (-pedal).clamp(0.0, 1.0);
        for (slot, value) in action
            .iter_mut()
            .zip([steer, 2.0 * throttle - 1.0, 2.0 * brake - 1.0])
        {
            *slot = value as f32;
        }
    }
}
