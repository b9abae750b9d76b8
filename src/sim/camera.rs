//! A pinhole camera mounted on the robot.

use super::robot::Pose2;

/// Where the camera sits on the robot and how it looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraMount {
    /// Distance of the camera ahead of the robot's centre (m).
    pub forward: f32,
    /// Height of the camera above the ground (m).
    pub height: f32,
    /// Pitch below the horizon (radians; 0 = level).
    pub pitch: f32,
    /// Horizontal aperture (radians); pixels are square.
    pub fov: f32,
}

/// A camera in the world: its centre and orthonormal axes in world (y-up) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Optical centre (world coordinates).
    pub origin: [f32; 3],
    /// Viewing direction.
    pub forward: [f32; 3],
    /// Image right.
    pub right: [f32; 3],
    /// Image up.
    pub up: [f32; 3],
    /// tan of half the horizontal aperture.
    pub tan_half_fov: f32,
}

impl Camera {
    /// The camera of a robot at `pose` with the given mount.
    pub fn on_robot(pose: Pose2, mount: &CameraMount) -> Self {
        let (c, s) = pose.heading();
        // planar (x, y) -> world (x, ·, -y)
        let f0 = [c, 0.0, -s];
        let up0 = [0.0, 1.0, 0.0];
        let right = [s, 0.0, c];
        let (cp, sp) = (mount.pitch.cos(), mount.pitch.sin());
        let forward = [f0[0] * cp - up0[0] * sp, -sp, f0[2] * cp];
        let up = [f0[0] * sp, cp, f0[2] * sp];
        let origin = [pose.x + c * mount.forward, mount.height, -(pose.y + s * mount.forward)];
        Camera { origin, forward, right, up, tan_half_fov: (mount.fov * 0.5).tan() }
    }

    /// Unit ray direction through image point `(u, v)`, both in [−1, 1]: u left → right,
    /// v bottom → top, scaled so u = ±1 is the horizontal aperture's edge (`aspect` =
    /// height / width scales v).
    #[inline]
    pub fn ray_dir(&self, u: f32, v: f32, aspect: f32) -> [f32; 3] {
        let a = u * self.tan_half_fov;
        let b = v * self.tan_half_fov * aspect;
        let d = [
            self.forward[0] + a * self.right[0] + b * self.up[0],
            self.forward[1] + a * self.right[1] + b * self.up[1],
            self.forward[2] + a * self.right[2] + b * self.up[2],
        ];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [d[0] / n, d[1] / n, d[2] / n]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_camera_looks_along_the_heading_and_pitch_looks_down() {
        let mount = CameraMount { forward: 0.04, height: 0.05, pitch: 0.0, fov: 50f32.to_radians() };
        let cam = Camera::on_robot(Pose2::new(0.0, 0.0, std::f32::consts::FRAC_PI_2), &mount);
        // heading +y planar = world -z
        assert!((cam.forward[2] + 1.0).abs() < 1e-6 && cam.forward[1].abs() < 1e-6);
        assert!((cam.origin[2] + 0.04).abs() < 1e-6);
        let down = Camera::on_robot(Pose2::default(), &CameraMount { pitch: 0.3, ..mount });
        assert!(down.forward[1] < 0.0 && down.up[1] > 0.0);
        // the right edge of the image looks to the robot's right (world +z at yaw 0)
        let d = down.ray_dir(1.0, 0.0, 1.0);
        assert!(d[2] > 0.0);
    }
}
