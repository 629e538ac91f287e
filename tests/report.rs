//! `tracer report`: the qualitative facts the report exists to show, asserted on the
//! report's own data (`--quick`: 2000 cases per family), its determinism, its files, and
//! its rejection of bad input.

mod common;

use common::{snapshot, stderr, tracer};
use tracer::measure::FormReport;
use tracer::precision::{AUTO_K, Precision, PrecisionChoice};
use tracer::report::{self, Accuracy, Family, FormName, Report, ReportConfig, Row};
use tracer::scene::Scene;

fn quick(forms: Vec<FormName>) -> Report {
    let config = ReportConfig {
        out: "unused".into(),
        scene: None,
        quick: true,
        forms,
    };
    report::build(&config, None)
}

fn hits(r: &Row) -> &FormReport {
    match &r.accuracy {
        Accuracy::Hits(h) => h,
        Accuracy::Angle { .. } => panic!("{} is a ray-direction row", r.id),
        Accuracy::Shadow { .. } => panic!("{} is a shadow row", r.id),
    }
}

fn family<'a>(report: &'a Report, name: &str) -> &'a Family {
    report
        .families
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no family {name:?}"))
}

fn row<'a>(f: &'a Family, id: &str, precision: &str) -> &'a Row {
    f.rows
        .iter()
        .find(|r| r.id == id && r.precision == precision)
        .unwrap_or_else(|| panic!("no row {id} {precision} in {:?}", f.name))
}

#[test]
fn the_lecture_sphere_form_has_false_hits_on_far_spheres_in_f32_and_the_stable_form_none() {
    let report = quick(vec![FormName::Sphere]);
    let far = family(&report, "far spheres");
    let lecture = hits(row(far, "sphere.lecture", "f32"));
    // c' = |f|² − R² loses R beyond |f| ≈ 4096 R: most of the family's rays are judged by
    // rounding noise. Measured: about 10 % of the cases are false hits.
    assert!(
        lecture.false_hits > far.cases as u64 / 50,
        "lecture f32 false hits on far spheres: {}",
        lecture.false_hits
    );
    assert!(lecture.false_misses > 0);
    // The stable form: no false verdict outside the band, in any family, at either
    // precision.
    for f in report.families.iter().filter(|f| f.stage == "sphere") {
        for p in ["f32", "f64"] {
            let s = hits(row(f, "sphere.stable", p));
            assert_eq!(
                (s.false_hits, s.false_misses),
                (0, 0),
                "stable {p} on {:?}",
                f.name
            );
        }
    }
}

#[test]
fn the_robust_slab_form_never_misses_what_the_reference_hits() {
    let report = quick(vec![FormName::Slab]);
    let mut lecture_band_misses = 0;
    for f in &report.families {
        for p in ["f32", "f64"] {
            let r = hits(row(f, "slab.robust", p));
            // Not outside the band, and not inside it either: its tfar·(1 + 2γ₃) is
            // conservative by construction.
            assert_eq!(r.false_misses, 0, "robust {p} on {:?}", f.name);
            assert_eq!(r.misses_in_band, 0, "robust {p} on {:?}", f.name);
            lecture_band_misses += hits(row(f, "slab.lecture", p)).misses_in_band;
        }
    }
    // The families are hard enough that the lecture loop does lose edge rays.
    assert!(lecture_band_misses > 0);
}

#[test]
fn the_fast_kernels_have_exactly_the_teaching_loops_error() {
    let report = quick(vec![FormName::Render]);
    let f = report
        .families
        .iter()
        .find(|f| f.stage == "render")
        .expect("a render family");
    // Each fast kernel alone, its error measured on its own hits, not the teaching
    // loop's.
    let alone = |form: FormName| {
        let r = quick(vec![form]);
        let f = r
            .families
            .into_iter()
            .find(|f| f.stage == "render")
            .unwrap();
        assert_eq!(f.rows.len(), 2);
        f
    };
    let (packet, bvh) = (alone(FormName::RenderPacket), alone(FormName::RenderBvh));
    for p in ["f32", "f64"] {
        let teaching = hits(row(f, "render.scalar", p));
        assert!(teaching.cases > 0 && teaching.hits > 0);
        for id in ["render.packet", "render.bvh"] {
            // Beside the teaching loop: bit-identical hits, hence its error.
            assert_eq!(
                row(f, id, p).identical_to_teaching_loop,
                Some(true),
                "{id} {p}"
            );
            assert_eq!(hits(row(f, id, p)), teaching, "{id} {p}");
        }
        assert_eq!(
            row(&packet, "render.packet", p).identical_to_teaching_loop,
            None
        );
        assert_eq!(
            hits(row(&packet, "render.packet", p)),
            teaching,
            "packet {p}"
        );
        assert_eq!(hits(row(&bvh, "render.bvh", p)), teaching, "bvh {p}");
    }
    // And the BVH does cull: fewer tests per ray than objects.
    let bvh = row(f, "render.bvh", "f32").tests_per_ray.unwrap();
    let all = row(f, "render.packet", "f32").tests_per_ray.unwrap();
    assert!(bvh < all, "{bvh} vs {all}");
}

