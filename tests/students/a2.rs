//! Assignment 2: every pixel's s and its direction s − e.

use super::Mistake;
use super::camera::Camera;
use super::json::{lines, v3};
use super::scene::Scene;
use serde_json::json;

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        out.push(json!({
            "pixel": [i, j],
            "ray": { "s": v3(ray.s), "direction_lecture": v3(ray.dir) }
        }));
    }
    lines(&out)
}
