//! The sphere stage on the hard cases of issue #3: far, tiny and huge spheres, the
//! inside and behind cases, scaled directions, and random spheres against a higher-
//! precision reference.

mod common;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use tracer::precision::Real;
use tracer::scene::Scene;
use tracer::stages::camera::camera_frame;
use tracer::stages::sphere::{
    self, SphereCase, SphereRay, SphereReport, sphere_hit, sphere_lecture, sphere_stable,
};

fn report<T: Real>(scene: &Scene) -> SphereReport {
    let c = &scene.camera;
    sphere::report::<T>(scene, &camera_frame(c.eye, c.coi, c.up).unwrap())
}

/// `scenes/far_sphere.toml` with the eye moved to `distance` (1e4 in the file) and the
/// field of view narrowed to match.
fn far_sphere(distance: f64) -> Scene {
    let text = std::fs::read_to_string(common::repo("scenes/far_sphere.toml")).unwrap();
    let k = distance / 1e4;
    let dir = DVec3::new(1.0, 2.0, 3.0).normalize() * distance;
    let text = text
        .replace(
            "eye = [2672.612419124244, 5345.224838248488, 8017.837257372732]",
            &format!("eye = [{}, {}, {}]", dir.x, dir.y, dir.z),
        )
        .replace("fov_y = 0.0172", &format!("fov_y = {}", 0.0172 / k));
    Scene::parse("far_sphere", &text).unwrap()
}

#[test]
fn far_spheres_break_the_lecture_form_but_not_the_stable_form() {
    for distance in [1e4, 1e5] {
        let r = report::<f32>(&far_sphere(distance));
        println!(
            "far sphere at {distance:e}, f32, 320×240: lecture false hits {} misses {}, surface max {:.3e} R, \
             t median {:.2e}; stable false hits {} misses {}, surface max {:.3e} R, t median {:.2e} max {:.2e}; \
             band {} px",
            r.lecture.false_hits,
            r.lecture.false_misses,
            r.lecture.surface_distance.max,
            r.lecture.t_relative_error.median,
            r.stable.false_hits,
            r.stable.false_misses,
            r.stable.surface_distance.max,
            r.stable.t_relative_error.median,
            r.stable.t_relative_error.max,
            r.tangency_band_pixels,
        );
        // The lecture form misclassifies silhouette pixels…
        assert!(r.lecture.false_hits + r.lecture.false_misses > 0, "{r:#?}");
        // …and puts hit points far off the surface (a tenth of the radius or more).
        assert!(r.lecture.surface_distance.max > 0.1, "{r:#?}");
        // The stable form: no false verdicts outside the tangency band, accurate t.
        assert_eq!(
            (r.stable.false_hits, r.stable.false_misses),
            (0, 0),
            "{r:#?}"
        );
        assert!(r.stable.t_relative_error.median < 1e-6, "{r:#?}");
        // The sphere is actually in the picture.
        assert!(r.case_counts[1] > 10_000, "{r:#?}");
    }
}

/// `scenes/huge_sphere.toml` with radius `radius` and the eye 1 unit above it.
fn huge_sphere(radius: f64) -> Scene {
    let text = std::fs::read_to_string(common::repo("scenes/huge_sphere.toml")).unwrap();
    let text = text
        .replace(
            "eye = [0, 100001, 0]",
            &format!("eye = [0, {}, 0]", radius + 1.0),
        )
        .replace(
            "coi = [0, 100000, -10]",
            &format!("coi = [0, {radius}, -10]"),
        )
        .replace("radius = 100000", &format!("radius = {radius}"));
    Scene::parse("huge_sphere", &text).unwrap()
}

#[test]
fn huge_ground_spheres_show_where_f32_stops_being_enough() {
    println!("huge sphere as ground, eye 1 above, 320×240: median / p99 relative t error");
    let mut f32_stable = Vec::new();
    for radius in [1e3, 1e4, 1e5] {
        let scene = huge_sphere(radius);
        let (a, b) = (report::<f32>(&scene), report::<f64>(&scene));
        println!(
            "R = {radius:e}: f32 lecture {:.2e} / {:.2e}, f32 stable {:.2e} / {:.2e}; \
             f64 lecture {:.2e} / {:.2e}, f64 stable {:.2e} / {:.2e}",
            a.lecture.t_relative_error.median,
            a.lecture.t_relative_error.p99,
            a.stable.t_relative_error.median,
            a.stable.t_relative_error.p99,
            b.lecture.t_relative_error.median,
            b.lecture.t_relative_error.p99,
            b.stable.t_relative_error.median,
            b.stable.t_relative_error.p99,
        );
        // f64 is enough at every radius tried: better than 1e-9 at the median.
        assert!(b.stable.t_relative_error.median < 1e-9, "{b:#?}");
        assert_eq!((b.stable.false_hits, b.stable.false_misses), (0, 0));
        f32_stable.push(a.stable.t_relative_error.median);
    }
    // In f32 the error grows with R: c' = |f|² − R² is a difference of two numbers of
    // size R² (spacing R²·2^-23), so it is known only to ~R·2^-23·R/(2R) = R·6e-8 units.
    assert!(f32_stable[2] > 10.0 * f32_stable[0], "{f32_stable:?}");
    // At R = 1e5 one unit above the ground, f32 is off by more than 1e-3 of the distance.
    assert!(f32_stable[2] > 1e-3, "{f32_stable:?}");
}

