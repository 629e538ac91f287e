//! The course's later lab files — ellipsoids, oriented and flat boxes, cylinders with
//! some of their parts, under nested `Separator`s and transforms — rendered by
//! `tracer rt` and checked against an independent ray caster written here.
//!
//! The caster shares no code with the tracer. It works in world space, in `f64`, by
//! quadrics: an ellipsoid is `p̃ᵀQp̃ = 0` with `Q = M⁻ᵀ·diag(1, 1, 1, −1)·M⁻¹` (`p̃` the
//! homogeneous point), a cylinder's side `diag(1, 0, 1, −1)` in the same way and its caps
//! the planes where row `y` of `M⁻¹` gives `±1`, a cone's side `x′² + z′² − ((1 − y′)/2)²`
//! as a 4 × 4 quadric the same way, an oriented box three pairs of such planes; a ray's roots come from the quadric's coefficients `d̃ᵀQd̃`, `2ẽᵀQd̃`, `ẽᵀQẽ`, a
//! surface point is kept where the other surfaces' inequalities hold, and the normal is
//! the gradient `Qp̃` (or the plane's row). The matrices of the generated files are
//! composed here from the file's own numbers, so the `.iv` reader is checked as well.
//! Pixels must be equal (within one level of rounding) everywhere except at silhouettes:
//! pixels whose 3 × 3 neighbourhood shows more than one surface in the caster's image.
#![allow(non_snake_case)] // D, M, Q are the symbols of the text above.

mod common;

use std::fmt::Write as _;

use glam::{DMat4, DVec3, DVec4};

use common::{Rng, repo, stderr, tracer};

/// The unit shapes, with the parts of a cylinder (side, top, bottom).
#[derive(Clone, Copy, Debug)]
enum Unit {
    Sphere,
    Cube,
    Cylinder([bool; 3]),
    /// Side and bottom.
    Cone([bool; 2]),
}

/// An object of a lab file: its unit shape, `M` (object → world), its colour.
#[derive(Clone, Copy, Debug)]
struct Object {
    unit: Unit,
    M: DMat4,
    color: DVec3,
}

/// The camera of the files: `PerspectiveCamera { position P heightAngle θ }`, looking
/// down −z with up +y.
struct Camera {
    eye: DVec3,
    height_angle: f64,
}

/// The quadric matrix `M⁻ᵀ·diag·M⁻¹`.
fn quadric(Minv: DMat4, diag: DVec4) -> DMat4 {
    Minv.transpose() * DMat4::from_diagonal(diag) * Minv
}

/// Roots of `a t² + b t + c = 0`, in order (none when it has no real root).
fn roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b == 0.0 { vec![] } else { vec![-c / b] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return vec![];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    if t0 <= t1 { vec![t0, t1] } else { vec![t1, t0] }
}

