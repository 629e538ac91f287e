//! The `transform` stage: its figure's ray is the pixel's trace, number for number; its
//! EXR holds the two normals and the angle between them at every pixel, the render's own
//! normals and ids; `--pixel` picks the ray; a scene with no placed object gets the
//! teaching ellipsoid; and the files are the same for any thread count and kernel.

#![allow(non_snake_case)] // the lecture's N and W

mod common;

use std::path::Path;

use serde_json::Value;

use common::*;

/// Run `--stage transform` with `args` into `dir/out`, and read its `transform.json`.
fn stage(dir: &Path, args: &[&str]) -> Value {
    let mut all = vec!["--stage", "transform", "--out", "out"];
    all.extend(args);
    let o = tracer(dir, &all);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("out/transform.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn vec3(v: &Value) -> glam::DVec3 {
    glam::DVec3::from_array([0, 1, 2].map(|k| v[k].as_f64().unwrap()))
}

/// The angle between two unit vectors, in degrees, computed here without the tracer.
fn degrees(a: glam::DVec3, b: glam::DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

#[test]
fn the_figures_ray_is_the_pixel_trace_and_the_exr_holds_the_renders_normals() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/iv/ellipsoids.iv");
    let scene = scene.to_str().unwrap();
    let common = ["--scene", scene, "--size", "96x72", "--precision", "f64"];
    let v = stage(dir.path(), &common);
    assert_eq!(v["case"]["source"], "largest angle");
    let [i, j] = [0, 1].map(|k| v["case"]["pixel"][k].as_u64().unwrap() as u32);
    let k = v["object"]["index"].as_u64().unwrap();
    // The same numbers as --pixel's trace of that pixel, key for key.
    let mut args = common.to_vec();
    let pixel = format!("{i},{j}");
    args.extend(["--stage", "transform", "--pixel", &pixel]);
    let trace = pixel_json(dir.path(), &args);
    let object = trace["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["index"].as_u64() == Some(k))
        .unwrap();
    assert_eq!(&v["object"], object);
    assert_eq!(trace["hit"]["index"].as_u64(), Some(k), "{trace}");
    // The angle is that of the two normals the trace gives.
    let angle = v["angle_degrees"].as_f64().unwrap();
    let (n, w) = (vec3(&object["normal"]), vec3(&object["normal_wrong"]));
    assert!((angle - degrees(n, w)).abs() < 1e-9, "{angle}");
    assert!(angle > 1.0 && angle <= v["image"]["max_angle"].as_f64().unwrap());

    // The EXR: every pixel's angle is its two normals' angle; the chosen pixel's is the
    // JSON's; the ids and the right normals are the render's.
    let exr = dir.path().join("out/transform.normals.exr");
    let (names, (w_px, h_px)) = exr_channels(&exr);
    assert_eq!((w_px, h_px), (96, 72));
    for name in ["angle", "t", "id", "N.X", "N.Y", "N.Z", "W.X", "W.Y", "W.Z"] {
        assert!(names.iter().any(|n| n == name), "{name} in {names:?}");
    }
    let ch = |name: &str| exr_channel(&exr, name);
    let (a, id, t) = (ch("angle"), ch("id"), ch("t"));
    let N = ["N.X", "N.Y", "N.Z"].map(ch);
    let W = ["W.X", "W.Y", "W.Z"].map(ch);
    let mut seen = 0;
    for p in 0..a.len() {
        if id[p] < 0.0 {
            assert_eq!((a[p], t[p]), (0.0, f32::INFINITY), "pixel {p}");
            continue;
        }
        seen += 1;
        let n = glam::DVec3::from_array([0, 1, 2].map(|c| f64::from(N[c][p])));
        let w = glam::DVec3::from_array([0, 1, 2].map(|c| f64::from(W[c][p])));
        // f32 unit vectors: each component within 2⁻²⁴, the angle within 1e-4°.
        assert!(
            (f64::from(a[p]) - degrees(n.normalize(), w.normalize())).abs() < 1e-4,
            "pixel {p}: {} against {}",
            a[p],
            degrees(n, w)
        );
        assert!((0.0..=90.0).contains(&a[p]), "pixel {p}: {}", a[p]);
    }
    assert_eq!(seen, v["image"]["placed_pixels"].as_u64().unwrap());
    let chosen = (71 - j as usize) * 96 + i as usize;
    assert_eq!(a[chosen], angle as f32);
    let top = a.iter().copied().fold(0.0f32, f32::max);
    assert_eq!(top, v["image"]["max_angle"].as_f64().unwrap() as f32);

    let o = tracer(
        dir.path(),
        &[&common[..], &["--stage", "render", "--out", "render"]].concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let render = dir.path().join("render/render.exr");
    // Every object of this scene is placed: the ids are the render's, and so are the
    // normals where there is a hit.
    assert_eq!(exr_channel(&render, "id"), id);
    for (c, name) in ["N.X", "N.Y", "N.Z"].iter().enumerate() {
        assert_eq!(exr_channel(&render, name), N[c], "{name}");
    }
}

#[test]
fn pixel_picks_the_ray_and_a_scene_without_placed_objects_gets_the_teaching_ellipsoid() {
    let dir = tempfile::tempdir().unwrap();
    // An ellipsoid straight ahead, filling the middle of a 9 × 9 image, and a plain
    // sphere off to the side: the centre pixel hits the ellipsoid, the corner nothing.
    std::fs::write(
        dir.path().join("e.toml"),
        "[camera]\neye = [0, 0, 6]\nresolution = [9, 9]\nfov_y = 40\n\
         [[sphere]]\ncenter = [3, 3, -8]\nradius = 0.5\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = { scale = [1.5, 0.5, 1], rotate = { axis = [1, 2, 3], angle = 40 } }\n",
    )
    .unwrap();
    let v = stage(dir.path(), &["--scene", "e.toml", "--pixel", "4,4"]);
    assert_eq!(v["case"]["source"], "pixel");
    assert_eq!(v["case"]["pixel"], serde_json::json!([4, 4]));
    // The plain sphere is object 0; the ellipsoid, placed, is 1.
    assert_eq!(v["object"]["index"], 1);
    assert!(v["object"]["t"].is_number(), "{v}");
    assert_eq!(v["placed_objects"], 1);
    let v = stage(dir.path(), &["--scene", "e.toml", "--pixel", "0,0"]);
    assert_eq!(v["case"]["source"], "pixel");
    assert!(v["object"]["t"].is_null(), "{v}");
    assert!(v["angle_degrees"].is_null(), "{v}");

    // The default scene has no placed object.
    let v = stage(dir.path(), &[]);
    assert_eq!(v["case"]["source"], "teaching");
    assert!(v["case"]["pixel"].is_null());
    assert_eq!(v["image"]["placed_pixels"], 0);
    // M = R_z(30°)·S(2, 0.6, 1): its first column is 2·(cos 30°, sin 30°, 0).
    let m = &v["M"];
    let c = 30f64.to_radians();
    assert!(
        (m[0][0].as_f64().unwrap() - 2.0 * c.cos()).abs() < 1e-12,
        "{m}"
    );
    assert!(
        (m[1][0].as_f64().unwrap() - 2.0 * c.sin()).abs() < 1e-12,
        "{m}"
    );
    let angle = v["angle_degrees"].as_f64().unwrap();
    assert!((20.0..25.0).contains(&angle), "{angle}");
    let exr = dir.path().join("out/transform.normals.exr");
    assert!(exr_channel(&exr, "angle").iter().all(|&a| a == 0.0));
    assert!(exr_channel(&exr, "id").iter().all(|&i| i == -1.0));
}

#[test]
fn the_stages_files_are_the_same_for_any_thread_count_and_kernel() {
    let dir = tempfile::tempdir().unwrap();
    // At its own 512 × 512, so that the pixels fall into many bands of rows, summed on as
    // many threads (a sum in a tree that follows the work stealing differs in its last
    // bits from 2 threads to 4).
    let scene = repo("scenes/iv/ellipsoids.iv");
    let mut outputs = Vec::new();
    for (threads, kernel) in [
        ("1", "scalar"),
        ("2", "auto"),
        ("3", "simd"),
        ("4", "auto"),
        ("8", "simd"),
    ] {
        let out = format!("out-{threads}-{kernel}");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(["--scene", scene.to_str().unwrap(), "--stage", "transform"])
            .args(["--kernel", kernel, "--out", &out])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.path().join(&out))
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                (name, std::fs::read(&p).unwrap())
            })
            .collect();
        files.sort();
        outputs.push(files);
    }
    let names: Vec<&str> = outputs[0].iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "transform.json",
            "transform.normals.exr",
            "transform.normals.png",
            "transform.spaces.png"
        ]
    );
    for other in &outputs[1..] {
        assert_eq!(&outputs[0], other);
    }
}

#[test]
fn in_f64_too_the_json_holds_the_trace_to_the_last_digit() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/assignments/a7_transform.toml");
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--precision",
            "f64",
            "--stage",
            "transform",
            "--pixels",
            "all",
            "--out",
            "out",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/transform.json")).unwrap(),
    )
    .unwrap();
    let pixel = &v["case"]["pixel"];
    let traces = std::fs::read_to_string(dir.path().join("out/pixels.jsonl")).unwrap();
    let line = traces
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .find(|t| &t["pixel"] == pixel)
        .unwrap();
    let index = &v["object"]["index"];
    let object = line["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| &o["index"] == index)
        .unwrap();
    // Each number as text, as the files write it: one ulp apart would show.
    let digits = |v: &Value| serde_json::to_string(v).unwrap();
    assert_eq!(digits(&v["object"]), digits(object));
}
