//! Structure tests of the diagrams, read from the SVG the tracer writes (`--figures
//! svg`), over a set of scenes chosen to break layouts: every label lies inside its
//! canvas, and no two labels overlap.
//!
//! A label's box is the one `tracer::draw::TextBox::of` gives — the font's full
//! ascender-to-descender height over the advance widths — so two labels whose boxes do
//! not overlap have glyphs that cannot touch.

mod common;

use common::svg::{texts, view_size};
use common::tracer;

/// The layout faults of one SVG: labels off the canvas, pairs of overlapping labels.
fn faults(name: &str, svg: &str) -> Vec<String> {
    let ((w, h), texts) = (view_size(svg), texts(svg));
    let mut out = Vec::new();
    for t in &texts {
        if !t.at.inside(w, h, 0.0) {
            out.push(format!(
                "{name}: {:?} crosses the edge of {w} × {h}: {:?}",
                t.text, t.at
            ));
        }
    }
    for (i, a) in texts.iter().enumerate() {
        for b in &texts[i + 1..] {
            if a.at.overlaps(&b.at, 0.0) {
                out.push(format!("{name}: {:?} overlaps {:?}", a.text, b.text));
            }
        }
    }
    out
}

/// The lecture quantities the camera figure must name, whatever the scene: e, COI, N,
/// the frustum, the image plane, C, L, u, v, n and V_up (or, where V_up lies along v,
/// the one arrow called out as both).
fn missing_camera_labels(what: &str, svg: &str) -> Vec<String> {
    let texts = texts(svg);
    let has = |want: &str| texts.iter().any(|t| t.text == want);
    let mut wanted = vec![
        "e (eye)",
        "COI",
        "N = e − COI",
        "frustum (edges through the image-plane corners)",
        "image plane (W × H)",
        "C",
        "L",
        "u",
        "e",
    ];
    // V_up is its own arrow, or called out on the arrow it lies along.
    let joined = |w: &str| has(&format!("{w} = V_up here")) || has(&format!("{w} ≈ V_up here"));
    match (joined("v"), joined("n")) {
        (true, false) => wanted.push("n"),
        (false, true) => wanted.push("v"),
        _ => wanted.extend(["v", "n", "V_up"]),
    }
    wanted
        .into_iter()
        .filter(|w| !has(w))
        .map(|w| format!("{what}: camera.frustum.svg does not name {w:?}"))
        .collect()
}

/// The frame arrows of the camera figure's detail (the 2.4-wide shafts in u, v, n and
/// V_up's colours): each drawn at least a third of its length. `camera.json` says the
/// view's drawn length of each; the SVG's arrows must agree with it (one length a
/// pixel for all of them) and none may be under a third.
fn short_frame_arrows(what: &str, svg: &str, json: &str) -> Vec<String> {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    let drawn = &v["figure_view"]["drawn_length"];
    let colours = [
        ("u", tracer::draw::palette::U),
        ("v", tracer::draw::palette::V),
        ("n", tracer::draw::palette::N),
        ("V_up", tracer::draw::palette::UP),
    ];
    let mut out = Vec::new();
    let mut per_unit = Vec::new();
    for (name, [r, g, b]) in colours {
        let ratio = drawn[name].as_f64().unwrap();
        if ratio < 1.0 / 3.0 {
            out.push(format!(
                "{what}: the {name} arrow is drawn {ratio:.2} of its length"
            ));
        }
        let stroke = format!("stroke=\"rgb({r},{g},{b})\" stroke-width=\"2.40\"");
        let Some(line) = svg
            .lines()
            .find(|l| l.starts_with("<polyline") && l.contains(&stroke))
        else {
            continue; // V_up drawn as one arrow with v or n
        };
        let points: Vec<f32> = line
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split([' ', ','])
            .map(|x| x.parse().unwrap())
            .collect();
        let shaft = (points[2] - points[0]).hypot(points[3] - points[1]);
        // Canvas::arrow: a head of 8 + 2.5·width (at most 0.6 of the arrow) past the shaft.
        let length = if shaft >= 14.0 * (1.0 / 0.6 - 1.0) {
            shaft + 14.0
        } else {
            shaft / 0.4
        };
        per_unit.push((name, f64::from(length) / ratio));
    }
    if let (Some(lo), Some(hi)) = (
        per_unit.iter().map(|p| p.1).reduce(f64::min),
        per_unit.iter().map(|p| p.1).reduce(f64::max),
    ) && hi > lo * 1.03
    {
        out.push(format!(
            "{what}: the arrows drawn are not the lengths camera.json gives: {per_unit:?}"
        ));
    }
    out
}

