//! Objects under a transform in TOML scenes: the `transform` table of `[[sphere]]` and
//! `[[box]]`, the `[[cylinder]]` table, the order the steps apply in, the object ids,
//! the errors (each at its line and column, exit 2), and a scene too large to read at
//! once giving the same objects.

mod common;

use glam::{DMat4, DVec3};
use tracer::scene::{Scene, Shape};
use tracer::shapes::Parts;

use common::*;

fn scene(body: &str) -> Scene {
    Scene::parse("t.toml", body).unwrap_or_else(|e| panic!("{e}"))
}

fn error(body: &str) -> String {
    let Err(e) = Scene::parse("t.toml", body) else {
        panic!("accepted: {body}");
    };
    assert_eq!(e.exit_code(), 2);
    e.to_string()
}

#[test]
fn a_transform_scales_then_rotates_then_translates_the_objects_own_shape() {
    let s = scene(
        "[[sphere]]\ncenter = [1, 0, 0]\nradius = 2\n\
         transform = { scale = [1, 0.5, 1], rotate = { axis = [0, 0, 1], angle = 90 }, translate = [0, 0, -3] }\n\
         [[box]]\nmin = [0, 0, 0]\nmax = [2, 4, 6]\ntransform = { rotate = { axis = [1, 0, 0], angle = 30 } }\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    );
    // The plain sphere keeps id 0; the placed objects follow the boxes (none plain).
    assert_eq!((s.spheres.len(), s.boxes.len(), s.placed.len()), (1, 0, 2));
    let want = DMat4::from_translation(DVec3::new(0.0, 0.0, -3.0))
        * DMat4::from_rotation_z(90f64.to_radians())
        * DMat4::from_scale(DVec3::new(1.0, 0.5, 1.0))
        * DMat4::from_translation(DVec3::X)
        * DMat4::from_scale(DVec3::splat(2.0));
    assert_eq!(s.placed[0].shape, Shape::Sphere);
    assert!(s.placed[0].matrix.abs_diff_eq(want, 1e-15));
    // The sphere's centre (1, 0, 0) → scaled (1, 0, 0) → rotated (0, 1, 0) → (0, 1, −3).
    let c = s.placed[0].matrix.transform_point3(DVec3::ZERO);
    assert!((c - DVec3::new(0.0, 1.0, -3.0)).length() < 1e-15, "{c}");
    // The box is the unit cube scaled to its half-sizes about its centre, then rotated.
    let b = s.placed[1].matrix;
    assert_eq!(s.placed[1].shape, Shape::Cube);
    let corner = b.transform_point3(DVec3::ONE);
    let want =
        DMat4::from_rotation_x(30f64.to_radians()).transform_point3(DVec3::new(2.0, 4.0, 6.0));
    assert!((corner - want).length() < 1e-14);
}

#[test]
fn a_matrix_is_given_by_rows_for_column_vectors() {
    let s = scene(
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = { matrix = [[2, 0, 0, 1], [0, 1, 0, 2], [0, 0, 0.5, 3], [0, 0, 0, 1]] }\n",
    );
    let m = s.placed[0].matrix;
    assert_eq!(m.transform_point3(DVec3::ZERO), DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(m.transform_vector3(DVec3::X), DVec3::new(2.0, 0.0, 0.0));
}

#[test]
fn cylinders_take_their_radius_height_centre_and_parts() {
    let s = scene(
        "[[cylinder]]\nradius = 0.5\nheight = 3\ncenter = [1, 2, 3]\nparts = [\"sides\", \"bottom\"]\n\
         [[cylinder]]\n",
    );
    assert_eq!(s.placed.len(), 2);
    let parts = Parts {
        side: true,
        top: false,
        bottom: true,
    };
    assert_eq!(s.placed[0].shape, Shape::Cylinder(parts));
    let want = DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0))
        * DMat4::from_scale(DVec3::new(0.5, 1.5, 0.5));
    assert!(s.placed[0].matrix.abs_diff_eq(want, 0.0));
    // Inventor's defaults: radius 1, height 2, every part.
    assert_eq!(s.placed[1].shape, Shape::Cylinder(Parts::ALL));
    assert_eq!(s.placed[1].matrix, DMat4::IDENTITY);
}

#[test]
fn cones_take_their_bottom_radius_height_and_parts_and_have_no_top() {
    let s = scene(
        "[[cone]]\nbottom_radius = 2\nheight = 4\nparts = [\"sides\"]\n[[cone]]\ncolor = [1, 0, 0]\n",
    );
    let side = Parts {
        side: true,
        top: false,
        bottom: false,
    };
    assert_eq!(s.placed[0].shape, Shape::Cone(side));
    assert!(
        s.placed[0]
            .matrix
            .abs_diff_eq(DMat4::from_scale(DVec3::new(2.0, 2.0, 2.0)), 0.0)
    );
    let all = Parts {
        top: false,
        ..Parts::ALL
    };
    assert_eq!(s.placed[1].shape, Shape::Cone(all));
    let m = error("[[cone]]\nparts = [\"top\"]\n");
    assert!(
        m.contains("t.toml:2:10: cone[0].parts must hold \"sides\", \"bottom\" or \"all\", found the string \"top\""),
        "{m}"
    );
}

