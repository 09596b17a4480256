//! The phase machines of the scripted expert, one per task family. Each step maps the
//! observation (through [`ObsView`]) to a [`Command`]: a tool position to move toward with
//! the proportional gain, or a velocity, plus the gripper command. Phase changes use
//! hysteresis (a phase is entered on a tight tolerance and left only on a loose one), so that
//! noise in the observation or the actions does not make the script dither.

use herd_sim::Task;
use herd_sim::vec3::{add, norm, scale, sub};

use crate::observation::ObsView;
use crate::params::ScriptParams;

/// Gripper commands of the Cartesian action.
pub(crate) const OPEN: f32 = 1.0;
pub(crate) const CLOSE: f32 = -1.0;

/// What one step asks of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Motion {
    /// Move toward this tool position with the proportional gain, at most `max` action
    /// units per axis.
    To { target: [f64; 3], max: f64 },
    /// Move by this many action units (dx, dy, dz), already scaled.
    Velocity([f64; 3]),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Command {
    pub motion: Motion,
    pub gripper: f32,
}

/// Per-episode waypoint offsets (m), drawn once per episode for imperfect demos.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Jitter {
    /// Added to the grasp point (or the push contact point).
    pub grasp: [f64; 3],
    /// Added to the goal / placing point.
    pub place: [f64; 3],
}

/// The script's state: which phase of which task.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Script {
    Reach,
    Push(PushPhase),
    Slide(SlidePhase),
    Pick(Picker),
    Stack(Stacker),
}

impl Script {
    pub fn new(task: Task) -> Script {
        match task {
            Task::Reach => Script::Reach,
            Task::Push => Script::Push(PushPhase::Rise),
            Task::Slide => Script::Slide(SlidePhase::Rise),
            Task::PickPlace => Script::Pick(Picker::default()),
            Task::Stack => Script::Stack(Stacker::default()),
        }
    }

    /// Whether the script is carrying a block right now (where a wrong release bites).
    pub fn carrying(&self) -> bool {
        match self {
            Script::Pick(p) => p.phase == PickPhase::Carry,
            Script::Stack(s) => s.picker.phase == PickPhase::Carry,
            _ => false,
        }
    }

    pub fn step(
        &mut self,
        p: &ScriptParams,
        view: &ObsView,
        goal: &[f64],
        jitter: &Jitter,
        step: usize,
    ) -> Command {
        let g = view.gripper();
        match self {
            Script::Reach => Command {
                motion: Motion::To {
                    target: add(goal3(goal, 0), jitter.place),
                    max: 1.0,
                },
                gripper: CLOSE,
            },
            Script::Push(phase) => {
                push_step(phase, p, view, add(goal3(goal, 0), jitter.place), jitter)
            }
            Script::Slide(phase) => slide_step(
                phase,
                p,
                view,
                add(goal3(goal, 0), jitter.place),
                jitter,
                step,
            ),
            Script::Pick(picker) => {
                let dest = add(goal3(goal, 0), jitter.place);
                let carry_z = p.table_height + p.object_half_height + 0.03;
                let how = Carry {
                    carry_z,
                    lift_first: false,
                    place: false,
                    approach_min_z: 0.0,
                };
                picker.step(
                    p,
                    g,
                    view.object(0),
                    view.finger_opening(),
                    dest,
                    how,
                    jitter,
                )
            }
            Script::Stack(stacker) => stacker.step(p, view, goal, jitter),
        }
    }
}

/// Most phase changes one step may make; a script that would cycle between two phases
/// holds still for the step instead (and decides again on the next observation).
const MAX_TRANSITIONS: usize = 6;

fn hold(g: [f64; 3], gripper: f32) -> Command {
    Command {
        motion: Motion::To {
            target: g,
            max: 1.0,
        },
        gripper,
    }
}

// ---- small vector helpers ----------------------------------------------------------------