/// A scene of 50 objects in a loose cloud: 30 spheres and 20 boxes.
fn fifty_objects() -> String {
    let mut s = String::from(
        "[camera]\neye = [9, 6, 14]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 50\nresolution = [320, 240]\n",
    );
    for k in 0..30 {
        let (x, z) = ((k % 6) as f64 * 1.7 - 4.0, (k / 6) as f64 * 1.9 - 4.0);
        s += &format!(
            "[[sphere]]\ncenter = [{x}, {}, {z}]\nradius = 0.6\ncolor = [0.8, 0.3, 0.2]\n",
            (k % 3) as f64 * 0.5
        );
    }
    for k in 0..20 {
        let (x, z) = ((k % 5) as f64 * 2.1 - 4.5, (k / 5) as f64 * 2.3 - 3.5);
        s += &format!(
            "[[box]]\nmin = [{x}, -1.5, {z}]\nmax = [{}, -0.8, {}]\ncolor = [0.2, 0.6, 0.3]\n",
            x + 0.8,
            z + 0.8
        );
    }
    s
}

/// Every diagram of every stage, on the scenes and sizes where layouts break, has its
/// labels inside the canvas and apart; and every camera figure names every lecture
/// quantity.
#[test]
fn no_label_crosses_the_edge_or_another_label() {
    let dir = tempfile::tempdir().unwrap();
    let default = std::fs::read_to_string(common::repo("scenes/default.toml")).unwrap();
    std::fs::write(
        dir.path().join("narrow.toml"),
        default.replace("fov_y = 40", "fov_y = 0.5"),
    )
    .unwrap();
    std::fs::write(dir.path().join("fifty.toml"), fifty_objects()).unwrap();
    std::fs::write(
        dir.path().join("down.toml"),
        "[camera]\neye = [0, 10, 0]\ncoi = [0, 0, 0]\nup = [0.0011, 1, 0]\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("tinyfov.toml"),
        "[camera]\neye = [0, 0, 1e6]\ncoi = [0, 0, 0]\nfov_y = 0.001\ndistance = 1e-6\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1000\n",
    )
    .unwrap();
    let deep = dir.path().join(
        "a-rather-long-directory-name-for-a-course/and-another-one-below-it-for-the-assignment",
    );
    std::fs::create_dir_all(&deep).unwrap();
    let w64 = "W".repeat(64);
    std::fs::write(
        deep.join("long_labels.toml"),
        format!("[slab2d]\nrect = {{ min = [1, 1], max = [4, 3] }}\n[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 0.8]\nlabel = \"{w64}\"\n[[slab2d.ray]]\norigin = [0, 2]\ndir = [1, 0]\nlabel = \"{w64}\"\n"),
    )
    .unwrap();
    let scene = |name: &str| {
        common::repo(&format!("scenes/{name}.toml"))
            .display()
            .to_string()
    };
    let runs: Vec<(String, Vec<String>)> = vec![
        ("default".into(), vec![]),
        (
            "default, --pixel 320,240".into(),
            vec!["--pixel".into(), "320,240".into()],
        ),
        (
            "tiny (eye on the z axis)".into(),
            vec!["--scene".into(), scene("tiny")],
        ),
        (
            "tiny, --pixel 3,2 (the book's worked example)".into(),
            vec![
                "--scene".into(),
                scene("tiny"),
                "--pixel".into(),
                "3,2".into(),
            ],
        ),
        (
            "tiny, --pixel 2,1".into(),
            vec![
                "--scene".into(),
                scene("tiny"),
                "--pixel".into(),
                "2,1".into(),
            ],
        ),
        (
            "far_sphere".into(),
            vec!["--scene".into(), scene("far_sphere")],
        ),
        (
            "huge_sphere".into(),
            vec!["--scene".into(), scene("huge_sphere")],
        ),
        ("far_eye".into(), vec!["--scene".into(), scene("far_eye")]),
        (
            "default_facing".into(),
            vec!["--scene".into(), scene("default_facing")],
        ),
        (
            "fov_y = 0.5".into(),
            vec!["--scene".into(), "narrow.toml".into()],
        ),
        ("1 × 1".into(), vec!["--size".into(), "1x1".into()]),
        ("16384 × 1".into(), vec!["--size".into(), "16384x1".into()]),
        (
            "50 objects".into(),
            vec!["--scene".into(), "fifty.toml".into()],
        ),
        ("V_up near n (looking down)".into(), vec!["--scene".into(), "down.toml".into()]),
        ("far eye, fov 0.001°, d = 1e-6".into(), vec!["--scene".into(), "tinyfov.toml".into()]),
        (
            "long slab2d labels and a long scene path".into(),
            vec!["--scene".into(), "a-rather-long-directory-name-for-a-course/and-another-one-below-it-for-the-assignment/long_labels.toml".into()],
        ),
        (
            "slab2d, --ray2d 0,0.5,1,-0.1".into(),
            vec![
                "--stage".into(),
                "slab2d".into(),
                "--ray2d".into(),
                "0,0.5,1,-0.1".into(),
            ],
        ),
    ];
    let mut all = Vec::new();
    let mut figures = 0;
    for (k, (what, args)) in runs.iter().enumerate() {
        let out = format!("out{k}");
        let mut argv: Vec<&str> = args.iter().map(String::as_str).collect();
        argv.extend(["--figures", "svg", "--out", &out]);
        let o = tracer(dir.path(), &argv);
        assert!(o.status.success(), "{what}: {}", common::stderr(&o));
        let mut names: Vec<_> = std::fs::read_dir(dir.path().join(&out))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "svg"))
            .collect();
        names.sort();
        assert!(!names.is_empty(), "{what}: no SVG written");
        for path in names {
            let svg = std::fs::read_to_string(&path).unwrap();
            if path.ends_with("camera.frustum.svg") {
                all.extend(missing_camera_labels(what, &svg));
                let json = std::fs::read_to_string(path.with_file_name("camera.json")).unwrap();
                all.extend(short_frame_arrows(what, &svg, &json));
            }
            let name = format!("{what}: {}", path.file_name().unwrap().to_string_lossy());
            all.extend(faults(&name, &svg));
            figures += 1;
        }
    }
    assert!(figures >= 70, "only {figures} figures checked");
    assert!(
        all.is_empty(),
        "{} layout faults:\n{}",
        all.len(),
        all.join("\n")
    );
}

