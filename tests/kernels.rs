//! The fast path against the teaching loop: every pixel, bit for bit.
//!
//! `render::trace` with the packet kernel — on every instruction set this CPU has, with
//! and without the BVH, in `f32` and `f64` — must return exactly the `(t, id)` that
//! `render::closest_hit` returns for each pixel's ray. The scenes are seeded and random,
//! and built to be hard: spheres tangent to chosen pixel rays (the graze band, where the
//! BVH's culling margins matter most), eyes inside spheres and boxes and on box faces,
//! duplicated objects (ties, which the lowest id must win), flat boxes, box corners on
//! pixel rays, cameras on an axis (direction components of exactly ±0, origins on slab
//! planes), far and tiny objects, and image sizes that leave partial packets and tiles
//! (1 × 1 included).
#![allow(non_snake_case)] // D is the lecture's symbol.

mod common;

use std::fmt::Write as _;

use common::Rng;
use tracer::arch::{Element, Isa};
use tracer::precision::{Real, Vector3};
use tracer::scene::Scene;
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::render::bvh::Bvh;
use tracer::stages::render::{
    Hits, Kernel, RenderScene, Shader, TraceCost, exr_values, lecture_render, measure_error, trace,
};
use tracer::stages::slab3d::{SlabRay, box_robust};
use tracer::stages::sphere::{SphereRay, sphere_hit, sphere_stable};

fn add(a: [f64; 3], b: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|x| x / l)
}

fn vec_toml(v: [f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

/// The image plane (in `f64`) of a scene's camera text, to aim objects at pixel rays.
fn probe_plane(camera: &str) -> ImagePlane<f64> {
    let scene = Scene::parse("probe", camera).unwrap();
    let frame = camera_frame(scene.camera.eye, scene.camera.coi, scene.camera.up).unwrap();
    ImagePlane::<f64>::new(&scene.camera, &frame)
}

/// A random `shading` line (or none: flat), so that every shading's packet code is
/// checked against the teaching loop's.
fn shading_line(rng: &mut Rng) -> &'static str {
    ["shading = \"facing\"\n", "shading = \"normal_z\"\n", ""][rng.below(3) as usize]
}

/// A random hard scene (TOML). `kind` picks the camera family.
fn hard_scene(seed: u64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let sizes: [[u32; 2]; 7] = [
        [1, 1],
        [1, 7],
        [17, 3],
        [33, 9],
        [40, 24],
        [16, 8],
        [23, 17],
    ];
    let size = sizes[rng.below(sizes.len() as u64) as usize];
    let axis_camera = rng.below(3) == 0;
    let scale = [1.0, 1.0, 30.0, 1e3][rng.below(4) as usize];
    let (eye, coi, up, fov) = if axis_camera {
        // On an axis, θv = 90° and a square image: the middle row and column get
        // direction components of exactly ±0 in f32.
        ([0.0, 0.0, 5.0 * scale], [0.0; 3], [0.0, 1.0, 0.0], 90.0)
    } else {
        let eye = [
            rng.uniform(-5.0, 5.0) * scale,
            rng.uniform(-5.0, 5.0) * scale,
            rng.uniform(2.0, 8.0) * scale,
        ];
        let coi = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.0].map(|x| x * scale);
        (eye, coi, [0.0, 1.0, 0.0], rng.uniform(20.0, 100.0))
    };
    let size = if axis_camera {
        [size[0] | 1, size[0] | 1]
    } else {
        size
    };
    // Every shading, so the packet kernel's is checked against the teaching loop's.
    let mut t = shading_line(&mut rng).to_string();
    writeln!(
        t,
        "[camera]\neye = {}\ncoi = {}\nup = {}\nfov_y = {fov}\nresolution = [{}, {}]",
        vec_toml(eye),
        vec_toml(coi),
        vec_toml(up),
        size[0],
        size[1]
    )
    .unwrap();
    // The pixel rays in f64, for tangent spheres and corners on rays.
    let plane = probe_plane(&t);
    let mut spheres = Vec::new();
    let mut boxes = Vec::new();
    let objects = 1 + rng.below(14);
    for _ in 0..objects {
        let (i, j) = (
            rng.below(u64::from(size[0])) as u32,
            rng.below(u64::from(size[1])) as u32,
        );
        let d = normalize(direction_camera(&plane, i, j).to_array());
        let dist = rng.uniform(0.5, 6.0) * scale;
        match rng.below(9) {
            0 | 1 => {
                // Tangent to pixel (i, j)'s ray: the centre R away from the line.
                let r = rng.log_uniform(0.01, 2.0) * scale;
                let side = normalize(cross(d, rng.unit()));
                let c = add(add(eye, d, dist), side, r);
                spheres.push((c, r));
            }
            2 => {
                // Around the eye.
                let r = rng.uniform(0.5, 2.0) * scale;
                spheres.push((add(eye, rng.unit(), 0.3 * r), r));
            }
            3 => {
                // A far, tiny sphere on a pixel ray.
                let r = rng.log_uniform(1e-3, 1e-1) * scale;
                spheres.push((add(eye, d, 50.0 * dist), r));
            }
            4 => {
                // A box with a corner on a pixel ray.
                let p = add(eye, d, dist);
                let s = [0, 1, 2].map(|_| rng.uniform(0.1, 1.5) * scale);
                let lo = [p[0], p[1], p[2] - s[2]];
                boxes.push((lo, [lo[0] + s[0], lo[1] + s[1], p[2]]));
            }
            5 => {
                // The eye on a face of a box, or inside one.
                let s = [0, 1, 2].map(|_| rng.uniform(0.2, 1.5) * scale);
                let lo = if rng.below(2) == 0 {
                    [eye[0], eye[1] - s[1], eye[2] - s[2]]
                } else {
                    [
                        eye[0] - 0.5 * s[0],
                        eye[1] - 0.5 * s[1],
                        eye[2] - 0.5 * s[2],
                    ]
                };
                boxes.push((lo, [lo[0] + s[0], lo[1] + s[1], lo[2] + s[2]]));
            }
            6 => {
                // A flat box (zero thickness along one axis) in view.
                let p = add(eye, d, dist);
                let mut hi = [0, 1, 2].map(|k| p[k] + rng.uniform(0.2, 1.0) * scale);
                let flat = rng.below(3) as usize;
                hi[flat] = p[flat];
                boxes.push((p, hi));
            }
            7 => {
                // Duplicate an earlier object: a tie the lower id must win.
                if let Some(&s) = spheres.last() {
                    spheres.push(s);
                } else if let Some(&b) = boxes.last() {
                    boxes.push(b);
                }
            }
            _ => {
                // A plain sphere somewhere in view.
                let r = rng.uniform(0.2, 1.5) * scale;
                spheres.push((add(eye, d, dist), r));
            }
        }
    }
    for (c, r) in spheres {
        writeln!(t, "[[sphere]]\ncenter = {}\nradius = {r:?}", vec_toml(c)).unwrap();
    }
    for (lo, hi) in boxes {
        writeln!(t, "[[box]]\nmin = {}\nmax = {}", vec_toml(lo), vec_toml(hi)).unwrap();
    }
    t
}

