//! Every kind of bad input: one clear message naming the file, line, column and field,
//! exit status 2, no panic, and the output directory left exactly as it was.

mod common;

use common::*;

/// Run `args` against a scene file holding `scene`, with an output directory that
/// already holds a good file; check the rejection and return stderr.
fn rejected(scene: &str, extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("render.png"), b"a good earlier file").unwrap();
    let before = snapshot(&out);
    let mut args = vec!["--scene", "bad.toml", "--out", "out"];
    args.extend_from_slice(extra);
    let o = tracer(dir.path(), &args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "exit status for {scene:?}: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{err}"
    );
    assert_eq!(
        snapshot(&out),
        before,
        "output directory changed for {scene:?}"
    );
    assert!(
        stdout(&o).is_empty(),
        "nothing on stdout for a rejected run"
    );
    err
}

fn assert_mentions(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "expected {p:?} in:\n{err}");
    }
}

#[test]
fn toml_syntax_error_has_line_column_and_caret() {
    // The unclosed array runs into the next line, where the parser notices.
    let err = rejected("[camera]\neye = [0, 0, 5\nfov_y = 60\n", &[]);
    assert_mentions(&err, &["bad.toml:3:1", "3 | fov_y = 60", "^"]);
}

#[test]
fn unknown_keys_are_rejected_with_the_allowed_ones() {
    let err = rejected("[camera]\nfov = 60\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:2:1",
            "unknown field `fov`",
            "expected one of",
            "`fov_y`",
        ],
    );
    let err = rejected("[[spheres]]\ncenter = [0,0,0]\n", &[]);
    assert_mentions(&err, &["unknown field `spheres`", "`sphere`"]);
}

#[test]
fn wrong_types_are_rejected() {
    let err = rejected("[camera]\nfov_y = \"wide\"\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:2:9",
            "camera.fov_y must be a number, found the string \"wide\"",
        ],
    );
    let err = rejected("[[sphere]]\ncenter = [0, 0]\nradius = 1\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:2:10",
            "sphere[0].center must have 3 numbers, found 2",
        ],
    );
}

#[test]
fn missing_required_fields_are_named() {
    let err = rejected("[[sphere]]\ncenter = [0, 0, 0]\n", &[]);
    assert_mentions(&err, &["missing field `radius`"]);
}

#[test]
fn degenerate_cameras_name_their_field() {
    let err = rejected("[camera]\neye = [1, 2, 3]\ncoi = [1, 2, 3]\n", &[]);
    assert_mentions(&err, &["bad.toml:3:7", "camera.coi equals camera.eye"]);
    let err = rejected("[camera]\nup = [0, 0, 0]\n", &[]);
    assert_mentions(
        &err,
        &["bad.toml:2:6", "camera.up must be a non-zero vector"],
    );
    let err = rejected("[camera]\neye = [0, 0, 5]\nup = [0, 0, 2]\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:3:6",
            "camera.up is parallel to the view direction",
            "0.0573°",
        ],
    );
    // 0.01° away from the view direction: nearly parallel.
    let err = rejected("[camera]\neye = [0, 0, 5]\nup = [0.00017453, 0, 1]\n", &[]);
    assert_mentions(&err, &["camera.up is nearly parallel"]);
    // The default up with an eye straight above the COI: the message says it is a default.
    let err = rejected("[camera]\neye = [0, 9, 0]\n", &[]);
    assert_mentions(&err, &["camera.up is parallel", "default"]);
}

