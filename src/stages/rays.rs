//! Stage `rays`: the pixel-to-ray mapping, in the lecture form and the camera-space
//! form, and how far each is from the true ray.
//!
//! Lecture step 2. Pixel `(i, j)` (`j = 0` is the bottom row) is shot through its
//! centre, hence the `+½`:
//!
//! ```text
//! s(i,j) = L + u·(i+½)·W/X + v·(j+½)·H/Y          the point on the image plane
//! p(t)   = e + t·(s − e)                           t = 1 on the image plane
//! ```
//!
//! *Lecture form:* `D = s − e`, with `s` built in world coordinates. When the eye is far
//! from the origin, `s` and `e` are large and nearly equal, and their difference keeps
//! only the few bits that survive the cancellation.
//!
//! *Camera-space form* (what the renderer uses): the same vector in exact arithmetic,
//! assembled from small numbers only, so nothing cancels:
//!
//! ```text
//! D = −d·n + u·((i+½)·W/X − W/2) + v·((j+½)·H/Y − H/2)
//! ```
//!
//! Both are generic over the run's precision. Their error is the angle to a reference
//! direction computed from the same inputs one precision higher (`f64` for `f32` runs,
//! double-double for `f64` runs), in units of the angular pixel pitch `(H/Y)/d`.
#![allow(non_snake_case)] // W, H, X, Y, L, D are the lecture's symbols.

use glam::DVec3;
use serde_json::json;

use super::camera::{Frame, ImagePlane};
use crate::draw::{self, Align, Canvas, fmt_num, fmt_vec, palette};
use crate::output::{Artifact, ExrOf};
use crate::precision::{Real, Vector3, widen};
use crate::scene::Scene;

/// The pixel's centre on the image plane: `s(i,j) = L + u·(i+½)·W/X + v·(j+½)·H/Y`.
#[inline]
pub fn pixel_point<T: Real>(p: &ImagePlane<T>, i: u32, j: u32) -> T::V3 {
    let (a, b) = pixel_offsets(p, i, j);
    p.L + p.u * a + p.v * b
}

/// `((i+½)·W/X, (j+½)·H/Y)`: how far the pixel centre is from `L` along `u` and `v`.
#[inline]
fn pixel_offsets<T: Real>(p: &ImagePlane<T>, i: u32, j: u32) -> (T, T) {
    (from_left(p, i), from_bottom(p, j))
}

/// `(i+½)·W/X`, the distance of column `i`'s centre from `L` along `u`.
#[inline]
fn from_left<T: Real>(p: &ImagePlane<T>, i: u32) -> T {
    // i + ½ (or i + 0 at the corner) and X are exact at either precision (< 2^24).
    T::from_f64(f64::from(i) + p.pixel_at) * p.W / T::from_f64(f64::from(p.X))
}

/// `(j+½)·H/Y`, the distance of row `j`'s centre from `L` along `v`.
#[inline]
fn from_bottom<T: Real>(p: &ImagePlane<T>, j: u32) -> T {
    T::from_f64(f64::from(j) + p.pixel_at) * p.H / T::from_f64(f64::from(p.Y))
}

/// `(i+½)·W/X − W/2`: column `i`'s centre from the centre `C` of the image plane, along
/// `u` (the `u` coefficient of the camera-space form).
#[inline]
pub fn offset_u<T: Real>(p: &ImagePlane<T>, i: u32) -> T {
    from_left(p, i) - p.W * T::HALF
}

/// `(j+½)·H/Y − H/2`: row `j`'s centre from `C` along `v`.
#[inline]
pub fn offset_v<T: Real>(p: &ImagePlane<T>, j: u32) -> T {
    from_bottom(p, j) - p.H * T::HALF
}

/// The lecture form of the ray direction: `s − e`.
#[inline]
pub fn direction_lecture<T: Real>(p: &ImagePlane<T>, i: u32, j: u32) -> T::V3 {
    pixel_point(p, i, j) - p.e
}

/// The camera-space form: `D = −d·n + u·((i+½)·W/X − W/2) + v·((j+½)·H/Y − H/2)`.
#[inline]
pub fn direction_camera<T: Real>(p: &ImagePlane<T>, i: u32, j: u32) -> T::V3 {
    direction_from_offsets(p, offset_u(p, i), offset_v(p, j))
}

