//! The usual mistakes of the lecture's assignments, recognised from a submission's
//! numbers: each mistake, applied to the reference's own values, predicts what a
//! student who made it would have submitted; when the prediction matches nearly every
//! pixel that differs, the grader names the mistake in one line.
//!
//! The predictions use only the reference trace's numbers and the tracer's own
//! functions. The camera and ray mistakes rebuild the pixel's point from the reference
//! frame: with `α = (s − C)·u` and `β = (s − C)·v` (the pixel's offsets across the image
//! plane, `(i+½)·W/X − W/2` and `(j+½)·H/Y − H/2`), the lecture's
//! `s = L + u·(i+½)·W/X + v·(j+½)·H/Y` is `s = C + u·α + v·β`, and a mistaken frame
//! `C', u', v'` gives `s' = C' + u'·α + v'·β`. The objects that ray meets are tested by
//! the same sphere and slab functions as the reference ([`crate::trace::sphere_trace`],
//! [`crate::trace::box_trace`]), in `f64`.

#![allow(non_snake_case)] // lecture symbols

use glam::{DMat3, DMat4, DVec3};
use serde_json::{Value, json};

use super::trace::{Recognised, Reference, explains};
use crate::error::Result;
use crate::scene::{AxisBox, Placed, Shape, Sphere};
use crate::shapes::placed::PlacedAt;
use crate::trace::{HitTrace, ObjectTrace, box_trace, offer_hit, placed_trace, sphere_trace};

/// A mistake the grader recognises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mistake {
    /// `u` and `v` exchanged.
    UvSwapped,
    /// `u = U`, never divided by `|U|` (and `v = n × U` with it).
    UNotNormalised,
    /// `n = (COI − e)/|COI − e|`: pointing into the scene.
    NFlipped,
    /// `U = n × V_up`: `u` and `v` both point the other way.
    CrossOrder,
    /// Rays through the pixels' corners where the reference's pass through their
    /// centres (or the other way round).
    HalfPixel,
    /// Rows counted from the top: row `j` is the reference's row `Y − 1 − j`.
    RowsFromTop,
    /// The larger root `(−b + √disc)/2a` kept instead of the smallest positive one.
    LargerRoot,
    /// A box hit when `tnear ≤ tfar`, without `tfar ≥ 0`: boxes behind the eye are hit.
    NoTfarCheck,
    /// A placed object's normal mapped by `A`, like a tangent, instead of `A⁻ᵀ`.
    NormalByA,
    /// `D′ = A⁻¹D` normalised: `t` becomes the object-space distance `t·|D′|`.
    DObjectNormalised,
    /// `e′ = A⁻¹e`: the translation `c` forgotten (the object met as if at the origin).
    NoTranslation,
    /// The ray mapped by `M` instead of `M⁻¹`: `e′ = A·e + c`, `D′ = A·D`.
    ForwardMap,
    /// Shadow rays from `p` itself: some hit the surface they start on (shadow acne).
    NoOffset,
    /// A fixed epsilon larger than an occluder's distance: the shadow ray skips it (a
    /// light leak).
    FixedEpsilon,
}