#[test]
fn tiny_sphere_at_400_units() {
    // R = 0.1 seen from 400 units, the ray 0.095 from the centre line.
    let e = Vec3::ZERO;
    let c = Vec3::new(0.0, 0.0, -400.0);
    let d = (Vec3::new(0.095, 0.0, -400.0) - e).normalize();
    let stable = sphere_stable::<f32>(e, d, c, 0.1, 0.0).t.unwrap();
    let lecture_solve = sphere_lecture::<f32>(e, d, c, 0.1, 0.0);
    // The lecture's b² − 4ac' is below its own rounding bound: it cannot see the sphere
    // is crossed, and reports a graze at −b/2a.
    assert_eq!(lecture_solve.case, SphereCase::Graze);
    let lecture = lecture_solve.t.unwrap();
    println!("tiny sphere: stable t = {stable}, lecture t = {lecture}, exact 399.96876");
    assert!((stable - 399.9688).abs() < 1e-3, "{stable}");
    assert!((lecture - 399.9688).abs() > 0.02, "{lecture}");
}

#[test]
fn exact_tangency_reports_graze_at_5() {
    let s = sphere_stable::<f32>(Vec3::new(1.0, 0.0, -5.0), Vec3::Z, Vec3::ZERO, 1.0, 0.0);
    assert_eq!((s.case, s.t), (SphereCase::Graze, Some(5.0)));
}

#[test]
fn inside_behind_and_scaled_directions() {
    // Eye inside: the exit root.
    let s = sphere_stable::<f32>(
        Vec3::new(0.2, 0.1, 0.0),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::ZERO,
        1.0,
        0.0,
    );
    let exit = (1.0f32 - 0.05).sqrt();
    assert!((s.t.unwrap() - exit).abs() < 1e-6, "{s:?}");
    // Both roots behind: a miss although disc > 0.
    let s = sphere_stable::<f32>(Vec3::new(0.0, 0.0, 3.0), Vec3::Z, Vec3::ZERO, 1.0, 0.0);
    assert!(s.disc > 0.0 && s.t.is_none(), "{s:?}");
    // D scaled by 1e-3 and 1e3: t scales inversely, the hit point stays.
    let (e, d, c) = (
        Vec3::new(3.0, 2.0, 9.0),
        Vec3::new(-0.3, -0.2, -0.9),
        Vec3::new(0.1, 0.0, 0.2),
    );
    let hit = |k: f32| e + d * k * sphere_stable::<f32>(e, d * k, c, 1.5, 0.0).t.unwrap();
    for k in [1e-3, 1e3] {
        assert!(
            (hit(k) - hit(1.0)).length() < 1e-5,
            "{:?} vs {:?}",
            hit(k),
            hit(1.0)
        );
    }
}

/// Random spheres (radius 1e-3 … 1e3, centres up to 1e4) and rays aimed near them from up
/// to 1e4 away.
fn sphere_and_ray() -> impl Strategy<Value = (Vec3, f32, Vec3, Vec3)> {
    let coord = -1e4f32..1e4;
    (
        (coord.clone(), coord.clone(), coord.clone()),
        -3.0f32..3.0,
        (coord.clone(), coord.clone(), coord),
        (-1.3f32..1.3, -1.3f32..1.3, -1.3f32..1.3),
    )
        .prop_map(|(c, log_r, e, aim)| {
            let c = Vec3::new(c.0, c.1, c.2);
            let r = 10f32.powf(log_r);
            let target = c + Vec3::new(aim.0, aim.1, aim.2) * r;
            let e = Vec3::new(e.0, e.1, e.2);
            (c, r, e, target - e)
        })
}