/// The nearest surface point of `o` along `e + t·D`, `t > 0`: `(t, surface, normal)`.
fn hit(o: &Object, e: DVec3, D: DVec3) -> Option<(f64, usize, DVec3)> {
    let Minv = o.M.inverse();
    let (et, dt) = (e.extend(1.0), D.extend(0.0));
    // The object-space coordinate k of the point at t, as a linear function of t.
    let row = |k: usize| Minv.row(k);
    let lin = |k: usize| (row(k).dot(et), row(k).dot(dt));
    let mut best: Option<(f64, usize, DVec3)> = None;
    let mut keep = |t: f64, surface: usize, grad: DVec3| {
        if t > 0.0 && best.is_none_or(|b| t < b.0) {
            best = Some((t, surface, grad.normalize()));
        }
    };
    let quadric_roots = |Q: DMat4| {
        roots(dt.dot(Q * dt), 2.0 * et.dot(Q * dt), et.dot(Q * et))
            .into_iter()
            .map(move |t| (t, (Q * (et + dt * t)).truncate()))
    };
    let inside_slab = |k: usize, t: f64| {
        let (a, b) = lin(k);
        (a + b * t).abs() <= 1.0
    };
    match o.unit {
        Unit::Sphere => {
            for (t, g) in quadric_roots(quadric(Minv, DVec4::new(1.0, 1.0, 1.0, -1.0))) {
                keep(t, 0, g);
            }
        }
        Unit::Cube => {
            for k in 0..3 {
                let (a, b) = lin(k);
                for side in [-1.0, 1.0] {
                    if b == 0.0 {
                        continue;
                    }
                    let t = (side - a) / b;
                    let others = (0..3).filter(|&j| j != k).all(|j| inside_slab(j, t));
                    if others {
                        keep(t, 2 * k + usize::from(side > 0.0), row(k).truncate() * side);
                    }
                }
            }
        }
        Unit::Cylinder([side, top, bottom]) => {
            let Q = quadric(Minv, DVec4::new(1.0, 0.0, 1.0, -1.0));
            if side {
                for (t, g) in quadric_roots(Q) {
                    if inside_slab(1, t) {
                        keep(t, 0, g);
                    }
                }
            }
            let (a, b) = lin(1);
            for (y, drawn, surface) in [(1.0, top, 1), (-1.0, bottom, 2)] {
                if drawn && b != 0.0 {
                    let t = (y - a) / b;
                    let p = et + dt * t;
                    if p.dot(Q * p) <= 0.0 {
                        keep(t, surface, row(1).truncate() * y);
                    }
                }
            }
        }
        Unit::Cone([side, bottom]) => {
            // x′² + z′² − ((w̃ − y′)/2)² with w̃ the homogeneous 1: the quadric of the side.
            let mut Qo = DMat4::from_diagonal(DVec4::new(1.0, -0.25, 1.0, -0.25));
            Qo.y_axis.w = 0.25;
            Qo.w_axis.y = 0.25;
            let Q = Minv.transpose() * Qo * Minv;
            if side {
                for (t, g) in quadric_roots(Q) {
                    if inside_slab(1, t) {
                        keep(t, 0, g);
                    }
                }
            }
            let (a, b) = lin(1);
            if bottom && b != 0.0 {
                let t = (-1.0 - a) / b;
                let (x, z) = (lin(0), lin(2));
                let (x, z) = (x.0 + x.1 * t, z.0 + z.1 * t);
                if x * x + z * z <= 1.0 {
                    keep(t, 2, -row(1).truncate());
                }
            }
        }
    }
    best
}

/// The caster's image at `X × Y`: `round(255·colour·|N_z|)` per channel, and each pixel's
/// surface (object and surface index; `None` for the background).
#[allow(clippy::type_complexity)]
fn cast(
    objects: &[Object],
    camera: &Camera,
    X: u32,
    Y: u32,
) -> (Vec<[u8; 3]>, Vec<Option<(usize, usize)>>) {
    let (n, u, v) = (DVec3::Z, DVec3::X, DVec3::Y);
    let H = 2.0 * (camera.height_angle / 2.0).tan();
    let W = H * f64::from(X) / f64::from(Y);
    let e = camera.eye;
    let L = e - n - u * (W / 2.0) - v * (H / 2.0);
    let (mut rgb, mut surface) = (Vec::new(), Vec::new());
    for r in 0..Y {
        let j = Y - 1 - r;
        for i in 0..X {
            let s = L
                + u * ((f64::from(i) + 0.5) * W / f64::from(X))
                + v * ((f64::from(j) + 0.5) * H / f64::from(Y));
            let D = s - e;
            let nearest = objects
                .iter()
                .enumerate()
                .filter_map(|(k, o)| hit(o, e, D).map(|h| (h, k)))
                .min_by(|a, b| a.0.0.total_cmp(&b.0.0));
            match nearest {
                Some(((_, part, N), k)) => {
                    let c = objects[k].color * N.z.abs();
                    rgb.push(
                        c.to_array()
                            .map(|x| (255.0 * x.clamp(0.0, 1.0)).round() as u8),
                    );
                    surface.push(Some((k, part)));
                }
                None => {
                    rgb.push([0; 3]);
                    surface.push(None);
                }
            }
        }
    }
    (rgb, surface)
}

/// The pixels of a binary PPM.
fn read_ppm(path: &std::path::Path) -> (u32, u32, Vec<[u8; 3]>) {
    let data = std::fs::read(path).unwrap();
    let mut fields = Vec::new();
    let mut at = 0;
    while fields.len() < 4 {
        while data[at].is_ascii_whitespace() {
            at += 1;
        }
        let start = at;
        while !data[at].is_ascii_whitespace() {
            at += 1;
        }
        fields.push(String::from_utf8(data[start..at].to_vec()).unwrap());
    }
    assert_eq!(fields[0], "P6");
    let (x, y): (u32, u32) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
    let body = &data[at + 1..];
    let px = body.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    (x, y, px)
}

