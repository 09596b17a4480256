//! The driving-track environment: car, sensors, reward and episode end.

use std::f64::consts::PI;

use herd_core::{ActionSpace, Env, EnvSpec, GoalObs, Info, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::track::TrackGeometry;
use crate::EnvError;
use crate::state::{EnvState, check_values};

/// Number of range finders (TORCS's `track` sensors), spread over ±90° every 10°.
pub const RANGE_FINDERS: usize = 19;
/// Range of the range finders, m (TORCS: 200 m); readings are divided by it.
pub const RANGE_MAX: f64 = 200.0;
/// Speeds in the observation are divided by this, m/s.
pub const SPEED_SCALE: f64 = 50.0;
/// Observation layout (all normalised):
/// `[0]` angle between track axis and car heading / π (positive: the track points left of the
/// car); `[1..=19]` range finders from -90° (right) to +90° (left) / 200 m; `[20]` track
/// position (lateral offset / half width, positive left, |.| > 1 off track); `[21]` speed
/// along the car axis / 50 m/s; `[22]` lateral speed / 50 m/s (positive left); `[23]` yaw rate,
/// rad/s; `[24..=27]` wheel rolling speeds (front-left, front-right, rear-left, rear-right) /
/// 50 m/s.
pub const OBSERVATION_DIM: usize = 28;
/// Index of the heading angle to the track axis, divided by π.
pub const OBS_ANGLE: usize = 0;
/// Index of the first of the [`RANGE_FINDERS`] range finders (distance to the track edge / 200 m).
pub const OBS_RANGE_FINDERS: usize = 1;
/// Index of the track position: lateral offset / half width, positive left, beyond ±1 off track.
pub const OBS_TRACK_POS: usize = 20;
/// Index of the speed along the car's axis / 50 m/s.
pub const OBS_SPEED_X: usize = 21;
/// Index of the lateral speed / 50 m/s, positive left.
pub const OBS_SPEED_Y: usize = 22;
/// Index of the yaw rate, rad/s.
pub const OBS_YAW_RATE: usize = 23;
/// Index of the first of the four wheel rolling speeds / 50 m/s (FL, FR, RL, RR).
pub const OBS_WHEEL_SPEEDS: usize = 24;

/// Parameters of [`DrivingTrack`]. Units are SI unless stated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrivingConfig {
    /// The track's shape.
    pub track: TrackGeometry,
    /// Step time, s. Default 0.1.
    pub dt: f64,
    /// Steps after which the episode is `truncated`. Default 1000 (100 s, more than a lap at the
    /// hand-coded driver's 40 km/h).
    pub max_steps: usize,
    /// Distance from the centre of mass to the front / rear axle, m. Default 1.2 / 1.4.
    pub front_axle: f64,
    /// Distance from the centre of mass to the rear axle, m (see `front_axle`). Default 1.4.
    pub rear_axle: f64,
    /// Half the distance between left and right wheels, m. Default 0.8.
    pub half_track_width: f64,
    /// Steering angle at steer = ±1, rad. Default 0.366 (21°, TORCS's steer lock).
    pub max_steer: f64,
    /// Acceleration at full throttle before drag, m/s². Default 4.
    pub engine_acceleration: f64,
    /// Deceleration at full brake, m/s². Default 9.
    pub brake_deceleration: f64,
    /// Aerodynamic drag, deceleration per (m/s)², 1/m. Default 0.0011 (top speed ≈ 59 m/s).
    pub drag: f64,
    /// Rolling resistance while moving, m/s². Default 0.1.
    pub rolling_resistance: f64,
    /// Lateral grip: largest lateral acceleration, m/s². Default 9. Above it the car runs
    /// wide (its path curvature is capped at `grip / v²`).
    pub grip: f64,
    /// Speed at reset, m/s. Default 8.
    pub start_speed: f64,
    /// Reset draws the lateral offset uniformly in ±this fraction of the half width. Default 0.2.
    pub start_lateral_spread: f64,
    /// Reset draws the heading offset uniformly in ±this, rad. Default 0.05.
    pub start_heading_spread: f64,
    /// Reset places the car at a uniformly drawn arc length instead of the start line.
    /// Default false.
    pub random_start_position: bool,
    /// Below this speed, km/h, the episode is `terminated` (after the grace period). Default 5.
    pub min_speed_kmh: f64,
    /// Steps after reset during which low speed does not terminate. Default 20.
    pub grace_steps: usize,
    /// Subtracted from the reward of a terminating step (off track or too slow), in reward units
    /// (m). Default 10.
    pub termination_penalty: f64,
}