proptest! {
    #![proptest_config(common::proptest_config(20_000))]

    /// The renderer's `sphere_hit` (with its far-miss shortcut) returns exactly the stable
    /// solve's root, for rays aimed near the sphere and for rays aimed anywhere.
    #[test]
    fn sphere_hit_is_the_stable_solve((c, r, e, d) in sphere_and_ray(), scatter in 0.0f32..1e4) {
        prop_assume!(d.length() > 1e-3 * r);
        for d in [d, d + Vec3::new(scatter, -0.5 * scatter, 0.25 * scatter)] {
            let full = sphere_stable::<f32>(e, d, c, r, 0.0).t;
            let fast = sphere_hit::<f32>(&SphereRay::new(e, d), c, r, 0.0);
            prop_assert_eq!(full.map(f32::to_bits), fast.map(f32::to_bits));
        }
    }

    /// And for rays from just off the sphere's surface (a shadow ray from its own hit, the
    /// case of `sphere_hit`'s leaving shortcut), outward, inward and grazing, just inside
    /// and just outside, at every scale.
    #[test]
    fn sphere_hit_is_the_stable_solve_from_the_surface(
        c in (-1e4f32..1e4, -1e4f32..1e4, -1e4f32..1e4),
        log_r in -3.0f32..3.0,
        n in (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
        d in (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
        lift in -1e-5f32..1e-5,
        graze in prop::bool::ANY,
        t_min in prop::sample::select(vec![0.0f32, 1e-3]),
    ) {
        let (c, n, d) = (Vec3::new(c.0, c.1, c.2), Vec3::new(n.0, n.1, n.2), Vec3::new(d.0, d.1, d.2));
        prop_assume!(n.length() > 1e-3 && d.length() > 1e-3);
        let r = 10f32.powf(log_r);
        let n = n.normalize();
        let e = c + n * (r * (1.0 + lift));
        // Grazing: the direction turned into the tangent plane, up to a hair.
        let d = if graze { d - n * (d.dot(n) * (1.0 - lift)) } else { d };
        prop_assume!(d.length() > 1e-6);
        let full = sphere_stable::<f32>(e, d, c, r, t_min).t;
        let fast = sphere_hit::<f32>(&SphereRay::new(e, d), c, r, t_min);
        prop_assert_eq!(full.map(f32::to_bits), fast.map(f32::to_bits));
        let (e, d, c) = (e.as_dvec3(), d.as_dvec3(), c.as_dvec3());
        let full = sphere_stable::<f64>(e, d, c, f64::from(r), f64::from(t_min)).t;
        let fast = sphere_hit::<f64>(&SphereRay::new(e, d), c, f64::from(r), f64::from(t_min));
        prop_assert_eq!(full.map(f64::to_bits), fast.map(f64::to_bits));
    }

    /// Stated bound: the stable hit point is within 32·ε·(|e| + |c| + 2R) of the sphere
    /// (ε = 2^-24): the rounding of the point itself (ε·|p|) plus a relative error of t
    /// of a few γ, times |t·D| ≤ |f| + R. And outside the tangency band the verdict is
    /// the reference's.
    #[test]
    fn stable_form_hits_lie_on_the_sphere_and_agree_with_f64((c, r, e, d) in sphere_and_ray()) {
        prop_assume!(d.length() > 1e-3 * r);
        let s = sphere_stable::<f32>(e, d, c, r, 0.0);
        let reference = sphere_stable::<f64>(e.as_dvec3(), d.as_dvec3(), c.as_dvec3(), f64::from(r), 0.0);
        // The run's own bound on h, doubled, defines the band (as in the stage).
        let h_ref = reference.disc / (4.0 * reference.a);
        let h_bound = f64::from(s.disc_bound) / (4.0 * f64::from(s.a));
        // The bound holds: the f32 h is within it of the reference h.
        let h = f64::from(s.disc) / (4.0 * f64::from(s.a));
        prop_assert!((h - h_ref).abs() <= h_bound, "h {h} ref {h_ref} bound {h_bound}");
        if h_ref.abs() > 2.0 * h_bound {
            prop_assert_eq!(s.t.is_some(), reference.t.is_some(), "{:?} vs {:?}", s, reference);
        }
        if let Some(t) = s.t {
            let p = (e + d * t).as_dvec3();
            let off = ((p - c.as_dvec3()).length() - f64::from(r)).abs();
            let bound = 32.0 * f32::UNIT_ROUNDOFF * (f64::from(e.length()) + f64::from(c.length()) + 2.0 * f64::from(r));
            prop_assert!(off <= bound, "hit point {off} off the surface, bound {bound}");
        }
    }
}

/// The case maps paint every false hit red and every false miss white: on the far
/// sphere in f32 the lecture form's map shows exactly the pixels sphere.json counts,
/// and the stable form's none.
#[test]
fn case_maps_show_the_wrong_verdicts() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::repo("scenes/far_sphere.toml");
    let o = common::tracer(
        dir.path(),
        &[
            "--stage",
            "sphere",
            "--precision",
            "f32",
            "--scene",
            scene.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/sphere.json")).unwrap())
            .unwrap();
    for (file, form) in [
        ("sphere.cases_lecture.png", "lecture"),
        ("sphere.cases.png", "stable"),
    ] {
        let img = image::open(dir.path().join("out").join(file))
            .unwrap()
            .to_rgb8();
        // The 320 × 240 map is drawn 1:1 below the 44 px title line.
        let count = |rgb: [u8; 3]| {
            (44..44 + 240)
                .flat_map(|y| (0..320).map(move |x| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0 == rgb)
                .count() as u64
        };
        let report = &json["report"][form];
        assert_eq!(
            count([235, 25, 25]),
            report["false_hits"].as_u64().unwrap(),
            "{file}"
        );
        assert_eq!(
            count([255, 255, 255]),
            report["false_misses"].as_u64().unwrap(),
            "{file}"
        );
    }
    assert!(json["report"]["lecture"]["false_hits"].as_u64().unwrap() > 1000);
}

/// The stage's files, by name.
fn stage_files<T: Real>(
    scene: &Scene,
    search: sphere::SphereSearch,
) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let artifacts = sphere::run_with::<T>(scene, &frame, &|| (), search);
    common::written(artifacts, "sphere", T::NAME, c.resolution)
}

#[test]
fn the_index_finds_what_solving_every_sphere_finds() {
    // Scenes where the margins matter: a far cluster (the lecture form's false hits and
    // graze bands are wide there in f32), spheres from 1e-3 to 1e3, the eye inside some,
    // spheres behind the eye, and near-tangent neighbours. Every file must be the same
    // bytes as with every sphere solved for every pixel.
    let mut rng = common::Rng(681);
    let families: [(f64, f64, (f64, f64)); 5] = [
        (1e0, 6.0, (0.05, 1.5)),
        (2e3, 40.0, (0.2, 8.0)),
        (5e4, 300.0, (1.0, 60.0)),
        (1e1, 30.0, (1e-3, 1e3)),
        // Tiny spheres far away: the lecture form's closeness is mostly rounding there, so
        // the search must count the rounding in its bounds.
        (1e4, 50.0, (1e-3, 1e-2)),
    ];
    for (family, (distance, spread, radii)) in families.into_iter().enumerate() {
        let mut text = format!(
            "[camera]\neye = [0, 0, {distance}]\ncoi = [0, 0, 0]\nfov_y = {}\nresolution = [40, 30]\n",
            (2.0 * (1.2 * spread / distance.max(spread)).atan().to_degrees()).min(120.0)
        );
        for _ in 0..150 {
            let c = [
                rng.uniform(-spread, spread),
                rng.uniform(-spread, spread),
                rng.uniform(-spread, spread) + if family == 3 { distance * 0.5 } else { 0.0 },
            ];
            let r = (rng.uniform(radii.0.ln(), radii.1.ln())).exp();
            text.push_str(&format!(
                "[[sphere]]\ncenter = [{:?}, {:?}, {:?}]\nradius = {r:?}\n",
                c[0], c[1], c[2]
            ));
        }
        let scene = Scene::parse("random", &text).unwrap();
        // The index must leave spheres out, or the comparison shows nothing.
        let c = &scene.camera;
        let plane = tracer::stages::camera::ImagePlane::<f32>::new(
            c,
            &camera_frame(c.eye, c.coi, c.up).unwrap(),
        );
        let spheres: Vec<sphere::SphereAt<f32>> =
            scene.spheres.iter().map(sphere::SphereAt::new).collect();
        let index = sphere::SphereIndex::new(&spheres);
        let (mut kept, mut ids) = (0, Vec::new());
        for j in 0..30 {
            for i in 0..40 {
                let d = tracer::stages::rays::direction_camera(&plane, i, j);
                let e = plane.e.to_array().map(f64::from);
                index.candidates(e, d.to_array().map(f64::from), &mut ids, &mut Vec::new());
                kept += ids.len();
            }
        }
        let per_pixel = kept as f64 / 1200.0;
        eprintln!("family {family}: {per_pixel} candidates a pixel of 150 spheres");
        assert!(
            per_pixel < 75.0,
            "family {family}: {per_pixel} candidates a pixel"
        );
        for wide in [false, true] {
            let (indexed, every) = if wide {
                (
                    stage_files::<f64>(&scene, sphere::SphereSearch::Index),
                    stage_files::<f64>(&scene, sphere::SphereSearch::EverySphere),
                )
            } else {
                (
                    stage_files::<f32>(&scene, sphere::SphereSearch::Index),
                    stage_files::<f32>(&scene, sphere::SphereSearch::EverySphere),
                )
            };
            assert_eq!(indexed.len(), every.len());
            for ((name, a), (_, b)) in indexed.iter().zip(&every) {
                assert!(a == b, "family {family}, f64 {wide}: {name:?} differs");
            }
        }
    }
}