fn xy_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
fn goal3(goal: &[f64], i: usize) -> [f64; 3] {
    [goal[3 * i], goal[3 * i + 1], goal[3 * i + 2]]
}
/// Unit vector from `from` to `to` in the horizontal plane (+x if they coincide).
fn unit_xy(from: [f64; 3], to: [f64; 3]) -> [f64; 3] {
    let d = [to[0] - from[0], to[1] - from[1], 0.0];
    let n = norm(d);
    if n < 1e-6 {
        [1.0, 0.0, 0.0]
    } else {
        [d[0] / n, d[1] / n, 0.0]
    }
}
/// Horizontal distance from `point` to the segment `a`–`b`.
fn segment_distance_xy(point: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], 0.0];
    let ap = [point[0] - a[0], point[1] - a[1], 0.0];
    let length2 = dot_xy(ab, ab);
    let t = if length2 < 1e-12 {
        0.0
    } else {
        (dot_xy(ap, ab) / length2).clamp(0.0, 1.0)
    };
    xy_distance(point, [a[0] + ab[0] * t, a[1] + ab[1] * t, 0.0])
}

/// `q` moved inside the tool box (with a 5 mm margin) in x and y.
fn inside_workspace(p: &ScriptParams, q: [f64; 3]) -> [f64; 3] {
    let clamp = |k: usize| q[k].clamp(p.workspace_min[k] + 0.005, p.workspace_max[k] - 0.005);
    [clamp(0), clamp(1), q[2]]
}

fn dot_xy(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

// ---- Push ------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PushPhase {
    /// Go above the point behind the object on the goal → object line.
    Rise,
    /// Lower to pushing height there.
    Lower,
    /// Push toward the goal, correcting sideways drift.
    Push,
    /// The object is at the goal: back off a little and wait.
    Done,
}

/// Distance from the object centre to the tool centre when the closed fingers touch it.
fn contact_distance(p: &ScriptParams) -> f64 {
    p.object_half_width + 0.015
}

/// Moves toward the standing point `behind` (at `low_z`) without sweeping through the object:
/// up first when low and far, across at a safe height, then down. Returns the command and
/// whether the tool stands at `behind`.
fn approach_behind(
    p: &ScriptParams,
    g: [f64; 3],
    o: [f64; 3],
    behind: [f64; 3],
    rising: &mut bool,
) -> Command {
    let high_z = p.table_height + 2.0 * p.object_half_height + 0.04;
    let far = xy_distance(g, behind);
    // Straight across at the current height when the way passes well clear of the object.
    let clear = segment_distance_xy(o, g, behind) > p.object_half_width + 0.045;
    let target = if far > 0.02 && clear {
        *rising = true;
        [behind[0], behind[1], g[2].max(behind[2])]
    } else if far > 0.02 {
        *rising = true;
        if g[2] < high_z - 0.02 {
            [g[0], g[1], high_z]
        } else {
            [behind[0], behind[1], high_z]
        }
    } else {
        *rising = false;
        behind
    };
    Command {
        motion: Motion::To { target, max: 1.0 },
        gripper: CLOSE,
    }
}

