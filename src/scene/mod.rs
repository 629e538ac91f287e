//! Scenes: TOML text → a validated [`Scene`].
//!
//! The format is documented with every default in the README ("Scenes"). Parsing is
//! serde + `toml`; every value keeps its source span so that any later check — the
//! camera frame's degenerate cases, a `--pixel` outside the image — can point at the
//! line and column it came from ([`Scene::error_at`]).

pub mod iv;
mod parse;
pub use parse::{MAX_COLOR, MAX_ERRORS_SHOWN, check_dir2};
mod source;
mod stream;
pub use stream::{MAX_OBJECTS, MAX_SCENE_FILE_BYTES};

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
pub use crate::text::{drawable, printable, printable_path};
pub use source::{SourceText, read_capped, read_capped_as};

/// The default teaching scene, embedded in the binary and shipped as
/// `scenes/default.toml`. Used when `--scene` is not given.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");

/// The name the embedded default scene is reported under.
pub const DEFAULT_SCENE_NAME: &str = "<embedded default scene>";

pub use crate::limits::{MAX_COORDINATE, MIN_LENGTH};

/// Accepted vertical field of view, degrees: `[1e-3, 170]`. Below 1e-3°, the angular
/// pixel pitch of a 16384-row image falls under 1e-9 rad; above 170°, `tan(θv/2)`
/// (which enters `|D|`, see [`MAX_COORDINATE`]) grows without bound towards 180°.
pub const FOV_Y_RANGE: (f64, f64) = (1e-3, 170.0);

/// Accepted explicit aspect ratio `W/H`: `[1e-3, 1e3]`. (Without `aspect`, `X/Y` is used,
/// which the resolution limits keep within `[1/16384, 16384]`.)
pub const ASPECT_RANGE: (f64, f64) = (1e-3, 1e3);

/// Most scene text the `toml` crate is given at once: 64 MiB. That is a whole `.iv` file,
/// the text of a TOML scene other than its `[[sphere]]` and `[[box]]` tables (which are
/// read a line at a time, up to [`MAX_SCENE_FILE_BYTES`]), a TOML scene that must be read
/// as one document (one with a multi-line string), one line, and a string given to
/// [`Scene::parse`]. It bounds the memory a scene can take before any check has run: the
/// crate's spanned document peaks at 47 bytes per byte of text for a million spheres
/// (measured: 2.8 GB for 59 MB) and at 76 for the densest document there is, an array of
/// one-digit integers (5.05 GB at the cap). Checked before reading for regular files, and
/// by reading at most one byte more than this from anything else (`/dev/urandom`, a
/// pipe).
pub const MAX_SCENE_BYTES: usize = 64 << 20;

/// Longest accepted string that is drawn on a diagram (a `[[slab2d.ray]]` `label`), in
/// characters. 64 characters at the diagram's 15 px fill about 450 px, a panel's width;
/// anything longer would not be readable there, and an unbounded string costs unbounded
/// memory to outline.
pub const MAX_LABEL_CHARS: usize = 64;

/// Largest accepted image side, in pixels.
pub const MAX_SIDE: u32 = 16_384;

/// Largest accepted pixel count `X·Y`: 2^25 ≈ 33.5 Mpixel (an 8K UHD frame, 7680×4320,
/// fits). Measured peak memory of `--stage all` is about 160 bytes per pixel (675 MB at
/// 2048×2048), so a run at the cap needs about 5.4 GB; the render stage alone about 80
/// bytes per pixel.
pub const MAX_PIXELS: u64 = 1 << 25;

