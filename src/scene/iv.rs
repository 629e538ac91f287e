//! Open Inventor 2 ASCII scenes, the course lab's `.iv` files, read into the same
//! validated [`Scene`] the TOML reader makes.
//!
//! The subset is the one *The Inventor Mentor* describes and the lab uses: nodes
//! `Name { field value … children … }`, `DEF name` and `USE name`, `Separator` (which
//! saves and restores the transform and the material around its children) and `Group`
//! (which does not), the transforms `Transform`, `Translation`, `Rotation`,
//! `RotationXYZ`, `Scale` and `MatrixTransform` (a later transform applies first to the
//! geometry after it), `Material` (its diffuse colour), `Sphere`, `Cube`, `Cylinder`,
//! `Cone` and `PerspectiveCamera`. Every other node type is skipped, as the lab says, and
//! named in a note.
//!
//! A sphere under translations, rotations and uniform scales stays a sphere (its centre
//! and radius are transformed), and a `Cube` under rotations by multiples of 90° an
//! axis-aligned box: the lecture's own objects. Under any other transform — a stretched
//! sphere, a turned cube — and always for a cylinder or a cone, the object is the unit
//! shape placed by the matrix ([`Placed`]), intersected in its own space
//! ([`crate::shapes::transform`]). A transform that flattens an object or the camera is
//! an error at its node.

use std::collections::HashMap;
use std::ops::Range;
use std::rc::Rc;

use glam::{DMat3, DMat4, DVec3};

use super::{
    AxisBox, CameraSpec, FOV_Y_RANGE, Light, LightKind, MAX_COORDINATE, MAX_LIGHTS, MIN_LENGTH,
    Material, PixelAt, Placed, Scene, Shading, Shape, SourceText, Sphere,
};
use crate::error::{Error, Result};
use crate::shapes::Parts;

/// The resolution of an `.iv` scene, which has none: square, as the lab's default aspect
/// of 1 is, until `--size` or `tracer rt` sets it.
pub const IV_RESOLUTION: [u32; 2] = [512, 512];

/// Nodes nest at most this deep (a hostile file cannot exhaust the stack).
const MAX_DEPTH: usize = 64;

/// At most this many nodes are visited, `USE`s expanded: 2²⁴ = 16 777 216, four for
/// each of [`MAX_OBJECTS`] objects (a `Separator` holding a `Translation`, a `Material`
/// and a `Sphere`). A file of nested `USE`s can describe 2⁶⁴ spheres in a few lines; a
/// visit costs about 60 ns, so the cap is about a second of walking.
pub const MAX_VISITS: usize = 1 << 24;

/// At most this many objects, as many as a TOML scene may have (its tables written out).
pub const MAX_OBJECTS: usize = super::MAX_OBJECTS;

/// The camera as the file gives it, for the camera stage's numbers and figure.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IvCamera {
    /// `position`.
    pub position: [f64; 3],
    /// `orientation`: axis and angle (radians).
    pub orientation: [f64; 4],
    /// `focalDistance`.
    pub focal_distance: f64,
    /// `heightAngle` (radians).
    pub height_angle: f64,
    /// `aspectRatio`, when the file gives it.
    pub aspect_ratio: Option<f64>,
    /// Whether this is the lab's default camera (the file has none).
    pub default: bool,
}

/// A token and where it is.
#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Open,
    Close,
    LBracket,
    RBracket,
    Comma,
    Word(String),
    Str,
}

struct Lexer<'a> {
    text: &'a str,
    at: usize,
}

impl Lexer<'_> {
    /// The next token and its span, `None` at the end.
    fn next(&mut self) -> Option<(Tok, Range<usize>)> {
        let bytes = self.text.as_bytes();
        loop {
            while self.at < bytes.len() && bytes[self.at].is_ascii_whitespace() {
                self.at += 1;
            }
            if self.at < bytes.len() && bytes[self.at] == b'#' {
                while self.at < bytes.len() && bytes[self.at] != b'\n' {
                    self.at += 1;
                }
                continue;
            }
            break;
        }
        let start = self.at;
        let b = *bytes.get(self.at)?;
        let single = match b {
            b'{' => Some(Tok::Open),
            b'}' => Some(Tok::Close),
            b'[' => Some(Tok::LBracket),
            b']' => Some(Tok::RBracket),
            b',' => Some(Tok::Comma),
            _ => None,
        };
        if let Some(t) = single {
            self.at += 1;
            return Some((t, start..self.at));
        }
        if b == b'"' {
            self.at += 1;
            while self.at < bytes.len() && bytes[self.at] != b'"' {
                self.at += if bytes[self.at] == b'\\' { 2 } else { 1 };
            }
            self.at = (self.at + 1).min(bytes.len());
            return Some((Tok::Str, start..self.at));
        }
        while self.at < bytes.len()
            && !bytes[self.at].is_ascii_whitespace()
            && !b"{}[],\"#".contains(&bytes[self.at])
        {
            self.at += 1;
        }
        // A multi-byte character is one word: advance to its end.
        while !self.text.is_char_boundary(self.at) {
            self.at += 1;
        }
        Some((
            Tok::Word(self.text[start..self.at].to_string()),
            start..self.at,
        ))
    }
}

/// A node of the file. Nodes are shared, never copied: a `DEF`'d node is the same
/// node wherever it is `USE`d, so a file's memory is its own size however it nests.
#[derive(Debug)]
enum Node {
    /// A node with its fields and children.
    Full {
        kind: String,
        span: Range<usize>,
        fields: Vec<Field>,
        children: Vec<Rc<Node>>,
    },
    /// `USE name`: the node that name stood for at that point of the file (a later
    /// `DEF` of the same name does not change it).
    Use {
        name: String,
        span: Range<usize>,
        target: Rc<Node>,
    },
}

/// The names `DEF`'d so far, and the node each stands for.
type Defs = HashMap<String, Rc<Node>>;

/// A field: its name and values (numbers or words), with spans.
#[derive(Clone, Debug)]
struct Field {
    name: String,
    span: Range<usize>,
    values: Vec<(String, Range<usize>)>,
}

