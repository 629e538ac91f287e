//! `--stage shadow`: the ways to start a shadow ray judged against a reference one
//! precision higher — the fixed epsilon fails far from the origin and on tiny scenes, the
//! derived offset does not (but for the cases `docs/shadow.md` names); the stage's
//! "derived" is the renderer's own shadow ray; its files are the same on every kernel and
//! thread count.
#![allow(non_snake_case)] // the lecture's symbols: D, N

mod common;

use common::*;
use tracer::precision::Vector3;
use tracer::scene::Scene;
use tracer::shading::lit_trace;
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::render::{RenderScene, closest_hit, hit_normal};
use tracer::stages::shadow::{
    Counts, Method, ShadedHit, Truth, hard_scenes, hard_table, integer_ulps_origin, judge_hard,
    method_blocked, method_ray, reference_truth,
};

fn acne_and_leaks(c: &Counts, m: Method) -> (u64, u64) {
    let x = c.of(m);
    (x.acne, x.leaks)
}

#[test]
fn the_fixed_epsilon_fails_far_and_tiny_and_the_derived_offset_does_not() {
    let table = hard_table();
    assert_eq!(table.len(), hard_scenes().len());
    let row = |name: &str| {
        table
            .iter()
            .find(|(h, ..)| h.name == name)
            .unwrap_or_else(|| panic!("no hard scene {name}"))
    };
    for (h, f32c, f64c) in &table {
        for (p, c) in [("f32", f32c), ("f64", f64c)] {
            eprintln!(
                "{} {p}: judged {} shadowed {} | {}",
                h.name,
                c.judged,
                c.shadowed,
                Method::ALL
                    .iter()
                    .map(|&m| format!("{} {:?}", m.id(), acne_and_leaks(c, m)))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            // Every scene has shadows, and most pairs are judged.
            assert!(c.shadowed > 0 || h.name == "far 1e6", "{} {p}", h.name);
            assert!(c.judged * 10 > c.pairs * 6, "{} {p}: {c:?}", h.name);
            // From p itself, a third of the lit points or more are acne, everywhere.
            let (acne, _) = acne_and_leaks(c, Method::None);
            assert!(acne * 3 > c.lit, "{} {p}: no offset, {acne} acne", h.name);
        }
        // In f64 the derived offset is right on every hard scene.
        assert_eq!(
            acne_and_leaks(f64c, Method::Derived),
            (0, 0),
            "{} in f64",
            h.name
        );
    }
    // Tiny: t > 1e-3 skips every occluder, in both precisions; the derived offset none.
    let (_, tiny32, tiny64) = row("tiny 1e-4");
    for c in [tiny32, tiny64] {
        let (_, leaks) = acne_and_leaks(c, Method::TMin3);
        assert_eq!(leaks, c.shadowed, "every shadow leaks through t > 1e-3");
        assert_eq!(acne_and_leaks(c, Method::Derived), (0, 0));
    }
    // Far: t > 1e-3 is acne in f32 from 1e4 on; t > 1e-4 already at 1e4.
    let (_, far4, _) = row("far 1e4");
    let (_, far6, _) = row("far 1e6");
    assert!(acne_and_leaks(far4, Method::TMin3).0 > 0);
    assert!(acne_and_leaks(far4, Method::TMin4).0 > 100);
    assert!(acne_and_leaks(far6, Method::TMin3).0 > 50);
    // The derived offset in f32: none anywhere but at 1e4, where the offset (77 ulps of
    // the coordinates) moves a grazing ray past a sphere's silhouette or into the sphere
    // it touches — a few pairs in a thousand, as docs/shadow.md says.
    for (h, c, _) in &table {
        let (acne, leaks) = acne_and_leaks(c, Method::Derived);
        if h.name == "far 1e4" {
            assert!(
                (acne + leaks) * 200 < c.judged,
                "{acne} {leaks} of {}",
                c.judged
            );
        } else {
            assert_eq!((acne, leaks), (0, 0), "{} in f32", h.name);
        }
    }
    // A fixed offset along N: acne far away, leaks on the tiny scene.
    assert!(acne_and_leaks(far4, Method::Normal).0 > 1000);
    assert!(acne_and_leaks(tiny32, Method::Normal).1 > 10);
}

#[test]
fn the_derived_method_is_the_renderers_shadow_ray() {
    // On every hard scene, for every pixel and light: the stage's "derived" ray has the
    // origin and direction of the lit colour's own shadow ray, and the same verdict.
    for h in hard_scenes() {
        let scene = Scene::parse(&h.name, &h.toml).unwrap();
        let c = &scene.camera;
        let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
        let plane = ImagePlane::<f32>::new(c, &frame);
        let rs = RenderScene::<f32>::new(&scene);
        let mut compared = 0;
        for j in (0..plane.Y).step_by(3) {
            for i in (0..plane.X).step_by(3) {
                let D = direction_camera(&plane, i, j);
                let Some((t, id)) = closest_hit(&rs, plane.e, D) else {
                    continue;
                };
                let N = hit_normal(&rs, plane.e, D, t, id);
                let trace = lit_trace(&rs, plane.e, D, t, id, N);
                let hit = ShadedHit::new(&rs, plane.e, D, t, id);
                for (term, light) in trace.lights.iter().zip(&rs.lights) {
                    let ours = method_ray(Method::Derived, &hit, light);
                    assert_eq!(ours.map(|(r, _)| r.origin.to_array()), term.origin);
                    if let Some((ray, t_min)) = ours {
                        assert_eq!(ray.direction.to_array(), term.direction.unwrap());
                        assert_eq!(method_blocked(&rs, &ray, t_min), term.blocked_by.is_some());
                        compared += 1;
                    }
                }
            }
        }
        assert!(compared > 200, "{}: {compared}", h.name);
    }
}

#[test]
fn the_reference_sees_a_leak_and_a_self_hit_for_what_they_are() {
    // A floor and a plate 1e-5 thick 1e-4 above it, the light straight above: a floor
    // point under the plate is in shadow; t > 1e-3 misses the plate (a leak), the
    // derived offset does not.
    let text = "shading = \"phong\"\n[camera]\neye = [0.3, 2, 0.001]\ncoi = [0.3, 0, 0]\nup = [0, 0, -1]\nfov_y = 10\nresolution = [16, 16]\n\
                [[light]]\nkind = \"point\"\nposition = [0, 10, 0]\n\
                [[box]]\nmin = [-1, -0.1, -1]\nmax = [1, 0, 1]\n\
                [[box]]\nmin = [-0.5, 0.0001, -0.5]\nmax = [0.5, 0.00011, 0.5]\n";
    let scene = Scene::parse("plate", text).unwrap();
    let rs = RenderScene::<f32>::new(&scene);
    let reference = rs.widen();
    let D = <f32 as tracer::precision::Real>::V3::from_dvec3(glam::DVec3::new(0.0, -1.0, 0.0));
    // A floor point beside the plate: lit.
    let e_out = <f32 as tracer::precision::Real>::V3::from_dvec3(glam::DVec3::new(0.7, 1.0, 0.1));
    let (t, id) = closest_hit(&rs, e_out, D).unwrap();
    assert_eq!(id, 0, "the floor");
    let lit = ShadedHit::new(&rs, e_out, D, t, id);
    assert_eq!(reference_truth(&reference, &lit, &rs.lights[0]), Truth::Lit);
    // Under the plate: a floor point seen from between the floor and the plate.
    let below =
        <f32 as tracer::precision::Real>::V3::from_dvec3(glam::DVec3::new(0.2, 0.00005, 0.1));
    let slant =
        <f32 as tracer::precision::Real>::V3::from_dvec3(glam::DVec3::new(0.0, -0.00005, 0.01));
    let (t, id) = closest_hit(&rs, below, slant).unwrap();
    assert_eq!(id, 0);
    let under = ShadedHit::new(&rs, below, slant, t, id);
    let light = &rs.lights[0];
    assert_eq!(reference_truth(&reference, &under, light), Truth::Shadowed);
    let verdict = |m| {
        let (ray, t_min) = method_ray(m, &under, light).unwrap();
        method_blocked(&rs, &ray, t_min)
    };
    assert!(!verdict(Method::TMin3), "t > 1e-3 skips the plate");
    assert!(verdict(Method::Derived), "the derived offset does not");
    assert!(
        verdict(Method::TMin4),
        "the plate is 1e-4 above: t > 1e-4 still meets it"
    );
}

#[test]
fn a_lone_object_of_every_kind_is_never_in_shadow_by_the_reference() {
    // Nothing can shadow a lone convex object lit from outside: the reference must find
    // every judged pair lit (a review found an oriented box "in shadow" of itself, its
    // placed test having ignored the least t), and the derived offset has no acne.
    let scene = |object: &str| {
        format!(
            "shading = \"phong\"\n[camera]\neye = [3, 2, 4]\ncoi = [0, 0, 0]\nfov_y = 40\nresolution = [48, 48]\n\
             [[light]]\nkind = \"point\"\nposition = [2, 5, 3]\n\
             [[light]]\nkind = \"directional\"\ndirection = [-1, -0.2, -0.5]\n{object}"
        )
    };
    for object in [
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
        "[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n",
        "[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\ntransform = { rotate = { axis = [0.3, 1, 0.2], angle = 30 }, scale = [1, 0.5, 1.2] }\n",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [1.5, 0.4, 1] }\n",
        "[[cylinder]]\nradius = 0.8\nheight = 1.5\n",
        "[[cone]]\nbottom_radius = 1\nheight = 1.5\n",
    ] {
        let h = tracer::stages::shadow::HardScene {
            name: "lone".into(),
            description: String::new(),
            toml: scene(object),
        };
        for (p, c) in [
            ("f32", judge_hard::<f32>(&h).counts),
            ("f64", judge_hard::<f64>(&h).counts),
        ] {
            assert!(c.judged > 500, "{object} {p}: {c:?}");
            assert_eq!(c.shadowed, 0, "{object} {p}: {c:?}");
            assert_eq!(acne_and_leaks(&c, Method::Derived), (0, 0), "{object} {p}");
            assert!(
                acne_and_leaks(&c, Method::None).0 > 0,
                "{object} {p}: no acne from p"
            );
        }
    }
}

