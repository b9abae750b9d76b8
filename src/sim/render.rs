//! Renderers: turn a camera view of a [`World`] into an RGB image.
//!
//! [`RayCaster`] casts one ray per sample against the objects' colliders and intersects the
//! ground plane analytically; shading is Lambert plus ambient under one directional light
//! (by default the authors' sun, see [`RayCaster`]).
//! Objects are intersected by the closed forms of `sim::shapes` in each collider's frame, or
//! (`closed_form = false`) by parry's `cast_ray_and_get_normal` through rapier's query
//! pipeline, the reference the closed forms are tested against. A query pipeline is a
//! borrowed view built per frame, so each thread rendering its own world has its own
//! (rapier's `QueryPipeline` is not `Sync`). Rays that miss every object's bounding sphere
//! skip both.

use super::camera::Camera;
use super::ground::Rgb;
use super::shapes::cast_local;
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
///
/// Shading: one directional light (a sun, no shadows) plus an ambient term, as gz-sim
/// lights a scene whose materials have ambient = diffuse = albedo: a surface of albedo c
/// with unit normal n shows c·(`ambient` + `diffuse`·max(0, n·l)), each channel clamped to
/// at most 1 (`l` the unit direction towards the light). Rays that hit nothing show `sky`
/// unlit, as a rendering background does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayCaster {
    /// Unit direction towards the light (world, y-up).
    pub light: [f32; 3],
    /// Ambient light (the scene's ambient times a material's ambient albedo).
    pub ambient: f32,
    /// Diffuse intensity of the light.
    pub diffuse: f32,
    /// Colour of rays that hit nothing.
    pub sky: Rgb,
    /// Farthest distance a ray looks (m).
    pub max_distance: f32,
    /// Intersect objects with the closed forms of `sim::shapes` (default, several times
    /// faster) instead of parry's `cast_ray_and_get_normal` through the query pipeline;
    /// the two give the same images (tested).
    pub closed_form: bool,
}

/// The sun of the authors' PO and RP worlds, as an sdf `<direction>` (the direction the
/// light travels, z-up: planar x, y, then height): from behind a robot facing +x, 35° above
/// the horizon (catching_robot.sdf:40-52, pushing_objects.sdf).
pub const SUN_PO_RP: [f32; 3] = [1.0, 0.0, -0.7];
/// The sun of the authors' LF world, as an sdf `<direction>` (colored_line_following.sdf:40-52).
pub const SUN_LF: [f32; 3] = [-0.5, 0.1, -0.9];
/// The light of this project's worlds before the authors' (until 2026-12-17), as an sdf
/// `<direction>`: towards the light (−0.4, 1, 0.3) in the renderer's y-up world.
pub const SUN_BEFORE: [f32; 3] = [0.4, 0.3, -1.0];

/// The unit direction towards a light that travels along `direction` (sdf convention: z-up,
/// planar x and y), in the renderer's y-up world where the planar point (x, y) is
/// (x, 0, −y); `None` for a zero or non-finite direction.
pub fn towards_light(direction: [f32; 3]) -> Option<[f32; 3]> {
    // travel (x, y, z) is world (x, z, −y); towards the light is its opposite
    let l = [-direction[0], -direction[2], direction[1]];
    let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    (n.is_finite() && n > 0.0).then(|| [l[0] / n, l[1] / n, l[2] / n])
}

impl Default for RayCaster {
    /// The authors' PO/RP lighting: the sun [`SUN_PO_RP`] of diffuse 0.8, ambient 0.4 (the
    /// scene's ambient, catching_robot.sdf, pushing_objects.sdf) and sdformat's default
    /// background, 0.7 gray (their worlds have no `<scene>` element).
    fn default() -> Self {
        RayCaster::sun(SUN_PO_RP, 0.8, 0.4, [0.7; 3]).expect("a nonzero direction")
    }
}

