//! The render stage: hand-checked pixels, occlusion, determinism across thread counts,
//! no NaN anywhere, the channel list, and the documented figure.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;

/// A sphere (id 0) in front of a large box (id 1), 11 × 11 pixels, θv = 90°, d = 1, the
/// eye at (0, 0, 10) looking down −z. With W = H = 2 the pixel directions are
/// D = ((i + ½)·2/11 − 1, (j + ½)·2/11 − 1, −1).
const HAND_SCENE: &str = "background = [0.25, 0.5, 0.75]\n\
[camera]\neye = [0, 0, 10]\ncoi = [0, 0, 0]\nfov_y = 90\nresolution = [11, 11]\n\
[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [1, 0, 0]\n\
[[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\ncolor = [0, 1, 0]\n";

fn render_scene(dir: &Path, text: &str, extra: &[&str]) -> std::path::PathBuf {
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let mut args = vec!["--scene", "scene.toml", "--stage", "render"];
    args.extend_from_slice(extra);
    let o = tracer(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    dir.join("out")
}

/// Index of lecture pixel (i, j) in storage order.
fn at(i: usize, j: usize, x: usize, y: usize) -> usize {
    (y - 1 - j) * x + i
}

#[test]
fn hand_checked_sphere_in_front_of_a_box() {
    let dir = tempfile::tempdir().unwrap();
    let out = render_scene(dir.path(), HAND_SCENE, &[]);
    let exr = out.join("render.exr");
    let ch = |name: &str| exr_channel(&exr, name);
    let (z, t, id, a) = (ch("Z"), ch("t"), ch("id"), ch("A"));
    let (nx, ny, nz) = (ch("N.X"), ch("N.Y"), ch("N.Z"));
    let (r, g, b) = (ch("R"), ch("G"), ch("B"));

    // Centre pixel (5, 5): D = (0, 0, −1), the sphere's front at z = 1: t = 9, Z = 9,
    // N = (0, 0, 1), red.
    let k = at(5, 5, 11, 11);
    assert_eq!((id[k], t[k], z[k], a[k]), (0.0, 9.0, 9.0, 1.0));
    assert_eq!((nx[k], ny[k], nz[k]), (0.0, 0.0, 1.0));
    assert_eq!((r[k], g[k], b[k]), (1.0, 0.0, 0.0));

    // Pixel (8, 5): D = (6/11, 0, −1). The sphere is missed (the line passes
    // 10·sin(atan(6/11)) = 4.79 from its centre); the box's front face z = −2 is hit at
    // t = 12, x = 72/11 = 6.55 (inside): Z = 12·√(1 + 36/121) = 13.669, N = (0, 0, 1).
    let k = at(8, 5, 11, 11);
    assert_eq!((id[k], a[k]), (1.0, 1.0));
    assert!((t[k] - 12.0).abs() < 1e-5, "{}", t[k]);
    assert!(
        (z[k] - 12.0 * (1.0f32 + 36.0 / 121.0).sqrt()).abs() < 1e-4,
        "{}",
        z[k]
    );
    assert_eq!((nx[k], ny[k], nz[k]), (0.0, 0.0, 1.0));
    assert_eq!((r[k], g[k], b[k]), (0.0, 1.0, 0.0));

    // Pixel (5, 6): D = (0, 2/11, −1): the sphere, off-centre. Closest approach
    // 10·sin(atan(2/11)) = 1.789 > 1: a miss of the sphere, so the box: t = 12.
    let k = at(5, 6, 11, 11);
    assert_eq!(id[k], 1.0);

    // Corner (0, 0): D = (−10/11, −10/11, −1) reaches z = −2 at x = y = −10.9: outside
    // the box, so background: A = 0, Z = t = +inf, id = −1, N = 0, RGB = background.
    let k = at(0, 0, 11, 11);
    assert_eq!((a[k], id[k]), (0.0, -1.0));
    assert!(z[k] == f32::INFINITY && t[k] == f32::INFINITY);
    assert_eq!((nx[k], ny[k], nz[k]), (0.0, 0.0, 0.0));
    assert_eq!((r[k], g[k], b[k]), (0.25, 0.5, 0.75));

    // The PNG is the same picture, sRGB-encoded: red 255,0,0; background (137, 188, 225).
    let png = image::open(out.join("render.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (11, 11));
    assert_eq!(png.get_pixel(5, 5).0, [255, 0, 0]);
    assert_eq!(png.get_pixel(0, 10).0, [137, 188, 225]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("render.json")).unwrap()).unwrap();
    assert_eq!(json["size"], serde_json::json!([11, 11]));
    assert_eq!(json["objects"]["spheres"], 1);
    assert!(json["mrays_per_second"].as_f64().unwrap() > 0.0);
    assert!(
        json["seconds"]["trace"].as_f64().unwrap() <= json["seconds"]["total"].as_f64().unwrap()
    );
}

#[test]
fn render_exr_has_exactly_the_documented_channels() {
    let dir = tempfile::tempdir().unwrap();
    let out = render_scene(dir.path(), HAND_SCENE, &[]);
    let (mut names, size) = exr_channels(&out.join("render.exr"));
    names.sort();
    assert_eq!(
        names,
        ["A", "B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "id", "t"]
    );
    assert_eq!(size, (11, 11));
}

#[test]
fn the_nearer_object_wins_and_file_order_only_changes_ids() {
    // Two overlapping spheres at different depths, then the same with their order swapped.
    let a = "[[sphere]]\ncenter = [0.4, 0, 1]\nradius = 1\ncolor = [1, 0, 0]\n";
    let b = "[[sphere]]\ncenter = [-0.4, 0.2, -1]\nradius = 1.2\ncolor = [0, 0, 1]\n";
    let camera = "[camera]\neye = [0, 0, 8]\nfov_y = 40\nresolution = [64, 48]\n";
    let d1 = tempfile::tempdir().unwrap();
    let d2 = tempfile::tempdir().unwrap();
    let o1 = render_scene(d1.path(), &format!("{camera}{a}{b}"), &[]);
    let o2 = render_scene(d2.path(), &format!("{camera}{b}{a}"), &[]);
    let ch = |o: &Path, n: &str| exr_channel(&o.join("render.exr"), n);
    for name in ["R", "G", "B", "A", "Z", "t", "N.X", "N.Y", "N.Z"] {
        assert_eq!(
            ch(&o1, name),
            ch(&o2, name),
            "channel {name} changed with file order"
        );
    }
    let (id1, id2) = (ch(&o1, "id"), ch(&o2, "id"));
    let mut both = [0, 0];
    for (x, y) in id1.iter().zip(&id2) {
        match (*x, *y) {
            (-1.0, -1.0) => {}
            (0.0, 1.0) => both[0] += 1,
            (1.0, 0.0) => both[1] += 1,
            other => panic!("ids should swap 0 ↔ 1, found {other:?}"),
        }
    }
    assert!(
        both[0] > 100 && both[1] > 100,
        "both spheres visible: {both:?}"
    );
    // Where both overlap on screen the front sphere (centre z = 1) wins: the image centre
    // sees sphere a (id 0 in the first file).
    assert_eq!(id1[at(32, 24, 64, 48)], 0.0);
}

#[test]
fn output_is_identical_for_one_and_two_threads() {
    let run = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(["--stage", "render", "--size", "320x240"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success());
        assert!(
            stderr(&o).contains(&format!("{threads} thread")),
            "{}",
            stderr(&o)
        );
        let read = |n: &str| std::fs::read(dir.path().join("out").join(n)).unwrap();
        (read("render.png"), read("render.exr"))
    };
    let (png1, exr1) = run("1");
    let (png2, exr2) = run("2");
    assert!(png1 == png2, "render.png differs between 1 and 2 threads");
    assert!(exr1 == exr2, "render.exr differs between 1 and 2 threads");
}

/// The diagnostic stages judge rows in parallel and put their tallies together in row
/// order: every file but the timings is the same for any thread count.
#[test]
fn every_stage_writes_the_same_files_on_one_and_three_threads() {
    let run = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args([
                "--scene",
                &repo("scenes/far_eye.toml").display().to_string(),
            ])
            .args(["--size", "97x61", "--precision", "f32"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.path().join("out"))
            .unwrap()
            .map(|e| e.unwrap().path())
            // render.json holds the run's timings.
            .filter(|p| !p.ends_with("render.json"))
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .map(|(p, b)| (p.rsplit('/').next().unwrap().to_string(), b))
            .collect();
        files.sort();
        files
    };
    let (one, three) = (run("1"), run("3"));
    assert!(one.len() >= 20, "{}", one.len());
    for ((name, a), (_, b)) in one.iter().zip(&three) {
        assert!(a == b, "{name} differs between 1 and 3 threads");
    }
}

#[test]
fn no_nan_in_any_channel_of_any_shipped_scene() {
    let mut scenes: Vec<_> = std::fs::read_dir(repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 5, "{scenes:?}");
    for scene in &scenes {
        for precision in ["f32", "f64"] {
            let dir = tempfile::tempdir().unwrap();
            let o = tracer(
                dir.path(),
                &["--scene", scene.to_str().unwrap(), "--precision", precision],
            );
            assert!(o.status.success(), "{}: {}", scene.display(), stderr(&o));
            for entry in std::fs::read_dir(dir.path().join("out")).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_some_and(|e| e == "exr") {
                    let (names, _) = exr_channels(&path);
                    for name in names {
                        let nans = exr_channel(&path, &name)
                            .iter()
                            .filter(|x| x.is_nan())
                            .count();
                        assert_eq!(
                            nans,
                            0,
                            "{} {precision}: {} channel {name}",
                            scene.display(),
                            path.display()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn facing_shading_is_applied_only_when_the_scene_asks() {
    let dir = tempfile::tempdir().unwrap();
    let out = render_scene(
        dir.path(),
        &format!("shading = \"facing\"\n{HAND_SCENE}"),
        &[],
    );
    let r = exr_channel(&out.join("render.exr"), "G");
    // Pixel (8, 5) on the box: green × |N̂·D̂| = 1/√(1 + 36/121).
    let k = at(8, 5, 11, 11);
    assert!(
        (r[k] - 1.0 / (1.0f32 + 36.0 / 121.0).sqrt()).abs() < 1e-6,
        "{}",
        r[k]
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "shading = \"gouraud\"\n").unwrap();
    let o = tracer(dir.path(), &["--scene", "bad.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.toml:1:11") && stderr(&o).contains("`flat`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn pixel_trace_names_the_winner_over_all_objects() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), HAND_SCENE).unwrap();
    let v = pixel_json(
        dir.path(),
        &[
            "--scene",
            "scene.toml",
            "--stage",
            "render",
            "--pixel",
            "8,5",
        ],
    );
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2);
    assert_eq!(
        (objects[0]["kind"].as_str(), objects[1]["kind"].as_str()),
        (Some("sphere"), Some("box"))
    );
    assert!(objects[0]["t"].is_null());
    assert_eq!(v["hit"]["index"], 1);
    assert_eq!(v["hit"]["kind"], "box");
    assert_eq!(v["render"]["id"], 1);
    assert_eq!(v["render"]["color"], serde_json::json!([0.0, 1.0, 0.0]));
}

#[test]
fn docs_figure_is_what_its_documented_command_produces() {
    // docs/render.md: cargo run --release -- --stage render --out docs/figures/render
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "render", "--out", "fig"]);
    assert!(o.status.success());
    let fresh = std::fs::read(dir.path().join("fig/render.png")).unwrap();
    let committed = std::fs::read(repo("docs/figures/render/render.png"))
        .expect("docs/figures/render/render.png");
    assert!(
        fresh == committed,
        "docs/figures/render/render.png is stale: rerun the command in docs/render.md"
    );
    let doc = std::fs::read_to_string(repo("docs/render.md")).unwrap();
    assert!(doc.contains("cargo run --release -- --stage render --out docs/figures/render"));
}

#[test]
fn every_kernel_and_acceleration_writes_the_same_files() {
    // The default scene (spheres and boxes) at an odd size: partial packets and tiles.
    let run = |args: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let mut all = vec!["--stage", "render", "--size", "101x37"];
        all.extend_from_slice(args);
        let o = tracer(dir.path(), &all);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let read = |n: &str| std::fs::read(dir.path().join("out").join(n)).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&read("render.json")).unwrap();
        ((read("render.png"), read("render.exr")), json, stderr(&o))
    };
    let (reference, json, line) = run(&["--kernel", "scalar"]);
    assert_eq!(json["kernel"]["name"], "scalar");
    assert_eq!(json["accel"]["name"], "none");
    assert_eq!(json["cost"]["intersection_tests_per_ray"], 5.0);
    assert!(line.contains("scalar"), "{line}");
    for args in [
        &["--kernel", "simd", "--accel", "none"][..],
        &["--kernel", "simd", "--accel", "bvh"],
        &["--kernel", "auto"],
        &["--kernel", "auto", "--precision", "f32"],
    ] {
        let (files, json, line) = run(args);
        assert!(files == reference, "{args:?} wrote different files");
        assert_eq!(json["kernel"]["name"], "packet", "{args:?}");
        assert!(json["kernel"]["lanes"].as_u64().unwrap() >= 1);
        assert!(line.contains("Mrays/s (packet"), "{line}");
        if args.contains(&"bvh") {
            assert_eq!(json["accel"]["name"], "bvh");
            assert!(json["accel"]["bvh"]["nodes"].as_u64().unwrap() >= 1);
            // Culling by tile: fewer tests than objects per ray, nodes visited counted.
            let tests = json["cost"]["intersection_tests_per_ray"].as_f64().unwrap();
            assert!(tests < 5.0, "{tests}");
            assert!(json["cost"]["bvh_nodes_per_ray"].as_f64().unwrap() > 0.0);
        }
    }
    // f64 too: the packet kernel against the teaching loop.
    let (scalar64, ..) = run(&["--kernel", "scalar", "--precision", "f64"]);
    let (packet64, ..) = run(&["--precision", "f64", "--accel", "bvh"]);
    assert!(scalar64 == packet64, "f64 packet kernel differs");
}

#[test]
fn the_teaching_loop_has_no_bvh() {
    let dir = tempfile::tempdir().unwrap();
    let before = snapshot(dir.path());
    let o = tracer(dir.path(), &["--kernel", "scalar", "--accel", "bvh"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--accel bvh needs the packet kernel"),
        "{}",
        stderr(&o)
    );
    assert_eq!(snapshot(dir.path()), before, "nothing is written");
    let o = tracer(dir.path(), &["--kernel", "vectorised"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("auto, simd, scalar"), "{}", stderr(&o));
}

#[test]
fn every_render_reports_its_measured_error_and_its_precision_choice() {
    // The huge ground sphere: auto picks f64 and says why; asked for f32, the run's own
    // error shows why (f32 gives about 1.6e-3 median relative t error there).
    let run = |args: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let scene = repo("scenes/huge_sphere.toml");
        let mut all = vec!["--stage", "render", "--scene", scene.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = tracer(dir.path(), &all);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("out/render.json")).unwrap())
                .unwrap();
        (json, stderr(&o))
    };
    let (auto, line) = run(&[]);
    assert_eq!(auto["precision_choice"]["precision"], "f64");
    assert_eq!(auto["precision_choice"]["asked"], "auto");
    assert!(
        auto["precision_choice"]["reason"]
            .as_str()
            .unwrap()
            .contains("f64")
    );
    assert!(
        line.contains("t error ≤") && line.contains("vs dd"),
        "{line}"
    );
    let (f32, line) = run(&["--precision", "f32"]);
    assert_eq!(f32["precision_choice"]["asked"], "f32");
    let error = &f32["error"];
    assert_eq!(error["pixels"], 4096, "{error}");
    let t = &error["accuracy"]["t_relative_error"];
    assert!(t["median"].as_f64().unwrap() > 1e-4, "{t}");
    assert!(line.contains("vs f64"), "{line}");
    // The line's bound is the JSON's maximum.
    let max = t["max"].as_f64().unwrap();
    assert!(line.contains(&format!("t error ≤ {max:.1e},")), "{line}");
    let surface = error["accuracy"]["surface_distance"]["max"]
        .as_f64()
        .unwrap();
    assert!(
        line.contains(&format!("surface ≤ {surface:.1e} (")),
        "{line}"
    );
}

/// `render.lecture.png` is the render by the lecture's forms: on the far sphere in f32
/// it shows another object than `render.png` in tens of thousands of pixels — exactly the
/// pixels whose colour differs between the two files — and on the default scene in about
/// none. A scene over the budget skips it and says why.
#[test]
fn the_lecture_render_shows_where_the_lecture_forms_fail() {
    let differing = |scene: &str, precision: &str| {
        let dir = tempfile::tempdir().unwrap();
        let mut args = vec!["--stage", "render", "--precision", precision];
        let path = repo(scene);
        if !scene.is_empty() {
            args.extend(["--scene", path.to_str().unwrap()]);
        }
        let o = tracer(dir.path(), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = dir.path().join("out");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("render.json")).unwrap()).unwrap();
        let a = image::open(out.join("render.png")).unwrap().to_rgb8();
        let b = image::open(out.join("render.lecture.png"))
            .unwrap()
            .to_rgb8();
        let by_colour = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count() as u64;
        assert_eq!(json["lecture"]["written"], true);
        (
            json["lecture"]["pixels_differing"].as_u64().unwrap(),
            by_colour,
        )
    };
    let (far, far_colour) = differing("scenes/far_sphere.toml", "f32");
    assert!(far > 10_000, "{far}");
    // One sphere on the background: another object is another colour.
    assert_eq!(far, far_colour);
    let (near, _) = differing("", "f32");
    assert!(near <= 16, "{near} pixels differ on the default scene");

    // 1000 small spheres at 320 × 240: 7.7e7 pixels × objects, over the budget of 2^26
    // for the loop over every object, but each tile's rays test only the few its frustum
    // holds, so the picture is made. When every tile sees every sphere (1000 large ones
    // one behind the other, each filling the 10° view), the packet kernel's walk stops at
    // the nearest and the picture is made; the scalar kernel, which tests every object in
    // a tile's frustum, is over the budget: no file, and the reason.
    let dir = tempfile::tempdir().unwrap();
    let spheres: String = (0..1000)
        .map(|k| {
            format!(
                "[[sphere]]\ncenter = [{}, 0, -10]\nradius = 0.01\n",
                k as f64 * 0.02
            )
        })
        .collect();
    std::fs::write(
        dir.path().join("many.toml"),
        format!("[camera]\nresolution = [320, 240]\n{spheres}"),
    )
    .unwrap();
    let o = tracer(dir.path(), &["--stage", "render", "--scene", "many.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out");
    assert!(out.join("render.lecture.png").exists());
    let big: String = (0..1000)
        .map(|k| {
            format!(
                "[[sphere]]\ncenter = [0, 0, {}]\nradius = 1000\n",
                -2000.0 - k as f64
            )
        })
        .collect();
    std::fs::write(
        dir.path().join("many.toml"),
        format!("[camera]\nfov_y = 10\nresolution = [320, 240]\n{big}"),
    )
    .unwrap();
    let o = tracer(
        dir.path(),
        &[
            "--stage",
            "render",
            "--scene",
            "many.toml",
            "--out",
            "walked",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("walked/render.lecture.png").exists());
    let o = tracer(
        dir.path(),
        &[
            "--stage",
            "render",
            "--scene",
            "many.toml",
            "--kernel",
            "scalar",
            "--out",
            "big",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("big");
    assert!(!out.join("render.lecture.png").exists());
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("render.json")).unwrap()).unwrap();
    assert_eq!(json["lecture"]["written"], false);
    assert!(
        json["lecture"]["reason"]
            .as_str()
            .unwrap()
            .contains("over the budget")
    );
}