impl Mistake {
    /// Every mistake, in the order they are tried (the first that explains wins a tie).
    pub const ALL: &'static [Mistake] = &[
        Mistake::RowsFromTop,
        Mistake::HalfPixel,
        Mistake::UvSwapped,
        Mistake::UNotNormalised,
        Mistake::NFlipped,
        Mistake::CrossOrder,
        Mistake::LargerRoot,
        Mistake::NoTfarCheck,
        Mistake::NormalByA,
        Mistake::DObjectNormalised,
        Mistake::NoTranslation,
        Mistake::ForwardMap,
        Mistake::NoOffset,
        Mistake::FixedEpsilon,
    ];

    /// Its short name, as `--json` gives it.
    pub fn key(self) -> &'static str {
        match self {
            Mistake::UvSwapped => "uv_swapped",
            Mistake::UNotNormalised => "u_not_normalised",
            Mistake::NFlipped => "n_flipped",
            Mistake::CrossOrder => "cross_order",
            Mistake::HalfPixel => "half_pixel",
            Mistake::RowsFromTop => "rows_from_top",
            Mistake::LargerRoot => "larger_root",
            Mistake::NoTfarCheck => "no_tfar_check",
            Mistake::NormalByA => "normal_by_a",
            Mistake::DObjectNormalised => "d_object_normalised",
            Mistake::NoTranslation => "no_translation",
            Mistake::ForwardMap => "forward_map",
            Mistake::NoOffset => "no_offset",
            Mistake::FixedEpsilon => "fixed_epsilon",
        }
    }

    /// The line a student reads (`corner`: the reference puts rays through corners;
    /// `rows`: the image's height, when known).
    pub fn message(self, corner: bool, rows: Option<u64>) -> String {
        match self {
            Mistake::UvSwapped => "u and v are swapped: your u is the reference's v and your v its u (u = U / |U| runs along the image's rows, v = n × u up its columns)".to_string(),
            Mistake::UNotNormalised => "u is not normalised: your u is U = V_up × n itself, not U / |U| (and v = n × u inherits its length)".to_string(),
            Mistake::NFlipped => "n points the wrong way: yours is (COI − e)/|COI − e|, into the scene; the lecture's n = (e − COI)/|e − COI| points back at the eye".to_string(),
            Mistake::CrossOrder => "the cross product is the wrong way round: your u is n × V_up, the lecture's is V_up × n, so u and v both point the other way".to_string(),
            Mistake::HalfPixel if corner => "a half-pixel offset: your rays pass through the pixels' centres, s = L + u·(i+½)·W/X + v·(j+½)·H/Y; the reference's (made with --pixel-at corner) through their corners".to_string(),
            Mistake::HalfPixel => "a half-pixel offset: your rays pass through the pixels' lower-left corners, s = L + u·i·W/X + v·j·H/Y; the reference's through their centres, (i+½) and (j+½) (if your course puts s at the corner, grade against a reference made with --pixel-at corner)".to_string(),
            Mistake::RowsFromTop => format!(
                "rows counted from the top: your row j is the reference's row Y−1−j{} (j = 0 is the bottom row)",
                rows.map(|y| format!(", with Y = {y}")).unwrap_or_default()
            ),
            Mistake::LargerRoot => "the larger root kept: your t is (−b + √disc)/2a, the far side of the sphere; keep the smallest root t > 0".to_string(),
            Mistake::NoTfarCheck => "a box behind the eye is hit: you test tnear ≤ tfar without tfar ≥ 0 (tfar < 0 means the whole box is behind the eye: a miss)".to_string(),
            Mistake::NormalByA => "the normal mapped by A, like a tangent: your normal is A·n′/|A·n′|; a normal goes back by the inverse transpose, N = A⁻ᵀn′/|A⁻ᵀn′|, to stay perpendicular to the surface".to_string(),
            Mistake::DObjectNormalised => "D′ normalised: your D′ is A⁻¹D/|A⁻¹D| and your t the distance along it; keep D′ = A⁻¹D as it is, so that t is the world ray's parameter and comparable between objects".to_string(),
            Mistake::NoTranslation => "the translation forgotten: your e′ is A⁻¹e; the eye goes into object space as e′ = A⁻¹(e − c), c the object's translation".to_string(),
            Mistake::ForwardMap => "the ray mapped by M instead of M⁻¹: your e′ is A·e + c and your D′ is A·D; into object space is e′ = A⁻¹(e − c), D′ = A⁻¹D".to_string(),
            Mistake::NoOffset => "shadow acne: your shadow rays hit the surface they start on (blocked by the hit's own object where the reference reaches the light); p = e + t·D was rounded and may lie just inside it: start the shadow ray off the surface, at p + δN".to_string(),
            Mistake::FixedEpsilon => "light leaks: the reference's shadow ray meets an object closer to p than 10⁻³, which yours skips; a fixed t > 0.001 (or offset) is larger than the gap: scale the offset with the rounding error of p instead (docs/shadow.md)".to_string(),
        }
    }

    /// What a student who made this mistake would have submitted for the pixel of
    /// reference trace `r` (several variants where students go more than one way;
    /// none where the mistake changes nothing the numbers can tell). Keys a prediction
    /// cannot make are left out of it and are not judged.
    pub fn predict(self, r: &Value, reference: &Reference) -> Result<Vec<Value>> {
        Ok(match self {
            Mistake::RowsFromTop => {
                let (Some([_, y]), Some([i, j])) = (reference.resolution, pixel(r)) else {
                    return Ok(Vec::new());
                };
                match reference.trace([i, y - 1 - j])? {
                    Some(mut mirror) if y - 1 - j != j => {
                        mirror["pixel"] = json!([i, j]);
                        vec![mirror]
                    }
                    _ => Vec::new(),
                }
            }
            Mistake::LargerRoot => {
                let mut p = without_hit(r);
                let mut changed = false;
                for o in objects_mut(&mut p) {
                    if let Some([_, t1]) = o.get("roots").and_then(pair) {
                        o["t"] = if t1 > 0.0 { json!(t1) } else { Value::Null };
                        changed = true;
                    }
                }
                if changed { vec![p] } else { Vec::new() }
            }
            Mistake::NoTfarCheck => {
                // Without the check, tnear ≤ tfar hits: at tnear, or (a student who
                // follows the handout's inside rule) at tfar when tnear < 0.
                let mut variants = Vec::new();
                for at_tfar in [false, true] {
                    let mut p = without_hit(r);
                    let mut changed = false;
                    for o in objects_mut(&mut p) {
                        let (Some(tnear), Some(tfar)) = (
                            o.get("tnear").and_then(number),
                            o.get("tfar").and_then(number),
                        ) else {
                            continue;
                        };
                        if o.get("t").is_some_and(Value::is_null) && tnear <= tfar {
                            let t = if at_tfar && tnear < 0.0 { tfar } else { tnear };
                            o["t"] = json!(t);
                            changed = true;
                        }
                    }
                    if changed {
                        variants.push(p);
                    }
                }
                variants
            }
            Mistake::NormalByA => {
                let mut p = without_hit(r);
                let mut changed = false;
                for o in objects_mut(&mut p) {
                    if let Some(wrong) = o.get("normal_wrong").filter(|w| w.is_array()).cloned() {
                        o["normal"] = wrong;
                        changed = true;
                    }
                }
                if changed { vec![p] } else { Vec::new() }
            }
            Mistake::DObjectNormalised => {
                let mut p = without_hit(r);
                let mut changed = false;
                for o in objects_mut(&mut p) {
                    let Some(D1) = o.get("D_object").and_then(vector) else {
                        continue;
                    };
                    let length = D1.length();
                    if length == 0.0 || !length.is_finite() {
                        continue;
                    }
                    o["D_object"] = json!((D1 / length).to_array());
                    for key in ["t", "t_lecture"] {
                        if let Some(t) = o.get(key).and_then(number) {
                            o[key] = json!(t * length);
                        }
                    }
                    if let Some([a, b]) = o.get("interval").and_then(pair) {
                        o["interval"] = json!([a * length, b * length]);
                    }
                    // The discriminant scales with |D′|²: not predicted.
                    if let Some(map) = o.as_object_mut() {
                        map.remove("disc");
                        map.remove("disc_bound");
                    }
                    changed = true;
                }
                if changed { vec![p] } else { Vec::new() }
            }
            Mistake::NoTranslation | Mistake::ForwardMap => {
                placed_mistaken(self, r).into_iter().collect()
            }
            Mistake::NoOffset => no_offset(r),
            Mistake::FixedEpsilon => fixed_epsilon(r).into_iter().collect(),
            Mistake::HalfPixel
            | Mistake::UvSwapped
            | Mistake::UNotNormalised
            | Mistake::NFlipped
            | Mistake::CrossOrder => {
                let Some(f) = Frame::of(r, reference.resolution) else {
                    return Ok(Vec::new());
                };
                f.mistaken(self, r).into_iter().collect()
            }
        })
    }
}