/// The teaching loop's `(t, id)` for every pixel, in storage order (the one loop the
/// fuzz targets use too).
fn reference<T: Real>(rs: &RenderScene<T>, plane: &ImagePlane<T>) -> Hits<T> {
    common::invariants::teaching_loop(rs, plane, "a hard scene")
}

/// How hard the pixels were: hits inside a sphere's graze band, ties between objects.
#[derive(Default, Debug)]
struct Hardness {
    pixels: u64,
    hits: u64,
    graze_hits: u64,
    ties: u64,
    culled: u64,
    /// Sampled pixels where the run and its reference disagree inside a band (where the
    /// error sample's culling must keep the objects just outside their bounds).
    sampled_in_band: u64,
}

/// A scene ready to trace in `T`: its flat objects, image plane, and the teaching loop's
/// hits.
fn prepared<T: Real>(scene: &Scene) -> (RenderScene<T>, ImagePlane<T>, Hits<T>) {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(scene);
    let want = reference(&rs, &plane);
    (rs, plane, want)
}

fn hardness<T: Real>(rs: &RenderScene<T>, plane: &ImagePlane<T>, h: &mut Hardness) {
    for j in 0..plane.Y {
        for i in 0..plane.X {
            let D = direction_camera(plane, i, j);
            let ray = SphereRay::new(plane.e, D);
            let mut ts: Vec<T> = Vec::new();
            for s in &rs.spheres {
                if let Some(t) = sphere_hit(&ray, s.center, s.radius, T::ZERO) {
                    ts.push(t);
                    let solve = sphere_stable(plane.e, D, s.center, s.radius, T::ZERO);
                    if solve.case == tracer::stages::sphere::SphereCase::Graze {
                        h.graze_hits += 1;
                    }
                }
            }
            let slab = SlabRay::new(plane.e, D);
            for b in &rs.boxes {
                if let Some(t) = box_robust(&slab, b.min, b.max).t {
                    ts.push(t);
                }
            }
            for o in &rs.placed {
                if let Some(t) = tracer::shapes::placed::placed_hit(o, plane.e, D, T::ZERO) {
                    ts.push(t);
                }
            }
            h.pixels += 1;
            if let Some(best) = ts.iter().copied().reduce(|a, b| if b < a { b } else { a }) {
                h.hits += 1;
                if ts.iter().filter(|&&t| t == best).count() > 1 {
                    h.ties += 1;
                }
            }
        }
    }
}