/// A validated scene: every number finite and in range, every default filled in.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where the scene came from, for messages and output metadata.
    pub source: SourceText,
    /// Linear RGB colour of pixels whose ray hits nothing.
    pub background: DVec3,
    /// The camera (`docs/camera.md`).
    pub camera: CameraSpec,
    /// Spheres, in file order (object ids `0 .. spheres.len()`).
    pub spheres: Vec<Sphere>,
    /// Axis-aligned boxes, in file order (object ids continue after the spheres).
    pub boxes: Vec<AxisBox>,
    /// Objects placed by a transform — ellipsoids, oriented boxes, cylinders, cones — after
    /// the boxes: transformed spheres, then transformed boxes, cylinders, cones, each kind
    /// in file order ([`Placed`]).
    pub placed: Vec<Placed>,
    /// How the render colours a hit (`shading`, default flat).
    pub shading: Shading,
    /// The lights that are on, in file order (`[[light]]`, or Inventor's light nodes);
    /// used by [`Shading::Phong`] and [`Shading::BlinnPhong`].
    pub lights: Vec<Light>,
    /// Generations of reflected and refracted rays (`--depth`, default
    /// [`crate::shading::DEFAULT_DEPTH`]).
    pub depth: u32,
    /// The `[slab2d]` table: the rectangle and rays of the 2D slab stage, if given.
    pub slab2d: Option<Slab2dSpec>,
    /// Source span of every single-valued field, keyed by its field path (`camera.up`,
    /// `background`); per-object fields are not kept.
    locations: HashMap<String, Range<usize>>,
    /// What the checks found legal but suspicious (a colour above 1), each a full
    /// message with its file, line and column; printed before a run's summary.
    pub warnings: Vec<String>,
    /// For an Open Inventor scene, its camera as the file gives it (the camera stage
    /// shows it beside the e, COI and V_up derived from it).
    pub iv_camera: Option<iv::IvCamera>,
}

/// The camera inputs: eye `e`, centre of interest, view-up, `θv`, `d`, `X × Y`, aspect.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// Eye position `e`.
    pub eye: DVec3,
    /// Centre of interest `COI`.
    pub coi: DVec3,
    /// View-up vector `V_up` (any length but zero).
    pub up: DVec3,
    /// Vertical field of view `θv` in degrees, in (0, 180).
    pub fov_y: f64,
    /// Image-plane distance `d` > 0.
    pub distance: f64,
    /// Resolution `[X, Y]` in pixels.
    pub resolution: [u32; 2],
    /// Image aspect ratio `W/H`; `None` means `X/Y`.
    pub aspect: Option<f64>,
    /// Where in each pixel its ray passes (`--pixel-at`; not a scene key).
    pub pixel_at: PixelAt,
}

/// Where in its pixel a ray passes: `s = L + u·(i + a)·W/X + v·(j + a)·H/Y` with
/// `a = ½` at the centre (the default: the image is symmetric about C, and it is what
/// renderers do) or `a = 0` at the lower-left corner (the lecture's literal
/// `s = L + u·i·W/X + v·j·H/Y`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum PixelAt {
    /// Through the pixel's centre, `(i + ½, j + ½)`.
    #[default]
    Center,
    /// Through its lower-left corner, `(i, j)`: the lecture's formula as written.
    Corner,
}

impl PixelAt {
    /// `a`: ½ or 0.
    pub fn offset(self) -> f64 {
        match self {
            PixelAt::Center => 0.5,
            PixelAt::Corner => 0.0,
        }
    }

    /// `center` or `corner`.
    pub fn name(self) -> &'static str {
        match self {
            PixelAt::Center => "center",
            PixelAt::Corner => "corner",
        }
    }

    /// The lecture's formula for `s` in this convention.
    pub fn formula(self) -> &'static str {
        match self {
            PixelAt::Center => "s = L + u·(i+½)·W/X + v·(j+½)·H/Y",
            PixelAt::Corner => "s = L + u·i·W/X + v·j·H/Y",
        }
    }
}

impl CameraSpec {
    /// The aspect ratio actually used: the scene's `aspect`, else `X/Y`.
    pub fn aspect_used(&self) -> f64 {
        self.aspect
            .unwrap_or(f64::from(self.resolution[0]) / f64::from(self.resolution[1]))
    }
}

/// A sphere: centre `c`, radius `R`, flat colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre `c`.
    pub center: DVec3,
    /// Radius `R` > 0.
    pub radius: f64,
    /// Linear RGB colour: the diffuse colour of the lit shadings.
    pub color: DVec3,
    /// The rest of its material, for the lit shadings.
    pub material: Material,
}