/// The reference frame and pixel, as numbers.
struct Frame {
    N: DVec3,
    n: DVec3,
    U: DVec3,
    u: DVec3,
    v: DVec3,
    d: f64,
    H: f64,
    W: f64,
    C: DVec3,
    e: DVec3,
    /// `(s − C)·u` and `(s − C)·v`.
    alpha: f64,
    beta: f64,
    /// The pixel pitch `W/X`, `H/Y` (when the resolution is known).
    pitch: Option<(f64, f64)>,
    corner: bool,
}

impl Frame {
    fn of(r: &Value, resolution: Option<[u64; 2]>) -> Option<Frame> {
        let c = r.get("camera")?;
        let v3 = |v: &Value, k: &str| vector(v.get(k)?);
        let num = |k: &str| number(c.get(k)?);
        let (C, u, v) = (v3(c, "C")?, v3(c, "u")?, v3(c, "v")?);
        let s = v3(r.get("ray")?, "s")?;
        let (H, W) = (num("H")?, num("W")?);
        Some(Frame {
            N: v3(c, "N")?,
            n: v3(c, "n")?,
            U: v3(c, "U")?,
            u,
            v,
            d: num("d")?,
            H,
            W,
            C,
            e: v3(r.get("ray")?, "origin")?,
            alpha: (s - C).dot(u),
            beta: (s - C).dot(v),
            pitch: resolution.map(|[x, y]| (W / x as f64, H / y as f64)),
            corner: r.get("pixel_at").and_then(Value::as_str) == Some("corner"),
        })
    }