#[test]
fn the_shadow_families_show_the_fixed_epsilon_failing_and_the_derived_offset_not() {
    let report = quick(vec![FormName::Shadow]);
    let wrong = |f: &Family, id: &str, p: &str| match row(f, id, p).accuracy {
        Accuracy::Shadow {
            judged,
            acne,
            leaks,
        } => {
            assert!(judged > 1000, "{} {id} {p}: {judged} judged", f.name);
            (acne, leaks)
        }
        _ => panic!("not a shadow row"),
    };
    let tiny = family(&report, "shadow: tiny 1e-4");
    assert!(
        wrong(tiny, "shadow.t_min_1e-3", "f32").1 > 100,
        "t > 1e-3 leaks"
    );
    assert_eq!(wrong(tiny, "shadow.derived", "f32"), (0, 0));
    let far = family(&report, "shadow: far 1e6");
    assert!(
        wrong(far, "shadow.t_min_1e-3", "f32").0 > 50,
        "t > 1e-3 is acne"
    );
    assert_eq!(wrong(far, "shadow.derived", "f64"), (0, 0));
    // Every method's shadow rays were sent and timed.
    for r in &tiny.rows {
        assert!(
            r.speed.tests > 1000 && r.speed.mtests_per_second > 0.0,
            "{}",
            r.id
        );
    }
    let md = tracer::report::markdown(&report);
    assert!(md.contains("| method | precision | pairs judged | acne | leaks |"));
}

#[test]
fn the_lecture_ray_form_is_pixels_off_for_far_eyes_in_f32_and_the_camera_form_is_not() {
    let report = quick(vec![FormName::Rays]);
    let far = family(&report, "far eyes");
    let pitch = |id: &str, p: &str| match &row(far, id, p).accuracy {
        Accuracy::Angle { error_pitch } => *error_pitch,
        _ => panic!("not a ray row"),
    };
    assert!(pitch("rays.lecture", "f32").p99 > 1.0);
    assert!(pitch("rays.camera", "f32").max < 1e-3);
    assert!(pitch("rays.lecture", "f64").max < 1e-3);
}

#[test]
fn precision_auto_bound_covers_the_measured_f32_error_with_margin() {
    // `AUTO_K` is justified by these ratios (docs/accuracy.md): the measured relative t
    // error of the stable and robust forms in f32 over ε·(|e| + |c| + |c − e| + R)/d,
    // here on the --quick suites (2000 cases a family; at the defaults the p99 is ≤ 1.8).
    let report = quick(vec![FormName::SphereStable, FormName::SlabRobust]);
    let mut checked = 0;
    for f in &report.families {
        for r in f.rows.iter().filter(|r| r.precision == "f32") {
            let ratio = r.bound_ratio.expect("f32 rows carry the ratio");
            assert!(
                ratio.p99 < AUTO_K / 2.0,
                "{} on {:?}: p99 ratio {}",
                r.id,
                f.name,
                ratio.p99
            );
            checked += ratio.count;
        }
    }
    assert!(checked > 10_000, "{checked}");
}

#[test]
fn precision_auto_chooses_f64_where_f32_fails_and_f32_on_the_default_scene() {
    let load = |p: &str| Scene::load(Some(&common::repo(p))).unwrap();
    let default = Precision::choose(&Scene::load(None).unwrap());
    assert_eq!(default.precision, Precision::F32, "{}", default.reason);
    assert_eq!(default.asked, PrecisionChoice::Auto);
    for scene in [
        "scenes/huge_sphere.toml",
        "scenes/far_eye.toml",
        "scenes/far_sphere.toml",
    ] {
        let c = Precision::choose(&load(scene));
        assert_eq!(c.precision, Precision::F64, "{scene}: {}", c.reason);
        assert!(c.f32_bound > c.pixel_pitch / 16.0);
    }
    assert_eq!(
        Precision::choose(&load("scenes/tiny.toml")).precision,
        Precision::F32
    );
}

/// The report without its timings.
fn without_timings(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(families) = v["families"].as_array_mut() {
        for f in families {
            for r in f["rows"].as_array_mut().unwrap() {
                r.as_object_mut().unwrap().remove("speed");
            }
        }
    }
    v
}

#[test]
fn the_numbers_are_deterministic_apart_from_timings() {
    let forms = vec![FormName::Sphere, FormName::Slab, FormName::RenderBvh];
    let a = serde_json::to_value(quick(forms.clone())).unwrap();
    let b = serde_json::to_value(quick(forms)).unwrap();
    assert_eq!(without_timings(a), without_timings(b));
}

