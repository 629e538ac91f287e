//! `tracer compare`: images and traces graded against the tracer's own outputs, the way
//! an instructor would — identical files give exactly zero, one changed pixel is caught,
//! a one-pixel shift is caught and forgiven by `--neighbourhood 3`, a wrong quantity is
//! named with its formula, bad input is exit 2.

mod common;

use std::path::Path;

use common::{repo, stderr, stdout, tracer};

/// Render the tiny or default scene into `dir/name`.
fn render(dir: &Path, name: &str, args: &[&str]) {
    let mut all = vec!["--stage", "render", "--out", name];
    all.extend_from_slice(args);
    let o = tracer(dir, &all);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn compare(dir: &Path, args: &[&str]) -> std::process::Output {
    let mut all = vec!["compare"];
    all.extend_from_slice(args);
    tracer(dir, &all)
}

/// PPM P6 (binary) and P3 (ASCII) of an 8-bit image.
fn write_ppm(img: &image::RgbImage, p6: &Path, p3: &Path) {
    let (w, h) = img.dimensions();
    let mut bin = format!("P6\n# a comment\n{w} {h}\n255\n").into_bytes();
    bin.extend_from_slice(img.as_raw());
    std::fs::write(p6, bin).unwrap();
    let mut text = format!("P3\n{w} {h}\n255\n");
    for p in img.pixels() {
        text += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    std::fs::write(p3, text).unwrap();
}

#[test]
fn identical_images_give_exactly_zero_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), "a", &[]);
    let png = dir.path().join("a/render.png");
    let o = compare(dir.path(), &["a/render.png", "a/render.png", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["mean_abs"], 0.0);
    assert_eq!(v["rmse"], 0.0);
    assert_eq!(v["max"], 0.0);
    assert_eq!(v["over"], 0);
    assert_eq!(v["pass"], true);
    // The same pixels as PPM, binary and ASCII, are the same image.
    let img = image::open(&png).unwrap().to_rgb8();
    write_ppm(&img, &dir.path().join("a.ppm"), &dir.path().join("a3.ppm"));
    for ppm in ["a.ppm", "a3.ppm"] {
        let o = compare(dir.path(), &["a/render.png", ppm]);
        assert_eq!(o.status.code(), Some(0), "{ppm}: {}", stdout(&o));
        assert!(stdout(&o).contains("mean |Δ| 0.000000"), "{}", stdout(&o));
    }
    // EXR channels: Z against itself.
    let o = compare(
        dir.path(),
        &["a/render.exr", "a/render.exr", "--channel", "Z", "--json"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(
        (v["max"].as_f64(), v["channels"][0].as_str()),
        (Some(0.0), Some("Z"))
    );
}

#[test]
fn one_changed_pixel_is_caught_and_a_shift_forgiven_by_the_neighbourhood() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), "a", &[]);
    let img = image::open(dir.path().join("a/render.png"))
        .unwrap()
        .to_rgb8();
    let mut one = img.clone();
    let p = one.get_pixel_mut(100, 200);
    p.0[1] = p.0[1].wrapping_add(50);
    one.save(dir.path().join("one.png")).unwrap();
    let o = compare(dir.path(), &["a/render.png", "one.png"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("1 of 307200 pixels"), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("BEYOND the tolerance"),
        "{}",
        stdout(&o)
    );
    // A single changed pixel is not a shift: the neighbourhood finds no match for it
    // unless a neighbour has its colour.
    let o = compare(
        dir.path(),
        &["a/render.png", "one.png", "--max-share", "0.001"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));

    // The whole image one pixel to the right.
    let shifted = image::RgbImage::from_fn(img.width(), img.height(), |x, y| {
        *img.get_pixel(x.saturating_sub(1), y)
    });
    shifted.save(dir.path().join("shifted.png")).unwrap();
    let o = compare(dir.path(), &["a/render.png", "shifted.png"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a shift is caught: {}",
        stdout(&o)
    );
    let o = compare(
        dir.path(),
        &["a/render.png", "shifted.png", "--neighbourhood", "3"],
    );
    assert_eq!(o.status.code(), Some(0), "and forgiven: {}", stdout(&o));

    // The heat map is a PNG with the difference.
    let o = compare(
        dir.path(),
        &["a/render.png", "one.png", "--heatmap", "diff.png"],
    );
    assert_eq!(o.status.code(), Some(1));
    let heat = image::open(dir.path().join("diff.png")).unwrap().to_rgb8();
    assert!(heat.width() > 640 && heat.height() > 480);
}

#[test]
fn a_linear_png_against_the_srgb_reference_fails_by_a_measured_amount() {
    // What happens to a student who writes colour × 255: every coloured pixel is off.
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), "srgb", &[]);
    render(dir.path(), "linear", &["--png-encoding", "linear"]);
    let o = compare(
        dir.path(),
        &["srgb/render.png", "linear/render.png", "--json"],
    );
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert!(v["share_over"].as_f64().unwrap() > 0.9, "{v}");
    assert!(v["mean_abs"].as_f64().unwrap() > 0.05, "{v}");
}

