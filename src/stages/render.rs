//! Stage `render`: the closest-hit loop — the lecture's whole algorithm.
//!
//! Lecture step 6:
//!
//! ```text
//! for every pixel (i, j):
//!     build the ray e + t·D                       (stage rays, camera-space form)
//!     t_best = ∞
//!     for every object: t = intersect(ray, object) (stages sphere and slab3d)
//!         if t < t_best: t_best = t, winner = object
//!     colour = winner's colour, or the background if there is none
//! ```
//!
//! The intersections are the very functions the stages teach — [`sphere_hit`] (the
//! stable form) and [`box_robust`] — not copies. The scene is first turned into
//! [`RenderScene`]: flat arrays of plain numbers at the run's precision, one per object
//! kind, with no per-object dynamic dispatch; a kind the scene does not have costs
//! nothing (no slab set-up when there are no boxes). Colour is flat, as in the lecture;
//! `shading = "facing"` in the scene multiplies it by `|N̂·D̂|` — nothing else is
//! computed unless the scene asks.

#![allow(non_snake_case)] // D, N, X, Y are the lecture's symbols.

use glam::DVec3;

use super::camera::ImagePlane;
use super::rays::direction_camera;
use super::slab3d::{BoxAt, SlabRay, box_robust, face_normal, hit_face};
use super::sphere::{SphereAt, SphereRay, T_MIN_PRIMARY, sphere_hit, sphere_normal};
use crate::output::{ExrImage, colormap};
use crate::precision::{Real, Vector3};
use crate::raster;
use crate::scene::{Scene, Shading};

/// The scene in the form the loop needs, at precision `T`.
#[derive(Clone, Debug)]
pub struct RenderScene<T: Real> {
    /// Spheres, object ids `0 .. spheres.len()`.
    pub spheres: Vec<SphereAt<T>>,
    /// Boxes, object ids after the spheres.
    pub boxes: Vec<BoxAt<T>>,
    /// Linear RGB colour per object id.
    pub colors: Vec<[f32; 3]>,
    /// Linear RGB of a miss.
    pub background: [f32; 3],
    /// Flat, or scaled by the facing ratio.
    pub shading: Shading,
}

impl<T: Real> RenderScene<T> {
    /// Flatten a scene.
    pub fn new(scene: &Scene) -> Self {
        let rgb = |c: DVec3| c.as_vec3().to_array();
        RenderScene {
            spheres: scene.spheres.iter().map(SphereAt::new).collect(),
            boxes: scene.boxes.iter().map(BoxAt::new).collect(),
            colors: scene
                .spheres
                .iter()
                .map(|s| rgb(s.color))
                .chain(scene.boxes.iter().map(|b| rgb(b.color)))
                .collect(),
            background: rgb(scene.background),
            shading: scene.shading,
        }
    }
}

/// What one pixel's ray found: every channel of `render.exr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Linear RGB: the winner's (shaded) colour, or the background on a miss.
    pub rgb: [f32; 3],
    /// 1 on a hit, 0 on a miss.
    pub alpha: f32,
    /// Euclidean distance from the eye, `t·|D|` (`+∞` on a miss).
    pub z: f32,
    /// The lecture parameter `t` (`+∞` on a miss).
    pub t: f32,
    /// World-space outward unit normal (0 on a miss).
    pub normal: [f32; 3],
    /// Object id of the winner, −1 on a miss.
    pub id: i32,
}

/// The nearest hit along `e + t·D`: `(t, object id, outward unit normal)`.
#[inline]
pub fn closest_hit<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
) -> Option<(T, usize, T::V3)> {
    let t_min = T::from_f64(T_MIN_PRIMARY);
    let mut best_t = T::INFINITY;
    let mut best: Option<usize> = None;
    let sphere_ray = SphereRay::new(e, D);
    for (k, s) in scene.spheres.iter().enumerate() {
        if let Some(t) = sphere_hit(&sphere_ray, s.center, s.radius, t_min)
            && t < best_t
        {
            best_t = t;
            best = Some(k);
        }
    }
    let mut box_hit = None;
    if !scene.boxes.is_empty() {
        let ray = SlabRay::new(e, D);
        for (k, b) in scene.boxes.iter().enumerate() {
            let s = box_robust(&ray, b.min, b.max);
            if let Some(t) = s.t
                && t < best_t
            {
                best_t = t;
                best = Some(scene.spheres.len() + k);
                box_hit = Some(s);
            }
        }
    }
    let id = best?;
    let N = if id < scene.spheres.len() {
        sphere_normal(&sphere_ray, scene.spheres[id].center, best_t)
    } else {
        // A box won last, so `box_hit` is its slab result.
        let face = box_hit
            .and_then(|s| hit_face(&s, D.to_array()))
            .unwrap_or(0);
        T::V3::from_dvec3(face_normal(face))
    };
    Some((best_t, id, N))
}