#[test]
fn integer_ulps_are_wachter_and_binders_offsets() {
    type V = <f32 as tracer::precision::Real>::V3;
    // 1 moved 256 ulps along +x: 1 + 256·2⁻²³; y within 1/32 of 0 moved by N/65536.
    let o = integer_ulps_origin::<f32>(V::new(1.0, 0.01, -2.0), V::new(1.0, 0.0, 0.0));
    assert_eq!(o.axis(0), 1.0 + 256.0 * f32::EPSILON);
    assert_eq!(o.axis(1), 0.01);
    assert_eq!(o.axis(2), -2.0);
    let n = glam::DVec3::new(0.6, 0.8, 0.0);
    let o = integer_ulps_origin::<f32>(V::new(-4.0, 0.02, 8.0), V::from_dvec3(n));
    // −4 moved ⌊256·0.6⌋ = 153 ulps the way N points (+x): its magnitude's bits less 153.
    assert_eq!(o.axis(0), f32::from_bits((-4.0f32).to_bits() - 153));
    assert_eq!(o.axis(1), 0.02 + 0.8 / 65536.0);
    assert_eq!(o.axis(2), 8.0);
    // A negative N component: 256·(−0.6) truncates to −153, and 8 moves towards −∞.
    let o = integer_ulps_origin::<f32>(V::new(1.0, 0.0, 8.0), V::new(0.0, 0.8, -0.6));
    assert_eq!(o.axis(2), f32::from_bits(8.0f32.to_bits() - 153));
    // f64: the same 256 ulps of an f64, and the near-zero step 2⁻²⁹ times f32's.
    type W = <f64 as tracer::precision::Real>::V3;
    let o = integer_ulps_origin::<f64>(W::new(1.0, 0.01, -2.0), W::new(1.0, 0.0, 1.0));
    assert_eq!(o.axis(0), f64::from_bits(1.0f64.to_bits() + 256));
    assert_eq!(o.axis(1), 0.01);
    assert_eq!(o.axis(2), f64::from_bits((-2.0f64).to_bits() - 256));
    let o = integer_ulps_origin::<f64>(W::new(0.001, 0.0, 0.0), W::new(1.0, 0.0, 0.0));
    assert_eq!(o.axis(0), 0.001 + 2f64.powi(-16) * 2f64.powi(-29));
}

