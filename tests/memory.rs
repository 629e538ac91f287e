//! The memory estimate (`src/memory.rs`): real runs stay under it and not far under, a run
//! that would need more than `--memory` is refused before any work, and the README's
//! table is the estimate's.

mod common;

use common::{snapshot, stderr, tracer};
use tracer::memory::{self, BASE};
use tracer::stages::Stage;

/// A size in the summary's form (`1.23 GB`, `84.3 MB`), in bytes.
fn bytes(text: &str) -> f64 {
    let (x, unit) = text.trim().split_once(' ').expect("a number and a unit");
    let scale = match unit {
        "kB" => 1e3,
        "MB" => 1e6,
        "GB" => 1e9,
        "TB" => 1e12,
        other => panic!("unit {other}"),
    };
    x.parse::<f64>().unwrap() * scale
}

/// The peak and the estimate a run's summary line gives.
fn peak_and_estimate(summary: &str) -> (f64, f64) {
    let at = summary
        .find("peak memory ")
        .unwrap_or_else(|| panic!("{summary}"));
    let rest = &summary[at + "peak memory ".len()..];
    let (peak, rest) = rest.split_once(" (estimate ").unwrap();
    let estimate = rest.split(')').next().unwrap();
    (bytes(peak), bytes(estimate))
}

/// A sphere before a box, both filling the view: every pixel hits, so the stages' error
/// tallies hold a value for every pixel.
const FILLED: &str = "[camera]\neye = [0, 0, 5]\nfov_y = 30\nresolution = [64, 64]\n\
    [[sphere]]\ncenter = [0, 0, 0]\nradius = 3\n\
    [[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\n";

/// A scene whose placed objects fill the view: an ellipsoid and an oriented box behind it.
const FILLED_PLACED: &str = "[camera]\neye = [0, 0, 5]\nfov_y = 30\nresolution = [64, 64]\n\
    [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\
    transform = { scale = [3, 2, 1], rotate = { axis = [0, 0, 1], angle = 20 } }\n\
    [[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n\
    transform = { scale = [10, 10, 0.5], rotate = { axis = [1, 1, 0], angle = 5 }, translate = [0, 0, -3] }\n";

#[test]
fn every_stage_stays_under_its_estimate_and_near_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("filled.toml"), FILLED).unwrap();
    std::fs::write(dir.path().join("placed.toml"), FILLED_PLACED).unwrap();
    let runs = ["rays", "sphere", "slab3d", "transform", "render", "all"]
        .map(|stage| (stage, None))
        .into_iter()
        .chain([
            ("sphere", Some("filled.toml")),
            ("slab3d", Some("filled.toml")),
            ("transform", Some("placed.toml")),
        ]);
    for (stage, scene) in runs {
        for precision in ["f32", "f64"] {
            let mut args = vec![
                "--stage",
                stage,
                "--size",
                "2048x1536",
                "--precision",
                precision,
            ];
            args.extend(scene.iter().flat_map(|s| ["--scene", *s]));
            let o = tracer(dir.path(), &args);
            assert!(o.status.success(), "{}", stderr(&o));
            let (peak, estimate) = peak_and_estimate(&stderr(&o));
            assert!(
                peak <= estimate,
                "--stage {stage} {precision} {scene:?}: peak {peak:e} over the estimate {estimate:e}"
            );
            // Not far under: the coefficients are the slopes measured from 1024² to 2048²
            // rounded up by about a tenth, but a peak is a step function of the size (a
            // vector doubles its capacity when it fills), so between the measured sizes
            // it can lie well under the line (slab3d in f64 here: 226 MB against 365
            // estimated). The render's fixed buffers count for more.
            let slack = if stage == "render" { 2.5 } else { 1.7 };
            assert!(
                estimate <= slack * peak + 8e6,
                "--stage {stage} {precision} {scene:?}: estimate {estimate:e} far above the peak {peak:e}"
            );
        }
    }
}