impl Default for DrivingConfig {
    fn default() -> Self {
        DrivingConfig {
            track: TrackGeometry::default(),
            dt: 0.1,
            max_steps: 1000,
            front_axle: 1.2,
            rear_axle: 1.4,
            half_track_width: 0.8,
            max_steer: 0.366,
            engine_acceleration: 4.0,
            brake_deceleration: 9.0,
            drag: 0.0011,
            rolling_resistance: 0.1,
            grip: 9.0,
            start_speed: 8.0,
            start_lateral_spread: 0.2,
            start_heading_spread: 0.05,
            random_start_position: false,
            min_speed_kmh: 5.0,
            grace_steps: 20,
            termination_penalty: 10.0,
        }
    }
}

impl DrivingConfig {
    /// Checks every field's domain; the error names the field, its value and the domain.
    pub fn validate(&self) -> Result<(), EnvError> {
        let invalid = |field, value: f64, expected| {
            Err(EnvError::InvalidConfig {
                env: "driving_track",
                field,
                value,
                expected,
            })
        };
        let track = &self.track;
        for (field, value) in [
            ("track.half_x", track.half_x),
            ("track.half_y", track.half_y),
            ("track.width", track.width),
            ("dt", self.dt),
            ("front_axle", self.front_axle),
            ("rear_axle", self.rear_axle),
            ("max_steer", self.max_steer),
            ("grip", self.grip),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return invalid(field, value, "a finite value > 0");
            }
        }
        if !(track.corner_radius.is_finite() && track.corner_radius > track.half_width()) {
            return invalid(
                "track.corner_radius",
                track.corner_radius,
                "finite and larger than half the width",
            );
        }
        for (field, value) in [
            ("half_track_width", self.half_track_width),
            ("engine_acceleration", self.engine_acceleration),
            ("brake_deceleration", self.brake_deceleration),
            ("drag", self.drag),
            ("rolling_resistance", self.rolling_resistance),
            ("start_speed", self.start_speed),
            ("start_lateral_spread", self.start_lateral_spread),
            ("start_heading_spread", self.start_heading_spread),
            ("min_speed_kmh", self.min_speed_kmh),
            ("termination_penalty", self.termination_penalty),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return invalid(field, value, "a finite value >= 0");
            }
        }
        if self.max_steps == 0 {
            return invalid("max_steps", 0.0, "at least 1");
        }
        Ok(())
    }
}

/// State of the car (centre of mass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarState {
    /// Position of the centre of mass in the plane of the track, x, m.
    pub x: f64,
    /// Position of the centre of mass in the plane of the track, y, m.
    pub y: f64,
    /// Direction of the car's axis, rad.
    pub heading: f64,
    /// Speed of the centre of mass, m/s (never negative: no reverse gear).
    pub speed: f64,
    /// Slip angle between the velocity and the car's axis, rad.
    pub slip_angle: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Front wheel steering angle, rad.
    pub steer_angle: f64,
}

/// A 2-D stand-in for Zuo et al.'s TORCS testbed: a kinematic bicycle car with a grip limit on
/// a closed [`TrackGeometry`], TORCS-like sensors, no physics engine.
///
/// * Actions ([`ActionSpace::Continuous`], dim 3, `max_u` 1): steer in `[-1, 1]` (positive
///   left, times `max_steer`), accel and brake in `[-1, 1]` mapped to pedals `(a + 1) / 2` in
///   `[0, 1]`. Values are clipped; a non-finite steer is 0 and a non-finite (or missing) pedal
///   is released (pedal 0).
/// * Dynamics per step (explicit Euler, `dt`): slip angle `β = atan(l_r / (l_f + l_r) tan δ)`,
///   path curvature `sin β / l_r` capped at `grip / v²`, yaw rate `v × curvature`, position
///   moves along heading + β, speed changes by throttle − brake − drag v² − rolling.
/// * Reward: Zuo et al.'s `V_x cos θ` (speed along the car axis times the cosine of the angle
///   to the track axis) times `dt`, i.e. metres of progress along the track axis in the step;
///   a terminating step also loses `termination_penalty`.
/// * `terminated` when off track (|track position| > 1) or, after `grace_steps`, slower than
///   `min_speed_kmh`; otherwise `truncated` at `max_steps`. `is_success` once the car has
///   covered a full lap of net forward progress.
///
/// Observation: see [`OBSERVATION_DIM`] (28 values, TORCS's 29 without speed Z and rpm, with
/// yaw rate). No goals.
#[derive(Debug, Clone)]
pub struct DrivingTrack {
    config: DrivingConfig,
    spec: EnvSpec,
    rng: ChaCha8Rng,
    car: CarState,
    /// Arc length of the car's projection at the last step.
    last_s: f64,
    /// Net forward distance along the axis since reset, m.
    progress: f64,
    steps: usize,
}