    /// The trace a student with `mistake` would have made: the frame they would have
    /// built, their pixel's point and ray, and what that ray meets.
    fn mistaken(&self, mistake: Mistake, r: &Value) -> Option<Value> {
        let Frame {
            N,
            n,
            U,
            u,
            v,
            d,
            C,
            e,
            ..
        } = *self;
        let (mut alpha, mut beta) = (self.alpha, self.beta);
        // (N', n', U', u', v', C'); None: a key the mistake leaves open.
        let (N2, n2, U2, u2, v2, C2) = match mistake {
            Mistake::UvSwapped => (Some(N), n, None, v, u, C),
            Mistake::UNotNormalised => (Some(N), n, Some(U), U, n.cross(U), C),
            // A student may flip N (COI − e) or only n; U = V_up × n' flips with n.
            Mistake::NFlipped => (None, -n, Some(-U), -u, v, e + d * n),
            Mistake::CrossOrder => (Some(N), n, Some(-U), -u, -v, C),
            Mistake::HalfPixel => {
                let (px, py) = self.pitch?;
                let shift = if self.corner { 0.5 } else { -0.5 };
                alpha += shift * px;
                beta += shift * py;
                (Some(N), n, Some(U), u, v, C)
            }
            _ => return None,
        };
        let L2 = C2 - u2 * (self.W / 2.0) - v2 * (self.H / 2.0);
        let s2 = C2 + u2 * alpha + v2 * beta;
        let D2 = s2 - e;
        let mut p = r.clone();
        let camera = &mut p["camera"];
        for (key, value) in [
            ("N", N2),
            ("n", Some(n2)),
            ("U", U2),
            ("u", Some(u2)),
            ("v", Some(v2)),
            ("C", Some(C2)),
            ("L", Some(L2)),
        ] {
            match value {
                Some(x) => camera[key] = json!(x.to_array()),
                None => {
                    camera.as_object_mut()?.remove(key);
                }
            }
        }
        p["ray"]["s"] = json!(s2.to_array());
        p["ray"]["direction_lecture"] = json!(D2.to_array());
        p["ray"]["direction"] = json!(D2.to_array());
        // The objects the mistaken ray meets, by the tracer's own functions.
        let mut best: Option<HitTrace<f64>> = None;
        let mut objects = Vec::new();
        for o in r
            .get("objects")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let index = o.get("index")?.as_u64()? as usize;
            let (object, hit): (ObjectTrace<f64>, _) =
                match o.get("kind").and_then(Value::as_str)? {
                    "sphere" => {
                        let sphere = Sphere {
                            center: vector(o.get("center")?)?,
                            radius: number(o.get("radius")?)?,
                            color: DVec3::ZERO,
                            material: Default::default(),
                        };
                        sphere_trace(index, &sphere, e, D2)
                    }
                    "box" => {
                        let b = AxisBox {
                            min: vector(o.get("min")?)?,
                            max: vector(o.get("max")?)?,
                            color: DVec3::ZERO,
                            material: Default::default(),
                        };
                        box_trace(index, &b, e, D2)
                    }
                    "placed" => {
                        let placed = placed_of(o, DMat4::from_mat3_translation)?;
                        placed_trace(index, &PlacedAt::<f64>::new(&placed), e, D2)
                    }
                    _ => return None,
                };
            objects.push(serde_json::to_value(&object).ok()?);
            offer_hit(&mut best, hit);
        }
        p["objects"] = Value::Array(objects);
        p["hit"] = serde_json::to_value(&best).ok()?;
        p.as_object_mut()?.remove("render");
        Some(p)
    }
}

