//! The 3π robot: a differential drive with two wheels and a passive caster.

/// A planar pose: position on the ground (metres) and yaw (radians, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose2 {
    /// Ground x (metres).
    pub x: f32,
    /// Ground y (metres).
    pub y: f32,
    /// Heading angle (radians); the robot looks along `(cos yaw, sin yaw)`.
    pub yaw: f32,
}

impl Pose2 {
    /// A pose from its parts.
    pub fn new(x: f32, y: f32, yaw: f32) -> Self {
        Pose2 { x, y, yaw }
    }

    /// Unit heading vector `(cos yaw, sin yaw)`.
    pub fn heading(&self) -> (f32, f32) {
        (self.yaw.cos(), self.yaw.sin())
    }

    /// The bearing of ground point `(x, y)` relative to the heading, in (−π, π]; positive
    /// means to the left.
    pub fn bearing_to(&self, x: f32, y: f32) -> f32 {
        wrap_angle((y - self.y).atan2(x - self.x) - self.yaw)
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let mut a = a % tau;
    if a > std::f32::consts::PI {
        a -= tau;
    } else if a <= -std::f32::consts::PI {
        a += tau;
    }
    a
}

/// Geometry of the differential drive (paper section 2.1; docs/simulator.md).
///
/// Wheel commands act quasi-instantaneously: the body twist is `v = (v_L + v_R)/2` and
/// `ω = (v_R − v_L)/separation`, then ω is clamped to ±`max_turn_rate` (gz-sim's DiffDrive
/// limits the angular velocity of the commanded twist; the linear limit of the authors'
/// robots lies above every speed of the paper's tables, so v is left as it is).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffDrive {
    /// Wheel radius (m); documents the robot, the twist does not need it.
    pub wheel_radius: f32,
    /// Distance between the wheels (m).
    pub separation: f32,
    /// Radius of the round body (m), also its collider.
    pub body_radius: f32,
    /// Half height of the body's cylinder collider (m).
    pub body_half_height: f32,
    /// Height of the body's centre above the ground (m).
    pub body_centre_height: f32,
    /// Mass of the robot (kg).
    pub mass: f32,
    /// Largest yaw rate of the body (rad/s); `None`: no limit. Default 1.0: gz-sim's
    /// DiffDrive applies `<max_velocity>` to the angular limiter too, and every robot of the
    /// authors really turns at most 1 rad/s (models/3pi_robot/model.sdf:888-902,
    /// models/po_models/3pi_front_cam_robot/model.sdf:918-932,
    /// models/cr_models/catcher_robot/model.sdf:889-903; docs/simulator.md).
    pub max_turn_rate: Option<f32>,
}

impl Default for DiffDrive {
    fn default() -> Self {
        DiffDrive {
            wheel_radius: 0.0155,
            separation: 0.09,
            body_radius: 0.0475,
            body_half_height: 0.015,
            body_centre_height: 0.022,
            mass: 0.25,
            max_turn_rate: Some(1.0),
        }
    }
}

impl DiffDrive {
    /// Body twist `(v, ω)` of wheel speeds `(v_L, v_R)` in m/s, ω clamped to
    /// ±`max_turn_rate`.
    pub fn twist(&self, v_left: f32, v_right: f32) -> (f32, f32) {
        let w = (v_right - v_left) / self.separation;
        let w = match self.max_turn_rate {
            Some(m) => w.clamp(-m, m),
            None => w,
        };
        ((v_left + v_right) * 0.5, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twist_follows_the_differential_drive_formula() {
        let d = DiffDrive { max_turn_rate: None, ..DiffDrive::default() };
        let (v, w) = d.twist(0.1, 0.3);
        assert!((v - 0.2).abs() < 1e-6);
        assert!((w - 0.2 / 0.09).abs() < 1e-5);
    }

    #[test]
    fn the_turn_rate_is_clamped_and_the_forward_speed_kept() {
        let d = DiffDrive::default();
        assert_eq!(d.max_turn_rate, Some(1.0));
        // PO's left turn at speed_scale 0.5: ω = 0.8 / 0.09 = 8.9 rad/s before the clamp
        let (v, w) = d.twist(0.2, 1.0);
        assert!((v - 0.6).abs() < 1e-6 && w == 1.0, "({v}, {w})");
        let (v, w) = d.twist(1.0, 0.2);
        assert!((v - 0.6).abs() < 1e-6 && w == -1.0, "({v}, {w})");
        // below the limit nothing changes
        let (_, w) = d.twist(0.0, 0.045);
        assert!((w - 0.5).abs() < 1e-6);
        let (_, w) = DiffDrive { max_turn_rate: Some(0.25), ..d }.twist(0.0, 0.045);
        assert_eq!(w, 0.25);
    }

    #[test]
    fn bearing_is_positive_to_the_left() {
        let p = Pose2::new(0.0, 0.0, 0.0);
        assert!(p.bearing_to(1.0, 0.5) > 0.0);
        assert!(p.bearing_to(1.0, -0.5) < 0.0);
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
    }
}
