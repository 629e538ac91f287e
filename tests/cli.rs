//! The binary as a student uses it: default run, file formats, the `--pixel` trace.

mod common;

use common::*;

#[test]
fn default_run_writes_every_listed_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out");
    for (name, w, h) in [
        ("camera.frustum.png", None, None),
        ("rays.grid.png", None, None),
    ] {
        let img = image::open(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(img.width() > 0 && img.height() > 0);
        if let (Some(w), Some(h)) = (w, h) {
            assert_eq!((img.width(), img.height()), (w, h), "{name}");
        }
    }
    for name in ["slab2d.intervals.png", "slab3d.intervals.png"] {
        let img = image::open(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(img.width() > 500, "{name}");
    }
    for name in [
        "sphere.cases.png",
        "sphere.cases_lecture.png",
        "sphere.depth.png",
        "sphere.diagram.png",
        "slab3d.faces.png",
        "rays.directions.png",
    ] {
        let img = image::open(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(img.width() >= 640 && img.height() >= 480, "{name}");
    }
    for (name, expected) in [
        (
            "rays.error.exr",
            vec!["D.X", "D.Y", "D.Z", "err.camera", "err.lecture"],
        ),
        ("sphere.depth.exr", vec!["Z", "case", "disc", "id", "t"]),
        (
            "slab3d.depth.exr",
            vec!["Z", "face", "id", "t", "tfar", "tnear"],
        ),
        (
            "sphere.error.exr",
            vec![
                "band",
                "class.lecture",
                "class.stable",
                "err_t.lecture",
                "err_t.stable",
                "surface.lecture",
                "surface.stable",
            ],
        ),
    ] {
        let (mut channels, size) = exr_channels(&out.join(name));
        assert_eq!(size, (640, 480), "{name}");
        channels.sort();
        assert_eq!(channels, expected, "{name}");
    }
    for name in [
        "camera.json",
        "rays.json",
        "sphere.json",
        "slab2d.json",
        "slab3d.json",
    ] {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(v["tracer"]["scene"], "<embedded default scene>", "{name}");
    }
    // The summary line says what was written and how long it took.
    let err = stderr(&o);
    assert!(
        err.contains("camera, rays") && err.contains(" s ·"),
        "{err}"
    );
}

#[test]
fn camera_json_holds_an_orthonormal_frame() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "camera"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/camera.json")).unwrap())
            .unwrap();
    for key in [
        "abs_u_dot_v",
        "abs_u_dot_n",
        "abs_v_dot_n",
        "abs_len_u_minus_1",
    ] {
        let x = v["orthonormality"][key].as_f64().unwrap();
        assert!(x < 1e-12, "{key} = {x}");
    }
    for key in ["n", "u", "v", "C", "L", "N", "U"] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(3), "{key}");
    }
    assert!(v["H"].as_f64().unwrap() > 0.0 && v["W"].as_f64().unwrap() > 0.0);
    // --stage camera writes only the camera's files.
    assert!(!dir.path().join("out/rays.json").exists());
}

#[test]
fn pixel_json_matches_the_hand_computed_tiny_scene() {
    // scenes/tiny.toml: e = (0,0,5), COI = 0, V_up = y, θv = 90°, d = 1, 8 × 6.
    // By hand: n = (0,0,1), u = (1,0,0), v = (0,1,0), H = 2·tan 45° = 2, W = 2·8/6 = 8/3,
    // C = e − d·n = (0,0,4), L = C − u·W/2 − v·H/2 = (−4/3, −1, 4).
    // Pixel (2,1): s = L + u·2.5·(8/3)/8 + v·1.5·2/6 = (−4/3 + 5/6, −1 + 1/2, 4)
    //            = (−0.5, −0.5, 4), so s − e = (−0.5, −0.5, −1) = D.
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/tiny.toml");
    let v = pixel_json(
        dir.path(),
        &["--scene", scene.to_str().unwrap(), "--pixel", "2,1"],
    );
    assert_eq!(v["pixel"], serde_json::json!([2, 1]));
    assert_eq!(v["precision"], "f32");
    let close = |x: &serde_json::Value, want: &[f64]| {
        let got: Vec<f64> = x
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect();
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{got:?} vs {want:?}");
        }
    };
    let cam = &v["camera"];
    close(&cam["n"], &[0.0, 0.0, 1.0]);
    close(&cam["u"], &[1.0, 0.0, 0.0]);
    close(&cam["v"], &[0.0, 1.0, 0.0]);
    assert!((cam["H"].as_f64().unwrap() - 2.0).abs() < 1e-6);
    assert!((cam["W"].as_f64().unwrap() - 8.0 / 3.0).abs() < 1e-6);
    close(&cam["C"], &[0.0, 0.0, 4.0]);
    close(&cam["L"], &[-4.0 / 3.0, -1.0, 4.0]);
    let ray = &v["ray"];
    close(&ray["origin"], &[0.0, 0.0, 5.0]);
    close(&ray["s"], &[-0.5, -0.5, 4.0]);
    close(&ray["direction"], &[-0.5, -0.5, -1.0]);
    close(&ray["direction_lecture"], &[-0.5, -0.5, -1.0]);
    assert!(v["objects"].is_array());
    assert!(v.get("hit").is_some());
}