#[test]
fn out_of_range_camera_values() {
    for (text, field) in [
        ("[camera]\nfov_y = 0\n", "camera.fov_y"),
        ("[camera]\nfov_y = 180\n", "camera.fov_y"),
        (
            "[camera]\nfov_y = 175\n",
            "camera.fov_y must be in [0.001, 170] degrees",
        ),
        ("[camera]\nfov_y = 1e-5\n", "camera.fov_y"),
        (
            "[camera]\naspect = 5000\n",
            "camera.aspect must be a finite ratio in [0.001, 1000]",
        ),
        (
            "[camera]\ndistance = 1e-9\n",
            "camera.distance = 1e-9 is outside the accepted range",
        ),
        ("[camera]\nfov_y = -30\n", "camera.fov_y"),
        ("[camera]\ndistance = 0\n", "camera.distance must be > 0"),
        ("[camera]\ndistance = -1\n", "camera.distance must be > 0"),
        ("[camera]\naspect = 0\n", "camera.aspect"),
        (
            "[camera]\nresolution = [0, 480]\n",
            "camera.resolution must be at least 1×1",
        ),
        (
            "[camera]\nresolution = [100000, 100000]\n",
            "over the limit",
        ),
        (
            "[camera]\nresolution = [16000, 16000]\n",
            "over the limit of 33554432",
        ),
    ] {
        let err = rejected(text, &[]);
        assert_mentions(&err, &["bad.toml:2:", field]);
    }
    let err = rejected("[camera]\nresolution = [-5, 480]\n", &[]);
    assert_mentions(&err, &["bad.toml:2:"]);
}

#[test]
fn non_finite_numbers_are_rejected() {
    let err = rejected("[camera]\neye = [0, nan, 5]\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:2:11",
            "camera.eye[1] must be a finite number, found NaN",
        ],
    );
    let err = rejected("[[sphere]]\ncenter = [0, 0, 0]\nradius = inf\n", &[]);
    assert_mentions(
        &err,
        &["bad.toml:3:10", "sphere[0].radius must be a finite number"],
    );
    let err = rejected("background = [0, -inf, 0]\n", &[]);
    assert_mentions(&err, &["bad.toml:1:18", "background[1]"]);
    let err = rejected("[camera]\neye = [2e6, 0, 5]\n", &[]);
    assert_mentions(&err, &["camera.eye[0]", "accepted range"]);
}

#[test]
fn bad_objects_are_rejected() {
    let err = rejected("[[sphere]]\ncenter = [0, 0, 0]\nradius = -1\n", &[]);
    assert_mentions(
        &err,
        &["bad.toml:3:10", "sphere[0].radius must be > 0, found -1"],
    );
    let err = rejected(
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 0\n",
        &[],
    );
    assert_mentions(&err, &["bad.toml:6:10", "sphere[1].radius must be > 0"]);
    let err = rejected("[[box]]\nmin = [0, 2, 0]\nmax = [1, 1, 1]\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:2:7",
            "box[0].min[1] = 2 is greater than box[0].max[1] = 1",
        ],
    );
    let err = rejected(
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [1, -0.5, 0]\n",
        &[],
    );
    assert_mentions(&err, &["sphere[0].color[1]"]);
}

#[test]
fn bad_flags_are_rejected_before_anything_is_written() {
    let good = "[camera]\nresolution = [8, 6]\n";
    let err = rejected(good, &["--pixel", "8,0"]);
    assert_mentions(&err, &["--pixel 8,0 is outside the 8 × 6 image"]);
    let err = rejected(good, &["--pixel", "0,6"]);
    assert_mentions(&err, &["--pixel 0,6"]);
    let err = rejected(good, &["--size", "0x10"]);
    assert_mentions(&err, &["--size", "at least 1×1"]);
    let err = rejected(good, &["--size", "20000x20"]);
    assert_mentions(&err, &["--size", "16384"]);
    let err = rejected(good, &["--size", "ten"]);
    assert_mentions(&err, &["--size"]);
    let err = rejected(good, &["--pixel", "1;2"]);
    assert_mentions(&err, &["--pixel"]);
    let err = rejected(good, &["--stage", "nonsense"]);
    assert_mentions(&err, &["--stage"]);
    let err = rejected(good, &["--precision", "f16"]);
    assert_mentions(&err, &["--precision"]);
}

#[test]
fn an_output_path_that_is_a_file_is_rejected_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("out"), b"not a directory").unwrap();
    let o = tracer(dir.path(), &["--stage", "camera"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--out out: exists and is not a directory"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(dir.path().join("out")).unwrap(),
        b"not a directory"
    );
}

