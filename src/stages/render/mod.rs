//! Stage `render`: the closest-hit loop — the lecture's whole algorithm.
//!
//! Lecture step 6:
//!
//! ```text
//! for every pixel (i, j):
//!     build the ray e + t·D                       (stage rays, camera-space form)
//!     t_best = ∞
//!     for every object: t = intersect(ray, object) (stages sphere and slab3d)
//!         if t < t_best: t_best = t, winner = object
//!     colour = winner's colour, or the background if there is none
//! ```
//!
//! [`closest_hit`] and [`trace_pixel`] are that loop, as a student reads it; they are also
//! the `--pixel` reference and the scalar kernel (`--kernel scalar`). The intersections
//! are the very functions the stages teach — [`sphere_hit`] (the stable form) and
//! [`box_robust`] — not copies. The scene is first turned into [`RenderScene`]: flat
//! arrays of plain numbers at the run's precision, one per object kind, with no
//! per-object dynamic dispatch; a kind the scene does not have costs nothing. Colour is
//! flat, as in the lecture; `shading = "facing"` in the scene multiplies it by `|N̂·D̂|`.
//!
//! Beside the loop stands the fast path, which computes the same `(t, winner)` for every
//! pixel, bit for bit, many rays at a time:
//!
//! - [`packet`]: the same operations on a packet of 4–16 neighbouring rays in SIMD lanes
//!   (chosen at run time, [`crate::arch`]), with the per-object constants hoisted out of
//!   the pixel loop;
//! - [`bvh`]: a bounding-volume hierarchy, visited once per 32 × 16 tile of pixels with the
//!   tile's frustum, so that a tile's rays test only the objects they can hit.
//!
//! [`trace`] runs either and returns [`Hits`]: the compact `(t, id)` of every pixel. The
//! image channels are built from it afterwards by [`Hits::sample`], which evaluates the
//! winner's normal and colour with the same functions [`trace_pixel`] uses.

#![allow(non_snake_case)] // D, N, X, Y are the lecture's symbols.

pub mod bvh;
pub mod packet;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use super::camera::ImagePlane;
use super::rays::{direction_camera, direction_from_offsets, offset_u, offset_v};
use super::slab3d;
use super::slab3d::{BoxAt, SlabRay, box_robust, face_normal, hit_face};
use super::sphere::{
    self, SphereAt, SphereRay, T_MIN_PRIMARY, sphere_hit, sphere_lecture, sphere_normal,
    sphere_stable,
};
use crate::arch::{Element, Isa};
use crate::measure::Judged;
use crate::output::colormap;
use crate::precision::widen;
use crate::precision::{Real, Vector3};
use crate::scene::{Scene, Shading};
use crate::shapes::placed::{self, PlacedAt, placed_hit, placed_lecture, placed_normal};

/// The scene in the form the loop needs, at precision `T`.
#[derive(Clone, Debug)]
pub struct RenderScene<T: Real> {
    /// Spheres, object ids `0 .. spheres.len()`.
    pub spheres: Vec<SphereAt<T>>,
    /// Boxes, object ids after the spheres.
    pub boxes: Vec<BoxAt<T>>,
    /// Objects placed by a transform, object ids after the boxes.
    pub placed: Vec<PlacedAt<T>>,
    /// Linear RGB colour per object id.
    pub colors: Vec<[f32; 3]>,
    /// Linear RGB of a miss.
    pub background: [f32; 3],
    /// Flat, or scaled by the facing ratio, or lit.
    pub shading: Shading,
    /// Per object id, the rest of its material (for the lit shadings).
    pub materials: Vec<crate::scene::Material>,
    /// The lights that are on (for the lit shadings).
    pub lights: Vec<crate::scene::Light>,
    /// Generations of reflected and refracted rays (the scene's `depth`).
    pub depth: u32,
    /// For the lit shadings with [`bvh::AUTO_THRESHOLD`] objects or more: a BVH whose
    /// [`bvh::Bvh::along_ray_from`] gives each shadow, reflected or refracted ray the
    /// objects it may hit.
    pub shadow_bvh: Option<std::sync::Arc<bvh::Bvh>>,
}

impl<T: Real> RenderScene<T> {
    /// The same scene in the reference precision, every number widened exactly (the
    /// reference of a run sees the run's own rounded inputs).
    pub fn widen(&self) -> RenderScene<T::Reference> {
        RenderScene {
            spheres: self.spheres.iter().map(SphereAt::widen).collect(),
            boxes: self.boxes.iter().map(BoxAt::widen).collect(),
            placed: self.placed.iter().map(PlacedAt::widen).collect(),
            colors: self.colors.clone(),
            background: self.background,
            shading: self.shading,
            materials: self.materials.clone(),
            lights: self.lights.clone(),
            depth: self.depth,
            shadow_bvh: self.shadow_bvh.clone(),
        }
    }

    /// Flatten a scene.
    pub fn new(scene: &Scene) -> Self {
        let mut flat = Self::flatten(scene);
        let lit = matches!(scene.shading, Shading::Phong | Shading::BlinnPhong);
        // For the shadow rays, and the reflected and refracted ones (lights or none).
        if lit && flat.colors.len() >= bvh::AUTO_THRESHOLD {
            let e = T::V3::from_dvec3(scene.camera.eye);
            flat.shadow_bvh = Some(std::sync::Arc::new(bvh::Bvh::build(&flat, e)));
        }
        flat
    }

    fn flatten(scene: &Scene) -> Self {
        let rgb = |c: DVec3| c.as_vec3().to_array();
        RenderScene {
            spheres: scene.spheres.iter().map(SphereAt::new).collect(),
            boxes: scene.boxes.iter().map(BoxAt::new).collect(),
            placed: scene.placed.iter().map(PlacedAt::new).collect(),
            colors: scene
                .spheres
                .iter()
                .map(|s| rgb(s.color))
                .chain(scene.boxes.iter().map(|b| rgb(b.color)))
                .chain(scene.placed.iter().map(|p| rgb(p.color)))
                .collect(),
            background: rgb(scene.background),
            shading: scene.shading,
            materials: scene
                .spheres
                .iter()
                .map(|s| s.material)
                .chain(scene.boxes.iter().map(|b| b.material))
                .chain(scene.placed.iter().map(|p| p.material))
                .collect(),
            lights: scene.lights.clone(),
            depth: scene.depth,
            shadow_bvh: None,
        }
    }
}

/// What one pixel's ray found: every channel of `render.exr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Linear RGB: the winner's (shaded) colour, or the background on a miss.
    pub rgb: [f32; 3],
    /// 1 on a hit, 0 on a miss.
    pub alpha: f32,
    /// Euclidean distance from the eye, `t·|D|` (`+∞` on a miss).
    pub z: f32,
    /// The lecture parameter `t` (`+∞` on a miss).
    pub t: f32,
    /// World-space outward unit normal (0 on a miss).
    pub normal: [f32; 3],
    /// Object id of the winner, −1 on a miss.
    pub id: i32,
}

/// The nearest hit along `e + t·D`: `(t, object id)` — the lecture's loop.
#[inline]
pub fn closest_hit<T: Real>(scene: &RenderScene<T>, e: T::V3, D: T::V3) -> Option<(T, usize)> {
    closest_hit_among(
        scene,
        e,
        D,
        scene.spheres.iter().enumerate(),
        scene.boxes.iter().enumerate(),
        scene.placed.iter().enumerate(),
    )
}