/// A placed object of a reference trace as a scene object, from its `shape`, the rows of
/// `A` and `c` (a cylinder or cone with every part: the trace does not say which are
/// drawn), placed by `matrix(A, c)` instead of `M` — the placement a mistake amounts to.
fn placed_of(o: &Value, matrix: impl Fn(DMat3, DVec3) -> DMat4) -> Option<Placed> {
    use crate::shapes::Parts;
    let shape = match o.get("shape")?.as_str()? {
        "sphere" => Shape::Sphere,
        "box" => Shape::Cube,
        "cylinder" => Shape::Cylinder(Parts::ALL),
        "cone" => Shape::Cone(Parts::ALL),
        _ => return None,
    };
    let rows: Vec<DVec3> = o
        .get("A")?
        .as_array()?
        .iter()
        .map(vector)
        .collect::<Option<_>>()?;
    let [r0, r1, r2] = rows.as_slice() else {
        return None;
    };
    let A = DMat3::from_cols(*r0, *r1, *r2).transpose();
    let M = matrix(A, vector(o.get("c")?)?);
    (M.determinant().is_finite() && M.determinant() != 0.0).then_some(Placed {
        shape,
        matrix: M,
        color: DVec3::ZERO,
        material: Default::default(),
    })
}

/// What a student who mapped the ray wrongly would have: each placed object met by the
/// tracer's own test ([`placed_trace`]) under the placement the mistake amounts to —
/// `M` without its translation for `e′ = A⁻¹e`; `M⁻¹` for the ray mapped by `M` (then
/// `e′ = A·e + c`, `D′ = A·D`), whose normal is left open (a student may bring it back by
/// either matrix).
fn placed_mistaken(mistake: Mistake, r: &Value) -> Option<Value> {
    let e = vector(r.get("ray")?.get("origin")?)?;
    let D = vector(r.get("ray")?.get("direction")?)?;
    let mut p = without_hit(r);
    let mut changed = false;
    for o in objects_mut(&mut p) {
        if o.get("kind").and_then(Value::as_str) != Some("placed") {
            continue;
        }
        let placed = placed_of(o, |A, c| match mistake {
            Mistake::NoTranslation => DMat4::from_mat3(A),
            _ => {
                let inv = A.inverse();
                DMat4::from_mat3_translation(inv, -(inv * c))
            }
        })?;
        let index = o.get("index")?.as_u64()? as usize;
        let at = PlacedAt::<f64>::new(&placed);
        let (object, _) = placed_trace(index, &at, e, D);
        let mut object = serde_json::to_value(&object).ok()?;
        // What the mistake changes; the object's own numbers (A, c, A⁻¹) stay the
        // reference's, as the student read them from the scene.
        for key in ["A", "c", "A_inv", "kappa"] {
            object[key] = o[key].clone();
        }
        if mistake == Mistake::ForwardMap
            && let Some(map) = object.as_object_mut()
        {
            map.remove("normal");
            map.remove("normal_wrong");
            map.remove("e_object_lecture");
        }
        *o = object;
        changed = true;
    }
    changed.then_some(p)
}