impl DrivingTrack {
    /// A track environment with the given settings, seeded with `seed`; fails when `config` does not validate.
    pub fn new(config: DrivingConfig, seed: u64) -> Result<Self, EnvError> {
        config.validate()?;
        let spec = EnvSpec {
            name: "driving_track".into(),
            observation_dim: OBSERVATION_DIM,
            goal_dim: 0,
            action: ActionSpace::Continuous { dim: 3, max_u: 1.0 },
            max_episode_steps: config.max_steps,
        };
        let (point, heading) = config.track.point_at(0.0, 0.0);
        let car = CarState {
            x: point[0],
            y: point[1],
            heading,
            speed: config.start_speed,
            slip_angle: 0.0,
            yaw_rate: 0.0,
            steer_angle: 0.0,
        };
        Ok(DrivingTrack {
            config,
            spec,
            rng: ChaCha8Rng::seed_from_u64(seed),
            car,
            last_s: 0.0,
            progress: 0.0,
            steps: 0,
        })
    }

    /// The environment's settings.
    pub fn config(&self) -> &DrivingConfig {
        &self.config
    }
    /// The car's current state.
    pub fn car(&self) -> &CarState {
        &self.car
    }
    /// Net forward distance along the track axis since the last reset, m.
    pub fn progress(&self) -> f64 {
        self.progress
    }
    /// Laps of net forward progress since the last reset.
    pub fn laps(&self) -> f64 {
        self.progress / self.config.track.length()
    }
    /// Steps taken since the last reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The whole state: generator, values `[x, y, heading, speed, slip_angle, yaw_rate,
    /// steer_angle, last_s, progress]`, steps.
    pub fn export_state(&self) -> EnvState {
        let c = &self.car;
        EnvState {
            rng: self.rng.clone(),
            values: vec![
                c.x,
                c.y,
                c.heading,
                c.speed,
                c.slip_angle,
                c.yaw_rate,
                c.steer_angle,
                self.last_s,
                self.progress,
            ],
            steps: self.steps,
        }
    }

    /// Restores a state of [`DrivingTrack::export_state`] (finite values, a speed that is not
    /// negative, `steps` within `max_steps`).
    pub fn import_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        check_values("driving_track", state, 9)?;
        let v = &state.values;
        let invalid = |reason: String| EnvError::InvalidState {
            env: "driving_track",
            reason,
        };
        if v[3] < 0.0 {
            return Err(invalid(format!("speed {} is negative", v[3])));
        }
        if state.steps > self.config.max_steps {
            return Err(invalid(format!(
                "steps {} exceed max_steps {}",
                state.steps, self.config.max_steps
            )));
        }
        self.rng = state.rng.clone();
        self.car = CarState {
            x: v[0],
            y: v[1],
            heading: v[2],
            speed: v[3],
            slip_angle: v[4],
            yaw_rate: v[5],
            steer_angle: v[6],
        };
        self.last_s = v[7];
        self.progress = v[8];
        self.steps = state.steps;
        Ok(())
    }

    /// Places the car (tests, resets to recorded states); restarts the step count and progress.
    pub fn set_car(&mut self, car: CarState) -> GoalObs {
        self.car = car;
        self.last_s = self.config.track.project([car.x, car.y]).s;
        self.progress = 0.0;
        self.steps = 0;
        self.observe()
    }

    /// The car at arc length `s`, lateral offset `lateral` (m, positive left), heading offset
    /// `heading_offset` from the track axis (positive left), moving at `speed`.
    pub fn car_on_track(&self, s: f64, lateral: f64, heading_offset: f64, speed: f64) -> CarState {
        let (point, heading) = self.config.track.point_at(s, lateral);
        CarState {
            x: point[0],
            y: point[1],
            heading: heading + heading_offset,
            speed,
            slip_angle: 0.0,
            yaw_rate: 0.0,
            steer_angle: 0.0,
        }
    }

    fn observe(&self) -> GoalObs {
        let track = &self.config.track;
        let car = &self.car;
        let point = track.project([car.x, car.y]);
        let mut observation = vec![0.0f32; OBSERVATION_DIM];
        let angle = wrap_angle(point.heading - car.heading);
        observation[OBS_ANGLE] = (angle / PI) as f32;
        for i in 0..RANGE_FINDERS {
            let relative = (-90.0 + 10.0 * i as f64).to_radians();
            let distance = track.ray_to_edge([car.x, car.y], car.heading + relative, RANGE_MAX);
            observation[OBS_RANGE_FINDERS + i] = (distance / RANGE_MAX) as f32;
        }
        observation[OBS_TRACK_POS] = (point.lateral / track.half_width()) as f32;
        observation[OBS_SPEED_X] = (car.speed * car.slip_angle.cos() / SPEED_SCALE) as f32;
        observation[OBS_SPEED_Y] = (car.speed * car.slip_angle.sin() / SPEED_SCALE) as f32;
        observation[OBS_YAW_RATE] = car.yaw_rate as f32;
        // Rolling speeds: the front wheels roll along the steered direction, inner wheels slower.
        let longitudinal = car.speed * car.slip_angle.cos();
        let front = longitudinal / car.steer_angle.cos();
        let spread = car.yaw_rate * self.config.half_track_width;
        for (k, speed) in [
            front - spread,
            front + spread,
            longitudinal - spread,
            longitudinal + spread,
        ]
        .into_iter()
        .enumerate()
        {
            observation[OBS_WHEEL_SPEEDS + k] = (speed / SPEED_SCALE) as f32;
        }
        GoalObs {
            observation,
            achieved_goal: Vec::new(),
            desired_goal: Vec::new(),
        }
    }
}