/// [`closest_hit`] over some of the objects, each given with its index among the
/// spheres, the boxes or the placed objects, in ascending order (ties go to the lower id,
/// as over all of them). A placed object is intersected in its own space
/// ([`placed_hit`]).
#[inline]
pub fn closest_hit_among<'s, T: Real + 's>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    spheres: impl Iterator<Item = (usize, &'s SphereAt<T>)>,
    boxes: impl Iterator<Item = (usize, &'s BoxAt<T>)>,
    placed: impl Iterator<Item = (usize, &'s PlacedAt<T>)>,
) -> Option<(T, usize)> {
    let t_min = T::from_f64(T_MIN_PRIMARY);
    let mut best_t = T::INFINITY;
    let mut best: Option<usize> = None;
    let sphere_ray = SphereRay::new(e, D);
    for (k, s) in spheres {
        if let Some(t) = sphere_hit(&sphere_ray, s.center, s.radius, t_min)
            && t < best_t
        {
            best_t = t;
            best = Some(k);
        }
    }
    if !scene.boxes.is_empty() {
        let ray = SlabRay::new(e, D);
        for (k, b) in boxes {
            if let Some(t) = box_robust(&ray, b.min, b.max).t
                && t < best_t
            {
                best_t = t;
                best = Some(scene.spheres.len() + k);
            }
        }
    }
    let first_placed = scene.spheres.len() + scene.boxes.len();
    for (k, o) in placed {
        if let Some(t) = placed_hit(o, e, D, t_min)
            && t < best_t
        {
            best_t = t;
            best = Some(first_placed + k);
        }
    }
    Some((best_t, best?))
}

/// The closest hit by the forms the lecture writes on the slide, for
/// `render.lecture.png`: the ray is `p(t) = e + t(s − e)` with `s` in world space
/// ([`super::rays::direction_lecture`] is the caller's), spheres by
/// `disc = b² − 4ac'` ([`sphere_lecture`]), boxes by the `tnear`/`tfar` division loop
/// ([`slab3d::box_lecture`]). Where these forms fail (a far sphere in `f32`, a far eye)
/// the picture shows it: speckle and blocks.
pub fn closest_hit_lecture<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
) -> Option<(T, usize)> {
    closest_hit_lecture_among(scene, e, D, 0..scene.colors.len())
}

/// [`closest_hit_lecture`] over the objects `ids` (ascending; spheres' ids come first).
#[inline]
pub fn closest_hit_lecture_among<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    ids: impl Iterator<Item = usize>,
) -> Option<(T, usize)> {
    let t_min = T::from_f64(T_MIN_PRIMARY);
    let mut best_t = T::INFINITY;
    let mut best: Option<usize> = None;
    let spheres = scene.spheres.len();
    for id in ids {
        let t = match id.checked_sub(spheres) {
            None => {
                let s = &scene.spheres[id];
                sphere_lecture(e, D, s.center, s.radius, t_min).t
            }
            Some(k) => match scene.boxes.get(k) {
                Some(b) => slab3d::box_lecture(e, D, b.min, b.max).t,
                None => placed_lecture(&scene.placed[k - scene.boxes.len()], e, D, t_min),
            },
        };
        if let Some(t) = t
            && t < best_t
        {
            best_t = t;
            best = Some(id);
        }
    }
    Some((best_t, best?))
}

/// How much farther than the stable forms' a lecture form's hit may lie from its object,
/// as a margin of the BVH: [`bvh::MARGIN_ULPS`] plus `8/√ε` units of `ε(|c − e| + R)`.
///
/// The lecture discriminant `disc = b² − 4ac` is computed within `γ₁₂(b² + 4a(|f|² +
/// R²))` of its exact value for the computed `f = e − c` ([`sphere_lecture`]'s own
/// band), and `b² ≤ 4a|f|²`. A hit needs the computed `disc ≥ 0`, so with `x` the
/// distance of the line from the centre, `4a(R² − x²) ≥ −4aγ₁₂(2|f|² + R²)`: `x² ≤ R² +
/// γ₁₂(2|f|² + R²)`, `x − R ≤ √(2γ₁₂)(|f| + R) ≈ 4.9√ε(|f| + R)`, and the rounding of
/// `f` adds `2ε|f|`. That is `4.9/√ε + 2` units (20 000 in `f32`).
///
/// The front-to-back walk ([`bvh::Bvh::walk_grown`]) needs more: the hit *point*
/// `e + t·D` within the margin, so that `t` is at least the grown bound's distance over
/// `|D|`. The root `(−b ± √disc)/2a` moves by `|δb|/2a` and `|δ√disc|/2a ≤ √|δdisc|/2a`
/// (as `|√(X + δ) − √X| ≤ √|δ|`), so the point moves along the line by at most
/// `γ₅|f| + √(γ₁₂(2|f|² + R²))`: again `4.9√ε(|f| + R)` and a few `ε|f|`, beside the line's
/// own distance from the sphere. Both together are `9.8/√ε + 8` units; `16/√ε` leaves
/// a half again (for a far sphere's speckle in `f32` the margin is 0.2 % of the distance:
/// it costs candidates, not hits). Behind the eye the lecture's roots stay negative
/// (`disc ≤ b²` when `ac > 0`). The lecture's slab loop is within the stable forms'
/// margin: each `t` carries two roundings, so its hits lie within `4ε·t|D|` of the box.
pub fn lecture_margin_ulps<T: Real>() -> f64 {
    bvh::MARGIN_ULPS + 16.0 / T::UNIT_ROUNDOFF.sqrt()
}

/// Lecture-form tests `render.lecture.png` may cost without the packet kernel's walk
/// (`--kernel scalar`, or no BVH): `2²⁶`, under two seconds on one core at the teaching
/// loop's measured 33–48 M tests a second (docs/accuracy.md). With a BVH the tests are
/// each tile's candidates times its pixels; without one, pixels times objects. A render
/// over it skips the picture and says so in render.json.
pub const LECTURE_RENDER_BUDGET: u64 = 1 << 26;

/// `render.lecture.png` — the render made with the lecture's forms throughout (ray
/// `s − e`, [`closest_hit_lecture`]), encoded as `render.png` is — and the number of
/// pixels whose object differs from the render's `hits`; or, when it would cost more than
/// [`LECTURE_RENDER_BUDGET`] tests, that number of tests.
///
/// With `bvh`, each 32 × 16 tile's lecture rays are gathered into a frustum
/// ([`bvh::Frustum::of_directions`]: the lecture's rays stray from the camera form's,
/// far from the origin by much more than the margins) and culled with the lecture
/// forms' margin ([`lecture_margin_ulps`]); each pixel then runs the lecture loop over
/// its tile's candidates in id order, which is the loop over every object
/// (`tests/kernels.rs` compares them). With `Kernel::Packet`, each tile's lecture loops
/// run on the lanes of its instruction set ([`packet::LectureTile`]), bit for bit the
/// scalar loop (tested on every instruction set the CPU has); with both, each tile walks
/// the BVH front to back instead ([`packet::LectureWalk`]) and the budget does not apply.
pub fn lecture_render<T: Element>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &Hits<T>,
    encoding: colormap::PngEncoding,
    bvh: Option<&bvh::Bvh>,
    kernel: Kernel,
) -> Result<(image::RgbImage, u64), u64> {
    lecture_render_lit(scene, plane, hits, encoding, bvh, kernel, None)
}