#[test]
fn bad_input_is_exit_2_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), "a", &[]);
    render(dir.path(), "small", &["--size", "320x240"]);
    std::fs::write(dir.path().join("junk.png"), b"not an image").unwrap();
    std::fs::write(dir.path().join("short.ppm"), b"P6\n4 4\n255\n\x00\x01").unwrap();
    std::fs::write(
        dir.path().join("extra.ppm"),
        b"P6\n2 1\n255\n\x01\x02\x03\x04\x05\x06garbage",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("over.ppm"),
        b"P6\n2 1\n100\n\xff\x02\x03\x04\x05\x06",
    )
    .unwrap();
    for (args, want) in [
        (
            vec!["a/render.png", "small/render.png"],
            "the images differ in size: the reference is 640 × 480, the test 320 × 240",
        ),
        (
            vec!["a/render.png", "missing.png"],
            "cannot read file to compare missing.png",
        ),
        (
            vec!["a/render.png", "junk.png"],
            "junk.png: neither an image",
        ),
        (
            vec!["a/render.exr", "a/render.exr", "--channel", "Q"],
            "no channel \"Q\"; it has",
        ),
        (
            vec!["a/render.png", "short.ppm"],
            "the P6 data is 2 bytes, 48 expected",
        ),
        (vec!["a/render.png", "a/render.json"], "is an image and"),
        (
            vec!["extra.ppm", "extra.ppm"],
            "7 bytes after the P6 pixel data of 2 × 1",
        ),
        (
            vec!["over.ppm", "over.ppm"],
            "a P6 sample 255 over maxval 100",
        ),
        (
            vec!["a/render.png", "a/render.png", "--heatmap", "a/render.png"],
            "is one of the input files",
        ),
        (
            vec!["a/render.png", "a/render.png", "--heatmap", "nodir/h.png"],
            "its directory does not exist",
        ),
        (
            vec!["a/render.png", "a/render.png", "--heatmap", "a"],
            "exists and is not a regular file",
        ),
        (
            vec!["a/render.png", "a/render.png", "--neighbourhood", "2"],
            "must be odd",
        ),
        (
            vec!["a/render.png", "a/render.png", "--tolerance", "nan"],
            "must be a finite number",
        ),
    ] {
        let o = compare(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).is_empty());
    }
}

