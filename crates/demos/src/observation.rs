//! Reading the Fetch observation layout of herd-sim (docs/fetch-tasks.md), for `n` objects:
//! `[grip_pos(3), object_pos(3n), object_rel_pos(3n), fingers(2), object_rot(3n),
//! object_velp(3n), object_velr(3n), grip_velp(3), finger_vel(2)]`; Reach:
//! `[grip_pos(3), fingers(2), grip_velp(3), finger_vel(2)]`. Velocities are per step (m per
//! 0.04 s), `object_velp` relative to the gripper. With `observe_tool_target` three values
//! follow (the commanded tool target relative to the gripper), which the view skips.

/// A borrowed view of one observation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ObsView<'a> {
    values: &'a [f32],
    /// Number of objects (0 for Reach).
    pub objects: usize,
}

fn v3(s: &[f32]) -> [f64; 3] {
    [s[0] as f64, s[1] as f64, s[2] as f64]
}

impl<'a> ObsView<'a> {
    /// `None` when the length fits no layout (`10` for Reach, `10 + 15 n` otherwise, each
    /// possibly followed by the tool target's 3 values).
    pub fn new(values: &'a [f32], has_objects: bool) -> Option<Self> {
        let extra = herd_sim::TOOL_TARGET_DIM;
        if values.len() < 10 || ![0, extra].contains(&((values.len() - 10) % 15)) {
            return None;
        }
        let objects = (values.len() - 10) / 15;
        if has_objects != (objects > 0) {
            return None;
        }
        Some(ObsView { values, objects })
    }

    pub fn gripper(&self) -> [f64; 3] {
        v3(&self.values[0..3])
    }

    pub fn object(&self, i: usize) -> [f64; 3] {
        v3(&self.values[3 + 3 * i..])
    }

    fn fingers_at(&self) -> usize {
        if self.objects == 0 {
            3
        } else {
            3 + 6 * self.objects
        }
    }

    /// Distance between the finger pads (sum of both finger positions), m.
    pub fn finger_opening(&self) -> f64 {
        let f = self.fingers_at();
        (self.values[f] + self.values[f + 1]) as f64
    }

    /// Gripper velocity, m per step.
    pub fn gripper_velocity(&self) -> [f64; 3] {
        let at = if self.objects == 0 {
            5
        } else {
            5 + 15 * self.objects
        };
        v3(&self.values[at..])
    }

    /// World-frame object velocity, m per step.
    pub fn object_velocity(&self, i: usize) -> [f64; 3] {
        let rel = v3(&self.values[5 + 9 * self.objects + 3 * i..]);
        let grip = self.gripper_velocity();
        [rel[0] + grip[0], rel[1] + grip[1], rel[2] + grip[2]]
    }
}