/// [`lecture_render`] given, for a lit shading, the render's lit colour of every pixel
/// ([`Shader::lit_colours`]): a pixel whose lecture hit is on the render's object takes
/// it instead of shading again (its `t` differs by the lecture form's rounding, which the
/// picture, showing which object each form finds, does not need); the others, and the
/// misses, are shaded.
pub fn lecture_render_lit<T: Element>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &Hits<T>,
    encoding: colormap::PngEncoding,
    bvh: Option<&bvh::Bvh>,
    kernel: Kernel,
    lit: Option<&[[f32; 3]]>,
) -> Result<(image::RgbImage, u64), u64> {
    use packet::{TILE_H, TILE_W};
    let (x, y) = (plane.X as usize, plane.Y as usize);
    let objects = scene.colors.len();
    let enc = |c: [f32; 3]| c.map(|v| encoding.encode8(f64::from(v)));
    let ray = |k: usize| {
        // Row 0 of the image is the top, j = Y − 1.
        let (i, j) = ((k % x) as u32, (y - 1 - k / x) as u32);
        super::rays::direction_lecture(plane, i, j)
    };
    let e64 = plane.e.to_dvec3().to_array();
    let frame = [
        (-(plane.n * plane.d)).to_dvec3().to_array(),
        plane.u.to_dvec3().to_array(),
        plane.v.to_dvec3().to_array(),
    ];
    let grow = lecture_margin_ulps::<T>() / bvh::MARGIN_ULPS;
    let tiles_x = x.div_ceil(TILE_W);
    // The pixels of tile `tx` in band `band` (rows `band·TILE_H ..`), storage order.
    let tile_pixels = |band: usize, tx: usize| {
        let (x0, row0) = (tx * TILE_W, band * TILE_H);
        (row0..(row0 + TILE_H).min(y))
            .flat_map(move |r| (x0..(x0 + TILE_W).min(x)).map(move |i| r * x + i))
    };
    // The lecture rays of tile `tx` in band `band`, into `dirs`, each computed once.
    let tile_rays = |band: usize, tx: usize, dirs: &mut Vec<T::V3>| {
        dirs.clear();
        dirs.extend(tile_pixels(band, tx).map(ray));
    };
    // How the BVH sees the tile of rays `dirs` (`None`: a ray not ahead of the eye).
    let tile_view = |dirs: &[T::V3]| {
        let dirs64 = dirs.iter().map(|D| D.to_dvec3().to_array());
        let frustum = bvh::Frustum::of_directions(e64, frame, dirs64.clone())?;
        let d_max = dirs64
            .clone()
            .map(|d| dot3(d, d).sqrt())
            .fold(0.0, f64::max);
        // The nearer child first along the tile's middle ray (the order changes the speed
        // only).
        let mid = dirs64.clone().nth(dirs.len() / 2).unwrap_or([0.0; 3]);
        Some(bvh::TileView {
            frustum,
            d_max: d_max * (1.0 + 2f64.powi(-48)),
            ahead: mid.map(|d| d >= 0.0),
        })
    };
    // The candidates of the tile of rays `dirs`, in id order, into `ids` (false: every
    // object).
    let candidates = |dirs: &[T::V3], out: &mut bvh::Candidates, ids: &mut Vec<u32>| {
        let Some(bvh) = bvh else {
            return false;
        };
        let Some(view) = tile_view(dirs) else {
            return false;
        };
        bvh.cull_grown(&view, grow, out, &mut TraceCost::default());
        ids.clear();
        ids.extend(out.list.iter().map(|c| c.id));
        ids.sort_unstable();
        true
    };
    let bands = y.div_ceil(TILE_H);
    let scratch = || (bvh::Candidates::default(), Vec::new(), Vec::new());
    // With the packet kernel and a BVH, each tile walks the BVH front to back and stops
    // where all its rays have their nearest hit ([`packet::LectureWalk`]): no budget.
    let walk = match (kernel, bvh) {
        (Kernel::Packet(isa), Some(bvh)) => Some((isa, bvh)),
        _ => None,
    };
    // Counted first only when the tests could be over the budget.
    if walk.is_none() && (x * y) as u64 * objects as u64 > LECTURE_RENDER_BUDGET {
        let tests: u64 = (0..bands * tiles_x)
            .into_par_iter()
            .map_init(scratch, |(out, ids, dirs), t| {
                tile_rays(t / tiles_x, t % tiles_x, dirs);
                let n = if candidates(dirs, out, ids) {
                    ids.len()
                } else {
                    objects
                };
                (dirs.len() * n) as u64
            })
            .sum();
        if tests > LECTURE_RENDER_BUDGET {
            return Err(tests);
        }
    }
    let lanes = match kernel {
        Kernel::Packet(isa) => Some((isa, packet::LectureScene::new(scene, plane.e))),
        Kernel::Scalar => None,
    };
    let mut rgb = vec![0u8; 3 * x * y];
    let differing: u64 = rgb
        .par_chunks_mut(3 * x * TILE_H)
        .enumerate()
        .map_init(scratch, |(out, ids, dirs), (band, rows)| {
            let mut differing = 0;
            let (mut t_tile, mut id_tile) = ([T::ZERO; TILE_W * TILE_H], [0u32; TILE_W * TILE_H]);
            for tx in 0..tiles_x {
                tile_rays(band, tx, dirs);
                let view = walk.and_then(|_| tile_view(dirs));
                let culled = match (walk, view) {
                    (Some(_), Some(_)) => false,
                    _ => candidates(dirs, out, ids),
                };
                if let (Some((isa, bvh)), Some(view), Some((_, ls))) = (walk, view, &lanes) {
                    T::dispatch(
                        isa,
                        packet::LectureWalk {
                            scene: ls,
                            dirs,
                            cols: TILE_W.min(x - tx * TILE_W),
                            bvh,
                            view,
                            grow,
                            candidates: out,
                            t: &mut t_tile[..dirs.len()],
                            id: &mut id_tile[..dirs.len()],
                        },
                    );
                } else if let Some((isa, ls)) = &lanes {
                    T::dispatch(
                        *isa,
                        packet::LectureTile {
                            scene: ls,
                            dirs,
                            cols: TILE_W.min(x - tx * TILE_W),
                            ids: culled.then_some(&ids[..]),
                            t: &mut t_tile[..dirs.len()],
                            id: &mut id_tile[..dirs.len()],
                        },
                    );
                }
                for (n, (k, &D)) in tile_pixels(band, tx).zip(dirs.iter()).enumerate() {
                    let hit = if lanes.is_some() {
                        (id_tile[n] != u32::MAX).then(|| (t_tile[n], id_tile[n] as usize))
                    } else if culled {
                        closest_hit_lecture_among(
                            scene,
                            plane.e,
                            D,
                            ids.iter().map(|&id| id as usize),
                        )
                    } else {
                        closest_hit_lecture(scene, plane.e, D)
                    };
                    let id = hit.map_or(-1, |(_, id)| id as i32);
                    let at = 3 * (k - band * TILE_H * x);
                    let rgb = match lit {
                        Some(lit) if id == hits.id[k] => lit[k],
                        _ => shade(scene, plane.e, D, hit).rgb,
                    };
                    rows[at..at + 3].copy_from_slice(&enc(rgb));
                    differing += u64::from(id != hits.id[k]);
                }
            }
            differing
        })
        .sum();
    let img = image::RgbImage::from_raw(x as u32, y as u32, rgb).expect("one RGB triple per pixel");
    Ok((img, differing))
}

