//! Lit shading (`shading = "phong"`): the shadow ray's offset origin against acne far
//! from the origin and against leaks under a thin slab, no NaN from hard lights, the same
//! files on every kernel and thread count, and bad lights and materials rejected at their
//! line and column.
#![allow(non_snake_case)] // the lecture's symbols: D, N, L.

mod common;

use common::*;
use tracer::arch::{Element, Isa};
use tracer::precision::Vector3;
use tracer::scene::{Light, LightKind, Scene};
use tracer::shading::{blocked, faces_point, offset_distance, shadow_ray};
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::render::bvh::{Bvh, MARGIN_ULPS};
use tracer::stages::render::{
    Kernel, LIT_BLOCK, RenderScene, Shader, closest_hit, hit_normal, trace, trace_pixel,
};

/// A camera ray's hit as the lit pass sees it: the ray's `D`, its `t` and object, the
/// point `p = e + t·D` and the unit normal turned to face the eye, in `f64`.
struct FacingHit<T: Element> {
    D: <T as tracer::precision::Real>::V3,
    t: T,
    id: usize,
    p: glam::DVec3,
    N: glam::DVec3,
}

/// The hit of pixel `(i, j)`, if its ray hits.
fn facing_hit<T: Element>(
    rs: &RenderScene<T>,
    plane: &ImagePlane<T>,
    i: u32,
    j: u32,
) -> Option<FacingHit<T>> {
    let D = direction_camera(plane, i, j);
    let (t, id) = closest_hit(rs, plane.e, D)?;
    let mut N = hit_normal(rs, plane.e, D, t, id).to_dvec3();
    if N.dot(D.to_dvec3()) > 0.0 {
        N = -N;
    }
    let p = (plane.e + D * t).to_dvec3();
    Some(FacingHit { D, t, id, p, N })
}

/// For every pixel that hits, and every light that faces the hit: whether its shadow
/// ray, from the origin moved by `delta(offset)`, is blocked. Returns (lit tests, blocked).
fn shadow_counts<T: Element>(text: &str, offset: impl Fn(f64) -> f64) -> (usize, usize) {
    let scene = Scene::parse("shadow", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    let (mut tests, mut hit) = (0, 0);
    for j in 0..plane.Y {
        for i in 0..plane.X {
            let Some(FacingHit { D, t, id, p, N }) = facing_hit(&rs, &plane, i, j) else {
                continue;
            };
            let delta = offset(offset_distance(&rs, plane.e, D, t, id));
            for light in &rs.lights {
                if let Some(ray) = shadow_ray(p, N, delta, light) {
                    tests += 1;
                    hit += usize::from(blocked(&rs, &ray));
                }
            }
        }
    }
    (tests, hit)
}

/// A unit sphere at `(X, X/2, −X/3)` seen from 5 away, lit by point lights on every side
/// (grazing ones too) and a directional light: nothing else in the scene, so every
/// blocked shadow ray is acne.
fn lone_sphere(X: f64) -> String {
    lone_object(X, "[[sphere]]\ncenter = {c}\nradius = 1\n")
}

/// [`lone_sphere`] with any object, `{c}` in `object` standing for its centre.
fn lone_object(X: f64, object: &str) -> String {
    let c = [X, X / 2.0, -X / 3.0];
    let mut text = format!(
        "shading = \"phong\"\n[camera]\neye = [{}, {}, {}]\ncoi = [{}, {}, {}]\nfov_y = 30\nresolution = [96, 96]\n",
        c[0],
        c[1],
        c[2] + 5.0,
        c[0],
        c[1],
        c[2]
    );
    for d in [
        [3.0, 0.0, 0.0],
        [0.0, 3.0, 0.5],
        [-3.0, 1.0, 1.0],
        [0.0, -3.0, 2.0],
        [1.0, 1.0, 3.0],
        [0.0, 0.0, -3.0],
    ] {
        text.push_str(&format!(
            "[[light]]\nkind = \"point\"\nposition = [{}, {}, {}]\nintensity = 0.2\n",
            c[0] + d[0],
            c[1] + d[1],
            c[2] + d[2]
        ));
    }
    text.push_str("[[light]]\nkind = \"directional\"\ndirection = [-1, -0.3, -0.2]\n");
    text.push_str(&object.replace("{c}", &format!("[{}, {}, {}]", c[0], c[1], c[2])));
    text
}

#[test]
fn no_acne_on_any_kind_of_object_far_from_the_origin() {
    // Each object about the origin, moved to `{c}` by its transform's last step.
    let kinds = [
        "[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [2, 0.3, 1], rotate = { axis = [1, 2, 3], angle = 40 }, translate = {c} }\n",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransform = { scale = [1.5, 0.001, 1.5], rotate = { axis = [1, 0, 1], angle = 30 }, translate = {c} }\n",
        "[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\ntransform = { scale = [1.5, 0.5, 1], rotate = { axis = [0, 1, 1], angle = 25 }, translate = {c} }\n",
        "[[cylinder]]\nradius = 0.8\nheight = 1.5\ntransform = { rotate = { axis = [1, 0, 0], angle = 50 }, translate = {c} }\n",
        "[[cone]]\nbottom_radius = 0.9\nheight = 1.8\ntransform = { rotate = { axis = [1, 0, 1], angle = 35 }, translate = {c} }\n",
    ];
    for X in [0.0, 1e3, 1e5] {
        for kind in kinds {
            // The plain box is moved by its corners.
            let object = if kind.contains("transform") {
                kind.to_string()
            } else {
                let c = [X, X / 2.0, -X / 3.0];
                format!(
                    "[[box]]\nmin = [{}, {}, {}]\nmax = [{}, {}, {}]\n",
                    c[0] - 1.0,
                    c[1] - 1.0,
                    c[2] - 1.0,
                    c[0] + 1.0,
                    c[1] + 1.0,
                    c[2] + 1.0
                )
            };
            let text = lone_object(X, &object);
            if let Err(e) = Scene::parse("k", &text) {
                panic!("{e}\n{text}");
            }
            let (tests, acne) = shadow_counts::<f32>(&text, |d| d);
            assert!(tests > 1000, "{X:e} {kind}: {tests}");
            assert_eq!(acne, 0, "f32, {X:e}: {acne} of {tests} acne on {kind}");
            let (_, acne64) = shadow_counts::<f64>(&text, |d| d);
            assert_eq!(acne64, 0, "f64, {X:e}: acne on {kind}");
        }
    }
}

/// `faces_point`, where it decides, decides as `shadow_ray` does: on lights at every
/// scale and distance, and on lights in the surface's plane up to a few ulps either side
/// (where it must leave the decision to `shadow_ray`, and does so often).
#[test]
fn the_facing_test_without_a_square_root_is_the_shadow_rays() {
    let mut rng = Rng(681);
    let (mut decided, mut left) = (0, 0);
    for case in 0..200_000 {
        let unit = |rng: &mut Rng| {
            glam::DVec3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            )
            .normalize()
        };
        let N = unit(&mut rng);
        let p = unit(&mut rng) * 10f64.powf(rng.uniform(-3.0, 6.0));
        let dist = 10f64.powf(rng.uniform(-8.0, 8.0));
        let mut t = unit(&mut rng) * dist;
        if case % 2 == 0 {
            // Into the tangent plane, then off it by a few ulps of the distance.
            t -= N * t.dot(N);
            t += N * (dist * f64::EPSILON * rng.uniform(-8.0, 8.0));
        }
        let light = Light {
            kind: LightKind::Point { location: p + t },
            color: glam::DVec3::ONE,
            intensity: 1.0,
        };
        let location = p + t;
        let sends = shadow_ray(p, N, 1e-9, &light).is_some();
        match faces_point(N, location - p) {
            Some(f) => {
                assert_eq!(f, sends, "N {N:?} p {p:?} light {location:?}");
                decided += 1;
            }
            None => left += 1,
        }
    }
    assert!(
        decided > 150_000 && left > 1_000,
        "{decided} decided, {left} left"
    );
}

