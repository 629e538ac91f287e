//! TOML → a spanned document → a checked [`Scene`], with every error at once.
//!
//! The `toml` crate parses the text into a document in which every key and value keeps
//! its byte span (`toml::de::DeTable`), recovering after a syntax error so that all of
//! them are found in one pass. The [`Checker`] then walks that document with the scene's
//! schema — which keys exist, which are required, how many numbers each array holds, what
//! range each value must lie in — and records every problem with its span and its field
//! path (`sphere[2].center[1]`) instead of stopping at the first. Walking the document by
//! hand rather than deriving serde structs is what makes the field path and the "found 4"
//! of a wrong array length possible: serde's fixed-size arrays silently ignore extra
//! elements and know nothing of the path.

use std::collections::HashMap;
use std::ops::Range;

use glam::{DMat4, DVec3};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::{
    ASPECT_RANGE, AxisBox, CameraSpec, FOV_Y_RANGE, Light, LightKind, MAX_COORDINATE,
    MAX_LABEL_CHARS, MAX_LIGHTS, MAX_SIDE, MIN_LENGTH, Material, PixelAt, Placed, Ray2d, Rect2d,
    Scene, Shading, Shape, Slab2dSpec, SourceText, Sphere, check_resolution,
};
use crate::error::{Error, Result};
use crate::frame::camera_frame;
use crate::shapes::Parts as ShapeParts;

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

/// Largest accepted colour channel: 1e6. Colours above 1 are legal (HDR), but a channel
/// must stay finite once it is rounded to the `f32` of the images (3.4e38), through any
/// shading factor (at most 1); 1e6 is far above any real radiance in these scenes and
/// far below the overflow.
pub const MAX_COLOR: f64 = 1e6;

/// At most this many errors are printed, the first ones in the file, as a compiler does;
/// the last line says how many there were in all.
pub const MAX_ERRORS_SHOWN: usize = 20;

/// At most this many errors are kept while checking — the first in the file; the rest
/// are only counted — so that a file of a million bad spheres costs no more memory to
/// reject than a good one.
const MAX_ERRORS_KEPT: usize = 1000;

/// A value of the document, with its span.
type Node<'i> = Spanned<DeValue<'i>>;

const TOP_KEYS: &[&str] = &[
    "background",
    "shading",
    "camera",
    "sphere",
    "box",
    "cylinder",
    "cone",
    "light",
    "slab2d",
];
const LIGHT_KEYS: &[&str] = &[
    "kind",
    "position",
    "direction",
    "color",
    "intensity",
    "on",
    "cut_off",
    "drop_off",
];
/// Least and greatest accepted index of refraction (`ior`): 1e-3 and 10. Every real
/// material lies between 1 and 4; the bounds keep `η²` and the refracted ray finite.
pub const MIN_IOR: f64 = 1e-3;
/// See [`MIN_IOR`].
pub const MAX_IOR: f64 = 10.0;

/// A colour field of an object table, as [`Checker::color`] reads it, in `f32`.
fn colour_of(
    c: &mut Checker<'_>,
    field: &str,
    t: &DeTable<'_>,
    key: &str,
    default: [f32; 3],
) -> [f32; 3] {
    let default = default.map(f64::from);
    c.color(&format!("{field}.{key}"), get(t, key), default)
        .as_vec3()
        .to_array()
}

/// Most intensity a light may have: [`MAX_COLOR`], for the same reason (its colour times
/// its intensity must stay finite through the shading's sums).
pub const MAX_INTENSITY: f64 = MAX_COLOR;
const CAMERA_KEYS: &[&str] = &[
    "eye",
    "coi",
    "up",
    "fov_y",
    "distance",
    "resolution",
    "aspect",
];
/// An object table's keys: its own, then the material's (every kind takes them all).
macro_rules! object_keys {
    ($name:ident: $($key:literal),*) => {
        const $name: &[&str] = &[
            $($key,)* "ambient", "specular", "emissive", "shininess", "reflect",
            "transparency", "ior",
        ];
    };
}
object_keys!(SPHERE_KEYS: "center", "radius", "color", "transform");
object_keys!(BOX_KEYS: "min", "max", "color", "transform");
object_keys!(CYLINDER_KEYS: "center", "radius", "height", "parts", "color", "transform");
object_keys!(CONE_KEYS: "center", "bottom_radius", "height", "parts", "color", "transform");
const TRANSFORM_KEYS: &[&str] = &["scale", "rotate", "translate", "matrix"];
const ROTATE_KEYS: &[&str] = &["axis", "angle"];
const SLAB2D_KEYS: &[&str] = &["rect", "ray"];
const RECT_KEYS: &[&str] = &["min", "max"];
const RAY2D_KEYS: &[&str] = &["origin", "dir", "label"];

/// Parse and check a scene held whole; on failure the error holds every problem found
/// (up to [`MAX_ERRORS_SHOWN`] of them printed).
pub(super) fn parse(source: SourceText) -> Result<Scene> {
    let checked = check(&source, [0; 4], false);
    let mut report = Report::default();
    let parts = report.take(checked);
    report.finish(source, parts)
}

/// A message rendered with its file, line and column (`error: scene.toml:7:10: …` and
/// the line), and the line and column it points at, by which messages are sorted.
#[derive(Clone, Debug)]
pub(super) struct Diagnostic {
    /// `(line, column)`; `(usize::MAX, 0)` for a message about no place in the file.
    pub(super) at: (usize, usize),
    /// The whole message.
    pub(super) text: String,
}

/// What checking one document (a whole scene, or the part of one that is not object
/// tables, or one object table) found.
pub(super) struct Checked {
    /// The values, unless the document had a syntax error.
    parts: Option<Parts>,
    errors: Vec<Diagnostic>,
    uncounted: usize,
    warnings: Vec<Diagnostic>,
    unshown_warnings: usize,
}

/// Check `source` as a TOML document. `base` is the index of its first `[[sphere]]` and
/// first `[[box]]` in the whole scene (for the field paths of messages, `sphere[k]`);
/// `objects_only` checks a document of object tables alone.
pub(super) fn check(source: &SourceText, base: [usize; 4], objects_only: bool) -> Checked {
    let mut c = Checker {
        source,
        errors: Vec::new(),
        uncounted: 0,
        locations: HashMap::new(),
        cutoff: usize::MAX,
        warnings: Vec::new(),
        unshown_warnings: 0,
        base,
    };
    let parts = {
        let (doc, syntax) = DeTable::parse_recoverable(&source.text);
        let parts = c.scene_after(doc.get_ref(), &syntax, objects_only);
        syntax.is_empty().then_some(parts)
    };
    let parts = parts.map(|mut p| {
        p.locations = std::mem::take(&mut c.locations);
        p
    });
    c.sort_errors();
    // Each message rendered with its line, by `render` (an error's or a warning's form).
    let diagnostics =
        |list: &[(Option<Range<usize>>, String)],
         render: &dyn Fn(Option<Range<usize>>, &str) -> String| {
            list.iter()
                .map(|(span, m)| Diagnostic {
                    at: span
                        .as_ref()
                        .map_or((usize::MAX, 0), |s| source.line_col(s.start)),
                    text: render(span.clone(), m),
                })
                .collect()
        };
    Checked {
        parts,
        errors: diagnostics(&c.errors, &|span, m| source.message_at(span, m)),
        uncounted: c.uncounted,
        warnings: diagnostics(&c.warnings, &|span, m| source.warning_at(span, m)),
        unshown_warnings: c.unshown_warnings,
    }
}