/// `a·b` of two `f64` triples.
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The outward unit normal where `e + t·D` hits object `id`: for a sphere
/// `(f + t·D)/|f + t·D|` ([`sphere_normal`]); for a box the normal of the face that set
/// `tnear` (of the exit face from inside), from the box's own slab test.
pub fn hit_normal<T: Real>(scene: &RenderScene<T>, e: T::V3, D: T::V3, t: T, id: usize) -> T::V3 {
    if id < scene.spheres.len() {
        sphere_normal(e, D, scene.spheres[id].center, t)
    } else if let Some(b) = scene.boxes.get(id - scene.spheres.len()) {
        let slabs = box_robust(&SlabRay::new(e, D), b.min, b.max);
        let face = hit_face(&slabs, D.to_array()).unwrap_or(0);
        T::V3::from_dvec3(face_normal(face))
    } else {
        let o = &scene.placed[id - scene.spheres.len() - scene.boxes.len()];
        placed_normal(o, e, D, t)
    }
}

/// The sample of a pixel whose ray `e + t·D` found `hit` (`(t, id)`, or `None`): the
/// winner's colour (shaded if the scene asks), `Z = t·|D|`, `t`, the normal, the id — or
/// the background.
pub fn shade<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    hit: Option<(T, usize)>,
) -> Sample {
    shade_lit(scene, e, D, hit, true)
}

/// [`shade`], with the lit shadings' colour computed only if `light` (else the
/// object's own colour stands in, for a caller that has it already).
fn shade_lit<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    hit: Option<(T, usize)>,
    light: bool,
) -> Sample {
    let Some((t, id)) = hit else {
        return Sample {
            rgb: scene.background,
            alpha: 0.0,
            z: f32::INFINITY,
            t: f32::INFINITY,
            normal: [0.0; 3],
            id: -1,
        };
    };
    let N = hit_normal(scene, e, D, t, id);
    let base = scene.colors[id];
    let rgb = match scene.shading {
        Shading::Flat => base,
        Shading::Facing => {
            let facing = (N.dot(D) / D.length()).abs().to_f64() as f32;
            base.map(|c| c * facing)
        }
        Shading::NormalZ => {
            let nz = N.to_array()[2].abs().to_f64() as f32;
            base.map(|c| c * nz)
        }
        Shading::Phong | Shading::BlinnPhong if light => crate::shading::lit(scene, e, D, t, id, N),
        Shading::Phong | Shading::BlinnPhong => base,
    };
    Sample {
        rgb,
        alpha: 1.0,
        z: (t * D.length()).to_f64() as f32,
        t: t.to_f64() as f32,
        normal: N.to_array().map(|x| x.to_f64() as f32),
        id: id as i32,
    }
}

/// Trace one pixel: the ray, the closest hit, the sample.
#[inline]
pub fn trace_pixel<T: Real>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    i: u32,
    j: u32,
) -> Sample {
    let D = direction_camera(plane, i, j);
    shade(scene, plane.e, D, closest_hit(scene, plane.e, D))
}

/// `--kernel`: which code traces the render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum KernelChoice {
    /// The packet kernel on the instruction set chosen by measurement
    /// ([`Isa::fastest`]).
    #[value(
        help = "The packet kernel on the instruction set chosen by measurement (today the widest this CPU has)"
    )]
    Auto,
    /// The packet kernel on the widest SIMD instruction set this CPU has.
    Simd,
    /// The teaching loop, one pixel at a time over every object.
    Scalar,
}

/// `--accel`: whether the packet kernel uses a BVH.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AccelChoice {
    /// A BVH from a measured number of objects on ([`bvh::AUTO_THRESHOLD`]).
    #[value(help = "A BVH from 2 objects on, where it was measured to win")]
    Auto,
    /// No acceleration: every ray tests every object.
    None,
    /// Always a BVH.
    Bvh,
}

/// The kernel and acceleration a run uses, from the choices and the scene's object count;
/// an error message for a combination that does not exist (`--kernel scalar --accel
/// bvh`: the teaching loop tests every object by definition).
pub fn resolve(
    kernel: KernelChoice,
    accel: AccelChoice,
    objects: usize,
) -> Result<(Kernel, Accel), String> {
    let k = match kernel {
        KernelChoice::Auto => Kernel::Packet(Isa::fastest()),
        KernelChoice::Simd => Kernel::Packet(Isa::widest()),
        KernelChoice::Scalar => Kernel::Scalar,
    };
    let a = match (k, accel) {
        (Kernel::Scalar, AccelChoice::Bvh) => {
            return Err(
                "--accel bvh needs the packet kernel: --kernel scalar is the teaching loop, \
                        which tests every object (use --kernel auto or simd)"
                    .to_string(),
            );
        }
        (Kernel::Scalar, _) | (_, AccelChoice::None) => Accel::None,
        (_, AccelChoice::Bvh) => Accel::Bvh,
        (_, AccelChoice::Auto) => Accel::auto(objects),
    };
    Ok((k, a))
}

/// Which code traces the pixels, resolved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The teaching loop, [`closest_hit`], one pixel at a time over every object.
    Scalar,
    /// The packet kernel ([`packet`]) on the lanes of an instruction set.
    Packet(Isa),
}

impl Kernel {
    /// `"scalar"` or `"packet"`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Packet(_) => "packet",
        }
    }

    /// The instruction set: `"scalar"` for the teaching loop, else the lanes' ([`Isa::name`]).
    pub fn isa_name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Packet(isa) => isa.name(),
        }
    }

    /// Rays traced side by side (1 for the teaching loop).
    pub fn lanes<T: Real>(self) -> usize {
        match self {
            Kernel::Scalar => 1,
            Kernel::Packet(isa) => isa.lanes(std::mem::size_of::<T>()),
        }
    }
}

/// Which acceleration the packet kernel uses (`--accel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Accel {
    /// Every ray tests every object.
    None,
    /// A BVH, visited once per tile with the tile's frustum ([`bvh`]).
    Bvh,
}

impl Accel {
    /// `"none"` or `"bvh"`.
    pub fn name(self) -> &'static str {
        match self {
            Accel::None => "none",
            Accel::Bvh => "bvh",
        }
    }

    /// The acceleration `--accel auto` chooses for a scene of `objects` objects: the BVH
    /// from [`bvh::AUTO_THRESHOLD`] objects on, where it was measured to win.
    pub fn auto(objects: usize) -> Accel {
        if objects >= bvh::AUTO_THRESHOLD {
            Accel::Bvh
        } else {
            Accel::None
        }
    }
}

/// What the trace found for every pixel, in storage order (row 0 at the top): the
/// winner's `t` at the run's precision and its object id (−1 on a miss). This is all the
/// trace writes; [`Hits::sample`] derives every image channel from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Hits<T> {
    /// Width `X`.
    pub X: u32,
    /// Height `Y`.
    pub Y: u32,
    /// `t` of the nearest hit, `+∞` on a miss.
    pub t: Vec<T>,
    /// Object id of the nearest hit, −1 on a miss.
    pub id: Vec<i32>,
}