/// The trace of every pixel of the tiny scene, as the reference.
fn reference(dir: &Path, args: &[&str]) -> String {
    let tiny = repo("scenes/tiny.toml");
    let mut all = vec!["--scene", tiny.to_str().unwrap(), "--pixels", "all"];
    all.extend_from_slice(args);
    let o = tracer(dir, &all);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

#[test]
fn traces_name_the_first_wrong_quantity_in_lecture_order() {
    let dir = tempfile::tempdir().unwrap();
    let refs = reference(dir.path(), &["--precision", "f64"]);
    std::fs::write(dir.path().join("ref.jsonl"), &refs).unwrap();
    // The reference passes its own grading.
    let o = compare(dir.path(), &["ref.jsonl", "ref.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("48 of 48 pixels right"),
        "{}",
        stdout(&o)
    );
    // The f32 traces agree with the f64 reference within the default tolerance.
    std::fs::write(dir.path().join("f32.jsonl"), reference(dir.path(), &[])).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "f32.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));

    // A student who swapped u and v: named at u, with the formula to check.
    let mut lines: Vec<serde_json::Value> = refs
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let k = 8 + 2; // pixel (2, 1)
    lines[k]["camera"]["u"] = serde_json::json!([0.0, 1.0, 0.0]);
    lines[k]["camera"]["v"] = serde_json::json!([1.0, 0.0, 0.0]);
    // Another pixel with a wrong discriminant only.
    let m = 2 * 8 + 3; // pixel (3, 2), which hits the sphere
    lines[m]["objects"][0]["disc"] = serde_json::json!(1.0);
    let student: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(dir.path().join("student.jsonl"), student).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "student.jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(out.contains("46 of 48 pixels right"), "{out}");
    assert!(
        out.contains(
            "pixel (2,1): camera.u differs: expected (1, 0, 0), got (0, 1, 0) — check u = U / |U|"
        ),
        "{out}"
    );
    assert!(
        out.contains("pixel (3,2): objects[0].disc differs"),
        "{out}"
    );
    assert!(out.contains("check disc = b² − 4ac'"), "{out}");
    let o = compare(dir.path(), &["ref.jsonl", "student.jsonl", "--json"]);
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["pass"], false);
    assert_eq!(v["differences"][0]["quantity"], "camera.u");
}

#[test]
fn a_partial_trace_is_graded_on_what_it_carries() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ref.jsonl"), reference(dir.path(), &[])).unwrap();
    // A student's rays assignment: only s, for every pixel.
    let refs = std::fs::read_to_string(dir.path().join("ref.jsonl")).unwrap();
    let only_s: String = refs
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            format!(
                "{}\n",
                serde_json::json!({"pixel": v["pixel"], "ray": {"s": v["ray"]["s"]}})
            )
        })
        .collect();
    std::fs::write(dir.path().join("mine.jsonl"), &only_s).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "mine.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(
        out.contains("48 of 48 pixels right (48 of 48 quantities"),
        "{out}"
    );
    assert!(
        out.contains("not graded (the submission never gives them): "),
        "{out}"
    );
    assert!(out.contains("camera.N"), "{out}");
    // Two pixels of 48 do not pass: the rest are missing (a pixel may be written 0.0).
    std::fs::write(
        dir.path().join("two.json"),
        "{\"pixel\": [2, 1], \"ray\": {\"s\": [-0.5, -0.5, 4.0]}}\n{\"pixel\": [0.0, 0], \"ray\": {\"s\": [-1.1666666, -0.8333333, 4]}}\n",
    )
    .unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "two.json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("46 reference pixels are not in the submission"),
        "{}",
        stdout(&o)
    );
    // A line that carries nothing graded does not count as agreeing; a hit where the
    // reference has none (pixel (0, 0) misses everything) is named.
    let mut lines: Vec<String> = only_s.lines().map(String::from).collect();
    lines[1] = "{\"pixel\": [1, 0]}".to_string();
    lines[0] = "{\"pixel\": [0, 0], \"hit\": {\"index\": 0, \"t\": 3}}".to_string();
    std::fs::write(dir.path().join("holes.jsonl"), lines.join("\n")).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "holes.jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(
        out.contains("pixel (0,0): hit differs: expected none (null), got an object"),
        "{out}"
    );
    assert!(
        out.contains("1 submitted pixels carry none of the reference's quantities: (1,0)"),
        "{out}"
    );
    // Objects are matched by their index, not their place in the list: pixel (5, 2)
    // hits the box, object 1, given alone.
    let r52: serde_json::Value = refs
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["pixel"] == serde_json::json!([5, 2]))
        .unwrap();
    let b = &r52["objects"][1];
    assert_eq!(b["index"], 1);
    let mut mine: Vec<String> = only_s.lines().map(String::from).collect();
    mine[2 * 8 + 5] = serde_json::json!({"pixel": [5, 2], "objects": [
        {"index": 1, "tnear": b["tnear"], "tfar": b["tfar"], "t": b["t"]}
    ]})
    .to_string();
    std::fs::write(dir.path().join("boxes.jsonl"), mine.join("\n")).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "boxes.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // A wrong s (the lecture's corner instead of the centre) is caught.
    std::fs::write(
        dir.path().join("corner.json"),
        "{\"pixel\": [2, 1], \"ray\": {\"s\": [-0.6666667, -0.6666667, 4]}}",
    )
    .unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "corner.json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("pixel (2,1): ray.s differs"),
        "{}",
        stdout(&o)
    );
    // Bad trace lines: exit 2 with the line and column.
    std::fs::write(
        dir.path().join("bad.jsonl"),
        "{\"pixel\": [0, 0]}\n{\"pixel\": [1, \n",
    )
    .unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "bad.jsonl"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("error: bad.jsonl:2:"), "{}", stderr(&o));
}

