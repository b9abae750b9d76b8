//! A top-down picture of a scene with the robot's trajectory, for people (`arlpipe sim`).

use super::Scene;
use crate::sim::{ObjectShape, Pose2, Rgb};

/// Renders `scene` seen from above as a `size`×`size` RGB image (u8, row-major): the ground
/// texture, the objects at their current poses, `trajectory` as a white line with the start
/// marked by a ring and the final robot body in dark gray with a heading tick.
pub fn top_down_map(scene: &Scene, trajectory: &[Pose2], size: usize) -> Vec<u8> {
    let size = size.max(8);
    // the square of the world to show: the track or arena, or everything that moved
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    let mut include = |x: f32, y: f32, r: f32| {
        lo = [lo[0].min(x - r), lo[1].min(y - r)];
        hi = [hi[0].max(x + r), hi[1].max(y + r)];
    };
    match scene.ground {
        crate::sim::Ground::CircleLine { radius, .. } => include(0.0, 0.0, radius + 0.15),
        crate::sim::Ground::Arena { half_size, .. } => include(0.0, 0.0, half_size + 0.1),
        crate::sim::Ground::Plain { .. } => {}
    }
    for p in trajectory.iter().chain(std::iter::once(&scene.robot)) {
        include(p.x, p.y, 0.15);
    }
    for o in &scene.objects {
        include(o.pose.x, o.pose.y, 0.15);
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.3);
    let (cx, cy) = ((lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5);
    let scale = span / size as f32;
    let world = |px: usize, py: usize| (cx - span * 0.5 + (px as f32 + 0.5) * scale, cy + span * 0.5 - (py as f32 + 0.5) * scale);
    let to_px = |x: f32, y: f32| ((x - cx + span * 0.5) / scale, (cy + span * 0.5 - y) / scale);
    let mut img = vec![0u8; size * size * 3];
    let put = |img: &mut Vec<u8>, px: isize, py: isize, c: Rgb| {
        if px >= 0 && py >= 0 && (px as usize) < size && (py as usize) < size {
            let k = (py as usize * size + px as usize) * 3;
            for ch in 0..3 {
                img[k + ch] = (c[ch].clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    };
    for py in 0..size {
        for px in 0..size {
            let (x, y) = world(px, py);
            let mut c = scene.ground.color_at(x, y);
            for o in &scene.objects {
                let (dx, dy) = (x - o.pose.x, y - o.pose.y);
                let inside = match o.shape {
                    ObjectShape::Cube { size } => {
                        let (s, co) = o.pose.yaw.sin_cos();
                        let (lx, ly) = (co * dx + s * dy, -s * dx + co * dy);
                        lx.abs() <= size * 0.5 && ly.abs() <= size * 0.5
                    }
                    _ => dx * dx + dy * dy <= o.shape.footprint_radius().powi(2),
                };
                if inside {
                    c = o.color;
                }
            }
            put(&mut img, px as isize, py as isize, c);
        }
    }
    let disc = |img: &mut Vec<u8>, p: &Pose2, r: f32, ring: bool, c: Rgb| {
        let (qx, qy) = to_px(p.x, p.y);
        let rp = r / scale;
        let n = rp.ceil() as isize + 1;
        for dy in -n..=n {
            for dx in -n..=n {
                let d = ((dx * dx + dy * dy) as f32).sqrt();
                if (!ring && d <= rp) || (ring && (d - rp).abs() <= 1.0) {
                    put(img, qx as isize + dx, qy as isize + dy, c);
                }
            }
        }
    };
    if let Some(first) = trajectory.first() {
        disc(&mut img, first, scene.robot_radius, true, [1.0; 3]);
    }
    for w in trajectory.windows(2) {
        let (a, b) = (to_px(w[0].x, w[0].y), to_px(w[1].x, w[1].y));
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for k in 0..=steps {
            let t = k as f32 / steps as f32;
            put(&mut img, (a.0 + t * (b.0 - a.0)) as isize, (a.1 + t * (b.1 - a.1)) as isize, [1.0; 3]);
        }
    }
    disc(&mut img, &scene.robot, scene.robot_radius, false, [0.25; 3]);
    let (hx, hy) = scene.robot.heading();
    for k in 0..(scene.robot_radius * 1.6 / scale) as usize {
        let d = k as f32 * scale;
        let (qx, qy) = to_px(scene.robot.x + hx * d, scene.robot.y + hy * d);
        put(&mut img, qx as isize, qy as isize, [1.0, 1.0, 1.0]);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::{make_env, BenchConfig, BenchmarkId};
    use crate::rng::rng_from_seed;

    #[test]
    fn map_shows_the_object_colour_and_the_trajectory() {
        let mut env = make_env(BenchmarkId::Po, &BenchConfig::default()).unwrap();
        env.set_task(1).unwrap();
        env.reset(&mut rng_from_seed(2));
        let mut poses = vec![env.scene().unwrap().robot];
        for _ in 0..5 {
            env.step(3).unwrap();
            poses.push(env.scene().unwrap().robot);
        }
        let scene = env.scene().unwrap();
        let img = top_down_map(&scene, &poses, 120);
        assert_eq!(img.len(), 120 * 120 * 3);
        let c = scene.objects[0].color.map(|v| (v * 255.0).round() as u8);
        assert!(img.chunks(3).any(|p| p == c), "the cube is drawn");
        assert!(img.chunks(3).filter(|p| *p == [255, 255, 255]).count() > 20, "the trajectory is drawn");
    }
}