impl<T: Real> Hits<T> {
    /// The hit of storage index `k`, as [`closest_hit`] returns it.
    #[inline]
    pub fn hit(&self, k: usize) -> Option<(T, usize)> {
        usize::try_from(self.id[k]).ok().map(|id| (self.t[k], id))
    }

    /// Whether `other` holds the same hits, bit for bit (`t` compared by its bits, so
    /// `−0` and `+0` differ): two kernels that agree here have the same error.
    pub fn identical(&self, other: &Hits<T>) -> bool {
        (self.X, self.Y) == (other.X, other.Y)
            && self.id == other.id
            && self
                .t
                .iter()
                .zip(&other.t)
                .all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits())
    }
}

/// Builds the image channels from [`Hits`]: each pixel's [`Sample`] exactly as
/// [`trace_pixel`] computes it — the same ray (from per-column and per-row tables of the
/// offsets `direction_camera` computes, so no pixel needs a division) and [`shade`].
pub struct Shader<'a, T: Real> {
    scene: &'a RenderScene<T>,
    plane: &'a ImagePlane<T>,
    hits: &'a Hits<T>,
    /// The packet kernel's constants and lanes, when the render used them: the EXR
    /// channels are then shaded a packet at a time ([`packet::shade_packet`]).
    packets: Option<(Isa, packet::PacketScene<T>)>,
    /// `offset_u` of each column.
    col_a: Vec<T>,
    /// `offset_v` of each storage row (row 0 is `j = Y − 1`).
    row_b: Vec<T>,
    /// For the lit shadings, every pixel's colour, computed once (its shadow rays are
    /// the costly part) for `render.png`, `render.exr` and the lecture render.
    lit: Option<Vec<[f32; 3]>>,
    /// The lit pass's rays and seconds.
    lit_cost: Option<(crate::shading::RayCounts, f64)>,
}

/// The side of a block of pixels whose shadow rays the lit pass sends together: 32. The
/// colours do not depend on it. Measured on `benches/lit_vs_mitsuba.py`'s scene (100
/// spheres, 3 lights, 1920 × 1080, f32, packet kernel on AVX-512, 2 threads; the fastest
/// of 15 runs of the shadow rays' own time, twice): 16 × 16 took 8.3 and 9.9 ms, 32 × 32
/// 7.5 and 7.9 ms, 64 × 64 8.3 and 8.2 ms; by instruction count (`valgrind
/// --tool=callgrind`, AVX2, one thread) the blocks' light loop took 357 M instructions
/// at 8 × 8, 270 M at 16 × 16 and 260 M at 32 × 32. A wider block builds fewer beams
/// (8 corners and a walk each, whatever its size), and keeps more candidates in each.
/// Measured again once the set-up went on lanes (the same scene, fastest and median of 15
/// runs): 16 × 16 4.18 and 4.31 ms, 32 × 32 3.99 and 4.38 ms, 64 × 64 3.73 and 4.44 ms,
/// within the machine's ±20 % of each other, so 32 stays.
pub const LIT_BLOCK: usize = 32;

impl<'a, T: Element> Shader<'a, T> {
    /// The shader of `hits`, traced from `scene` through `plane` by `kernel` (whose
    /// lanes, if any, it shades with).
    pub fn new(
        scene: &'a RenderScene<T>,
        plane: &'a ImagePlane<T>,
        hits: &'a Hits<T>,
        kernel: Kernel,
    ) -> Self {
        Self::with_lit_blocks(scene, plane, hits, kernel, LIT_BLOCK)
    }

    /// [`Shader::new`], with the lit pass's blocks `block` × `block` pixels (at least 1)
    /// instead of [`LIT_BLOCK`]: the same colours, with other beams (for the tests of
    /// their margins, which small blocks make tight).
    pub fn with_lit_blocks(
        scene: &'a RenderScene<T>,
        plane: &'a ImagePlane<T>,
        hits: &'a Hits<T>,
        kernel: Kernel,
        block: usize,
    ) -> Self {
        Shader {
            scene,
            plane,
            hits,
            packets: match kernel {
                Kernel::Scalar => None,
                Kernel::Packet(isa) => Some((isa, packet::PacketScene::new(scene, plane))),
            },
            col_a: (0..plane.X).map(|i| offset_u(plane, i)).collect(),
            row_b: (0..plane.Y)
                .map(|r| offset_v(plane, plane.Y - 1 - r))
                .collect(),
            lit: None,
            lit_cost: None,
        }
        .lit_once(block.max(1))
    }

    /// For a lit shading, the rays its lit pass sent and the seconds it took.
    pub fn lit_cost(&self) -> Option<(crate::shading::RayCounts, f64)> {
        self.lit_cost
    }

    /// For a lit shading, every pixel's colour, in parallel.
    fn lit_once(mut self, block: usize) -> Self {
        if !matches!(self.scene.shading, Shading::Phong | Shading::BlinnPhong) {
            return self;
        }
        let x = self.plane.X as usize;
        let n = x * self.plane.Y as usize;
        let start = std::time::Instant::now();
        let mut rgb = vec![[0.0f32; 3]; n];
        // The packet kernel's instruction set tests the shadow rays on lanes too.
        let lanes = self.packets.as_ref().map(|(isa, _)| *isa);
        // Blocks of `block` × `block` pixels, whose shadow rays towards each light go
        // through the BVH together (`shading::lit_block`); bands of `block` rows in
        // parallel.
        let ((), rays) = crate::shading::count_rays(|| {
            // Each thread's room, made once and reused band after band: fresh pages
            // would fault in inside the timed shadow rays.
            let room = || {
                let pixels: Vec<crate::shading::CameraHit<T>> = Vec::with_capacity(block * block);
                let colours = vec![[0.0f32; 3]; block * block];
                (
                    pixels,
                    colours,
                    crate::shading::LitScratch::new(block * block),
                )
            };
            rgb.par_chunks_mut(x * block).enumerate().for_each_init(
                room,
                |(pixels, colours, scratch), (band, rows)| {
                    let r0 = band * block;
                    let h = rows.len() / x;
                    for c0 in (0..x).step_by(block) {
                        let w = block.min(x - c0);
                        pixels.clear();
                        for r in r0..r0 + h {
                            for i in c0..c0 + w {
                                let D = direction_from_offsets(
                                    self.plane,
                                    self.col_a[i],
                                    self.row_b[r],
                                );
                                pixels.push((D, self.hits.hit(r * x + i)));
                            }
                        }
                        let colours = &mut colours[..pixels.len()];
                        crate::shading::lit_block(
                            self.scene,
                            self.plane.e,
                            pixels,
                            lanes,
                            scratch,
                            colours,
                        );
                        for (dr, row) in colours.chunks(w).enumerate() {
                            let k = dr * x + c0;
                            rows[k..k + w].copy_from_slice(row);
                        }
                    }
                },
            );
        });
        self.lit = Some(rgb);
        self.lit_cost = Some((rays, start.elapsed().as_secs_f64()));
        self
    }