fn check_scene<T: Element>(text: &str, seed: u64, h: &mut Hardness) {
    let scene = Scene::parse("hard", text).unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"));
    let (rs, plane, want) = prepared::<T>(&scene);
    hardness(&rs, &plane, h);
    let bvh = Bvh::build(&rs, plane.e);
    for isa in Isa::available() {
        for accel in [None, Some(&bvh)] {
            let (got, cost): (Hits<T>, TraceCost) =
                trace(&rs, &plane, Kernel::Packet(isa), accel, &|| ());
            for k in 0..want.t.len() {
                let same = got.id[k] == want.id[k]
                    && got.t[k].to_f64().to_bits() == want.t[k].to_f64().to_bits();
                assert!(
                    same,
                    "seed {seed}, {} {isa} bvh={}: pixel {k} got ({:?}, {}) want ({:?}, {})\n{text}",
                    T::NAME,
                    accel.is_some(),
                    got.t[k],
                    got.id[k],
                    want.t[k],
                    want.id[k]
                );
            }
            if accel.is_some() {
                let all = cost.rays * rs.colors.len() as u64;
                h.culled += all - cost.intersection_tests;
            }
        }
    }
    // The image channels built from the hits, packet by packet, against trace_pixel.
    let samples = tracer::stages::render::render_samples(&rs, &plane);
    let want_channels: Vec<[f32; 10]> = samples.iter().map(exr_values).collect();
    let (x, y) = (plane.X as usize, plane.Y as usize);
    for isa in Isa::available() {
        let (hits, _) = trace(&rs, &plane, Kernel::Packet(isa), Some(&bvh), &|| ());
        let shader = Shader::new(&rs, &plane, &hits, Kernel::Packet(isa));
        let mut data = vec![0.0f32; 10 * x * y];
        let mut channels: Vec<&mut [f32]> = data.chunks_mut(x * y).collect();
        shader.exr_rows(0, &mut channels);
        for (k, want) in want_channels.iter().enumerate() {
            for c in 0..10 {
                let got = data[c * x * y + k];
                assert!(
                    got.to_bits() == want[c].to_bits(),
                    "seed {seed}, {} {isa}: pixel {k} channel {} got {got:?} want {:?}\n{text}",
                    T::NAME,
                    tracer::stages::render::EXR_CHANNELS[c],
                    want[c]
                );
            }
        }
        let png = shader.png(tracer::output::colormap::PngEncoding::Srgb);
        for (k, s) in samples.iter().enumerate() {
            let want = s
                .rgb
                .map(|c| tracer::output::colormap::linear_to_srgb8(f64::from(c)));
            assert_eq!(
                png.as_raw()[3 * k..3 * k + 3],
                want,
                "seed {seed} png pixel {k}"
            );
        }
    }
    // The scalar kernel is the reference loop itself.
    let (scalar, _) = trace(&rs, &plane, Kernel::Scalar, None, &|| ());
    assert_eq!(scalar.id, want.id, "seed {seed}");
    // render.lecture.png through the BVH with the lecture forms' margin, as without, and
    // on the lanes of every instruction set as by the scalar loop.
    let srgb = tracer::output::colormap::PngEncoding::Srgb;
    let lecture = |bvh, kernel| {
        lecture_render(&rs, &plane, &want, srgb, bvh, kernel).map(|(img, d)| (img.into_raw(), d))
    };
    common::invariants::check_lecture_lanes(&rs, &plane, text);
    let scalar = lecture(None, Kernel::Scalar);
    for kernel in
        std::iter::once(Kernel::Scalar).chain(Isa::available().into_iter().map(Kernel::Packet))
    {
        for accel in [None, Some(&bvh)] {
            assert!(
                lecture(accel, kernel) == scalar,
                "seed {seed}, {}, {kernel:?}, BVH {}: lecture render\n{text}",
                T::NAME,
                accel.is_some()
            );
        }
    }
    // The error sample, judged through the BVH's line query, as against every object.
    let all = serde_json::to_string(&measure_error(&rs, &plane, &want, None)).unwrap();
    let culled = measure_error(&rs, &plane, &want, Some(&bvh));
    assert_eq!(
        serde_json::to_string(&culled).unwrap(),
        all,
        "seed {seed}, {}\n{text}",
        T::NAME
    );
    let a = &culled.accuracy;
    h.sampled_in_band += a.disagreements_in_band;
}

