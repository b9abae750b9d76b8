//! A snapshot of an env's world: what a top-down map draws and a scripted controller may
//! read (privileged state the agent never sees).

use crate::sim::{Ground, ObjectState, Pose2};

/// The privileged state of an env at one moment.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scene {
    /// The robot's pose.
    pub robot: Pose2,
    /// Radius of the robot's body (m).
    pub robot_radius: f32,
    /// The objects (PO: the cube; RP: the runner; LF: none).
    pub objects: Vec<ObjectState>,
    /// Planar velocity of each object (m/s), in the order of `objects`.
    pub object_velocities: Vec<(f32, f32)>,
    /// The ground texture.
    pub ground: Ground,
    /// The terminal bonus B of touching object 0 in the current task (PO ±10, RP +10).
    pub touch_bonus: f32,
    /// How far a forward action moves the robot in one step (m).
    pub forward_step: f32,
    /// How far a turning action rotates the robot in one step (radians).
    pub turn_step: f32,
    /// How far each action rotates the robot in one step (radians, left positive).
    pub action_turns: Vec<f32>,
    /// Distance of the camera ahead of the robot's centre (m).
    pub camera_ahead: f32,
    /// Steps taken in the current episode.
    pub steps: usize,
}