/// The camera-space form from the two offsets: `D = −d·n + u·a + v·b`, summed in that
/// order (the fast render kernel adds the same products in the same order).
#[inline]
pub fn direction_from_offsets<T: Real>(p: &ImagePlane<T>, a: T, b: T) -> T::V3 {
    -(p.n * p.d) + p.u * a + p.v * b
}

/// The angle in radians between two directions, evaluated at precision `R`
/// (`atan2(|a × b|, a·b)`, accurate for nearly parallel vectors).
pub fn angle_between<R: Real>(a: R::V3, b: R::V3) -> f64 {
    a.cross(b).length().to_f64().atan2(a.dot(b).to_f64())
}

pub use crate::measure::ErrorStats;

/// What the stage measured, for `rays.json` and the tests.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RaysReport {
    /// The run's precision.
    pub precision: &'static str,
    /// The reference precision the errors are measured against.
    pub reference: &'static str,
    /// Angular pixel pitch `(H/Y)/d` in radians: the unit of the errors.
    pub pitch_radians: f64,
    /// Error of the lecture form `s − e`, in pixel pitches.
    pub error_lecture_pitch: ErrorStats,
    /// Error of the camera-space form `D`, in pixel pitches.
    pub error_camera_pitch: ErrorStats,
    /// Pairs of horizontally or vertically adjacent pixels.
    pub adjacent_pairs: u64,
    /// Adjacent pairs whose lecture-form directions are bit-for-bit identical.
    pub identical_adjacent_lecture: u64,
    /// Adjacent pairs whose camera-space directions are bit-for-bit identical.
    pub identical_adjacent_camera: u64,
}