#[test]
fn packet_kernel_equals_the_teaching_loop_bit_for_bit() {
    let mut h32 = Hardness::default();
    let mut h64 = Hardness::default();
    for seed in 0..2000 {
        let text = hard_scene(seed);
        check_scene::<f32>(&text, seed, &mut h32);
        check_scene::<f64>(&text, seed, &mut h64);
    }
    eprintln!("f32: {h32:?}\nf64: {h64:?}");
    // The scenes must really be hard: graze-band hits, ties, and culling at work.
    for h in [&h32, &h64] {
        assert!(h.hits > h.pixels / 10, "{h:?}");
        assert!(h.graze_hits > 0, "no hit in a graze band: {h:?}");
        assert!(h.ties > 100, "too few ties: {h:?}");
        assert!(h.culled > 0, "the BVH culled nothing: {h:?}");
        assert!(
            h.sampled_in_band > 0,
            "no sampled disagreement in a band: {h:?}"
        );
    }
}

/// How many pixels the BVH gets wrong with a margin of `ulps` units.
fn misses_with_margin<T: Element>(text: &str, ulps: f64) -> usize {
    let scene = Scene::parse("hard", text).unwrap();
    let (rs, plane, want) = prepared::<T>(&scene);
    let bvh = Bvh::build_with_margin(&rs, plane.e, ulps);
    let (got, _) = trace(
        &rs,
        &plane,
        Kernel::Packet(Isa::widest()),
        Some(&bvh),
        &|| (),
    );
    (0..want.id.len())
        .filter(|&k| got.id[k] != want.id[k])
        .count()
}

#[test]
fn without_its_margin_the_bvh_would_miss_grazing_hits() {
    // The test above can fail: with no margin the same scenes lose hits.
    let lost: usize = (0..400)
        .map(|seed| misses_with_margin::<f32>(&hard_scene(seed), 0.0))
        .sum();
    eprintln!("pixels lost with margin 0: {lost}");
    assert!(lost > 0);
}

/// Whether the error sample through a BVH of margin `ulps` differs from the sample
/// against every object.
fn error_sample_differs<T: Element>(text: &str, ulps: f64) -> bool {
    let scene = Scene::parse("hard", text).unwrap();
    let (rs, plane, want) = prepared::<T>(&scene);
    let bvh = Bvh::build_with_margin(&rs, plane.e, ulps);
    let culled = measure_error(&rs, &plane, &want, Some(&bvh));
    culled.accuracy != measure_error(&rs, &plane, &want, None).accuracy
}

#[test]
fn without_its_margin_the_error_sample_would_lose_band_cases() {
    // The comparison in check_scene can fail: with no margin the band's objects just
    // outside their bounds are left out, and disagreements in the band become errors.
    let differ = (0..400)
        .filter(|&seed| error_sample_differs::<f32>(&hard_scene(seed), 0.0))
        .count();
    eprintln!("scenes whose error sample differs with margin 0: {differ}");
    assert!(differ > 0);
}

/// `render.lecture.png`'s pixels for the scene traced as `want`, through `bvh` if given.
fn lecture_pixels<T: Element>(
    (rs, plane, want): (&RenderScene<T>, &ImagePlane<T>, &Hits<T>),
    bvh: Option<&Bvh>,
    kernel: Kernel,
) -> Result<Vec<u8>, u64> {
    let srgb = tracer::output::colormap::PngEncoding::Srgb;
    lecture_render(rs, plane, want, srgb, bvh, kernel).map(|(img, _)| img.into_raw())
}

#[test]
fn without_its_margin_the_lecture_render_would_lose_false_hits() {
    // The lecture render's comparison in check_scene can fail: with no margin the BVH
    // drops objects the lecture's discriminant calls hit from farther than the stable
    // forms would (far spheres in f32). Rare on these small images, whose few tiles of
    // 32 × 16 seldom cull: 23 of the 8000 scenes differ (measured).
    let differ = (0..8000)
        .filter(|&seed| {
            let scene = Scene::parse("hard", &hard_scene(seed)).unwrap();
            let (rs, plane, want) = prepared::<f32>(&scene);
            let bvh = Bvh::build_with_margin(&rs, plane.e, 0.0);
            let lecture = |bvh| lecture_pixels((&rs, &plane, &want), bvh, Kernel::Scalar);
            lecture(Some(&bvh)) != lecture(None)
        })
        .count();
    eprintln!("scenes whose lecture render differs with margin 0: {differ}");
    assert!(differ > 0);
}