#[test]
fn placed_objects_take_ids_after_the_boxes_by_kind_in_file_order() {
    let s = scene(
        "[[cylinder]]\nradius = 0.1\n\
         [[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ntransform = { scale = [1, 2, 1] }\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [1, 2, 1] }\n\
         [[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n\
         [[cone]]\nheight = 1\n\
         [[sphere]]\ncenter = [5, 0, 0]\nradius = 1\ntransform = { translate = [1, 0, 0] }\n",
    );
    let kinds: Vec<&str> = s.placed.iter().map(|p| p.shape.name()).collect();
    assert_eq!(kinds, ["sphere", "sphere", "box", "cylinder", "cone"]);
    assert_eq!(
        s.placed[1].matrix.transform_point3(DVec3::ZERO),
        DVec3::new(6.0, 0.0, 0.0)
    );
    assert_eq!(s.object_count(), 6);
}

#[test]
fn bad_transforms_are_named_at_their_line_and_column() {
    for (body, want) in [
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [1, 0, 1] }\n",
            "t.toml:4:13: sphere[0]: its sizes and transform are singular",
        ),
        (
            "[[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ntransform = { scale = [1, 1e-7, 1] }\n",
            "t.toml:4:13: box[0]: its sizes and transform are nearly singular: condition number 1.000e7",
        ),
        (
            "[[box]]\nmin = [0, 0, 0]\nmax = [1, 1, 0]\ntransform = { translate = [1, 0, 0] }\n",
            "t.toml:4:13: box[0]: its sizes and transform are singular",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scael = [1, 2, 1] }\n",
            "t.toml:4:15: unknown field `scael` in [sphere[0].transform], expected one of `scale`, `rotate`, `translate`, `matrix` (did you mean `scale`?)",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { rotate = { axis = [0, 0, 0], angle = 3 } }\n",
            "t.toml:4:33: sphere[0].transform.rotate.axis must have length at least 1e-6",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { rotate = { axis = [0, 0, 1] } }\n",
            "t.toml:4:24: sphere[0].transform.rotate is missing field `angle`",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]] }\n",
            "t.toml:4:67: sphere[0].transform.matrix[3] must be [0, 0, 0, 1] (an affine map), found [0, 0, 1, 1]",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]] }\n",
            "t.toml:4:24: sphere[0].transform.matrix must have 4 rows of 4 numbers, found 3",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { translate = [1, nan, 0] }\n",
            "t.toml:4:31: sphere[0].transform.translate[1] must be a finite number",
        ),
        (
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [1e6, 1e6, 1e6], translate = [1, 0, 0] }\n",
            "t.toml:4:13: sphere[0] reaches",
        ),
        (
            "[[cylinder]]\nparts = [\"sides\", \"lid\"]\n",
            "t.toml:2:19: cylinder[0].parts must hold \"sides\", \"top\", \"bottom\" or \"all\", found the string \"lid\"",
        ),
        (
            "[[cylinder]]\ncenter = [999999.5, 0, 0]\n",
            "t.toml:1:1: cylinder[0] reaches",
        ),
        (
            "[[cylinder]]\nparts = []\n",
            "t.toml:2:9: cylinder[0].parts names no part",
        ),
        (
            "[[cylinder]]\nradius = -1\n",
            "t.toml:2:10: cylinder[0].radius must be > 0, found -1",
        ),
        (
            "[[cylinder]]\nradius = 1\nheight = 2\ntransform = { scale = [1, 1, 0] }\n",
            "t.toml:4:13: cylinder[0]: its sizes and transform are singular",
        ),
    ] {
        let m = error(body);
        assert!(m.contains(&format!("error: {want}")), "{body}\n{m}");
    }
}

#[test]
fn a_bad_transform_through_the_binary_is_exit_2_and_touches_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("render.png"), b"an earlier file").unwrap();
    let before = snapshot(&out);
    let e = rejected_scene(
        dir.path(),
        "bad.toml",
        "[[cylinder]]\ntransform = { scale = [1, 0, 1] }\n",
        &["--out", "out"],
    );
    assert!(
        e.contains("bad.toml:2:13: cylinder[0]: its sizes and transform are singular"),
        "{e}"
    );
    assert_eq!(snapshot(&out), before);
}

