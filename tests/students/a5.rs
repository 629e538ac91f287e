//! Assignment 5: boxes by their three slabs, tnear, tfar and the hit.

use super::Mistake;
use super::a4::slab;
use super::camera::{Camera, Ray};
use super::json::{lines, num, opt, pair};
use super::scene::{AaBox, Scene};
use serde_json::{Value, json};

pub struct BoxHit {
    pub slabs: [(f64, f64); 3],
    pub tnear: f64,
    pub tfar: f64,
    pub t: Option<f64>,
}

pub fn intersect(ray: &Ray, b: &AaBox, mistakes: &[Mistake]) -> BoxHit {
    let mut slabs = [(0.0, 0.0); 3];
    for axis in 0..3 {
        slabs[axis] = slab(b.min[axis], b.max[axis], ray.origin[axis], ray.dir[axis]);
    }
    // tnear = the latest entry, tfar = the earliest exit
    let tnear = slabs[0].0.max(slabs[1].0).max(slabs[2].0);
    let tfar = slabs[0].1.min(slabs[1].1).min(slabs[2].1);
    // a hit when tnear ≤ tfar and tfar ≥ 0
    let in_front = tfar >= 0.0 || mistakes.contains(&Mistake::NoTfarCheck);
    let t = if tnear <= tfar && in_front {
        // at tnear, or at tfar when the eye is inside the box
        Some(if tnear < 0.0 { tfar } else { tnear })
    } else {
        None
    };
    BoxHit {
        slabs,
        tnear,
        tfar,
        t,
    }
}

fn entry(index: usize, h: &BoxHit) -> Value {
    json!({
        "index": index,
        "x": pair(h.slabs[0]),
        "y": pair(h.slabs[1]),
        "z": pair(h.slabs[2]),
        "tnear": num(h.tnear),
        "tfar": num(h.tfar),
        "t": opt(h.t),
    })
}

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let first = scene.spheres.len(); // boxes are numbered after the spheres
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        let objects: Vec<Value> = scene
            .boxes
            .iter()
            .enumerate()
            .map(|(k, b)| entry(first + k, &intersect(&ray, b, mistakes)))
            .collect();
        out.push(json!({ "pixel": [i, j], "objects": objects }));
    }
    lines(&out)
}
