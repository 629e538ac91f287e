//! Text as it may be shown: every message, summary line and diagram label passes through
//! [`printable`], so that a hostile file name or scene string cannot move the terminal's
//! cursor, reorder its text or hide a character.

use std::path::Path;

/// `s` as it may be printed in a message or drawn: control characters as visible
/// symbols (see [`visible`]), cut to `max_chars` characters with a final `…`.
pub fn printable(s: &str, max_chars: usize) -> String {
    let mut out: String = s.chars().take(max_chars).map(visible).collect();
    if s.chars().nth(max_chars).is_some() {
        out.push('…');
    }
    out
}

/// Whether `c` may be drawn or written into SVG text: not a control character, not a
/// bidirectional override or mark (which reorder the text around them), not U+FFFE or
/// U+FFFF (which XML forbids).
pub fn drawable(c: char) -> bool {
    !c.is_control()
        && !matches!(
            u32::from(c),
            0x200e | 0x200f | 0x202a..=0x202e | 0x2066..=0x2069 | 0xfffe | 0xffff
        )
}

/// A path as [`printable`] shows it (at most 200 characters): how every message and
/// summary line names a file.
pub fn printable_path(path: &Path) -> String {
    printable(&path.display().to_string(), 200)
}

/// One character as it is shown in a message: C0 controls as the Unicode control
/// pictures (`␀` for NUL, `␉` for a tab), DEL as `␡`, and C1 controls, the
/// bidirectional overrides (which would reorder the terminal's text) and the zero-width
/// characters (which hide in it) as `�`.
pub fn visible(c: char) -> char {
    match u32::from(c) {
        n @ 0..=0x1f => char::from_u32(0x2400 + n).unwrap_or('\u{fffd}'),
        0x7f => '\u{2421}',
        // C1 controls, bidirectional marks and overrides, and the zero-width characters
        // (a key `c_prime` followed by U+200B would read as `c_prime`).
        0x80..=0x9f
        | 0x200b..=0x200f
        | 0x2060
        | 0xfeff
        | 0x202a..=0x202e
        | 0x2066..=0x2069
        | 0xfffe
        | 0xffff => '\u{fffd}',
        _ => c,
    }
}