/// `tracer rt` of `file` against the caster: the share of interior pixels (away from
/// silhouettes), and every interior pixel within one level.
fn compare(dir: &std::path::Path, file: &str, objects: &[Object], camera: &Camera) -> f64 {
    let (X, Y) = (160, 120);
    let o = tracer(dir, &["rt", file, "out.ppm", "160", "120"]);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    let (x, y, got) = read_ppm(&dir.join("out.ppm"));
    assert_eq!((x, y), (X, Y));
    let (want, surface) = cast(objects, camera, X, Y);
    let (w, h) = (X as i64, Y as i64);
    let mut interior = 0;
    for r in 0..h {
        for i in 0..w {
            let k = (r * w + i) as usize;
            let edge = (-1..=1).any(|dr| {
                (-1..=1).any(|di| {
                    let (rr, ii) = (r + dr, i + di);
                    (0..h).contains(&rr)
                        && (0..w).contains(&ii)
                        && surface[(rr * w + ii) as usize] != surface[k]
                })
            });
            if edge {
                continue;
            }
            interior += 1;
            let close = got[k]
                .iter()
                .zip(want[k])
                .all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= 1);
            assert!(
                close,
                "{file}: pixel ({i}, {r}) is {:?}, the caster's {:?} ({:?})",
                got[k], want[k], surface[k]
            );
        }
    }
    f64::from(interior) / f64::from(X * Y)
}

/// A random lab file: objects in `Separator`s, each under its own `Translation`,
/// `Rotation` and `Scale` (flat to 1/100 sometimes, mirrored sometimes), some of them in a
/// group under a shared `Transform`; sphere radii, cube sizes, cylinder radius, height and
/// parts. Returns the file and what it means.
fn lab_file(seed: u64) -> (String, Vec<Object>, Camera) {
    let mut rng = Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) | 1);
    let camera = Camera {
        eye: DVec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 12.0),
        height_angle: rng.uniform(0.5, 0.9),
    };
    let mut text = format!(
        "#Inventor V2.0 ascii\nSeparator {{\n  PerspectiveCamera {{ position {} {} {} heightAngle {} }}\n",
        camera.eye.x, camera.eye.y, camera.eye.z, camera.height_angle
    );
    let mut objects = Vec::new();
    // A shared Transform around the second half of the objects.
    let group = DMat4::from_translation(DVec3::new(rng.uniform(-1.0, 1.0), 0.0, 0.0))
        * DMat4::from_axis_angle(DVec3::Y, 0.3)
        * DMat4::from_scale(DVec3::new(1.0, 0.8, 1.0));
    let count = 4 + rng.below(5);
    for k in 0..count {
        if k == count / 2 {
            text += "  Separator {\n    Transform { translation ";
            let t = group.w_axis.truncate();
            writeln!(
                text,
                "{} 0 0 rotation 0 1 0 0.3 scaleFactor 1 0.8 1 }}",
                t.x
            )
            .unwrap();
        }
        let outer = if k >= count / 2 {
            group
        } else {
            DMat4::IDENTITY
        };
        let at = DVec3::new(
            rng.uniform(-3.5, 3.5),
            rng.uniform(-2.5, 2.5),
            rng.uniform(-3.0, 1.0),
        );
        let axis = DVec3::from_array(rng.unit());
        let angle = rng.uniform(-3.0, 3.0);
        let mut scale = DVec3::new(
            rng.uniform(0.4, 1.2),
            rng.uniform(0.4, 1.2),
            rng.uniform(0.4, 1.2),
        );
        match rng.below(4) {
            0 => scale[rng.below(3) as usize] *= 0.01,
            1 => scale[rng.below(3) as usize] *= -1.0,
            _ => {}
        }
        let color = DVec3::new(
            rng.uniform(0.2, 1.0),
            rng.uniform(0.2, 1.0),
            rng.uniform(0.2, 1.0),
        );
        let (node, unit, own) = match rng.below(4) {
            0 => {
                let r = rng.uniform(0.3, 1.0);
                (
                    format!("Sphere {{ radius {r} }}"),
                    Unit::Sphere,
                    DMat4::from_scale(DVec3::splat(r)),
                )
            }
            1 => {
                let s = [0, 1, 2].map(|_| rng.uniform(0.5, 2.0));
                (
                    format!("Cube {{ width {} height {} depth {} }}", s[0], s[1], s[2]),
                    Unit::Cube,
                    DMat4::from_scale(DVec3::from_array(s) * 0.5),
                )
            }
            3 => {
                let (r, h) = (rng.uniform(0.3, 1.0), rng.uniform(0.5, 2.5));
                let (parts, bits) = match rng.below(3) {
                    0 => ("SIDES", [true, false]),
                    1 => ("BOTTOM", [false, true]),
                    _ => ("ALL", [true; 2]),
                };
                (
                    format!("Cone {{ bottomRadius {r} height {h} parts {parts} }}"),
                    Unit::Cone(bits),
                    DMat4::from_scale(DVec3::new(r, 0.5 * h, r)),
                )
            }
            _ => {
                let (r, h) = (rng.uniform(0.3, 1.0), rng.uniform(0.5, 2.5));
                let (parts, bits) = match rng.below(4) {
                    0 => ("SIDES", [true, false, false]),
                    1 => ("(SIDES | BOTTOM)", [true, false, true]),
                    2 => ("(TOP | BOTTOM)", [false, true, true]),
                    _ => ("ALL", [true; 3]),
                };
                (
                    format!("Cylinder {{ radius {r} height {h} parts {parts} }}"),
                    Unit::Cylinder(bits),
                    DMat4::from_scale(DVec3::new(r, 0.5 * h, r)),
                )
            }
        };
        writeln!(
            text,
            "    Separator {{ Translation {{ translation {} {} {} }} Rotation {{ rotation {} {} {} {angle} }} Scale {{ scaleFactor {} {} {} }} Material {{ diffuseColor {} {} {} }} {node} }}",
            at.x, at.y, at.z, axis.x, axis.y, axis.z, scale.x, scale.y, scale.z, color.x, color.y, color.z
        )
        .unwrap();
        let M = outer
            * DMat4::from_translation(at)
            * DMat4::from_axis_angle(axis, angle)
            * DMat4::from_scale(scale)
            * own;
        objects.push(Object { unit, M, color });
    }
    text += "  }\n}\n";
    (text, objects, camera)
}