fn push_step(
    phase: &mut PushPhase,
    p: &ScriptParams,
    view: &ObsView,
    dest: [f64; 3],
    jitter: &Jitter,
) -> Command {
    let g = view.gripper();
    let o = view.object(0);
    let u = unit_xy(o, dest);
    let push_z = (p.table_height + p.object_half_height).max(p.workspace_min[2]);
    let contact = contact_distance(p);
    let behind = add(
        [
            o[0] - u[0] * (contact + 0.03),
            o[1] - u[1] * (contact + 0.03),
            push_z,
        ],
        [jitter.grasp[0], jitter.grasp[1], 0.0],
    );
    let remaining = xy_distance(o, dest);
    let e = sub(g, o);
    let along = dot_xy(e, u);
    let lateral = [e[0] - along * u[0], e[1] - along * u[1], 0.0];
    for _ in 0..MAX_TRANSITIONS {
        match *phase {
            PushPhase::Rise | PushPhase::Lower => {
                if remaining < 0.02 {
                    *phase = PushPhase::Done;
                    continue;
                }
                let mut rising = false;
                let command = approach_behind(p, g, o, inside_workspace(p, behind), &mut rising);
                *phase = if rising {
                    PushPhase::Rise
                } else {
                    PushPhase::Lower
                };
                if !rising && (g[2] - push_z).abs() < 0.01 {
                    *phase = PushPhase::Push;
                    continue;
                }
                return command;
            }
            PushPhase::Push => {
                let misaligned =
                    norm(lateral) > 0.02 || along > -(p.object_half_width) || along < -0.1;
                // Near the goal the push direction is ill-defined: stop rather than realign.
                if remaining < 0.02 || (misaligned && remaining < 0.035) {
                    *phase = PushPhase::Done;
                    continue;
                }
                if misaligned {
                    *phase = PushPhase::Rise;
                    continue;
                }
                let speed = (remaining * p.gain).min(0.6);
                let v = [
                    u[0] * speed - lateral[0] * p.gain,
                    u[1] * speed - lateral[1] * p.gain,
                    (push_z - g[2]) * p.gain,
                ];
                return Command {
                    motion: Motion::Velocity(v),
                    gripper: CLOSE,
                };
            }
            PushPhase::Done => {
                if remaining > 0.04 {
                    *phase = PushPhase::Rise;
                    continue;
                }
                // Back off along the line, clear of the object, and stay.
                let back = [
                    o[0] - u[0] * (contact + 0.03),
                    o[1] - u[1] * (contact + 0.03),
                    g[2],
                ];
                let target = if along > -(contact + 0.02) { back } else { g };
                return Command {
                    motion: Motion::To { target, max: 0.3 },
                    gripper: CLOSE,
                };
            }
        }
    }
    hold(g, CLOSE)
}

// ---- Slide -----------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum SlidePhase {
    /// Go above the point behind the puck on the goal → puck line.
    Rise,
    /// Lower to striking height there.
    Lower,
    /// Creep forward until the fingers touch the puck (no kick: a hand arriving fast throws
    /// the puck off at more than its own speed).
    Touch,
    /// Push the puck toward the goal, closed loop on its measured speed: the hand runs a
    /// fraction of the puck's speed deficit faster than the puck (see [`chase_speed`]), so
    /// every contact tops the speed up a little, until the puck's stopping point (exact once
    /// it slides freely) reaches the goal. `speed` is the commanded hand speed in action
    /// units.
    Strike { speed: f64 },
    /// Brake the hand (the puck slides off) for a few steps.
    Brake { steps: u32 },
    /// Stay clear and let the puck slide.
    Done,
}

/// Corner of the closed finger pair's footprint that leads in direction `u` (tool frame =
/// world frame up to the fixed yaw 0): pushing the round puck with a corner makes the
/// contact normal, hence the puck's direction, point from the corner through its centre.
fn leading_corner(p: &ScriptParams, u: [f64; 3]) -> [f64; 3] {
    let [wx, wy] = p.pusher_half_extents;
    let sign = |v: f64| if v >= 0.0 { 1.0 } else { -1.0 };
    [wx * sign(u[0]), wy * sign(u[1]), 0.0]
}

/// Seconds left in the episode after the step being decided (at least one step).
fn time_left(p: &ScriptParams, step: usize) -> f64 {
    p.episode_steps.saturating_sub(step + 1).max(1) as f64 * p.step_duration
}

/// Speed (m/s) the puck needs now to be at the goal, `remaining` m away, when the episode
/// ends (success is judged on the last step, so it need not have stopped): the speed that
/// stops it at the goal (`v² = 2 a d`) when it has time to stop, else `d / τ + a τ / 2`, which
/// brings it there still sliding at the end of the `τ` seconds left.
fn release_speed(p: &ScriptParams, remaining: f64, step: usize) -> f64 {
    let a = p.slide_deceleration;
    let stopping = (2.0 * a * remaining).sqrt();
    let left = time_left(p, step);
    if stopping <= a * left {
        stopping
    } else {
        remaining / left + 0.5 * a * left
    }
}