/// What an object's surface does with light, beyond its diffuse colour (the object's
/// `color`): Inventor's `Material` fields, with Inventor's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Ambient colour `k_a`, linear RGB (default 0.2 0.2 0.2).
    pub ambient: [f32; 3],
    /// Specular colour `k_s` (default 0 0 0: no highlight).
    pub specular: [f32; 3],
    /// Emissive colour `k_e`, added whatever the lights (default 0 0 0).
    pub emissive: [f32; 3],
    /// Inventor's `shininess` in `[0, 1]` (default 0.2); the Phong exponent is
    /// `128 · shininess`, as Inventor's OpenGL renderer maps it.
    pub shininess: f32,
    /// Reflectance `k_r` of the reflected ray (default 0 0 0; in `.iv` the specular colour,
    /// as the course's labs take it).
    pub reflect: [f32; 3],
    /// Transparency `k_t` in `[0, 1]` (default 0): the refracted ray's share.
    pub transparency: f32,
    /// Index of refraction of the solid, in `[1e-3, 10]` (default 1.5, glass; Inventor has
    /// none). The outside is air, 1.
    pub ior: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            ambient: [0.2; 3],
            specular: [0.0; 3],
            emissive: [0.0; 3],
            shininess: 0.2,
            reflect: [0.0; 3],
            transparency: 0.0,
            ior: 1.5,
        }
    }
}

impl Material {
    /// The Phong exponent `n = 128 · shininess`.
    pub fn exponent(&self) -> f32 {
        128.0 * self.shininess
    }
}

/// Most lights a scene may have: 64. Each lit pixel sends one shadow ray a light, so a
/// render costs at most 64 shadow rays a pixel (`docs/shading.md`).
pub const MAX_LIGHTS: usize = 64;

/// A light that is on: its colour times its intensity is what it sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Where it is, or which way it shines.
    pub kind: LightKind,
    /// Linear RGB colour (default 1 1 1).
    pub color: DVec3,
    /// Intensity in `[0, 1e6]` (default 1).
    pub intensity: f64,
}

/// The three light types of Inventor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Light from a point, `PointLight` (`location`).
    Point {
        /// Its position.
        location: DVec3,
    },
    /// Light from a direction, `DirectionalLight`: every ray parallel to `direction`
    /// (unit; the way the light travels), unshadowed by nothing behind the scene.
    Directional {
        /// The way the light travels, unit length.
        direction: DVec3,
    },
    /// A cone of light from a point, `SpotLight`.
    Spot {
        /// Its position.
        location: DVec3,
        /// The cone's axis, the way the light travels, unit length.
        direction: DVec3,
        /// Half-angle of the cone, radians, in `(0, π/2]` (default π/4).
        cut_off: f64,
        /// `dropOffRate` in `[0, 1]`: the fall-off inside the cone is `cos(α)^(128·rate)`
        /// (default 0, uniform).
        drop_off: f64,
    },
}

/// A unit shape placed in the world by an affine map `M` (object space → world space):
/// an ellipsoid is a unit sphere under a non-uniform scale, an oriented box the cube
/// `[−1, 1]³` rotated, and every cylinder one unit cylinder under its own `M` (its radius
/// and height are scales). The tracer intersects it in object space
/// ([`crate::shapes::transform`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// The unit shape.
    pub shape: Shape,
    /// `M`, affine and well conditioned ([`crate::shapes::transform::check`]).
    pub matrix: glam::DMat4,
    /// Linear RGB colour.
    pub color: DVec3,
    /// The rest of its material.
    pub material: Material,
}

/// The unit shapes a [`Placed`] object can be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// The unit sphere `|p′| = 1`.
    Sphere,
    /// The cube `[−1, 1]³`.
    Cube,
    /// Inventor's cylinder: radius 1, `−1 ≤ y ≤ 1`, with the parts drawn.
    Cylinder(crate::shapes::Parts),
    /// Inventor's cone: bottom radius 1, the apex at `y = 1`, the base at `y = −1`, with
    /// the parts drawn (its side and bottom).
    Cone(crate::shapes::Parts),
}

impl Shape {
    /// The order of the kinds among placed objects (spheres, boxes, cylinders, cones).
    pub fn rank(self) -> u8 {
        match self {
            Shape::Sphere => 0,
            Shape::Cube => 1,
            Shape::Cylinder(_) => 2,
            Shape::Cone(_) => 3,
        }
    }

    /// `sphere`, `box`, `cylinder` or `cone`.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Cube => "box",
            Shape::Cylinder(_) => "cylinder",
            Shape::Cone(_) => "cone",
        }
    }
}