/// The node types read (the rest are skipped).
const KNOWN: &[&str] = &[
    "Separator",
    "Group",
    "Transform",
    "Translation",
    "Rotation",
    "RotationXYZ",
    "Scale",
    "MatrixTransform",
    "Material",
    "Sphere",
    "Cube",
    "Cylinder",
    "Cone",
    "PerspectiveCamera",
    "PointLight",
    "DirectionalLight",
    "SpotLight",
];

/// The arity of a bit-mask field (`parts SIDES` or `parts (SIDES | TOP)`): one name, or
/// names joined by `|` in parentheses.
const MASK: usize = usize::MAX;

/// Most names a bit mask may hold (Inventor's masks have three or four).
const MASK_NAMES: usize = 8;

/// The fields each known node accepts, with their number of values (`0`: any).
fn fields_of(kind: &str) -> &'static [(&'static str, usize)] {
    match kind {
        // Separator's caching hints are accepted and mean nothing here.
        "Separator" => &[
            ("renderCaching", 1),
            ("boundingBoxCaching", 1),
            ("renderCulling", 1),
            ("pickCulling", 1),
        ],
        "Group" => &[],
        "Transform" => &[
            ("translation", 3),
            ("rotation", 4),
            ("scaleFactor", 3),
            ("scaleOrientation", 4),
            ("center", 3),
        ],
        "Translation" => &[("translation", 3)],
        "Rotation" => &[("rotation", 4)],
        "RotationXYZ" => &[("axis", 1), ("angle", 1)],
        "Scale" => &[("scaleFactor", 3)],
        "MatrixTransform" => &[("matrix", 16)],
        // The first value of each list is used (one material for what follows).
        "Material" => &[
            ("diffuseColor", 0),
            ("ambientColor", 0),
            ("specularColor", 0),
            ("emissiveColor", 0),
            ("shininess", 0),
            ("transparency", 0),
        ],
        "Sphere" => &[("radius", 1)],
        "Cube" => &[("width", 1), ("height", 1), ("depth", 1)],
        "Cylinder" => &[("radius", 1), ("height", 1), ("parts", MASK)],
        "Cone" => &[("bottomRadius", 1), ("height", 1), ("parts", MASK)],
        "PointLight" => &[("on", 1), ("intensity", 1), ("color", 3), ("location", 3)],
        "DirectionalLight" => &[("on", 1), ("intensity", 1), ("color", 3), ("direction", 3)],
        "SpotLight" => &[
            ("on", 1),
            ("intensity", 1),
            ("color", 3),
            ("location", 3),
            ("direction", 3),
            ("dropOffRate", 1),
            ("cutOffAngle", 1),
        ],
        "PerspectiveCamera" => &[
            ("position", 3),
            ("orientation", 4),
            ("heightAngle", 1),
            ("aspectRatio", 1),
            ("focalDistance", 1),
            ("nearDistance", 1),
            ("farDistance", 1),
            ("viewportMapping", 1),
        ],
        _ => &[],
    }
}

struct Parser<'a> {
    source: &'a SourceText,
    lexer: Lexer<'a>,
    peeked: Option<(Tok, Range<usize>)>,
    /// Skipped node types and how many of each, in the order first met.
    skipped: Vec<(String, usize)>,
    /// Where each skipped type is in `skipped`.
    skipped_index: HashMap<String, usize>,
    /// Names `DEF`'d inside skipped nodes, with the skipped node's type.
    skipped_defs: HashMap<String, String>,
}

