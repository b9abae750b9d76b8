//! Renderers: turn a camera view of a [`World`] into an RGB image.
//!
//! [`RayCaster`] casts one ray per sample through rapier's query pipeline
//! (`cast_ray_and_get_normal` against the same colliders the physics uses) and intersects the
//! ground plane analytically; shading is Lambert plus ambient under one directional light.
//! A query pipeline is a borrowed view built per frame, so each thread rendering its own
//! world has its own (rapier's `QueryPipeline` is not `Sync`).

use super::camera::Camera;
use super::ground::Rgb;
use super::world::World;
use rapier3d::prelude::*;
use std::ops::Range;

/// Rounds a value in [0, 1] to the nearest multiple of 1/255 (an 8-bit camera), so storing
/// it as `u8` is lossless.
#[inline]
pub fn quantise(v: f32) -> f32 {
    (v.clamp(0.0, 1.0) * 255.0).round() / 255.0
}

/// Which part of which image to render.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageRequest {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// The rows to render (the output holds only these).
    pub rows: Range<usize>,
    /// s: each pixel is the mean of s×s rays on a regular grid inside it.
    pub supersample: usize,
}

/// Something that renders a camera view of a world.
pub trait Renderer {
    /// Renders `req` of the view of `camera` in `world` into `out` (cleared first): rows of
    /// `req.rows` top to bottom, HWC, every value quantised to a multiple of 1/255.
    fn render(&self, world: &World, camera: &Camera, req: &ImageRequest, out: &mut Vec<f32>);
}

/// The CPU ray caster (always built, the default renderer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayCaster {
    /// Unit direction towards the light (world, y-up).
    pub light: [f32; 3],
    /// Ambient share of the shading (0..1).
    pub ambient: f32,
    /// Colour of rays that hit nothing.
    pub sky: Rgb,
    /// Farthest distance a ray looks (m).
    pub max_distance: f32,
}

impl Default for RayCaster {
    fn default() -> Self {
        let l = [0.35f32, 1.0, 0.25];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        RayCaster { light: [l[0] / n, l[1] / n, l[2] / n], ambient: 0.35, sky: [0.78, 0.80, 0.84], max_distance: 50.0 }
    }
}

impl RayCaster {
    #[inline]
    fn shade(&self, n: [f32; 3]) -> f32 {
        let d = n[0] * self.light[0] + n[1] * self.light[1] + n[2] * self.light[2];
        self.ambient + (1.0 - self.ambient) * d.max(0.0)
    }
}

impl Renderer for RayCaster {
    fn render(&self, world: &World, camera: &Camera, req: &ImageRequest, out: &mut Vec<f32>) {
        out.clear();
        out.reserve(req.rows.len() * req.width * 3);
        let phys = &world.phys;
        let has_objects = world.n_objects() > 0;
        let filter = QueryFilter::default()
            .exclude_collider(world.robot_collider)
            .exclude_collider(world.ground_collider);
        let query = phys.broad_phase.as_query_pipeline(
            phys.narrow_phase.query_dispatcher(),
            &phys.bodies,
            &phys.colliders,
            filter,
        );
        let ground_shade = self.shade([0.0, 1.0, 0.0]);
        let s = req.supersample.max(1);
        let inv = 1.0 / (s * s) as f32;
        let aspect = req.height as f32 / req.width as f32;
        let o = camera.origin;
        let origin = Vector::new(o[0], o[1], o[2]);
        for i in req.rows.clone() {
            for j in 0..req.width {
                let mut acc = [0.0f32; 3];
                for a in 0..s {
                    let v = 1.0 - 2.0 * (i as f32 + (a as f32 + 0.5) / s as f32) / req.height as f32;
                    for b in 0..s {
                        let u = 2.0 * (j as f32 + (b as f32 + 0.5) / s as f32) / req.width as f32 - 1.0;
                        let d = camera.ray_dir(u, v, aspect);
                        let t_ground = if d[1] < 0.0 { -o[1] / d[1] } else { f32::INFINITY };
                        let mut color = None;
                        if has_objects {
                            let ray = Ray::new(origin, Vector::new(d[0], d[1], d[2]));
                            let max = t_ground.min(self.max_distance);
                            if let Some((h, hit)) = query.cast_ray_and_get_normal(&ray, max, true)
                                && let Some(c) = world.object_color(phys.colliders[h].user_data)
                            {
                                let k = self.shade([hit.normal.x, hit.normal.y, hit.normal.z]);
                                color = Some([c[0] * k, c[1] * k, c[2] * k]);
                            }
                        }
                        let c = color.unwrap_or_else(|| {
                            if t_ground < self.max_distance {
                                let px = o[0] + d[0] * t_ground;
                                let pz = o[2] + d[2] * t_ground;
                                let g = world.ground.color_at(px, -pz);
                                [g[0] * ground_shade, g[1] * ground_shade, g[2] * ground_shade]
                            } else {
                                self.sky
                            }
                        });
                        acc[0] += c[0];
                        acc[1] += c[1];
                        acc[2] += c[2];
                    }
                }
                out.push(quantise(acc[0] * inv));
                out.push(quantise(acc[1] * inv));
                out.push(quantise(acc[2] * inv));
            }
        }
    }
}