    /// The lit colours of every pixel in storage order, for a lit shading.
    pub fn lit_colours(&self) -> Option<&[[f32; 3]]> {
        self.lit.as_deref()
    }

    /// The sample of storage row `r`, column `i`.
    #[inline]
    pub fn sample(&self, r: usize, i: usize) -> Sample {
        let D = direction_from_offsets(self.plane, self.col_a[i], self.row_b[r]);
        let k = r * self.plane.X as usize + i;
        match &self.lit {
            Some(lit) => Sample {
                rgb: lit[k],
                ..shade_lit(self.scene, self.plane.e, D, self.hits.hit(k), false)
            },
            None => shade(self.scene, self.plane.e, D, self.hits.hit(k)),
        }
    }

    /// Rows `row0 ..` of the [`EXR_CHANNELS`], one slice per channel (in that order), as
    /// many whole rows as the slices hold.
    pub fn exr_rows(&self, row0: usize, channels: &mut [&mut [f32]])
    where
        T: Element,
    {
        // Lit shadings go pixel by pixel: each pixel's shadow rays are its own.
        let lit = matches!(self.scene.shading, Shading::Phong | Shading::BlinnPhong);
        if let Some((isa, ps)) = self.packets.as_ref().filter(|_| !lit) {
            return T::dispatch(
                *isa,
                packet::ShadeRows {
                    scene: ps,
                    render: self.scene,
                    eye: self.plane.e,
                    hits: self.hits,
                    row0,
                    channels,
                },
            );
        }
        self.exr_rows_scalar(row0, channels);
    }

    /// [`Shader::exr_rows`] pixel by pixel with [`shade`] (the scalar kernel's way).
    pub fn exr_rows_scalar(&self, row0: usize, channels: &mut [&mut [f32]]) {
        let x = self.plane.X as usize;
        let [red, green, blue, alpha, z, t, nx, ny, nz, id] = channels else {
            panic!("render.exr has {} channels", EXR_CHANNELS.len());
        };
        let rows = red.len() / x;
        for r in 0..rows {
            let span = r * x..(r + 1) * x;
            let mut out = [
                &mut red[span.clone()],
                &mut green[span.clone()],
                &mut blue[span.clone()],
                &mut alpha[span.clone()],
                &mut z[span.clone()],
                &mut t[span.clone()],
                &mut nx[span.clone()],
                &mut ny[span.clone()],
                &mut nz[span.clone()],
                &mut id[span],
            ];
            let hit_ids = &self.hits.id[(row0 + r) * x..(row0 + r + 1) * x];
            let miss = exr_values(&shade(self.scene, self.plane.e, self.plane.e, None));
            for (i, &hit_id) in hit_ids.iter().enumerate() {
                // A miss needs no ray: its sample is the same everywhere.
                let values = if hit_id < 0 {
                    miss
                } else {
                    exr_values(&self.sample(row0 + r, i))
                };
                for (channel, value) in out.iter_mut().zip(values) {
                    channel[i] = value;
                }
            }
        }
    }

    /// `render.png`: linear RGB clamped to `[0, 1]` and encoded in 8 bits by `encoding`
    /// (the sRGB transfer function by default); rows in parallel. Flat shading needs
    /// only a lookup by id.
    pub fn png(&self, encoding: colormap::PngEncoding) -> image::RgbImage {
        let (x, y) = (self.plane.X as usize, self.plane.Y as usize);
        let enc = |c: [f32; 3]| c.map(|v| encoding.encode8(f64::from(v)));
        let table: Vec<[u8; 3]> = self.scene.colors.iter().map(|&c| enc(c)).collect();
        let background = enc(self.scene.background);
        let mut rgb: Vec<[u8; 3]> = Vec::with_capacity(x * y);
        crate::arch::memory::advise_huge_pages(rgb.spare_capacity_mut());
        // Written straight into the buffer, pixel by pixel in parallel (first touch too).
        rgb.par_extend((0..x * y).into_par_iter().with_min_len(x).map(
            |k| match self.scene.shading {
                Shading::Flat => {
                    usize::try_from(self.hits.id[k]).map_or(background, |id| table[id])
                }
                _ => enc(self.sample(k / x, k % x).rgb),
            },
        ));
        image::RgbImage::from_raw(x as u32, y as u32, rgb.into_flattened())
            .expect("one RGB triple per pixel")
    }
}

/// The machine-independent cost of a trace, and what the acceleration structure was.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TraceCost {
    /// Rays traced (one per pixel).
    pub rays: u64,
    /// Ray–object intersection tests.
    pub intersection_tests: u64,
    /// BVH nodes tested against a tile frustum.
    pub bvh_nodes_visited: u64,
    /// Objects tested against a tile frustum (at BVH leaves).
    pub frustum_object_tests: u64,
}

impl TraceCost {
    /// Intersection tests per ray.
    pub fn tests_per_ray(&self) -> f64 {
        self.intersection_tests as f64 / self.rays.max(1) as f64
    }
    /// BVH nodes visited per ray.
    pub fn nodes_per_ray(&self) -> f64 {
        self.bvh_nodes_visited as f64 / self.rays.max(1) as f64
    }
}

impl std::ops::Add for TraceCost {
    type Output = TraceCost;
    fn add(self, o: TraceCost) -> TraceCost {
        TraceCost {
            rays: self.rays + o.rays,
            intersection_tests: self.intersection_tests + o.intersection_tests,
            bvh_nodes_visited: self.bvh_nodes_visited + o.bvh_nodes_visited,
            frustum_object_tests: self.frustum_object_tests + o.frustum_object_tests,
        }
    }
}

/// Rows per band of the parallel loops: a tile's height, so that a band is one row of
/// tiles (and a task of a few thousand rays).
pub const BAND_ROWS: usize = packet::TILE_H;

/// Trace every pixel with `kernel` (and the BVH `bvh`, if given): [`Hits::new`], then
/// [`trace_into`].
pub fn trace<T: Element>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    kernel: Kernel,
    bvh: Option<&bvh::Bvh>,
    row_done: &(dyn Fn() + Sync),
) -> (Hits<T>, TraceCost) {
    let mut hits = Hits::new(plane.X, plane.Y);
    let cost = trace_into(&mut hits, scene, plane, kernel, bvh, row_done);
    (hits, cost)
}

impl<T: Real> Hits<T> {
    /// Buffers for an `X × Y` trace, every pixel a miss (`t = +∞`, id −1). Written in
    /// parallel, so that the pages are faulted in (and zeroed by the kernel) on every core
    /// before the trace starts, on huge pages where the system gives them (measured:
    /// page faults were 15–20 % of a render before).
    pub fn new(X: u32, Y: u32) -> Hits<T> {
        let n = X as usize * Y as usize;
        let mut t: Vec<T> = Vec::with_capacity(n);
        let mut id: Vec<i32> = Vec::with_capacity(n);
        // The advice must come before the first write; the spare capacity is untouched.
        crate::arch::memory::advise_huge_pages(t.spare_capacity_mut());
        crate::arch::memory::advise_huge_pages(id.spare_capacity_mut());
        let chunk = (BAND_ROWS * X as usize).max(1);
        t.par_extend(
            (0..n)
                .into_par_iter()
                .with_min_len(chunk)
                .map(|_| T::INFINITY),
        );
        id.par_extend((0..n).into_par_iter().with_min_len(chunk).map(|_| -1));
        Hits { X, Y, t, id }
    }
}