impl Parser<'_> {
    fn fail<T>(&self, span: Range<usize>, message: impl Into<String>) -> Result<T> {
        // Words of the file are quoted in messages: their control characters shown.
        let message = super::printable(&message.into(), 400);
        Err(Error::Input(self.source.message_at(Some(span), &message)))
    }

    fn peek(&mut self) -> Option<&(Tok, Range<usize>)> {
        if self.peeked.is_none() {
            self.peeked = self.lexer.next();
        }
        self.peeked.as_ref()
    }

    fn bump(&mut self) -> Option<(Tok, Range<usize>)> {
        self.peek();
        self.peeked.take()
    }

    fn end(&self) -> Range<usize> {
        let n = self.source.text.len();
        n..n
    }

    /// The nodes up to a `}` (inside a node) or the end of the file (at the top).
    fn nodes(&mut self, depth: usize, defs: &mut Defs) -> Result<Vec<Rc<Node>>> {
        let mut out = Vec::new();
        while let Some((tok, span)) = self.peek().cloned() {
            match tok {
                Tok::Close if depth > 0 => break,
                Tok::Word(w) => {
                    self.bump();
                    out.push(self.node(w, span, depth, defs)?);
                }
                _ => return self.fail(span, "expected a node (a name followed by { … })"),
            }
        }
        Ok(out)
    }

    /// One node whose first word `w` (at `span`) has been read.
    fn node(
        &mut self,
        w: String,
        span: Range<usize>,
        depth: usize,
        defs: &mut Defs,
    ) -> Result<Rc<Node>> {
        if depth >= MAX_DEPTH {
            return self.fail(span, format!("nodes nest deeper than {MAX_DEPTH}"));
        }
        if w == "USE" {
            return match self.bump() {
                Some((Tok::Word(name), s)) => match defs.get(&name) {
                    Some(target) => Ok(Rc::new(Node::Use {
                        name,
                        span: s,
                        target: Rc::clone(target),
                    })),
                    None => {
                        let inside = self.skipped_defs.get(&name).map_or(String::new(), |k| {
                            format!(" (the DEF {name} inside the skipped {k} does not count)")
                        });
                        self.fail(
                            s,
                            format!("USE {name}: no node was DEF'd as {name} before{inside}"),
                        )
                    }
                },
                _ => self.fail(span, "USE needs a name"),
            };
        }
        if w == "DEF" {
            let Some((Tok::Word(name), _)) = self.bump() else {
                return self.fail(span, "DEF needs a name and a node");
            };
            let Some((Tok::Word(kind), kspan)) = self.bump() else {
                return self.fail(span, format!("DEF {name} needs a node after it"));
            };
            // A name names a node: `DEF A DEF B …` (which would recurse once a name) and
            // `DEF A USE B` are not Inventor.
            if kind == "DEF" || kind == "USE" {
                return self.fail(
                    kspan,
                    format!("DEF {name} needs a node type after it, found {kind}"),
                );
            }
            let node = self.node(kind, kspan, depth, defs)?;
            defs.insert(name, Rc::clone(&node));
            return Ok(node);
        }
        let Some((Tok::Open, _)) = self.bump() else {
            return self.fail(span, format!("expected {{ after the node type {w}"));
        };
        if !KNOWN.contains(&w.as_str()) {
            self.skip_body(span.clone(), &w)?;
            match self.skipped_index.get(&w) {
                Some(&k) => self.skipped[k].1 += 1,
                None => {
                    self.skipped_index.insert(w.clone(), self.skipped.len());
                    self.skipped.push((w.clone(), 1));
                }
            }
            return Ok(Rc::new(Node::Full {
                kind: format!("skipped {w}"),
                span,
                fields: Vec::new(),
                children: Vec::new(),
            }));
        }
        let accepted = fields_of(&w);
        let group = w == "Separator" || w == "Group";
        let (mut fields, mut children) = (Vec::new(), Vec::new());
        loop {
            let Some((tok, s)) = self.bump() else {
                return self.fail(span, format!("{w} is not closed: a }} is missing"));
            };
            match tok {
                Tok::Close => break,
                Tok::Word(name) => {
                    let is_node = matches!(self.peek(), Some((Tok::Open, _)))
                        || name == "DEF"
                        || name == "USE";
                    if is_node {
                        if !group {
                            return self.fail(s, format!("{w} has no child nodes; {name} is one"));
                        }
                        children.push(self.node(name, s, depth + 1, defs)?);
                        continue;
                    }
                    let Some(&(_, arity)) = accepted.iter().find(|(f, _)| *f == name) else {
                        let list: Vec<&str> = accepted.iter().map(|(f, _)| *f).collect();
                        return self.fail(
                            s,
                            if list.is_empty() {
                                format!("{w} has no field {name}")
                            } else {
                                format!(
                                    "{w} has no field {name}; its fields are {}",
                                    list.join(", ")
                                )
                            },
                        );
                    };
                    let values = self.values(arity, &s, &name)?;
                    fields.push(Field {
                        name,
                        span: s,
                        values,
                    });
                }
                _ => return self.fail(s, format!("expected a field or a node inside {w}")),
            }
        }
        // What a walk reads of the fields, and nothing more: the last of each name (as
        // Inventor takes it), and only the values used — so that a node USEd a million
        // times costs its few numbers each time, not its whole text (a 1.8 MB node of
        // repeated fields, rescanned on every visit, took over 240 s).
        let mut kept: Vec<Field> = Vec::new();
        for mut f in fields.into_iter().rev() {
            if kept.iter().any(|k| k.name == f.name) {
                continue;
            }
            let used = match accepted.iter().find(|(n, _)| *n == f.name) {
                // A list's first colour is the one used (and its length is checked).
                Some((_, 0)) => 3,
                Some((_, MASK)) => MASK_NAMES,
                Some(&(_, arity)) => arity,
                None => 0,
            };
            f.values.truncate(used);
            kept.push(f);
        }
        kept.reverse();
        Ok(Rc::new(Node::Full {
            kind: w,
            span,
            fields: kept,
            children,
        }))
    }

    /// A field's values: `arity` words, or (`arity` 0) one value group or a bracketed
    /// list of them.
    fn values(
        &mut self,
        arity: usize,
        span: &Range<usize>,
        name: &str,
    ) -> Result<Vec<(String, Range<usize>)>> {
        let mut out = Vec::new();
        let word = |p: &mut Self| -> Result<(String, Range<usize>)> {
            match p.bump() {
                Some((Tok::Word(w), s)) => Ok((w, s)),
                Some((_, s)) => p.fail(s, format!("{name}: expected a value")),
                None => p.fail(
                    p.end(),
                    format!("{name}: expected a value, found the end of the file"),
                ),
            }
        };
        if arity == MASK {
            // `ALL`, or `(SIDES | TOP)`: words up to the one that closes the parenthesis.
            let first = word(self)?;
            let open = first.0.starts_with('(');
            let mut closed = !open || first.0.ends_with(')');
            out.push(first);
            while !closed {
                let w = word(self)?;
                closed = w.0.ends_with(')');
                if out.len() >= MASK_NAMES {
                    return self.fail(w.1, format!("{name}: more than {MASK_NAMES} names"));
                }
                out.push(w);
            }
            return Ok(out);
        }
        if arity > 0 {
            for _ in 0..arity {
                out.push(word(self)?);
            }
            return Ok(out);
        }
        if matches!(self.peek(), Some((Tok::LBracket, _))) {
            self.bump();
            loop {
                match self.peek().cloned() {
                    Some((Tok::RBracket, _)) => {
                        self.bump();
                        break;
                    }
                    Some((Tok::Comma, _)) => {
                        self.bump();
                    }
                    // Only the first value group is used (one colour); the rest of a
                    // list is read and not kept, so a long list costs no memory.
                    Some((Tok::Word(_), _)) => {
                        let v = word(self)?;
                        if out.len() < 3 {
                            out.push(v);
                        }
                    }
                    Some((_, s)) => return self.fail(s, format!("{name}: expected a value or ]")),
                    None => return self.fail(span.clone(), format!("{name}: the [ is not closed")),
                }
            }
        } else {
            // One value group: as many numbers as follow.
            while let Some((Tok::Word(w), _)) = self.peek() {
                if w.parse::<f64>().is_err() {
                    break;
                }
                out.push(word(self)?);
            }
        }
        Ok(out)
    }

    /// Skip a node's body to its matching `}` (the `{` has been read), noting the names
    /// `DEF`'d inside it (for the message of a later `USE` of one).
    fn skip_body(&mut self, span: Range<usize>, kind: &str) -> Result<()> {
        let mut open = 1usize;
        let mut after_def = false;
        while open > 0 {
            match self.bump() {
                Some((Tok::Open, _)) => open += 1,
                Some((Tok::Close, _)) => open -= 1,
                Some((Tok::Word(w), _)) => {
                    if after_def {
                        self.skipped_defs.insert(w.clone(), kind.to_string());
                    }
                    after_def = w == "DEF";
                    continue;
                }
                Some(_) => {}
                None => return self.fail(span, "this node is not closed: a } is missing"),
            }
            after_def = false;
        }
        Ok(())
    }
}