/// How far (m) a puck sliding freely at `speed` m/s travels by the episode's end (or until
/// it stops).
fn travel(p: &ScriptParams, speed: f64, step: usize) -> f64 {
    let a = p.slide_deceleration;
    let speed = speed.max(0.0);
    let t = (speed / a).min(time_left(p, step));
    speed * t - 0.5 * a * t * t
}

/// Hand speed (m/s) of the push for a puck moving at `puck_speed` m/s that needs `needed`
/// m/s and would stop `shortfall` m short of the goal if let go now: the puck's own speed
/// plus a fraction of its deficit ([`ScriptParams::slide_chase_far`] while it is far short,
/// [`ScriptParams::slide_chase_near`] within [`ScriptParams::slide_chase_switch`]). A hand
/// running at the puck's speed keeps it in contact; every contact faster than that throws
/// the puck ahead with two to three times the speed difference, so small differences keep
/// the last top-up small.
fn chase_speed(p: &ScriptParams, puck_speed: f64, needed: f64, shortfall: f64) -> f64 {
    let chase = if shortfall > p.slide_chase_switch {
        p.slide_chase_far
    } else {
        p.slide_chase_near
    };
    let puck_speed = puck_speed.max(0.0);
    puck_speed + (needed - puck_speed).max(0.0) / chase
}

fn slide_step(
    phase: &mut SlidePhase,
    p: &ScriptParams,
    view: &ObsView,
    dest: [f64; 3],
    jitter: &Jitter,
    step: usize,
) -> Command {
    let g = view.gripper();
    let o = view.object(0);
    let u = unit_xy(o, dest);
    let strike_z = (p.table_height + p.object_half_height).max(p.workspace_min[2]);
    let corner = leading_corner(p, u);
    let r = p.object_half_width;
    // Tool position that puts the leading corner `gap` behind the puck on the line.
    let standing = |gap: f64| {
        add(
            [
                o[0] - u[0] * (r + gap) - corner[0],
                o[1] - u[1] * (r + gap) - corner[1],
                strike_z,
            ],
            [jitter.grasp[0], jitter.grasp[1], 0.0],
        )
    };
    let remaining = xy_distance(o, dest);
    let contact = add(g, corner);
    let e = sub(contact, o);
    let along = dot_xy(e, u);
    let lateral = [e[0] - along * u[0], e[1] - along * u[1], 0.0];
    let dt = p.step_duration;
    let puck_speed = dot_xy(view.object_velocity(0), u) / dt;
    let units_per_speed = dt / p.action_scale;
    let steer = |speed: f64| Command {
        motion: Motion::Velocity([
            u[0] * speed - lateral[0] * p.gain,
            u[1] * speed - lateral[1] * p.gain,
            (strike_z - g[2]) * p.gain,
        ]),
        gripper: CLOSE,
    };
    for _ in 0..MAX_TRANSITIONS {
        match *phase {
            SlidePhase::Rise | SlidePhase::Lower => {
                if remaining < 0.02 {
                    *phase = SlidePhase::Done;
                    continue;
                }
                let mut rising = false;
                let mut command =
                    approach_behind(p, g, o, inside_workspace(p, standing(0.02)), &mut rising);
                // A quicker approach leaves more of the episode for the push.
                if let Motion::To { target, .. } = &mut command.motion {
                    *target = add(g, scale(sub(*target, g), p.slide_approach_gain));
                }
                *phase = if rising {
                    SlidePhase::Rise
                } else {
                    SlidePhase::Lower
                };
                if !rising
                    && (g[2] - strike_z).abs() < 0.008
                    && xy_distance(g, inside_workspace(p, standing(0.02))) < 0.01
                    && norm(view.gripper_velocity()) < 0.004
                {
                    *phase = SlidePhase::Touch;
                    continue;
                }
                return command;
            }
            SlidePhase::Touch => {
                if norm(lateral) > 0.03 || along < -(r + 0.06) {
                    *phase = SlidePhase::Rise;
                    continue;
                }
                if along > -(r + 0.004) || puck_speed > 0.02 {
                    *phase = SlidePhase::Strike { speed: 0.12 };
                    continue;
                }
                return steer(0.12);
            }
            SlidePhase::Strike { speed } => {
                if norm(lateral) > 0.025 || along < -(r + 0.12) {
                    *phase = SlidePhase::Rise;
                    continue;
                }
                // Where the puck stops if let go now is known to about a centimetre (its
                // measured speed and the friction deceleration): let go once that is within
                // one step's travel of the goal, or at the edge of the tool box.
                let shortfall = remaining - travel(p, puck_speed, step);
                if shortfall <= puck_speed * dt || g[0] > p.workspace_max[0] - 0.03 {
                    *phase = SlidePhase::Brake { steps: 0 };
                    continue;
                }
                let needed = release_speed(p, remaining, step);
                let hand = chase_speed(p, puck_speed, needed, shortfall);
                let speed = (speed + p.slide_ramp).min(hand * units_per_speed).min(1.0);
                *phase = SlidePhase::Strike { speed };
                return steer(speed);
            }
            SlidePhase::Brake { steps } => {
                if steps >= 3 {
                    *phase = SlidePhase::Done;
                    continue;
                }
                *phase = SlidePhase::Brake { steps: steps + 1 };
                let v = view.gripper_velocity();
                // Pull the commanded target back behind the moving hand.
                let back = scale(v, -1.5 / p.action_scale);
                return Command {
                    motion: Motion::Velocity([back[0], back[1], (strike_z + 0.02 - g[2]) * p.gain]),
                    gripper: CLOSE,
                };
            }
            SlidePhase::Done => {
                return Command {
                    motion: Motion::To {
                        target: [g[0], g[1], strike_z + 0.03],
                        max: 1.0,
                    },
                    gripper: CLOSE,
                };
            }
        }
    }
    hold(g, CLOSE)
}