#[test]
fn the_command_writes_its_four_files_and_a_scene_section() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(
        dir.path(),
        &[
            "report",
            "--quick",
            "--out",
            "rep",
            "--scene",
            common::repo("scenes/huge_sphere.toml").to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("tracer report"), "{}", stderr(&o));
    let rep = dir.path().join("rep");
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("## Your scene"), "{md}");
    assert!(md.contains("`--precision auto` chooses **f64**"), "{md}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rep.join("report.json")).unwrap()).unwrap();
    let families = json["families"].as_array().unwrap();
    assert!(families.iter().any(|f| f["of_scene"] == true));
    assert_eq!(json["scene_choice"]["chosen"]["precision"], "f64");
    // Every family's generator names its seed or its scene.
    for f in families {
        let g = &f["generator"];
        assert!(g.get("seed").is_some() || g.get("scene").is_some(), "{g}");
    }
    // The plot: a PNG and an SVG of the same size that an SVG reader accepts.
    let png = image::open(rep.join("report.speed_error.png")).unwrap();
    let svg = std::fs::read(rep.join("report.speed_error.svg")).unwrap();
    let tree =
        resvg::usvg::Tree::from_data(&svg, &resvg::usvg::Options::default()).expect("valid SVG");
    assert_eq!(
        (tree.size().width(), tree.size().height()),
        (png.width() as f32, png.height() as f32)
    );
    // One marker per plotted row at least (a disc for each, a ring for each f32 row);
    // the shadow families are tables only.
    let rows: usize = families
        .iter()
        .filter(|f| f["stage"] != "shadow")
        .map(|f| f["rows"].as_array().unwrap().len())
        .sum();
    let circles = String::from_utf8_lossy(&svg).matches("<circle").count();
    assert!(circles >= rows, "{circles} circles for {rows} rows");
}

