//! A student who computes in `float` (f32) throughout, as the handouts allow ("the
//! tolerance also forgives `float`"): assignments 1 to 5, the lecture's formulas in
//! single precision, the ray `D = s − e` of assignment 2 used for the objects.

use super::scene::Scene;
use serde_json::{Value, json};

type F3 = [f32; 3];

fn f3(v: [f64; 3]) -> F3 {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}
fn sub(a: F3, b: F3) -> F3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: F3, b: F3) -> F3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn mul(a: F3, k: f32) -> F3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn dot(a: F3, b: F3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: F3, b: F3) -> F3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: F3) -> F3 {
    mul(a, 1.0 / dot(a, a).sqrt())
}
fn num(x: f32) -> Value {
    if x == f32::INFINITY {
        json!("inf")
    } else if x == f32::NEG_INFINITY {
        json!("-inf")
    } else {
        json!(x)
    }
}
fn vec(a: F3) -> Value {
    json!([num(a[0]), num(a[1]), num(a[2])])
}

/// The slab interval of one axis, sorted; the handout's rule when `d` is 0.
fn slab(lo: f32, hi: f32, o: f32, d: f32) -> (f32, f32) {
    if d == 0.0 {
        return if lo <= o && o <= hi {
            (f32::NEG_INFINITY, f32::INFINITY)
        } else {
            (f32::INFINITY, f32::NEG_INFINITY)
        };
    }
    let (t1, t2) = ((lo - o) / d, (hi - o) / d);
    if t1 > t2 { (t2, t1) } else { (t1, t2) }
}

/// Assignment `n`'s JSON Lines, in `float`.
pub fn submission(n: u32, scene: &str) -> Vec<u8> {
    let scene = Scene::parse(scene);
    let c = &scene.camera;
    let (e, coi, up) = (f3(c.eye), f3(c.coi), f3(c.up));
    let big_n = sub(e, coi);
    let nn = unit(big_n);
    let big_u = cross(up, nn);
    let u = unit(big_u);
    let v = cross(nn, u);
    let d = c.distance as f32;
    let h = 2.0 * d * ((c.fov_y as f32).to_radians() / 2.0).tan();
    let w = h * c.aspect as f32;
    let centre = sub(e, mul(nn, d));
    let l = sub(sub(centre, mul(u, w / 2.0)), mul(v, h / 2.0));
    let [x, y] = [c.resolution[0], c.resolution[1]];
    let mut out = String::new();
    let pixels: Vec<(usize, usize)> = if n == 1 {
        vec![(0, 0)]
    } else {
        (0..y).flat_map(|j| (0..x).map(move |i| (i, j))).collect()
    };
    for (i, j) in pixels {
        let s = add(
            add(l, mul(u, (i as f32 + 0.5) * w / x as f32)),
            mul(v, (j as f32 + 0.5) * h / y as f32),
        );
        let dir = sub(s, e);
        let line = match n {
            1 => json!({"pixel": [i, j], "camera": {
                "N": vec(big_n), "n": vec(nn), "U": vec(big_u), "u": vec(u), "v": vec(v),
                "H": num(h), "W": num(w), "C": vec(centre), "L": vec(l)}}),
            2 => json!({"pixel": [i, j], "ray": {"s": vec(s), "direction_lecture": vec(dir)}}),
            3 => {
                let objects: Vec<Value> = scene
                    .spheres
                    .iter()
                    .enumerate()
                    .map(|(k, sp)| {
                        let ec = sub(e, f3(sp.center));
                        let r = sp.radius as f32;
                        let (a, b, cp) = (dot(dir, dir), 2.0 * dot(dir, ec), dot(ec, ec) - r * r);
                        let disc = b * b - 4.0 * a * cp;
                        let (case, roots, t) = if disc < 0.0 {
                            ("miss", Value::Null, Value::Null)
                        } else {
                            let q = disc.sqrt();
                            let (t0, t1) = ((-b - q) / (2.0 * a), (-b + q) / (2.0 * a));
                            let t = if t0 > 0.0 {
                                num(t0)
                            } else if t1 > 0.0 {
                                num(t1)
                            } else {
                                Value::Null
                            };
                            let case = if disc == 0.0 { "graze" } else { "two" };
                            (case, json!([num(t0), num(t1)]), t)
                        };
                        json!({"index": k, "a": num(a), "b": num(b), "c_prime": num(cp),
                            "disc": num(disc), "case": case, "roots": roots, "t": t})
                    })
                    .collect();
                json!({"pixel": [i, j], "objects": objects})
            }
            _ => {
                let first = scene.spheres.len();
                let objects: Vec<Value> = scene
                    .boxes
                    .iter()
                    .enumerate()
                    .map(|(k, b)| {
                        let (lo, hi) = (f3(b.min), f3(b.max));
                        let iv: Vec<(f32, f32)> =
                            (0..3).map(|a| slab(lo[a], hi[a], e[a], dir[a])).collect();
                        let pair = |p: (f32, f32)| json!([num(p.0), num(p.1)]);
                        if n == 4 {
                            return json!({"index": first + k, "x": pair(iv[0]), "y": pair(iv[1])});
                        }
                        let tnear = iv[0].0.max(iv[1].0).max(iv[2].0);
                        let tfar = iv[0].1.min(iv[1].1).min(iv[2].1);
                        let t = if tnear <= tfar && tfar >= 0.0 {
                            num(if tnear < 0.0 { tfar } else { tnear })
                        } else {
                            Value::Null
                        };
                        json!({"index": first + k, "x": pair(iv[0]), "y": pair(iv[1]), "z": pair(iv[2]),
                            "tnear": num(tnear), "tfar": num(tfar), "t": t})
                    })
                    .collect();
                json!({"pixel": [i, j], "objects": objects})
            }
        };
        out.push_str(&line.to_string());
        out.push('\n');
    }
    out.into_bytes()
}
