//! Assignment 1: the camera frame, one line for pixel [0, 0].

use super::Mistake;
use super::camera::Camera;
use super::json::{lines, num, v3};
use super::scene::Scene;
use serde_json::json;

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let line = json!({
        "pixel": [0, 0],
        "camera": {
            "N": v3(cam.big_n),
            "n": v3(cam.n),
            "U": v3(cam.big_u),
            "u": v3(cam.u),
            "v": v3(cam.v),
            "H": num(cam.h),
            "W": num(cam.w),
            "C": v3(cam.c),
            "L": v3(cam.l),
        }
    });
    lines(&[line])
}