#[test]
fn objects_cost_what_the_estimate_says() {
    // 20 000 spheres at 16 × 16: the per-object costs dominate.
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("[camera]\neye = [0, 0, 300]\nresolution = [16, 16]\n");
    for k in 0..20_000 {
        let (x, y) = ((k % 200) as f64 - 100.0, (k / 200) as f64 - 50.0);
        text.push_str(&format!(
            "[[sphere]]\ncenter = [{x}, {y}, 0]\nradius = 0.4\n"
        ));
    }
    std::fs::write(dir.path().join("many.toml"), text).unwrap();
    // 20 000 cylinders: placed objects, read a table at a time.
    let mut text = String::from("[camera]\neye = [0, 0, 300]\nresolution = [16, 16]\n");
    for k in 0..20_000 {
        let (x, y) = ((k % 200) as f64 - 100.0, (k / 200) as f64 - 50.0);
        text.push_str(&format!(
            "[[cylinder]]\ncenter = [{x}, {y}, 0]\nradius = 0.4\nheight = 0.8\n"
        ));
    }
    std::fs::write(dir.path().join("cylinders.toml"), text).unwrap();
    for scene in ["many.toml", "cylinders.toml"] {
        for stage in ["camera", "rays", "sphere", "slab3d", "transform", "render"] {
            let o = tracer(dir.path(), &["--scene", scene, "--stage", stage]);
            assert!(o.status.success(), "{}", stderr(&o));
            let (peak, estimate) = peak_and_estimate(&stderr(&o));
            assert!(
                peak <= estimate,
                "{scene} --stage {stage}: {peak:e} > {estimate:e}"
            );
        }
    }
}

#[test]
fn a_run_that_would_need_more_than_memory_allows_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "render", "--out", "first"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = snapshot(dir.path());
    let o = tracer(
        dir.path(),
        &["--size", "16384x2048", "--memory", "2G", "--out", "first"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    let need = memory::need(&Stage::All.expand(), 16384 * 2048, 5, 1, false);
    assert!(
        e.contains("error: --stage all at 16384 × 2048 with 5 objects needs about")
            && e.contains("its sphere stage: 63 bytes a pixel")
            && e.contains("more than the 2.15 GB that --memory allows")
            && e.contains("--stage render alone needs"),
        "{e}"
    );
    assert!(need.bytes > 2 << 30);
    assert_eq!(snapshot(dir.path()), before, "nothing is written");
    // The same run within the limit starts; a bad size is a usage error.
    let o = tracer(
        dir.path(),
        &["--size", "64x48", "--memory", "1.5GiB", "--out", "first"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for bad in ["12X", "-1G", "0", "100"] {
        let o = tracer(dir.path(), &[&format!("--memory={bad}")]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--memory"), "{}", stderr(&o));
    }
}

#[test]
fn the_readme_gives_the_estimates_figures() {
    let readme = std::fs::read_to_string(common::repo("README.md")).unwrap();
    let row = |name: &str| {
        readme
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("README has no memory row for {name}"))
            .to_string()
    };
    for (name, stage) in [
        ("camera, slab2d", Stage::Camera),
        ("rays", Stage::Rays),
        ("sphere", Stage::Sphere),
        ("slab3d", Stage::Slab3d),
        ("transform", Stage::Transform),
        ("render", Stage::Render),
        ("shadow", Stage::Shadow),
    ] {
        let c = memory::cost(stage);
        let pair = |v: [u64; 2]| {
            if v[0] == v[1] {
                v[0].to_string()
            } else {
                format!("{} / {}", v[0], v[1])
            }
        };
        let want = format!(
            "| {name} | {} | {} | {} |",
            pair(c.per_pixel),
            c.per_object,
            pair(c.per_object_thread)
        );
        assert_eq!(row(name), want);
    }
    assert!(
        readme.contains(&format!("plus {} MB for every run", BASE >> 20)),
        "README names the base"
    );
}