#[test]
fn the_offset_origin_has_no_acne_far_from_the_origin() {
    let mut without = Vec::new();
    for X in [0.0, 1e2, 1e4, 1e5] {
        let text = lone_sphere(X);
        let (tests, acne) = shadow_counts::<f32>(&text, |d| d);
        assert!(tests > 10_000, "{X}: {tests} shadow rays");
        assert_eq!(
            acne, 0,
            "f32, sphere {X:e} from the origin: {acne} of {tests} acne"
        );
        let (_, acne64) = shadow_counts::<f64>(&text, |d| d);
        assert_eq!(acne64, 0, "f64, sphere {X:e} from the origin");
        without.push(shadow_counts::<f32>(&text, |_| 0.0));
    }
    let (tests, acne) = shadow_counts::<f64>(&lone_sphere(9e5), |d| d);
    assert_eq!(acne, 0, "f64, 9e5 from the origin: {acne} of {tests}");
    // The same rays from the hit point itself: acne, and more of it far away.
    eprintln!("acne with no offset, f32, at 0, 1e2, 1e4, 1e5: {without:?}");
    let far = without.last().unwrap();
    assert!(far.1 * 10 > far.0, "no offset at 1e5 in f32: {far:?}");
}

/// A floor, and a slab `thickness` thick 1 above it, lit from high up and to the side,
/// moved `X` from the origin: part of the floor the camera sees is in the slab's shadow.
fn slab_over_floor(X: f64, thickness: f64) -> String {
    format!(
        "shading = \"phong\"\n[camera]\neye = [{X}, 6, 0.001]\ncoi = [{X}, 0, 0]\nup = [0, 0, -1]\nfov_y = 60\nresolution = [64, 64]\n\
         [[light]]\nkind = \"point\"\nposition = [{}, 50, 0]\n\
         [[box]]\nmin = [{}, 1, -1]\nmax = [{}, {}, 1]\n\
         [[box]]\nmin = [{}, -1, -5]\nmax = [{}, 0, 5]\n",
        X + 30.0,
        X - 1.0,
        X + 1.0,
        1.0 + thickness,
        X - 5.0,
        X + 5.0
    )
}

#[test]
fn a_thin_slab_still_casts_its_shadow() {
    // Floor points whose line to the light crosses the slab (the light is 30 to the side
    // and 50 up: the line moves 0.6 in x on its way up to the slab): blocked.
    for (X, thickness) in [(0.0, 1e-3), (0.0, 1e-5)] {
        let text = slab_over_floor(X, thickness);
        let scene = Scene::parse("slab", &text).unwrap();
        let rs = RenderScene::<f32>::new(&scene);
        let light = rs.lights[0];
        let mut under = 0;
        for xi in -8..=8 {
            for zi in -8..=8 {
                let p = glam::DVec3::new(X - 0.6 + f64::from(xi) * 0.1, 0.0, f64::from(zi) * 0.1);
                let ray = shadow_ray(p, glam::DVec3::Y, 1e-6, &light).unwrap();
                assert!(blocked(&rs, &ray), "light leaks through the slab at {p}");
                under += 1;
            }
        }
        assert_eq!(under, 289);
    }
    // The render's own shadow rays: the offset of a floor hit is far below the gap.
    let text = slab_over_floor(0.0, 1e-3);
    let (tests, hit) = shadow_counts::<f32>(&text, |d| {
        assert!(d < 1e-3, "offset {d}");
        d
    });
    assert!(
        hit > 0 && hit < tests,
        "{hit} of {tests} shadow rays blocked"
    );
    let (tests64, hit64) = shadow_counts::<f64>(&slab_over_floor(1e5, 1e-3), |d| d);
    assert!(
        hit64 > 0 && hit64 < tests64,
        "f64 at 1e5: {hit64} of {tests64}"
    );
}

