//! Assignment 7: the ray in object space, the unit shape's hit and the normal brought back
//! by the inverse transpose.

use super::Mistake;
use super::camera::{Camera, Ray};
use super::json::{lines, opt, v3};
use super::scene::{AaBox, Scene, Sphere, Transform};
use super::vec3::{V3, add, normalise, scale, sub};
use super::{a3, a5};
use serde_json::{Value, json};

/// A 3 × 3 matrix, m[row][column].
type M3 = [[f64; 3]; 3];

const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn mat_vec(m: &M3, v: V3) -> V3 {
    let mut r = [0.0; 3];
    for i in 0..3 {
        for k in 0..3 {
            r[i] += m[i][k] * v[k];
        }
    }
    r
}

fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                r[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    r
}

fn transpose(m: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = m[j][i];
        }
    }
    r
}

/// A⁻¹ = adj(A)/det(A), the adjugate the transpose of the cofactors.
fn inverse(m: &M3) -> M3 {
    // cofactor C_ij, its sign (−1)^(i+j) included by taking the rows and columns cyclically
    let mut cof = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            cof[i][j] = m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1];
        }
    }
    // det(A) by the first row
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    assert!(det != 0.0, "the transform is singular");
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            inv[i][j] = cof[j][i] / det;
        }
    }
    inv
}

/// The placement p = A·p′ + c: A = R·S and c the translation (the identity without one).
fn placement(t: &Option<Transform>) -> (M3, V3) {
    let t = match t {
        Some(t) => t,
        None => return (IDENTITY, [0.0, 0.0, 0.0]),
    };
    // S = diag(sx, sy, sz)
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        s[i][i] = t.scale[i];
    }
    // Rodrigues: R = cos θ·I + sin θ·[a]× + (1 − cos θ)·a aᵀ, a the unit axis
    let a = normalise(t.axis);
    let theta = t.angle.to_radians();
    let (sin, cos) = theta.sin_cos();
    let cross_a: M3 = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = cos * IDENTITY[i][j] + sin * cross_a[i][j] + (1.0 - cos) * a[i] * a[j];
        }
    }
    (mat_mul(&r, &s), t.translate)
}

/// One object's placement with what the student derives from it.
struct Placed {
    a: M3,
    c: V3,
    a_inv: M3,
}

impl Placed {
    fn new(t: &Option<Transform>) -> Placed {
        let (a, c) = placement(t);
        Placed {
            a,
            c,
            a_inv: inverse(&a),
        }
    }

    /// The ray in object space: e′ = A⁻¹(e − c), D′ = A⁻¹D (not normalised).
    fn object_ray(&self, ray: &Ray, mistakes: &[Mistake]) -> Ray {
        let has = |m| mistakes.contains(&m);
        let (e_obj, mut d_obj) = if has(Mistake::ForwardMap) {
            // the ray mapped by M instead of M⁻¹
            (
                add(mat_vec(&self.a, ray.origin), self.c),
                mat_vec(&self.a, ray.dir),
            )
        } else if has(Mistake::NoTranslation) {
            // e′ = A⁻¹e, c forgotten
            (
                mat_vec(&self.a_inv, ray.origin),
                mat_vec(&self.a_inv, ray.dir),
            )
        } else {
            (
                mat_vec(&self.a_inv, sub(ray.origin, self.c)),
                mat_vec(&self.a_inv, ray.dir),
            )
        };
        if has(Mistake::DObjectNormalised) {
            d_obj = normalise(d_obj);
        }
        Ray {
            s: add(e_obj, d_obj),
            origin: e_obj,
            dir: d_obj,
        }
    }

    /// N = A⁻ᵀn′/|A⁻ᵀn′| (or A·n′ normalised, like a tangent, by mistake).
    fn world_normal(&self, n_obj: V3, mistakes: &[Mistake]) -> V3 {
        if mistakes.contains(&Mistake::NormalByA) {
            normalise(mat_vec(&self.a, n_obj))
        } else {
            normalise(mat_vec(&transpose(&self.a_inv), n_obj))
        }
    }
}

fn entry(index: usize, obj: &Ray, t: Option<f64>, normal: Option<V3>) -> Value {
    json!({
        "index": index,
        "e_object": v3(obj.origin),
        "D_object": v3(obj.dir),
        "t": opt(t),
        "normal": normal.map(v3).unwrap_or(Value::Null),
    })
}

/// The ellipsoid: the unit sphere of assignment 3 in object space; n′ = p′.
fn sphere_entry(index: usize, ray: &Ray, s: &Sphere, mistakes: &[Mistake]) -> Value {
    assert!(
        s.center == [0.0, 0.0, 0.0] && s.radius == 1.0,
        "a transformed sphere is the unit sphere"
    );
    let placed = Placed::new(&s.transform);
    let obj = placed.object_ray(ray, mistakes);
    let unit = Sphere {
        center: [0.0, 0.0, 0.0],
        radius: 1.0,
        color: s.color,
        transform: None,
    };
    let t = a3::intersect(&obj, &unit, mistakes).t;
    let mut normal = None;
    if let Some(t) = t {
        // p′ = e′ + t·D′, on the unit sphere its own outward normal
        let p_obj = add(obj.origin, scale(obj.dir, t));
        normal = Some(placed.world_normal(p_obj, mistakes));
    }
    entry(index, &obj, t, normal)
}

/// The oriented box: the cube [−1, 1]³ of assignment 5 in object space; n′ = ±x, ±y or ±z.
fn box_entry(index: usize, ray: &Ray, b: &AaBox, mistakes: &[Mistake]) -> Value {
    assert!(
        b.min == [-1.0, -1.0, -1.0] && b.max == [1.0, 1.0, 1.0],
        "a transformed box is the cube [-1, 1]^3"
    );
    let placed = Placed::new(&b.transform);
    let obj = placed.object_ray(ray, mistakes);
    let unit = AaBox {
        min: [-1.0, -1.0, -1.0],
        max: [1.0, 1.0, 1.0],
        color: b.color,
        transform: None,
    };
    let hit = a5::intersect(&obj, &unit, mistakes);
    let mut normal = None;
    if let Some(t) = hit.t {
        let mut n_obj = [0.0; 3];
        if t == hit.tnear {
            // entering through the slab whose entry is tnear: the face against the ray
            for k in 0..3 {
                if hit.slabs[k].0 == hit.tnear {
                    n_obj[k] = if obj.dir[k] > 0.0 { -1.0 } else { 1.0 };
                    break;
                }
            }
        } else {
            // from inside: leaving through the slab whose exit is tfar
            for k in 0..3 {
                if hit.slabs[k].1 == hit.tfar {
                    n_obj[k] = if obj.dir[k] > 0.0 { 1.0 } else { -1.0 };
                    break;
                }
            }
        }
        normal = Some(placed.world_normal(n_obj, mistakes));
    }
    entry(index, &obj, hit.t, normal)
}

pub fn submission(scene: &Scene, mistakes: &[Mistake]) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let first = scene.spheres.len(); // boxes are numbered after the spheres
    let mut out = Vec::new();
    for (i, j) in cam.pixels() {
        let ray = cam.ray(i, j, mistakes);
        let mut objects: Vec<Value> = Vec::new();
        for (k, s) in scene.spheres.iter().enumerate() {
            objects.push(sphere_entry(k, &ray, s, mistakes));
        }
        for (k, b) in scene.boxes.iter().enumerate() {
            objects.push(box_entry(first + k, &ray, b, mistakes));
        }
        out.push(json!({ "pixel": [i, j], "objects": objects }));
    }
    lines(&out)
}