/// The checker itself finds what it must: an overlap and a label off the edge.
#[test]
fn the_checker_sees_overlaps_and_edges() {
    // One element a line, as the tracer writes them.
    let svg = "<svg viewBox=\"0 0 100 50\">\n\
        <text x=\"10.00\" y=\"20.00\" font-size=\"12.00\">abc</text>\n\
        <text x=\"14.00\" y=\"24.00\" font-size=\"12.00\">def</text>\n\
        <text x=\"90.00\" y=\"45.00\" font-size=\"12.00\">edge</text>\n</svg>";
    let f = faults("t", svg);
    assert_eq!(f.len(), 2, "{f:?}");
    assert!(f[0].contains("\"edge\" crosses the edge"), "{f:?}");
    assert!(f[1].contains("\"abc\" overlaps \"def\""), "{f:?}");
}

/// The numbers a diagram prints are the stage functions' own, formatted by the one
/// label formatter: the camera panel's H, W, C and L from `ImagePlane::new`, the rays
/// grid's `s(2,1)` from `pixel_point`, and each slab2d panel's tnear and tfar from
/// `slabs_lecture`. A figure that computed its own copy would drift from these.
#[test]
fn figure_numbers_come_from_the_stage_functions() {
    use tracer::draw::{fmt_num, fmt_t, fmt_vec};
    use tracer::stages::{camera, rays, slab2d};
    let dir = tempfile::tempdir().unwrap();
    let tiny = common::repo("scenes/tiny.toml");
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            tiny.to_str().unwrap(),
            "--pixel",
            "2,1",
            "--figures",
            "svg",
            "--out",
            "o",
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let read = |name: &str| {
        let svg = std::fs::read_to_string(dir.path().join("o").join(name)).unwrap();
        texts(&svg).into_iter().map(|t| t.text).collect::<Vec<_>>()
    };
    let has = |texts: &[String], want: &str| {
        assert!(
            texts.iter().any(|t| t == want),
            "no text {want:?} among {texts:?}"
        )
    };

    let scene = tracer::scene::Scene::load(Some(&tiny)).unwrap();
    let c = &scene.camera;
    let frame = camera::camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = camera::ImagePlane::<f64>::new(c, &frame);
    let cam = read("camera.frustum.svg");
    has(&cam, &format!("H = 2·d·tan(θv/2) = {}", fmt_num(plane.H)));
    has(&cam, &format!("   = {}", fmt_vec(plane.C)));
    has(&cam, &format!("   = {}", fmt_vec(plane.L)));
    has(&cam, "v = V_up here");

    let grid = read("rays.grid.svg");
    has(
        &grid,
        &format!("s(2,1) = {}", fmt_vec(rays::pixel_point(&plane, 2, 1))),
    );

    let panels = read("slab2d.intervals.svg");
    let rect = slab2d::teaching_rect();
    for (ray, _) in slab2d::teaching_rays() {
        let s = slab2d::slabs_lecture(ray.origin, ray.dir, rect.min, rect.max);
        has(
            &panels,
            &format!("tnear = {}   tfar = {}", fmt_t(s.tnear), fmt_t(s.tfar)),
        );
    }
}