/// What an image comparison prints: the tolerance as written, the largest difference of
/// each channel, the worst pixel with both values; and how a comparison ends when its
/// output cannot be written.
#[test]
fn the_report_names_the_tolerance_the_channels_and_the_worst_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    render(
        d,
        "a",
        &["--scene", repo("scenes/tiny.toml").to_str().unwrap()],
    );
    let mut img = image::open(d.join("a/render.png")).unwrap().to_rgb8();
    let before = *img.get_pixel(3, 2);
    img.put_pixel(3, 2, image::Rgb([before[0], 0, before[2]]));
    write_ppm(&img, &d.join("b.ppm"), &d.join("b3.ppm"));
    let o = compare(d, &["a/render.png", "b.ppm", "--tolerance", "2/255"]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    assert!(
        out.contains("1 of 48 pixels (2.0833 %) over the tolerance 2/255"),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "max |Δ| per channel: R 0.000000   G {:.6}   B 0.000000",
            f64::from(before[1]) / 255.0
        )),
        "{out}"
    );
    // Column 3, row 2 from the top is (i, j) = (3, 3) of a 6-row image.
    assert!(
        out.contains(&format!(
            "worst pixel (i, j) = (3, 3) (column 3, row 2 from the top): expected ({}, {}, {}), got ({}, 0, {})",
            before[0], before[1], before[2], before[0], before[2]
        )),
        "{out}"
    );
    let o = compare(d, &["a/render.png", "b.ppm", "--json"]);
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["tolerance_text"], "1.5/255");
    assert_eq!(v["worst"]["pixel"], serde_json::json!([3, 3]));
    assert_eq!(v["score"], serde_json::json!({"right": 47, "total": 48}));
    // With --json, bad input is one JSON object too (and the message on stderr).
    let o = compare(d, &["a/render.png", "missing.ppm", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["exit"], 2);
    assert_eq!(v["pass"], false);
    assert!(v["error"].as_str().unwrap().contains("missing.ppm"), "{v}");
    assert!(stderr(&o).contains("missing.ppm"));
    // A closed pipe is not an error: the verdict stands (1 here, a pixel differs).
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["compare", "a/render.png", "b.ppm"])
        .current_dir(d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1));
    // A full disk is a file that could not be written: exit 1, said.
    if Path::new("/dev/full").exists() {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(["compare", "a/render.png", "a/render.png"])
            .current_dir(d)
            .stdout(std::fs::File::create("/dev/full").unwrap())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1));
        assert!(
            stderr(&o).contains("cannot write the comparison"),
            "{}",
            stderr(&o)
        );
    }
}