#[test]
fn pixel_text_trace_lists_the_lecture_quantities_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--pixel", "0,0", "--stage", "rays"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let order = [
        "N = e − COI",
        "n = N / |N|",
        "U = V_up × n",
        "u = U / |U|",
        "v = n × u",
        "H = ",
        "W = ",
        "C = ",
        "L = ",
        "s = ",
        "s − e",
        "D = ",
    ];
    let mut at = 0;
    for key in order {
        let found = text[at..]
            .find(key)
            .unwrap_or_else(|| panic!("{key:?} missing or out of order in\n{text}"));
        at += found + key.len();
    }
}

#[test]
fn size_flag_overrides_the_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "rays", "--size", "33x17"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        exr_channels(&dir.path().join("out/rays.error.exr")).1,
        (33, 17)
    );
}

#[test]
fn directions_map_the_centre_to_straight_ahead() {
    // Odd size: the centre pixel's direction is −n. The default scene's n is
    // (4.5, 2.5, 7.5)/|…| (N = e − COI).
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "rays", "--size", "31x21"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let exr = dir.path().join("out/rays.error.exr");
    let [x, y, z] = ["D.X", "D.Y", "D.Z"].map(|c| exr_channel(&exr, c));
    let n = glam::DVec3::new(4.5, 2.5, 7.5).normalize();
    // Storage row r holds j = Y − 1 − r; the centre is (15, 10) either way.
    let k = 10 * 31 + 15;
    let d = glam::DVec3::new(x[k].into(), y[k].into(), z[k].into());
    assert!((d + n).length() < 1e-6, "{d} is not −n = {}", -n);
    for k in 0..x.len() {
        let len = (x[k] * x[k] + y[k] * y[k] + z[k] * z[k]).sqrt();
        assert!((len - 1.0).abs() < 1e-6, "|D̂| = {len}");
    }
    // The figure: per-pixel colours enlarged (31 × 21 → ×15), a title and a key beside.
    let img = image::open(dir.path().join("out/rays.directions.png"))
        .unwrap()
        .to_rgb8();
    assert!(img.width() > 31 * 15 && img.height() > 21 * 15);
    // The centre pixel's block: colour (½, ½, 1) → (128, 128, 255), its storage pixel
    // (15, 10) enlarged 15 times below the 44-unit title band; ½·255 = 127.5 sits on a
    // rounding boundary, so either neighbour.
    let [r, g, b] = img.get_pixel(15 * 15 + 7, 44 + 10 * 15 + 7).0;
    assert!(
        (127..=128).contains(&r) && (127..=128).contains(&g) && b == 255,
        "{:?}",
        [r, g, b]
    );
}

#[test]
fn same_input_gives_identical_files() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    for d in [&a, &b] {
        let o = tracer(d.path(), &["--size", "96x64", "--pixel", "3,4"]);
        assert!(o.status.success());
    }
    let strip = |v: Vec<(std::path::PathBuf, Vec<u8>)>, root: &std::path::Path| {
        v.into_iter()
            .map(|(p, bytes)| (p.strip_prefix(root).unwrap().to_path_buf(), bytes))
            .collect::<Vec<_>>()
    };
    let (sa, sb) = (
        strip(snapshot(a.path()), a.path()),
        strip(snapshot(b.path()), b.path()),
    );
    assert_eq!(sa.len(), sb.len());
    for ((pa, ba), (pb, bb)) in sa.iter().zip(&sb) {
        assert_eq!(pa, pb);
        if pa.ends_with("render.json") {
            // The documented exception: its timings. Everything else in it must match.
            let strip_timing = |bytes: &[u8]| {
                let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                let map = v.as_object_mut().unwrap();
                assert!(
                    map.remove("seconds").is_some() && map.remove("mrays_per_second").is_some()
                );
                v
            };
            assert_eq!(strip_timing(ba), strip_timing(bb));
            continue;
        }
        assert!(
            ba == bb,
            "{} differs between two identical runs",
            pa.display()
        );
    }
}