impl RayCaster {
    /// A ray caster lit by a sun travelling along `direction` (sdf convention, see
    /// [`towards_light`]) of intensity `diffuse`, plus `ambient`, with background `sky`;
    /// `None` for a zero direction.
    pub fn sun(direction: [f32; 3], diffuse: f32, ambient: f32, sky: Rgb) -> Option<Self> {
        Some(RayCaster { light: towards_light(direction)?, ambient, diffuse, sky, max_distance: 50.0, closed_form: true })
    }

    #[inline]
    fn shade(&self, n: [f32; 3]) -> f32 {
        let d = n[0] * self.light[0] + n[1] * self.light[1] + n[2] * self.light[2];
        self.ambient + self.diffuse * d.max(0.0)
    }
}

/// Colour `c` under shade `k`, each channel clamped to at most 1.
#[inline]
fn lit(c: Rgb, k: f32) -> Rgb {
    [(c[0] * k).min(1.0), (c[1] * k).min(1.0), (c[2] * k).min(1.0)]
}

/// Does the ray from `o` along `d` (not necessarily unit; `n2` = |d|²) meet the sphere
/// (`c`, `r`) ahead of its origin? Written without square roots.
#[inline]
fn ray_meets_sphere(o: [f32; 3], d: [f32; 3], n2: f32, c: [f32; 3], r: f32) -> bool {
    let oc = [c[0] - o[0], c[1] - o[1], c[2] - o[2]];
    let tca = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let oc2 = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2];
    let r2n = r * r * n2;
    // distance² of the centre from the line ≤ r², and the sphere not wholly behind
    oc2 * n2 - tca * tca <= r2n && (tca >= 0.0 || tca * tca <= r2n)
}

