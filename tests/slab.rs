//! The slab stages on the hard cases of issue #4: rays through box edges and corners,
//! origins on slab planes, zero and negative-zero directions, flat boxes, and validation
//! keeping NaN and zero directions away from the intersection.

mod common;

use common::*;
use glam::{DVec3, Vec3};
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::slab2d::SlabVerdict;
use tracer::stages::slab3d::{SlabRay, box_lecture, box_robust};

/// The boxes the edge test aims at: a unit cube, a long thin box, a box off the origin.
const BOXES: [([f32; 3], [f32; 3]); 3] = [
    ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    ([-3.0, -0.1, -0.05], [3.0, 0.1, 0.05]),
    ([10.0, 20.0, -7.0], [11.5, 20.25, -5.0]),
];

/// The exact verdict for the f32 ray (o, d): the slab intervals of the same f32 inputs in
/// f64 — the differences x − o are exact in f64, each t carries one rounding (2^-53
/// relative) — and `None` when tnear and tfar are within that rounding of each other.
fn reference(o: Vec3, d: Vec3, lo: [f32; 3], hi: [f32; 3]) -> Option<bool> {
    let (mut tnear, mut tfar) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        let (o, d) = (f64::from(o[k]), f64::from(d[k]));
        let (lo, hi) = (f64::from(lo[k]), f64::from(hi[k]));
        if d == 0.0 {
            if o < lo || o > hi {
                return Some(false);
            }
            continue;
        }
        let (a, b) = ((lo - o) / d, (hi - o) / d);
        tnear = tnear.max(a.min(b));
        tfar = tfar.min(a.max(b));
    }
    let scale = tnear.abs().max(tfar.abs());
    if (tnear - tfar).abs() <= 4.0 * f64::EPSILON * scale {
        return None;
    }
    Some(tnear <= tfar && tfar >= 0.0)
}

#[test]
fn rays_through_edges_and_corners_are_never_falsely_missed_by_the_robust_form() {
    let mut rng = Rng(0x5EED_2026);
    let (mut rays, mut exact_hits, mut undecided) = (0u64, 0u64, 0u64);
    let (mut robust_false_misses, mut lecture_false_misses, mut robust_false_hits) =
        (0u64, 0u64, 0u64);
    while rays < 120_000 {
        let (lo, hi) = BOXES[(rng.next() * 3.0) as usize % 3];
        let (lo64, hi64) = (
            Vec3::from_array(lo).as_dvec3(),
            Vec3::from_array(hi).as_dvec3(),
        );
        // A random point on a random edge (two coordinates on box planes) or corner.
        let pick = |rng: &mut Rng, k: usize| if rng.next() < 0.5 { lo64[k] } else { hi64[k] };
        let mut target = DVec3::ZERO;
        let free = if rng.next() < 0.25 {
            3
        } else {
            (rng.next() * 3.0) as usize % 3
        };
        for k in 0..3 {
            target[k] = if k == free {
                lo64[k] + rng.next() * (hi64[k] - lo64[k])
            } else {
                pick(&mut rng, k)
            };
        }
        let distance = 10f64.powf(1.0 + 4.0 * rng.next()); // 10 … 1e5
        let o = (target + DVec3::from_array(rng.unit()) * distance).as_vec3();
        let d = (target.as_vec3() - o).normalize() * (0.5 + rng.next() as f32);
        rays += 1;
        let Some(truth) = reference(o, d, lo, hi) else {
            undecided += 1;
            continue;
        };
        let robust = box_robust(&SlabRay::new(o, d), lo, hi).verdict.is_hit();
        let lecture = box_lecture(o, d, lo, hi).verdict.is_hit();
        exact_hits += u64::from(truth);
        robust_false_misses += u64::from(truth && !robust);
        robust_false_hits += u64::from(!truth && robust);
        lecture_false_misses += u64::from(truth && !lecture);
    }
    println!(
        "edge/corner rays (f32, distances 10…1e5): {rays} rays, {exact_hits} exact hits, {undecided} undecidable in f64; \
         robust false misses {robust_false_misses}, robust false hits {robust_false_hits}; \
         lecture false misses {lecture_false_misses} ({:.2}% of the exact hits)",
        100.0 * lecture_false_misses as f64 / exact_hits.max(1) as f64
    );
    assert!(
        exact_hits > 10_000,
        "the aim should produce plenty of exact hits"
    );
    assert_eq!(robust_false_misses, 0);
    // Not asserted to be zero: the lecture form is expected to lose edge rays.
    assert!(lecture_false_misses < rays);
}

