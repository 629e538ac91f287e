//! Assignment 4: the x and y slab intervals of every box.

use super::Mistake;
use super::camera::Camera;
use super::json::{lines, pair};
use super::scene::Scene;
use serde_json::{Value, json};

/// The t interval for which o + t·d is between the planes lo and hi of one axis.
pub fn slab(lo: f64, hi: f64, o: f64, d: f64) -> (f64, f64) {
    if d == 0.0 {
        // parallel to the planes: every t if between them (boundary inside), else none
        return if lo <= o && o <= hi {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (f64::INFINITY, f64::NEG_INFINITY) // empty: t1 > t2
        };
    }
    // t1 = (x1 − o.x)/D.x, t2 = (x2 − o.x)/D.x, swapped so that t1 ≤ t2
    let t1 = (lo - o) / d;
    let t2 = (hi - o) / d;
    if t1 <= t2 { (t1, t2) } else { (t2, t1) }
}

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let first = scene.spheres.len(); // boxes are numbered after the spheres
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        let mut objects: Vec<Value> = Vec::new();
        for (k, b) in scene.boxes.iter().enumerate() {
            let x = slab(b.min[0], b.max[0], ray.origin[0], ray.dir[0]);
            let y = slab(b.min[1], b.max[1], ray.origin[1], ray.dir[1]);
            objects.push(json!({ "index": first + k, "x": pair(x), "y": pair(y) }));
        }
        out.push(json!({ "pixel": [i, j], "objects": objects }));
    }
    lines(&out)
}