/// The errors and warnings of a scene, gathered from the documents it was checked as,
/// the first [`MAX_ERRORS_KEPT`] errors and [`MAX_WARNINGS_SHOWN`] warnings in the file
/// kept and the rest counted.
#[derive(Default)]
pub(super) struct Report {
    errors: Vec<Diagnostic>,
    uncounted: usize,
    warnings: Vec<Diagnostic>,
    unshown_warnings: usize,
}

impl Report {
    /// Take one document's messages; its values, if it had no syntax error.
    pub(super) fn take(&mut self, checked: Checked) -> Option<Parts> {
        self.errors.extend(checked.errors);
        self.uncounted += checked.uncounted;
        self.warnings.extend(checked.warnings);
        self.unshown_warnings += checked.unshown_warnings;
        self.trim();
        checked.parts
    }

    /// Take the messages of another part of the scene.
    pub(super) fn merge(&mut self, other: Report) {
        self.errors.extend(other.errors);
        self.uncounted += other.uncounted;
        self.warnings.extend(other.warnings);
        self.unshown_warnings += other.unshown_warnings;
        self.trim();
    }

    /// A warning found outside the checker (the object tables read line by line).
    pub(super) fn warn(&mut self, at: (usize, usize), text: impl FnOnce() -> String) {
        if self.warnings.len() >= MAX_WARNINGS_SHOWN && self.warnings.iter().all(|d| d.at < at) {
            // After every one kept: not shown, and not worth rendering.
            self.unshown_warnings += 1;
            return;
        }
        self.warnings.push(Diagnostic { at, text: text() });
        self.trim();
    }

    /// Whether any error was found.
    pub(super) fn failed(&self) -> bool {
        !self.errors.is_empty() || self.uncounted > 0
    }

    /// Keep the first in the file, sorting and cutting each time the list doubles.
    fn trim(&mut self) {
        if self.errors.len() >= 2 * MAX_ERRORS_KEPT {
            self.errors.sort_by_key(|d| d.at);
            self.uncounted += self.errors.len() - MAX_ERRORS_KEPT;
            self.errors.truncate(MAX_ERRORS_KEPT);
        }
        if self.warnings.len() > MAX_WARNINGS_SHOWN {
            self.warnings.sort_by_key(|d| d.at);
            self.unshown_warnings += self.warnings.len() - MAX_WARNINGS_SHOWN;
            self.warnings.truncate(MAX_WARNINGS_SHOWN);
        }
    }

    /// The scene of `parts` (`source` is kept for later messages), or every error found
    /// as one message, first in the file first.
    pub(super) fn finish(mut self, source: SourceText, parts: Option<Parts>) -> Result<Scene> {
        self.errors.sort_by_key(|d| d.at);
        self.warnings.sort_by_key(|d| d.at);
        let name = crate::text::printable(&source.name, 200);
        match parts {
            Some(parts) if !self.failed() => {
                let mut warnings: Vec<String> = self.warnings.into_iter().map(|d| d.text).collect();
                if self.unshown_warnings > 0 {
                    warnings.push(format!(
                        "warning: {name}: {} more colours above 1",
                        self.unshown_warnings
                    ));
                }
                let Parts {
                    background,
                    shading,
                    camera,
                    lights,
                    spheres,
                    boxes,
                    mut placed,
                    slab2d,
                    locations,
                    ..
                } = parts;
                // The cap on every path: a document read whole, or inline arrays of objects,
                // hold as many objects as tables a line at a time.
                let objects = spheres.len() + boxes.len() + placed.len();
                if objects > super::MAX_OBJECTS {
                    return Err(Error::Input(format!(
                        "error: {name}: {objects} objects; a scene may have at most {} spheres, boxes, cylinders and cones",
                        super::MAX_OBJECTS
                    )));
                }
                // Kinds in their order, each in file order (the sort is stable).
                placed.sort_by_key(|p| p.shape.rank());
                Ok(Scene {
                    source,
                    background,
                    camera,
                    spheres,
                    boxes,
                    placed,
                    shading,
                    lights,
                    depth: crate::shading::DEFAULT_DEPTH,
                    slab2d,
                    locations,
                    warnings,
                    iv_camera: None,
                })
            }
            _ => {
                let total = self.errors.len() + self.uncounted;
                let mut text: Vec<String> = self
                    .errors
                    .into_iter()
                    .take(MAX_ERRORS_SHOWN)
                    .map(|d| d.text)
                    .collect();
                if total > 1 {
                    let shown = if total > MAX_ERRORS_SHOWN {
                        format!("; the first {MAX_ERRORS_SHOWN} are shown")
                    } else {
                        String::new()
                    };
                    text.push(format!("error: {name} has {total} errors{shown}"));
                }
                Err(Error::Input(text.join("\n\n")))
            }
        }
    }
}

/// The checked pieces of a scene, before it takes ownership of its source.
pub(super) struct Parts {
    background: DVec3,
    shading: Shading,
    camera: CameraSpec,
    /// The lights that are on, in file order.
    pub(super) lights: Vec<Light>,
    /// The spheres, in file order.
    pub(super) spheres: Vec<Sphere>,
    /// The boxes, in file order.
    pub(super) boxes: Vec<AxisBox>,
    /// The placed objects, in file order (sorted by kind when the scene is made).
    pub(super) placed: Vec<Placed>,
    slab2d: Option<Slab2dSpec>,
    /// Where the single-valued fields are ([`Checker::locations`]).
    locations: HashMap<String, Range<usize>>,
    /// The document has a top-level `sphere`, `box`, `cylinder` or `cone` key, in any form.
    pub(super) has_objects: bool,
}

/// Walks the document, collecting errors and remembering where each value came from.
struct Checker<'s> {
    source: &'s SourceText,
    /// Errors found, with their spans, in the order found (at most [`MAX_ERRORS_KEPT`]).
    errors: Vec<(Option<Range<usize>>, String)>,
    /// Errors found beyond [`MAX_ERRORS_KEPT`].
    uncounted: usize,
    /// Errors at or after this byte offset are not reported: the first syntax error's
    /// (`usize::MAX` when there is none). The document recovered after a syntax error
    /// may lack values that are in the file, so only what comes before it is certain.
    cutoff: usize,
    /// Spans of the single-valued fields (`camera.up`, `background`), for later checks
    /// that point back into the file ([`Scene::error_at`]). Per-object fields are not
    /// kept: nothing after parsing refers to them, and a large scene would pay for it.
    locations: HashMap<String, Range<usize>>,
    /// Warnings (a colour above 1), fewer than twice [`MAX_WARNINGS_SHOWN`], the first in
    /// the file.
    warnings: Vec<(Option<Range<usize>>, String)>,
    /// Warnings beyond those.
    unshown_warnings: usize,
    /// The scene index of the document's first sphere, box, cylinder and cone (of its
    /// kind: their tables' indices in messages).
    base: [usize; 4],
}

/// At most this many warnings are printed; the rest are counted in one more line.
const MAX_WARNINGS_SHOWN: usize = 5;