#[test]
fn the_lecture_render_needs_the_lecture_forms_margin_on_far_scenes() {
    // Where the lecture forms fail in f32 (a unit sphere 1e4 away, an eye 1e5 from the
    // origin), their hits stray beyond the stable forms' margin: the render through a BVH
    // with only that margin differs from the loop over every object, with the lecture
    // forms' margin it does not.
    use tracer::stages::render::bvh::MARGIN_ULPS;
    use tracer::stages::render::lecture_margin_ulps;
    let mut short = 0;
    for name in ["scenes/far_sphere.toml", "scenes/far_eye.toml"] {
        let scene = Scene::load(Some(&common::repo(name))).unwrap();
        let (rs, plane, want) = prepared::<f32>(&scene);
        let traced = (&rs, &plane, &want);
        let lecture = |bvh| lecture_pixels(traced, bvh, Kernel::Packet(Isa::widest()));
        let all = lecture(None);
        let scalar = lecture_pixels(traced, None, Kernel::Scalar);
        assert!(
            all == scalar,
            "{name}: the lanes' lecture forms are the scalar loop's"
        );
        let full = Bvh::build(&rs, plane.e);
        assert!(lecture(Some(&full)) == all, "{name}");
        // Grown to the lecture margin, this is the stable forms' margin.
        let stable_only = MARGIN_ULPS * MARGIN_ULPS / lecture_margin_ulps::<f32>();
        let bvh = Bvh::build_with_margin(&rs, plane.e, stable_only);
        short += usize::from(lecture(Some(&bvh)) != all);
    }
    assert!(
        short > 0,
        "the stable margin was enough everywhere: the test shows nothing"
    );
}

/// A review found this: in `f64`, a tiny sphere 6e5 from the origin and 10 from the eye,
/// seen through a 0.01° field of view. Its bounding box `c ± R`, rounded to nearest, fell
/// inside the sphere by more than the culling margin (which scales with the distance from
/// the eye, not from the origin), and the BVH dropped the hit at pixel (16, 4).
#[test]
fn regression_far_from_the_origin_bounds_round_outwards() {
    let text = "[camera]\neye = [600000.0, 0.0, 10.0]\ncoi = [600000.0, 0.0, 0.0]\n\
                fov_y = 0.01031324028450907\nresolution = [32, 9]\n\
                [[sphere]]\ncenter = [600000.0000989996, 0.0, -1.0004022999499824e-11]\n\
                radius = 1.0004109999999999e-6\n\
                [[sphere]]\ncenter = [600000.0, 50.0, -100.0]\nradius = 1.0\n";
    let mut h = Hardness::default();
    check_scene::<f64>(text, 0, &mut h);
    check_scene::<f32>(text, 0, &mut h);
    assert!(h.hits > 0, "the tiny sphere is seen: {h:?}");
}

#[test]
fn the_default_scene_is_the_same_on_every_kernel_and_thread_count() {
    let mut scene = Scene::load(None).unwrap();
    scene.set_resolution([97, 61]).unwrap();
    let (rs, plane, want) = prepared::<f32>(&scene);
    let bvh = Bvh::build(&rs, plane.e);
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for isa in Isa::available() {
            let (got, _) =
                pool.install(|| trace(&rs, &plane, Kernel::Packet(isa), Some(&bvh), &|| ()));
            assert_eq!(got, want, "{isa}, {threads} threads");
        }
    }
}

#[test]
fn many_spheres_through_the_bvh_equal_brute_force() {
    // 3000 small spheres, some tangent to pixel rays: deep trees, tiles that cull most.
    let mut rng = Rng(2026);
    let mut text = String::from("[camera]\neye = [0, 0, 12]\nfov_y = 50\nresolution = [61, 45]\n");
    for _ in 0..3000 {
        let c = [
            rng.uniform(-8.0, 8.0),
            rng.uniform(-5.0, 5.0),
            rng.uniform(-10.0, 2.0),
        ];
        let r = rng.uniform(0.02, 0.3);
        writeln!(text, "[[sphere]]\ncenter = {}\nradius = {r:?}", vec_toml(c)).unwrap();
    }
    for _ in 0..30 {
        let lo = [
            rng.uniform(-8.0, 8.0),
            rng.uniform(-5.0, 5.0),
            rng.uniform(-10.0, 2.0),
        ];
        let hi = add(
            lo,
            [
                rng.uniform(0.0, 1.0),
                rng.uniform(0.0, 1.0),
                rng.uniform(0.0, 1.0),
            ],
            1.0,
        );
        writeln!(
            text,
            "[[box]]\nmin = {}\nmax = {}",
            vec_toml(lo),
            vec_toml(hi)
        )
        .unwrap();
    }
    let mut h = Hardness::default();
    check_scene::<f32>(&text, 0, &mut h);
    check_scene::<f64>(&text, 0, &mut h);
}

