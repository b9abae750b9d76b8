//! The simulated world: rapier3d physics, the differential-drive robot, the camera and its
//! renderers (`RayCaster` on the CPU; a wgpu renderer behind the `gpu` feature later).
//!
//! Coordinates: rapier's world is y-up. Everything the benchmarks see is planar: a point
//! `(x, y)` on the ground is the world point `(x, 0, -y)`, and a yaw `θ` is a rotation about
//! +y, so the robot's heading is `(cos θ, sin θ)` in the plane and a positive yaw rate turns
//! left (counter-clockwise seen from above). Conversion to rapier's glam types happens only
//! inside [`World`] and [`RayCaster`].
//!
//! Files: `robot.rs` (drive geometry, planar poses), `world.rs` (the rapier scene, objects,
//! touching), `camera.rs` (pinhole camera on the robot), `ground.rs` (procedural ground
//! textures), `shapes.rs` (closed-form ray casts of the object shapes), `render.rs` (the
//! [`Renderer`] trait and the CPU [`RayCaster`]).

mod camera;
mod ground;
mod render;
mod robot;
mod shapes;
mod world;

use crate::fingerprint::Component;

/// The simulator's code (every file of this folder) and the physics crates it runs on.
pub const COMPONENT: Component = Component {
    name: "sim",
    sources: &[
        "src/sim/mod.rs",
        "src/sim/camera.rs",
        "src/sim/ground.rs",
        "src/sim/render.rs",
        "src/sim/robot.rs",
        "src/sim/shapes.rs",
        "src/sim/world.rs",
    ],
    crates: &["rapier3d", "parry3d", "glam", "glamx"],
};

pub use camera::{Camera, CameraMount};
pub use ground::{Ground, Rgb};
pub use render::{quantise, towards_light, ImageRequest, RayCaster, Renderer, SUN_BEFORE, SUN_LF, SUN_PO_RP};
pub use robot::{DiffDrive, Pose2, wrap_angle};
pub use world::{ObjectId, ObjectShape, ObjectSpec, ObjectState, World, WorldStep};