/// How the render colours a hit: the top-level `shading` key.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Deserialize,
    serde::Serialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Shading {
    /// The object's colour, as the lecture says (the default).
    #[default]
    Flat,
    /// The object's colour times the facing ratio `|N̂·D̂|`.
    Facing,
    /// The object's colour times `|N̂_z|`, the absolute z of the unit normal: the
    /// shading of the course's first lab (`|N·(0, 0, 1)|`), `shading = "normal_z"`.
    NormalZ,
    /// The lecture's lighting model, lit by the scene's lights with a shadow ray to each:
    /// k_e + 0.2·k_a + Σ S·I_L·(k_d·max(N·L, 0) + k_s·max(R·V, 0)ⁿ) (docs/shading.md).
    Phong,
    /// As phong, with Blinn's half vector: k_s·max(N·H, 0)ⁿ.
    BlinnPhong,
}

/// The `[slab2d]` table: a rectangle and rays for the 2D slab stage. Either may be left
/// out; the stage then uses its built-in teaching set.
#[derive(Clone, Debug, PartialEq)]
pub struct Slab2dSpec {
    /// The rectangle `[x1,x2]×[y1,y2]`.
    pub rect: Option<Rect2d>,
    /// The rays, in file order.
    pub rays: Vec<Ray2d>,
}

/// A rectangle `[x1,x2]×[y1,y2]` (`min ≤ max` on both axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect2d {
    /// `(x1, y1)`.
    pub min: [f64; 2],
    /// `(x2, y2)`.
    pub max: [f64; 2],
}

/// A 2D ray `o + t·D` (`D ≠ 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Ray2d {
    /// A name for the diagram.
    pub label: String,
    /// Origin `o`.
    pub origin: [f64; 2],
    /// Direction `D`, not zero.
    pub dir: [f64; 2],
}

/// An axis-aligned box `[x1,x2]×[y1,y2]×[z1,z2]`, flat colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisBox {
    /// `(x1, y1, z1)`.
    pub min: DVec3,
    /// `(x2, y2, z2)`, each ≥ the matching `min` (equal makes a flat box).
    pub max: DVec3,
    /// Linear RGB colour.
    pub color: DVec3,
    /// The rest of its material.
    pub material: Material,
}