#[test]
fn a_large_scene_read_a_table_at_a_time_keeps_its_placed_objects_in_order() {
    // Over the parallel reader's threshold: plain tables read directly, transformed ones
    // checked alone, cylinders with the rest — the same objects as read whole.
    let mut text = String::from("[camera]\neye = [0, 0, 50]\n");
    for k in 0..40_000 {
        let x = f64::from(k % 200) - 100.0;
        let y = f64::from(k / 200) - 100.0;
        match k % 7 {
            0 => {
                text += &format!(
                    "[[sphere]]\ncenter = [{x}, {y}, 0]\nradius = 0.3\ntransform = {{ scale = [1, 0.5, 1] }}\n"
                )
            }
            1 => text += &format!("[[cylinder]]\ncenter = [{x}, {y}, 0]\nradius = 0.2\n"),
            2 => {
                text += &format!(
                    "[[box]]\nmin = [{x}, {y}, 0]\nmax = [{}, {}, 0.4]\ntransform = {{ rotate = {{ axis = [0, 0, 1], angle = {k} }} }}\n",
                    x + 0.4,
                    y + 0.4
                )
            }
            _ => text += &format!("[[sphere]]\ncenter = [{x}, {y}, 0]\nradius = 0.3\n"),
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.toml");
    std::fs::write(&path, &text).unwrap();
    let streamed = Scene::load(Some(&path)).unwrap();
    let whole = Scene::parse("big.toml", &text).unwrap();
    assert_eq!(streamed.placed.len(), whole.placed.len());
    assert_eq!(streamed.placed, whole.placed);
    assert_eq!(streamed.spheres, whole.spheres);
    let kinds: Vec<u8> = streamed.placed.iter().map(|p| p.shape.rank()).collect();
    assert!(kinds.is_sorted(), "placed objects out of kind order");
    // The k-th transformed box is box k of the file, rotated by its own angle.
    let first_box = streamed
        .placed
        .iter()
        .position(|p| p.shape == Shape::Cube)
        .unwrap();
    let b = streamed.placed[first_box + 1].matrix;
    let want = DMat4::from_rotation_z(9f64.to_radians());
    assert!((b.x_axis.truncate().normalize() - want.x_axis.truncate()).length() < 1e-12);
}

/// The `--pixel` trace of an ellipsoid: the ray in object space, the hit and the normal,
/// against values computed here by hand; `tracer compare` grades a trace by them.
#[test]
fn the_pixel_trace_shows_the_ray_in_object_space() {
    let dir = tempfile::tempdir().unwrap();
    // An ellipsoid of semi-axes 2, 1, 1 centred at (0, 0, −5), seen from the origin
    // straight down −z through the middle pixel of a 3 × 3 image.
    std::fs::write(
        dir.path().join("e.toml"),
        "[camera]\neye = [0, 0, 0]\ncoi = [0, 0, -1]\nfov_y = 10\nresolution = [3, 3]\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = { scale = [2, 1, 1], rotate = { axis = [0, 0, 1], angle = 90 }, translate = [0, 0, -5] }\n",
    )
    .unwrap();
    let v = pixel_json(
        dir.path(),
        &["--scene", "e.toml", "--pixel", "1,1", "--precision", "f64"],
    );
    let o = &v["objects"][0];
    assert_eq!(
        (o["kind"].as_str(), o["shape"].as_str()),
        (Some("placed"), Some("sphere"))
    );
    let num = |x: &serde_json::Value| x.as_f64().unwrap();
    let vec = |x: &serde_json::Value| [0, 1, 2].map(|k| num(&x[k]));
    // e′ = A⁻¹(e − c) = A⁻¹(0, 0, 5) = (0, 0, 5); D′ = A⁻¹(0, 0, −1) = (0, 0, −1).
    let e1 = vec(&o["e_object"]);
    assert!(
        (e1[0].abs() + e1[1].abs() + (e1[2] - 5.0).abs()) < 1e-12,
        "{e1:?}"
    );
    // The unit sphere from (0, 0, 5) along −z: t = 4, the world point (0, 0, −4).
    assert!((num(&o["t"]) - 4.0).abs() < 1e-12);
    assert!((num(&v["hit"]["t"]) - 4.0).abs() < 1e-12);
    let n = vec(&v["hit"]["normal"]);
    assert!((n[2] - 1.0).abs() < 1e-12, "{n:?}");
    // The trace grades itself, and a wrong e′ is named.
    std::fs::write(dir.path().join("ref.json"), v.to_string()).unwrap();
    let mut wrong = v.clone();
    wrong["objects"][0]["e_object"][2] = serde_json::json!(5.5);
    std::fs::write(dir.path().join("sub.json"), wrong.to_string()).unwrap();
    let same = tracer(dir.path(), &["compare", "ref.json", "ref.json"]);
    assert!(same.status.success(), "{}", stdout(&same));
    let o = tracer(dir.path(), &["compare", "sub.json", "ref.json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("objects[0].e_object differs"),
        "{}",
        stdout(&o)
    );
    // The text names the object-space steps.
    let text = tracer(dir.path(), &["--scene", "e.toml", "--pixel", "1,1"]);
    let text = stdout(&text);
    for step in [
        "e′ = A⁻¹(e − c)",
        "D′ = A⁻¹D",
        "N = A⁻ᵀn′",
        "A·n′ / |…|  (wrong)",
    ] {
        assert!(text.contains(step), "{step} missing:\n{text}");
    }
}