/// Every pixel's lit colour: finite and not negative.
fn all_finite<T: Element>(text: &str) {
    let scene = Scene::parse("hard", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    let mut lit = 0;
    for j in 0..plane.Y {
        for i in 0..plane.X {
            let s = trace_pixel(&rs, &plane, i, j);
            assert!(
                s.rgb.iter().all(|x| x.is_finite() && *x >= 0.0),
                "pixel ({i}, {j}): {:?}",
                s.rgb
            );
            lit += usize::from(s.id >= 0);
        }
    }
    assert!(lit > 0);
}

#[test]
fn hard_lights_give_no_nan() {
    let base = "shading = \"phong\"\n[camera]\neye = [0, 0, 5]\nresolution = [48, 32]\n\
                [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nspecular = [1, 1, 1]\nshininess = 0\n\
                [[box]]\nmin = [-3, -2, -3]\nmax = [3, -1, 3]\nspecular = [0.5, 0.5, 0.5]\nshininess = 1\n";
    for light in [
        // Inside the sphere.
        "[[light]]\nkind = \"point\"\nposition = [0, 0, 0]\n",
        // On the sphere's surface, and on the floor.
        "[[light]]\nkind = \"point\"\nposition = [0, 1, 0]\n[[light]]\nkind = \"point\"\nposition = [2, -1, 0]\n",
        // Grazing the floor, and along it.
        "[[light]]\nkind = \"directional\"\ndirection = [1, -1e-9, 0]\n[[light]]\nkind = \"directional\"\ndirection = [1, 0, 0]\n",
        // A spot at the eye, its cone a needle.
        "[[light]]\nkind = \"spot\"\nposition = [0, 0, 5]\ndirection = [0, 0, -1]\ncut_off = 1e-6\ndrop_off = 1\n",
        // At the camera's eye, a light of intensity 0.
        "[[light]]\nkind = \"point\"\nposition = [0, 0, 5]\nintensity = 0\n",
    ] {
        let text = format!("{base}{light}");
        all_finite::<f32>(&text);
        all_finite::<f64>(&text);
    }
}

#[test]
fn lit_renders_are_the_same_on_every_kernel_and_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let files = |out: &str| {
        ["render.png", "render.exr"].map(|f| std::fs::read(dir.path().join(out).join(f)).unwrap())
    };
    let scene = repo("scenes/iv/lit_table.iv");
    let scene = scene.to_str().unwrap();
    let mut runs = Vec::new();
    for (k, (kernel, threads)) in [("auto", "2"), ("scalar", "1"), ("auto", "3")]
        .into_iter()
        .enumerate()
    {
        let out = format!("o{k}");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .current_dir(dir.path())
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "--scene",
                scene,
                "--shading",
                "phong",
                "--stage",
                "render",
                "--size",
                "160x120",
                "--kernel",
                kernel,
                "--out",
                &out,
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        runs.push(files(&out));
    }
    assert!(
        runs[0] == runs[1] && runs[0] == runs[2],
        "the lit files differ"
    );
    // And lit is not flat: the same run with the lab's shading differs.
    let o = tracer(
        dir.path(),
        &[
            "--scene", scene, "--stage", "render", "--size", "160x120", "--out", "flat",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(files("flat")[0] != runs[0][0]);
}

#[test]
fn bad_lights_and_materials_are_errors_at_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let toml = |body: &str| {
        format!("shading = \"phong\"\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n{body}")
    };
    for (body, want) in [
        ("[[light]]\nkind = \"point\"\nintensity = -1\n", ":7:13"),
        ("[[light]]\nkind = \"point\"\nintensity = nan\n", ":7:13"),
        (
            "[[light]]\nkind = \"directional\"\ndirection = [0, 0, 0]\n",
            ":7:13",
        ),
        ("[[light]]\nkind = \"spot\"\ncut_off = 95\n", ":7:11"),
        ("[[light]]\nkind = \"spot\"\ncut_off = 0\n", ":7:11"),
        ("[[light]]\nkind = \"lamp\"\n", ":6:8"),
        ("[[light]]\nposition = [0, 1, 0]\n", ":5:1"),
        (
            "[[light]]\nkind = \"point\"\ndirection = [0, 1, 0]\n",
            ":7:13",
        ),
        ("shininess = 2\n", ":5:13"),
        ("specular = [0.5, -1, 0]\n", ":5:18"),
        ("transparency = 2\n", ":5:16"),
        ("ior = 0\n", ":5:7"),
        ("ior = nan\n", ":5:7"),
        ("reflect = [2, 0, 0]\n", ":5:11"),
    ] {
        let err = rejected_scene(dir.path(), "bad.toml", &toml(body), &[]);
        assert!(err.contains(&format!("bad.toml{want}")), "{body:?}: {err}");
    }
    let many: String = (0..65).map(|_| "[[light]]\nkind = \"point\"\n").collect();
    let err = rejected_scene(dir.path(), "bad.toml", &toml(&many), &[]);
    assert!(err.contains("at most 64"), "{err}");

    let iv = |body: &str| format!("#Inventor V2.0 ascii\n{body}\nSphere {{ }}\n");
    for (body, want) in [
        ("PointLight { intensity -2 }", ":2:"),
        ("DirectionalLight { direction 0 0 0 }", ":2:"),
        ("SpotLight { cutOffAngle 2 }", ":2:"),
        ("SpotLight { dropOffRate 1.5 }", ":2:"),
        ("Material { shininess 1.5 }", ":2:"),
        ("Material { specularColor 1 nan 0 }", ":2:"),
        ("Material { transparency 1.5 }", ":2:"),
        (
            "Scale { scaleFactor 0 0 0 } DirectionalLight { direction 0 0 -1 }",
            ":2:",
        ),
    ] {
        let err = rejected_scene(dir.path(), "bad.iv", &iv(body), &[]);
        assert!(err.contains(&format!("bad.iv{want}")), "{body:?}: {err}");
    }
    // Scales that each pass but overflow together (a review found the light kept, at NaN).
    let body = "Scale { scaleFactor 1e6 1e6 1e6 } ".repeat(60) + "PointLight { location 0 0 0 }";
    let err = rejected_scene(dir.path(), "bad.iv", &iv(&body), &[]);
    assert!(
        err.contains("bad.iv:2:") && err.contains("overflows"),
        "{err}"
    );
}

/// A crowded lit scene `X` from the origin: spheres, boxes, ellipsoids and cylinders
/// touching and overlapping, lights among them and grazing them.
fn crowded(seed: u64, X: f64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut t = format!(
        "shading = \"phong\"\n[camera]\neye = [{}, 1, 7]\ncoi = [{X}, 0, 0]\nfov_y = 50\nresolution = [40, 30]\n",
        X + rng.uniform(-2.0, 2.0)
    );
    let p = |rng: &mut Rng, s: f64| {
        format!(
            "[{}, {}, {}]",
            X + rng.uniform(-s, s),
            rng.uniform(-s, s),
            rng.uniform(-s, s)
        )
    };
    for _ in 0..3 {
        t.push_str(&format!(
            "[[light]]\nkind = \"point\"\nposition = {}\n",
            p(&mut rng, 4.0)
        ));
    }
    t.push_str("[[light]]\nkind = \"directional\"\ndirection = [0.3, -1, -0.01]\n");
    t.push_str(&format!(
        "[[light]]\nkind = \"spot\"\nposition = {}\ndirection = [0, -1, -0.2]\ncut_off = 60\n",
        p(&mut rng, 3.0)
    ));
    for k in 0..12 {
        let c = p(&mut rng, 2.0);
        let r = rng.uniform(0.2, 1.0);
        match k % 4 {
            0 => t.push_str(&format!("[[sphere]]\ncenter = {c}\nradius = {r}\n")),
            1 => {
                let lo = p(&mut rng, 2.0);
                let v: Vec<f64> = lo
                    .trim_matches(['[', ']'])
                    .split(", ")
                    .map(|x| x.parse().unwrap())
                    .collect();
                t.push_str(&format!(
                    "[[box]]\nmin = {lo}\nmax = [{}, {}, {}]\n",
                    v[0] + r,
                    v[1] + r * 0.1,
                    v[2] + r
                ));
            }
            2 => t.push_str(&format!(
                "[[sphere]]\ncenter = {c}\nradius = {r}\ntransform = {{ scale = [1, 0.2, 2], rotate = {{ axis = [1, 1, 0], angle = {} }} }}\n",
                rng.uniform(0.0, 90.0)
            )),
            _ => t.push_str(&format!("[[cylinder]]\ncenter = {c}\nradius = {r}\nheight = 1.5\n")),
        }
    }
    // The floor everything stands on.
    t.push_str(&format!(
        "[[box]]\nmin = [{}, -3, -6]\nmax = [{}, -2, 6]\n",
        X - 6.0,
        X + 6.0
    ));
    t
}

/// The lit colour of every pixel with the scene's shadow BVH, and over every object, one
/// pixel at a time; and the render's lit pass, whose blocks of pixels send their shadow
/// rays together through beams (`shading::lit_block`), the same bits — on every kernel,
/// in blocks of 3 × 3 pixels and of the render's own size.
fn with_and_without_bvh<T: Element>(text: &str) -> (usize, usize) {
    let scene = Scene::parse("crowded", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    assert!(rs.shadow_bvh.is_some());
    let mut all = rs.clone();
    all.shadow_bvh = None;
    let (mut pixels, mut dark) = (0, 0);
    for j in 0..plane.Y {
        for i in 0..plane.X {
            let (a, b) = (
                trace_pixel(&rs, &plane, i, j),
                trace_pixel(&all, &plane, i, j),
            );
            assert!(
                a.rgb.map(f32::to_bits) == b.rgb.map(f32::to_bits),
                "pixel ({i}, {j}): {:?} with the BVH, {:?} without",
                a.rgb,
                b.rgb
            );
            pixels += usize::from(a.id >= 0);
            dark += usize::from(a.id >= 0 && a.rgb.iter().sum::<f32>() < 0.3);
        }
    }
    let (hits, _) = trace(&rs, &plane, Kernel::Scalar, None, &|| {});
    for (kernel, block) in every_kernel()
        .into_iter()
        .flat_map(|k| [(k, 3), (k, LIT_BLOCK)])
    {
        let shader = Shader::with_lit_blocks(&rs, &plane, &hits, kernel, block);
        let lit = shader.lit_colours().unwrap();
        for (k, c) in lit.iter().enumerate() {
            let (i, j) = (
                (k % plane.X as usize) as u32,
                plane.Y - 1 - (k / plane.X as usize) as u32,
            );
            let one = trace_pixel(&rs, &plane, i, j).rgb;
            assert!(
                c.map(f32::to_bits) == one.map(f32::to_bits),
                "pixel ({i}, {j}): {c:?} from the blocks' beams ({kernel:?}, {block} × {block}), {one:?} alone"
            );
        }
    }
    (pixels, dark)
}

/// The teaching loop and the packet kernel on every instruction set this CPU has: the
/// lit pass tests a block's shadow rays one at a time on the first, on lanes on the rest.
fn every_kernel() -> Vec<Kernel> {
    std::iter::once(Kernel::Scalar)
        .chain(Isa::available().into_iter().map(Kernel::Packet))
        .collect()
}

#[test]
fn shadow_rays_through_the_bvh_are_the_loop_over_every_object() {
    let (mut pixels, mut dark) = (0, 0);
    for seed in 0..40 {
        for X in [0.0, 1e3, 1e5] {
            let text = crowded(seed, X);
            let (p, d) = with_and_without_bvh::<f32>(&text);
            with_and_without_bvh::<f64>(&text);
            pixels += p;
            dark += d;
        }
    }
    // The scenes are lit and shadowed: many pixels of each.
    assert!(pixels > 40_000 && dark > 2_000, "{pixels} hit, {dark} dark");
}

#[test]
fn the_pixel_trace_follows_each_shadow_ray() {
    // Every pixel of a small lit render, as `--pixels all` traces them: the lit steps add
    // up to the pixel's colour, each shadow ray starts δ off the surface, and the shadowed
    // pixels name their blocker.
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/lit.toml");
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--stage",
            "render",
            "--size",
            "80x60",
            "--pixels",
            "all",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (mut lit, mut shadowed) = (0, 0);
    for line in stdout(&o).lines() {
        let j: serde_json::Value = serde_json::from_str(line).unwrap();
        let r = &j["render"];
        let Some(l) = r.get("lit") else {
            assert_eq!(r["id"], -1, "a hit has its lit steps: {r}");
            continue;
        };
        lit += 1;
        let v =
            |x: &serde_json::Value| -> [f64; 3] { std::array::from_fn(|k| x[k].as_f64().unwrap()) };
        let mut sum = v(&l["ambient"]);
        let (p, N, delta) = (v(&l["p"]), v(&l["N"]), l["offset"].as_f64().unwrap());
        for term in l["lights"].as_array().unwrap() {
            let adds = v(&term["adds"]);
            (0..3).for_each(|k| sum[k] += adds[k]);
            if term["origin"].is_null() {
                assert!(term["N_dot_L"].as_f64().unwrap() <= 0.0 || term["spot"] == 0.0);
                continue;
            }
            let o = v(&term["origin"]);
            let moved: f64 = (0..3).map(|k| (o[k] - p[k] - delta * N[k]).abs()).sum();
            assert!(moved < 1e-12, "o = p + δN: {term}");
            if let Some(b) = term["blocked_by"].as_array() {
                shadowed += 1;
                assert_eq!(adds, [0.0; 3], "a blocked light adds nothing");
                // Light 0 is a point light, at t = 1; light 1 directional, at infinity.
                let t = b[1].as_f64().unwrap();
                let light = if term["light"] == 0 {
                    1.0
                } else {
                    f64::INFINITY
                };
                assert!(
                    t > 0.0 && t < light,
                    "the blocker is before the light: {term}"
                );
            }
        }
        let color = v(&r["color"]);
        for k in 0..3 {
            assert_eq!(
                sum[k] as f32, color[k] as f32,
                "the steps sum to the colour: {r}"
            );
        }
    }
    assert!(
        lit > 2000 && shadowed > 100,
        "{lit} lit pixels, {shadowed} shadowed"
    );
}

/// Every hit pixel's lit colour.
fn hit_colours<T: Element>(text: &str) -> Vec<[f32; 3]> {
    let scene = Scene::parse("secondary", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    let mut out = Vec::new();
    for j in 0..plane.Y {
        for i in 0..plane.X {
            let s = trace_pixel(&rs, &plane, i, j);
            if s.id >= 0 {
                out.push(s.rgb);
            }
        }
    }
    out
}

/// One sphere `X` from the origin with `material`, alone before the background
/// `[0.25, 0.5, 0.75]`.
fn lone(X: f64, material: &str) -> String {
    format!(
        "shading = \"phong\"\nbackground = [0.25, 0.5, 0.75]\n[camera]\neye = [{X}, 0, 4]\ncoi = [{X}, 0, 0]\nresolution = [64, 48]\n\
         [[sphere]]\ncenter = [{X}, 0, 0]\nradius = 1\ncolor = [0, 0, 0]\nambient = [0, 0, 0]\n{material}"
    )
}

#[test]
fn a_mirror_and_a_glass_sphere_show_the_background_exactly() {
    // A perfect mirror (k_r = 1) of a convex sphere: each reflected ray leaves, so every
    // pixel is the background, to the bit — a reflected ray that hit its own sphere
    // again (the self-intersection problem) would darken it. A clear glass sphere
    // (k_t = 1): each ray enters, crosses, leaves (inside a sphere a refracted ray never
    // meets the far wall beyond the critical angle), and is the background again.
    let b = [0.25f32, 0.5, 0.75];
    for X in [0.0, 1e3, 1e5] {
        for material in ["reflect = [1, 1, 1]\n", "transparency = 1\nior = 1.5\n"] {
            let text = lone(X, material);
            for rgb in hit_colours::<f32>(&text) {
                assert_eq!(rgb, b, "f32, {X:e}, {material}");
            }
            for rgb in hit_colours::<f64>(&text) {
                assert_eq!(rgb, b, "f64, {X:e}, {material}");
            }
        }
    }
}

#[test]
fn depth_bounds_the_secondary_rays() {
    let dir = tempfile::tempdir().unwrap();
    let text = lone(0.0, "reflect = [1, 1, 1]\n");
    std::fs::write(dir.path().join("mirror.toml"), &text).unwrap();
    let centre = |depth: &str| {
        let j = pixel_json(
            dir.path(),
            &[
                "--scene",
                "mirror.toml",
                "--stage",
                "render",
                "--pixel",
                "32,24",
                "--depth",
                depth,
            ],
        );
        j["render"]["color"].clone()
    };
    // No generations: the mirror is black (no light, no ambient); one: the background.
    assert_eq!(centre("0"), serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(centre("1"), serde_json::json!([0.25, 0.5, 0.75]));
    let o = tracer(dir.path(), &["--scene", "mirror.toml", "--depth", "17"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--depth"), "{}", stderr(&o));
}

#[test]
fn total_internal_reflection_inside_glass() {
    // The eye inside a glass sphere (n = 1.5): where the ray meets the wall at more than
    // the critical angle (sin θ > 1/1.5), nothing leaves; the trace says so, and the
    // colours stay finite.
    let dir = tempfile::tempdir().unwrap();
    let text = "shading = \"phong\"\n[camera]\neye = [0, 0, 0.9]\ncoi = [0, 0, 0]\nfov_y = 150\nresolution = [31, 31]\n\
                [[light]]\nkind = \"point\"\nposition = [0, 0, 0]\n\
                [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ntransparency = 0.8\nior = 1.5\n";
    std::fs::write(dir.path().join("inside.toml"), text).unwrap();
    let mut tir = 0;
    for (i, j) in [(0, 15), (15, 15), (30, 30), (2, 28)] {
        let p = format!("{i},{j}");
        let v = pixel_json(
            dir.path(),
            &["--scene", "inside.toml", "--stage", "render", "--pixel", &p],
        );
        let lit = &v["render"]["lit"];
        tir += usize::from(lit["total_internal_reflection"] == true);
        assert!(
            v["render"]["color"]
                .as_array()
                .unwrap()
                .iter()
                .all(|c| c.as_f64().unwrap().is_finite())
        );
    }
    assert!(tir > 0, "a grazing ray inside the glass is reflected whole");
    all_finite::<f32>(text);
    all_finite::<f64>(text);
}

#[test]
fn a_huge_floor_does_not_widen_the_offset() {
    // A slab 0.02 above a floor 10⁴ wide, lit at a graze (a review found the offset,
    // then scaled by each object's whole size, skipped the slab in f32: no shadow at all).
    // The shadow's shadow rays in f32 are those of f64, but for a few at its edges.
    let text = "shading = \"phong\"\n[camera]\neye = [0, 1.8, 2.4]\ncoi = [0, 0, 0]\nfov_y = 40\nresolution = [100, 100]\n\
                [[light]]\nkind = \"directional\"\ndirection = [1, -0.1, 0]\n\
                [[box]]\nmin = [-10000, -1, -10000]\nmax = [10000, 0, 10000]\n\
                [[box]]\nmin = [-0.3, 0.02, -0.3]\nmax = [0.3, 0.021, 0.3]\n";
    let (_, f32_blocked) = shadow_counts::<f32>(text, |d| d);
    let (_, f64_blocked) = shadow_counts::<f64>(text, |d| d);
    eprintln!("blocked: f32 {f32_blocked}, f64 {f64_blocked}");
    assert!(f64_blocked > 100, "{f64_blocked}");
    assert!(
        f32_blocked.abs_diff(f64_blocked) * 20 < f64_blocked,
        "f32 {f32_blocked} against f64 {f64_blocked}"
    );
}

/// Twenty spheres `X` from the origin, 0.05 to 0.6 in radius, over a floor, with three
/// point lights each on (within 10⁻⁷ of) a sphere's surface: shadow rays that graze the
/// spheres they start beside, where the beams' margins decide.
fn lights_on_spheres(seed: u64, X: f64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut t = format!(
        "shading = \"phong\"\n[camera]\neye = [{X}, 1, 7]\ncoi = [{X}, 0, 0]\nfov_y = 40\nresolution = [64, 48]\n"
    );
    let mut spheres = Vec::new();
    for _ in 0..20 {
        let c = [
            X + rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
        ];
        let r = rng.uniform(0.05, 0.6);
        spheres.push((c, r));
        t.push_str(&format!(
            "[[sphere]]\ncenter = [{}, {}, {}]\nradius = {r}\n",
            c[0], c[1], c[2]
        ));
    }
    for &(c, r) in &spheres[..3] {
        let d = [(); 3].map(|_| rng.uniform(-1.0, 1.0));
        let s =
            r * (1.0 + rng.uniform(-1e-7, 1e-7)) / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        t.push_str(&format!(
            "[[light]]\nkind = \"point\"\nposition = [{}, {}, {}]\n",
            c[0] + d[0] * s,
            c[1] + d[1] * s,
            c[2] + d[2] * s
        ));
    }
    t.push_str(&format!(
        "[[box]]\nmin = [{}, -3, -6]\nmax = [{}, -2.5, 6]\n",
        X - 6.0,
        X + 6.0
    ));
    t
}

/// The pixels whose lit colour from the render's lit pass (its blocks' beams, blocks of
/// `block` × `block` pixels, through a shadow BVH built with margins of `margin_ulps`)
/// differs from the loop's over every object, one pixel at a time, summed over every
/// kernel.
fn beams_against_the_loop<T: Element>(text: &str, margin_ulps: f64, block: usize) -> usize {
    let scene = Scene::parse("lights_on_spheres", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let mut rs = RenderScene::<T>::new(&scene);
    let mut all = rs.clone();
    all.shadow_bvh = None;
    rs.shadow_bvh = Some(std::sync::Arc::new(Bvh::build_with_margin(
        &rs,
        plane.e,
        margin_ulps,
    )));
    let (hits, _) = trace(&rs, &plane, Kernel::Scalar, None, &|| {});
    let x = plane.X as usize;
    let one: Vec<[f32; 3]> = (0..hits.t.len())
        .map(|k| trace_pixel(&all, &plane, (k % x) as u32, plane.Y - 1 - (k / x) as u32).rgb)
        .collect();
    every_kernel()
        .into_iter()
        .map(|kernel| {
            let shader = Shader::with_lit_blocks(&rs, &plane, &hits, kernel, block);
            let lit = shader.lit_colours().unwrap();
            (0..lit.len())
                .filter(|&k| lit[k].map(f32::to_bits) != one[k].map(f32::to_bits))
                .count()
        })
        .sum()
}

#[test]
fn the_beams_lose_no_blocker_where_their_margins_decide() {
    // These scenes decide, in blocks of 2 × 2 pixels, whose beams are tight: with the
    // beam's margins and slack set to 0 in `Bvh::in_beam` (an edit of the source,
    // measured once), this test fails, the beams losing the blockers of 270 pixel renders
    // over the five kernels of an AVX-512 machine (the teaching loop and four instruction
    // sets) — mostly by `ρ`, the rounded direction missing the light by an ulp of 10⁵.
    // The render's own blocks (LIT_BLOCK, whose beams go through the corners of the box
    // around their origins) lost none that way. With the margins, none; and none with the
    // BVH's margins at 0 units, where `ρ` alone covers these.
    let mut lost = 0;
    for seed in 0..100 {
        let text = lights_on_spheres(seed, 1e5);
        for block in [2, LIT_BLOCK] {
            lost += beams_against_the_loop::<f32>(&text, MARGIN_ULPS, block);
            lost += beams_against_the_loop::<f64>(&text, MARGIN_ULPS, block);
            lost += beams_against_the_loop::<f32>(&text, 0.0, block);
        }
    }
    assert_eq!(lost, 0, "the beams lost the blockers of {lost} pixels");
}

/// A unit vector of uniformly random components, normalized.
fn random_unit(rng: &mut Rng) -> glam::DVec3 {
    glam::DVec3::new(
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
    )
    .normalize()
}

/// Each lane set-up of the camera hits' shadow rays against the scalar code it stands
/// for, bit for bit, on every instruction set, with the directions rounded to `f32` and
/// to `f64`: `TowardsPoint` against `faces_point` and `ℓ − o` (on the facing test's own
/// hard cases, lights in the tangent plane), and `Offsets` against `offset_distance`,
/// `p + N·δ` and the box around the origins, on hits 10⁵ from the origin and near it.
#[test]
fn the_lanes_set_up_shadow_rays_as_the_scalar_code_does() {
    use tracer::stages::render::packet::{MAX_LANES, Offsets, TowardsPoint};
    fn towards<T: Element>(isa: Isa, rng: &mut Rng) -> (usize, usize) {
        let n = 4096;
        let (mut P, mut Ns, mut O) = (
            [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        );
        let location = random_unit(rng) * 10f64.powf(rng.uniform(-2.0, 5.0));
        let mut expect = Vec::new();
        for r in 0..n {
            let N = random_unit(rng);
            let dist = 10f64.powf(rng.uniform(-8.0, 8.0));
            let mut t = random_unit(rng) * dist;
            if r % 2 == 0 {
                // Into the tangent plane, then off it by a fraction of an ulp or a few.
                t -= N * t.dot(N);
                t += N * (dist * f64::EPSILON * rng.uniform(-4.0, 4.0));
            }
            let p = location - t;
            let o = p + N * (dist * 1e-9);
            for k in 0..3 {
                (P[k][r], Ns[k][r], O[k][r]) = (p[k], N[k], o[k]);
            }
            expect.push((
                faces_point(N, location - p),
                T::V3::from_dvec3(location - o),
            ));
        }
        let mut D = [vec![T::ZERO; n], vec![T::ZERO; n], vec![T::ZERO; n]];
        let mut sends = vec![T::ZERO; n];
        let [D0, D1, D2] = &mut D;
        let undecided = f64::dispatch(
            isa,
            TowardsPoint {
                location: location.to_array(),
                p: [&P[0], &P[1], &P[2]],
                N: [&Ns[0], &Ns[1], &Ns[2]],
                o: [&O[0], &O[1], &O[2]],
                D: [D0, D1, D2],
                sends: &mut sends,
            },
        );
        let mut left = 0;
        for (r, (faces, D_s)) in expect.iter().enumerate() {
            let want = if *faces == Some(true) {
                T::ONE
            } else {
                T::ZERO
            };
            assert_eq!(sends[r], want, "{} hit {r}: {faces:?}", isa.name());
            let got = T::V3::new(D[0][r], D[1][r], D[2][r]);
            assert_eq!(
                got.to_dvec3().to_array().map(f64::to_bits),
                D_s.to_dvec3().to_array().map(f64::to_bits),
                "{} hit {r}",
                isa.name()
            );
            left += usize::from(faces.is_none());
        }
        let yes = expect.iter().filter(|(f, _)| *f == Some(true)).count();
        assert_eq!(undecided, left > 0, "{}", isa.name());
        (yes, left)
    }
    fn offsets<T: Element>(isa: Isa, X: f64) -> usize {
        let text = lights_on_spheres(7, X);
        let scene = Scene::parse("offsets", &text).unwrap();
        let c = &scene.camera;
        let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
        let plane = ImagePlane::<T>::new(c, &frame);
        let rs = RenderScene::<T>::new(&scene);
        let (mut axes, mut t, mut size, mut want) = (
            vec![[Vec::new(), Vec::new(), Vec::new()]; 3],
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        for j in 0..plane.Y {
            for i in 0..plane.X {
                let Some(FacingHit { D, t: tt, id, p, N }) = facing_hit(&rs, &plane, i, j) else {
                    continue;
                };
                for (v, x) in axes.iter_mut().zip([p, N, D.to_dvec3()]) {
                    for k in 0..3 {
                        v[k].push(x[k]);
                    }
                }
                t.push(tt.to_f64());
                size.push(rs.spheres.get(id).map_or(0.0, |s| s.radius.to_f64()));
                let delta = offset_distance(&rs, plane.e, D, tt, id);
                want.push((delta, p + N * delta));
            }
        }
        let n = t.len();
        let m = n.div_ceil(MAX_LANES) * MAX_LANES;
        for v in axes.iter_mut().flatten().chain([&mut t, &mut size]) {
            let last = v[n - 1];
            v.resize(m, last);
        }
        let (mut delta, mut o, mut oT) = (
            vec![0.0; m],
            [vec![0.0; m], vec![0.0; m], vec![0.0; m]],
            [vec![T::ZERO; m], vec![T::ZERO; m], vec![T::ZERO; m]],
        );
        let [o0, o1, o2] = &mut o;
        let [q0, q1, q2] = &mut oT;
        let [p, N, D] = &axes[..] else { unreachable!() };
        let (lo, hi, nan) = f64::dispatch(
            isa,
            Offsets {
                scale: tracer::shading::OFFSET_ULPS * T::UNIT_ROUNDOFF,
                inf_e: plane.e.to_dvec3().abs().max_element(),
                p: [&p[0], &p[1], &p[2]],
                N: [&N[0], &N[1], &N[2]],
                D: [&D[0], &D[1], &D[2]],
                t: &t,
                size: &size,
                delta: &mut delta,
                o: [o0, o1, o2],
                oT: [q0, q1, q2],
            },
        );
        assert!(!nan);
        for (r, (d, o_want)) in want.iter().enumerate() {
            assert_eq!(
                delta[r].to_bits(),
                d.to_bits(),
                "{} X {X} hit {r}",
                isa.name()
            );
            for k in 0..3 {
                assert_eq!(
                    o[k][r].to_bits(),
                    o_want[k].to_bits(),
                    "{} X {X} hit {r}",
                    isa.name()
                );
                assert_eq!(
                    oT[k][r],
                    T::from_f64(o_want[k]),
                    "{} X {X} hit {r}",
                    isa.name()
                );
            }
        }
        for k in 0..3 {
            let (l, h) = want
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (_, o)| {
                    (l.min(o[k]), h.max(o[k]))
                });
            assert_eq!((lo[k], hi[k]), (l, h), "{} X {X}", isa.name());
        }
        n
    }
    let mut rng = Rng(681);
    let (mut yes, mut left, mut hits) = (0, 0, 0);
    for isa in std::iter::once(Isa::PORTABLE).chain(Isa::available()) {
        for _ in 0..8 {
            let (y, l) = towards::<f32>(isa, &mut rng);
            towards::<f64>(isa, &mut rng);
            (yes, left) = (yes + y, left + l);
        }
        for X in [0.0, 1e5] {
            hits += offsets::<f32>(isa, X) + offsets::<f64>(isa, X);
        }
    }
    // The facing test decided most hits, and left many of the tangent ones.
    assert!(yes > 10_000 && left > 1_000, "{yes} faced, {left} left");
    assert!(hits > 4_000, "{hits} hits");
}

/// A shiny sphere seen from its front, with point lights in the tangent planes of some of
/// its hits (off them by less than an ulp or so, where the facing test leaves the choice
/// to `shadow_ray`, which then sends some rays and not others), on the far side from the
/// eye, and a small sphere halfway to each light, which blocks its ray. Returns the scene
/// and how many of those rays `shadow_ray` alone decided to send.
fn tangent_lights<T: Element>(seed: u64) -> (String, usize) {
    // Specular, so that a light at a graze still adds a highlight where it is not blocked
    // (its diffuse term, `N·L`, is about 0).
    let base = "shading = \"phong\"\n[camera]\neye = [0.3, 0.2, 6]\ncoi = [0, 0, 0]\nfov_y = 40\nresolution = [48, 36]\n[[sphere]]\ncenter = [0.1, -0.2, 0.05]\nradius = 1.5\nspecular = [1, 1, 1]\nshininess = 0.05\n";
    let scene = Scene::parse("tangent", base).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let (mut text, mut pairs) = (base.to_string(), Vec::new());
    while pairs.len() < 60 {
        let (i, j) = (rng.below(48) as u32, rng.below(36) as u32);
        let Some(FacingHit { D, t, id, p, N }) = facing_hit(&rs, &plane, i, j) else {
            continue;
        };
        let delta = offset_distance(&rs, plane.e, D, t, id);
        for _ in 0..3 {
            let mut w = random_unit(&mut rng);
            w -= N * w.dot(N);
            // Away from the eye, where the reflection of `L` about `N` points at it.
            if w.dot(D.to_dvec3()) < 0.0 {
                w = -w;
            }
            let w = w.normalize() * 0.8;
            let location = p + w + N * (0.8 * f64::EPSILON * rng.uniform(-1.0, 1.0));
            let mid = p + w * 0.5;
            text.push_str(&format!(
                "[[light]]\nkind = \"point\"\nposition = [{:?}, {:?}, {:?}]\n[[sphere]]\ncenter = [{:?}, {:?}, {:?}]\nradius = 0.03\n",
                location.x, location.y, location.z, mid.x, mid.y, mid.z
            ));
            let light = Light {
                kind: LightKind::Point { location },
                color: glam::DVec3::ONE,
                intensity: 1.0,
            };
            pairs.push(
                faces_point(N, location - p).is_none() && shadow_ray(p, N, delta, &light).is_some(),
            );
        }
    }
    (text, pairs.iter().filter(|&&x| x).count())
}

#[test]
fn lights_in_a_hits_tangent_plane_light_a_block_as_they_light_the_pixel_alone() {
    // Where `faces_point` leaves the choice to `shadow_ray` and it sends the ray, the
    // block's lanes must ask it too: each such ray here is blocked by the small sphere
    // halfway, so a block that did not send it would light its pixel.
    let (mut undecided, mut lost) = (0, 0);
    for seed in 0..6 {
        let (text, u) = tangent_lights::<f32>(seed);
        undecided += u;
        lost += beams_against_the_loop::<f32>(&text, MARGIN_ULPS, LIT_BLOCK);
        let (text, u) = tangent_lights::<f64>(seed);
        undecided += u;
        lost += beams_against_the_loop::<f64>(&text, MARGIN_ULPS, LIT_BLOCK);
    }
    assert!(
        undecided >= 20,
        "only {undecided} rays left to shadow_ray and sent"
    );
    assert_eq!(lost, 0, "{lost} pixels differ from the loop's");
}
