//! Stage `transform`: the ray in an object's own space, and the normal on the way back.
//!
//! The step after the slabs. An ellipsoid, an oriented box, a cylinder or a cone is a
//! *unit shape* placed by an affine map `M`, `p = A·p′ + c` (`A` its linear part, `c` its
//! translation). The lecture intersects it where it is simple:
//!
//! ```text
//! e′ = M⁻¹(e, 1) = A⁻¹(e − c)      the eye in object space
//! D′ = M⁻¹(D, 0) = A⁻¹D            the direction: no translation, and NOT normalised
//! t  = the unit shape's own test on e′ + t·D′   (the sphere's stable form, the slabs of
//!                                               [−1, 1]³, the cylinder, the cone)
//! p  = e + t·D                      the same t in both spaces, because D′ keeps its length
//! n′ = the unit shape's normal at p′ = e′ + t·D′
//! N  = A⁻ᵀn′ / |A⁻ᵀn′|              the world normal: by the inverse transpose, not by A
//! ```
//!
//! Why `A⁻ᵀ`: a tangent `τ′` maps as `A·τ′`, and a normal must stay perpendicular to
//! every tangent: `(A⁻ᵀn′)·(Aτ′) = n′ᵀA⁻¹Aτ′ = n′·τ′ = 0`. Mapping the normal as a tangent,
//! `A·n′`, is right only when `A` is a rotation times a uniform scale; under a stretch it
//! leans towards the long axis.
//!
//! The stage shows one ray, both ways, in `transform.spaces.png` (its numbers in
//! `transform.json`, the same as `--pixel`'s trace of that pixel): the ray of `--pixel`, or
//! else the pixel where the wrong normal is furthest from the right one. Over every pixel
//! it writes the angle between the two normals, `transform.normals.exr` and `.png`. A scene
//! with no placed object gets a built-in teaching ellipsoid in the figure instead.
//!
//! The intersection is [`crate::shapes::placed`]'s, the renderer's own: this stage draws
//! and counts, it computes nothing of its own.
#![allow(non_snake_case)] // the lecture's symbols: A, D, M, N

use std::sync::Arc;

use glam::{DMat4, DVec3};
use rayon::prelude::*;
use serde_json::json;

use super::camera::{Frame, ImagePlane};
use super::rays::direction_camera;
use super::render::{self, Accel, Kernel, RenderScene};
use crate::arch::Element;
use crate::draw::{self, fmt_t, palette};
use crate::output::{Artifact, ExrOf, colormap};
use crate::precision::{Real, Vector3};
use crate::scene::{Placed, Scene, Shape};
use crate::shapes::placed::{PlacedAt, placed_object_normal};
use crate::trace::{ObjectTrace, placed_trace};

mod figure;
use figure::spaces_figure;

/// The two normals of a pixel that sees a placed object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelNormals {
    /// The object's id.
    pub id: usize,
    /// The hit's `t`, in `f64`.
    pub t: f64,
    /// `N = A⁻ᵀn′`, normalised (used).
    pub N: DVec3,
    /// `A·n′`, normalised (wrong).
    pub W: DVec3,
    /// The angle between them, in degrees.
    pub angle: f64,
    /// `|N·D̂|`: 1 facing the eye, 0 at a silhouette.
    pub facing: f64,
}

