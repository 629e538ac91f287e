//! TOML → raw spanned values (serde) → checked [`Scene`].

use std::collections::HashMap;
use std::ops::Range;

use glam::DVec3;
use serde::Deserialize;
use toml::Spanned;

use super::{
    ASPECT_RANGE, AxisBox, CameraSpec, FOV_Y_RANGE, MAX_COORDINATE, MIN_LENGTH, Ray2d, Rect2d,
    Scene, Shading, Slab2dSpec, SourceText, Sphere, check_resolution,
};
use crate::error::{Error, Result};

/// Default background colour (linear RGB).
pub const DEFAULT_BACKGROUND: [f64; 3] = [0.1, 0.1, 0.15];
/// Default object colour (linear RGB).
pub const DEFAULT_COLOR: [f64; 3] = [0.8, 0.8, 0.8];
/// Default eye.
pub const DEFAULT_EYE: [f64; 3] = [0.0, 0.0, 5.0];
/// Default centre of interest.
pub const DEFAULT_COI: [f64; 3] = [0.0, 0.0, 0.0];
/// Default view-up.
pub const DEFAULT_UP: [f64; 3] = [0.0, 1.0, 0.0];
/// Default vertical field of view, degrees.
pub const DEFAULT_FOV_Y: f64 = 60.0;
/// Default image-plane distance.
pub const DEFAULT_DISTANCE: f64 = 1.0;
/// Default resolution.
pub const DEFAULT_RESOLUTION: [u32; 2] = [640, 480];