// ---- PickAndPlace, and one block of Stack --------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum PickPhase {
    /// Above the object, fingers opening.
    #[default]
    Approach,
    /// Down around the object.
    Descend,
    /// Close the fingers (counting steps).
    Grasp,
    /// Lift and carry the object to its destination, and hold it there.
    Carry,
    /// Open the fingers (Stack).
    Release,
    /// Move up, clear of the placed block (Stack).
    Retreat,
}

/// How a [`Picker`] carries its object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Carry {
    /// Height of the object's centre while it travels, m.
    pub carry_z: f64,
    /// Lift vertically to `carry_z` before moving across (other blocks around).
    pub lift_first: bool,
    /// Set the object down at the destination, release it and retreat upward (then
    /// [`Picker::finished`]); otherwise hold it there.
    pub place: bool,
    /// Lowest height of the hand while it moves across to the object, m: the top of a tower
    /// it may pass over, plus clearance (Stack). `0.0` for none.
    pub approach_min_z: f64,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Picker {
    pub phase: PickPhase,
    /// Steps spent in the current phase.
    pub steps: u32,
}

impl Picker {
    fn enter(&mut self, phase: PickPhase) {
        self.phase = phase;
        self.steps = 0;
    }

    /// One step of picking the object at `o` and bringing it to `dest` as `how` says.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        p: &ScriptParams,
        g: [f64; 3],
        o: [f64; 3],
        opening: f64,
        dest: [f64; 3],
        how: Carry,
        jitter: &Jitter,
    ) -> Command {
        let Carry {
            carry_z,
            lift_first,
            place,
            approach_min_z,
        } = how;
        let width = 2.0 * p.object_half_width;
        let grasp_point = add(o, jitter.grasp);
        let to = |target: [f64; 3], gripper: f32| Command {
            motion: Motion::To { target, max: 1.0 },
            gripper,
        };
        for _ in 0..MAX_TRANSITIONS {
            self.steps += 1;
            match self.phase {
                PickPhase::Approach => {
                    let above = [grasp_point[0], grasp_point[1], o[2] + 0.04];
                    let xy = xy_distance(g, above);
                    if xy < 0.01 && opening > width + 0.015 {
                        self.enter(PickPhase::Descend);
                        continue;
                    }
                    // Rise before moving across when low (after a failed grasp), and move
                    // across no lower than `approach_min_z` (over a tower).
                    let across_z = (o[2] + 0.04).max(approach_min_z);
                    let target = if xy > 0.02 && g[2] < across_z - 0.02 {
                        [g[0], g[1], across_z]
                    } else if xy > 0.02 {
                        [above[0], above[1], across_z]
                    } else {
                        above
                    };
                    return to(target, OPEN);
                }
                PickPhase::Descend => {
                    if xy_distance(g, grasp_point) > 0.025 {
                        self.enter(PickPhase::Approach);
                        continue;
                    }
                    if norm(sub(g, grasp_point)) < 0.01 {
                        self.enter(PickPhase::Grasp);
                        continue;
                    }
                    return to(grasp_point, OPEN);
                }
                PickPhase::Grasp => {
                    let closed_on_object = opening < width + 0.006;
                    if (self.steps >= 3 && closed_on_object) || self.steps >= 8 {
                        self.enter(PickPhase::Carry);
                        continue;
                    }
                    return to(grasp_point, CLOSE);
                }
                PickPhase::Carry => {
                    let offset = sub(o, g);
                    let held = norm(offset) < 0.03 && opening > 0.6 * width;
                    if !held {
                        self.enter(PickPhase::Approach);
                        continue;
                    }
                    let xy = xy_distance(o, dest);
                    if place && xy < 0.01 && (o[2] - dest[2]).abs() < 0.012 {
                        self.enter(PickPhase::Release);
                        continue;
                    }
                    let object_target = if xy > 0.02 {
                        if lift_first && o[2] < carry_z - 0.015 && xy > 0.04 {
                            // Straight up first, clear of the other blocks.
                            [o[0], o[1], carry_z]
                        } else {
                            [dest[0], dest[1], dest[2].max(carry_z)]
                        }
                    } else if place {
                        add(dest, [0.0, 0.0, 0.004])
                    } else {
                        dest
                    };
                    return to(sub(object_target, offset), CLOSE);
                }
                PickPhase::Release => {
                    if self.steps >= 3 && opening > width + 0.012 {
                        self.enter(PickPhase::Retreat);
                        continue;
                    }
                    return to(g, OPEN);
                }
                PickPhase::Retreat => {
                    return to([g[0], g[1], dest[2] + 0.07], OPEN);
                }
            }
        }
        hold(
            g,
            if self.phase == PickPhase::Carry {
                CLOSE
            } else {
                OPEN
            },
        )
    }

    /// Whether a placing run has released its block and cleared it.
    fn finished(&self, g: [f64; 3], dest: [f64; 3]) -> bool {
        self.phase == PickPhase::Retreat && g[2] > dest[2] + 0.045
    }
}