/// Wraps an angle into `[-π, π)`.
fn wrap_angle(angle: f64) -> f64 {
    (angle + PI).rem_euclid(2.0 * PI) - PI
}

/// Pedal in `[0, 1]` from an action in `[-1, 1]`; non-finite or missing: released.
fn pedal(action: Option<f32>) -> f64 {
    match action {
        Some(value) if value.is_finite() => (f64::from(value.clamp(-1.0, 1.0)) + 1.0) / 2.0,
        _ => 0.0,
    }
}

impl Env for DrivingTrack {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let config = self.config;
        let s = if config.random_start_position {
            self.rng.random_range(0.0..config.track.length())
        } else {
            0.0
        };
        let lateral_limit = config.start_lateral_spread * config.track.half_width();
        let heading_limit = config.start_heading_spread;
        let lateral = if lateral_limit > 0.0 {
            self.rng.random_range(-lateral_limit..=lateral_limit)
        } else {
            0.0
        };
        let heading = if heading_limit > 0.0 {
            self.rng.random_range(-heading_limit..=heading_limit)
        } else {
            0.0
        };
        let car = self.car_on_track(s, lateral, heading, config.start_speed);
        self.set_car(car)
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let config = self.config;
        let steer = action
            .first()
            .copied()
            .filter(|v| v.is_finite())
            .unwrap_or(0.0)
            .clamp(-1.0, 1.0);
        let throttle = pedal(action.get(1).copied());
        let brake = pedal(action.get(2).copied());
        let dt = config.dt;
        let car = &mut self.car;

        // Lateral: kinematic bicycle, curvature capped by the grip limit.
        let steer_angle = f64::from(steer) * config.max_steer;
        let wheelbase = config.front_axle + config.rear_axle;
        let mut slip_angle = (config.rear_axle / wheelbase * steer_angle.tan()).atan();
        let mut curvature = slip_angle.sin() / config.rear_axle;
        let speed = car.speed;
        if speed > 0.0 && curvature.abs() * speed * speed > config.grip {
            curvature = (config.grip / (speed * speed)).copysign(curvature);
            slip_angle = (curvature * config.rear_axle).clamp(-1.0, 1.0).asin();
        }
        let yaw_rate = speed * curvature;
        car.x += speed * (car.heading + slip_angle).cos() * dt;
        car.y += speed * (car.heading + slip_angle).sin() * dt;
        car.heading = wrap_angle(car.heading + yaw_rate * dt);
        car.slip_angle = slip_angle;
        car.yaw_rate = yaw_rate;
        car.steer_angle = steer_angle;

        // Longitudinal: throttle, brake, drag, rolling resistance; no reverse.
        let moving = if speed > 0.0 { 1.0 } else { 0.0 };
        let acceleration = throttle * config.engine_acceleration
            - moving * (brake * config.brake_deceleration + config.rolling_resistance)
            - config.drag * speed * speed;
        car.speed = (speed + acceleration * dt).max(0.0);
        self.steps += 1;

        let track = &config.track;
        let point = track.project([car.x, car.y]);
        let length = track.length();
        self.progress += (point.s - self.last_s + length / 2.0).rem_euclid(length) - length / 2.0;
        self.last_s = point.s;
        let angle = wrap_angle(point.heading - car.heading);
        let speed_x = car.speed * car.slip_angle.cos();
        let mut reward = speed_x * angle.cos() * dt;
        let off_track = point.lateral.abs() > track.half_width();
        let too_slow = self.steps > config.grace_steps && car.speed * 3.6 < config.min_speed_kmh;
        let terminated = off_track || too_slow;
        if terminated {
            reward -= config.termination_penalty;
        }
        Step {
            obs: self.observe(),
            reward: reward as f32,
            terminated,
            truncated: !terminated && self.steps >= config.max_steps,
            info: Info {
                is_success: self.progress >= length,
                diverged: false,
            },
        }
    }
}