type V3 = Spanned<[f64; 3]>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    background: Option<V3>,
    shading: Option<Spanned<Shading>>,
    camera: Option<RawCamera>,
    #[serde(default)]
    sphere: Vec<RawSphere>,
    #[serde(default, rename = "box")]
    boxes: Vec<RawBox>,
    slab2d: Option<RawSlab2d>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlab2d {
    rect: Option<RawRect>,
    #[serde(default)]
    ray: Vec<RawRay2d>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRect {
    min: Spanned<[f64; 2]>,
    max: Spanned<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRay2d {
    origin: Spanned<[f64; 2]>,
    dir: Spanned<[f64; 2]>,
    label: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    eye: Option<V3>,
    coi: Option<V3>,
    up: Option<V3>,
    fov_y: Option<Spanned<f64>>,
    distance: Option<Spanned<f64>>,
    resolution: Option<Spanned<[u32; 2]>>,
    aspect: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSphere {
    center: V3,
    radius: Spanned<f64>,
    color: Option<V3>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBox {
    min: V3,
    max: V3,
    color: Option<V3>,
}

/// Parse and check a scene.
pub(super) fn parse(source: SourceText) -> Result<Scene> {
    let raw: RawScene = match toml::from_str(&source.text) {
        Ok(raw) => raw,
        Err(e) => {
            let message = e.message().trim_end().to_string();
            return Err(Error::Input(source.message_at(e.span(), &message)));
        }
    };
    let mut c = Checker {
        source: &source,
        locations: HashMap::new(),
    };

    let background = c.color("background", raw.background, DEFAULT_BACKGROUND)?;
    let camera = c.camera(raw.camera.unwrap_or_else(RawCamera::empty))?;
    let mut spheres = Vec::with_capacity(raw.sphere.len());
    for (k, s) in raw.sphere.into_iter().enumerate() {
        let field = format!("sphere[{k}]");
        spheres.push(Sphere {
            center: c.point(&format!("{field}.center"), Some(s.center), [0.0; 3])?,
            radius: c.length(&format!("{field}.radius"), s.radius)?,
            color: c.color(&format!("{field}.color"), s.color, DEFAULT_COLOR)?,
        });
    }
    let mut boxes = Vec::with_capacity(raw.boxes.len());
    for (k, b) in raw.boxes.into_iter().enumerate() {
        let field = format!("box[{k}]");
        let min_span = b.min.span();
        let min = c.point(&format!("{field}.min"), Some(b.min), [0.0; 3])?;
        let max = c.point(&format!("{field}.max"), Some(b.max), [0.0; 3])?;
        for axis in 0..3 {
            if min[axis] > max[axis] {
                return Err(c.error(
                    Some(min_span),
                    &format!(
                        "{field}.min[{axis}] = {} is greater than {field}.max[{axis}] = {}: \
                         min must be ≤ max on every axis",
                        min[axis], max[axis]
                    ),
                ));
            }
        }
        let color = c.color(&format!("{field}.color"), b.color, DEFAULT_COLOR)?;
        boxes.push(AxisBox { min, max, color });
    }
    let slab2d = raw.slab2d.map(|t| c.slab2d(t)).transpose()?;
    let (shading, _) = c.take("shading", raw.shading, Shading::Flat);
    let locations = c.locations;
    Ok(Scene {
        source,
        background,
        camera,
        spheres,
        boxes,
        shading,
        slab2d,
        locations,
    })
}

impl RawCamera {
    fn empty() -> RawCamera {
        RawCamera {
            eye: None,
            coi: None,
            up: None,
            fov_y: None,
            distance: None,
            resolution: None,
            aspect: None,
        }
    }
}

/// Checks values one by one, remembering where each came from.
struct Checker<'a> {
    source: &'a SourceText,
    locations: HashMap<String, Range<usize>>,
}

impl Checker<'_> {
    fn error(&self, span: Option<Range<usize>>, message: &str) -> Error {
        Error::Input(self.source.message_at(span, message))
    }

    /// Record where `field` is and return its value, or the default if absent.
    fn take<T: Copy>(
        &mut self,
        field: &str,
        value: Option<Spanned<T>>,
        default: T,
    ) -> (T, Option<Range<usize>>) {
        match value {
            Some(v) => {
                self.locations.insert(field.to_string(), v.span());
                (*v.get_ref(), Some(v.span()))
            }
            None => (default, None),
        }
    }

    /// A position or direction: finite, `|x| ≤ MAX_COORDINATE` per component.
    fn point(&mut self, field: &str, value: Option<V3>, default: [f64; 3]) -> Result<DVec3> {
        let (v, span) = self.take(field, value, default);
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(self.error(
                    span,
                    &format!("{field}[{i}] must be a finite number, found {x}"),
                ));
            }
            if x.abs() > MAX_COORDINATE {
                return Err(self.error(
                    span,
                    &format!("{field}[{i}] = {x:e} is outside the accepted range |x| ≤ {MAX_COORDINATE:e}"),
                ));
            }
        }
        Ok(DVec3::from_array(v))
    }

    /// A linear RGB colour: finite, each channel ≥ 0 (values above 1 are allowed, HDR).
    fn color(&mut self, field: &str, value: Option<V3>, default: [f64; 3]) -> Result<DVec3> {
        let (v, span) = self.take(field, value, default);
        for (i, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x >= 0.0) {
                return Err(self.error(
                    span,
                    &format!("{field}[{i}] must be a finite colour value ≥ 0, found {x}"),
                ));
            }
        }
        Ok(DVec3::from_array(v))
    }

    /// A positive length in `[MIN_LENGTH, MAX_COORDINATE]`.
    fn length(&mut self, field: &str, value: Spanned<f64>) -> Result<f64> {
        let (x, span) = self.take(field, Some(value), 0.0);
        self.positive(field, x, span)
    }

    fn positive(&self, field: &str, x: f64, span: Option<Range<usize>>) -> Result<f64> {
        if !x.is_finite() {
            return Err(self.error(span, &format!("{field} must be a finite number, found {x}")));
        }
        if x <= 0.0 {
            return Err(self.error(span, &format!("{field} must be > 0, found {x}")));
        }
        if !(MIN_LENGTH..=MAX_COORDINATE).contains(&x) {
            return Err(self.error(
                span,
                &format!(
                    "{field} = {x:e} is outside the accepted range [{MIN_LENGTH:e}, {MAX_COORDINATE:e}]"
                ),
            ));
        }
        Ok(x)
    }

    /// A 2D point or direction: finite, within `MAX_COORDINATE`.
    fn point2(&mut self, field: &str, value: Spanned<[f64; 2]>) -> Result<[f64; 2]> {
        let span = value.span();
        let [x, y] = *value.get_ref();
        let v = self.point(field, Some(Spanned::new(span, [x, y, 0.0])), [0.0; 3])?;
        Ok([v.x, v.y])
    }

    fn slab2d(&mut self, raw: RawSlab2d) -> Result<Slab2dSpec> {
        let rect = match raw.rect {
            None => None,
            Some(r) => {
                let min_span = r.min.span();
                let min = self.point2("slab2d.rect.min", r.min)?;
                let max = self.point2("slab2d.rect.max", r.max)?;
                for axis in 0..2 {
                    if min[axis] > max[axis] {
                        return Err(self.error(
                            Some(min_span),
                            &format!(
                                "slab2d.rect.min[{axis}] = {} is greater than slab2d.rect.max[{axis}] = {}: \
                                 min must be ≤ max on both axes",
                                min[axis], max[axis]
                            ),
                        ));
                    }
                }
                Some(Rect2d { min, max })
            }
        };
        let mut rays = Vec::with_capacity(raw.ray.len());
        for (k, r) in raw.ray.into_iter().enumerate() {
            let field = format!("slab2d.ray[{k}]");
            let dir_span = r.dir.span();
            let origin = self.point2(&format!("{field}.origin"), r.origin)?;
            let dir = self.point2(&format!("{field}.dir"), r.dir)?;
            check_dir2(dir).map_err(|m| self.error(Some(dir_span), &format!("{field}.dir {m}")))?;
            let label = r.label.unwrap_or_else(|| format!("ray {k}"));
            rays.push(Ray2d { label, origin, dir });
        }
        Ok(Slab2dSpec { rect, rays })
    }

    fn camera(&mut self, raw: RawCamera) -> Result<CameraSpec> {
        let eye = self.point("camera.eye", raw.eye, DEFAULT_EYE)?;
        let coi = self.point("camera.coi", raw.coi, DEFAULT_COI)?;
        let up = self.point("camera.up", raw.up, DEFAULT_UP)?;

        let (fov_y, span) = self.take("camera.fov_y", raw.fov_y, DEFAULT_FOV_Y);
        let (lo, hi) = FOV_Y_RANGE;
        if !(fov_y.is_finite() && (lo..=hi).contains(&fov_y)) {
            return Err(self.error(
                span,
                &format!("camera.fov_y must be in [{lo}, {hi}] degrees, found {fov_y}"),
            ));
        }

        let (distance, span) = self.take("camera.distance", raw.distance, DEFAULT_DISTANCE);
        let distance = self.positive("camera.distance", distance, span)?;

        let (resolution, span) = self.take("camera.resolution", raw.resolution, DEFAULT_RESOLUTION);
        check_resolution(resolution).map_err(|m| self.error(span, &format!("camera.{m}")))?;

        let aspect = match raw.aspect {
            None => None,
            Some(a) => {
                let (a, span) = self.take("camera.aspect", Some(a), 1.0);
                let (lo, hi) = ASPECT_RANGE;
                if !(a.is_finite() && (lo..=hi).contains(&a)) {
                    return Err(self.error(
                        span,
                        &format!("camera.aspect must be a finite ratio in [{lo}, {hi}], found {a}"),
                    ));
                }
                Some(a)
            }
        };
        Ok(CameraSpec {
            eye,
            coi,
            up,
            fov_y,
            distance,
            resolution,
            aspect,
        })
    }
}

/// A 2D direction must have length at least [`MIN_LENGTH`] (a zero direction would make
/// the slab test divide 0 by 0; a tiny one would put every slab at `t = ±∞`).
pub fn check_dir2(dir: [f64; 2]) -> std::result::Result<(), String> {
    let len = dir[0].hypot(dir[1]);
    if len >= MIN_LENGTH {
        Ok(())
    } else {
        Err(format!(
            "must be a direction of length at least {MIN_LENGTH:e}, found [{}, {}]",
            dir[0], dir[1]
        ))
    }
}
