//! The TOML scene, with the README's defaults for every key left out.

use super::vec3::V3;
use toml::{Table, Value};

pub struct CameraSpec {
    pub eye: V3,
    pub coi: V3,
    pub up: V3,
    pub fov_y: f64,
    pub distance: f64,
    pub resolution: [usize; 2],
    pub aspect: f64,
}

/// Assignment 7's placement of a unit shape: scale, then rotate, then translate.
pub struct Transform {
    pub scale: V3,
    /// The rotation's axis (not necessarily unit) and its angle in degrees.
    pub axis: V3,
    pub angle: f64,
    pub translate: V3,
}

pub struct Sphere {
    pub center: V3,
    pub radius: f64,
    pub color: V3,
    pub transform: Option<Transform>,
}

pub struct AaBox {
    pub min: V3,
    pub max: V3,
    pub color: V3,
    pub transform: Option<Transform>,
}

/// Assignment 8's lights: the `[[light]]` tables that are on, in file order.
pub struct Light {
    /// "point", "directional" (or "spot", not used by the assignments).
    pub kind: String,
    pub position: V3,
    /// The way the light travels (directional and spot).
    pub direction: V3,
}

pub struct Scene {
    pub background: V3,
    /// "flat" by default; assignment 8's scenes say "phong".
    #[allow(dead_code)]
    pub shading: String,
    pub camera: CameraSpec,
    pub spheres: Vec<Sphere>,
    pub boxes: Vec<AaBox>,
    /// Only the lights with `on = true` (the default); light k is the k-th of these.
    pub lights: Vec<Light>,
}

const DEFAULT_COLOR: V3 = [0.8, 0.8, 0.8];

fn number(v: &Value) -> f64 {
    match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        other => panic!("expected a number, found {other:?}"),
    }
}

fn vec3(v: &Value) -> V3 {
    let a = v.as_array().expect("expected an array of 3 numbers");
    [number(&a[0]), number(&a[1]), number(&a[2])]
}

fn vec3_or(t: &Table, key: &str, default: V3) -> V3 {
    t.get(key).map(vec3).unwrap_or(default)
}

fn number_or(t: &Table, key: &str, default: f64) -> f64 {
    t.get(key).map(number).unwrap_or(default)
}

fn tables<'a>(t: &'a Table, key: &str) -> Vec<&'a Table> {
    match t.get(key) {
        Some(Value::Array(items)) => items.iter().map(|v| v.as_table().unwrap()).collect(),
        _ => Vec::new(),
    }
}

/// `transform = { scale = [..], rotate = { axis = [..], angle = .. }, translate = [..] }`,
/// every part optional (the identity when left out).
fn transform(t: &Table) -> Option<Transform> {
    let tr = t
        .get("transform")?
        .as_table()
        .expect("transform must be a table");
    let mut axis = [0.0, 0.0, 1.0];
    let mut angle = 0.0;
    if let Some(r) = tr.get("rotate") {
        let r = r.as_table().expect("rotate must be a table");
        axis = vec3_or(r, "axis", axis);
        angle = number_or(r, "angle", 0.0);
    }
    Some(Transform {
        scale: vec3_or(tr, "scale", [1.0, 1.0, 1.0]),
        axis,
        angle,
        translate: vec3_or(tr, "translate", [0.0, 0.0, 0.0]),
    })
}

fn camera(t: &Table) -> CameraSpec {
    let resolution = match t.get("resolution") {
        Some(v) => {
            let a = v.as_array().unwrap();
            [number(&a[0]) as usize, number(&a[1]) as usize]
        }
        None => [640, 480],
    };
    // aspect = W/H, by default X/Y
    let aspect = number_or(t, "aspect", resolution[0] as f64 / resolution[1] as f64);
    CameraSpec {
        eye: vec3_or(t, "eye", [0.0, 0.0, 5.0]),
        coi: vec3_or(t, "coi", [0.0, 0.0, 0.0]),
        up: vec3_or(t, "up", [0.0, 1.0, 0.0]),
        fov_y: number_or(t, "fov_y", 60.0),
        distance: number_or(t, "distance", 1.0),
        resolution,
        aspect,
    }
}

impl Scene {
    pub fn parse(text: &str) -> Scene {
        let root: Table = toml::from_str(text).expect("the scene is not valid TOML");
        let empty = Table::new();
        let cam = root
            .get("camera")
            .and_then(Value::as_table)
            .unwrap_or(&empty);
        let spheres = tables(&root, "sphere")
            .into_iter()
            .map(|s| Sphere {
                center: vec3(&s["center"]),
                radius: number(&s["radius"]),
                color: vec3_or(s, "color", DEFAULT_COLOR),
                transform: transform(s),
            })
            .collect();
        let boxes = tables(&root, "box")
            .into_iter()
            .map(|b| AaBox {
                min: vec3(&b["min"]),
                max: vec3(&b["max"]),
                color: vec3_or(b, "color", DEFAULT_COLOR),
                transform: transform(b),
            })
            .collect();
        let mut lights = Vec::new();
        for l in tables(&root, "light") {
            let on = match l.get("on") {
                Some(v) => v.as_bool().expect("on must be true or false"),
                None => true,
            };
            if !on {
                continue; // a light that is off is left out (and not numbered)
            }
            lights.push(Light {
                kind: l["kind"]
                    .as_str()
                    .expect("kind must be a string")
                    .to_string(),
                position: vec3_or(l, "position", [0.0, 0.0, 1.0]),
                direction: vec3_or(l, "direction", [0.0, 0.0, -1.0]),
            });
        }
        let shading = match root.get("shading") {
            Some(v) => v.as_str().expect("shading must be a string").to_string(),
            None => "flat".to_string(),
        };
        Scene {
            background: vec3_or(&root, "background", [0.1, 0.1, 0.15]),
            shading,
            camera: camera(cam),
            spheres,
            boxes,
            lights,
        }
    }
}