#[test]
fn an_output_path_under_a_file_or_a_dangling_link_is_rejected_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("file"), b"keep").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink("nowhere", dir.path().join("link")).unwrap();
    let mut cases = vec![(
        "file/sub/out",
        "--out file/sub/out: file exists and is not a directory",
    )];
    if cfg!(unix) {
        cases.push(("link", "--out link: is a symbolic link to nothing"));
    }
    for (out, expect) in cases {
        for args in [
            vec!["--stage", "camera", "--out", out],
            vec!["report", "--quick", "--out", out],
        ] {
            let before = snapshot(dir.path());
            let o = tracer(dir.path(), &args);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
            assert_eq!(
                snapshot(dir.path()),
                before,
                "{args:?} changed the directory"
            );
        }
    }
}

#[test]
fn a_missing_scene_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--scene", "no/such.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such.toml"), "{}", stderr(&o));
    assert!(
        !dir.path().join("out").exists(),
        "no output directory for a rejected run"
    );
}

#[test]
fn every_wrong_array_length_names_its_field() {
    // The probe's cases: extra elements were once dropped in silence.
    for (text, expect, at) in [
        (
            "[[sphere]]\ncenter = [0, 0, 0, 0]\nradius = 1\n",
            "sphere[0].center must have 3 numbers, found 4",
            "bad.toml:2:10",
        ),
        (
            "[camera]\nresolution = [640, 480, 3]\n",
            "camera.resolution must have 2 whole numbers, found 3",
            "bad.toml:2:14",
        ),
        (
            "[slab2d]\nrect = { min = [0, 0, 0], max = [1, 1] }\n",
            "slab2d.rect.min must have 2 numbers, found 3",
            "bad.toml:2:16",
        ),
        (
            "[[slab2d.ray]]\norigin = [0, 0, 5]\ndir = [1, 0]\n",
            "slab2d.ray[0].origin must have 2 numbers, found 3",
            "bad.toml:2:10",
        ),
        (
            "background = [0, 0, 0, nan]\n",
            "background must have 3 numbers, found 4",
            "bad.toml:1:14",
        ),
        (
            "[camera]\neye = [0, 0, 5, \"x\"]\n",
            "camera.eye must have 3 numbers, found 4",
            "bad.toml:2:7",
        ),
        // Too few, now with the field path too.
        (
            "[[box]]\nmin = [0, 0]\nmax = [1, 1, 1]\n",
            "box[0].min must have 3 numbers, found 2",
            "bad.toml:2:7",
        ),
        (
            "[camera]\nup = []\n",
            "camera.up must have 3 numbers, found 0",
            "bad.toml:2:6",
        ),
        // Right length, wrong element.
        (
            "[camera]\neye = [0, \"x\", 5]\n",
            "camera.eye[1] must be a number, found the string \"x\"",
            "bad.toml:2:11",
        ),
        (
            "[camera]\nresolution = [640.5, 480]\n",
            "camera.resolution[0] must be a whole number of pixels, found a float",
            "bad.toml:2:15",
        ),
    ] {
        let err = rejected(text, &[]);
        assert_mentions(&err, &[expect, at]);
    }
}

#[test]
fn every_error_in_a_scene_is_reported_at_once_first_in_the_file_first() {
    let err = rejected(
        "[camera]\nfov = 60\n[[sphere]]\ncentre = [0, 0, 0]\nradius = -1\n",
        &[],
    );
    assert_mentions(
        &err,
        &[
            "bad.toml:2:1: unknown field `fov` in [camera]",
            "(did you mean `fov_y`?)",
            "bad.toml:3:1: sphere[0] is missing field `center`",
            "bad.toml:4:1: unknown field `centre` in sphere[0]",
            "(did you mean `center`?)",
            "bad.toml:5:10: sphere[0].radius must be > 0, found -1",
            "error: bad.toml has 4 errors",
        ],
    );
    let order: Vec<usize> = ["2:1:", "3:1:", "4:1:", "5:10:"]
        .iter()
        .map(|at| err.find(at).unwrap())
        .collect();
    assert!(order.is_sorted(), "{err}");
    // Hundreds of errors: the first twenty are shown, all are counted.
    let many: String = (0..300)
        .map(|k| format!("[[sphere]]\ncenter = [0, 0, {k}]\nradius = -1\n"))
        .collect();
    let err = rejected(&many, &[]);
    assert_eq!(err.matches("must be > 0").count(), 20, "{err}");
    assert_mentions(
        &err,
        &[
            "sphere[0].radius",
            "error: bad.toml has 300 errors; the first 20 are shown",
        ],
    );
}