/// Tests and BVH nodes per ray of the packet kernel through the BVH, for `text` in `f32`.
fn bvh_cost_per_ray(text: &str) -> (f64, f64) {
    let scene = Scene::parse("wall", text).unwrap();
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<f32>::new(c, &frame);
    let rs = RenderScene::<f32>::new(&scene);
    let bvh = Bvh::build(&rs, plane.e);
    let (_, cost) = trace(
        &rs,
        &plane,
        Kernel::Packet(Isa::widest()),
        Some(&bvh),
        &|| (),
    );
    (cost.tests_per_ray(), cost.nodes_per_ray())
}

/// Tests per ray of the packet kernel through the BVH, for `text` in `f32`.
fn bvh_tests_per_ray(text: &str) -> f64 {
    bvh_cost_per_ray(text).0
}

/// A block of touching spheres `layers` deep behind a face that fills the view, jittered,
/// with a few boxes among them.
fn opaque_block(layers: usize) -> String {
    block_with_tunnel(layers, false)
}

/// [`opaque_block`], with `tunnel`: without its four columns of objects nearest the view
/// axis, so that a few rays near the image's centre pass through every layer.
fn block_with_tunnel(layers: usize, tunnel: bool) -> String {
    let mut rng = Rng(2028 + layers as u64);
    let mut text = String::from("[camera]\neye = [0, 0, 9]\nfov_y = 40\nresolution = [64, 48]\n");
    for z in 0..layers {
        for y in 0..10 {
            for x in 0..12 {
                let c = [
                    x as f64 - 5.5 + rng.uniform(-0.2, 0.2),
                    y as f64 - 4.5 + rng.uniform(-0.2, 0.2),
                    -(z as f64) + rng.uniform(-0.2, 0.2),
                ];
                if tunnel && (5..7).contains(&x) && (4..6).contains(&y) {
                    continue;
                }
                if (x + y + z) % 7 == 0 {
                    let lo = add(c, [-0.45; 3], 1.0);
                    let hi = add(c, [0.45; 3], 1.0);
                    writeln!(
                        text,
                        "[[box]]\nmin = {}\nmax = {}",
                        vec_toml(lo),
                        vec_toml(hi)
                    )
                    .unwrap();
                } else {
                    let r = rng.uniform(0.5, 0.7);
                    writeln!(text, "[[sphere]]\ncenter = {}\nradius = {r:?}", vec_toml(c)).unwrap();
                }
            }
        }
    }
    text
}

#[test]
fn the_walk_stops_at_the_front_of_an_opaque_block() {
    // Every ray hits the block's first layers. Walked front to back, a tile stops once all
    // its rays have hit, so the layers behind cost nothing: four times as deep must cost
    // about the same. (Culling by the frustum alone visits every layer in the tile's
    // pyramid: measured with the tracer before the walk, nodes per ray grew from 1.05 to
    // 2.82 from 8 to 32 layers, and tests per ray were 13.2 and 12.5; walked (AVX-512,
    // f32), 0.71 and 0.71 nodes, 20.6 and 19.6 tests: the chunks come out nearest first
    // only within themselves, so a packet tests more before its lanes are done.)
    let (shallow, deep) = (opaque_block(8), opaque_block(32));
    let mut h = Hardness::default();
    check_scene::<f32>(&deep, 0, &mut h);
    check_scene::<f64>(&deep, 0, &mut h);
    assert_eq!(h.hits, h.pixels, "every ray hits the block: {h:?}");
    let ((t8, n8), (t32, n32)) = (bvh_cost_per_ray(&shallow), bvh_cost_per_ray(&deep));
    eprintln!("8 layers: {t8} tests, {n8} nodes per ray; 32 layers: {t32}, {n32}");
    assert!(n32 < 1.5 * n8, "nodes per ray grew from {n8} to {n32}");
    assert!(t32 < 1.5 * t8, "tests per ray grew from {t8} to {t32}");
}