/// The angle between two unit vectors in degrees, as `atan2(|a × b|, a·b)`: accurate at
/// small angles too, where `acos(a·b)` loses half its digits.
pub fn angle_degrees(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// The normals of storage index `k` of `hits` (row 0 the top), when its winner is a
/// placed object.
pub fn pixel_normals<T: Real>(
    flat: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &render::Hits<T>,
    k: usize,
) -> Option<PixelNormals> {
    let (t, id) = hits.hit(k)?;
    let first = flat.spheres.len() + flat.boxes.len();
    let o = flat.placed.get(id.checked_sub(first)?)?;
    let X = hits.X as usize;
    let (i, j) = ((k % X) as u32, hits.Y - 1 - (k / X) as u32);
    let D = direction_camera(plane, i, j);
    let n1 = placed_object_normal(o, plane.e, D, t);
    let N = o.placement.normal_to_world(n1).to_dvec3();
    let W = o.placement.normal_as_tangent(n1).to_dvec3();
    Some(PixelNormals {
        id,
        t: t.to_f64(),
        N,
        W,
        angle: angle_degrees(N, W),
        facing: N.dot(D.to_dvec3().normalize()).abs(),
    })
}

/// A pixel is chosen for the figure when it faces the eye at least this much (`|N·D̂| ≥
/// ½`, within 60° of head-on): at a silhouette the picture of a normal is a point.
pub const MIN_FACING: f64 = 0.5;

/// What the image says about the two normals.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct AngleSummary {
    /// Pixels whose nearest hit is a placed object.
    pub placed_pixels: u64,
    /// The largest angle between `A·n′` and `A⁻ᵀn′`, in degrees.
    pub max_angle: f64,
    /// Its mean over those pixels.
    pub mean_angle: f64,
    /// The pixel with the largest angle among those facing the eye ([`MIN_FACING`]), else
    /// over all of them; the first in storage order on a tie.
    #[serde(skip)]
    pub chosen: Option<(usize, f64)>,
}

/// [`AngleSummary`] over every pixel, in parallel; the same for any thread count: each
/// band of rows is summed alone, and the bands' results are combined one after another
/// in band order (a parallel `reduce` would add the `f64` sums in a tree that follows
/// the work stealing).
fn summarise<T: Real>(
    flat: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &render::Hits<T>,
) -> AngleSummary {
    #[derive(Clone, Copy, Default)]
    struct Acc {
        n: u64,
        sum: f64,
        max: f64,
        facing: Option<(usize, f64)>,
        any: Option<(usize, f64)>,
    }
    let better = |a: Option<(usize, f64)>, b: Option<(usize, f64)>| match (a, b) {
        (Some(x), Some(y)) => Some(if y.1 > x.1 || (y.1 == x.1 && y.0 < x.0) {
            y
        } else {
            x
        }),
        (x, None) => x,
        (None, y) => y,
    };
    let n = hits.t.len();
    let chunk = (render::BAND_ROWS * hits.X as usize).max(1);
    let bands: Vec<Acc> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut a = Acc::default();
            for k in c * chunk..((c + 1) * chunk).min(n) {
                if let Some(p) = pixel_normals(flat, plane, hits, k) {
                    a.n += 1;
                    a.sum += p.angle;
                    a.max = a.max.max(p.angle);
                    a.any = better(a.any, Some((k, p.angle)));
                    if p.facing >= MIN_FACING {
                        a.facing = better(a.facing, Some((k, p.angle)));
                    }
                }
            }
            a
        })
        .collect();
    let acc = bands.into_iter().fold(Acc::default(), |a, b| Acc {
        n: a.n + b.n,
        sum: a.sum + b.sum,
        max: a.max.max(b.max),
        facing: better(a.facing, b.facing),
        any: better(a.any, b.any),
    });
    AngleSummary {
        placed_pixels: acc.n,
        max_angle: acc.max,
        mean_angle: if acc.n > 0 {
            acc.sum / acc.n as f64
        } else {
            0.0
        },
        chosen: acc.facing.or(acc.any),
    }
}

/// The teaching example of a scene with no placed object: an ellipsoid stretched 2 × 0.6
/// × 1 and turned 30° about z, and a ray in the plane z = 0 that meets its upper flank,
/// where the wrong normal leans 22° off the right one.
pub fn teaching_example() -> (Placed, DVec3, DVec3) {
    let M =
        DMat4::from_rotation_z(30f64.to_radians()) * DMat4::from_scale(DVec3::new(2.0, 0.6, 1.0));
    let placed = Placed {
        shape: Shape::Sphere,
        matrix: M,
        color: DVec3::new(0.8, 0.5, 0.3),
        material: Default::default(),
    };
    (
        placed,
        DVec3::new(-3.0, 3.0, 0.0),
        DVec3::new(1.0, -0.8, 0.0),
    )
}