/// Measure both forms over every pixel: the report, and the errors of the lecture and
/// camera-space forms in pixel pitches (storage order). Nothing else is kept of a pixel:
/// each storage row's directions are computed for its own errors and again for its
/// neighbour comparisons with the row above (a few operations a pixel), so the stage's
/// peak memory is the two error buffers and the selection's copy of one.
fn measure<T: Real>(
    scene: &Scene,
    frame: &Frame,
    row_done: &(dyn Fn() + Sync),
) -> (RaysReport, Vec<f64>, Vec<f64>) {
    use rayon::prelude::*;
    let spec = &scene.camera;
    let plane = ImagePlane::<T>::new(spec, frame);
    let reference = plane.widen();
    let plane64 = ImagePlane::<f64>::new(spec, frame);
    let pitch = plane64.H / f64::from(plane64.Y) / plane64.d;
    let (X, Y) = (plane.X, plane.Y);
    let (x, n) = (X as usize, X as usize * Y as usize);

    // Storage row `r`'s lecture and camera-space directions (row 0 is the top, j = Y − 1).
    let row_directions = |r: usize| -> Vec<(T::V3, T::V3)> {
        let j = Y - 1 - r as u32;
        (0..X)
            .map(|i| {
                (
                    direction_lecture(&plane, i, j),
                    direction_camera(&plane, i, j),
                )
            })
            .collect()
    };
    let bits = |v: T::V3| v.to_array().map(|x| x.to_f64().to_bits());
    let (mut err_lecture, mut err_camera) = (vec![0.0; n], vec![0.0; n]);
    let counts = err_lecture
        .par_chunks_mut(x.max(1))
        .zip(err_camera.par_chunks_mut(x.max(1)))
        .enumerate()
        .map(|(r, (lecture_row, camera_row))| {
            let here = row_directions(r);
            let j = Y - 1 - r as u32;
            for (i, &(lecture, camera)) in here.iter().enumerate() {
                let truth = direction_camera(&reference, i as u32, j);
                lecture_row[i] = angle_between::<T::Reference>(widen::<T>(lecture), truth) / pitch;
                camera_row[i] = angle_between::<T::Reference>(widen::<T>(camera), truth) / pitch;
            }
            // (pairs, identical lecture pairs, identical camera pairs) of this row's
            // pixels with their right and lower neighbours.
            let mut counts = (0u64, 0u64, 0u64);
            let mut pair = |a: &(T::V3, T::V3), b: &(T::V3, T::V3)| {
                counts.0 += 1;
                counts.1 += u64::from(bits(a.0) == bits(b.0));
                counts.2 += u64::from(bits(a.1) == bits(b.1));
            };
            for w in here.windows(2) {
                pair(&w[0], &w[1]);
            }
            if r + 1 < Y as usize {
                for (a, b) in here.iter().zip(&row_directions(r + 1)) {
                    pair(a, b);
                }
            }
            row_done();
            counts
        })
        .reduce(|| (0, 0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    let (pairs, same_lecture, same_camera) = counts;
    let report = RaysReport {
        precision: T::NAME,
        reference: <T::Reference as Real>::NAME,
        pitch_radians: pitch,
        error_lecture_pitch: ErrorStats::of(&err_lecture),
        error_camera_pitch: ErrorStats::of(&err_camera),
        adjacent_pairs: pairs,
        identical_adjacent_lecture: same_lecture,
        identical_adjacent_camera: same_camera,
    };
    (report, err_lecture, err_camera)
}

/// The accuracy report alone (what `rays.json` holds), for tests and benchmarks.
pub fn report<T: Real>(scene: &Scene, frame: &Frame) -> RaysReport {
    measure::<T>(scene, frame, &|| ()).0
}

/// Pixel `(i, j)`'s unit camera-space direction `D/|D|`, in `f64` from the run's `D`.
fn unit_direction<T: Real>(plane: &ImagePlane<T>, i: u32, j: u32) -> DVec3 {
    DVec3::from_array(direction_camera(plane, i, j).to_array().map(Real::to_f64)).normalize()
}

/// The stage entry point: `rays.grid.png`, `rays.directions.png`, `rays.error.exr`,
/// `rays.json`. `pixel` is highlighted on the grid.
pub fn run<T: Real>(
    scene: &Scene,
    frame: &Frame,
    pixel: Option<(u32, u32)>,
    row_done: &(dyn Fn() + Sync),
) -> Vec<Artifact> {
    let (report, err_lecture, err_camera) = measure::<T>(scene, frame, row_done);
    let [X, Y] = scene.camera.resolution;
    let (w, h) = (X as usize, Y as usize);
    // The errors as the file's floats, each `f64` buffer freed as its copy is made.
    let to_f32 = |errors: Vec<f64>| -> Vec<f32> { errors.iter().map(|&x| x as f32).collect() };
    let errors = std::sync::Arc::new([to_f32(err_lecture), to_f32(err_camera)]);
    // The directions as data too: world-space D/|D| of the camera-space form, float,
    // computed again block by block as the file is written.
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let error = ExrOf::from_rows(
        w,
        h,
        vec!["err.lecture", "err.camera", "D.X", "D.Y", "D.Z"],
        move |row0, out| {
            let start = row0 * w;
            for k in 0..out[0].len() {
                let at = start + k;
                let (i, j) = ((at % w) as u32, (h - 1 - at / w) as u32);
                let d = unit_direction(&plane, i, j);
                out[0][k] = errors[0][at];
                out[1][k] = errors[1][at];
                for axis in 0..3 {
                    out[2 + axis][k] = d[axis] as f32;
                }
            }
        },
    );
    let numbers = json!({
        "stage": "rays",
        "error_unit": "angle to the reference direction, in pixel pitches (H/Y)/d",
        "report": report,
    });
    vec![
        Artifact::figure("rays.grid.png", grid_diagram(scene, frame, pixel)),
        Artifact::figure(
            "rays.directions.png",
            directions_figure(&directions_image(&plane, frame)),
        ),
        Artifact::exr_of("rays.error.exr", error),
        Artifact::json("rays.json", numbers),
    ]
}

/// `rays.directions.png`: each pixel's unit direction `D̂` in camera coordinates as a
/// colour: R = ½(D̂·u + 1), G = ½(D̂·v + 1), B = −D̂·n (1 straight ahead). Written as
/// 8-bit values directly (a data visualisation, not a linear colour).
fn directions_image<T: Real>(plane: &ImagePlane<T>, frame: &Frame) -> image::RgbImage {
    let (X, Y) = (plane.X, plane.Y);
    let rgb: Vec<u8> = (0..Y)
        .rev()
        .flat_map(|j| (0..X).map(move |i| (i, j)))
        .flat_map(|(i, j)| {
            let d = unit_direction(plane, i, j);
            let c = [
                0.5 * (d.dot(frame.u) + 1.0),
                0.5 * (d.dot(frame.v) + 1.0),
                -d.dot(frame.n),
            ];
            c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect();
    image::RgbImage::from_raw(X, Y, rgb).expect("one RGB triple per pixel")
}

/// `rays.directions.png`: [`directions_image`] framed with its title and key.
fn directions_figure(img: &image::RgbImage) -> crate::draw::Figure {
    draw::framed_image(
        img,
        "rays: each pixel's unit direction D/|D| as a colour",
        300,
        |c, x, y| {
            let used = c.paragraph(
                x,
                y,
                13.0,
                palette::INK,
                &[
                    "R = ½(u·D/|D| + 1): redder to the right".to_string(),
                    "G = ½(v·D/|D| + 1): greener to the top".to_string(),
                    "B = −n·D/|D|: bluer straight ahead".to_string(),
                    "(128, 128, 255) is −n, the view".to_string(),
                ],
            );
            c.paragraph(
                x,
                used + 8.0,
                12.0,
                palette::GREY,
                &[
                    format!("i = 0 … {} left to right,", img.width() - 1),
                    format!("j = 0 … {} bottom to top", img.height() - 1),
                    "8-bit values, not a linear colour;".to_string(),
                    "floats: rays.error.exr D.X D.Y D.Z".to_string(),
                ],
            );
        },
    )
}

/// `rays.grid.png`: the image plane seen face-on from the eye.
fn grid_diagram(scene: &Scene, frame: &Frame, pixel: Option<(u32, u32)>) -> crate::draw::Figure {
    let spec = &scene.camera;
    let p = ImagePlane::<f64>::new(spec, frame);
    let (X, Y) = (p.X, p.Y);
    let (canvas_w, canvas_h) = (1340u32, 860u32);
    let area = (90.0f32, 100.0f32, 820.0f32, 640.0f32);
    let scale = (area.2 as f64 / p.W).min(area.3 as f64 / p.H);
    let (w_px, h_px) = ((p.W * scale) as f32, (p.H * scale) as f32);
    let x0 = area.0 + (area.2 - w_px) / 2.0;
    let y_bottom = area.1 + (area.3 + h_px) / 2.0;
    // Plane coordinates (along u from L, along v from L) → canvas pixels.
    let at = |a: f64, b: f64| (x0 + (a * scale) as f32, y_bottom - (b * scale) as f32);
    let (pitch_u, pitch_v) = (p.W / f64::from(X), p.H / f64::from(Y));

    let mut c = Canvas::new(canvas_w, canvas_h);
    c.title(
        "rays: the image plane seen from the eye, pixel grid and centres",
        &format!("scene: {}", scene.source.name),
    );
    c.fill_rect(x0, y_bottom - h_px, w_px, h_px, [236, 242, 252], 255);

    // A readable subsample for big images: every k-th grid line and centre.
    let k = if X <= 32 && Y <= 32 {
        1
    } else {
        X.max(Y).div_ceil(16)
    };
    let mut i_lines: Vec<u32> = (0..=X).step_by(k as usize).collect();
    if i_lines.last() != Some(&X) {
        i_lines.push(X);
    }
    let mut j_lines: Vec<u32> = (0..=Y).step_by(k as usize).collect();
    if j_lines.last() != Some(&Y) {
        j_lines.push(Y);
    }
    for &i in &i_lines {
        let a = f64::from(i) * pitch_u;
        c.line(at(a, 0.0), at(a, p.H), palette::GREY, 1.0);
    }
    for &j in &j_lines {
        let b = f64::from(j) * pitch_v;
        c.line(at(0.0, b), at(p.W, b), palette::GREY, 1.0);
    }
    c.stroke_rect(x0, y_bottom - h_px, w_px, h_px, palette::N, 2.0);

    // Highlight the --pixel cell first, so centres draw on top.
    if let Some((i, j)) = pixel {
        let (a, b) = (f64::from(i) * pitch_u, f64::from(j + 1) * pitch_v);
        let tl = at(a, b);
        c.fill_rect(
            tl.0,
            tl.1,
            (pitch_u * scale) as f32,
            (pitch_v * scale) as f32,
            palette::RAY,
            110,
        );
        // s(i,j) is orange too: its label goes beside the cell.
        c.keep_clear(
            tl.0,
            tl.1,
            (pitch_u * scale) as f32,
            (pitch_v * scale) as f32,
        );
    }
    let dot = ((pitch_u.min(pitch_v) * scale) as f32 * 0.12).clamp(1.5, 4.0);
    let cols: Vec<u32> = (0..X).step_by(k as usize).collect();
    let rows: Vec<u32> = (0..Y).step_by(k as usize).collect();
    for &j in &rows {
        for &i in &cols {
            let centre = at(
                (f64::from(i) + p.pixel_at) * pitch_u,
                (f64::from(j) + p.pixel_at) * pitch_v,
            );
            c.disc(centre, dot, palette::INK, 255);
        }
    }

    // Index labels along the bottom (i) and the left (j), thinned to stay legible.
    let cell_px = (pitch_u * scale) as f32 * k as f32;
    let label_every = (28.0 / cell_px).ceil().max(1.0) as usize;
    for &i in cols.iter().step_by(label_every) {
        let pt = at((f64::from(i) + p.pixel_at) * pitch_u, 0.0);
        c.text(
            pt.0,
            pt.1 + 18.0,
            12.0,
            palette::INK,
            Align::Center,
            &i.to_string(),
        );
    }
    let cell_py = (pitch_v * scale) as f32 * k as f32;
    let label_every = (18.0 / cell_py).ceil().max(1.0) as usize;
    for &j in rows.iter().step_by(label_every) {
        let pt = at(0.0, (f64::from(j) + p.pixel_at) * pitch_v);
        c.text_mid(
            pt.0 - 8.0,
            pt.1,
            12.0,
            palette::INK,
            Align::Right,
            &j.to_string(),
        );
    }
    // The lecture's points first, so they get the best places: L, C, the --pixel
    // centre, the axes' names, then the corner pixels.
    let pl = at(0.0, 0.0);
    let pc = at(p.W / 2.0, p.H / 2.0);
    c.disc(pl, 5.0, palette::POINT, 255);
    c.disc(pc, 5.0, palette::POINT, 255);
    c.label(pl, (-1.0, 1.0), 8.0, 18.0, palette::INK, "L");
    c.label(pc, (1.0, -1.0), 7.0, 18.0, palette::INK, "C");
    if let Some((i, j)) = pixel {
        let centre = at(
            (f64::from(i) + p.pixel_at) * pitch_u,
            (f64::from(j) + p.pixel_at) * pitch_v,
        );
        c.disc(centre, dot + 2.0, palette::RAY, 255);
        c.label(
            centre,
            (1.0, -1.0),
            6.0,
            15.0,
            palette::RAY,
            &format!("s({i},{j})"),
        );
    }
    let arrow = 90.0f32.min(w_px * 0.4).min(h_px * 0.4);
    let u_tip = (pl.0 + arrow, pl.1 + 60.0);
    c.arrow((pl.0, pl.1 + 60.0), u_tip, palette::U, 2.5);
    c.label(u_tip, (1.0, 0.0), 6.0, 16.0, palette::U, "u");
    let v_tip = (pl.0 - 60.0, pl.1 - arrow);
    c.arrow((pl.0 - 60.0, pl.1), v_tip, palette::V, 2.5);
    c.label(v_tip, (0.0, -1.0), 6.0, 16.0, palette::V, "v");
    let bottom = at(p.W / 2.0, 0.0);
    c.label(
        bottom,
        (0.0, 1.0),
        26.0,
        14.0,
        palette::U,
        &format!("i = 0 … {}  (columns, along u)", X - 1),
    );
    let left = at(0.0, p.H / 2.0);
    c.label(
        (left.0 - 30.0, left.1),
        (-1.0, 0.0),
        4.0,
        14.0,
        palette::V,
        &format!("j = 0 … {}", Y - 1),
    );

    // Corner pixels by index.
    for (i, j) in [(0, 0), (X - 1, 0), (0, Y - 1), (X - 1, Y - 1)] {
        let centre = at(
            (f64::from(i) + p.pixel_at) * pitch_u,
            (f64::from(j) + p.pixel_at) * pitch_v,
        );
        // Inside the grid, toward its middle.
        let dx = if i + 1 == X && X > 1 { -1.0 } else { 1.0 };
        let dy = if j == 0 { -1.0 } else { 1.0 };
        c.label(
            centre,
            (dx, dy),
            5.0,
            13.0,
            palette::INK,
            &format!("({i},{j})"),
        );
    }

    // The numbers, and the --pixel centre.
    let mut lines = vec![
        if p.pixel_at == 0.0 {
            "s(i,j) = L + u·i·W/X + v·j·H/Y  (--pixel-at corner)".to_string()
        } else {
            "s(i,j) = L + u·(i+½)·W/X + v·(j+½)·H/Y".to_string()
        },
        format!(
            "X × Y = {X} × {Y}    W × H = {} × {}",
            fmt_num(p.W),
            fmt_num(p.H)
        ),
        format!(
            "pixel pitch W/X = {}, H/Y = {}",
            fmt_num(pitch_u),
            fmt_num(pitch_v)
        ),
        format!("L = {}", fmt_vec(p.L)),
        format!("C = {}", fmt_vec(p.C)),
        "j = 0 is the bottom row; row 0 of the stored image is j = Y−1".to_string(),
    ];
    if k > 1 {
        lines.push(format!("grid shows every {k}th line and centre"));
    }
    if let Some((i, j)) = pixel {
        let s = pixel_point(&p, i, j);
        lines.push(format!("s({i},{j}) = {}", fmt_vec(s)));
    }
    let below = c.paragraph(940.0, 100.0, 13.0, palette::INK, &lines);
    // The key, in the column beside the grid.
    let mut key = vec![
        (palette::INK, "pixel centre: where the ray goes".to_string()),
        ([236, 242, 252], "the image plane, W × H".to_string()),
        (palette::GREY, "pixel edges: W/X × H/Y each".to_string()),
        (palette::U, "u: along the columns, i".to_string()),
        (palette::V, "v: along the rows, j".to_string()),
    ];
    if pixel.is_some() {
        key.push((palette::RAY, "the --pixel cell and its s(i,j)".to_string()));
    }
    draw::legend(&mut c, 940.0, below + 14.0, 13.0, &key);
    c.into_figure()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::CameraSpec;
    use crate::stages::camera::camera_frame;

    fn plane<T: Real>(spec: &CameraSpec) -> ImagePlane<T> {
        let f = camera_frame(spec.eye, spec.coi, spec.up).unwrap();
        ImagePlane::new(spec, &f)
    }

    fn spec(eye: [f64; 3], res: [u32; 2]) -> CameraSpec {
        CameraSpec {
            eye: DVec3::from_array(eye),
            coi: DVec3::new(0.3, -0.2, 0.1),
            up: DVec3::Y,
            fov_y: 50.0,
            distance: 1.5,
            resolution: res,
            aspect: None,
            pixel_at: crate::scene::PixelAt::Center,
        }
    }

    #[test]
    fn centre_pixel_of_an_odd_image_looks_along_minus_n() {
        let s = spec([2.0, 1.0, 4.0], [7, 5]);
        let p = plane::<f64>(&s);
        let d = direction_camera(&p, 3, 2);
        let expect = -(p.n * p.d);
        assert!(
            (d - expect).length() < 4.0 * f64::EPSILON * p.W,
            "{d:?} vs {expect:?}"
        );
    }

    #[test]
    fn mirror_pixels_mirror_their_u_component() {
        let s = spec([2.0, 1.0, 4.0], [9, 4]);
        let p = plane::<f64>(&s);
        for j in 0..4 {
            for i in 0..9 {
                let a = direction_camera(&p, i, j);
                let b = direction_camera(&p, 8 - i, j);
                assert!((a.dot(p.u) + b.dot(p.u)).abs() < 1e-15);
                assert!((a.dot(p.v) - b.dot(p.v)).abs() < 1e-15);
                assert!((a.dot(p.n) - b.dot(p.n)).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn single_pixel_image_shoots_through_c() {
        let s = spec([2.0, 1.0, 4.0], [1, 1]);
        let p = plane::<f64>(&s);
        assert!((pixel_point(&p, 0, 0) - p.C).length() < 1e-15);
        assert!((direction_camera(&p, 0, 0) + p.n * p.d).length() < 1e-15);
    }

    #[test]
    fn both_forms_agree_near_the_origin_in_f64() {
        let s = spec([2.0, 1.0, 4.0], [64, 48]);
        let p = plane::<f64>(&s);
        for j in 0..48 {
            for i in 0..64 {
                let diff = (direction_lecture(&p, i, j) - direction_camera(&p, i, j)).length();
                assert!(diff < 1e-12, "pixel ({i},{j}) differs by {diff}");
            }
        }
    }

    #[test]
    fn non_square_images_keep_the_aspect_ratio() {
        // 200 × 100 pixels, default aspect 2: the corner ray spans twice as far along u.
        let s = spec([0.0, 0.0, 5.0], [200, 100]);
        let p = plane::<f64>(&s);
        assert!((p.W / p.H - 2.0).abs() < 1e-15);
        let d = direction_camera(&p, 199, 99);
        let (du, dv) = (d.dot(p.u), d.dot(p.v));
        assert!(((du / dv) - (p.W - p.W / 200.0) / (p.H - p.H / 100.0)).abs() < 1e-12);
        // Square pixels: the pitch is the same along u and v.
        assert!((p.W / 200.0 - p.H / 100.0).abs() < 1e-15);
    }
}