#[test]
fn generated_lab_files_match_the_independent_caster_away_from_silhouettes() {
    let dir = tempfile::tempdir().unwrap();
    let mut interior = 0.0;
    for seed in 0..12 {
        let (text, objects, camera) = lab_file(seed);
        std::fs::write(dir.path().join("lab.iv"), &text).unwrap();
        let share = compare(dir.path(), "lab.iv", &objects, &camera);
        interior += share / 12.0;
    }
    // Most pixels are compared (the rest are silhouettes): the check has teeth.
    assert!(
        interior > 0.8,
        "only {interior} of the pixels were compared"
    );
}

/// The shipped examples, with the matrices the reader gives them: the caster checks the
/// intersections and normals of every placed object they hold.
#[test]
fn the_shipped_transform_examples_match_the_independent_caster() {
    use tracer::scene::{Scene, Shape};
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for name in [
        "ellipsoids.iv",
        "oriented_boxes.iv",
        "cylinders.iv",
        "cones.iv",
        "lab_final.iv",
    ] {
        let path = repo(&format!("scenes/iv/{name}"));
        let scene = Scene::load(Some(&path)).unwrap();
        assert!(!scene.placed.is_empty(), "{name} has no placed object");
        // Plain spheres and boxes as placed ones: the caster has one kind of object.
        let plain_spheres = scene.spheres.iter().map(|s| Object {
            unit: Unit::Sphere,
            M: DMat4::from_translation(s.center) * DMat4::from_scale(DVec3::splat(s.radius)),
            color: s.color,
        });
        let plain_boxes = scene.boxes.iter().map(|b| Object {
            unit: Unit::Cube,
            M: DMat4::from_translation((b.min + b.max) * 0.5)
                * DMat4::from_scale((b.max - b.min) * 0.5),
            color: b.color,
        });
        let placed = scene.placed.iter().map(|p| Object {
            unit: match p.shape {
                Shape::Sphere => Unit::Sphere,
                Shape::Cube => Unit::Cube,
                Shape::Cylinder(parts) => Unit::Cylinder([parts.side, parts.top, parts.bottom]),
                Shape::Cone(parts) => Unit::Cone([parts.side, parts.bottom]),
            },
            M: p.matrix,
            color: p.color,
        });
        let objects: Vec<Object> = plain_spheres.chain(plain_boxes).chain(placed).collect();
        let iv = scene.iv_camera.as_ref().unwrap();
        assert_eq!(
            iv.orientation[3], 0.0,
            "{name}: the caster's camera looks down −z"
        );
        let camera = Camera {
            eye: DVec3::from_array(iv.position),
            height_angle: iv.height_angle,
        };
        std::fs::copy(&path, dir.path().join(name)).unwrap();
        let share = compare(dir.path(), name, &objects, &camera);
        assert!(share > 0.5, "{name}: only {share} compared");
        checked += 1;
    }
    assert_eq!(checked, 5);
}