/// The traversal state a `Separator` saves and restores.
#[derive(Clone, Copy)]
struct State {
    matrix: DMat4,
    diffuse: DVec3,
    material: Material,
}

struct Walk<'a> {
    source: &'a SourceText,

    spheres: Vec<Sphere>,
    boxes: Vec<AxisBox>,
    placed: Vec<Placed>,
    lights: Vec<Light>,
    camera: Option<(IvCamera, DMat4, Range<usize>)>,
    visits: usize,
}

impl Walk<'_> {
    fn fail<T>(&self, span: &Range<usize>, message: impl Into<String>) -> Result<T> {
        let message = super::printable(&message.into(), 400);
        Err(Error::Input(
            self.source.message_at(Some(span.clone()), &message),
        ))
    }

    fn walk(&mut self, nodes: &[Rc<Node>], state: &mut State, depth: usize) -> Result<()> {
        for node in nodes {
            self.visits += 1;
            if self.visits > MAX_VISITS {
                let span = match &**node {
                    Node::Full { span, .. } | Node::Use { span, .. } => span,
                };
                return self.fail(
                    span,
                    format!("the file expands to more than {MAX_VISITS} nodes (USE inside USE)"),
                );
            }
            match &**node {
                Node::Use { name, span, target } => {
                    if depth >= MAX_DEPTH {
                        return self
                            .fail(span, format!("USE {name} nests deeper than {MAX_DEPTH}"));
                    }
                    self.walk(std::slice::from_ref(target), state, depth + 1)?;
                }
                Node::Full {
                    kind,
                    span,
                    fields,
                    children,
                } => self.full(kind, span, fields, children, state, depth)?,
            }
        }
        Ok(())
    }

    /// The numbers of field `name`, or `default`.
    fn numbers<const N: usize>(
        &self,
        fields: &[Field],
        name: &str,
        default: [f64; N],
    ) -> Result<[f64; N]> {
        let Some(f) = fields.iter().rev().find(|f| f.name == name) else {
            return Ok(default);
        };
        let mut out = default;
        for (k, (w, s)) in f.values.iter().take(N).enumerate() {
            match w.parse::<f64>() {
                Ok(x) if x.is_finite() && x.abs() <= MAX_COORDINATE => out[k] = x,
                Ok(x) => {
                    return self.fail(
                        s,
                        format!("{name} must be finite, with |x| ≤ {MAX_COORDINATE:e}, found {x}"),
                    );
                }
                Err(_) => return self.fail(s, format!("{name} must be a number, found {w:?}")),
            }
        }
        Ok(out)
    }

    /// A colour field (its first three numbers, each in `[0, MAX_COLOR]`), if given.
    fn colour(&self, fields: &[Field], name: &str) -> Result<Option<DVec3>> {
        let Some(f) = fields.iter().rev().find(|f| f.name == name) else {
            return Ok(None);
        };
        if f.values.len() < 3 {
            return self.fail(&f.span, format!("{name} needs three numbers, r g b"));
        }
        let mut c = [0.0; 3];
        for (k, (w, s)) in f.values.iter().take(3).enumerate() {
            match w.parse::<f64>() {
                Ok(x) if x.is_finite() && (0.0..=super::MAX_COLOR).contains(&x) => c[k] = x,
                _ => {
                    return self.fail(
                        s,
                        format!(
                            "{name} must be a colour value in [0, {:e}], found {w}",
                            super::MAX_COLOR
                        ),
                    );
                }
            }
        }
        Ok(Some(DVec3::from_array(c)))
    }

    /// A light node, placed by the current transform: kept if it is `on`.
    fn light(
        &mut self,
        kind: &str,
        span: &Range<usize>,
        fields: &[Field],
        m: &DMat4,
    ) -> Result<()> {
        let on = match fields.iter().rev().find(|f| f.name == "on") {
            None => true,
            Some(f) => match f.values[0].0.as_str() {
                "TRUE" | "1" => true,
                "FALSE" | "0" => false,
                w => {
                    return self.fail(
                        &f.values[0].1,
                        format!("on must be TRUE or FALSE, found {w}"),
                    );
                }
            },
        };
        let [intensity] = self.numbers(fields, "intensity", [1.0])?;
        if !(0.0..=super::MAX_COLOR).contains(&intensity) {
            let at = Self::field_span(fields, "intensity").unwrap_or(span.clone());
            return self.fail(
                &at,
                format!(
                    "intensity must be in [0, {:e}], found {intensity}",
                    super::MAX_COLOR
                ),
            );
        }
        let color = self.colour(fields, "color")?.unwrap_or(DVec3::ONE);
        let location = m.transform_point3(DVec3::from_array(self.numbers(
            fields,
            "location",
            [0.0, 0.0, 1.0],
        )?));
        // Not finite: transforms that each pass overflow together.
        if !location.is_finite() {
            return self.fail(
                span,
                format!("this {kind}'s transform overflows: it would be placed at {location}"),
            );
        }
        if location.abs().max_element() > MAX_COORDINATE {
            return self.fail(
                span,
                format!("this {kind} is placed at {location}, beyond {MAX_COORDINATE:e}"),
            );
        }
        let d = DVec3::from_array(self.numbers(fields, "direction", [0.0, 0.0, -1.0])?);
        let direction = m.transform_vector3(d);
        if !direction.is_finite() {
            return self.fail(
                span,
                format!("this {kind}'s transform overflows: its direction {d} becomes {direction}"),
            );
        }
        if kind != "PointLight" && direction.length() < MIN_LENGTH {
            let at = Self::field_span(fields, "direction").unwrap_or(span.clone());
            return self.fail(&at, format!("this {kind}'s direction {d} (after its transform {direction}) has no length: a light's direction must be at least {MIN_LENGTH:e} long"));
        }
        let kind = match kind {
            "PointLight" => LightKind::Point { location },
            "DirectionalLight" => LightKind::Directional {
                direction: direction.normalize(),
            },
            _ => {
                let [cut_off] =
                    self.numbers(fields, "cutOffAngle", [std::f64::consts::FRAC_PI_4])?;
                if !(cut_off > 0.0 && cut_off <= std::f64::consts::FRAC_PI_2) {
                    let at = Self::field_span(fields, "cutOffAngle").unwrap_or(span.clone());
                    return self.fail(
                        &at,
                        format!("cutOffAngle must be in (0, π/2] radians, found {cut_off}"),
                    );
                }
                let [drop_off] = self.numbers(fields, "dropOffRate", [0.0])?;
                if !(0.0..=1.0).contains(&drop_off) {
                    let at = Self::field_span(fields, "dropOffRate").unwrap_or(span.clone());
                    return self.fail(
                        &at,
                        format!("dropOffRate must be in [0, 1], found {drop_off}"),
                    );
                }
                LightKind::Spot {
                    location,
                    direction: direction.normalize(),
                    cut_off,
                    drop_off,
                }
            }
        };
        if !on {
            return Ok(());
        }
        if self.lights.len() >= MAX_LIGHTS {
            return self.fail(span, format!("more than {MAX_LIGHTS} lights (each lit pixel sends a shadow ray to every light)"));
        }
        self.lights.push(Light {
            kind,
            color,
            intensity,
        });
        Ok(())
    }

    fn field_span(fields: &[Field], name: &str) -> Option<Range<usize>> {
        fields
            .iter()
            .rev()
            .find(|f| f.name == name)
            .map(|f| f.span.clone())
    }

    /// `axis angle` as a rotation matrix; a zero axis with a non-zero angle is an error.
    fn rotation(&self, r: [f64; 4], span: Option<Range<usize>>) -> Result<DMat4> {
        let axis = DVec3::new(r[0], r[1], r[2]);
        if r[3] == 0.0 {
            return Ok(DMat4::IDENTITY);
        }
        if axis.length() < 1e-12 {
            return self.fail(
                &span.unwrap_or(0..0),
                "a rotation's axis must not be (0, 0, 0)",
            );
        }
        Ok(DMat4::from_axis_angle(axis.normalize(), r[3]))
    }

    fn full(
        &mut self,
        kind: &str,
        span: &Range<usize>,
        fields: &[Field],
        children: &[Rc<Node>],
        state: &mut State,
        depth: usize,
    ) -> Result<()> {
        match kind {
            "Separator" => {
                let mut inner = *state;
                self.walk(children, &mut inner, depth + 1)?;
            }
            "Group" => self.walk(children, state, depth + 1)?,
            "Transform" => {
                let t = self.numbers(fields, "translation", [0.0; 3])?;
                let r = self.numbers(fields, "rotation", [0.0, 0.0, 1.0, 0.0])?;
                let s = self.numbers(fields, "scaleFactor", [1.0; 3])?;
                let so = self.numbers(fields, "scaleOrientation", [0.0, 0.0, 1.0, 0.0])?;
                let c = self.numbers(fields, "center", [0.0; 3])?;
                let (tv, cv) = (DVec3::from_array(t), DVec3::from_array(c));
                let rm = self.rotation(r, Self::field_span(fields, "rotation"))?;
                let som = self.rotation(so, Self::field_span(fields, "scaleOrientation"))?;
                // T·C·R·SR·S·SR⁻¹·C⁻¹, Inventor's order.
                let m = DMat4::from_translation(tv)
                    * DMat4::from_translation(cv)
                    * rm
                    * som
                    * DMat4::from_scale(DVec3::from_array(s))
                    * som.inverse()
                    * DMat4::from_translation(-cv);
                state.matrix *= m;
            }
            "Translation" => {
                let t = self.numbers(fields, "translation", [0.0; 3])?;
                state.matrix *= DMat4::from_translation(DVec3::from_array(t));
            }
            "Rotation" => {
                let r = self.numbers(fields, "rotation", [0.0, 0.0, 1.0, 0.0])?;
                state.matrix *= self.rotation(r, Self::field_span(fields, "rotation"))?;
            }
            "RotationXYZ" => {
                let axis = fields.iter().rev().find(|f| f.name == "axis");
                let a = match axis.map(|f| f.values[0].0.as_str()) {
                    None | Some("X") => DVec3::X,
                    Some("Y") => DVec3::Y,
                    Some("Z") => DVec3::Z,
                    Some(other) => {
                        let f = axis.expect("found above");
                        return self.fail(
                            &f.values[0].1,
                            format!("RotationXYZ axis must be X, Y or Z, found {other}"),
                        );
                    }
                };
                let [angle] = self.numbers(fields, "angle", [0.0])?;
                state.matrix *= DMat4::from_axis_angle(a, angle);
            }
            "Scale" => {
                let s = self.numbers(fields, "scaleFactor", [1.0; 3])?;
                state.matrix *= DMat4::from_scale(DVec3::from_array(s));
            }
            "MatrixTransform" => {
                // Inventor writes the matrix by rows for row vectors (p' = p·M, the
                // translation in the last row): read as columns it is M's transpose,
                // the matrix for column vectors.
                let m = self.numbers(fields, "matrix", DMat4::IDENTITY.to_cols_array())?;
                state.matrix *= DMat4::from_cols_array(&m);
            }
            "Material" => {
                for (name, slot) in [
                    ("ambientColor", &mut state.material.ambient),
                    ("specularColor", &mut state.material.specular),
                    ("emissiveColor", &mut state.material.emissive),
                ] {
                    if let Some(c) = self.colour(fields, name)? {
                        *slot = c.as_vec3().to_array();
                    }
                }
                // The labs take the specular colour as the reflectance too, clamped to 1.
                state.material.reflect = state.material.specular.map(|x| x.min(1.0));
                if let Some(f) = fields.iter().rev().find(|f| f.name == "transparency")
                    && let Some((w, s)) = f.values.first()
                {
                    match w.parse::<f64>() {
                        Ok(x) if (0.0..=1.0).contains(&x) => state.material.transparency = x as f32,
                        _ => {
                            return self
                                .fail(s, format!("transparency must be in [0, 1], found {w}"));
                        }
                    }
                }
                if let Some(f) = fields.iter().rev().find(|f| f.name == "shininess")
                    && let Some((w, s)) = f.values.first()
                {
                    match w.parse::<f64>() {
                        Ok(x) if (0.0..=1.0).contains(&x) => state.material.shininess = x as f32,
                        _ => {
                            return self.fail(
                                s,
                                format!("shininess must be in [0, 1] (the Phong exponent is 128 times it), found {w}"),
                            );
                        }
                    }
                }
                if let Some(f) = fields.iter().rev().find(|f| f.name == "diffuseColor") {
                    // The first colour of the list (one material for what follows).
                    if f.values.len() < 3 {
                        return self.fail(&f.span, "diffuseColor needs three numbers, r g b");
                    }
                    let mut c = [0.0; 3];
                    for (k, (w, s)) in f.values.iter().take(3).enumerate() {
                        match w.parse::<f64>() {
                            Ok(x) if x.is_finite() && (0.0..=super::MAX_COLOR).contains(&x) => {
                                c[k] = x
                            }
                            _ => return self.fail(
                                s,
                                format!(
                                    "diffuseColor must be a colour value in [0, {:e}], found {w}",
                                    super::MAX_COLOR
                                ),
                            ),
                        }
                    }
                    state.diffuse = DVec3::from_array(c);
                }
            }
            "Sphere" => {
                let [r] = self.sizes(fields, span, &[("radius", 1.0)])?;
                self.affine(span, "Sphere", &state.matrix)?;
                let a = DMat3::from_mat4(state.matrix);
                if degenerate(a) {
                    return self.fail(
                        span,
                        "this Sphere is under a degenerate scale (a factor of 0): it has no volume",
                    );
                }
                let Some(s) = uniform_scale(a) else {
                    // An ellipsoid: the unit sphere under M·S(r).
                    let m = state.matrix * DMat4::from_scale(DVec3::splat(r));
                    return self.place(
                        span,
                        "Sphere",
                        Shape::Sphere,
                        m,
                        (state.diffuse, state.material),
                    );
                };
                let center = state.matrix.transform_point3(DVec3::ZERO);
                let radius = r * s;
                if !(MIN_LENGTH..=MAX_COORDINATE).contains(&radius)
                    || center.abs().max_element() > MAX_COORDINATE
                {
                    return self.fail(span, format!("this Sphere has radius {radius:e} at {center}: the radius must be in [{MIN_LENGTH:e}, {MAX_COORDINATE:e}] and the centre within {MAX_COORDINATE:e}"));
                }
                self.push_object(span)?;
                self.spheres.push(Sphere {
                    center,
                    radius,
                    color: state.diffuse,
                    material: state.material,
                });
            }
            "Cube" => {
                let [w, h, d] = self.sizes(
                    fields,
                    span,
                    &[("width", 2.0), ("height", 2.0), ("depth", 2.0)],
                )?;
                self.affine(span, "Cube", &state.matrix)?;
                let a = DMat3::from_mat4(state.matrix);
                if degenerate(a) {
                    return self.fail(
                        span,
                        "this Cube is under a degenerate scale (a factor of 0): it has no volume",
                    );
                }
                let half = DVec3::new(w, h, d) * 0.5;
                if !axis_aligned(a) {
                    // An oriented box: the cube [−1, 1]³ under M·S(w/2, h/2, d/2).
                    let m = state.matrix * DMat4::from_scale(half);
                    return self.place(
                        span,
                        "Cube",
                        Shape::Cube,
                        m,
                        (state.diffuse, state.material),
                    );
                }
                let (p, q) = (
                    state.matrix.transform_point3(-half),
                    state.matrix.transform_point3(half),
                );
                let (min, max) = (p.min(q), p.max(q));
                if (max - min).min_element() < MIN_LENGTH
                    || min.abs().max(max.abs()).max_element() > MAX_COORDINATE
                {
                    return self.fail(span, format!("this Cube spans {min} to {max}: each side must be at least {MIN_LENGTH:e} and every corner within {MAX_COORDINATE:e}"));
                }
                self.push_object(span)?;
                self.boxes.push(AxisBox {
                    min,
                    max,
                    color: state.diffuse,
                    material: state.material,
                });
            }
            "Cylinder" => {
                let [r, h] = self.sizes(fields, span, &[("radius", 1.0), ("height", 2.0)])?;
                let parts = self.parts(fields, &["SIDES", "TOP", "BOTTOM"])?;
                let parts = Parts {
                    side: parts[0],
                    top: parts[1],
                    bottom: parts[2],
                };
                let m = state.matrix * DMat4::from_scale(DVec3::new(r, 0.5 * h, r));
                self.place(
                    span,
                    "Cylinder",
                    Shape::Cylinder(parts),
                    m,
                    (state.diffuse, state.material),
                )?;
            }
            "Cone" => {
                let [r, h] = self.sizes(fields, span, &[("bottomRadius", 1.0), ("height", 2.0)])?;
                let [side, bottom] = self.parts(fields, &["SIDES", "BOTTOM"])?;
                let parts = Parts {
                    side,
                    top: false,
                    bottom,
                };
                let m = state.matrix * DMat4::from_scale(DVec3::new(r, 0.5 * h, r));
                self.place(
                    span,
                    "Cone",
                    Shape::Cone(parts),
                    m,
                    (state.diffuse, state.material),
                )?;
            }
            "PointLight" | "DirectionalLight" | "SpotLight" => {
                let m = state.matrix;
                self.light(kind, span, fields, &m)?;
            }
            "PerspectiveCamera" => {
                // The first camera is the one used, as in Inventor.
                if self.camera.is_some() {
                    return Ok(());
                }
                let position = self.numbers(fields, "position", [0.0, 0.0, 1.0])?;
                let orientation = self.numbers(fields, "orientation", [0.0, 0.0, 1.0, 0.0])?;
                let [height_angle] =
                    self.numbers(fields, "heightAngle", [std::f64::consts::FRAC_PI_4])?;
                let [focal_distance] = self.numbers(fields, "focalDistance", [5.0])?;
                let aspect_ratio = match Self::field_span(fields, "aspectRatio") {
                    Some(_) => Some(self.numbers(fields, "aspectRatio", [1.0])?[0]),
                    None => None,
                };
                // Checked against the file's fields, where the message can point.
                let fov = height_angle.to_degrees();
                if !(FOV_Y_RANGE.0..=FOV_Y_RANGE.1).contains(&fov) {
                    let at = Self::field_span(fields, "heightAngle").unwrap_or(span.clone());
                    return self.fail(
                        &at,
                        format!(
                            "heightAngle {height_angle} rad is {fov}°; it must be in [{}°, {}°]",
                            FOV_Y_RANGE.0, FOV_Y_RANGE.1
                        ),
                    );
                }
                if focal_distance < MIN_LENGTH {
                    let at = Self::field_span(fields, "focalDistance").unwrap_or(span.clone());
                    return self.fail(&at, format!("focalDistance must be at least {MIN_LENGTH:e} (the COI is that far in front of the eye), found {focal_distance}"));
                }
                if let Some(a) = aspect_ratio
                    && !(super::ASPECT_RANGE.0..=super::ASPECT_RANGE.1).contains(&a)
                {
                    let at = Self::field_span(fields, "aspectRatio").unwrap_or(span.clone());
                    return self.fail(
                        &at,
                        format!(
                            "aspectRatio must be in [{}, {}], found {a}",
                            super::ASPECT_RANGE.0,
                            super::ASPECT_RANGE.1
                        ),
                    );
                }
                self.rotation(orientation, Self::field_span(fields, "orientation"))?;
                self.camera = Some((
                    IvCamera {
                        position,
                        orientation,
                        focal_distance,
                        height_angle,
                        aspect_ratio,
                        default: false,
                    },
                    state.matrix,
                    span.clone(),
                ));
            }
            _ => {} // a skipped node type
        }
        Ok(())
    }

    /// A node's sizes (radius, height, width, …), each a positive length in
    /// `[MIN_LENGTH, MAX_COORDINATE]`: a negative one would turn the shape inside out.
    fn sizes<const N: usize>(
        &self,
        fields: &[Field],
        span: &Range<usize>,
        names: &[(&str, f64); N],
    ) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for (k, &(name, default)) in names.iter().enumerate() {
            let [x] = self.numbers(fields, name, [default])?;
            if !(MIN_LENGTH..=MAX_COORDINATE).contains(&x) {
                // At the value (a default is always in range).
                let at = fields
                    .iter()
                    .rev()
                    .find(|f| f.name == name)
                    .and_then(|f| f.values.first().map(|v| v.1.clone()))
                    .unwrap_or(span.clone());
                return self.fail(
                    &at,
                    format!("{name} must be in [{MIN_LENGTH:e}, {MAX_COORDINATE:e}], found {x}"),
                );
            }
            out[k] = x;
        }
        Ok(out)
    }

    /// An error at the node unless the transform above it is affine (a projective
    /// `MatrixTransform` would otherwise lose its last row silently).
    fn affine(&self, span: &Range<usize>, kind: &str, m: &DMat4) -> Result<()> {
        match crate::shapes::transform::affine(m) {
            Ok(()) => Ok(()),
            Err(why) => self.fail(span, format!("this {kind}: {why}")),
        }
    }

    /// The bits of a `parts` mask, in the order of `names` (`ALL` sets every one; no
    /// field means `ALL`, Inventor's default).
    fn parts<const N: usize>(&self, fields: &[Field], names: &[&str; N]) -> Result<[bool; N]> {
        let Some(f) = fields.iter().rev().find(|f| f.name == "parts") else {
            return Ok([true; N]);
        };
        let mut bits = [false; N];
        for (w, s) in &f.values {
            for name in w
                .split('|')
                .map(|n| n.trim_matches(|c| c == '(' || c == ')'))
            {
                match name {
                    "" => {}
                    "ALL" => bits = [true; N],
                    _ => match names.iter().position(|&n| n == name) {
                        Some(k) => bits[k] = true,
                        None => {
                            return self.fail(
                                s,
                                format!(
                                    "parts must be ALL or some of {}, found {name}",
                                    names.join(", ")
                                ),
                            );
                        }
                    },
                }
            }
        }
        Ok(bits)
    }

    /// Keep the unit shape under `m` (a placed object), or say at the node why its
    /// transform cannot place it.
    fn place(
        &mut self,
        span: &Range<usize>,
        kind: &str,
        shape: Shape,
        m: DMat4,
        (color, material): (DVec3, Material),
    ) -> Result<()> {
        if let Err(why) = crate::shapes::transform::check(&m) {
            return self.fail(span, format!("this {kind}: {why}"));
        }
        let h = crate::shapes::transform::half_extents(&m, shape.bound());
        let c = m.w_axis.truncate();
        if (c.abs() + h).max_element() > MAX_COORDINATE || h.min_element() < MIN_LENGTH {
            return self.fail(span, format!("this {kind} reaches {:e} from the origin with a half-extent of {:e}: it must lie within {MAX_COORDINATE:e} and be at least {MIN_LENGTH:e} across", (c.abs() + h).max_element(), h.min_element()));
        }
        self.push_object(span)?;
        self.placed.push(Placed {
            shape,
            matrix: m,
            color,
            material,
        });
        Ok(())
    }

    fn push_object(&self, span: &Range<usize>) -> Result<()> {
        if self.spheres.len() + self.boxes.len() + self.placed.len() >= MAX_OBJECTS {
            return self.fail(span, format!("more than {MAX_OBJECTS} objects"));
        }
        Ok(())
    }
}