#[test]
fn bad_input_is_rejected_with_exit_2_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "[camera]\neye = [0, 0, 5]\ncoi = [0, 0, 5]\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("syntax.toml"), "[[sphere]\nradius = 1\n").unwrap();
    let before = snapshot(dir.path());
    for (args, expect) in [
        (vec!["report", "--scene", "bad.toml"], "bad.toml"),
        (vec!["report", "--scene", "syntax.toml"], "syntax.toml:1"),
        (vec!["report", "--scene", "missing.toml"], "missing.toml"),
        (vec!["report", "--form", "sphere.bogus"], "sphere.bogus"),
        (vec!["report", "--bogus"], "--bogus"),
        (vec!["reprot"], "reprot"),
        (vec!["report", "--stage", "render"], "--stage"),
    ] {
        let o = tracer(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
        assert!(!dir.path().join("out").exists(), "{args:?} wrote out/");
    }
    assert_eq!(snapshot(dir.path()), before);
    // An --out that is a file.
    std::fs::write(dir.path().join("file"), "keep").unwrap();
    let o = tracer(dir.path(), &["report", "--quick", "--out", "file"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.path().join("file")).unwrap(), b"keep");
}

#[test]
fn form_names_select_their_rows() {
    let report = quick(vec![FormName::SphereStable, FormName::RenderScalar]);
    let ids: std::collections::BTreeSet<&str> = report
        .families
        .iter()
        .flat_map(|f| f.rows.iter().map(|r| r.id.as_str()))
        .collect();
    assert_eq!(
        ids.into_iter().collect::<Vec<_>>(),
        ["render.scalar", "sphere.stable"]
    );
    assert!(FormName::Sphere.selects("sphere.press"));
    assert!(!FormName::Sphere.selects("slab.lecture"));
    assert!(!FormName::SpherePress.selects("sphere.press_other"));
}

/// The report opens with its conclusions, one line a family: which form and precision,
/// and why — chosen from the measured errors and counted operations, never a form that
/// decides a case wrong.
#[test]
fn the_report_opens_with_what_to_use_and_why() {
    let r = quick(Vec::new());
    let md = report::markdown(&r);
    let body = md
        .strip_prefix("# Speed against error\n\n## What to use\n")
        .unwrap_or_else(|| {
            panic!(
                "the report does not open with its conclusions:\n{}",
                &md[..300]
            )
        });
    let lines: Vec<&str> = body.lines().filter(|l| l.starts_with("- **")).collect();
    assert_eq!(lines.len(), r.families.len(), "one line a family");
    let line = |name: &str| {
        *lines
            .iter()
            .find(|l| l.starts_with(&format!("- **{name}**")))
            .unwrap_or_else(|| panic!("no conclusion for {name}"))
    };
    // Where the lecture's forms fail, the line says what to use instead and why.
    let far = line("far spheres");
    assert!(
        far.contains("in f32**") && !far.contains("**lecture in") && far.contains("false hits"),
        "{far}"
    );
    let edges = line("edges and corners");
    assert!(
        edges.contains("**robust in f32**") && edges.contains("edge or corner"),
        "{edges}"
    );
    assert!(
        line("huge ground spheres").contains(" in f64**"),
        "{}",
        line("huge ground spheres")
    );
    assert!(
        line("far eyes").contains("**camera in f32**"),
        "{}",
        line("far eyes")
    );
    // The chosen row decides every case right.
    for f in &r.families {
        if let Some(chosen) = report::advice::choose(f) {
            assert!(
                report::advice::decides_right(f, chosen),
                "{}: {}",
                f.name,
                chosen.id
            );
        }
    }
    // Under --quick the speeds say they are indicative.
    assert!(
        md.contains("**Speeds are indicative only**"),
        "no warning under --quick"
    );
    assert!(md.contains("| M tests/s (indicative) |"));
    assert!(md.contains("| M rays/s (indicative) |"));
}

/// The plot's Pareto front runs only through forms that decide every case right.
#[test]
fn the_pareto_front_leaves_out_forms_with_wrong_verdicts() {
    let r = quick(Vec::new());
    let far = family(&r, "far spheres");
    let lecture = row(far, "sphere.lecture", "f32");
    assert!(hits(lecture).false_hits > 0, "the case the test stands on");
    let front = report::plot::pareto_front(far);
    assert!(!front.is_empty());
    assert!(
        front.iter().all(|r| report::advice::decides_right(far, r)),
        "{:?}",
        front
            .iter()
            .map(|r| (&r.id, r.precision))
            .collect::<Vec<_>>()
    );
    let edges = family(&r, "edges and corners");
    assert!(
        report::plot::pareto_front(edges)
            .iter()
            .all(|r| r.id == "slab.robust"),
        "the lecture slab form misses edges"
    );
}

/// The transform families: far from the origin the lecture's homogeneous `M⁻¹·(e, 1)`
/// loses digits that `A⁻¹(e − c)` keeps; a flat ellipsoid's world-space quadric holds
/// numbers `κ²` apart and is worse still; the robust form gives no false verdict outside
/// the band, in any family, at either precision.
#[test]
fn the_transform_families_separate_the_forms() {
    let report = quick(vec![FormName::Transform]);
    let p99 = |f: &Family, id: &str, p: &str| hits(row(f, id, p)).t_relative_error.p99;
    let far = family(&report, "far transformed objects");
    assert!(
        p99(far, "transform.lecture", "f32") > 100.0 * p99(far, "transform.robust", "f32"),
        "far: lecture {} robust {}",
        p99(far, "transform.lecture", "f32"),
        p99(far, "transform.robust", "f32")
    );
    let flat = family(&report, "flat ellipsoids");
    assert!(p99(flat, "transform.quadric", "f32") > 100.0 * p99(flat, "transform.robust", "f32"));
    assert!(p99(flat, "transform.quadric", "f64") > 100.0 * p99(flat, "transform.robust", "f64"));
    for f in report.families.iter().filter(|f| f.stage == "transform") {
        assert_eq!(f.cases, 2000);
        for p in ["f32", "f64"] {
            let r = hits(row(f, "transform.robust", p));
            assert_eq!((r.false_hits, r.false_misses), (0, 0), "{} {p}", f.name);
            // Within a few thousand ulps even on a flat ellipsoid (κ = 10³).
            assert!(
                r.t_relative_error.max < 1e-4,
                "{} {p}: {}",
                f.name,
                r.t_relative_error.max
            );
        }
    }
    assert_eq!(
        report
            .families
            .iter()
            .filter(|f| f.stage == "transform")
            .count(),
        4
    );
    // The normal: the robust form's within 1e-9° in f64 and 0.01° in f32 (the rounding
    // of A⁻ᵀ and of the hit); far away the lecture's t error tilts its normal 100 times
    // more; the flat ellipsoid's quadric gradient, κ² = 10⁶ apart, is the worst in f32.
    let normal = |f: &Family, id: &str, p: &str| row(f, id, p).normal_degrees.unwrap();
    for f in report.families.iter().filter(|f| f.stage == "transform") {
        for (p, most) in [("f32", 1e-2), ("f64", 1e-9)] {
            let n = normal(f, "transform.robust", p);
            assert!(n.count > 0 && n.max < most, "{} {p}: {n:?}", f.name);
        }
    }
    assert!(
        normal(far, "transform.lecture", "f32").p99
            > 100.0 * normal(far, "transform.robust", "f32").p99
    );
    assert!(
        normal(flat, "transform.quadric", "f32").p99
            > 10.0 * normal(flat, "transform.robust", "f32").p99
    );
}
