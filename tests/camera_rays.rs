//! The camera frame and the pixel-to-ray mapping on hard inputs.

mod common;

use glam::DVec3;
use proptest::prelude::*;
use tracer::scene::Scene;
use tracer::stages::camera::{self, MIN_SIN_UP_VIEW, camera_frame, orthonormality_errors};
use tracer::stages::rays;

fn load(path: &str) -> Scene {
    Scene::load(Some(&common::repo(path))).unwrap()
}

fn frame_of(scene: &Scene) -> camera::Frame {
    let c = &scene.camera;
    camera_frame(c.eye, c.coi, c.up).unwrap()
}

#[test]
fn far_eye_breaks_the_lecture_form_in_f32_but_not_the_camera_space_form() {
    let scene = load("scenes/far_eye.toml");
    let report = rays::report::<f32>(&scene, &frame_of(&scene));
    println!(
        "far_eye f32: lecture max {:.3} mean {:.3} pitch; camera-space max {:.2e} pitch; \
         identical adjacent lecture rays {} of {}",
        report.error_lecture_pitch.max,
        report.error_lecture_pitch.mean,
        report.error_camera_pitch.max,
        report.identical_adjacent_lecture,
        report.adjacent_pairs
    );
    assert!(report.error_lecture_pitch.max > 1.0, "{report:?}");
    assert!(report.error_camera_pitch.max < 1e-3, "{report:?}");
    // The lecture form also collapses neighbouring pixels onto the same ray.
    assert!(report.identical_adjacent_lecture > report.adjacent_pairs / 10);
    assert_eq!(report.identical_adjacent_camera, 0);
}

#[test]
fn far_eye_in_f64_is_fine_for_both_forms() {
    let scene = load("scenes/far_eye.toml");
    let report = rays::report::<f64>(&scene, &frame_of(&scene));
    assert_eq!(report.reference, "dd");
    assert!(report.error_lecture_pitch.max < 1e-6, "{report:?}");
    assert!(report.error_camera_pitch.max < 1e-9, "{report:?}");
    // Measured against double-double, so the f64 error is visible and not zero.
    assert!(report.error_camera_pitch.max > 0.0);
}

#[test]
fn near_the_origin_both_forms_are_within_a_small_fraction_of_a_pixel_in_f32() {
    let scene = Scene::load(None).unwrap();
    let report = rays::report::<f32>(&scene, &frame_of(&scene));
    assert!(report.error_lecture_pitch.max < 1e-2, "{report:?}");
    assert!(report.error_camera_pitch.max < 1e-3, "{report:?}");
}

fn vec3(range: f64) -> impl Strategy<Value = DVec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(common::proptest_config(4000))]

    /// Any accepted camera gives a frame orthonormal to 1e-12 (what `camera_frame`
    /// promises once it accepts the camera).
    #[test]
    fn accepted_cameras_have_orthonormal_frames(eye in vec3(1e6), coi in vec3(1e6), up in vec3(10.0)) {
        if let Ok(f) = camera_frame(eye, coi, up) {
            let errs = orthonormality_errors(&f);
            prop_assert!(errs.iter().all(|&e| e < 1e-12), "{errs:?}");
            // Right-handed: u × v = n.
            prop_assert!((f.u.cross(f.v) - f.n).length() < 1e-12);
        }
    }

    /// Up vectors just outside the threshold are the hardest accepted case.
    #[test]
    fn nearly_parallel_up_just_above_the_threshold(eye in vec3(1e3), coi in vec3(1e3), k in 1.0f64..20.0, spin in 0.0f64..std::f64::consts::TAU) {
        prop_assume!((eye - coi).length() > 1e-3);
        let n = (eye - coi).normalize();
        let side = n.any_orthonormal_vector();
        let side = side * spin.cos() + n.cross(side) * spin.sin();
        let angle = (MIN_SIN_UP_VIEW * k).asin();
        let up = n * angle.cos() + side * angle.sin();
        let f = camera_frame(eye, coi, up).unwrap();
        let errs = orthonormality_errors(&f);
        prop_assert!(errs.iter().all(|&e| e < 1e-12), "{errs:?}");
    }
}