#[test]
fn the_stage_writes_its_files_the_same_on_every_kernel_and_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/shadow_far.toml");
    let scene = scene.to_str().unwrap();
    let mut first: Option<Vec<(std::path::PathBuf, Vec<u8>)>> = None;
    for (threads, kernel) in [("1", "scalar"), ("2", "auto"), ("2", "scalar")] {
        let out = dir.path().join(format!("out-{threads}-{kernel}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args([
                "--stage",
                "shadow",
                "--scene",
                scene,
                "--precision",
                "f32",
                "--kernel",
                kernel,
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let files: Vec<_> = snapshot(&out)
            .into_iter()
            .map(|(p, b)| (p.strip_prefix(&out).unwrap().to_path_buf(), b))
            .collect();
        let names: Vec<_> = files.iter().map(|(p, _)| p.display().to_string()).collect();
        assert_eq!(
            names,
            [
                "shadow.acne.exr",
                "shadow.acne.png",
                "shadow.json",
                "shadow.offset.png"
            ]
        );
        match &first {
            None => first = Some(files),
            Some(f) => assert!(f == &files, "{threads} threads, {kernel}: files differ"),
        }
    }
    let out = dir.path().join("out-1-scalar");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("shadow.json")).unwrap()).unwrap();
    assert_eq!(v["renderer"], "derived");
    assert_eq!(v["precision"], "f32");
    assert_eq!(v["reference"], "f64");
    let methods = &v["scene"]["methods"];
    assert!(methods["none"]["acne"].as_u64().unwrap() > 1000);
    assert!(methods["t_min_1e-3"]["acne"].as_u64().unwrap() > 0);
    assert_eq!(v["hard"].as_array().unwrap().len(), hard_scenes().len());
    assert_eq!(v["case"]["source"], "acne without an offset");
    // The EXR: a class per method and δ, with acne (4) or both (6) where the JSON counts it.
    let (channels, (w, h)) = exr_channels(&out.join("shadow.acne.exr"));
    assert_eq!((w, h), (160, 120));
    assert!(channels.iter().any(|c| c == "derived") && channels.iter().any(|c| c == "delta"));
    let none = exr_channel(&out.join("shadow.acne.exr"), "none");
    assert!(none.iter().filter(|&&c| c == 4.0 || c == 6.0).count() > 1000);
    // --pixel chooses the figure's hit.
    let o = tracer(
        dir.path(),
        &[
            "--stage", "shadow", "--scene", scene, "--pixel", "80,40", "--out", "px",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("px/shadow.json")).unwrap()).unwrap();
    assert_eq!(v["case"]["source"], "pixel");
    assert_eq!(v["case"]["pixel"], serde_json::json!([80, 40]));
}

#[test]
fn the_docs_table_is_the_committed_runs_counts() {
    // docs/shadow.md's table, row by row, from docs/figures/shadow/shadow.json, which
    // `tracer figures --check` keeps equal to what the stage writes today.
    let page = std::fs::read_to_string(repo("docs/shadow.md")).unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(repo("docs/figures/shadow/shadow.json")).unwrap())
            .unwrap();
    let hard = v["hard"].as_array().unwrap();
    assert_eq!(hard.len(), hard_scenes().len());
    for h in hard {
        for p in ["f32", "f64"] {
            let c = &h[p];
            let cells: Vec<String> = Method::ALL
                .iter()
                .map(|m| {
                    let x = &c["methods"][m.id()];
                    let (a, l) = (x["acne"].as_u64().unwrap(), x["leaks"].as_u64().unwrap());
                    if a + l == 0 {
                        "**0 / 0**".to_string()
                    } else {
                        format!("{a} / {l}")
                    }
                })
                .collect();
            let line = format!(
                "| {} | {p} | {} ({}) | {} |",
                h["name"].as_str().unwrap(),
                c["judged"],
                c["shadowed"],
                cells.join(" | ")
            );
            assert!(page.contains(&line), "docs/shadow.md lacks: {line}");
        }
    }
}
