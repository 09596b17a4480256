//! The driving track: geometry, the car environment and the hand-coded demonstrator.

mod driver;
mod env;
mod track;

pub use driver::HandCodedDriver;
pub use env::{
    CarState, DrivingConfig, DrivingTrack, OBS_ANGLE, OBS_RANGE_FINDERS, OBS_SPEED_X, OBS_SPEED_Y,
    OBS_TRACK_POS, OBS_WHEEL_SPEEDS, OBS_YAW_RATE, OBSERVATION_DIM, RANGE_FINDERS, RANGE_MAX,
    SPEED_SCALE,
};
pub use track::{TrackGeometry, TrackPoint};
