//! The `<text>` elements of an SVG the tracer wrote (one element a line), for the
//! structure tests: each with its line, its box (`tracer::draw::TextBox::of`) and its
//! text; and the canvas size from the `viewBox`.

use tracer::draw::TextBox;

/// One `<text>` element.
pub struct SvgText {
    /// The index of its line in the SVG.
    pub line: usize,
    /// Its box.
    pub at: TextBox,
    /// Its text, entities decoded.
    pub text: String,
}

/// The value of attribute `name` in the start tag `tag`.
fn attr(tag: &str, name: &str) -> Option<f32> {
    let i = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[i..].split('"').next()?.parse().ok()
}

/// `s` with the five XML entities the tracer writes decoded.
fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// The canvas size (the `viewBox`) of an SVG.
pub fn view_size(svg: &str) -> (f32, f32) {
    let view: Vec<f32> = svg
        .split("viewBox=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .expect("a viewBox")
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    (view[2], view[3])
}

/// Every `<text>` element of an SVG, in order.
pub fn texts(svg: &str) -> Vec<SvgText> {
    svg.lines()
        .enumerate()
        .filter_map(|(line, l)| {
            let piece = l.strip_prefix("<text")?;
            let (tag, rest) = piece.split_once('>').unwrap();
            let text = unescape(rest.split("</text>").next().unwrap());
            let (x, y, size) = (
                attr(tag, "x").unwrap(),
                attr(tag, "y").unwrap(),
                attr(tag, "font-size").unwrap(),
            );
            Some(SvgText {
                line,
                at: TextBox::of(x, y, size, &text),
                text,
            })
        })
        .collect()
}