/// P3 is read exactly as strictly as P6, a header number longer than any size is an
/// error, and a JSON error is reported at one position, the file's.
#[test]
fn inputs_are_read_strictly_and_located_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, bytes, want) in [
        (
            "extra.ppm",
            &b"P3\n1 1\n255\n1 2 3 4\n"[..],
            "1 more word after the 3 samples",
        ),
        (
            "junk.ppm",
            b"P3\n1 1\n255\n1 2 3\nend\n",
            "1 more word after the 3 samples",
        ),
        (
            "long.ppm",
            b"P6\n00000000001 1\n255\n\x01\x02\x03",
            "the width at byte 3 has 11 digits",
        ),
        (
            "glued.ppm",
            b"P3\n1x1\n255\n1 2 3\n",
            "the width at byte 3 is not a whole number",
        ),
        (
            "sample.ppm",
            b"P3\n1 1\n255\n1 2 00000000003\n",
            "a bad P3 sample \"00000000003\"",
        ),
    ] {
        std::fs::write(d.join(name), bytes).unwrap();
        let o = compare(d, &[name, name]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{name}: {}", stderr(&o));
    }
    std::fs::write(d.join("ok.ppm"), b"P3\n1 1\n255\n1 2 3\n\n").unwrap();
    assert_eq!(compare(d, &["ok.ppm", "ok.ppm"]).status.code(), Some(0));
    // A JSON error: the file's line and column, once, and the line shown.
    std::fs::write(d.join("ref.jsonl"), reference(d, &[])).unwrap();
    std::fs::write(
        d.join("bad.jsonl"),
        "{\"pixel\": [0, 0]}\n  {\"pixel\": [1, 0] \"ray\": {}}\n",
    )
    .unwrap();
    let o = compare(d, &["ref.jsonl", "bad.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: bad.jsonl:2:20: not JSON: expected `,` or `}`\n"),
        "{err}"
    );
    assert!(!err.contains("column"), "{err}");
}