#[test]
fn the_eye_coi_distance_has_an_upper_bound() {
    let err = rejected("[camera]\neye = [0, 0, 1e6]\ncoi = [0, 0, -1e6]\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:3:7",
            "camera.coi is 2e6 from camera.eye; they may be at most 1e6 apart",
        ],
    );
}

#[test]
fn invalid_utf8_is_located_by_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        b"[camera]\nfov_y = 60 # caf\xe9\n".as_slice(),
    )
    .unwrap();
    let o = tracer(dir.path(), &["--scene", "bad.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(
        &stderr(&o),
        &[
            "error: bad.toml:2:17: the file is not valid UTF-8: byte 0xE9 at offset 25",
            "2 | fov_y = 60 # caf\u{fffd}",
        ],
    );
}

#[test]
fn scene_files_are_read_to_their_caps() {
    let dir = tempfile::tempdir().unwrap();
    // One byte over the file cap (1 GiB): refused from its size, before it is read.
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len((1 << 30) + 1).unwrap();
    let o = tracer(dir.path(), &["--scene", "big.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(
        &stderr(&o),
        &[
            "big.toml: the scene is 1073741825 bytes; a scene file may be at most 1073741824 bytes (1024 MiB)",
        ],
    );
    // A line is read to 64 MiB at most: a file of zeros, and a stream without end.
    f.set_len(64 * 1024 * 1024 + 1).unwrap();
    let o = tracer(dir.path(), &["--scene", "big.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(
        &stderr(&o),
        &["big.toml:1: line 1 is longer than 67108864 bytes (64 MiB)"],
    );
    #[cfg(unix)]
    {
        let o = tracer(dir.path(), &["--scene", "/dev/zero"]);
        assert_eq!(o.status.code(), Some(2));
        assert_mentions(
            &stderr(&o),
            &["/dev/zero:1: line 1 is longer than 67108864 bytes"],
        );
    }
    // What the toml crate holds, the text besides the object tables, is capped at 64 MiB.
    let comments = "# a comment line of the scene\n".repeat((64 << 20) / 30 + 1);
    std::fs::write(&big, format!("[camera]\n{comments}")).unwrap();
    let o = tracer(dir.path(), &["--scene", "big.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(
        &stderr(&o),
        &[
            "the scene's text other than its [[sphere]], [[box]], [[cylinder]] and [[cone]] tables is over 64 MiB",
        ],
    );
}

#[test]
fn a_huge_label_is_refused_in_a_moment() {
    // 10 MB once aborted in the glyph stroker; the cap refuses it at parse time.
    let label = "x".repeat(10_000_000);
    let start = std::time::Instant::now();
    let err = rejected(
        &format!("[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 0]\nlabel = \"{label}\"\n"),
        &["--stage", "slab2d"],
    );
    assert_mentions(
        &err,
        &[
            "bad.toml:4:9",
            "slab2d.ray[0].label is 10000000 characters long",
            "at most 64",
        ],
    );
    // The snippet shows a window of the line, not 10 MB of it.
    assert!(err.len() < 2000, "{} bytes of message", err.len());
    // Not a timing test of speed, a bound on a runaway: the old path took 13.7 s at 1 MB.
    assert!(start.elapsed().as_secs() < 30);
    let err = rejected(
        "[[slab2d.ray]]\norigin = [0, 0]\ndir = [1, 0]\nlabel = \"a\\u0007b\"\n",
        &["--stage", "slab2d"],
    );
    assert_mentions(&err, &["contains the control character U+0007"]);
}

#[test]
fn snippets_are_cut_and_show_control_characters() {
    let deep = format!("a = {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let err = rejected(&deep, &[]);
    assert!(
        err.len() < 1000,
        "{} bytes of message:\n{}",
        err.len(),
        err.chars().take(500).collect::<String>()
    );
    assert_mentions(&err, &["bad.toml:1:", "…"]);
    let err = rejected("[camera]\nfov_y = \"\u{0}\"\n", &[]);
    assert!(!err.contains('\u{0}'), "a raw NUL in {err:?}");
    assert_mentions(&err, &["\"␀\""]);
}

#[test]
fn write_failures_exit_1_with_an_error_prefix() {
    #[cfg(target_os = "linux")]
    {
        // stdout is a full disk: the --pixel trace is lost, and that is an error.
        let dir = tempfile::tempdir().unwrap();
        let full = std::fs::File::create("/dev/full").unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(["--pixel", "1,1", "--json", "--stage", "camera"])
            .current_dir(dir.path())
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_mentions(
            &stderr(&o),
            &["error: cannot write the --pixel trace to standard output"],
        );
        // A file-size limit: SIGXFSZ is ignored, so the write fails with a message, and
        // the temporary is removed.
        let o = std::process::Command::new("sh")
            .args([
                "-c",
                &format!(
                    "ulimit -f 200; exec {} --stage render",
                    env!("CARGO_BIN_EXE_tracer")
                ),
            ])
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_mentions(
            &stderr(&o),
            &["error: cannot write out/render", "File too large"],
        );
        let left: Vec<_> = std::fs::read_dir(dir.path().join("out"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.starts_with(".tracer-"))
            .collect();
        assert!(left.is_empty(), "temporaries left: {left:?}");
    }
}

#[test]
fn a_syntax_error_is_reported_with_the_errors_before_it() {
    let err = rejected(
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = -1\n[[box]]\nmin = [0, 0, 0]\ncolor = [0, 0, 0] x\n",
        &[],
    );
    assert_mentions(
        &err,
        &[
            "bad.toml:3:10: sphere[0].radius must be > 0",
            "bad.toml:6:19: unexpected key or value",
            "error: bad.toml has 2 errors",
        ],
    );
    // The box's `max` may be in the file past the broken line: not called missing.
    assert!(!err.contains("missing field"), "{err}");
}

#[test]
fn colours_stay_finite_in_f32() {
    let err = rejected("background = [1e308, 0, 0]\n", &[]);
    assert_mentions(
        &err,
        &[
            "bad.toml:1:15",
            "background[0] must be a colour value in [0, 1e6], found 1e308",
        ],
    );
}

#[test]
fn paths_are_printed_without_raw_control_characters() {
    let dir = tempfile::tempdir().unwrap();
    let name = "f\u{1b}[31m";
    std::fs::write(dir.path().join(name), b"a file in the way").unwrap();
    let o = tracer(dir.path(), &["--stage", "camera", "--out", name]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(!err.contains('\u{1b}'), "{err:?}");
    assert_mentions(&err, &["--out f␛[31m: exists and is not a directory"]);
}

/// No run writes over one of its own inputs: a pixel list named `pixels.jsonl` in the
/// `--out` it would write, a scene named like an output (`render.json`), a report's
/// scene named `report.md`. Each is exit 2 naming the file, and nothing changes.
#[test]
fn a_run_never_writes_over_its_own_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("d")).unwrap();
    let tiny = std::fs::read_to_string(repo("scenes/tiny.toml")).unwrap();
    std::fs::write(d.join("d/render.json"), &tiny).unwrap();
    std::fs::write(d.join("d/report.md"), &tiny).unwrap();
    std::fs::write(d.join("d/pixels.jsonl"), "{\"pixel\": [1, 1]}\n").unwrap();
    let before = snapshot(&d.join("d"));
    let tiny_path = repo("scenes/tiny.toml");
    let tiny_path = tiny_path.to_str().unwrap();
    for (args, want) in [
        (
            vec![
                "--scene",
                tiny_path,
                "--pixels",
                "d/pixels.jsonl",
                "--out",
                "d",
            ],
            "error: --pixels d/pixels.jsonl: the run writes its files into",
        ),
        (
            vec!["--scene", "d/render.json", "--out", "d"],
            "error: --scene d/render.json: the run writes its files into",
        ),
        (
            vec!["report", "--quick", "--scene", "d/report.md", "--out", "d"],
            "error: --scene d/report.md: the run writes its files into",
        ),
    ] {
        let o = tracer(d, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert_eq!(
            snapshot(&d.join("d")),
            before,
            "{args:?} changed the directory"
        );
    }
    // Elsewhere, the same inputs are read as ever.
    let o = tracer(
        d,
        &[
            "--scene",
            "d/render.json",
            "--stage",
            "camera",
            "--out",
            "o",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}
