//! Assignment 8: shadow rays. The nearest hit, its normal facing the eye, and for each
//! light L, N·L and the object (if any) that blocks a shadow ray from just off the surface.

use super::Mistake;
use super::camera::{Camera, Ray};
use super::json::{lines, num, v3};
use super::scene::Scene;
use super::vec3::{V3, add, dot, length, normalise, scale, sub};
use super::{a3, a5};
use serde_json::{Value, json};

/// The unit roundoff of doubles, u = 2⁻⁵³.
const U: f64 = 1.0 / 9007199254740992.0;

/// The labs' fixed epsilon (a distance along a unit shadow direction).
const LAB_EPSILON: f64 = 0.001;

/// The largest absolute component, ‖a‖∞.
fn inf_norm(a: V3) -> f64 {
    a[0].abs().max(a[1].abs()).max(a[2].abs())
}

/// The nearest hit of a primary ray: t, the object's index, the normal (not yet turned),
/// and R (the sphere's radius, 0 for a box).
struct Hit {
    t: f64,
    normal_axis: Option<usize>,
    sphere: Option<usize>,
    radius: f64,
}

fn nearest(scene: &Scene, ray: &Ray, mistakes: &[Mistake]) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut best_t = f64::INFINITY;
    for k in 0..scene.spheres.len() {
        let s = &scene.spheres[k];
        if let Some(t) = a3::intersect(ray, s, mistakes).t {
            if t < best_t {
                best_t = t;
                best = Some(Hit {
                    t,
                    normal_axis: None,
                    sphere: Some(k),
                    radius: s.radius,
                });
            }
        }
    }
    for k in 0..scene.boxes.len() {
        let h = a5::intersect(ray, &scene.boxes[k], mistakes);
        if let Some(t) = h.t {
            if t < best_t {
                best_t = t;
                // the face hit: the slab whose entry is tnear (its exit when the eye is inside)
                let mut axis = 0;
                for a in 0..3 {
                    if h.tnear >= 0.0 {
                        if h.slabs[a].0 == h.tnear {
                            axis = a;
                            break;
                        }
                    } else if h.slabs[a].1 == h.tfar {
                        axis = a;
                        break;
                    }
                }
                best = Some(Hit {
                    t,
                    normal_axis: Some(axis),
                    sphere: None,
                    radius: 0.0,
                });
            }
        }
    }
    best
}

/// The index of the nearest object met by o + s·d with s_min < s < s_max, every object
/// counted (spheres first, then boxes, as the scene numbers them).
fn blocker(scene: &Scene, o: V3, d: V3, s_min: f64, s_max: f64) -> Option<usize> {
    let ray = Ray {
        s: o,
        origin: o,
        dir: d,
    };
    let mut best = None;
    let mut best_s = s_max;
    for k in 0..scene.spheres.len() {
        let q = a3::intersect(&ray, &scene.spheres[k], &[]);
        if let Some((s0, s1)) = q.roots {
            // the nearer root past s_min
            let mut s = f64::INFINITY;
            if s0 > s_min {
                s = s0;
            } else if s1 > s_min {
                s = s1;
            }
            if s < best_s {
                best_s = s;
                best = Some(k);
            }
        }
    }
    let first = scene.spheres.len();
    for k in 0..scene.boxes.len() {
        let h = a5::intersect(&ray, &scene.boxes[k], &[]);
        if h.tnear <= h.tfar {
            let mut s = f64::INFINITY;
            if h.tnear > s_min {
                s = h.tnear;
            } else if h.tfar > s_min {
                s = h.tfar;
            }
            if s < best_s {
                best_s = s;
                best = Some(first + k);
            }
        }
    }
    best
}

fn lit(scene: &Scene, ray: &Ray, hit: &Hit, mistakes: &[Mistake]) -> Value {
    let e = ray.origin;
    let d = ray.dir;
    // 1. p = e + t·D
    let p = add(e, scale(d, hit.t));
    // 2. the unit normal, turned to face the eye
    let mut n = match hit.sphere {
        Some(k) => scale(sub(p, scene.spheres[k].center), 1.0 / hit.radius),
        None => {
            let mut axis_n = [0.0; 3];
            axis_n[hit.normal_axis.unwrap()] = 1.0;
            axis_n
        }
    };
    if dot(n, d) > 0.0 {
        n = scale(n, -1.0);
    }
    // the offset: δ = 64u·(‖e‖∞ + |t|·‖D‖∞ + ‖p‖∞ + R)
    let delta = 64.0 * U * (inf_norm(e) + hit.t.abs() * inf_norm(d) + inf_norm(p) + hit.radius);
    let o = add(p, scale(n, delta));

    let no_offset = mistakes.contains(&Mistake::NoOffset);
    let fixed_eps = mistakes.contains(&Mistake::FixedEpsilon);

    let mut lights = Vec::new();
    for k in 0..scene.lights.len() {
        let light = &scene.lights[k];
        let directional = light.kind == "directional";
        // 3. L, the unit vector from p towards the light
        let to_light = if directional {
            scale(light.direction, -1.0)
        } else {
            sub(light.position, p)
        };
        let l = normalise(to_light);
        let n_dot_l = dot(n, l);
        let mut blocked = Value::Null;
        if n_dot_l > 0.0 {
            let b = if fixed_eps {
                // the labs' patch: from p, unit direction, t > 0.001 up to the light
                let t_max = if directional {
                    f64::INFINITY
                } else {
                    length(to_light)
                };
                blocker(scene, p, l, LAB_EPSILON, t_max)
            } else {
                let origin = if no_offset { p } else { o };
                // o + s·(position − o), the light at s = 1; o + s·(−direction), any s > 0
                if directional {
                    blocker(
                        scene,
                        origin,
                        scale(light.direction, -1.0),
                        0.0,
                        f64::INFINITY,
                    )
                } else {
                    blocker(scene, origin, sub(light.position, origin), 0.0, 1.0)
                }
            };
            if let Some(index) = b {
                blocked = json!(index);
            }
        }
        lights.push(json!({
            "light": k,
            "L": v3(l),
            "N_dot_L": num(n_dot_l),
            "blocked_by": blocked,
        }));
    }
    json!({ "p": v3(p), "N": v3(n), "lights": lights })
}

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    for s in &scene.spheres {
        assert!(s.transform.is_none(), "assignment 8 has no transforms");
    }
    for b in &scene.boxes {
        assert!(b.transform.is_none(), "assignment 8 has no transforms");
    }
    let cam = Camera::new(&scene.camera, mistakes);
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        let line = match nearest(scene, &ray, mistakes) {
            Some(hit) => {
                json!({ "pixel": [i, j], "render": { "lit": lit(scene, &ray, &hit, mistakes) } })
            }
            None => json!({ "pixel": [i, j], "render": { "lit": null } }),
        };
        out.push(line);
    }
    lines(&out)
}