#[test]
fn rays_through_a_gap_do_not_drag_their_neighbours_through_the_block() {
    // A tunnel along the view axis, through all 32 layers: the few rays that pass through
    // it test every object along it, but their finished neighbours must not. Measured in
    // f32, tests per ray solid → with the tunnel: packets tracing their lanes where they
    // stand (every lane of a packet that holds an open ray tests the tunnel's whole
    // wall) 20.4 → 49.7 on AVX-512 (16 lanes), 18.2 → 32.1 on AVX2 (8); the open rays
    // gathered into packets of their own, 19.6 → 23.9 and 17.8 → 21.7 (1.22×).
    let (solid, tunnel) = (block_with_tunnel(32, false), block_with_tunnel(32, true));
    let mut h = Hardness::default();
    check_scene::<f32>(&tunnel, 0, &mut h);
    check_scene::<f64>(&tunnel, 0, &mut h);
    assert!(
        h.hits < h.pixels,
        "some rays pass through the tunnel: {h:?}"
    );
    let (t_solid, t_tunnel) = (bvh_tests_per_ray(&solid), bvh_tests_per_ray(&tunnel));
    eprintln!("tests per ray: {t_solid} solid, {t_tunnel} with the tunnel");
    assert!(
        t_tunnel < 1.4 * t_solid,
        "the tunnel raised tests per ray from {t_solid} to {t_tunnel}"
    );
}

#[test]
fn packets_stop_at_the_nearest_wall_and_ties_still_go_to_the_lowest_id() {
    // 400 spheres behind a wall that fills the view. The wall has the highest id, so in
    // id order it would be tested last; nearest first, the packets test it (and the two
    // small boxes on its face) and stop.
    let mut rng = Rng(77);
    let mut text = String::from("[camera]\neye = [0, 0, 10]\nfov_y = 40\nresolution = [48, 32]\n");
    for _ in 0..400 {
        let c = [
            rng.uniform(-3.0, 3.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-12.0, -2.0),
        ];
        writeln!(text, "[[sphere]]\ncenter = {}\nradius = 0.4", vec_toml(c)).unwrap();
    }
    // Two small boxes whose front faces lie on the wall's (z = 0): where a ray meets the
    // shared plane, the wall and a box tie in t and the lower id (the box) must win, though
    // the wall, nearer by its bound, comes first in the tile's list.
    text.push_str("[[box]]\nmin = [-2, -1.5, -1]\nmax = [0.5, 0.25, 0]\n");
    text.push_str("[[box]]\nmin = [0.75, 0.5, -0.5]\nmax = [2.5, 1.75, 0]\n");
    text.push_str("[[box]]\nmin = [-50, -50, -1]\nmax = [50, 50, 0]\n");
    let mut h = Hardness::default();
    check_scene::<f32>(&text, 0, &mut h);
    check_scene::<f64>(&text, 0, &mut h);
    assert!(h.ties > 100, "the boxes tie with the wall: {h:?}");
    let tests = bvh_tests_per_ray(&text);
    eprintln!("tests per ray behind the wall: {tests}");
    // The wall, and where the small boxes are in the tile, those too, and the spheres of
    // the chunks the walk hands over before it reaches the wall (3.8 a ray, measured with
    // 32 × 16 tiles: 2 × 2 tiles on this image); without the early exit each ray would
    // also test every sphere in its tile's frustum (over 20).
    assert!(
        tests < 5.0,
        "{tests} tests per ray: the packets did not stop at the wall"
    );
    // The same spheres without the wall: the packets test what their frustums hold.
    let open = text.replace("[[box]]\nmin = [-50, -50, -1]\nmax = [50, 50, 0]\n", "");
    let open_tests = bvh_tests_per_ray(&open);
    eprintln!("tests per ray without it: {open_tests}");
    assert!(open_tests > 4.0 * tests, "{open_tests} vs {tests}");
}

/// A transform for a TOML object: a scale (flat to 10⁻³ on one axis sometimes, negative
/// sometimes: a reflection), a rotation (tiny angles sometimes), and the translation `at`.
fn transform_toml(rng: &mut Rng, at: [f64; 3], size: f64) -> String {
    let mut scale = [0, 1, 2].map(|_| rng.log_uniform(0.2, 2.0) * size);
    match rng.below(5) {
        // A flat ellipsoid or a thin plate: 10⁻³ of the others on one axis.
        0 => scale[rng.below(3) as usize] *= 1e-3,
        // A long thin rod: 1000 : 1.
        1 => {
            let k = rng.below(3) as usize;
            scale = scale.map(|s| s * 1e-2);
            scale[k] *= 1e3;
        }
        // A reflection.
        2 => scale[rng.below(3) as usize] *= -1.0,
        _ => {}
    }
    let angle = match rng.below(3) {
        0 => rng.log_uniform(1e-6, 1e-3),
        _ => rng.uniform(-180.0, 180.0),
    };
    format!(
        "transform = {{ scale = {}, rotate = {{ axis = {}, angle = {angle:?} }}, translate = {} }}\n",
        vec_toml(scale),
        vec_toml(rng.unit()),
        vec_toml(at)
    )
}