impl AxisBox {
    /// The eight corners; corner `k` takes `max` on axis `a` where bit `a` of `k` is set.
    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|k| {
            DVec3::new(
                if k & 1 == 0 { self.min.x } else { self.max.x },
                if k & 2 == 0 { self.min.y } else { self.max.y },
                if k & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// The twelve edges of a box as pairs of [`AxisBox::corners`] indices.
pub const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

impl Scene {
    /// Parse and validate scene text; `name` is how messages refer to it. Text longer
    /// than [`MAX_SCENE_BYTES`] is rejected as a file of that size would be.
    pub fn parse(name: &str, text: &str) -> Result<Scene> {
        if text.len() > MAX_SCENE_BYTES {
            return Err(source::too_large(
                name,
                Some(text.len() as u64),
                MAX_SCENE_BYTES,
            ));
        }
        read_source(SourceText::new(name.to_string(), text.to_string()))
    }

    /// Parse and validate a scene given as bytes (a file's contents): they must be UTF-8
    /// (the error gives the line and column of the first byte that is not) and at most
    /// [`MAX_SCENE_BYTES`] long.
    pub fn parse_bytes(name: &str, bytes: Vec<u8>) -> Result<Scene> {
        if bytes.len() > MAX_SCENE_BYTES {
            return Err(source::too_large(
                name,
                Some(bytes.len() as u64),
                MAX_SCENE_BYTES,
            ));
        }
        read_source(SourceText::from_bytes(name.to_string(), bytes)?)
    }

    /// Load the scene at `path`, or the embedded default when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Scene> {
        match path {
            None => Scene::parse(DEFAULT_SCENE_NAME, DEFAULT_SCENE),
            Some(path) => {
                let name = path.display().to_string();
                let whole = || -> Result<SourceText> {
                    let bytes = source::read_capped(path, MAX_SCENE_BYTES)?;
                    SourceText::from_bytes(name.clone(), bytes)
                };
                let fail = |e: std::io::Error| {
                    Error::Input(format!(
                        "error: cannot read scene file {}: {e}",
                        crate::text::printable_path(path)
                    ))
                };
                let file = std::fs::File::open(path).map_err(fail)?;
                let len = file
                    .metadata()
                    .ok()
                    .filter(|m| m.is_file())
                    .map(|m| m.len());
                if let Some(len) = len
                    && len > MAX_SCENE_FILE_BYTES
                {
                    return Err(source::too_large(
                        &name,
                        Some(len),
                        MAX_SCENE_FILE_BYTES as usize,
                    ));
                }
                // A pipe or a terminal cannot be opened and read again: what is read of it
                // is kept (up to the cap of a document read whole) for a whole read.
                let kept = std::cell::RefCell::new(len.is_none().then(Vec::new));
                let mut input = source::Keeping {
                    inner: std::io::BufReader::with_capacity(1 << 20, file),
                    kept: &kept,
                    cap: MAX_SCENE_BYTES,
                };
                let start = std::io::BufRead::fill_buf(&mut input).map_err(fail)?;
                let start = start.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(start);
                let inventor = start.starts_with(b"#Inventor");
                let from_copy = || match kept.borrow_mut().take() {
                    Some(bytes) => SourceText::from_bytes(name.clone(), bytes),
                    None => Err(source::too_large(&name, None, MAX_SCENE_BYTES)),
                };
                if inventor {
                    // Open Inventor is read whole, as its nodes refer to each other.
                    if len.is_some() {
                        return iv::parse(whole()?);
                    }
                    let mut rest = std::io::Read::take(&mut input, MAX_SCENE_BYTES as u64 + 1);
                    std::io::copy(&mut rest, &mut std::io::sink()).map_err(fail)?;
                    return iv::parse(from_copy()?);
                }
                stream::read(&name, input, len, &mut || {
                    if len.is_some() { whole() } else { from_copy() }
                })
            }
        }
    }

    /// An input error located at the value of `field` (e.g. `"camera.up"`); the message
    /// names the file, line and column and shows the line with a caret. A field the file
    /// did not write (a default) is reported without a location.
    pub fn error_at(&self, field: &str, message: &str) -> Error {
        let span = self.locations.get(field).cloned();
        let message = match span {
            Some(_) => message.to_string(),
            None => format!("{message} (`{field}` is not set in the scene: this is its default)"),
        };
        Error::Input(self.source.message_at(span, &message))
    }

    /// Number of objects (spheres, boxes and placed objects).
    pub fn object_count(&self) -> usize {
        self.spheres.len() + self.boxes.len() + self.placed.len()
    }

    /// Replace the resolution (the `--size` flag), checking it like the scene's own.
    pub fn set_resolution(&mut self, resolution: [u32; 2]) -> std::result::Result<(), String> {
        check_resolution(resolution)?;
        self.camera.resolution = resolution;
        Ok(())
    }
}

/// A scene from its text: Open Inventor when it starts `#Inventor` (the lab's `.iv`
/// files), TOML otherwise.
fn read_source(source: SourceText) -> Result<Scene> {
    if source.text.starts_with("#Inventor") {
        iv::parse(source)
    } else {
        let len = Some(source.text.len() as u64);
        stream::read(&source.name, source.text.as_bytes(), len, &mut || {
            Ok(source.clone())
        })
    }
}

/// Check `[X, Y]` against [`MAX_SIDE`] and [`MAX_PIXELS`]; the error says what was found.
pub fn check_resolution([x, y]: [u32; 2]) -> std::result::Result<(), String> {
    if x == 0 || y == 0 {
        return Err(format!("resolution must be at least 1×1, found {x}×{y}"));
    }
    if x > MAX_SIDE || y > MAX_SIDE {
        return Err(format!(
            "resolution {x}×{y} has a side over the limit of {MAX_SIDE} pixels"
        ));
    }
    let pixels = u64::from(x) * u64::from(y);
    if pixels > MAX_PIXELS {
        return Err(format!(
            "resolution {x}×{y} = {pixels} pixels is over the limit of {MAX_PIXELS} (2^25) pixels"
        ));
    }
    Ok(())
}