/// The scale of a linear map that is a rotation times a uniform scale `s` (`AᵀA =
/// s²·I`), or `None`. Rotations and uniform scales composed in `f64` keep `AᵀA` within
/// about 1e-15·s² of `s²·I` each; 1e-9 relative leaves room for long chains of
/// transforms and still rejects a scale of 1 : 1.000001.
fn uniform_scale(a: DMat3) -> Option<f64> {
    if degenerate(a) {
        return None;
    }
    let g = a.transpose() * a;
    let s2 = (g.x_axis.x + g.y_axis.y + g.z_axis.z) / 3.0;
    if s2 <= 0.0 || !s2.is_finite() {
        return None;
    }
    let off = (g - DMat3::from_diagonal(DVec3::splat(s2))).to_cols_array();
    off.iter().all(|x| x.abs() <= 1e-9 * s2).then(|| s2.sqrt())
}

/// Whether a linear map keeps the axes on the axes (a scale times a rotation by
/// multiples of 90°): each column has one entry, the others zero up to 1e-5 of it.
/// Files write a quarter turn as 1.5708 (3.7e-6 off π/2), which 1e-5 accepts; the box
/// is then the cube's axis-aligned bound, larger by that share at most.
fn axis_aligned(a: DMat3) -> bool {
    [a.x_axis, a.y_axis, a.z_axis].iter().all(|c| {
        let big = c.abs().max_element();
        big > 0.0 && (c.abs().element_sum() - big) <= 1e-5 * big
    })
}