#[test]
fn pixel_json_sphere_quantities_match_the_hand_computation() {
    // scenes/tiny.toml, pixel (4, 3): D = (1/6, 1/6, −1) (see the test above for the
    // mapping). Sphere 0: c = 0, R = 1.5, f = e − c = (0, 0, 5).
    // a = D·D = 1/36 + 1/36 + 1 = 19/18, b = 2·D·f = −10, c' = 25 − 2.25 = 22.75,
    // disc = 100 − 4·(19/18)·22.75 = 3.94444…, t = (10 ± √disc)/(19/9) = 3.79608, 5.67761.
    // p = e + t0·D = (0.632679, 0.632679, 1.203924), N = p/1.5.
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/tiny.toml");
    let v = pixel_json(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--stage",
            "sphere",
            "--pixel",
            "4,3",
        ],
    );
    let num = |x: &serde_json::Value| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}"));
    let s = &v["objects"][0];
    assert_eq!(s["kind"], "sphere");
    assert_eq!(s["index"], 0);
    assert!((num(&s["a"]) - 19.0 / 18.0).abs() < 1e-6);
    assert!((num(&s["b"]) + 10.0).abs() < 1e-5);
    assert!((num(&s["c_prime"]) - 22.75).abs() < 1e-5);
    assert!(
        s.get("c").is_none(),
        "the constant term is c_prime, never a bare c"
    );
    assert!((num(&s["disc"]) - 3.944_444).abs() < 1e-4, "{s}");
    assert!((num(&s["disc_lecture"]) - 3.944_444).abs() < 1e-4, "{s}");
    assert_eq!(s["case"], "two");
    let roots: Vec<f64> = s["roots"].as_array().unwrap().iter().map(num).collect();
    assert!(
        (roots[0] - 3.796_076).abs() < 1e-5 && (roots[1] - 5.677_609).abs() < 1e-5,
        "{roots:?}"
    );
    assert!((num(&s["t"]) - 3.796_076).abs() < 1e-5);
    // The box is not traced by the sphere stage; the hit is the sphere.
    assert_eq!(v["objects"].as_array().unwrap().len(), 1);
    let hit = &v["hit"];
    assert_eq!(hit["index"], 0);
    let p: Vec<f64> = hit["point"].as_array().unwrap().iter().map(num).collect();
    let n: Vec<f64> = hit["normal"].as_array().unwrap().iter().map(num).collect();
    for (got, want) in p.iter().zip([0.632_679, 0.632_679, 1.203_924]) {
        assert!((got - want).abs() < 1e-5, "{p:?}");
    }
    for (got, want) in n.iter().zip([0.421_786, 0.421_786, 0.802_616]) {
        assert!((got - want).abs() < 1e-5, "{n:?}");
    }
    // A pixel whose ray misses: hit is null, roots null.
    let v = pixel_json(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--stage",
            "sphere",
            "--pixel",
            "0,0",
        ],
    );
    assert!(v["hit"].is_null(), "{v}");
    assert!(v["objects"][0]["roots"].is_null());
    assert_eq!(v["objects"][0]["case"], "miss");
}