impl Checker<'_> {
    fn warning(&mut self, span: Option<Range<usize>>, message: String) {
        self.warnings.push((span, message));
        // The first in the file are shown (the walk takes spheres before boxes): sort and
        // cut each time the list doubles; [`Report`] makes the last cut.
        if self.warnings.len() >= 2 * MAX_WARNINGS_SHOWN {
            self.warnings
                .sort_by_key(|(span, _)| span.as_ref().map_or(usize::MAX, |s| s.start));
            self.unshown_warnings += self.warnings.len() - MAX_WARNINGS_SHOWN;
            self.warnings.truncate(MAX_WARNINGS_SHOWN);
        }
    }

    fn error(&mut self, span: Option<Range<usize>>, message: String) {
        // After a syntax error, nothing at or past it, and no value of no text: the
        // parser's recovery puts an empty value (span `0..0`) where one did not parse
        // (`fov_y = = 3` gave "camera.fov_y must be in [0.001, 170], found 0" at 1:1).
        let recovered = |s: &Range<usize>| self.cutoff < usize::MAX && s.is_empty();
        if span
            .as_ref()
            .is_some_and(|s| s.start >= self.cutoff || recovered(s))
        {
            return;
        }
        self.errors.push((span, message));
        // Keep the first MAX_ERRORS_KEPT in the file (the walk is not in file order),
        // sorting and cutting each time the list doubles: amortised O(log n) an error.
        if self.errors.len() >= 2 * MAX_ERRORS_KEPT {
            self.sort_errors();
            self.uncounted += self.errors.len() - MAX_ERRORS_KEPT;
            self.errors.truncate(MAX_ERRORS_KEPT);
        }
    }

    /// First in the file first; stable, so errors at one place keep the order found.
    fn sort_errors(&mut self) {
        self.errors
            .sort_by_key(|(span, _)| span.as_ref().map_or(usize::MAX, |s| s.start));
    }

    /// The syntax errors, then the scene's own checks on the document (with the cutoff
    /// and the exceptions that a recovered document needs).
    fn scene_after(
        &mut self,
        doc: &DeTable<'_>,
        syntax: &[toml::de::Error],
        objects_only: bool,
    ) -> Parts {
        let mut first = usize::MAX;
        for e in syntax {
            let span = e.span();
            first = first.min(span.as_ref().map_or(0, |s| s.start));
            // The parser's messages are its own words, but may quote the input.
            let message = crate::text::printable(e.message().trim_end(), 200);
            self.error(span, message);
        }
        // From the start of the line of the first syntax error: a value on that line
        // may itself be the parser's recovery (`1_␑di9` read as an integer).
        if first != usize::MAX {
            let text = &self.source.text;
            let at = first.min(text.len());
            let line_start = text
                .get(..at)
                .and_then(|before| before.rfind('\n'))
                .map_or(0, |i| i + 1);
            first = line_start;
        }
        self.cutoff = first;
        if objects_only {
            self.known_keys("", doc, &["sphere", "box", "cylinder", "cone"]);
            let (spheres, boxes, placed) = self.objects(doc);
            return Parts {
                background: DVec3::from_array(DEFAULT_BACKGROUND),
                shading: Shading::Flat,
                camera: default_camera(),
                lights: Vec::new(),
                spheres,
                boxes,
                placed,
                slab2d: None,
                locations: HashMap::new(),
                has_objects: true,
            };
        }
        self.scene(doc)
    }

    /// Whether the document is the parser's recovery after a syntax error.
    fn recovered(&self) -> bool {
        self.cutoff != usize::MAX
    }

    /// The value as a table whose keys are all in `known`; unknown keys are errors (with
    /// a suggestion when one is close). `path` names the table (`""` for the top level).
    fn table<'a, 'i>(
        &mut self,
        path: &str,
        node: &'a Node<'i>,
        known: &[&str],
    ) -> Option<&'a DeTable<'i>> {
        let DeValue::Table(t) = node.get_ref() else {
            // An element of an array of tables is written [[name]], anything else [name].
            let header = if path.ends_with(']') {
                String::new()
            } else {
                format!(" ([{path}] or {{ … }})")
            };
            self.error(
                Some(node.span()),
                format!(
                    "{path} must be a table{header}, found {}",
                    a_type(node.get_ref())
                ),
            );
            return None;
        };
        self.known_keys(path, t, known);
        Some(t)
    }

    fn known_keys(&mut self, path: &str, t: &DeTable<'_>, known: &[&str]) {
        for (key, _) in t.iter() {
            let name = key.get_ref().as_ref();
            if known.contains(&name) {
                continue;
            }
            let within = match path {
                "" => String::new(),
                p if p.ends_with(']') => format!(" in {p}"),
                p => format!(" in [{p}]"),
            };
            let expected: Vec<String> = known.iter().map(|k| format!("`{k}`")).collect();
            let hint = suggestion(name, known)
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            self.error(
                Some(key.span()),
                format!(
                    "unknown field `{}`{within}, expected one of {}{hint}",
                    crate::text::printable(name, 60),
                    expected.join(", ")
                ),
            );
        }
    }

    /// Record where a single-valued field is, for [`Scene::error_at`].
    fn locate(&mut self, field: &str, node: &Node<'_>) {
        self.locations.insert(field.to_string(), node.span());
    }

    /// A number: a TOML integer or float.
    fn number(&mut self, path: &str, node: &Node<'_>) -> Option<f64> {
        match node.get_ref() {
            DeValue::Float(f) => match f.as_str().parse::<f64>() {
                Ok(x) if x.is_infinite() && !f.as_str().contains("inf") => {
                    self.error(
                        Some(node.span()),
                        format!(
                            "{path} = {} is too large for a 64-bit float",
                            crate::text::printable(f.as_str(), 40)
                        ),
                    );
                    None
                }
                Ok(x) => Some(x),
                Err(_) => {
                    self.error(Some(node.span()), format!("{path} is not a valid number"));
                    None
                }
            },
            DeValue::Integer(i) => match i128::from_str_radix(i.as_str(), i.radix()) {
                // Exact up to 2^53; any integer that rounds is far outside every range.
                Ok(n) => Some(n as f64),
                Err(_) => {
                    self.error(
                        Some(node.span()),
                        format!(
                            "{path} = {} is too large an integer",
                            crate::text::printable(&i.to_string(), 40)
                        ),
                    );
                    None
                }
            },
            other => {
                self.error(
                    Some(node.span()),
                    format!("{path} must be a number, found {}", a_type(other)),
                );
                None
            }
        }
    }

    /// The elements of an array of exactly `n` `what`s ("numbers", "whole numbers"); an
    /// error naming the path, the length wanted and the length found otherwise.
    fn array<'a, 'i>(
        &mut self,
        path: &str,
        node: &'a Node<'i>,
        n: usize,
        what: &str,
    ) -> Option<&'a [Node<'i>]> {
        let DeValue::Array(a) = node.get_ref() else {
            self.error(
                Some(node.span()),
                format!(
                    "{path} must be an array of {n} {what}, found {}",
                    a_type(node.get_ref())
                ),
            );
            return None;
        };
        if a.len() != n {
            self.error(
                Some(node.span()),
                format!("{path} must have {n} {what}, found {}", a.len()),
            );
            return None;
        }
        Some(a)
    }

    /// An array of exactly `N` numbers.
    fn numbers<const N: usize>(&mut self, path: &str, node: &Node<'_>) -> Option<[f64; N]> {
        let a = self.array(path, node, N, "numbers")?;
        let mut v = [0.0; N];
        let mut ok = true;
        for (i, e) in a.iter().enumerate() {
            match self.number(&format!("{path}[{i}]"), e) {
                Some(x) => v[i] = x,
                None => ok = false,
            }
        }
        ok.then_some(v)
    }

    /// A position or direction: three finite numbers, `|x| ≤ MAX_COORDINATE` each.
    fn point(&mut self, path: &str, node: &Node<'_>) -> Option<DVec3> {
        let v = self.numbers::<3>(path, node)?;
        self.coordinates(path, node, &v)
            .then(|| DVec3::from_array(v))
    }

    fn coordinates(&mut self, path: &str, node: &Node<'_>, v: &[f64]) -> bool {
        let mut ok = true;
        for (i, &x) in v.iter().enumerate() {
            let span = element_span(node, i);
            if !x.is_finite() {
                self.error(
                    span,
                    format!("{path}[{i}] must be a finite number, found {x}"),
                );
                ok = false;
            } else if x.abs() > MAX_COORDINATE {
                self.error(
                    span,
                    format!(
                        "{path}[{i}] = {x:e} is outside the accepted range |x| ≤ {MAX_COORDINATE:e}"
                    ),
                );
                ok = false;
            }
        }
        ok
    }

    /// A linear RGB colour: finite, each channel in `[0, MAX_COLOR]` (values above 1 are
    /// allowed, HDR).
    fn color(&mut self, path: &str, node: Option<&Node<'_>>, default: [f64; 3]) -> DVec3 {
        let Some(node) = node else {
            return DVec3::from_array(default);
        };
        let Some(v) = self.numbers::<3>(path, node) else {
            return DVec3::from_array(default);
        };
        for (i, &x) in v.iter().enumerate() {
            if !color_ok(x) {
                self.error(
                    element_span(node, i),
                    format!(
                        "{path}[{i}] must be a colour value in [0, {MAX_COLOR:e}], found {x:e}"
                    ),
                );
            }
        }
        if let Some(message) = color_warning(path, v) {
            self.warning(Some(node.span()), message);
        }
        DVec3::from_array(v)
    }

    /// A positive length in `[MIN_LENGTH, MAX_COORDINATE]`.
    fn length(&mut self, path: &str, node: &Node<'_>) -> Option<f64> {
        let x = self.number(path, node)?;
        let span = Some(node.span());
        if !x.is_finite() {
            self.error(span, format!("{path} must be a finite number, found {x}"));
            return None;
        }
        if x <= 0.0 {
            self.error(span, format!("{path} must be > 0, found {x}"));
            return None;
        }
        if !(MIN_LENGTH..=MAX_COORDINATE).contains(&x) {
            self.error(
                span,
                format!(
                    "{path} = {x:e} is outside the accepted range [{MIN_LENGTH:e}, {MAX_COORDINATE:e}]"
                ),
            );
            return None;
        }
        Some(x)
    }

    /// A required field of an object table: present, or an error at the table.
    fn required<'a, 'i>(
        &mut self,
        path: &str,
        table: &'a DeTable<'i>,
        at: &Node<'_>,
        key: &str,
        what: &str,
    ) -> Option<&'a Node<'i>> {
        let found = get(table, key);
        // After a syntax error the field may be in the file but lost by the recovery.
        if found.is_none() && !self.recovered() {
            self.error(
                Some(at.span()),
                format!("{path} is missing field `{key}` ({what})"),
            );
        }
        found
    }

    /// The elements of an array of tables (`[[sphere]]`), each checked against `known`.
    fn tables<'a, 'i>(
        &mut self,
        path: &str,
        node: Option<&'a Node<'i>>,
        known: &[&str],
        base: usize,
    ) -> Vec<(String, &'a Node<'i>, &'a DeTable<'i>)> {
        let Some(node) = node else {
            return Vec::new();
        };
        let DeValue::Array(a) = node.get_ref() else {
            self.error(
                Some(node.span()),
                format!(
                    "{path} must be an array of tables ([[{path}]]), found {}",
                    a_type(node.get_ref())
                ),
            );
            return Vec::new();
        };
        let mut out = Vec::with_capacity(a.len());
        for (k, e) in a.iter().enumerate() {
            let field = format!("{path}[{}]", base + k);
            if let Some(t) = self.table(&field, e, known) {
                out.push((field, e, t));
            }
        }
        out
    }

    fn scene(&mut self, doc: &DeTable<'_>) -> Parts {
        self.known_keys("", doc, TOP_KEYS);
        let background = match get(doc, "background") {
            Some(node) => {
                self.locate("background", node);
                self.color("background", Some(node), DEFAULT_BACKGROUND)
            }
            None => DVec3::from_array(DEFAULT_BACKGROUND),
        };
        let shading = get(doc, "shading").map_or(Shading::Flat, |node| {
            self.locate("shading", node);
            match node.get_ref() {
                DeValue::String(s) if s == "flat" => Shading::Flat,
                DeValue::String(s) if s == "facing" => Shading::Facing,
                DeValue::String(s) if s == "normal_z" => Shading::NormalZ,
                DeValue::String(s) if s == "phong" => Shading::Phong,
                DeValue::String(s) if s == "blinn_phong" => Shading::BlinnPhong,
                other => {
                    let found = match other {
                        DeValue::String(s) => format!("\"{}\"", crate::text::printable(s, 40)),
                        other => a_type(other),
                    };
                    self.error(
                        Some(node.span()),
                        format!("shading must be `flat`, `facing`, `normal_z`, `phong` or `blinn_phong`, found {found}"),
                    );
                    Shading::Flat
                }
            }
        });
        let camera = self.camera(get(doc, "camera"));
        let lights = self.lights(get(doc, "light"));

        let (spheres, boxes, placed) = self.objects(doc);
        let slab2d = get(doc, "slab2d").and_then(|node| self.slab2d(node));
        Parts {
            background,
            shading,
            camera,
            lights,
            spheres,
            boxes,
            placed,
            slab2d,
            locations: HashMap::new(),
            has_objects: ["sphere", "box", "cylinder", "cone"]
                .iter()
                .any(|kind| get(doc, kind).is_some()),
        }
    }

    /// The `[[sphere]]`, `[[box]]`, `[[cylinder]]` and `[[cone]]` tables of `doc`: plain
    /// spheres and boxes, and the placed objects (those with a `transform`, and every
    /// cylinder and cone).
    fn objects(&mut self, doc: &DeTable<'_>) -> (Vec<Sphere>, Vec<AxisBox>, Vec<Placed>) {
        let (mut spheres, mut placed) = (Vec::new(), Vec::new());
        for (field, node, t) in self.tables("sphere", get(doc, "sphere"), SPHERE_KEYS, self.base[0])
        {
            let center = self
                .required(&field, t, node, "center", "an array of 3 numbers")
                .and_then(|v| self.point(&format!("{field}.center"), v));
            let radius = self
                .required(&field, t, node, "radius", "a number in [1e-6, 1e6]")
                .and_then(|v| self.length(&format!("{field}.radius"), v));
            let color = self.color(&format!("{field}.color"), get(t, "color"), DEFAULT_COLOR);
            let material = self.material(&field, t);
            let transform = self.transform(&field, get(t, "transform"));
            if let (Some(center), Some(radius), Some(transform)) = (center, radius, transform) {
                match transform {
                    None => spheres.push(Sphere {
                        center,
                        radius,
                        color,
                        material,
                    }),
                    Some((m, at)) => {
                        let local = DMat4::from_translation(center)
                            * DMat4::from_scale(DVec3::splat(radius));
                        let look = (color, material);
                        self.place(&field, at, Shape::Sphere, m * local, look, &mut placed);
                    }
                }
            }
        }

        let mut boxes = Vec::new();
        for (field, node, t) in self.tables("box", get(doc, "box"), BOX_KEYS, self.base[1]) {
            let min_node = self.required(&field, t, node, "min", "an array of 3 numbers");
            let min = min_node.and_then(|v| self.point(&format!("{field}.min"), v));
            let max = self
                .required(&field, t, node, "max", "an array of 3 numbers")
                .and_then(|v| self.point(&format!("{field}.max"), v));
            let color = self.color(&format!("{field}.color"), get(t, "color"), DEFAULT_COLOR);
            let material = self.material(&field, t);
            let transform = self.transform(&field, get(t, "transform"));
            if let (Some(min), Some(max), Some(min_node), Some(transform)) =
                (min, max, min_node, transform)
                && self.ordered(&field, min_node, &min.to_array(), &max.to_array())
            {
                match transform {
                    None => boxes.push(AxisBox {
                        min,
                        max,
                        color,
                        material,
                    }),
                    Some((m, at)) => {
                        let local = DMat4::from_translation((min + max) * 0.5)
                            * DMat4::from_scale((max - min) * 0.5);
                        let look = (color, material);
                        self.place(&field, at, Shape::Cube, m * local, look, &mut placed);
                    }
                }
            }
        }

        // Cylinders and cones: Inventor's unit shapes, sized by their radius and height.
        for (kind, keys, radius_key, base) in [
            ("cylinder", CYLINDER_KEYS, "radius", self.base[2]),
            ("cone", CONE_KEYS, "bottom_radius", self.base[3]),
        ] {
            let cone = kind == "cone";
            for (field, node, t) in self.tables(kind, get(doc, kind), keys, base) {
                let center = match get(t, "center") {
                    Some(v) => self.point(&format!("{field}.center"), v),
                    None => Some(DVec3::ZERO),
                };
                let mut length = |key: &str, default: f64| match get(t, key) {
                    Some(v) => self.length(&format!("{field}.{key}"), v),
                    None => Some(default),
                };
                let (radius, height) = (length(radius_key, 1.0), length("height", 2.0));
                let parts = self.parts(&format!("{field}.parts"), get(t, "parts"), cone);
                let color = self.color(&format!("{field}.color"), get(t, "color"), DEFAULT_COLOR);
                let material = self.material(&field, t);
                let transform = self.transform(&field, get(t, "transform"));
                if let (Some(c), Some(r), Some(h), Some(parts), Some(transform)) =
                    (center, radius, height, parts, transform)
                {
                    let local =
                        DMat4::from_translation(c) * DMat4::from_scale(DVec3::new(r, 0.5 * h, r));
                    let (m, at) = transform.unwrap_or((DMat4::IDENTITY, None));
                    // At its transform, else its size, else the table itself.
                    let at = at
                        .or_else(|| get(t, radius_key).map(|n| n.span()))
                        .or_else(|| get(t, "height").map(|n| n.span()))
                        .or(Some(node.span()));
                    let shape = if cone {
                        Shape::Cone(parts)
                    } else {
                        Shape::Cylinder(parts)
                    };
                    self.place(&field, at, shape, m * local, (color, material), &mut placed);
                }
            }
        }
        (spheres, boxes, placed)
    }

    /// An object's `transform`: `None` when it has none, `Some(None)` after an error
    /// (reported), else the matrix and the span of the table.
    #[allow(clippy::type_complexity)]
    fn transform(
        &mut self,
        field: &str,
        node: Option<&Node<'_>>,
    ) -> Option<Option<(DMat4, Option<Range<usize>>)>> {
        let Some(node) = node else {
            return Some(None);
        };
        let path = format!("{field}.transform");
        let t = self.table(&path, node, TRANSFORM_KEYS)?;
        let span = Some(node.span());
        if let Some(m) = get(t, "matrix") {
            if let Some(other) = ["scale", "rotate", "translate"]
                .iter()
                .find(|k| get(t, k).is_some())
            {
                self.error(
                    span,
                    format!("{path} has both `matrix` and `{other}`: give the whole matrix, or the steps"),
                );
                return None;
            }
            let rows_path = format!("{path}.matrix");
            let rows = self.array(&rows_path, m, 4, "rows of 4 numbers")?;
            let mut r = [[0.0; 4]; 4];
            for (i, row) in rows.iter().enumerate() {
                let p = format!("{rows_path}[{i}]");
                r[i] = self.numbers::<4>(&p, row)?;
                if !self.coordinates(&p, row, &r[i]) {
                    return None;
                }
            }
            if r[3] != [0.0, 0.0, 0.0, 1.0] {
                self.error(
                    element_span(m, 3),
                    format!(
                        "{rows_path}[3] must be [0, 0, 0, 1] (an affine map), found [{}, {}, {}, {}]",
                        r[3][0], r[3][1], r[3][2], r[3][3]
                    ),
                );
                return None;
            }
            // Rows as written, for column vectors: p_world = M·p.
            let m = DMat4::from_cols_array_2d(&r).transpose();
            return Some(Some((m, span)));
        }
        let scale = match get(t, "scale") {
            Some(v) => {
                let p = format!("{path}.scale");
                let s = self.numbers::<3>(&p, v)?;
                if !self.coordinates(&p, v, &s) {
                    return None;
                }
                DVec3::from_array(s)
            }
            None => DVec3::ONE,
        };
        let rotate = match get(t, "rotate") {
            Some(v) => {
                let p = format!("{path}.rotate");
                let r = self.table(&p, v, ROTATE_KEYS)?;
                let axis_node = self.required(&p, r, v, "axis", "an array of 3 numbers")?;
                let axis = self.point(&format!("{p}.axis"), axis_node)?;
                let angle_node = self.required(&p, r, v, "angle", "degrees")?;
                let angle = self.number(&format!("{p}.angle"), angle_node)?;
                if !angle.is_finite() || angle.abs() > 1e6 {
                    self.error(
                        Some(angle_node.span()),
                        format!("{p}.angle must be a finite number of degrees, |angle| ≤ 1e6, found {angle}"),
                    );
                    return None;
                }
                if axis.length() < MIN_LENGTH {
                    self.error(
                        Some(axis_node.span()),
                        format!("{p}.axis must have length at least {MIN_LENGTH:e}, found {axis}"),
                    );
                    return None;
                }
                DMat4::from_axis_angle(axis.normalize(), angle.to_radians())
            }
            None => DMat4::IDENTITY,
        };
        let translate = match get(t, "translate") {
            Some(v) => self.point(&format!("{path}.translate"), v)?,
            None => DVec3::ZERO,
        };
        // Scale first, then rotate, then translate: p_world = T·R·S·p.
        let m = DMat4::from_translation(translate) * rotate * DMat4::from_scale(scale);
        Some(Some((m, span)))
    }

    /// A cylinder's `parts`: an array of `"sides"`, `"top"`, `"bottom"` or `"all"`; a
    /// cone's (`cone`) has no top.
    fn parts(&mut self, path: &str, node: Option<&Node<'_>>, cone: bool) -> Option<ShapeParts> {
        let all = ShapeParts {
            top: !cone,
            ..ShapeParts::ALL
        };
        let Some(node) = node else {
            return Some(all);
        };
        let names = if cone {
            "\"sides\", \"bottom\" or \"all\""
        } else {
            "\"sides\", \"top\", \"bottom\" or \"all\""
        };
        let DeValue::Array(a) = node.get_ref() else {
            self.error(
                Some(node.span()),
                format!(
                    "{path} must be an array of {names}, found {}",
                    a_type(node.get_ref())
                ),
            );
            return None;
        };
        let mut parts = ShapeParts {
            side: false,
            top: false,
            bottom: false,
        };
        for e in a {
            match e.get_ref() {
                DeValue::String(s) if s == "sides" => parts.side = true,
                DeValue::String(s) if s == "top" && !cone => parts.top = true,
                DeValue::String(s) if s == "bottom" => parts.bottom = true,
                DeValue::String(s) if s == "all" => parts = all,
                other => {
                    self.error(
                        Some(e.span()),
                        format!("{path} must hold {names}, found {}", a_type(other)),
                    );
                    return None;
                }
            }
        }
        if !(parts.side || parts.top || parts.bottom) {
            self.error(
                Some(node.span()),
                format!("{path} names no part: the object would be invisible; give at least one of {names}"),
            );
            return None;
        }
        Some(parts)
    }

    /// Check a placed object's matrix (conditioning, and its bound within
    /// [`MAX_COORDINATE`]) and keep it; an error at `at` (its transform) otherwise.
    fn place(
        &mut self,
        field: &str,
        at: Option<Range<usize>>,
        shape: Shape,
        matrix: DMat4,
        (color, material): (DVec3, Material),
        out: &mut Vec<Placed>,
    ) {
        if let Err(why) = crate::shapes::transform::check(&matrix) {
            self.error(at, format!("{field}: {why}"));
            return;
        }
        let h = crate::shapes::transform::half_extents(&matrix, shape.bound());
        let c = matrix.w_axis.truncate();
        if (c.abs() + h).max_element() > MAX_COORDINATE || h.min_element() < MIN_LENGTH {
            self.error(
                at,
                format!(
                    "{field} reaches {:e} from the origin with a half-extent of {:e}: it must lie within {MAX_COORDINATE:e} and be at least {MIN_LENGTH:e} across",
                    (c.abs() + h).max_element(),
                    h.min_element()
                ),
            );
            return;
        }
        out.push(Placed {
            shape,
            matrix,
            color,
            material,
        });
    }

    /// An object's material fields (`ambient`, `specular`, `emissive`, `shininess`),
    /// Inventor's defaults where left out.
    fn material(&mut self, field: &str, t: &DeTable<'_>) -> Material {
        let d = Material::default();
        let mut colour = |key: &str, default: [f32; 3]| {
            let default = default.map(f64::from);
            let c = self.color(&format!("{field}.{key}"), get(t, key), default);
            c.as_vec3().to_array()
        };
        let ambient = colour("ambient", d.ambient);
        let specular = colour("specular", d.specular);
        let emissive = colour("emissive", d.emissive);
        let shininess = match get(t, "shininess") {
            Some(node) => {
                let path = format!("{field}.shininess");
                match self.number(&path, node) {
                    Some(x) if (0.0..=1.0).contains(&x) => x as f32,
                    Some(x) => {
                        self.error(
                            Some(node.span()),
                            format!("{path} must be in [0, 1] (Inventor's shininess; the Phong exponent is 128 times it), found {x}"),
                        );
                        d.shininess
                    }
                    None => d.shininess,
                }
            }
            None => d.shininess,
        };
        let unit = |s: &mut Self, key: &str, default: f32, range: (f64, f64), what: &str| match get(
            t, key,
        ) {
            Some(node) => {
                let path = format!("{field}.{key}");
                match s.number(&path, node) {
                    Some(x) if x >= range.0 && x <= range.1 => x as f32,
                    Some(x) => {
                        s.error(
                            Some(node.span()),
                            format!("{path} must be {what}, found {x}"),
                        );
                        default
                    }
                    None => default,
                }
            }
            None => default,
        };
        let mut reflect = colour_of(self, field, t, "reflect", d.reflect);
        if reflect.iter().any(|&x| x > 1.0) {
            if let Some(node) = get(t, "reflect") {
                self.error(
                    Some(node.span()),
                    format!("{field}.reflect must be in [0, 1] on every channel (a reflectance), found {reflect:?}"),
                );
            }
            reflect = d.reflect;
        }
        let transparency = unit(
            self,
            "transparency",
            d.transparency,
            (0.0, 1.0),
            "in [0, 1]",
        );
        let ior = unit(
            self,
            "ior",
            d.ior,
            (MIN_IOR, MAX_IOR),
            "an index of refraction in [1e-3, 10]",
        );
        Material {
            ambient,
            specular,
            emissive,
            shininess,
            reflect,
            transparency,
            ior,
        }
    }

    /// The `[[light]]` tables: those that are on, in file order.
    fn lights(&mut self, node: Option<&Node<'_>>) -> Vec<Light> {
        let mut out = Vec::new();
        let tables = self.tables("light", node, LIGHT_KEYS, 0);
        for (field, node, t) in tables {
            let kind = match get(t, "kind").map(|k| (k, k.get_ref())) {
                Some((_, DeValue::String(s))) if s == "point" => "point",
                Some((_, DeValue::String(s))) if s == "directional" => "directional",
                Some((_, DeValue::String(s))) if s == "spot" => "spot",
                Some((k, other)) => {
                    let found = match other {
                        DeValue::String(s) => format!("\"{}\"", crate::text::printable(s, 40)),
                        other => a_type(other),
                    };
                    self.error(
                        Some(k.span()),
                        format!(
                            "{field}.kind must be `point`, `directional` or `spot`, found {found}"
                        ),
                    );
                    continue;
                }
                None => {
                    if !self.recovered() {
                        self.error(
                            Some(node.span()),
                            format!(
                                "{field} is missing field `kind` (`point`, `directional` or `spot`)"
                            ),
                        );
                    }
                    continue;
                }
            };
            let color = self.color(&format!("{field}.color"), get(t, "color"), [1.0; 3]);
            let intensity = match get(t, "intensity") {
                Some(n) => {
                    let path = format!("{field}.intensity");
                    match self.number(&path, n) {
                        Some(x) if (0.0..=MAX_INTENSITY).contains(&x) => Some(x),
                        Some(x) => {
                            self.error(
                                Some(n.span()),
                                format!("{path} must be in [0, {MAX_INTENSITY:e}], found {x}"),
                            );
                            None
                        }
                        None => None,
                    }
                }
                None => Some(1.0),
            };
            let on = match get(t, "on") {
                Some(n) => match n.get_ref() {
                    DeValue::Boolean(b) => Some(*b),
                    other => {
                        self.error(
                            Some(n.span()),
                            format!("{field}.on must be true or false, found {}", a_type(other)),
                        );
                        None
                    }
                },
                None => Some(true),
            };
            // Inventor's defaults: at (0, 0, 1), shining down −z.
            let position = match get(t, "position") {
                Some(n) if kind != "directional" => self.point(&format!("{field}.position"), n),
                Some(n) => {
                    self.error(Some(n.span()), format!("{field}.position: a directional light has no position (give `direction`)"));
                    None
                }
                None => Some(DVec3::new(0.0, 0.0, 1.0)),
            };
            let direction = match get(t, "direction") {
                Some(n) if kind != "point" => {
                    let path = format!("{field}.direction");
                    self.point(&path, n).and_then(|d| {
                        if d.length() < MIN_LENGTH {
                            self.error(
                                Some(n.span()),
                                format!("{path} = {d} has length {:e}: a direction must be at least {MIN_LENGTH:e} long", d.length()),
                            );
                            None
                        } else {
                            Some(d.normalize())
                        }
                    })
                }
                Some(n) => {
                    self.error(
                        Some(n.span()),
                        format!(
                            "{field}.direction: a point light shines every way (give `position`)"
                        ),
                    );
                    None
                }
                None => Some(DVec3::new(0.0, 0.0, -1.0)),
            };
            let angle =
                |s: &mut Self, key: &str, default: f64, ok: fn(f64) -> bool, what: &str| match get(
                    t, key,
                ) {
                    Some(n) if kind == "spot" => {
                        let path = format!("{field}.{key}");
                        match s.number(&path, n) {
                            Some(x) if ok(x) => Some(x),
                            Some(x) => {
                                s.error(
                                    Some(n.span()),
                                    format!("{path} must be {what}, found {x}"),
                                );
                                None
                            }
                            None => None,
                        }
                    }
                    Some(n) => {
                        s.error(
                            Some(n.span()),
                            format!("{field}.{key}: only a spot light has a `{key}`"),
                        );
                        None
                    }
                    None => Some(default),
                };
            let cut_off = angle(
                self,
                "cut_off",
                45.0,
                |x| x > 0.0 && x <= 90.0,
                "in (0, 90] degrees",
            );
            let drop_off = angle(
                self,
                "drop_off",
                0.0,
                |x| (0.0..=1.0).contains(&x),
                "in [0, 1]",
            );
            let (
                Some(intensity),
                Some(on),
                Some(location),
                Some(direction),
                Some(cut_off),
                Some(drop_off),
            ) = (intensity, on, position, direction, cut_off, drop_off)
            else {
                continue;
            };
            if !on {
                continue;
            }
            if out.len() == MAX_LIGHTS {
                // Counted as `.iv` counts them: the lights that are on.
                self.error(
                    Some(node.span()),
                    format!(
                        "{field} is light {} that is on; a scene may have at most {MAX_LIGHTS} (each lit pixel sends a shadow ray to every light)",
                        MAX_LIGHTS + 1
                    ),
                );
                break;
            }
            let kind = match kind {
                "point" => LightKind::Point { location },
                "directional" => LightKind::Directional { direction },
                _ => LightKind::Spot {
                    location,
                    direction,
                    cut_off: cut_off.to_radians(),
                    drop_off,
                },
            };
            out.push(Light {
                kind,
                color,
                intensity,
            });
        }
        out
    }

    /// `min ≤ max` on every axis of a box or rectangle.
    fn ordered(&mut self, field: &str, min_node: &Node<'_>, min: &[f64], max: &[f64]) -> bool {
        let mut ok = true;
        for axis in 0..min.len() {
            if min[axis] > max[axis] {
                self.error(
                    Some(min_node.span()),
                    format!(
                        "{field}.min[{axis}] = {} is greater than {field}.max[{axis}] = {}: \
                         min must be ≤ max on every axis",
                        min[axis], max[axis]
                    ),
                );
                ok = false;
            }
        }
        ok
    }

    fn slab2d(&mut self, node: &Node<'_>) -> Option<Slab2dSpec> {
        let t = self.table("slab2d", node, SLAB2D_KEYS)?;
        let mut ok = true;
        let rect = match get(t, "rect") {
            None => None,
            Some(r) => {
                let path = "slab2d.rect";
                let rt = self.table(path, r, RECT_KEYS);
                let parts = rt.map(|rt| {
                    (
                        self.required(path, rt, r, "min", "an array of 2 numbers"),
                        self.required(path, rt, r, "max", "an array of 2 numbers"),
                    )
                });
                let min = parts.and_then(|(m, _)| m).and_then(|m| {
                    self.locate("slab2d.rect.min", m);
                    self.point2("slab2d.rect.min", m).map(|v| (v, m))
                });
                let max = parts
                    .and_then(|(_, m)| m)
                    .and_then(|m| self.point2("slab2d.rect.max", m));
                match (min, max) {
                    (Some((min, min_node)), Some(max))
                        if self.ordered(path, min_node, &min, &max) =>
                    {
                        Some(Rect2d { min, max })
                    }
                    _ => {
                        ok = false;
                        None
                    }
                }
            }
        };
        let mut rays = Vec::new();
        for (field, node, rt) in self.tables("slab2d.ray", get(t, "ray"), RAY2D_KEYS, 0) {
            let origin = self
                .required(&field, rt, node, "origin", "an array of 2 numbers")
                .and_then(|v| self.point2(&format!("{field}.origin"), v));
            let dir_node = self.required(&field, rt, node, "dir", "an array of 2 numbers");
            let dir = dir_node.and_then(|v| {
                let dir = self.point2(&format!("{field}.dir"), v)?;
                match check_dir2(dir) {
                    Ok(()) => Some(dir),
                    Err(m) => {
                        self.error(Some(v.span()), format!("{field}.dir {m}"));
                        None
                    }
                }
            });
            let label = match get(rt, "label") {
                None => Some(format!("ray {}", rays.len())),
                Some(l) => self.label(&format!("{field}.label"), l),
            };
            match (origin, dir, label) {
                (Some(origin), Some(dir), Some(label)) => rays.push(Ray2d { label, origin, dir }),
                _ => ok = false,
            }
        }
        ok.then_some(Slab2dSpec { rect, rays })
    }

    /// A string drawn on a diagram: at most [`MAX_LABEL_CHARS`] characters, none of them
    /// control characters (which have no glyph and are not allowed in SVG text).
    fn label(&mut self, path: &str, node: &Node<'_>) -> Option<String> {
        let DeValue::String(s) = node.get_ref() else {
            self.error(
                Some(node.span()),
                format!("{path} must be a string, found {}", a_type(node.get_ref())),
            );
            return None;
        };
        let chars = s.chars().count();
        if chars > MAX_LABEL_CHARS {
            self.error(
                Some(node.span()),
                format!(
                    "{path} is {chars} characters long; a label is drawn on the diagram and \
                     may have at most {MAX_LABEL_CHARS}"
                ),
            );
            return None;
        }
        if let Some(c) = s.chars().find(|&c| !crate::text::drawable(c)) {
            self.error(
                Some(node.span()),
                format!(
                    "{path} contains the control character U+{:04X}; labels must be printable",
                    u32::from(c)
                ),
            );
            return None;
        }
        Some(s.to_string())
    }

    /// A 2D point or direction: two finite numbers within `MAX_COORDINATE`.
    fn point2(&mut self, path: &str, node: &Node<'_>) -> Option<[f64; 2]> {
        let v = self.numbers::<2>(path, node)?;
        self.coordinates(path, node, &v).then_some(v)
    }

    fn camera(&mut self, node: Option<&Node<'_>>) -> CameraSpec {
        let mut spec = default_camera();
        let Some(t) = node.and_then(|n| self.table("camera", n, CAMERA_KEYS)) else {
            self.frame(&spec, true);
            return spec;
        };
        let mut frame_ok = true;
        for (key, slot) in [
            ("eye", &mut spec.eye),
            ("coi", &mut spec.coi),
            ("up", &mut spec.up),
        ] {
            if let Some(v) = get(t, key) {
                let field = format!("camera.{key}");
                self.locate(&field, v);
                match self.point(&field, v) {
                    Some(p) => *slot = p,
                    None => frame_ok = false,
                }
            }
        }
        if let Some(v) = get(t, "fov_y") {
            self.locate("camera.fov_y", v);
            if let Some(fov_y) = self.number("camera.fov_y", v) {
                let (lo, hi) = FOV_Y_RANGE;
                if fov_y.is_finite() && (lo..=hi).contains(&fov_y) {
                    spec.fov_y = fov_y;
                } else {
                    self.error(
                        Some(v.span()),
                        format!("camera.fov_y must be in [{lo}, {hi}] degrees, found {fov_y}"),
                    );
                }
            }
        }
        if let Some(v) = get(t, "distance") {
            self.locate("camera.distance", v);
            if let Some(d) = self.length("camera.distance", v) {
                spec.distance = d;
            }
        }
        if let Some(v) = get(t, "resolution") {
            self.locate("camera.resolution", v);
            if let Some(r) = self.resolution(v) {
                spec.resolution = r;
            }
        }
        if let Some(v) = get(t, "aspect") {
            self.locate("camera.aspect", v);
            if let Some(a) = self.number("camera.aspect", v) {
                let (lo, hi) = ASPECT_RANGE;
                if a.is_finite() && (lo..=hi).contains(&a) {
                    spec.aspect = Some(a);
                } else {
                    self.error(
                        Some(v.span()),
                        format!("camera.aspect must be a finite ratio in [{lo}, {hi}], found {a}"),
                    );
                }
            }
        }
        self.frame(&spec, frame_ok);
        spec
    }

    /// The camera frame's own checks (`docs/camera.md`), made here so that a degenerate
    /// camera is reported with the file's other errors. Skipped when `eye`, `coi` or `up`
    /// was itself rejected: the frame of a default stand-in would be a false error.
    fn frame(&mut self, spec: &CameraSpec, inputs_ok: bool) {
        // After a syntax error the camera may miss a value that is in the file.
        if !inputs_ok || self.recovered() {
            return;
        }
        if let Err(e) = camera_frame(spec.eye, spec.coi, spec.up) {
            let field = e.field();
            let (span, message) = match self.locations.get(field) {
                Some(span) => (span.clone(), e.to_string()),
                // The field is a default: point at what the file did set that makes it
                // fail (an eye straight above the COI makes the default up parallel).
                None => {
                    let set = ["camera.eye", "camera.coi", "camera.up"]
                        .into_iter()
                        .find_map(|f| self.locations.get(f).cloned());
                    let Some(span) = set else {
                        // Cannot happen: the default camera has a frame.
                        self.error(None, e.to_string());
                        return;
                    };
                    (
                        span,
                        format!("{e} (`{field}` is not set in the scene: this is its default)"),
                    )
                }
            };
            self.error(Some(span), message);
        }
    }

    /// `camera.resolution`: two whole numbers of pixels within the limits.
    fn resolution(&mut self, node: &Node<'_>) -> Option<[u32; 2]> {
        let path = "camera.resolution";
        let a = self.array(path, node, 2, "whole numbers")?;
        let mut r = [0u32; 2];
        let mut ok = true;
        for (i, e) in a.iter().enumerate() {
            let side = match e.get_ref() {
                // Beyond i128, still "over the limit".
                DeValue::Integer(n) => {
                    Some(i128::from_str_radix(n.as_str(), n.radix()).unwrap_or(i128::MAX))
                }
                _ => None,
            };
            match side {
                Some(n) if n >= 0 && n <= i128::from(u32::MAX) => r[i] = n as u32,
                Some(n) if n > 0 => {
                    self.error(
                        Some(e.span()),
                        format!(
                            "{path}[{i}] = {} is over the limit of {MAX_SIDE} pixels",
                            crate::text::printable(
                                e.get_ref().as_integer().map_or("", |n| n.as_str()),
                                40
                            )
                        ),
                    );
                    ok = false;
                }
                Some(n) => {
                    self.error(
                        Some(e.span()),
                        format!("{path}[{i}] must be at least 1, found {n}"),
                    );
                    ok = false;
                }
                None => {
                    self.error(
                        Some(e.span()),
                        format!(
                            "{path}[{i}] must be a whole number of pixels, found {}",
                            a_type(e.get_ref())
                        ),
                    );
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
        match check_resolution(r) {
            Ok(()) => Some(r),
            Err(m) => {
                self.error(Some(node.span()), format!("camera.{m}"));
                None
            }
        }
    }
}

/// A coordinate the scene accepts: finite, `|x| ≤ MAX_COORDINATE`.
pub(super) fn coordinate_ok(x: f64) -> bool {
    x.is_finite() && x.abs() <= MAX_COORDINATE
}

/// A length the scene accepts (a radius): in `[MIN_LENGTH, MAX_COORDINATE]`.
pub(super) fn length_ok(x: f64) -> bool {
    (MIN_LENGTH..=MAX_COORDINATE).contains(&x)
}

/// A colour channel the scene accepts: in `[0, MAX_COLOR]`.
pub(super) fn color_ok(x: f64) -> bool {
    (0.0..=MAX_COLOR).contains(&x)
}

/// The warning for the accepted colour `v` at `path`, if it draws one: a value above 1
/// is legal (an HDR colour, clamped to 1 in render.png) but is more often a colour written
/// as 0–255, so it is warned, once per colour.
pub(super) fn color_warning(path: &str, v: [f64; 3]) -> Option<String> {
    if !v.iter().any(|&x| x > 1.0 && x <= MAX_COLOR) {
        return None;
    }
    let shown: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    // Whole numbers up to 255 with one of at least 8: an 8-bit colour nearly always has a
    // channel that large, an HDR colour is rarely written so.
    let eight_bit = v.iter().all(|&x| x == x.round() && x <= 255.0) && v.iter().any(|&x| x >= 8.0);
    let hint = if eight_bit {
        format!(
            "; it looks like 0–255: divided by 255 it is [{}]",
            v.map(|x| format!("{:.3}", x / 255.0)).join(", ")
        )
    } else {
        String::new()
    };
    Some(format!(
        "{path} = [{}] has a value above 1: colours are linear, 0 to 1 (above 1 is allowed, and render.png clamps it to 1){hint}",
        shown.join(", ")
    ))
}

/// The camera of a scene that sets none of its fields.
fn default_camera() -> CameraSpec {
    CameraSpec {
        eye: DVec3::from_array(DEFAULT_EYE),
        coi: DVec3::from_array(DEFAULT_COI),
        up: DVec3::from_array(DEFAULT_UP),
        fov_y: DEFAULT_FOV_Y,
        distance: DEFAULT_DISTANCE,
        resolution: DEFAULT_RESOLUTION,
        aspect: None,
        pixel_at: PixelAt::Center,
    }
}

/// The value of `key` in `table`.
fn get<'a, 'i>(table: &'a DeTable<'i>, key: &str) -> Option<&'a Node<'i>> {
    table
        .iter()
        .find(|(k, _)| k.get_ref().as_ref() == key)
        .map(|(_, v)| v)
}

/// The span of element `i` of an array value, or of the whole value.
fn element_span(node: &Node<'_>, i: usize) -> Option<Range<usize>> {
    match node.get_ref() {
        DeValue::Array(a) => a.get(i).map(|e| e.span()).or(Some(node.span())),
        _ => Some(node.span()),
    }
}

/// "a string", "an integer", … for messages; a string's value is shown (shortened).
fn a_type(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("the string \"{}\"", crate::text::printable(s, 40)),
        DeValue::Integer(_) => "an integer".into(),
        DeValue::Float(_) => "a float".into(),
        DeValue::Boolean(b) => format!("the boolean {b}"),
        DeValue::Datetime(_) => "a date-time".into(),
        DeValue::Array(_) => "an array".into(),
        DeValue::Table(_) => "a table".into(),
    }
}

fn suggestion<'k>(name: &str, known: &[&'k str]) -> Option<&'k str> {
    crate::suggest::closest(name, known)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_catch_the_usual_slips() {
        assert_eq!(suggestion("fov", CAMERA_KEYS), Some("fov_y"));
        assert_eq!(suggestion("spheres", TOP_KEYS), Some("sphere"));
        assert_eq!(suggestion("centre", SPHERE_KEYS), Some("center"));
        assert_eq!(suggestion("colour", SPHERE_KEYS), Some("color"));
        assert_eq!(suggestion("wibble", SPHERE_KEYS), None);
    }
}
