//! The accepted range of a scene's lengths, below the scene and the camera frame that
//! both check them (the scene re-exports them: `crate::scene::MAX_COORDINATE`).

/// Largest accepted `|coordinate|`, radius or image-plane distance: 1e6 world units.
///
/// Derivation: the largest quantity any stage computes is a term of the lecture's
/// `b² − 4ac'`, a product of four lengths: `b² = 4(D·f)² ≤ 4|D|²|f|²` with
/// `|f| = |e − c| ≤ 2√3·1e6` and `|D| ≤ d·κ`, where
/// `κ = √(1 + tan²(θv/2)·(1 + aspect²)) ≤ 1.9e5` for `θv ≤ 170°` and any aspect up to
/// 16384 (a 16384 × 1 image). So `b²` and `4ac'` stay below 2e36, a factor 170 inside
/// `f32`'s 3.4e38. Far scenes (the eye 1e5 from the origin) are well inside.
pub const MAX_COORDINATE: f64 = 1e6;

/// Smallest accepted radius, image-plane distance, eye–COI distance and 2D direction
/// length: 1e-6 world units, so that a product of four such lengths (`4a·R²`) stays a
/// normal `f32` (4e-24 ≫ 1.2e-38) and nothing underflows to zero.
pub const MIN_LENGTH: f64 = 1e-6;