/// The pixel `[i, j]` of a trace.
fn pixel(r: &Value) -> Option<[u64; 2]> {
    super::trace::pixel_of(r)
}

use super::trace::number;

fn vector(v: &Value) -> Option<DVec3> {
    match v.as_array()?.as_slice() {
        [x, y, z] => Some(DVec3::new(number(x)?, number(y)?, number(z)?)),
        _ => None,
    }
}

fn pair(v: &Value) -> Option<[f64; 2]> {
    match v.as_array()?.as_slice() {
        [a, b] => Some([number(a)?, number(b)?]),
        _ => None,
    }
}

/// The lights of a lit trace `r` that send a shadow ray (`N·L > 0`, a spot that reaches
/// the point) and the object the pixel sees.
fn shadow_rays(r: &Value) -> Option<(u64, Vec<(usize, &Value)>)> {
    let own = r.get("render")?.get("id").and_then(Value::as_u64)?;
    let lights = r.get("render")?.get("lit")?.get("lights")?.as_array()?;
    let sent = lights
        .iter()
        .enumerate()
        .filter(|(_, l)| l.get("origin").is_some_and(|o| !o.is_null()))
        .collect();
    Some((own, sent))
}

/// A copy of lit trace `r` keeping only its lit steps (what a shadow mistake changes);
/// the colour is left out, since it follows from every light.
fn lit_only(r: &Value) -> Value {
    let mut p = without_hit(r);
    if let Some(lit) = r.get("render").and_then(|x| x.get("lit")) {
        let mut lit = lit.clone();
        if let Some(map) = lit.as_object_mut() {
            map.remove("color");
        }
        p["render"] = json!({ "lit": lit });
    }
    p
}

/// [`Mistake::NoOffset`]: some of the lights the reference reaches are blocked by the
/// pixel's own object (acne hits about half the rays, so every non-empty subset of
/// them, up to four; beyond, each alone and all).
fn no_offset(r: &Value) -> Vec<Value> {
    let Some((own, sent)) = shadow_rays(r) else {
        return Vec::new();
    };
    let reached: Vec<usize> = sent
        .iter()
        .filter(|(_, l)| l.get("blocked_by").is_some_and(Value::is_null))
        .map(|&(k, _)| k)
        .collect();
    let n = reached.len();
    let subsets: Vec<Vec<usize>> = if n == 0 {
        Vec::new()
    } else if n <= 4 {
        (1..1u32 << n)
            .map(|bits| {
                (0..n)
                    .filter(|b| bits & (1 << b) != 0)
                    .map(|b| reached[b])
                    .collect()
            })
            .collect()
    } else {
        let mut s: Vec<Vec<usize>> = reached.iter().map(|&k| vec![k]).collect();
        s.push(reached.clone());
        s
    };
    subsets
        .into_iter()
        .map(|set| {
            let mut p = lit_only(r);
            for k in set {
                p["render"]["lit"]["lights"][k]["blocked_by"] = json!([own, 0.0]);
            }
            p
        })
        .collect()
}

/// The distance below which [`Mistake::FixedEpsilon`] skips an occluder: the labs'
/// `t > 0.001` along the unit direction to the light.
pub const LAB_EPSILON: f64 = 1e-3;