/// The heat map of `tracer compare --heatmap` at the handouts' sizes (8 × 6 and
/// 160 × 120), with one differing value and with many: no label off the canvas or on
/// another, and the colour bar reads the right way round — its largest tick at the top,
/// and the largest difference in the bar's top colour.
#[test]
fn the_heat_map_key_is_readable_at_the_handouts_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut problems = Vec::new();
    for (scene, size) in [
        ("scenes/tiny.toml", "8x6"),
        ("scenes/assignments/a6_render.toml", "160x120"),
    ] {
        let scene = common::repo(scene);
        let scene = scene.to_str().unwrap();
        for (out, encoding) in [("lin", "linear"), ("srgb", "srgb")] {
            let o = tracer(
                d,
                &[
                    "--scene",
                    scene,
                    "--size",
                    size,
                    "--stage",
                    "render",
                    "--png-encoding",
                    encoding,
                    "--out",
                    out,
                ],
            );
            assert!(o.status.success());
        }
        // One pixel off (a single value), and every pixel off by several values.
        let mut img = image::open(d.join("lin/render.png")).unwrap().to_rgb8();
        img.put_pixel(1, 1, image::Rgb([255, 0, 255]));
        img.save(d.join("one.png")).unwrap();
        for (test, what) in [("one.png", "one"), ("srgb/render.png", "many")] {
            let name = format!("{size} {what}");
            let o = tracer(
                d,
                &["compare", "lin/render.png", test, "--heatmap", "h.svg"],
            );
            assert_eq!(o.status.code(), Some(1), "{name}");
            let svg = std::fs::read_to_string(d.join("h.svg")).unwrap();
            problems.extend(faults(&name, &svg));
            // The bar's ticks are numbers beside the bar: the largest is the highest.
            let ticks: Vec<(f32, f64)> = texts(&svg)
                .iter()
                .filter_map(|t| Some((t.at.y0, t.text.parse::<f64>().ok()?)))
                .collect();
            assert!(ticks.len() >= 2, "{name}: ticks {:?}", ticks);
            let top = ticks.iter().min_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
            let largest = ticks.iter().map(|t| t.1).fold(f64::MIN, f64::max);
            assert_eq!(
                top.1, largest,
                "{name}: the top tick is not the largest: {ticks:?}"
            );
            assert!(svg.contains("worst: (i, j) = ("), "{name}");
            if what == "one" {
                // The one pixel that differs is drawn in the bar's top colour (viridis 1).
                let o = tracer(
                    d,
                    &["compare", "lin/render.png", test, "--heatmap", "h.png"],
                );
                assert_eq!(o.status.code(), Some(1));
                let map = image::open(d.join("h.png")).unwrap().to_rgb8();
                let (w, h) = (img.width(), img.height());
                let k = (480 / w.max(h)).clamp(1, 64);
                let at = map.get_pixel(k + k / 2, 44 + k + k / 2);
                assert_eq!(at.0, tracer::output::colormap::viridis(1.0), "{name}");
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The report's plot: no label of any panel on another, or off its canvas.
#[test]
fn the_report_plot_labels_never_overlap() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["report", "--quick", "--out", "r"]);
    assert!(o.status.success());
    let svg = std::fs::read_to_string(dir.path().join("r/report.speed_error.svg")).unwrap();
    let problems = faults("report.speed_error.svg", &svg);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The arrow check finds what it must: an arrow drawn under a third of its length, and
/// a drawing that does not match the lengths camera.json gives.
#[test]
fn the_arrow_check_sees_short_and_mismatched_arrows() {
    let u = tracer::draw::palette::U;
    let v = tracer::draw::palette::V;
    let svg = format!(
        "<polyline points=\"100.00,100.00 136.00,100.00\" fill=\"none\" stroke=\"rgb({},{},{})\" stroke-width=\"2.40\"/>\n\
         <polyline points=\"100.00,100.00 100.00,64.00\" fill=\"none\" stroke=\"rgb({},{},{})\" stroke-width=\"2.40\"/>\n",
        u[0], u[1], u[2], v[0], v[1], v[2]
    );
    let json = |du: f64, dv: f64| {
        format!(
            "{{\"figure_view\": {{\"drawn_length\": {{\"u\": {du}, \"v\": {dv}, \"n\": 0.9, \"V_up\": 0.9}}}}}}"
        )
    };
    assert!(short_frame_arrows("ok", &svg, &json(0.8, 0.8)).is_empty());
    assert_eq!(short_frame_arrows("short", &svg, &json(0.2, 0.2)).len(), 2);
    assert_eq!(
        short_frame_arrows("mismatch", &svg, &json(0.8, 0.4)).len(),
        1
    );
}