/// Trace every pixel with `kernel` and `accel` into `hits` (made by [`Hits::new`] for
/// `plane`'s size). Bands of rows run in parallel; every pixel lands in its own slot, so
/// the result is the same bit for bit for any thread count, and — tested — for every
/// kernel. `row_done` is called once per image row.
pub fn trace_into<T: Element>(
    hits: &mut Hits<T>,
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    kernel: Kernel,
    bvh: Option<&bvh::Bvh>,
    row_done: &(dyn Fn() + Sync),
) -> TraceCost {
    let (x, y) = (plane.X as usize, plane.Y as usize);
    assert_eq!(
        (hits.X, hits.Y),
        (plane.X, plane.Y),
        "hits sized for the plane"
    );
    let Hits { t, id, .. } = hits;
    let band = BAND_ROWS * x;
    match kernel {
        Kernel::Scalar => t
            .par_chunks_mut(band)
            .zip(id.par_chunks_mut(band))
            .enumerate()
            .map(|(b, (t, id))| {
                let rows = t.len() / x;
                for (k, (t, id)) in t.iter_mut().zip(id.iter_mut()).enumerate() {
                    let (r, i) = (b * BAND_ROWS + k / x, (k % x) as u32);
                    let D = direction_camera(plane, i, (y - 1 - r) as u32);
                    (*t, *id) = match closest_hit(scene, plane.e, D) {
                        Some((hit_t, winner)) => (hit_t, winner as i32),
                        None => (T::INFINITY, -1),
                    };
                }
                (0..rows).for_each(|_| row_done());
                let rays = t.len() as u64;
                TraceCost {
                    rays,
                    intersection_tests: rays * scene.colors.len() as u64,
                    ..TraceCost::default()
                }
            })
            .reduce(TraceCost::default, |a, b| a + b),
        Kernel::Packet(isa) => {
            let consts = packet::PacketScene::new(scene, plane);
            t.par_chunks_mut(band)
                .zip(id.par_chunks_mut(band))
                .enumerate()
                .map(|(b, (t, id))| {
                    let cost = T::dispatch(
                        isa,
                        packet::Band {
                            scene: &consts,
                            bvh,
                            row0: b * BAND_ROWS,
                            t,
                            id,
                        },
                    );
                    (0..t.len() / x).for_each(|_| row_done());
                    cost
                })
                .reduce(TraceCost::default, |a, b| a + b)
        }
    }
}

/// The error of a render, measured: for a deterministic sample of pixels (every pixel
/// when the image is small), the run's `t` and winner against the teaching loop
/// evaluated one precision higher from the same rounded inputs (the pixel's own computed
/// ray, the scene's rounded numbers), judged as the stages judge their forms
/// ([`crate::measure`]). The band of a pixel is the union of its objects' bands (the
/// sphere stage's tangency band, the slab stage's edge band).
#[derive(Clone, Debug, Serialize)]
pub struct RenderError {
    /// Pixels measured.
    pub pixels: u64,
    /// Pixels in the image.
    pub of: u64,
    /// The reference precision.
    pub reference: &'static str,
    /// The run against the reference.
    pub accuracy: crate::measure::FormReport,
}

/// Object tests the error sample of a render may cost: pixels × objects, at the
/// reference precision (2²¹: about 60 ms for an `f32` run, a few seconds for an `f64` run
/// of 10 000 objects, whose reference is double-double).
pub const ERROR_SAMPLE_TESTS: u64 = 1 << 21;

/// Pixels in the error sample: at most 4096, and at most [`ERROR_SAMPLE_TESTS`] /
/// objects, and at least 64.
pub fn error_sample_size(pixels: u64, objects: usize) -> u64 {
    (ERROR_SAMPLE_TESTS / objects.max(1) as u64)
        .clamp(64, 4096)
        .min(pixels)
}

/// Measure the error of `hits`, traced from `scene` through `plane` ([`RenderError`]).
///
/// With `bvh` (the render's), each sampled ray is judged only against the objects whose
/// bound, grown by its margin, meets the ray's whole line ([`bvh::Bvh::along_line`]),
/// and the result is the same as against every object (`tests/kernels.rs` compares
/// them). Why no object that matters is left out, for a sphere of centre `c` and radius
/// `R` whose centre is `x` from the line, `f = e − c`, `ε` the run's unit roundoff:
///
/// - *the reference hits it* only if its computed `h = R² − x² ≥ 0` or nearly: then
///   `x ≤ R` plus a few of the reference's roundings;
/// - *it is in the tangency band* ([`sphere::in_band`]) when `|h_ref| ≤ 2δh` with
///   `δh = γ₁₆(R + x)(|f| + R + x)`. For `x > R` that is `(x − R)(x + R) ≤ 2γ₁₆(R + x)
///   (|f| + R + x)`, so `x − R ≤ 2γ₁₆(|f| + 2R + (x − R))`, and with `γ₁₆ ≈ 16ε`,
///   `x − R ≤ 33ε(|f| + 2R) ≤ 66ε(|f| + R)`, the roundings of `δh` and the reference's
///   own error included.
///
/// For a box of centre `c` and half-diagonal `R`: the band ([`slab3d::in_band`]) is
/// `|tfar − tnear| ≤ 4γ₃·max(|tnear|, |tfar|)`, and both ends are points within
/// `|tfar − tnear|·|D|` of the box, at most `|c − e| + R` plus that from the eye, so the
/// line passes within `4γ₃(|c − e| + R)(1 + 13ε) ≤ 13ε(|c − e| + R)` of it. A slab the
/// line is parallel to (`1/D` infinite) is left out of that test, so for such a ray every
/// box is judged.
///
/// The BVH's margins are [`bvh::MARGIN_ULPS`]` = 256` units of `ε(|c − e| + R)`, more
/// than the 66 and 13 needed.
pub fn measure_error<T: Real>(
    scene: &RenderScene<T>,
    plane: &ImagePlane<T>,
    hits: &Hits<T>,
    bvh: Option<&bvh::Bvh>,
) -> RenderError {
    let (x, y) = (plane.X as u64, plane.Y as u64);
    let n = x * y;
    let m = error_sample_size(n, scene.colors.len());
    let reference = scene.widen();
    let e = plane.e;
    let e_ref = widen::<T>(e);
    let spheres = scene.spheres.len();
    let first_placed = spheres + scene.boxes.len();
    let judged: Vec<Judged> = (0..m)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(ids, stack), s| {
                let k = s * n / m;
                let (r, i) = (k / x, k % x);
                let D = direction_camera(plane, i as u32, (y - 1 - r) as u32);
                let D_ref = widen::<T>(D);
                let ray_ref: SlabRay<T::Reference> = SlabRay::new(e_ref, D_ref);
                let (sphere_ids, box_ids, placed_ids): (&[u32], &[u32], &[u32]) = match bvh {
                    Some(bvh) => {
                        let (e64, D64) = (e.to_dvec3().to_array(), D.to_dvec3().to_array());
                        bvh.along_line(e64, D64, ids, stack);
                        let (s, rest) =
                            ids.split_at(ids.partition_point(|&id| (id as usize) < spheres));
                        let (b, p) =
                            rest.split_at(rest.partition_point(|&id| (id as usize) < first_placed));
                        (s, b, p)
                    }
                    None => (&[], &[], &[]),
                };
                let parallel = ray_ref
                    .inv
                    .iter()
                    .any(|x: &T::Reference| !x.to_f64().is_finite());
                let some_spheres = || sphere_ids.iter().map(|&id| id as usize);
                let some_boxes = || box_ids.iter().map(|&id| id as usize - spheres);
                let some_placed = || placed_ids.iter().map(|&id| id as usize - first_placed);
                let t_ref = match bvh {
                    Some(_) => closest_hit_among(
                        &reference,
                        e_ref,
                        D_ref,
                        some_spheres().map(|k| (k, &reference.spheres[k])),
                        some_boxes().map(|k| (k, &reference.boxes[k])),
                        some_placed().map(|k| (k, &reference.placed[k])),
                    ),
                    None => closest_hit(&reference, e_ref, D_ref),
                }
                .map(|(t, _)| t.to_f64());
                let t_min = T::from_f64(T_MIN_PRIMARY);
                let sphere_in_band = |k: usize| {
                    let (s, r) = (&scene.spheres[k], &reference.spheres[k]);
                    let run = sphere_stable(e, D, s.center, s.radius, t_min);
                    let exact =
                        sphere_stable(e_ref, D_ref, r.center, r.radius, t_min.to_reference());
                    sphere::in_band(&run, &exact)
                };
                let box_in_band = |k: usize| {
                    let b = &reference.boxes[k];
                    slab3d::in_band::<T>(&box_robust(&ray_ref, b.min, b.max))
                };
                let spheres_in_band = match bvh {
                    Some(_) => some_spheres().any(sphere_in_band),
                    None => (0..spheres).any(sphere_in_band),
                };
                let boxes_in_band = match bvh {
                    Some(_) if !parallel => some_boxes().any(box_in_band),
                    _ => (0..scene.boxes.len()).any(box_in_band),
                };
                let placed_in_band = |k: usize| {
                    placed::in_band(&scene.placed[k], &reference.placed[k], e, D, e_ref, D_ref)
                };
                let placed_in_band = match bvh {
                    Some(_) => some_placed().any(placed_in_band),
                    None => (0..scene.placed.len()).any(placed_in_band),
                };
                let hit = hits.hit(k as usize);
                let surface = hit.map(|(t, id)| {
                    let p = e + D * t;
                    match id.checked_sub(spheres) {
                        None => sphere::surface_distance::<T>(p, &reference.spheres[id]),
                        Some(b) => match reference.boxes.get(b) {
                            Some(bx) => slab3d::surface_distance::<T>(p, bx),
                            None => placed::surface_distance::<T>(
                                p,
                                &reference.placed[id - first_placed],
                            ),
                        },
                    }
                });
                Judged::of::<T>(
                    hit.map(|(t, _)| t.to_f64()),
                    t_ref,
                    spheres_in_band || boxes_in_band || placed_in_band,
                    surface,
                )
            },
        )
        .collect();
    let mut tally = crate::measure::Tally::default();
    for j in &judged {
        tally.add(j);
    }
    RenderError {
        pixels: m,
        of: n,
        reference: <T::Reference as Real>::NAME,
        accuracy: tally.report(),
    }
}