/// [`Mistake::FixedEpsilon`]: the lights whose reference blocker is nearer than
/// [`LAB_EPSILON`] to the origin are reached. (What lies beyond that blocker is not in
/// the trace: the prediction is right where the near one is the only one.)
fn fixed_epsilon(r: &Value) -> Option<Value> {
    let (_, sent) = shadow_rays(r)?;
    let mut p = lit_only(r);
    let mut changed = false;
    for (k, l) in sent {
        let (Some([_, t]), Some(D)) = (
            l.get("blocked_by").and_then(pair),
            l.get("direction").and_then(vector),
        ) else {
            continue;
        };
        if t * D.length() < LAB_EPSILON {
            p["render"]["lit"]["lights"][k]["blocked_by"] = Value::Null;
            changed = true;
        }
    }
    changed.then_some(p)
}

/// A copy of `r` without what an object-level mistake cannot predict: the nearest hit
/// and the final colour depend on every object.
fn without_hit(r: &Value) -> Value {
    let mut p = r.clone();
    if let Some(map) = p.as_object_mut() {
        map.remove("hit");
        map.remove("render");
    }
    p
}

fn objects_mut(p: &mut Value) -> impl Iterator<Item = &mut Value> {
    p.get_mut("objects")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
}

/// At most this many differing pixels are tried against every mistake: enough to tell
/// (a mistake explains all of them or few), and bounded for a file of any size.
pub const MAX_TRIED: usize = 4096;

/// A mistake is named when it explains at least this share of the differing pixels
/// tried: the predictions are the reference's own `f64` arithmetic, so a student who
/// made exactly that mistake matches every pixel to the tolerance; 0.9 leaves room for
/// the few rays that graze an outline, where one rounding decides hit or miss.
pub const EXPLAINS_SHARE: f64 = 0.9;

/// A mistake is named only when at least this many of the submission's differing
/// quantities are the mistake's prediction: one or two (a `t` in a bonus of two pixels)
/// match some mistake by chance; a frame built with u and v swapped shows three in one
/// pixel (u, v, L).
pub const MIN_TELLING: usize = 3;

/// What the differing pixels say about each mistake.
#[derive(Clone, Debug, Default)]
pub struct Evidence {
    tried: usize,
    explained: Vec<usize>,
    /// Per mistake, the differing quantities its predictions matched.
    telling: Vec<usize>,
    corner: bool,
}

impl Evidence {
    /// Try every mistake on one differing pixel (reference trace `r`, submission `t`).
    pub fn weigh(&mut self, reference: &Reference, r: &Value, t: &Value, tol: f64) -> Result<()> {
        if self.tried >= MAX_TRIED {
            return Ok(());
        }
        if self.explained.is_empty() {
            self.explained = vec![0; Mistake::ALL.len()];
            self.telling = vec![0; Mistake::ALL.len()];
            self.corner = r.get("pixel_at").and_then(Value::as_str) == Some("corner");
        }
        self.tried += 1;
        for (k, m) in Mistake::ALL.iter().enumerate() {
            let telling = m
                .predict(r, reference)?
                .iter()
                .map(|p| explains(p, r, t, tol))
                .max()
                .unwrap_or(0);
            if telling > 0 {
                self.explained[k] += 1;
                self.telling[k] += telling;
            }
        }
        Ok(())
    }

    /// The mistake that explains the most differing pixels, if it explains at least
    /// [`EXPLAINS_SHARE`] of them.
    pub fn verdict(&self, resolution: Option<[u64; 2]>) -> Option<Recognised> {
        let (k, &explained) = self
            .explained
            .iter()
            .enumerate()
            .max_by_key(|&(k, &n)| (n, std::cmp::Reverse(k)))?;
        if self.telling[k] < MIN_TELLING || (explained as f64) < EXPLAINS_SHARE * self.tried as f64
        {
            return None;
        }
        let m = Mistake::ALL[k];
        Some(Recognised {
            mistake: m.key(),
            message: m.message(self.corner, resolution.map(|[_, y]| y)),
            explained,
            tried: self.tried,
        })
    }
}
