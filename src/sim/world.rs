//! The physical world: a rapier3d scene with the ground, the robot and a few objects.
//!
//! The robot is a dynamic body whose planar velocity is set from the wheel speeds at every
//! physics sub-step (its height and tilt are locked), so it is stopped by massive objects and
//! pushes light ones. Objects are dynamic (cubes resting on the ground under gravity, with a
//! given mass) or kinematic (the RP runner, moved by a velocity the benchmark sets).
//! "Touching" is the robot's collider coming within `TOUCH_DISTANCE` of an object's, measured
//! with parry's exact shape distance after every physics sub-step.

use super::ground::{Ground, Rgb};
use super::robot::{DiffDrive, Pose2};
use rapier3d::prelude::*;

/// Index of an object in its [`World`] (in insertion order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ObjectId(pub usize);

/// The shape of an object; all stand upright on the ground. Written in YAML/JSON as
/// `{cube: {size: 0.2}}`, `{capsule: {radius: 0.1, half_height: 0.1}}`,
/// `{sphere: {radius: 0.1}}` or `{cylinder: {radius: 0.1, half_height: 0.1}}`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectShape {
    /// A cube of the given side (m).
    Cube {
        /// Side length.
        size: f32,
    },
    /// A vertical capsule.
    Capsule {
        /// Radius of the caps and the shaft.
        radius: f32,
        /// Half length of the shaft (without the caps).
        half_height: f32,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// A vertical cylinder.
    Cylinder {
        /// Radius.
        radius: f32,
        /// Half height.
        half_height: f32,
    },
}

impl ObjectShape {
    /// The shape's kind in a word (`cube`, `capsule`, `sphere`, `cylinder`), for task names.
    pub fn name(&self) -> &'static str {
        match self {
            ObjectShape::Cube { .. } => "cube",
            ObjectShape::Capsule { .. } => "capsule",
            ObjectShape::Sphere { .. } => "sphere",
            ObjectShape::Cylinder { .. } => "cylinder",
        }
    }

    /// Its dimensions (size, radius, half height), for checks.
    pub fn dimensions(&self) -> Vec<f32> {
        match *self {
            ObjectShape::Cube { size } => vec![size],
            ObjectShape::Sphere { radius } => vec![radius],
            ObjectShape::Capsule { radius, half_height } | ObjectShape::Cylinder { radius, half_height } => vec![radius, half_height],
        }
    }

    /// Height of the shape's centre when it stands on the ground.
    pub fn rest_height(&self) -> f32 {
        match *self {
            ObjectShape::Cube { size } => size * 0.5,
            ObjectShape::Capsule { radius, half_height } => radius + half_height,
            ObjectShape::Sphere { radius } => radius,
            ObjectShape::Cylinder { half_height, .. } => half_height,
        }
    }

    /// Radius of the shape's footprint seen from above (half side for a cube).
    pub fn footprint_radius(&self) -> f32 {
        match *self {
            ObjectShape::Cube { size } => size * 0.5,
            ObjectShape::Capsule { radius, .. }
            | ObjectShape::Sphere { radius }
            | ObjectShape::Cylinder { radius, .. } => radius,
        }
    }

    /// Radius of a sphere around the shape's centre that contains it.
    pub fn bounding_radius(&self) -> f32 {
        match *self {
            ObjectShape::Cube { size } => size * 0.5 * 3f32.sqrt(),
            ObjectShape::Capsule { radius, half_height } => radius + half_height,
            ObjectShape::Sphere { radius } => radius,
            ObjectShape::Cylinder { radius, half_height } => (radius * radius + half_height * half_height).sqrt(),
        }
    }

    fn collider(&self) -> ColliderBuilder {
        match *self {
            ObjectShape::Cube { size } => ColliderBuilder::cuboid(size * 0.5, size * 0.5, size * 0.5),
            ObjectShape::Capsule { radius, half_height } => ColliderBuilder::capsule_y(half_height, radius),
            ObjectShape::Sphere { radius } => ColliderBuilder::ball(radius),
            ObjectShape::Cylinder { radius, half_height } => ColliderBuilder::cylinder(half_height, radius),
        }
    }
}

/// What to put into the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectSpec {
    /// Shape and size.
    pub shape: ObjectShape,
    /// Surface colour.
    pub color: Rgb,
    /// Mass (kg) of a dynamic object; ignored for a kinematic one.
    pub mass: f32,
    /// Where it stands.
    pub pose: Pose2,
    /// True: moved only by the velocity the benchmark sets (never pushed).
    pub kinematic: bool,
}

/// An object's current state, as the benchmarks, policies and maps read it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectState {
    /// Shape and size.
    pub shape: ObjectShape,
    /// Surface colour.
    pub color: Rgb,
    /// Mass (kg).
    pub mass: f32,
    /// Planar position and yaw.
    pub pose: Pose2,
    /// Height of its centre above the ground (m).
    pub height: f32,
}

/// What happened during one [`World::step`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WorldStep {
    /// For each object: did the robot touch it at any physics sub-step?
    pub touched: Vec<bool>,
}

