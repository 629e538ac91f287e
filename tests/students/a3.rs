//! Assignment 3: the ray–sphere quadratic for every pixel and every sphere.

use super::Mistake;
use super::camera::{Camera, Ray};
use super::json::{lines, num, opt, pair};
use super::scene::{Scene, Sphere};
use super::vec3::{dot, sub};
use serde_json::{Value, json};

pub struct Quadratic {
    pub a: f64,
    pub b: f64,
    pub c_prime: f64,
    pub disc: f64,
    pub case: &'static str,
    pub roots: Option<(f64, f64)>,
    pub t: Option<f64>,
}

/// a·t² + b·t + c' = 0 for the ray e + t·D and the sphere (c, R).
pub fn intersect(ray: &Ray, sphere: &Sphere, mistakes: &[Mistake]) -> Quadratic {
    let d = ray.dir;
    let ec = sub(ray.origin, sphere.center); // e − c
    let a = dot(d, d); // a = D·D
    let b = 2.0 * dot(d, ec); // b = 2·D·(e − c)
    let c_prime = dot(ec, ec) - sphere.radius * sphere.radius; // c' = |e − c|² − R²
    let disc = b * b - 4.0 * a * c_prime; // disc = b² − 4ac'
    let (case, roots) = if disc < 0.0 {
        ("miss", None)
    } else {
        // t = (−b ± √disc)/2a, smaller first (a > 0)
        let root = disc.sqrt();
        let t0 = (-b - root) / (2.0 * a);
        let t1 = (-b + root) / (2.0 * a);
        (if disc == 0.0 { "graze" } else { "two" }, Some((t0, t1)))
    };
    let t = roots.and_then(|r| kept_root(r, mistakes));
    Quadratic {
        a,
        b,
        c_prime,
        disc,
        case,
        roots,
        t,
    }
}

/// The smallest root t > 0; none when both are behind the eye.
fn kept_root((t0, t1): (f64, f64), mistakes: &[Mistake]) -> Option<f64> {
    if mistakes.contains(&Mistake::LargerRoot) {
        return if t1 > 0.0 { Some(t1) } else { None };
    }
    if t0 > 0.0 {
        Some(t0)
    } else if t1 > 0.0 {
        Some(t1)
    } else {
        None
    }
}

fn entry(index: usize, q: &Quadratic) -> Value {
    json!({
        "index": index,
        "a": num(q.a),
        "b": num(q.b),
        "c_prime": num(q.c_prime),
        "disc": num(q.disc),
        "case": q.case,
        "roots": q.roots.map(pair).unwrap_or(Value::Null),
        "t": opt(q.t),
    })
}

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        let objects: Vec<Value> = scene
            .spheres
            .iter()
            .enumerate()
            .map(|(k, s)| entry(k, &intersect(&ray, s, mistakes)))
            .collect();
        out.push(json!({ "pixel": [i, j], "objects": objects }));
    }
    lines(&out)
}