/// Trace every pixel with the teaching loop and return the full samples (for tests and
/// the `--pixel` reference; the run itself uses [`trace`]).
pub fn render_samples<T: Real>(scene: &RenderScene<T>, plane: &ImagePlane<T>) -> Vec<Sample> {
    crate::raster::map_pixels(plane.X, plane.Y, &|| (), |i, j| {
        trace_pixel(scene, plane, i, j)
    })
}

/// The channels of `render.exr`, in this order.
pub const EXR_CHANNELS: [&str; 10] = ["R", "G", "B", "A", "Z", "t", "N.X", "N.Y", "N.Z", "id"];

/// The values of [`EXR_CHANNELS`] for one sample.
#[inline]
pub fn exr_values(s: &Sample) -> [f32; 10] {
    [
        s.rgb[0],
        s.rgb[1],
        s.rgb[2],
        s.alpha,
        s.z,
        s.t,
        s.normal[0],
        s.normal[1],
        s.normal[2],
        s.id as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::camera::camera_frame;

    fn scene(text: &str) -> (RenderScene<f32>, ImagePlane<f32>) {
        let s = Scene::parse("t", text).unwrap();
        let f = camera_frame(s.camera.eye, s.camera.coi, s.camera.up).unwrap();
        (RenderScene::new(&s), ImagePlane::new(&s.camera, &f))
    }

    #[test]
    fn the_nearer_object_wins_and_misses_are_background() {
        let (rs, plane) = scene(
            "background = [0.5, 0.25, 0]\n[camera]\neye = [0, 0, 10]\nfov_y = 90\nresolution = [11, 11]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolor = [1, 0, 0]\n\
             [[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\ncolor = [0, 1, 0]\n",
        );
        let centre = trace_pixel(&rs, &plane, 5, 5);
        assert_eq!(
            (centre.id, centre.t, centre.z, centre.alpha),
            (0, 9.0, 9.0, 1.0)
        );
        assert_eq!(centre.normal, [0.0, 0.0, 1.0]);
        assert_eq!(centre.rgb, [1.0, 0.0, 0.0]);
        let corner = trace_pixel(&rs, &plane, 0, 0);
        assert_eq!((corner.id, corner.alpha), (-1, 0.0));
        assert!(corner.z.is_infinite() && corner.t.is_infinite());
        assert_eq!(corner.rgb, [0.5, 0.25, 0.0]);
    }

    #[test]
    fn facing_shading_scales_by_the_cosine() {
        let (mut rs, plane) = scene(
            "shading = \"facing\"\n[camera]\neye = [0, 0, 10]\nfov_y = 90\nresolution = [11, 11]\n\
             [[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\ncolor = [1, 1, 1]\n",
        );
        let s = trace_pixel(&rs, &plane, 8, 5);
        // D = (6/11, 0, −1): |N̂·D̂| = 1/√(1 + 36/121).
        let expect = 1.0 / (1.0f32 + 36.0 / 121.0).sqrt();
        assert!((s.rgb[0] - expect).abs() < 1e-6, "{s:?}");
        rs.shading = Shading::Flat;
        assert_eq!(trace_pixel(&rs, &plane, 8, 5).rgb, [1.0, 1.0, 1.0]);
    }

    #[test]
    fn normal_z_shading_is_the_labs_abs_n_z() {
        // A unit sphere seen along −z: the centre pixel's normal is +z (factor 1); a
        // pixel off-centre has |N_z| < 1, whatever the ray's direction.
        let (rs, plane) = scene(
            "shading = \"normal_z\"\n[camera]\neye = [0, 0, 10]\nfov_y = 20\nresolution = [11, 11]\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1.5\ncolor = [0.8, 0.4, 1]\n",
        );
        let centre = trace_pixel(&rs, &plane, 5, 5);
        assert_eq!(centre.rgb, [0.8, 0.4, 1.0]);
        let off = trace_pixel(&rs, &plane, 7, 5);
        let nz = off.normal[2].abs();
        assert!(nz < 0.99 && nz > 0.0, "{off:?}");
        assert_eq!(off.rgb, [0.8 * nz, 0.4 * nz, nz]);
    }
}