/// A pixel written `2.0` is the pixel 2 in every input that names pixels: --pixel,
/// a --pixels list of I,J lines, JSON lines, a JSON array, and a submission.
#[test]
fn a_pixel_written_with_a_zero_fraction_is_read_alike_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tiny = repo("scenes/tiny.toml");
    let tiny = tiny.to_str().unwrap();
    let pixels_of = |args: &[&str]| -> Vec<serde_json::Value> {
        let mut all = vec!["--scene", tiny];
        all.extend_from_slice(args);
        let o = tracer(d, &all);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        stdout(&o)
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["pixel"].clone())
            .collect()
    };
    let want = vec![serde_json::json!([2, 1])];
    assert_eq!(
        pixels_of(&["--pixel", "2.0,1", "--json", "--out", "o"]),
        want
    );
    for (name, text) in [
        ("lines.txt", "2.0,1\n"),
        ("lines.jsonl", "{\"pixel\": [2.0, 1]}\n"),
        ("array.json", "[{\"pixel\": [2.0, 1.0]}]"),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        assert_eq!(pixels_of(&["--pixels", name]), want, "{name}");
    }
    // A submission: (2.0, 1) grades as (2, 1); 2.5 is no pixel, anywhere.
    std::fs::write(d.join("ref.jsonl"), reference(d, &[])).unwrap();
    let refs = std::fs::read_to_string(d.join("ref.jsonl")).unwrap();
    let line = refs
        .lines()
        .find(|l| l.starts_with("{\"pixel\":[2,1]"))
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    let sub = serde_json::json!({"pixel": [2.0, 1], "ray": {"s": v["ray"]["s"]}});
    std::fs::write(d.join("sub.jsonl"), format!("{sub}\n")).unwrap();
    let o = compare(d, &["ref.jsonl", "sub.jsonl"]);
    assert!(
        stdout(&o).contains("1 of 48 pixels right"),
        "{}",
        stdout(&o)
    );
    std::fs::write(d.join("half.txt"), "2.5,1\n").unwrap();
    let o = tracer(d, &["--scene", tiny, "--pixels", "half.txt"]);
    assert_eq!(o.status.code(), Some(2));
    let o = tracer(d, &["--scene", tiny, "--pixel", "2.5,1"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::write(d.join("half.jsonl"), "{\"pixel\": [2.5, 1]}\n").unwrap();
    let o = compare(d, &["ref.jsonl", "half.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("half.jsonl:1:1: a trace needs \"pixel\": [I, J]"),
        "{}",
        stderr(&o)
    );
}

/// What a hostile or careless submission does, each answered: a key or an object given
/// twice, NaN, UTF-16, comments, other spellings of infinity, a number written as a
/// string, a pixel far outside the image, a bad flag under --json, --require where it
/// cannot apply, and no mistake named from a pixel or two.
#[test]
fn careless_and_hostile_submissions_are_answered() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("ref.jsonl"), reference(d, &["--precision", "f64"])).unwrap();
    let refs = std::fs::read_to_string(d.join("ref.jsonl")).unwrap();
    let traces: Vec<serde_json::Value> = refs
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // Every pixel with only the sphere's (object 0's) t: a valid base to spoil.
    let base: Vec<serde_json::Value> = traces
        .iter()
        .map(|v| serde_json::json!({"pixel": v["pixel"], "objects": [{"index": 0, "t": v["objects"][0]["t"]}]}))
        .collect();
    let write = |name: &str, lines: &[String]| {
        std::fs::write(d.join(name), lines.join("\n") + "\n").unwrap();
    };
    let text: Vec<String> = base.iter().map(|v| v.to_string()).collect();
    write("base.jsonl", &text);
    assert_eq!(
        compare(d, &["ref.jsonl", "base.jsonl"]).status.code(),
        Some(0)
    );
    // A key given twice in one object: refused at the second.
    let mut twice = text.clone();
    twice[3] = twice[3].replacen("\"t\":", "\"t\": 999.0, \"t\":", 1);
    write("twice.jsonl", &twice);
    let o = compare(d, &["ref.jsonl", "twice.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("twice.jsonl:4:")
            && stderr(&o).contains("the key \"t\" is given twice"),
        "{}",
        stderr(&o)
    );
    // An object given twice in one pixel: a failure, named.
    let mut dup = base.clone();
    let first = dup[5]["objects"][0].clone();
    dup[5]["objects"].as_array_mut().unwrap().push(first);
    write(
        "dup.jsonl",
        &dup.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
    );
    let o = compare(d, &["ref.jsonl", "dup.jsonl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("object 0 is given twice in one pixel"),
        "{}",
        stdout(&o)
    );
    // Python's NaN is graded as a wrong value, not refused as unreadable.
    let k = traces
        .iter()
        .position(|v| v["objects"][0]["t"].is_number())
        .unwrap();
    let mut nan = text.clone();
    nan[k] = format!(
        "{{\"pixel\": {}, \"objects\": [{{\"index\": 0, \"t\": NaN}}]}}",
        base[k]["pixel"]
    );
    write("nan.jsonl", &nan);
    let o = compare(d, &["ref.jsonl", "nan.jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("objects[0].t differs") && stdout(&o).contains("got \"nan\""),
        "{}",
        stdout(&o)
    );
    // UTF-16 (PowerShell's `>`): said so.
    let utf16: Vec<u8> = std::iter::once([0xFFu8, 0xFE])
        .chain(refs.encode_utf16().map(u16::to_le_bytes))
        .flatten()
        .collect();
    std::fs::write(d.join("u16.jsonl"), utf16).unwrap();
    let o = compare(d, &["ref.jsonl", "u16.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("UTF-16 text") && stderr(&o).contains("save it as UTF-8"),
        "{}",
        stderr(&o)
    );
    // A comment line, and infinity spelt as students spell it.
    let mut commented = vec!["# my assignment, by a student".to_string()];
    commented.extend(text.iter().cloned());
    write("commented.jsonl", &commented);
    assert_eq!(
        compare(d, &["ref.jsonl", "commented.jsonl"]).status.code(),
        Some(0)
    );
    let box_x: Vec<String> = traces
        .iter()
        .map(|v| {
            let x = v["objects"][1]["x"]
                .to_string()
                .replace("\"inf\"", "\"Infinity\"")
                .replace("\"-inf\"", "\"-INF\"");
            format!(
                "{{\"pixel\": {}, \"objects\": [{{\"index\": 1, \"x\": {x}}}]}}",
                v["pixel"]
            )
        })
        .collect();
    write("inf.jsonl", &box_x);
    let o = compare(d, &["ref.jsonl", "inf.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // A number written as a string: the hint says so.
    let mut quoted = base.clone();
    let t = quoted[k]["objects"][0]["t"].to_string();
    quoted[k]["objects"][0]["t"] = serde_json::json!(t);
    write(
        "quoted.jsonl",
        &quoted.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
    );
    let o = compare(d, &["ref.jsonl", "quoted.jsonl"]);
    assert!(
        stdout(&o).contains("(a number written as a string: drop the quotes)"),
        "{}",
        stdout(&o)
    );
    // A pixel far beyond the image is outside it, not "no pixel".
    let mut far = text.clone();
    far.push("{\"pixel\": [4294967296, 0], \"objects\": []}".to_string());
    write("far.jsonl", &far);
    let o = compare(d, &["ref.jsonl", "far.jsonl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("pixel (4294967296,0) (line 49) is outside the 8 × 6 image"),
        "{}",
        stdout(&o)
    );
    // A bad flag under --json: one JSON object on stdout.
    let o = compare(
        d,
        &["ref.jsonl", "base.jsonl", "--json", "--tolerance", "lots"],
    );
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["exit"], 2);
    // --require on images, or with nothing in it: refused.
    render(
        d,
        "a",
        &["--scene", repo("scenes/tiny.toml").to_str().unwrap()],
    );
    let o = compare(d, &["a/render.png", "a/render.png", "--require", "ray.s"]);
    assert!(
        stderr(&o).contains("--require applies to traces"),
        "{}",
        stderr(&o)
    );
    let o = compare(d, &["ref.jsonl", "base.jsonl", "--require", ""]);
    assert!(
        stderr(&o).contains("--require needs at least one quantity"),
        "{}",
        stderr(&o)
    );
    // One differing pixel names no mistake (it could be any).
    let mut one = base.clone();
    let j = traces
        .iter()
        .position(|v| v["objects"][0]["t"].is_number())
        .unwrap();
    one[j]["objects"][0]["t"] = traces[j]["objects"][0]["roots"][1].clone();
    write(
        "one.jsonl",
        &one.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
    );
    let o = compare(d, &["ref.jsonl", "one.jsonl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!stdout(&o).contains("likely mistake"), "{}", stdout(&o));
}

/// A submitted image far larger than the reference needs is refused before it is read
/// whole: memory stays with the reference's size.
#[test]
fn an_oversized_image_submission_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    render(
        d,
        "a",
        &["--scene", repo("scenes/tiny.toml").to_str().unwrap()],
    );
    // A P3 of the right 8 × 6 header, padded with 2 MB of spaces.
    let mut text = String::from("P3\n8 6\n255\n");
    text += &" ".repeat(2 << 20);
    std::fs::write(d.join("big.ppm"), text).unwrap();
    let o = compare(d, &["a/render.png", "big.ppm"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("big.ppm: more than"), "{}", stderr(&o));
}

/// `a·b`, `a + k·b`, `a/|a|` of 3-vectors from a trace.
fn vec3(v: &serde_json::Value) -> [f64; 3] {
    std::array::from_fn(|k| v[k].as_f64().unwrap())
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn axpy(a: [f64; 3], k: f64, b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i] + k * b[i])
}

#[test]
fn reflected_and_refracted_rays_are_graded_by_direction_and_hit() {
    let dir = tempfile::tempdir().unwrap();
    let glass = repo("scenes/glass.toml");
    let args = [
        "--scene",
        glass.to_str().unwrap(),
        "--pixels",
        "all",
        "--size",
        "32x24",
    ];
    let o = tracer(dir.path(), &[&args[..], &["--precision", "f64"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let refs = stdout(&o);
    std::fs::write(dir.path().join("ref.jsonl"), &refs).unwrap();
    // A student's reflection and refraction, written here from the lecture's formulas:
    // R = D̂ + 2cosθᵢ·N and T = ηD̂ + (η cosθᵢ − √k)N with η = 1/1.5 entering the glass
    // sphere (object 1; the mirror is object 0), from the trace's D and N. Only the
    // hits, which need the intersections, are the reference's.
    let student = |eta: f64, misspell: bool| -> String {
        let mut out = String::new();
        let (mut reflected, mut refracted) = (0, 0);
        for line in refs.lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            let mut mine = serde_json::json!({"pixel": v["pixel"]});
            let lit = &v["render"]["lit"];
            if lit.is_object() {
                let d = vec3(&v["ray"]["direction"]);
                let d_hat = d.map(|x| x / dot(d, d).sqrt());
                let n = vec3(&lit["N"]);
                let cos_i = -dot(n, d_hat);
                let mut l = serde_json::json!({"total_internal_reflection": false});
                if v["hit"]["index"] == 0 {
                    let key = if misspell { "reflcted" } else { "reflected" };
                    l[key] = serde_json::json!({
                        "direction": axpy(d_hat, 2.0 * cos_i, n),
                        "hit": lit["reflected"]["hit"],
                    });
                    reflected += 1;
                }
                if v["hit"]["index"] == 1 {
                    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
                    let t = axpy(d_hat.map(|x| x * eta), eta * cos_i - k.sqrt(), n);
                    l["refracted"] =
                        serde_json::json!({"direction": t, "hit": lit["refracted"]["hit"]});
                    refracted += 1;
                }
                mine["render"] = serde_json::json!({"lit": l});
            }
            out.push_str(&format!("{mine}\n"));
        }
        assert!(
            reflected > 20 && refracted > 20,
            "{reflected} mirror, {refracted} glass pixels"
        );
        out
    };
    std::fs::write(dir.path().join("right.jsonl"), student(1.0 / 1.5, false)).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "right.jsonl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // η inverted (ior/1 entering): the refracted directions differ, named with the formula.
    std::fs::write(dir.path().join("eta.jsonl"), student(1.5, false)).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "eta.jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(
        out.contains("render.lit.refracted.direction differs"),
        "{out}"
    );
    assert!(out.contains("η = 1/ior entering the solid"), "{out}");
    assert!(
        !out.contains("render.lit.reflected.direction differs"),
        "{out}"
    );
    // A misspelled key is named, with the key it meant.
    std::fs::write(dir.path().join("typo.jsonl"), student(1.0 / 1.5, true)).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "typo.jsonl"]);
    let out = stdout(&o);
    assert!(
        out.contains("render.lit.reflcted") && out.contains("reflected"),
        "{out}"
    );
    // A reflected ray that hits another object: its hit is wrong, by index.
    let wrong_hit: String = student(1.0 / 1.5, false)
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            if v["render"]["lit"]["reflected"].is_object() {
                v["render"]["lit"]["reflected"]["hit"] = serde_json::json!([7, 1.0]);
            }
            format!("{v}\n")
        })
        .collect();
    std::fs::write(dir.path().join("hit.jsonl"), wrong_hit).unwrap();
    let o = compare(dir.path(), &["ref.jsonl", "hit.jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("render.lit.reflected.hit differs"),
        "{}",
        stdout(&o)
    );
}