/// An object as the renderer sees it (see [`World::render_objects`]).
pub(crate) struct RenderObject {
    pub(crate) centre: [f32; 3],
    /// Local-to-world rotation, row-major (its transpose maps world to local).
    pub(crate) rotation: [[f32; 3]; 3],
    pub(crate) radius: f32,
    pub(crate) shape: ObjectShape,
    pub(crate) color: Rgb,
}

struct Object {
    spec: ObjectSpec,
    body: RigidBodyHandle,
    /// Planar velocity of a kinematic object (m/s).
    velocity: (f32, f32),
}

/// The physical world of one env: rapier sets, the robot and the objects.
pub struct World {
    pub(crate) phys: PhysicsWorld,
    pub(crate) ground: Ground,
    drive: DiffDrive,
    robot_body: RigidBodyHandle,
    pub(crate) robot_collider: ColliderHandle,
    objects: Vec<Object>,
    object_colliders: Vec<ColliderHandle>,
    substeps: u32,
}

/// The robot touches an object when their shapes are closer than this (m).
pub const TOUCH_DISTANCE: f32 = 1e-3;

/// Collision group of the ground. The robot's body floats (its height is locked) and never
/// meets the ground, so the two are kept from forming a contact pair the solver would work on.
const GROUND: Group = Group::GROUP_1;
/// Collision group of the robot.
const ROBOT: Group = Group::GROUP_2;

/// The user data of colliders that are not objects.
pub(crate) const NOT_AN_OBJECT: u128 = u128::MAX;

fn world_pos(p: &Pose2, height: f32) -> Vector {
    Vector::new(p.x, height, -p.y)
}

impl World {
    /// A world with `ground`, the robot at `robot` and no objects yet; each [`World::step`]
    /// runs `substeps` physics steps.
    pub fn new(ground: Ground, drive: DiffDrive, robot: Pose2, substeps: u32) -> Self {
        let mut phys = PhysicsWorld::new();
        phys.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.05, 0.0)),
            ColliderBuilder::cuboid(20.0, 0.05, 20.0)
                .friction(0.6)
                .collision_groups(InteractionGroups::new(GROUND, Group::ALL ^ ROBOT, InteractionTestMode::And))
                .user_data(NOT_AN_OBJECT),
        );
        let (robot_body, robot_collider) = phys.insert(
            RigidBodyBuilder::dynamic()
                .translation(world_pos(&robot, drive.body_centre_height))
                .rotation(Vector::new(0.0, robot.yaw, 0.0))
                .locked_axes(
                    LockedAxes::TRANSLATION_LOCKED_Y
                        | LockedAxes::ROTATION_LOCKED_X
                        | LockedAxes::ROTATION_LOCKED_Z,
                )
                .gravity_scale(0.0)
                .can_sleep(false),
            ColliderBuilder::cylinder(drive.body_half_height, drive.body_radius)
                .mass(drive.mass)
                .friction(0.3)
                .collision_groups(InteractionGroups::new(ROBOT, Group::ALL ^ GROUND, InteractionTestMode::And))
                .user_data(NOT_AN_OBJECT),
        );
        World {
            phys,
            ground,
            drive,
            robot_body,
            robot_collider,
            objects: Vec::new(),
            object_colliders: Vec::new(),
            substeps: substeps.max(1),
        }
    }

    /// Adds an object; returns its id.
    pub fn add_object(&mut self, spec: ObjectSpec) -> ObjectId {
        let id = self.objects.len();
        let h = spec.shape.rest_height();
        let builder = if spec.kinematic {
            RigidBodyBuilder::kinematic_position_based()
        } else {
            RigidBodyBuilder::dynamic().can_sleep(false)
        };
        let (body, collider) = self.phys.insert(
            builder.translation(world_pos(&spec.pose, h)).rotation(Vector::new(0.0, spec.pose.yaw, 0.0)),
            spec.shape.collider().mass(spec.mass.max(1e-4)).friction(0.6).user_data(id as u128),
        );
        self.objects.push(Object { spec, body, velocity: (0.0, 0.0) });
        self.object_colliders.push(collider);
        ObjectId(id)
    }

    /// Brings contacts and the scene-query structure up to date without moving anything
    /// (call after building a world, before the first render).
    pub fn refresh(&mut self) {
        // A physics step of negligible length: rapier's collision-only update leaves the
        // solver's contact state inconsistent (pushed cubes then behave as fixed).
        self.phys.integration_parameters.dt = 1e-6;
        self.phys.step();
    }

    /// Drives the robot with wheel speeds `(v_left, v_right)` (m/s) for `dt` seconds of
    /// simulated time, in `substeps` physics steps.
    pub fn step(&mut self, v_left: f32, v_right: f32, dt: f32) -> WorldStep {
        let (v, w) = self.drive.twist(v_left, v_right);
        self.phys.integration_parameters.dt = dt / self.substeps as f32;
        let mut touched = vec![false; self.objects.len()];
        for _ in 0..self.substeps {
            let body = &mut self.phys.bodies[self.robot_body];
            let yaw = yaw_of(body.rotation());
            body.set_linvel(Vector::new(v * yaw.cos(), 0.0, -v * yaw.sin()), true);
            body.set_angvel(Vector::new(0.0, w, 0.0), true);
            let h = self.phys.integration_parameters.dt;
            for o in self.objects.iter().filter(|o| o.spec.kinematic) {
                let body = &mut self.phys.bodies[o.body];
                let t = body.translation() + Vector::new(o.velocity.0 * h, 0.0, -o.velocity.1 * h);
                body.set_next_kinematic_translation(t);
            }
            self.phys.step();
            let robot = &self.phys.colliders[self.robot_collider];
            for (i, c) in self.object_colliders.iter().enumerate() {
                let obj = &self.phys.colliders[*c];
                // Exact distance of the two shapes (rapier's contact manifolds are recycled
                // between steps, so their distances can be stale).
                if let Ok(d) = rapier3d::parry::query::distance(robot.position(), robot.shape(), obj.position(), obj.shape())
                    && d.distance <= TOUCH_DISTANCE
                {
                    touched[i] = true;
                }
            }
        }
        WorldStep { touched }
    }

    /// The robot's planar pose.
    pub fn robot_pose(&self) -> Pose2 {
        pose_of(&self.phys.bodies[self.robot_body])
    }

    /// The drive geometry.
    pub fn drive(&self) -> &DiffDrive {
        &self.drive
    }

    /// The ground texture.
    pub fn ground(&self) -> &Ground {
        &self.ground
    }

    /// Number of objects.
    pub fn n_objects(&self) -> usize {
        self.objects.len()
    }

    /// The current state of object `id`.
    pub fn object(&self, id: ObjectId) -> ObjectState {
        let o = &self.objects[id.0];
        let body = &self.phys.bodies[o.body];
        ObjectState {
            shape: o.spec.shape,
            color: o.spec.color,
            mass: o.spec.mass,
            pose: pose_of(body),
            height: body.translation().y,
        }
    }

    /// Every object's state, in id order.
    pub fn objects(&self) -> Vec<ObjectState> {
        (0..self.objects.len()).map(|i| self.object(ObjectId(i))).collect()
    }

    /// Sets the planar velocity (m/s) of a kinematic object (the RP runner).
    pub fn set_object_velocity(&mut self, id: ObjectId, vx: f32, vy: f32) {
        self.objects[id.0].velocity = (vx, vy);
    }

    /// What the renderer needs of every object, in id order: pose, bounding radius, shape
    /// and colour.
    pub(crate) fn render_objects(&self) -> Vec<RenderObject> {
        self.objects
            .iter()
            .map(|o| {
                let pose = *self.phys.bodies[o.body].position();
                let c = pose.translation;
                RenderObject {
                    centre: [c.x, c.y, c.z],
                    rotation: {
                        let m = rapier3d::glamx::Mat3::from_quat(pose.rotation);
                        let (x, y, z) = (m.x_axis, m.y_axis, m.z_axis);
                        [[x.x, y.x, z.x], [x.y, y.y, z.y], [x.z, y.z, z.z]]
                    },
                    radius: o.spec.shape.bounding_radius(),
                    shape: o.spec.shape,
                    color: o.spec.color,
                }
            })
            .collect()
    }
}

