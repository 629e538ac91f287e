//! Independent student solutions to the eight assignments of `docs/assignments/`,
//! written from the handouts only (plain `f64`, the lecture's formulas), with the
//! classic mistakes of the lecture available as switches.
//!
//! The code is a student's, on purpose: index loops and nested `if`s as a first
//! graphics course writes them, not the tracer's idioms.
#![allow(clippy::needless_range_loop, clippy::collapsible_if)]

mod a1;
mod a2;
mod a3;
mod a4;
mod a5;
mod a6;
mod a7;
mod a8;
mod camera;
pub mod float;
mod json;
mod scene;
mod vec3;

/// A mistake a student makes (the classic ones of the lecture).
#[allow(dead_code)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mistake {
    /// Uses v where u belongs and u where v belongs (labels swapped after computing them correctly).
    UvSwapped,
    /// u = U = V_up × n, never divided by |U|; v = n × u then has |U| too.
    UNotNormalised,
    /// n = (COI − e)/|COI − e| (points into the scene); everything after follows from that n.
    NFlipped,
    /// U = n × V_up (wrong order); v = n × u follows.
    CrossOrder,
    /// s = L + u·i·W/X + v·j·H/Y (the pixel's corner, no +½).
    HalfPixel,
    /// The loop counts j from the top: pixel [i, j] carries the values of the lecture's row Y−1−j.
    RowsFromTop,
    /// Sphere: keeps the larger root (−b + √disc)/2a (when > 0) instead of the smallest positive one.
    LargerRoot,
    /// Box: hit when tnear ≤ tfar, without the tfar ≥ 0 test.
    NoTfarCheck,
    /// Transform: the normal mapped by A like a tangent, N = A·n′/|A·n′|, instead of A⁻ᵀn′.
    NormalByA,
    /// Transform: D′ = A⁻¹D normalised; t is then along the unit D′ (both reported so).
    DObjectNormalised,
    /// Transform: e′ = A⁻¹e, the translation c forgotten; everything after follows from that e′.
    NoTranslation,
    /// Transform: the ray mapped by M instead of M⁻¹, e′ = A·e + c and D′ = A·D; everything after follows.
    ForwardMap,
    /// Shadow: the shadow ray starts at p itself (no offset), every hit at s > 0 counted.
    NoOffset,
    /// Shadow: the labs' patch: from p, a unit direction towards the light, only hits at
    /// t > 0.001 (a distance) counted, up to the light's distance (any t for a directional light).
    FixedEpsilon,
}

/// Assignment `n`'s submission for the scene text `scene` (TOML), with `mistakes` applied
/// (empty: a correct solution). For 1–5, 7 and 8: the JSON Lines file contents the handout asks for.
/// For 6: the PPM file bytes (P3 ASCII when `p3` is true, else P6 binary).
#[allow(dead_code)]
pub fn submission(n: u32, scene: &str, mistakes: &[Mistake], p3: bool) -> Vec<u8> {
    let scene = scene::Scene::parse(scene);
    match n {
        1 => a1::submission(&scene, mistakes),
        2 => a2::submission(&scene, mistakes),
        3 => a3::submission(&scene, mistakes),
        4 => a4::submission(&scene, mistakes),
        5 => a5::submission(&scene, mistakes),
        6 => a6::submission(&scene, mistakes, p3),
        7 => a7::submission(&scene, mistakes),
        8 => a8::submission(&scene, mistakes),
        _ => panic!("there is no assignment {n}"),
    }
}