#[test]
fn origin_on_the_slab_planes_with_zero_direction() {
    let cube = ([0.0f32; 3], [1.0f32; 3]);
    for x in [0.0, 1.0] {
        let s = box_robust(
            &SlabRay::new(Vec3::new(x, 0.5, -1.0), Vec3::Z),
            cube.0,
            cube.1,
        );
        assert_eq!((s.verdict, s.t), (SlabVerdict::Hit, Some(1.0)), "x = {x}");
    }
    let s = box_robust(
        &SlabRay::new(Vec3::new(0.0, 2.0, -1.0), Vec3::Z),
        cube.0,
        cube.1,
    );
    assert!(!s.verdict.is_hit());
    let s = box_robust(
        &SlabRay::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(-0.0, 0.0, 1.0)),
        cube.0,
        cube.1,
    );
    assert!(s.verdict.is_hit());
}

#[test]
fn camera_rays_are_never_zero_or_nan() {
    // D = −d·n + u·a + v·b has D·n = −d ≠ 0: the extreme accepted cameras still give a
    // finite, non-zero direction for every corner pixel.
    for (fov, aspect, d) in [
        (1e-3, 1e-3, 1e-6),
        (170.0, 1e3, 1e6),
        (90.0, 1.0, 1.0),
        (1e-3, 1e3, 1e-6),
    ] {
        let text = format!(
            "[camera]\neye = [7e5, -7e5, 3]\ncoi = [0, 0, 0]\nfov_y = {fov}\ndistance = {d}\naspect = {aspect}\nresolution = [16384, 2048]\n"
        );
        let scene = tracer::scene::Scene::parse("extreme", &text).unwrap();
        let c = &scene.camera;
        let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
        let plane = ImagePlane::<f32>::new(c, &frame);
        for (i, j) in [(0, 0), (16383, 0), (0, 2047), (16383, 2047), (8191, 1023)] {
            let dir = direction_camera(&plane, i, j);
            assert!(
                dir.is_finite() && dir.length_squared() > 0.0,
                "{fov} {aspect} {d}: ({i},{j}) {dir:?}"
            );
        }
    }
}

#[test]
fn slab2d_rejects_zero_and_nan_directions() {
    let dir = tempfile::tempdir().unwrap();
    let err = rejected_scene(
        dir.path(),
        "s.toml",
        "[[slab2d.ray]]\norigin = [0, 0]\ndir = [0, 0]\n",
        &["--stage", "slab2d"],
    );
    assert!(
        err.contains("s.toml:3:7: slab2d.ray[0].dir must be a direction of length at least 1e-6"),
        "{err}"
    );
    let err = rejected_scene(
        dir.path(),
        "n.toml",
        "[[slab2d.ray]]\norigin = [nan, 0]\ndir = [1, 0]\n",
        &["--stage", "slab2d"],
    );
    assert!(
        err.contains("slab2d.ray[0].origin[0] must be a finite number"),
        "{err}"
    );
    let err = rejected_scene(
        dir.path(),
        "r.toml",
        "[slab2d]\nrect = { min = [2, 0], max = [1, 1] }\n",
        &["--stage", "slab2d"],
    );
    assert!(
        err.contains("slab2d.rect.min[0] = 2 is greater than slab2d.rect.max[0] = 1"),
        "{err}"
    );
    for bad in [
        "0,0,0,0",
        "0,2,1e-320,0",
        "0,0,nan,1",
        "1e7,0,1,0",
        "1,2,3",
        "a,b,c,d",
    ] {
        let o = tracer(dir.path(), &["--stage", "slab2d", "--ray2d", bad]);
        assert_eq!(o.status.code(), Some(2), "--ray2d {bad}");
        assert!(stderr(&o).contains("--ray2d"), "{}", stderr(&o));
    }
    assert!(
        !dir.path().join("out").exists(),
        "nothing written for rejected runs"
    );
}