fn yaw_of(r: &Rotation) -> f32 {
    // heading of local +x after the rotation, in planar coordinates
    let f = *r * Vector::X;
    (-f.z).atan2(f.x)
}

fn pose_of(body: &RigidBody) -> Pose2 {
    let t = body.translation();
    Pose2 { x: t.x, y: -t.z, yaw: yaw_of(body.rotation()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_and_turning_motion_follow_the_drive() {
        let ground = Ground::Plain { color: [0.5; 3] };
        let mut w = World::new(ground, DiffDrive::default(), Pose2::default(), 4);
        w.refresh();
        for _ in 0..15 {
            w.step(0.2, 0.2, 1.0 / 15.0);
        }
        let p = w.robot_pose();
        assert!((p.x - 0.2).abs() < 2e-3 && p.y.abs() < 1e-4, "{p:?}");
        let mut w = World::new(ground, DiffDrive::default(), Pose2::default(), 4);
        w.step(-0.045, 0.045, 1.0);
        // ω = 0.09 / 0.09 = 1 rad/s for 1 s, turning left
        assert!((w.robot_pose().yaw - 1.0).abs() < 1e-3, "{:?}", w.robot_pose());
    }

    #[test]
    fn kinematic_objects_move_with_their_velocity() {
        let ground = Ground::Plain { color: [0.5; 3] };
        let mut w = World::new(ground, DiffDrive::default(), Pose2::default(), 4);
        let spec = ObjectSpec {
            shape: ObjectShape::Sphere { radius: 0.05 },
            color: [1.0, 0.0, 0.0],
            mass: 1.0,
            pose: Pose2::new(1.0, 0.0, 0.0),
            kinematic: true,
        };
        let id = w.add_object(spec);
        w.set_object_velocity(id, 0.0, 0.3);
        w.refresh();
        w.step(0.0, 0.0, 1.0);
        let p = w.object(id).pose;
        assert!((p.y - 0.3).abs() < 1e-3 && (p.x - 1.0).abs() < 1e-4, "{p:?}");
    }
}