/// The ray the figure and `transform.json` show.
struct Case<T: Real> {
    /// How it was chosen: `"pixel"` (`--pixel`), `"largest angle"`, `"teaching"`.
    source: &'static str,
    pixel: Option<(u32, u32)>,
    /// The object's id (for the teaching example, 0 of its own scene of one).
    index: usize,
    placed: Placed,
    e: T::V3,
    D: T::V3,
    /// The figure's up, as near as its plane allows: the camera's `v`, or world `y` for
    /// the teaching example.
    up: DVec3,
}

/// The stage entry point: `transform.spaces.png`, `transform.normals.exr`,
/// `transform.normals.png` and `transform.json`. `pixel` is `--pixel`'s first pixel, if
/// any; `kernel` is the run's, for the pass over every pixel.
pub fn run<T: Element>(
    scene: &Scene,
    frame: &Frame,
    pixel: Option<(u32, u32)>,
    (kernel, accel): (Kernel, Accel),
    row_done: &(dyn Fn() + Sync),
) -> Vec<Artifact> {
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let [X, Y] = scene.camera.resolution;
    let flat = Arc::new(RenderScene::<T>::new(scene));
    let hits = Arc::new(if flat.placed.is_empty() {
        // Nothing to trace: every pixel sees no placed object.
        (0..Y).for_each(|_| row_done());
        render::Hits::new(X, Y)
    } else {
        let bvh = (accel == Accel::Bvh).then(|| render::bvh::Bvh::build(&flat, plane.e));
        render::trace(&flat, &plane, kernel, bvh.as_ref(), row_done).0
    });
    let summary = summarise(&flat, &plane, &hits);
    let first = scene.spheres.len() + scene.boxes.len();
    let case = choose::<T>(scene, &flat, &plane, &hits, &summary, pixel, first);
    let o = PlacedAt::<T>::new(&case.placed);
    let (ObjectTrace::Placed(trace), _) = placed_trace(case.index, &o, case.e, case.D) else {
        unreachable!("placed_trace traces a placed object")
    };
    let M = case.placed.matrix;
    let rows = |m: DMat4| {
        let t = m.transpose();
        [t.x_axis, t.y_axis, t.z_axis, t.w_axis].map(|r| r.to_array())
    };
    let angle = trace
        .normal
        .zip(trace.normal_wrong)
        .map(|(n, w)| angle_degrees(vec_of(&n), vec_of(&w)));
    let numbers = json!({
        "stage": "transform",
        "case": {
            "source": case.source,
            "pixel": case.pixel.map(|(i, j)| [i, j]),
            "e": at_precision(&crate::trace::Vec3Num::<T>::of(case.e)),
            "D": at_precision(&crate::trace::Vec3Num::<T>::of(case.D)),
        },
        "M": rows(M),
        // + 0.0: an entry −0.0 (a product of zeros) is written 0.
        "M_inv": rows(M.inverse()).map(|r| r.map(|x| x + 0.0)),
        "object": at_precision(&trace),
        "angle_degrees": angle,
        "image": summary,
        "placed_objects": flat.placed.len(),
    });
    let (w, h) = (X as usize, Y as usize);
    let exr = {
        let (flat, hits) = (Arc::clone(&flat), Arc::clone(&hits));
        ExrOf::from_rows(w, h, EXR_CHANNELS.to_vec(), move |row0, out| {
            let n = out[0].len();
            for s in 0..n {
                let k = row0 * w + s;
                let p = pixel_normals(&flat, &plane, &hits, k);
                let v = exr_values(p);
                for (channel, value) in out.iter_mut().zip(v) {
                    channel[s] = value;
                }
            }
        })
    };
    vec![
        Artifact::figure("transform.spaces.png", spaces_figure(&case, &trace, angle)),
        Artifact::exr_of("transform.normals.exr", exr),
        Artifact::figure(
            "transform.normals.png",
            normals_image(&flat, &plane, &hits, &summary),
        ),
        Artifact::json("transform.json", numbers),
    ]
}