#[test]
fn slab2d_reads_the_scene_table_and_ray2d() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "[slab2d]\nrect = { min = [0, 0], max = [2, 1] }\n[[slab2d.ray]]\norigin = [-1, 0.5]\ndir = [1, 0]\nlabel = \"straight in\"\n",
    )
    .unwrap();
    let o = tracer(
        dir.path(),
        &[
            "--scene",
            "s.toml",
            "--stage",
            "slab2d",
            "--ray2d=-1,-1,1,1",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/slab2d.json")).unwrap())
            .unwrap();
    let rays = v["rays"].as_array().unwrap();
    assert_eq!(rays.len(), 2);
    assert_eq!(rays[0]["label"], "straight in");
    assert_eq!(rays[0]["x"], serde_json::json!([1.0, 3.0]));
    assert_eq!(rays[0]["y"], serde_json::json!(["-inf", "inf"]));
    assert_eq!(rays[0]["t"], 1.0);
    // (−1,−1) + t(1,1): x in [1, 3], y in [1, 2] → tnear 1, tfar 2: hit at 1 (a corner).
    assert_eq!(rays[1]["tnear"], 1.0);
    assert_eq!(rays[1]["tfar"], 2.0);
    assert_eq!(rays[1]["hit"], true);
    let img = image::open(dir.path().join("out/slab2d.intervals.png")).unwrap();
    assert!(img.width() > 800);
}

#[test]
fn pixel_does_not_apply_to_slab2d_alone() {
    let dir = tempfile::tempdir().unwrap();
    let o = tracer(dir.path(), &["--stage", "slab2d", "--pixel", "1,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--pixel does not apply to --stage slab2d"),
        "{}",
        stderr(&o)
    );
    let o = tracer(dir.path(), &["--stage", "rays", "--ray2d", "0,0,1,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--ray2d only applies to the slab2d stage"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn pixel_json_box_quantities_match_the_hand_computation() {
    // scenes/tiny.toml, pixel (5, 2): D = ((5.5)/3 − 4/3, 2.5/3 − 1, −1) = (0.5, −1/6, −1).
    // Box [1.5, 3] × [−1.5, −0.5] × [−1, 0] from e = (0, 0, 5):
    //   x: (1.5 − 0)/0.5 = 3, (3 − 0)/0.5 = 6                 → [3, 6]
    //   y: (−1.5)/(−1/6) = 9, (−0.5)/(−1/6) = 3, swapped       → [3, 9]
    //   z: (−1 − 5)/(−1) = 6, (0 − 5)/(−1) = 5, swapped        → [5, 6]
    //   tnear = 5 (from z), tfar = 6: hit at t = 5 through the +Z face, p = (2.5, −5/6, 0).
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/tiny.toml");
    let v = pixel_json(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--stage",
            "slab3d",
            "--pixel",
            "5,2",
        ],
    );
    let b = &v["objects"][0];
    assert_eq!(b["kind"], "box");
    assert_eq!(b["index"], 1, "boxes are numbered after the spheres");
    let pair = |x: &serde_json::Value| [x[0].as_f64().unwrap(), x[1].as_f64().unwrap()];
    let close = |got: [f64; 2], want: [f64; 2]| {
        assert!(
            (got[0] - want[0]).abs() < 1e-5 && (got[1] - want[1]).abs() < 1e-5,
            "{got:?} vs {want:?}"
        )
    };
    close(pair(&b["x"]), [3.0, 6.0]);
    close(pair(&b["y"]), [3.0, 9.0]);
    close(pair(&b["z"]), [5.0, 6.0]);
    assert!((b["tnear"].as_f64().unwrap() - 5.0).abs() < 1e-6);
    assert!((b["tfar"].as_f64().unwrap() - 6.0).abs() < 1e-6);
    assert!((b["t"].as_f64().unwrap() - 5.0).abs() < 1e-6);
    assert_eq!(b["face"], "+Z");
    let hit = &v["hit"];
    assert_eq!(
        (hit["index"].as_u64(), hit["kind"].as_str()),
        (Some(1), Some("box"))
    );
    assert_eq!(hit["normal"], serde_json::json!([0.0, 0.0, 1.0]));
    let p: Vec<f64> = hit["point"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (p[0] - 2.5).abs() < 1e-5 && (p[1] + 5.0 / 6.0).abs() < 1e-5 && p[2].abs() < 1e-5,
        "{p:?}"
    );
    // A ray parallel to no slab, missing: the gap is named, intervals are finite or ±inf strings.
    let v = pixel_json(
        dir.path(),
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--stage",
            "slab3d",
            "--pixel",
            "0,5",
        ],
    );
    assert_eq!(v["objects"][0]["hit"], false);
    assert!(v["hit"].is_null());
}

/// The slab3d stage's files, by name.
fn slab3d_files<T: tracer::precision::Real>(
    scene: &tracer::scene::Scene,
    search: tracer::stages::slab3d::BoxSearch,
) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let artifacts = tracer::stages::slab3d::run_with::<T>(scene, &frame, None, &|| (), search);
    written(artifacts, "slab3d", T::NAME, c.resolution)
}

#[test]
fn the_slab_stage_through_the_bvh_finds_what_testing_every_box_finds() {
    // Boxes near the eye and around it, far away (5e3 and 2e5, where the lecture form's
    // divisions round most), thin and touching ones, and a camera along an axis, so that
    // some lines are parallel to slabs: every file must be the same bytes as with every
    // box tested for every pixel.
    use tracer::stages::slab3d::BoxSearch;
    let mut rng = Rng(4681);
    for (family, far) in [0.0, 5e3, 2e5, 0.0].into_iter().enumerate() {
        let (eye, coi) = if family == 3 {
            ([0.0, 0.0, 30.0], [0.0, 0.0, 0.0])
        } else {
            (
                [far * 0.01 + 1.0, far * 0.02 + 2.0, far + 30.0],
                [far * 0.01, far * 0.02, 0.0],
            )
        };
        let fov = if far < 100.0 { 60.0 } else { 60.0 * 30.0 / far };
        let mut text = format!(
            "[camera]\neye = {eye:?}\ncoi = {coi:?}\nfov_y = {fov:?}\nresolution = [41, 31]\n"
        );
        for k in 0..200 {
            let c: [f64; 3] = std::array::from_fn(|i| rng.uniform(-12.0, 12.0) + coi[i]);
            let mut h: [f64; 3] = std::array::from_fn(|_| rng.uniform(0.05, 2.0));
            if k % 5 == 0 {
                h[k % 3] = 1e-3; // thin
            }
            let (lo, hi): ([f64; 3], [f64; 3]) = (
                std::array::from_fn(|i| c[i] - h[i]),
                std::array::from_fn(|i| c[i] + h[i]),
            );
            text.push_str(&format!("[[box]]\nmin = {lo:?}\nmax = {hi:?}\n"));
            if k % 9 == 0 {
                // A box touching this one's max x face.
                let lo2 = [hi[0], lo[1], lo[2]];
                let hi2 = [hi[0] + 1.0, hi[1], hi[2]];
                text.push_str(&format!("[[box]]\nmin = {lo2:?}\nmax = {hi2:?}\n"));
            }
        }
        if family == 3 {
            // The centre pixel's line runs along z, parallel to the x and y slabs, which
            // the band leaves out: boxes thin in z beside the line are in its band, however
            // far beside it they are.
            for x in [4.0, 9.0, -7.0] {
                text.push_str(&format!(
                    "[[box]]\nmin = [{x:?}, -1.0, -5.0]\nmax = [{:?}, 1.0, -4.999999999999]\n",
                    x + 1.0
                ));
            }
        }
        // Corners on pixels' lines (as the run rounds them): rays through edges and
        // corners, inside the band or just outside it.
        let probe = tracer::scene::Scene::parse("probe", &text).unwrap();
        let c = &probe.camera;
        let plane = ImagePlane::<f32>::new(c, &camera_frame(c.eye, c.coi, c.up).unwrap());
        for k in 0..60 {
            let (i, j) = ((k * 7) % 41, (k * 11) % 31);
            let d = direction_camera(&plane, i, j).as_dvec3();
            let t = rng.uniform(0.3, 1.5) * (30.0 + far) / d.length();
            let corner = plane.e.as_dvec3() + d * t;
            let size = rng.uniform(0.1, 2.0);
            let s =
                [(k % 2) as f64, ((k / 2) % 2) as f64, ((k / 4) % 2) as f64].map(|b| 2.0 * b - 1.0);
            let other: [f64; 3] = std::array::from_fn(|a| corner[a] + s[a] * size);
            let lo: [f64; 3] = std::array::from_fn(|a| corner[a].min(other[a]));
            let hi: [f64; 3] = std::array::from_fn(|a| corner[a].max(other[a]));
            text.push_str(&format!("[[box]]\nmin = {lo:?}\nmax = {hi:?}\n"));
        }
        text.push_str("[[sphere]]\ncenter = [0, 0, -40]\nradius = 1\n");
        let scene = tracer::scene::Scene::parse("random", &text).unwrap();
        for wide in [false, true] {
            let (bvh, every) = if wide {
                (
                    slab3d_files::<f64>(&scene, BoxSearch::Bvh),
                    slab3d_files::<f64>(&scene, BoxSearch::EveryBox),
                )
            } else {
                (
                    slab3d_files::<f32>(&scene, BoxSearch::Bvh),
                    slab3d_files::<f32>(&scene, BoxSearch::EveryBox),
                )
            };
            assert_eq!(bvh.len(), every.len());
            for ((name, a), (_, b)) in bvh.iter().zip(&every) {
                assert!(a == b, "family {family}, f64 {wide}: {name:?} differs");
            }
        }
    }
}