/// Whether a linear map flattens space (a zero scale factor): its determinant is
/// below 1e-12 of the product of its column lengths.
fn degenerate(a: DMat3) -> bool {
    let lengths = a.x_axis.length() * a.y_axis.length() * a.z_axis.length();
    // NaN (no such matrix reaches here: every number is finite) would count as flat.
    let det = a.determinant().abs();
    lengths == 0.0 || det.is_nan() || det <= 1e-12 * lengths
}

/// Parse an `.iv` file into a checked scene.
pub(super) fn parse(source: SourceText) -> Result<Scene> {
    let first = source.text.lines().next().unwrap_or("");
    if !first.starts_with("#Inventor V2") || !first.contains("ascii") {
        return Err(Error::Input(source.message_at(
            Some(0..first.len().max(1)),
            "not an Open Inventor 2 ASCII file: the first line must be `#Inventor V2.0 ascii` (or V2.1)",
        )));
    }
    let mut parser = Parser {
        source: &source,
        lexer: Lexer {
            text: &source.text,
            at: 0,
        },
        peeked: None,
        skipped: Vec::new(),
        skipped_index: HashMap::new(),
        skipped_defs: HashMap::new(),
    };
    let mut defs = HashMap::new();
    let nodes = parser.nodes(0, &mut defs)?;
    let skipped = std::mem::take(&mut parser.skipped);
    let mut walk = Walk {
        source: &source,
        spheres: Vec::new(),
        boxes: Vec::new(),
        placed: Vec::new(),
        lights: Vec::new(),
        camera: None,
        visits: 0,
    };
    let mut state = State {
        matrix: DMat4::IDENTITY,
        diffuse: DVec3::splat(0.8),
        material: Material::default(),
    };
    walk.walk(&nodes, &mut state, 0)?;
    let (iv_camera, matrix, camera_span) = walk.camera.take().unwrap_or((
        // The lab's default: at (0, 0, 1), looking at the origin, up +y, 45°.
        IvCamera {
            position: [0.0, 0.0, 1.0],
            orientation: [0.0, 0.0, 1.0, 0.0],
            focal_distance: 1.0,
            height_angle: std::f64::consts::FRAC_PI_4,
            aspect_ratio: None,
            default: true,
        },
        DMat4::IDENTITY,
        0..0,
    ));
    // A camera under a flattening transform (`Scale { scaleFactor 1 1 0 }` above it) has
    // no view direction: every camera quantity would be NaN. Only flattening counts: the
    // view is normalised, and a camera has no object space whose conditioning matters.
    let flat = degenerate(DMat3::from_mat4(matrix));
    let why = crate::shapes::transform::affine(&matrix)
        .err()
        .or(flat.then(|| {
            "its transform is singular (it flattens the camera's view: a scale of 0)".to_string()
        }));
    if let Some(why) = why {
        return Err(Error::Input(
            source.message_at(Some(camera_span), &format!("the camera: {why}")),
        ));
    }
    let [ax, ay, az, angle] = iv_camera.orientation;
    let rotation = if angle == 0.0 {
        DMat4::IDENTITY
    } else {
        DMat4::from_axis_angle(DVec3::new(ax, ay, az).normalize(), angle)
    };
    // The camera looks along its local −z with up +y, turned by its orientation, and
    // placed by the transform above it in the file.
    let eye = matrix.transform_point3(DVec3::from_array(iv_camera.position));
    let view = matrix
        .transform_vector3(rotation.transform_vector3(-DVec3::Z))
        .normalize();
    let up = matrix.transform_vector3(rotation.transform_vector3(DVec3::Y));
    let coi = eye + view * iv_camera.focal_distance;
    let camera = CameraSpec {
        eye,
        coi,
        up,
        fov_y: iv_camera.height_angle.to_degrees(),
        distance: 1.0,
        resolution: IV_RESOLUTION,
        aspect: iv_camera.aspect_ratio,
        pixel_at: PixelAt::Center,
    };
    if let Err(e) = crate::frame::camera_frame(camera.eye, camera.coi, camera.up) {
        let span = (!iv_camera.default).then_some(camera_span);
        return Err(Error::Input(
            source.message_at(span, &format!("the camera: {e}")),
        ));
    }
    if eye.abs().max_element() > MAX_COORDINATE {
        return Err(Error::Input(source.message_at(
            Some(camera_span),
            &format!("the camera's position {eye} is beyond {MAX_COORDINATE:e}"),
        )));
    }
    let mut warnings = Vec::new();
    if !skipped.is_empty() {
        // At most ten types named; a file of many made-up types is counted.
        let mut list: Vec<String> = skipped
            .iter()
            .take(10)
            .map(|(k, n)| format!("{n} {}", super::printable(k, 40)))
            .collect();
        if skipped.len() > 10 {
            list.push(format!("and {} more node types", skipped.len() - 10));
        }
        warnings.push(format!(
            "note: {}: skipped {} (the lab reads spheres; other nodes are ignored)",
            super::printable(&source.name, 200),
            list.join(", ")
        ));
    }
    let (spheres, boxes, mut placed) = (
        std::mem::take(&mut walk.spheres),
        std::mem::take(&mut walk.boxes),
        std::mem::take(&mut walk.placed),
    );
    // Kinds in their order, each in file order (the sort is stable).
    placed.sort_by_key(|p| p.shape.rank());
    let mut walk_lights = std::mem::take(&mut walk.lights);
    drop(walk);
    Ok(Scene {
        source,
        background: DVec3::ZERO,
        camera,
        spheres,
        boxes,
        placed,
        shading: Shading::NormalZ,
        lights: std::mem::take(&mut walk_lights),
        depth: crate::shading::DEFAULT_DEPTH,
        slab2d: None,
        locations: HashMap::new(),
        warnings,
        iv_camera: Some(iv_camera),
    })
}