#[test]
fn sphere_case_channel_matches_the_case_map() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/tiny.toml");
    let o = tracer(
        dir.path(),
        &["--scene", scene.to_str().unwrap(), "--stage", "sphere"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out");
    let case = exr_channel(&out.join("sphere.depth.exr"), "case");
    let z = exr_channel(&out.join("sphere.depth.exr"), "Z");
    let id = exr_channel(&out.join("sphere.depth.exr"), "id");
    // The four centre pixels (i = 3, 4; j = 2, 3) see the sphere, nothing else does.
    for r in 0..6 {
        for i in 0..8 {
            let j = 5 - r;
            let k = r * 8 + i;
            let centre = (3..=4).contains(&i) && (2..=3).contains(&j);
            assert_eq!(case[k] == 1.0, centre, "pixel ({i},{j}) case {}", case[k]);
            assert_eq!(z[k].is_finite(), centre, "pixel ({i},{j}) Z {}", z[k]);
            assert_eq!(id[k], if centre { 0.0 } else { -1.0 });
        }
    }
}

/// `--figure-scale 2` draws every diagram at twice the resolution — the same drawing,
/// not an enlargement — and leaves per-pixel data and numbers alone.
#[test]
fn figure_scale_doubles_the_diagrams_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str, k: &str| {
        let o = tracer(
            dir.path(),
            &["--size", "64x48", "--figure-scale", k, "--out", out],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    };
    run("k1", "1");
    run("k2", "2");
    let img = |out: &str, name: &str| {
        image::open(dir.path().join(out).join(name))
            .unwrap()
            .to_rgb8()
    };
    for name in [
        "camera.frustum.png",
        "sphere.cases.png",
        "slab2d.intervals.png",
    ] {
        let (a, b) = (img("k1", name), img("k2", name));
        assert_eq!(
            (b.width(), b.height()),
            (2 * a.width(), 2 * a.height()),
            "{name}"
        );
        // The same drawing: averaged 2×2 blocks of the large one are close to the small.
        let mut diff = 0u64;
        for (x, y, p) in a.enumerate_pixels() {
            for c in 0..3 {
                let q: u32 = (0..4)
                    .map(|k| u32::from(b.get_pixel(2 * x + k % 2, 2 * y + k / 2)[c]))
                    .sum();
                diff += u64::from((q / 4).abs_diff(u32::from(p[c])));
            }
        }
        let mean = diff as f64 / (3 * a.width() * a.height()) as f64;
        assert!(mean < 6.0, "{name}: mean difference {mean} of 255");
    }
    for name in ["render.png", "camera.json", "sphere.json"] {
        assert_eq!(
            std::fs::read(dir.path().join("k1").join(name)).unwrap(),
            std::fs::read(dir.path().join("k2").join(name)).unwrap(),
            "{name}"
        );
    }
    let o = tracer(dir.path(), &["--figure-scale", "5"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `--figures png,svg` writes every diagram twice: an SVG that a real SVG library reads,
/// the PNG's size, its labels as `<text>` and its per-pixel maps as embedded images;
/// `--figures svg` writes the SVG alone (per-pixel outputs such as render.png stay).
#[test]
fn figures_as_svg_are_valid_and_match_their_png() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(
        dir.path(),
        &["--size", "64x48", "--figures", "png,svg", "--out", "both"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let both = dir.path().join("both");
    let diagrams = [
        "camera.frustum",
        "rays.grid",
        "sphere.cases",
        "sphere.cases_lecture",
        "sphere.depth",
        "sphere.diagram",
        "slab2d.intervals",
        "slab3d.faces",
        "slab3d.intervals",
    ];
    for name in diagrams {
        let svg = std::fs::read(both.join(format!("{name}.svg"))).unwrap();
        let tree = resvg::usvg::Tree::from_data(&svg, &resvg::usvg::Options::default())
            .unwrap_or_else(|e| panic!("{name}.svg: {e}"));
        let png = image::open(both.join(format!("{name}.png"))).unwrap();
        assert_eq!(
            (tree.size().width() as u32, tree.size().height() as u32),
            (png.width(), png.height()),
            "{name}"
        );
        let text = String::from_utf8(svg).unwrap();
        assert!(
            text.contains("<text") && text.contains("DejaVu Sans"),
            "{name}"
        );
    }
    let maps = std::fs::read_to_string(both.join("sphere.cases.svg")).unwrap();
    assert!(
        maps.contains("href=\"data:image/png,%89PNG"),
        "the case map is embedded"
    );

    let o = tracer(
        dir.path(),
        &["--size", "64x48", "--figures", "svg", "--out", "svg"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let svg_only = dir.path().join("svg");
    assert!(svg_only.join("camera.frustum.svg").exists());
    assert!(!svg_only.join("camera.frustum.png").exists());
    assert!(svg_only.join("render.png").exists());
    let o = tracer(dir.path(), &["--figures", "pdf"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a figure format"), "{}", stderr(&o));
}

/// The camera figure's key lists the ray only when one is drawn (`--pixel`).
#[test]
fn the_camera_key_names_the_ray_only_when_there_is_one() {
    let dir = tempfile::tempdir().unwrap();
    let svg = |args: &[&str]| {
        let mut all = vec!["--stage", "camera", "--figures", "svg"];
        all.extend_from_slice(args);
        let o = tracer(dir.path(), &all);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(dir.path().join("out/camera.frustum.svg")).unwrap()
    };
    assert!(!svg(&[]).contains("the ray of pixel"));
    assert!(svg(&["--pixel", "3,4"]).contains("the ray of pixel (3, 4)"));
}

/// The SVG of each diagram, rendered back by resvg (text in the embedded DejaVu Sans,
/// per-pixel maps from their PNG data), looks like the PNG tiny-skia drew from the same
/// drawing: the mean difference is small and few pixels differ visibly. Measured here
/// (`--size 64x48`, every diagram) and printed when the test fails.
#[test]
fn svg_rendered_back_matches_the_png() {
    use resvg::usvg;
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(
        dir.path(),
        &[
            "--size",
            "64x48",
            "--pixel",
            "20,30",
            "--figures",
            "png,svg",
            "--out",
            "o",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let mut options = usvg::Options::default();
    options
        .fontdb_mut()
        .load_font_data(dejavu_font_bytes().to_vec());
    let mut report = Vec::new();
    let mut worst = (0.0f64, 0.0f64, f64::INFINITY, 0.0f64);
    for entry in std::fs::read_dir(dir.path().join("o")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|x| x != "svg") {
            continue;
        }
        let svg = std::fs::read_to_string(&path).unwrap();
        let png = image::open(path.with_extension("png")).unwrap().to_rgb8();
        let (w, h) = (png.width(), png.height());
        let back = render_svg(&svg, w, h, &options);
        let (mean, share) = image_difference(&png, &back);
        // Each label's ink, SVG against PNG: kerning (resvg shapes the text, the PNG
        // does not) moves glyphs a little but keeps their ink.
        let k = w as f32 / common::svg::view_size(&svg).0;
        let scaled = |b: &tracer::draw::TextBox| tracer::draw::TextBox {
            x0: b.x0 * k,
            y0: b.y0 * k,
            x1: b.x1 * k,
            y1: b.y1 * k,
        };
        let boxes: Vec<(usize, tracer::draw::TextBox)> = common::svg::texts(&svg)
            .into_iter()
            .map(|t| (t.line, t.at))
            .collect();
        let mut ratios: Vec<f64> = boxes
            .iter()
            .map(|(_, b)| ink(&back, &scaled(b)) / ink(&png, &scaled(b)).max(1.0))
            .collect();
        ratios.sort_by(f64::total_cmp);
        let (lo, hi) = (ratios[0], ratios[ratios.len() - 1]);
        worst = (
            worst.0.max(mean),
            worst.1.max(share),
            worst.2.min(lo),
            worst.3.max(hi),
        );
        // The controls: without its text the SVG must differ clearly more; without its
        // last label (labels are drawn last) that label's ink must be gone.
        let lines: Vec<&str> = svg.lines().collect();
        let no_text: String = lines
            .iter()
            .filter(|l| !l.starts_with("<text"))
            .copied()
            .collect::<Vec<_>>()
            .join("\n");
        let (last, last_box) = boxes[boxes.len() - 1];
        let one_less: String = lines
            .iter()
            .enumerate()
            .filter(|&(n, _)| n != last)
            .map(|(_, l)| *l)
            .collect::<Vec<_>>()
            .join("\n");
        let (mean_without, _) = image_difference(&png, &render_svg(&no_text, w, h, &options));
        let gone = ink(&render_svg(&one_less, w, h, &options), &scaled(&last_box))
            / ink(&png, &scaled(&last_box)).max(1.0);
        report.push(format!(
            "{}: mean |Δ| {mean:.4}, pixels off by > 64/255: {:.3} %, label ink SVG/PNG {lo:.2}–{hi:.2}; without its text: mean {mean_without:.4}; without its last label: its ink {gone:.2}",
            path.file_name().unwrap().to_string_lossy(),
            100.0 * share
        ));
        assert!(
            mean_without > 1.5 * mean && gone < INK_RANGE.0,
            "{}",
            report.last().unwrap()
        );
    }
    assert!(report.len() >= 9, "{report:?}");
    // Anti-aliasing and glyph rasterisation differ between the two renderers at edges
    // only. Measured here: worst mean 0.0095 and 1.34 % of pixels (sphere.diagram, the
    // most text), 0.0010–0.0052 for the rest; the same SVGs without their text differ
    // by 2.1–10.9 times as much (0.0062–0.0204), which the control above requires
    // (at least 1.5 times). A single label is too small for the mean: its own ink, in
    // INK_RANGE, is checked label by label.
    assert!(
        worst.0 < 0.015 && worst.1 < 0.02 && worst.2 > INK_RANGE.0 && worst.3 < INK_RANGE.1,
        "SVG and PNG differ:\n{}",
        report.join("\n")
    );
}

/// Render `svg` with resvg at `width × height`.
fn render_svg(
    svg: &str,
    width: u32,
    height: u32,
    options: &resvg::usvg::Options<'_>,
) -> image::RgbImage {
    use resvg::{tiny_skia, usvg};
    let tree = usvg::Tree::from_str(svg, options).unwrap();
    let mut pixmap = tiny_skia::Pixmap::new(width, height).unwrap();
    let scale = width as f32 / tree.size().width();
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // The SVG has an opaque white background, so its pixels are opaque.
    image::RgbImage::from_fn(width, height, |x, y| {
        let c = pixmap.pixel(x, y).unwrap().demultiply();
        image::Rgb([c.red(), c.green(), c.blue()])
    })
}

/// The mean absolute difference per channel (0–1) of two images of one size, and the
/// share of pixels with a channel off by more than 64/255.
fn image_difference(a: &image::RgbImage, b: &image::RgbImage) -> (f64, f64) {
    let (mut sum, mut visible) = (0u64, 0u64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = [
            p[0].abs_diff(q[0]),
            p[1].abs_diff(q[1]),
            p[2].abs_diff(q[2]),
        ];
        sum += d.iter().map(|&x| u64::from(x)).sum::<u64>();
        if d.iter().any(|&x| x > 64) {
            visible += 1;
        }
    }
    let n = u64::from(a.width() * a.height());
    (
        sum as f64 / (3 * n) as f64 / 255.0,
        visible as f64 / n as f64,
    )
}

/// Ink (darkness, 0–255 a pixel) inside a text's box grown by 3 pixels.
fn ink(img: &image::RgbImage, b: &tracer::draw::TextBox) -> f64 {
    let (x0, y0) = ((b.x0 - 3.0).max(0.0) as u32, (b.y0 - 3.0).max(0.0) as u32);
    let x1 = ((b.x1 + 3.0) as u32).min(img.width());
    let y1 = ((b.y1 + 3.0) as u32).min(img.height());
    let mut total = 0.0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = img.get_pixel(x, y);
            total += f64::from(255 - p[0].min(p[1]).min(p[2]));
        }
    }
    total
}

/// Each label's ink in the SVG rendered back, over its ink in the PNG, stays in this
/// range: measured 0.92–1.02 over the ten diagrams here. With its last label removed
/// from the SVG, that label's box keeps 0.00–0.79 of its ink (0.79: slab2d's, whose box
/// also holds a thick interval bar).
const INK_RANGE: (f64, f64) = (0.85, 1.15);

/// DejaVu Sans, the font the diagrams are drawn with.
fn dejavu_font_bytes() -> &'static [u8] {
    dejavu::sans::regular()
}

/// `--pixel-at corner` is the lecture's literal `s = L + u·i·W/X + v·j·H/Y`: on the tiny
/// scene pixel (2, 1) goes through (−2/3, −2/3, 4) (`L = (−4/3, −1, 4)`, pitch 1/3), not
/// the centre's (−0.5, −0.5, 4); the trace says which convention it used; and the
/// packet kernel still renders bit for bit what the teaching loop renders.
#[test]
fn pixel_at_corner_is_the_lecture_formula() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = repo("scenes/tiny.toml");
    let tiny = tiny.to_str().unwrap();
    let trace = |at: &str| {
        pixel_json(
            dir.path(),
            &[
                "--scene",
                tiny,
                "--stage",
                "rays",
                "--pixel",
                "2,1",
                "--precision",
                "f64",
                "--pixel-at",
                at,
            ],
        )
    };
    let corner = trace("corner");
    assert_eq!(corner["pixel_at"], "corner");
    let s: Vec<f64> = corner["ray"]["s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in s.iter().zip([-2.0 / 3.0, -2.0 / 3.0, 4.0]) {
        assert!((got - want).abs() < 1e-15, "{s:?}");
    }
    let center = trace("center");
    assert_eq!(center["pixel_at"], "center");
    let s = &center["ray"]["s"];
    for (k, want) in [-0.5, -0.5, 4.0].into_iter().enumerate() {
        assert!((s[k].as_f64().unwrap() - want).abs() < 1e-15, "{s}");
    }
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            tiny,
            "--stage",
            "rays",
            "--pixel",
            "2,1",
            "--pixel-at",
            "corner",
        ],
    );
    assert!(
        stdout(&o).contains("s = L + u·i·W/X + v·j·H/Y"),
        "{}",
        stdout(&o)
    );

    for kernel in ["scalar", "simd"] {
        let o = tracer(
            dir.path(),
            &[
                "--stage",
                "render",
                "--pixel-at",
                "corner",
                "--kernel",
                kernel,
                "--out",
                kernel,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let png = |k: &str| std::fs::read(dir.path().join(k).join("render.png")).unwrap();
    assert_eq!(
        png("scalar"),
        png("simd"),
        "kernels agree at the corner too"
    );
    let o = tracer(dir.path(), &["--stage", "render", "--out", "centre"]);
    assert!(o.status.success());
    assert_ne!(
        png("centre"),
        png("simd"),
        "the corner shifts the image by half a pixel"
    );
}

/// `--png-encoding`: linear 0.85 is 237 through the sRGB curve (the default) and 217 as
/// `round(255 · 0.85)` with `linear`, what a student's `colour × 255` writes.
#[test]
fn png_encoding_srgb_or_linear() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("grey.toml"),
        "background = [0.85, 0.85, 0.85]\n[camera]\nresolution = [4, 3]\n",
    )
    .unwrap();
    for (encoding, want) in [("srgb", 237u8), ("linear", 217)] {
        let o = tracer(
            dir.path(),
            &[
                "--scene",
                "grey.toml",
                "--stage",
                "render",
                "--png-encoding",
                encoding,
                "--out",
                encoding,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let img = image::open(dir.path().join(encoding).join("render.png"))
            .unwrap()
            .to_rgb8();
        assert!(img.pixels().all(|p| p.0 == [want; 3]), "{encoding}");
    }
}

/// A colour above 1 is legal (HDR) but warned about, with its file, line and column;
/// one written as 0–255 is named as such; the run still succeeds; many are counted,
/// not all printed.
#[test]
fn colours_above_one_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = String::from(
        "[camera]\nresolution = [4, 3]\n\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [200, 100, 50]\n",
    );
    scene += "\n[[sphere]]\ncenter = [2, 0, 0]\nradius = 1\ncolor = [1.5, 0.5, 0.2]\n";
    std::fs::write(dir.path().join("c.toml"), &scene).unwrap();
    let o = tracer(dir.path(), &["--scene", "c.toml", "--stage", "render"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("warning: c.toml:7:9: sphere[0].color = [200, 100, 50]"),
        "{err}"
    );
    assert!(
        err.contains("looks like 0–255: divided by 255 it is [0.784, 0.392, 0.196]"),
        "{err}"
    );
    assert!(
        err.contains("warning: c.toml:12:9: sphere[1].color = [1.5, 0.5, 0.2]"),
        "{err}"
    );
    assert_eq!(
        err.matches("looks like 0–255").count(),
        1,
        "1.5 is not 0–255: {err}"
    );

    let mut many = String::from("[camera]\nresolution = [4, 3]\n");
    for k in 0..40 {
        many += &format!("[[sphere]]\ncenter = [{k}, 0, 0]\nradius = 0.4\ncolor = [2, 2, 2]\n");
    }
    std::fs::write(dir.path().join("many.toml"), many).unwrap();
    let o = tracer(dir.path(), &["--scene", "many.toml", "--stage", "camera"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(
        err.matches("warning: many.toml:").count(),
        6,
        "5 and the count: {err}"
    );
    assert!(
        !err.contains("looks like 0–255"),
        "[2, 2, 2] may be HDR: {err}"
    );
    assert!(
        err.contains("warning: many.toml: 35 more colours above 1"),
        "{err}"
    );
}

/// `--pixels all` writes one JSON object a line, every pixel once (`j = 0` first, `i`
/// fastest), each exactly the object `--pixel I,J --json` prints; without --out it goes
/// to stdout and writes no file at all.
#[test]
fn pixels_all_is_every_pixel_trace_as_json_lines() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = repo("scenes/tiny.toml");
    let tiny = tiny.to_str().unwrap();
    let o = tracer(dir.path(), &["--scene", tiny, "--pixels", "all"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 48);
    assert_eq!(lines[0]["pixel"], serde_json::json!([0, 0]));
    assert_eq!(lines[1]["pixel"], serde_json::json!([1, 0]));
    assert_eq!(lines[8]["pixel"], serde_json::json!([0, 1]));
    let one = pixel_json(dir.path(), &["--scene", tiny, "--pixel", "3,2"]);
    assert_eq!(
        lines[2 * 8 + 3],
        one,
        "the same keys and values as --pixel --json"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the --pixel run's out/ is there: --pixels to stdout writes no file"
    );

    let o = tracer(
        dir.path(),
        &["--scene", tiny, "--pixels", "all", "--out", "d"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<_> = std::fs::read_dir(dir.path().join("d"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(
        names,
        ["pixels.jsonl"],
        "no diagrams unless --stage is given"
    );
    let written = std::fs::read_to_string(dir.path().join("d/pixels.jsonl")).unwrap();
    assert_eq!(
        written,
        stdout(&tracer(dir.path(), &["--scene", tiny, "--pixels", "all"]))
    );

    let o = tracer(
        dir.path(),
        &[
            "--scene", tiny, "--pixels", "all", "--stage", "sphere", "--out", "s",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        dir.path().join("s/sphere.cases.png").exists(),
        "--stage asks for the files too"
    );
    let first: serde_json::Value = serde_json::from_str(
        std::fs::read_to_string(dir.path().join("s/pixels.jsonl"))
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    assert!(
        first["render"].is_null(),
        "a sphere-stage trace has no render block"
    );
}

/// `--pixels FILE` traces the pixels listed (`I,J` lines, comments, or JSON objects
/// with a "pixel" key such as a student's own traces), in the file's order; a bad line
/// is exit 2 naming the file, line and column.
#[test]
fn pixels_from_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = repo("scenes/tiny.toml");
    let tiny = tiny.to_str().unwrap();
    std::fs::write(
        dir.path().join("list.txt"),
        "# pixels to grade\n3,2\n  0, 5   # top left\n{\"pixel\": [7, 0], \"ray\": {}}\n\n",
    )
    .unwrap();
    let o = tracer(dir.path(), &["--scene", tiny, "--pixels", "list.txt"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pixels: Vec<serde_json::Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["pixel"].clone())
        .collect();
    assert_eq!(
        pixels,
        [
            serde_json::json!([3, 2]),
            serde_json::json!([0, 5]),
            serde_json::json!([7, 0])
        ]
    );

    for (text, want) in [
        ("3,2\n4;1\n", "list.txt:2:1: expected I,J or a JSON object"),
        (
            "3,2\n\n  9,0\n",
            "list.txt:3:3: pixel (9, 0) is outside the 8 × 6 image",
        ),
        (
            "{\"pix\": [1, 1]}\n",
            "list.txt:1:1: a JSON value in a pixel list needs a \"pixel\": [I, J] key",
        ),
        (
            "-1,2\n",
            "list.txt:1:1: expected I,J (two whole numbers ≥ 0)",
        ),
    ] {
        std::fs::write(dir.path().join("list.txt"), text).unwrap();
        let o = tracer(dir.path(), &["--scene", tiny, "--pixels", "list.txt"]);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("error: {want}")),
            "{text:?}: {}",
            stderr(&o)
        );
        assert!(stdout(&o).is_empty());
    }
    let o = tracer(dir.path(), &["--scene", tiny, "--pixels", "missing.txt"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing.txt"), "{}", stderr(&o));
    // Too much work is refused before any, with the numbers.
    let o = tracer(dir.path(), &["--pixels", "all", "--size", "8192x4096"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("over the limit of 67108864"),
        "{}",
        stderr(&o)
    );
    let o = tracer(dir.path(), &["--pixels", "all", "--pixel", "1,1"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `--pixel` is repeatable: text traces one after another, JSON one object a line.
#[test]
fn pixel_is_repeatable() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = repo("scenes/tiny.toml");
    let tiny = tiny.to_str().unwrap();
    let args = [
        "--scene", tiny, "--stage", "render", "--pixel", "3,2", "--pixel", "5,2",
    ];
    let o = tracer(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("pixel (i, j) = (3, 2)") && text.contains("pixel (i, j) = (5, 2)"));
    let mut json = args.to_vec();
    json.push("--json");
    let o = tracer(dir.path(), &json);
    let lines: Vec<serde_json::Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[1]["pixel"], serde_json::json!([5, 2]));
    assert_eq!(lines[1]["hit"]["kind"], "box");
}

/// `tracer --pixels all | head -c 100`: the reader closes the pipe; the run ends
/// quietly (exit 0) and says so instead of counting traces it could not write.
#[test]
fn pixels_to_a_closed_pipe_end_quietly() {
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["--pixels", "all"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut head = [0u8; 100];
    child.stdout.take().unwrap().read_exact(&mut head).unwrap();
    // The pipe's read end is closed here, as `head` closes it.
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(head.starts_with(b"{\"pixel\":[0,0]"));
    assert!(
        stderr(&o).contains("307200 traces asked; stdout was closed by its reader before the end"),
        "{}",
        stderr(&o)
    );
}

/// `--help` speaks to users: no internal code item (`[`Isa::fastest`]`, `a::b`) in the
/// help of any command, the numbers it quotes are the code's, and `report --help` says
/// its scene may be `.iv`.
#[test]
fn help_names_no_code_items() {
    let dir = tempfile::tempdir().unwrap();
    for command in [
        vec!["--help"],
        vec!["report", "--help"],
        vec!["compare", "--help"],
        vec!["grade", "--help"],
        vec!["figures", "--help"],
        vec!["rt", "--help"],
    ] {
        let o = tracer(dir.path(), &command);
        assert!(o.status.success(), "{command:?}");
        let text = stdout(&o);
        for bad in ["[`", "::", "`]"] {
            assert!(!text.contains(bad), "{command:?} shows {bad:?}:\n{text}");
        }
    }
    let help = stdout(&tracer(dir.path(), &["--help"]));
    assert!(
        help.contains(&format!(
            "A BVH from {} objects on",
            tracer::stages::render::bvh::AUTO_THRESHOLD
        )),
        "{help}"
    );
    let report = stdout(&tracer(dir.path(), &["report", "--help"]));
    assert!(report.contains("Open Inventor .iv"), "{report}");
    // A slip for `all` is named as one, not as a missing file.
    let o = tracer(dir.path(), &["--pixels", "al"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean `all`"), "{}", stderr(&o));
}

/// `tracer figures` checks `--out` up front, as a run does (exit 2, not 1), and removes
/// the scratch directory a killed `figures` left (its lock free, its process gone),
/// never one whose owner still runs.
#[test]
fn figures_checks_its_out_and_cleans_killed_scratch() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("file"), "not a directory").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["figures", "--out", d.join("file").to_str().unwrap()])
        .current_dir(repo(""))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("exists and is not a directory"),
        "{}",
        stderr(&o)
    );
    // A killed run's scratch (a PID no process has) and a live one's (this test's own
    // PID, its lock held).
    let tmp = d.join("tmp");
    let stale = tmp.join(".tracer-999999999-AbC123");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join(".lock"), "").unwrap();
    std::fs::write(stale.join("0-camera.png"), "half a figure").unwrap();
    let live = tmp.join(format!(".tracer-{}-XyZ789", std::process::id()));
    std::fs::create_dir_all(&live).unwrap();
    let held = std::fs::File::create(live.join(".lock")).unwrap();
    held.lock().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["figures", "--check"])
        .current_dir(repo(""))
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale.exists(), "the killed run's scratch is still there");
    assert!(live.exists(), "a live run's scratch was removed");
    drop(held);
}