/// A random hard scene of placed objects (ellipsoids, oriented boxes, cylinders and cones with
/// some parts), mixed with a few plain ones: each placed on or beside a pixel's ray, the
/// eye sometimes inside one, some duplicated (ties), some far from the origin.
fn placed_scene(seed: u64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0xD134_2543_DE82_EF95) | 1);
    let sizes: [[u32; 2]; 5] = [[1, 1], [17, 3], [33, 9], [16, 8], [23, 17]];
    let size = sizes[rng.below(sizes.len() as u64) as usize];
    let scale = [1.0, 1.0, 30.0, 1e4][rng.below(4) as usize];
    let offset = if rng.below(4) == 0 { 1e5 } else { 0.0 };
    let eye = [
        rng.uniform(-5.0, 5.0) * scale + offset,
        rng.uniform(-5.0, 5.0) * scale,
        rng.uniform(2.0, 8.0) * scale,
    ];
    let coi = [
        rng.uniform(-1.0, 1.0) * scale + offset,
        rng.uniform(-1.0, 1.0) * scale,
        0.0,
    ];
    let mut t = shading_line(&mut rng).to_string();
    writeln!(
        t,
        "[camera]\neye = {}\ncoi = {}\nfov_y = {:?}\nresolution = [{}, {}]",
        vec_toml(eye),
        vec_toml(coi),
        rng.uniform(20.0, 90.0),
        size[0],
        size[1]
    )
    .unwrap();
    let plane = probe_plane(&t);
    let mut tables: Vec<String> = Vec::new();
    for _ in 0..1 + rng.below(10) {
        let (i, j) = (
            rng.below(u64::from(size[0])) as u32,
            rng.below(u64::from(size[1])) as u32,
        );
        let d = normalize(direction_camera(&plane, i, j).to_array());
        let r = rng.log_uniform(0.05, 1.5) * scale;
        let at = match rng.below(4) {
            // Beside the ray by about its size: silhouettes on pixel rays.
            0 => add(add(eye, d, rng.uniform(1.0, 6.0) * scale), rng.unit(), r),
            // Around the eye.
            1 if rng.below(3) == 0 => add(eye, rng.unit(), 0.2 * r),
            _ => add(eye, d, rng.uniform(1.0, 6.0) * scale),
        };
        let transform = transform_toml(&mut rng, at, r);
        let table = match rng.below(5) {
            0 => format!("[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n{transform}"),
            1 => format!("[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n{transform}"),
            2 => {
                let parts = [
                    "[\"all\"]",
                    "[\"sides\"]",
                    "[\"sides\", \"bottom\"]",
                    "[\"top\"]",
                ][rng.below(4) as usize];
                if rng.below(2) == 0 {
                    format!("[[cylinder]]\nparts = {parts}\n{transform}")
                } else {
                    let parts = ["[\"all\"]", "[\"sides\"]", "[\"bottom\"]"][rng.below(3) as usize];
                    format!("[[cone]]\nparts = {parts}\n{transform}")
                }
            }
            3 => format!("[[sphere]]\ncenter = {}\nradius = {r:?}\n", vec_toml(at)),
            _ => match tables.last() {
                // A duplicate: the lower id must win the tie.
                Some(last) => last.clone(),
                None => format!("[[cylinder]]\n{transform}"),
            },
        };
        tables.push(table);
    }
    for table in tables {
        t.push_str(&table);
    }
    t
}

#[test]
fn placed_objects_on_the_packet_kernel_equal_the_teaching_loop_bit_for_bit() {
    let (mut h32, mut h64) = (Hardness::default(), Hardness::default());
    let mut placed = 0;
    for seed in 0..1500 {
        let text = placed_scene(seed);
        // A scene whose transform is refused (too thin a rod far away) is skipped; the
        // refusals are the scene tests' business.
        let Ok(scene) = Scene::parse("placed", &text) else {
            continue;
        };
        placed += scene.placed.len();
        check_scene::<f32>(&text, seed, &mut h32);
        check_scene::<f64>(&text, seed, &mut h64);
    }
    eprintln!("f32: {h32:?}\nf64: {h64:?}\nplaced objects: {placed}");
    assert!(placed > 1000, "only {placed} placed objects");
    for h in [&h32, &h64] {
        assert!(h.hits > h.pixels / 10, "{h:?}");
        assert!(h.ties > 100, "too few ties: {h:?}");
        assert!(h.culled > 0, "the BVH culled nothing: {h:?}");
    }
}