// ---- Stack -----------------------------------------------------------------------------

#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Stacker {
    /// The block being placed (blocks below it are on the tower).
    pub block: usize,
    /// A block moved out of the tower spot first, and where it goes.
    pub clearing: Option<(usize, [f64; 3])>,
    pub picker: Picker,
    /// Every block is placed: hold above the tower.
    pub done: bool,
    /// Where the block beneath the one being placed stood when this block was started (the
    /// hand away from the tower), read once so that a touch of the carried block on the
    /// tower does not move the destination; `None` until then and for the bottom block.
    pub beneath: Option<[f64; 3]>,
}

impl Stacker {
    fn step(&mut self, p: &ScriptParams, view: &ObsView, goal: &[f64], jitter: &Jitter) -> Command {
        let n = view.objects;
        let g = view.gripper();
        let opening = view.finger_opening();
        let idle = matches!(self.picker.phase, PickPhase::Approach | PickPhase::Retreat);
        // A placed block knocked off its target: redo from it.
        if idle && self.clearing.is_none() {
            let fallen =
                (0..self.block.min(n)).find(|&j| norm(sub(view.object(j), goal3(goal, j))) > 0.03);
            if let Some(j) = fallen {
                self.block = j;
                self.done = false;
                self.picker = Picker::default();
                self.beneath = None;
            }
        }
        if self.done || self.block >= n {
            self.done = true;
            let top = goal3(goal, n - 1);
            return Command {
                motion: Motion::To {
                    target: [g[0], g[1], g[2].max(top[2] + 0.07)],
                    max: 1.0,
                },
                gripper: OPEN,
            };
        }
        // Before starting a block, move any later block off its tower spot.
        if self.clearing.is_none() && self.picker.phase == PickPhase::Approach {
            let spot = goal3(goal, self.block);
            let blocker = (self.block + 1..n).find(|&j| {
                let o = view.object(j);
                xy_distance(o, spot) < 2.0 * p.object_half_width + 0.02
                    && o[2] < p.table_height + 3.0 * p.object_half_height
            });
            if let Some(j) = blocker {
                let others: Vec<[f64; 3]> =
                    (0..n).filter(|&k| k != j).map(|k| view.object(k)).collect();
                let parking = parking_spot(p, spot, view.object(j), &others);
                self.clearing = Some((j, parking));
            }
        }
        if self.block > 0 && self.beneath.is_none() && idle {
            self.beneath = Some(view.object(self.block - 1));
        }
        // The carried block's bottom clears the tower (or the blocks on the table) by 2 cm.
        let size = 2.0 * p.object_half_height;
        let carry_z =
            p.table_height + size * self.block.max(1) as f64 + p.object_half_height + 0.02;
        let (object, dest) = match self.clearing {
            Some((j, parking)) => (j, parking),
            None => (self.block, add(self.place_point(goal), jitter.place)),
        };
        // The empty hand crosses a tower of two or more blocks 2 cm above its top: its
        // fingers reach below the grip point, and a diagonal descent from the last placed
        // block towards the next one on the table sweeps them through the tower. (A one-block
        // tower is lower than the approach height, 4 cm above a block on the table.)
        let approach_min_z = if self.block >= 2 {
            p.table_height + size * self.block as f64 + 0.02
        } else {
            0.0
        };
        let how = Carry {
            carry_z,
            lift_first: true,
            place: true,
            approach_min_z,
        };
        if self.picker.finished(g, dest) {
            if self.clearing.take().is_none() {
                self.block += 1;
                self.beneath = None;
            }
            self.picker = Picker::default();
            return self.step(p, view, goal, jitter);
        }
        let jitter_here = if self.clearing.is_some() {
            Jitter::default()
        } else {
            *jitter
        };
        self.picker
            .step(p, g, view.object(object), opening, dest, how, &jitter_here)
    }