/// A trace's value as JSON with each number in the shortest digits of its own precision,
/// as `--pixel --json` writes it (`0.1` for the `f32` nearest 0.1: through a `Value`
/// directly, an `f32` would be widened first and written `0.10000000149011612`). The
/// text is read back exactly (serde_json's `float_roundtrip`): an `f64` is the same
/// `f64`, and an `f32`'s shortest digits `d` become the `f64` nearest `d`, whose own
/// shortest digits are `d` again (a shorter decimal of that `f64` would round to the same
/// `f32` too, and `d` is the shortest).
fn at_precision(x: &impl serde::Serialize) -> serde_json::Value {
    let text = serde_json::to_string(x).expect("a trace always serialises");
    serde_json::from_str(&text).expect("serde_json reads what it writes")
}

/// The channels of `transform.normals.exr`.
pub const EXR_CHANNELS: [&str; 9] = ["angle", "t", "id", "N.X", "N.Y", "N.Z", "W.X", "W.Y", "W.Z"];

/// One pixel's values of [`EXR_CHANNELS`]: where the pixel sees no placed object, angle 0,
/// `t = +∞`, id −1 and both normals 0.
fn exr_values(p: Option<PixelNormals>) -> [f32; 9] {
    match p {
        Some(p) => [
            p.angle as f32,
            p.t as f32,
            p.id as f32,
            p.N.x as f32,
            p.N.y as f32,
            p.N.z as f32,
            p.W.x as f32,
            p.W.y as f32,
            p.W.z as f32,
        ],
        None => [0.0, f32::INFINITY, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

/// A trace vector as `f64`.
fn vec_of<T: Real>(v: &crate::trace::Vec3Num<T>) -> DVec3 {
    DVec3::from_array(v.0.map(|x| x.0.to_f64()))
}

/// The case to show: `--pixel`'s ray against the placed object it meets first (ignoring
/// the scene's other objects), else the first placed object; else the pixel of
/// [`AngleSummary::chosen`]; else the centre pixel against the first placed object; and
/// with no placed object, [`teaching_example`].
fn choose<T: Real>(
    scene: &Scene,
    flat: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &render::Hits<T>,
    summary: &AngleSummary,
    pixel: Option<(u32, u32)>,
    first: usize,
) -> Case<T> {
    if scene.placed.is_empty() {
        let (placed, e, D) = teaching_example();
        return Case {
            source: "teaching",
            pixel: None,
            index: 0,
            placed,
            e: T::V3::from_dvec3(e),
            D: T::V3::from_dvec3(D),
            up: DVec3::Y,
        };
    }
    let [X, Y] = scene.camera.resolution;
    let of_pixel = |(i, j): (u32, u32)| {
        let D = direction_camera(plane, i, j);
        let t_min = T::from_f64(super::sphere::T_MIN_PRIMARY);
        let nearest = flat
            .placed
            .iter()
            .enumerate()
            .filter_map(|(k, o)| {
                crate::shapes::placed::placed_hit(o, plane.e, D, t_min).map(|t| (t, k))
            })
            .fold(None, |best: Option<(T, usize)>, (t, k)| match best {
                Some((bt, _)) if bt <= t => best,
                _ => Some((t, k)),
            });
        (D, nearest.map_or(0, |(_, k)| k))
    };
    let (source, (i, j), k) = match (pixel, summary.chosen) {
        (Some(p), _) => {
            let (_, k) = of_pixel(p);
            ("pixel", p, k)
        }
        (None, Some((s, _))) => {
            let p = ((s % X as usize) as u32, Y - 1 - (s / X as usize) as u32);
            let id = hits.hit(s).map_or(first, |(_, id)| id);
            ("largest angle", p, id - first)
        }
        (None, None) => {
            let p = (X / 2, Y / 2);
            ("centre pixel", p, of_pixel(p).1)
        }
    };
    Case {
        source,
        pixel: Some((i, j)),
        index: first + k,
        placed: scene.placed[k],
        e: plane.e,
        D: direction_camera(plane, i, j),
        up: plane.v.to_dvec3(),
    }
}

/// `transform.normals.png`: the angle between `A·n′` and `A⁻ᵀn′` per pixel (viridis,
/// 0 dark), grey where the pixel sees no placed object.
fn normals_image<T: Real>(
    flat: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &render::Hits<T>,
    summary: &AngleSummary,
) -> draw::Figure {
    let scale = draw::scale::Scale {
        lo: 0.0,
        hi: summary.max_angle,
        log: false,
    };
    let rgb: Vec<u8> = (0..hits.t.len())
        .into_par_iter()
        .flat_map_iter(|k| match pixel_normals(flat, plane, hits, k) {
            Some(p) => colormap::viridis(scale.frac(p.angle)),
            None => [128, 128, 128],
        })
        .collect();
    let img = image::RgbImage::from_raw(hits.X, hits.Y, rgb).expect("one RGB triple per pixel");
    let scale = (summary.placed_pixels > 0).then_some(scale);
    // The sidebar: the colour bar and its swatch (300 px), then four lines of numbers.
    draw::framed_image_tall(
        &img,
        "transform: the angle between the wrong normal A·n′ and the right one A⁻ᵀn′",
        (260, 400),
        |c, x, y| {
            draw::colour_bar(
                c,
                (x, y),
                "angle (degrees)",
                scale,
                "no placed object seen",
                Some(([128, 128, 128], "no placed object")),
            );
            c.paragraph(
                x,
                y + 318.0,
                12.0,
                palette::GREY,
                &[
                    format!("{} pixels see a placed object", summary.placed_pixels),
                    format!(
                        "largest {}°, mean {}°",
                        fmt_t(summary.max_angle),
                        fmt_t(summary.mean_angle)
                    ),
                    "0 wherever A is a rotation".to_string(),
                    "times a uniform scale".to_string(),
                ],
            );
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_angle_is_accurate_at_small_angles_too() {
        let a = DVec3::X;
        for k in [1e-3f64, 1e-6, 1e-9] {
            let b = DVec3::new(k.cos(), k.sin(), 0.0);
            // acos(a·b) gives 0 for k = 1e-9 (a·b rounds to 1); atan2 keeps k.
            let rel = (angle_degrees(a, b) - k.to_degrees()).abs() / k.to_degrees();
            assert!(rel < 1e-12, "{k}: {rel}");
        }
        assert_eq!(angle_degrees(DVec3::X, DVec3::Y), 90.0);
    }

    #[test]
    fn the_teaching_rays_right_normal_is_perpendicular_to_the_surface_and_the_wrong_is_not() {
        let (placed, e, D) = teaching_example();
        let o = PlacedAt::<f64>::new(&placed);
        let (ObjectTrace::Placed(p), Some(hit)) = placed_trace(0, &o, e, D) else {
            panic!("the teaching ray hits")
        };
        let (n1, N, W) = (
            vec_of(&p.normal_object.unwrap()),
            vec_of(&p.normal.unwrap()),
            vec_of(&p.normal_wrong.unwrap()),
        );
        let A = glam::DMat3::from_mat4(placed.matrix);
        // Two tangents of the unit sphere at p′, mapped as tangents map.
        let t1 = n1.any_orthonormal_vector();
        let t2 = n1.cross(t1);
        let mut lean = 0.0f64;
        for t in [A * t1, A * t2] {
            assert!(N.dot(t).abs() < 1e-12 * t.length());
            lean = lean.max(W.dot(t).abs() / t.length());
        }
        // The wrong normal leans off the surface: sin 22° ≈ 0.37 along some tangent.
        assert!(lean > 0.3, "{lean}");
        assert!(hit.t.0 > 0.0);
        let angle = angle_degrees(N, W);
        assert!(
            (22.0..22.3).contains(&angle),
            "{angle}: the module's doc says 22°"
        );
    }
}