/// `Rᵀ v` for a row-major rotation `R` (world to local).
#[inline]
fn to_local(r: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// `R v` for a row-major rotation `R` (local to world).
#[inline]
fn to_world(r: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// The pixel rectangle (columns, rows; half-open) outside which no ray can meet the sphere
/// (`c`, `r`): the sphere's bounding box in camera coordinates projected on the image, one
/// pixel wider on every side. The whole image when the sphere reaches the camera plane.
fn screen_rect(camera: &Camera, c: [f32; 3], r: f32, req: &ImageRequest) -> ([usize; 2], [usize; 2]) {
    let full = ([0, req.width], [0, req.height]);
    let p = [c[0] - camera.origin[0], c[1] - camera.origin[1], c[2] - camera.origin[2]];
    let dot = |a: [f32; 3]| a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
    let (x, y, z) = (dot(camera.right), dot(camera.up), dot(camera.forward));
    if z - r <= 1e-4 {
        return full;
    }
    let bounds = |m: f32| {
        let q = [(m - r) / (z - r), (m - r) / (z + r), (m + r) / (z - r), (m + r) / (z + r)];
        (q.iter().copied().fold(f32::INFINITY, f32::min), q.iter().copied().fold(f32::NEG_INFINITY, f32::max))
    };
    let aspect = req.height as f32 / req.width as f32;
    let (u0, u1) = bounds(x);
    let (v0, v1) = bounds(y);
    let t = camera.tan_half_fov;
    let to_px = |u: f32, n: usize| ((u / t + 1.0) * 0.5 * n as f32).clamp(-1.0, n as f32 + 1.0);
    let j0 = to_px(u0, req.width).floor() as isize - 1;
    let j1 = to_px(u1, req.width).ceil() as isize + 1;
    // image rows grow downwards: v = +1 is row 0
    let i0 = (req.height as f32 - to_px(v1 / aspect, req.height)).floor() as isize - 1;
    let i1 = (req.height as f32 - to_px(v0 / aspect, req.height)).ceil() as isize + 1;
    let clamp = |a: isize, n: usize| a.clamp(0, n as isize) as usize;
    ([clamp(j0, req.width), clamp(j1, req.width)], [clamp(i0, req.height), clamp(i1, req.height)])
}

impl Renderer for RayCaster {
    fn render(&self, world: &World, camera: &Camera, req: &ImageRequest, out: &mut Vec<f32>) {
        out.clear();
        out.reserve(req.rows.len() * req.width * 3);
        let phys = &world.phys;
        let objects = world.render_objects();
        // The query pipeline sees the objects only (not the ground, which is intersected
        // analytically, nor the robot the camera sits in).
        let by_parry = |_: ColliderHandle, co: &Collider| usize::try_from(co.user_data).is_ok_and(|i| i < objects.len());
        let filter = QueryFilter::default().predicate(&by_parry);
        let query = phys.broad_phase.as_query_pipeline(
            phys.narrow_phase.query_dispatcher(),
            &phys.bodies,
            &phys.colliders,
            filter,
        );
        let o = camera.origin;
        let origin = Vector::new(o[0], o[1], o[2]);
        // per object and frame: the camera centre in the object's frame, and the pixels
        // its rays can reach
        let local_origin: Vec<[f32; 3]> = objects
            .iter()
            .map(|b| to_local(&b.rotation, [o[0] - b.centre[0], o[1] - b.centre[1], o[2] - b.centre[2]]))
            .collect();
        let rects: Vec<_> = objects.iter().map(|b| screen_rect(camera, b.centre, b.radius, req)).collect();
        let ground_shade = self.shade([0.0, 1.0, 0.0]);
        let s = req.supersample.max(1);
        let inv = 1.0 / (s * s) as f32;
        let aspect = req.height as f32 / req.width as f32;
        // per frame: the image-plane offsets of every sample column and row
        let t = camera.tan_half_fov;
        let col_offsets: Vec<f32> = (0..req.width * s)
            .map(|q| (2.0 * (q / s) as f32 + 2.0 * ((q % s) as f32 + 0.5) / s as f32) / req.width as f32 - 1.0)
            .map(|u| u * t)
            .collect();
        let max2 = self.max_distance * self.max_distance;
        let mut candidates: Vec<usize> = Vec::with_capacity(objects.len());
        for i in req.rows.clone() {
            for j in 0..req.width {
                candidates.clear();
                candidates.extend(
                    rects.iter().enumerate().filter(|(_, (c, r))| (c[0]..c[1]).contains(&j) && (r[0]..r[1]).contains(&i)).map(|(k, _)| k),
                );
                let mut acc = [0.0f32; 3];
                for a in 0..s {
                    let v = 1.0 - 2.0 * (i as f32 + (a as f32 + 0.5) / s as f32) / req.height as f32;
                    let bv = v * t * aspect;
                    let f = camera.forward;
                    let base = [f[0] + bv * camera.up[0], f[1] + bv * camera.up[1], f[2] + bv * camera.up[2]];
                    for &au in &col_offsets[j * s..(j + 1) * s] {
                        // the ray direction, not normalised: the ground needs no unit length
                        let d = [base[0] + au * camera.right[0], base[1] + au * camera.right[1], base[2] + au * camera.right[2]];
                        let n2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                        let t_ground = if d[1] < 0.0 { -o[1] / d[1] } else { f32::INFINITY };
                        let ground = t_ground * t_ground * n2 < max2;
                        // nearest object hit: (distance, normal, colour)
                        let mut hit: Option<(f32, [f32; 3], Rgb)> = None;
                        if candidates.iter().any(|&k| ray_meets_sphere(o, d, n2, objects[k].centre, objects[k].radius)) {
                            let n = n2.sqrt();
                            let inv_n = 1.0 / n;
                            let du = [d[0] * inv_n, d[1] * inv_n, d[2] * inv_n];
                            let max = if ground { t_ground * n } else { self.max_distance };
                            if self.closed_form {
                                for &k in &candidates {
                                    let obj = &objects[k];
                                    if let Some((t, nrm)) = cast_local(&obj.shape, local_origin[k], to_local(&obj.rotation, du))
                                        && t <= max
                                        && hit.is_none_or(|(tb, _, _)| t < tb)
                                    {
                                        hit = Some((t, to_world(&obj.rotation, nrm), obj.color));
                                    }
                                }
                            } else {
                                let ray = Ray::new(origin, Vector::new(du[0], du[1], du[2]));
                                if let Some((h, x)) = query.cast_ray_and_get_normal(&ray, max, true)
                                    && let Some(obj) = usize::try_from(phys.colliders[h].user_data).ok().and_then(|k| objects.get(k))
                                {
                                    hit = Some((x.time_of_impact, [x.normal.x, x.normal.y, x.normal.z], obj.color));
                                }
                            }
                        }
                        let c = if let Some((_, n, col)) = hit {
                            lit(col, self.shade(n))
                        } else if ground {
                            let px = o[0] + d[0] * t_ground;
                            let pz = o[2] + d[2] * t_ground;
                            lit(world.ground.color_at(px, -pz), ground_shade)
                        } else {
                            self.sky
                        };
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

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sim::{CameraMount, DiffDrive, Ground, ObjectShape, ObjectSpec, Pose2, World};

    fn scene(shape: ObjectShape, yaw: f32) -> World {
        let ground = Ground::Arena { color: [0.55; 3], line: [0.0; 3], half_size: 0.6, border: 0.03 };
        let mut w = World::new(ground, DiffDrive::default(), Pose2::new(-0.1, 0.0, 0.05), 1);
        w.add_object(ObjectSpec { shape, color: [0.85, 0.8, 0.1], mass: 1.0, pose: Pose2::new(0.15, 0.02, yaw), kinematic: true });
        w.refresh();
        w
    }

    #[test]
    fn closed_form_images_match_the_parry_query_pipeline() {
        let mount = CameraMount { forward: 0.04, height: 0.05, pitch: 0.0, fov: 50f32.to_radians() };
        let shapes = [
            (ObjectShape::Cube { size: 0.08 }, 0.995),
            (ObjectShape::Sphere { radius: 0.05 }, 0.995),
            (ObjectShape::Capsule { radius: 0.04, half_height: 0.03 }, 0.995),
            // parry's GJK cylinder cast is off by up to millimetres at the rims
            (ObjectShape::Cylinder { radius: 0.045, half_height: 0.05 }, 0.97),
        ];
        for (shape, share) in shapes {
            let w = scene(shape, 0.4);
            let cam = Camera::on_robot(w.robot_pose(), &mount);
            let req = ImageRequest { width: 20, height: 20, rows: 0..20, supersample: 2 };
            let (mut fast, mut reference) = (Vec::new(), Vec::new());
            RayCaster::default().render(&w, &cam, &req, &mut fast);
            RayCaster { closed_form: false, ..RayCaster::default() }.render(&w, &cam, &req, &mut reference);
            assert_eq!(fast.len(), 20 * 20 * 3);
            // brighter than the 0.7 sky and the object's lit top: its face towards the robot
            let object = fast.iter().zip(&reference).filter(|(a, _)| **a > 0.75).count();
            assert!(object > 30, "{shape:?}: the object is in view");
            let same = fast.iter().zip(&reference).filter(|(a, b)| (*a - *b).abs() <= 1.5 / 255.0).count();
            assert!(same as f32 >= share * fast.len() as f32, "{shape:?}: {same} of {} values agree", fast.len());
        }
    }

    #[test]
    fn screen_rect_culling_loses_no_object_pixel() {
        // every ray that meets the bounding sphere starts in a pixel of the rectangle
        let mount = CameraMount { forward: 0.04, height: 0.05, pitch: 0.3, fov: 50f32.to_radians() };
        for (x, y) in [(0.15, 0.02), (0.08, -0.06), (0.4, 0.2), (0.06, 0.0)] {
            let cam = Camera::on_robot(Pose2::new(-0.02, 0.01, 0.2), &mount);
            let c = [x, 0.05, -y];
            let r = 0.06;
            let req = ImageRequest { width: 20, height: 20, rows: 0..20, supersample: 4 };
            let (cols, rows) = screen_rect(&cam, c, r, &req);
            for i in 0..20 {
                for j in 0..20 {
                    for (a, b) in [(0.05, 0.05), (0.95, 0.05), (0.05, 0.95), (0.95, 0.95), (0.5, 0.5)] {
                        let v = 1.0 - 2.0 * (i as f32 + a) / 20.0;
                        let u = 2.0 * (j as f32 + b) / 20.0 - 1.0;
                        if ray_meets_sphere(cam.origin, cam.ray_dir(u, v, 1.0), 1.0, c, r) {
                            assert!((cols[0]..cols[1]).contains(&j) && (rows[0]..rows[1]).contains(&i), "pixel {i},{j} outside {cols:?} {rows:?}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn sdf_light_directions_convert_to_the_y_up_world() {
        // the authors' PO/RP sun travels along +x and down: it shines from −x, above
        let l = towards_light(SUN_PO_RP).unwrap();
        let n = (1.0f32 + 0.49).sqrt();
        assert!((l[0] + 1.0 / n).abs() < 1e-6 && (l[1] - 0.7 / n).abs() < 1e-6 && l[2] == 0.0, "{l:?}");
        // planar +y is world −z: a light travelling along planar +y comes from world +z
        let l = towards_light([0.0, 1.0, 0.0]).unwrap();
        assert_eq!(l, [0.0, 0.0, 1.0]);
        // the light before the authors': towards (−0.4, 1, 0.3), normalised
        let l = towards_light(SUN_BEFORE).unwrap();
        let n = (0.16f32 + 1.0 + 0.09).sqrt();
        assert!((l[0] + 0.4 / n).abs() < 1e-6 && (l[1] - 1.0 / n).abs() < 1e-6 && (l[2] - 0.3 / n).abs() < 1e-6);
        assert!(towards_light([0.0; 3]).is_none() && RayCaster::sun([0.0; 3], 0.8, 0.4, [0.7; 3]).is_none());
    }

    #[test]
    fn shading_is_ambient_plus_diffuse_clamped_at_1_and_the_sky_is_unlit() {
        // a camera looking down at a plain floor, level with the horizon at the top rows
        let floor = |g: Rgb| {
            let mut w = World::new(Ground::Plain { color: g }, DiffDrive::default(), Pose2::default(), 1);
            w.refresh();
            w
        };
        let mount = CameraMount { forward: 0.0, height: 0.05, pitch: 0.3, fov: 50f32.to_radians() };
        let cam = Camera::on_robot(Pose2::default(), &mount);
        let req = ImageRequest { width: 8, height: 8, rows: 0..8, supersample: 1 };
        let rc = RayCaster::default();
        let up = rc.light[1];
        let mut out = Vec::new();
        rc.render(&floor([0.3; 3]), &cam, &req, &mut out);
        let bottom = &out[out.len() - 3..];
        assert_eq!(bottom, [quantise(0.3 * (0.4 + 0.8 * up)); 3], "the floor's shade");
        // under the LF sun (almost overhead: shade 1.10) a bright colour saturates at 1
        // instead of overflowing, channel by channel
        let lf = RayCaster::sun(SUN_LF, 0.8, 0.4, [0.7; 3]).unwrap();
        let k = 0.4 + 0.8 * lf.light[1];
        assert!(k > 1.09, "{k}");
        lf.render(&floor([1.0, 0.5, 0.0]), &cam, &req, &mut out);
        let bottom = &out[out.len() - 3..];
        assert_eq!(bottom, [1.0, quantise(0.5 * k), 0.0]);
        // a camera looking up sees the unlit sky
        let sky_cam = Camera::on_robot(Pose2::default(), &CameraMount { pitch: -0.8, ..mount });
        rc.render(&floor([0.3; 3]), &sky_cam, &req, &mut out);
        assert_eq!(&out[..3], [quantise(0.7); 3]);
        // the faces of a cube towards the PO/RP sun are lit, those away from it ambient only
        let lit_face = rc.shade([-1.0, 0.0, 0.0]);
        let dark_face = rc.shade([1.0, 0.0, 0.0]);
        assert!((dark_face - 0.4).abs() < 1e-6 && lit_face > 1.0, "{lit_face} {dark_face}");
    }

    #[test]
    fn quantised_values_are_multiples_of_1_over_255() {
        for v in [0.0f32, 0.1234, 0.5, 0.999, 1.3, -0.2] {
            let q = quantise(v);
            assert!(((q * 255.0).round() - q * 255.0).abs() < 1e-4 && (0.0..=1.0).contains(&q));
        }
    }
}