    /// Where the block in hand goes: its goal, and for a block above the first, the top of
    /// the block beneath it as that block stood when this one was started (its goal height,
    /// its measured x and y; the goal until it is read). Block `b`'s goal sits on block
    /// `b - 1`'s goal, but a placed block may rest up to the success threshold off its goal,
    /// and a block released over the goal of the one beneath rather than over that block
    /// tips off once the two are half a block's width apart. Measured with noisy demos
    /// (`action_noise = 0.05`, Stack-2, 100 episodes, seed 0): 99 succeed against 93 when
    /// placing over the goal.
    fn place_point(&self, goal: &[f64]) -> [f64; 3] {
        let own = goal3(goal, self.block);
        // `beneath` is only read for a block above the first.
        match self.beneath {
            Some(below) => [below[0], below[1], own[2]],
            None => own,
        }
    }
}

/// A free table spot for a block moved out of the tower spot: 12 cm from the spot, in the
/// first of 12 directions (starting from the block's own) that keeps 8 cm from every other
/// block and stays inside the tool box.
fn parking_spot(
    p: &ScriptParams,
    spot: [f64; 3],
    block: [f64; 3],
    others: &[[f64; 3]],
) -> [f64; 3] {
    let start = (block[1] - spot[1]).atan2(block[0] - spot[0]);
    let z = p.table_height + p.object_half_height;
    let inside = |q: [f64; 3]| {
        (0..2).all(|k| q[k] > p.workspace_min[k] + 0.05 && q[k] < p.workspace_max[k] - 0.05)
    };
    let mut fallback = None;
    for k in 0..12 {
        let angle = start + k as f64 * std::f64::consts::TAU / 12.0;
        let q = [
            spot[0] + 0.12 * angle.cos(),
            spot[1] + 0.12 * angle.sin(),
            z,
        ];
        if !inside(q) {
            continue;
        }
        fallback.get_or_insert(q);
        if others.iter().all(|o| xy_distance(*o, q) > 0.08) {
            return q;
        }
    }
    fallback.unwrap_or([spot[0] + 0.12, spot[1], z])
}