/// Trace one pixel.
#[inline]
pub fn trace_pixel<T: Real>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    i: u32,
    j: u32,
) -> Sample {
    let e = plane.e;
    let D = direction_camera(plane, i, j);
    match closest_hit(scene, e, D) {
        None => Sample {
            rgb: scene.background,
            alpha: 0.0,
            z: f32::INFINITY,
            t: f32::INFINITY,
            normal: [0.0; 3],
            id: -1,
        },
        Some((t, id, N)) => {
            let base = scene.colors[id];
            let rgb = match scene.shading {
                Shading::Flat => base,
                Shading::Facing => {
                    let facing = (N.dot(D) / D.length()).abs().to_f64() as f32;
                    base.map(|c| c * facing)
                }
            };
            Sample {
                rgb,
                alpha: 1.0,
                z: (t * D.length()).to_f64() as f32,
                t: t.to_f64() as f32,
                normal: N.to_array().map(|x| x.to_f64() as f32),
                id: id as i32,
            }
        }
    }
}

/// Trace every pixel, rows in parallel, in storage order; `row_done` is called after
/// each row (for a progress bar).
pub fn render<T: Real>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    row_done: &(dyn Fn() + Sync),
) -> Vec<Sample> {
    raster::map_pixels(plane.X, plane.Y, row_done, |i, j| {
        trace_pixel(scene, plane, i, j)
    })
}

/// `render.png`: linear RGB encoded with the sRGB transfer function, 8 bits, clamped to
/// `[0, 1]`.
pub fn png_image(X: u32, Y: u32, samples: &[Sample]) -> image::RgbImage {
    let rgb: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.rgb.map(|c| colormap::linear_to_srgb8(f64::from(c))))
        .collect();
    image::RgbImage::from_raw(X, Y, rgb).expect("one RGB triple per pixel")
}

/// The channels of `render.exr`, in this order.
pub const EXR_CHANNELS: [&str; 10] = ["R", "G", "B", "A", "Z", "t", "N.X", "N.Y", "N.Z", "id"];

/// `render.exr`: `R G B A Z t N.X N.Y N.Z id`, filled in one pass over the samples.
pub fn exr_image(X: u32, Y: u32, samples: &[Sample]) -> ExrImage {
    let mut channels: [Vec<f32>; 10] = std::array::from_fn(|_| Vec::with_capacity(samples.len()));
    for s in samples {
        let values = [
            s.rgb[0],
            s.rgb[1],
            s.rgb[2],
            s.alpha,
            s.z,
            s.t,
            s.normal[0],
            s.normal[1],
            s.normal[2],
            s.id as f32,
        ];
        for (channel, value) in channels.iter_mut().zip(values) {
            channel.push(value);
        }
    }
    EXR_CHANNELS.iter().zip(channels).fold(
        ExrImage::new(X as usize, Y as usize),
        |img, (name, data)| img.with(name, data),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::camera::camera_frame;

    fn scene(text: &str) -> (RenderScene<f32>, ImagePlane<f32>) {
        let s = Scene::parse("t", text).unwrap();
        let f = camera_frame(s.camera.eye, s.camera.coi, s.camera.up).unwrap();
        (RenderScene::new(&s), ImagePlane::new(&s.camera, &f))
    }

    #[test]
    fn the_nearer_object_wins_and_misses_are_background() {
        let (rs, plane) = scene(
            "background = [0.5, 0.25, 0]\n[camera]\neye = [0, 0, 10]\nfov_y = 90\nresolution = [11, 11]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [1, 0, 0]\n\
             [[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\ncolor = [0, 1, 0]\n",
        );
        let centre = trace_pixel(&rs, &plane, 5, 5);
        assert_eq!(
            (centre.id, centre.t, centre.z, centre.alpha),
            (0, 9.0, 9.0, 1.0)
        );
        assert_eq!(centre.normal, [0.0, 0.0, 1.0]);
        assert_eq!(centre.rgb, [1.0, 0.0, 0.0]);
        let corner = trace_pixel(&rs, &plane, 0, 0);
        assert_eq!((corner.id, corner.alpha), (-1, 0.0));
        assert!(corner.z.is_infinite() && corner.t.is_infinite());
        assert_eq!(corner.rgb, [0.5, 0.25, 0.0]);
    }

    #[test]
    fn facing_shading_scales_by_the_cosine() {
        let (mut rs, plane) = scene(
            "shading = \"facing\"\n[camera]\neye = [0, 0, 10]\nfov_y = 90\nresolution = [11, 11]\n\
             [[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\ncolor = [1, 1, 1]\n",
        );
        let s = trace_pixel(&rs, &plane, 8, 5);
        // D = (6/11, 0, −1): |N̂·D̂| = 1/√(1 + 36/121).
        let expect = 1.0 / (1.0f32 + 36.0 / 121.0).sqrt();
        assert!((s.rgb[0] - expect).abs() < 1e-6, "{s:?}");
        rs.shading = Shading::Flat;
        assert_eq!(trace_pixel(&rs, &plane, 8, 5).rgb, [1.0, 1.0, 1.0]);
    }
}