#[cfg(test)]
mod tests {
    use herd_sim::ArmEnvConfig;

    use super::*;

    fn slide_params() -> ScriptParams {
        ScriptParams::from_config(&ArmEnvConfig::for_task(Task::Slide))
    }

    #[test]
    fn a_puck_let_go_at_the_release_speed_travels_to_the_goal() {
        let p = slide_params();
        // Early (it stops at the goal) and late in the episode (it is still sliding there).
        for step in [15, 30, 45] {
            for remaining in [0.05, 0.3, 0.6, 0.9] {
                let speed = release_speed(&p, remaining, step);
                let travelled = travel(&p, speed, step);
                assert!(
                    (travelled - remaining).abs() < 1e-9,
                    "step {step}, {remaining} m: speed {speed} travels {travelled}"
                );
            }
        }
        assert_eq!(travel(&p, -0.3, 10), 0.0);
    }

    #[test]
    fn a_block_above_the_first_is_placed_on_the_block_beneath_as_it_stands() {
        // Stack-2 layout (gripper, 2 objects): block 0 rests 2 cm off its goal in x and 1 cm
        // in y, block 1 lies on the table; the goals stack block 1 on block 0's goal.
        let mut obs = vec![0.0f32; 10 + 15 * 2];
        obs[3..6].copy_from_slice(&[1.32, 0.76, 0.445]);
        obs[6..9].copy_from_slice(&[1.20, 0.60, 0.445]);
        let goal = [1.30, 0.75, 0.445, 1.30, 0.75, 0.495];
        let p = ScriptParams::from_config(&ArmEnvConfig::for_task(Task::Stack));
        let mut stacker = Stacker::default();
        assert_eq!(stacker.place_point(&goal), [1.30, 0.75, 0.445]);
        // Block 0 placed: the next step starts block 1 and reads where block 0 stands.
        stacker.block = 1;
        obs[0..3].copy_from_slice(&[1.25, 0.70, 0.60]);
        stacker.step(
            &p,
            &ObsView::new(&obs, true).unwrap(),
            &goal,
            &Jitter::default(),
        );
        let [x, y, z] = stacker.place_point(&goal);
        assert!(
            (x - 1.32).abs() < 1e-6 && (y - 0.76).abs() < 1e-6,
            "{x} {y}"
        );
        assert_eq!(z, 0.495, "the height stays the goal's");
        // Block 0 nudged later (the carried block touching it) does not move the point.
        obs[3] = 1.325;
        stacker.step(
            &p,
            &ObsView::new(&obs, true).unwrap(),
            &goal,
            &Jitter::default(),
        );
        assert_eq!(stacker.place_point(&goal)[0], x);
    }

    #[test]
    fn the_push_chases_the_puck_by_a_fraction_of_its_deficit() {
        let p = slide_params();
        let far = chase_speed(&p, 0.4, 1.2, 0.5);
        let near = chase_speed(&p, 0.4, 1.2, 0.1);
        assert!((far - (0.4 + 0.8 / p.slide_chase_far)).abs() < 1e-12);
        assert!((near - (0.4 + 0.8 / p.slide_chase_near)).abs() < 1e-12);
        assert!(near < far && far < 1.2);
        // A puck already fast enough is only followed, never pushed harder.
        assert_eq!(chase_speed(&p, 0.9, 0.7, 0.1), 0.9);
        assert_eq!(chase_speed(&p, -0.1, 0.8, 0.5), 0.8 / p.slide_chase_far);
    }
}
