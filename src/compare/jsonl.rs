//! The JSON values of a trace file, one at a time, with the line and column each starts
//! on — found without parsing them, so that a file of any size is read in the memory of
//! one value.
//!
//! A trace file is JSON Lines (one object a line, as `tracer --pixels` writes), objects
//! over several lines one after another (`--pixel --json` output, a pretty-printer's),
//! or one JSON array of objects. The reader tells them apart by the first character: a
//! `[` opens an array, anything else is a sequence of values separated by white space.
//! Each value's text is handed out whole, to be parsed by `serde_json`, which reports
//! its own syntax errors; this reader reports only what lies between values (a comma
//! between JSON Lines, text after an array's `]`), a value that never ends (a file cut
//! short), and a value over the size cap.
//!
//! Python's `json.dumps` writes an infinite float as the bare word `Infinity`, which is
//! not JSON; outside strings it is read as the string `"inf"` that the tracer writes
//! (and `-Infinity` as `"-inf"`, `NaN` as `"nan"`), so that a student's Python
//! submission reads as written.

use std::io::BufRead;

use crate::error::{Error, Result};
use crate::scene::SourceText;

/// One top-level value of a file.
#[derive(Clone, Debug)]
pub struct Item {
    /// The value's text.
    pub text: String,
    /// 1-based line and column (in characters) of its first character.
    pub at: (usize, usize),
    /// The byte offset of its first character in the file.
    pub offset: usize,
    /// Its length in the file, bytes (its `text` may be longer: a `NaN` is rewritten).
    pub len: usize,
}

impl Item {
    /// The value parsed, or the parser's error at the file's line and column, with the
    /// line shown (`name` is the file's name in messages).
    pub fn parse(&self, name: &str) -> Result<serde_json::Value> {
        strict_value(&self.text).map_err(|e| {
            let source = SourceText::piece(name.to_string(), self.text.clone(), self.at);
            // serde_json counts lines and byte columns within the value, 1-based; its
            // message ends in "at line L column C", which the file position replaces.
            let offset = self
                .text
                .split_inclusive('\n')
                .take(e.line().saturating_sub(1))
                .map(str::len)
                .sum::<usize>()
                + e.column().saturating_sub(1);
            let offset = floor_boundary(&self.text, offset.min(self.text.len()));
            let message = e.to_string();
            let message = message
                .rsplit_once(" at line ")
                .map_or(message.as_str(), |(m, _)| m);
            let hint = if self.text[offset..].starts_with("NaN") {
                " (NaN is not a number JSON can hold; a trace never has one)"
            } else {
                ""
            };
            Error::Input(source.message_at(
                Some(offset..offset + 1),
                &format!("not JSON: {message}{hint}"),
            ))
        })
    }
}

/// JSON text as a value, refusing a key given twice in one object (`serde_json` keeps
/// the last silently: a submission with two values for one quantity would be graded
/// on whichever came last). The error is serde_json's, at the second key.
fn strict_value(text: &str) -> serde_json::Result<serde_json::Value> {
    use serde::Deserializer as _;
    use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
    use serde_json::{Map, Value};

    struct Strict;
    impl<'de> DeserializeSeed<'de> for Strict {
        type Value = Value;
        fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
            d.deserialize_any(Strict)
        }
    }
    impl<'de> Visitor<'de> for Strict {
        type Value = Value;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a JSON value")
        }
        fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
            Ok(Value::Bool(v))
        }
        fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_str<E>(self, v: &str) -> Result<Value, E> {
            Ok(Value::String(v.to_string()))
        }
        fn visit_string<E>(self, v: String) -> Result<Value, E> {
            Ok(Value::String(v))
        }
        fn visit_unit<E>(self) -> Result<Value, E> {
            Ok(Value::Null)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
            let mut items = Vec::new();
            while let Some(item) = seq.next_element_seed(Strict)? {
                items.push(item);
            }
            Ok(Value::Array(items))
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
            let mut out = Map::new();
            while let Some(key) = map.next_key::<String>()? {
                if out.contains_key(&key) {
                    return Err(de::Error::custom(format!(
                        "the key {:?} is given twice in one object: give each quantity once",
                        crate::scene::printable(&key, 40)
                    )));
                }
                let value = map.next_value_seed(Strict)?;
                out.insert(key, value);
            }
            Ok(Value::Object(out))
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let value = (&mut de).deserialize_any(Strict)?;
    de.end()?;
    Ok(value)
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// How the file holds its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Nothing read yet.
    Start,
    /// Values separated by white space (JSON Lines).
    Sequence,
    /// Inside `[ … ]`: `first` until the first value.
    Array { first: bool },
    /// The end.
    Done,
}

/// The values of a file, read from `reader` a value at a time.
pub struct Items<R> {
    reader: R,
    name: String,
    cap: usize,
    /// Line, column and byte offset of the next byte.
    line: usize,
    col: usize,
    offset: usize,
    mode: Mode,
}

impl<R: BufRead> Items<R> {
    /// Read the values of `reader` (`name` in messages); a value longer than `cap`
    /// bytes is an error.
    pub fn new(name: String, reader: R, cap: usize) -> Items<R> {
        Items {
            reader,
            name,
            cap,
            line: 1,
            col: 1,
            offset: 0,
            mode: Mode::Start,
        }
    }

    /// The file's name, as messages give it.
    pub fn name(&self) -> &str {
        &self.name
    }

    fn fail(&self, (line, col): (usize, usize), message: &str) -> Error {
        Error::Input(format!(
            "error: {}:{line}:{col}: {message}",
            crate::scene::printable(&self.name, 200)
        ))
    }

    fn io(&self, e: std::io::Error) -> Error {
        Error::Input(format!(
            "error: cannot read {}: {e}",
            crate::scene::printable(&self.name, 200)
        ))
    }

    /// The next byte, not consumed.
    fn peek(&mut self) -> Result<Option<u8>> {
        loop {
            match self.reader.fill_buf() {
                Ok(buf) => return Ok(buf.first().copied()),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.io(e)),
            }
        }
    }

    /// Consume the byte `b` just peeked.
    fn bump(&mut self, b: u8) {
        self.reader.consume(1);
        self.offset += 1;
        if b == b'\n' {
            self.line += 1;
            self.col = 1;
        } else if b & 0xC0 != 0x80 {
            // A character starts here (not a UTF-8 continuation byte).
            self.col += 1;
        }
    }

    /// Consume the next `k` bytes (already looked at), keeping the line and column.
    fn advance(&mut self, k: usize) {
        let Ok(buf) = self.reader.fill_buf() else {
            return;
        };
        let chunk = &buf[..k.min(buf.len())];
        match chunk.iter().rposition(|&b| b == b'\n') {
            Some(last) => {
                self.line += chunk.iter().filter(|&&b| b == b'\n').count();
                self.col = 1 + chunk[last + 1..]
                    .iter()
                    .filter(|&&b| b & 0xC0 != 0x80)
                    .count();
            }
            None => self.col += chunk.iter().filter(|&&b| b & 0xC0 != 0x80).count(),
        }
        let n = chunk.len();
        self.offset += n;
        self.reader.consume(n);
    }

    /// Skip white space and `#` comments (to the end of their line: JSON has no `#`,
    /// so a comment between values is unambiguous); the next byte after them.
    fn skip_space(&mut self) -> Result<Option<u8>> {
        let mut comment = false;
        while let Some(b) = self.peek()? {
            if comment {
                comment = b != b'\n';
                self.bump(b);
            } else if matches!(b, b' ' | b'\t' | b'\n' | b'\r') {
                self.bump(b);
            } else if b == b'#' {
                comment = true;
                self.bump(b);
            } else {
                return Ok(Some(b));
            }
        }
        Ok(None)
    }

    /// Read one value starting at the next byte (not white space).
    fn value(&mut self) -> Result<Item> {
        let at = (self.line, self.col);
        let offset = self.offset;
        let mut bytes = Vec::new();
        let (mut depth, mut in_string, mut escape) = (0usize, false, false);
        let first = self.peek()?.expect("a value starts at a byte");
        let nested = matches!(first, b'{' | b'[');
        // A buffer's worth at a time: the bytes up to the value's end are scanned, then
        // copied and consumed together.
        loop {
            let buf = loop {
                match self.reader.fill_buf() {
                    Ok(buf) => break buf,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(self.io(e)),
                }
            };
            if buf.is_empty() {
                if nested || in_string {
                    return Err(self.fail(
                        at,
                        &format!(
                            "the value that starts here never ends: the file ends inside it, at line {}, column {} — is the file cut short?",
                            self.line, self.col
                        ),
                    ));
                }
                break;
            }
            let (mut k, mut done) = (0, false);
            while k < buf.len() {
                let b = buf[k];
                if in_string {
                    k += 1;
                    match b {
                        _ if escape => escape = false,
                        b'\\' => escape = true,
                        b'"' => in_string = false,
                        _ => {}
                    }
                    continue;
                }
                if !nested && (b.is_ascii_whitespace() || matches!(b, b',' | b']')) {
                    done = true;
                    break;
                }
                k += 1;
                match b {
                    b'"' => in_string = true,
                    b'{' | b'[' => depth += 1,
                    b'}' | b']' => {
                        depth = depth.saturating_sub(1);
                        if nested && depth == 0 {
                            done = true;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            bytes.extend_from_slice(&buf[..k]);
            self.advance(k);
            if bytes.len() > self.cap {
                return Err(self.fail(
                    at,
                    &format!(
                        "the value that starts here is over {} bytes, more than any trace of the reference could need",
                        self.cap
                    ),
                ));
            }
            if done {
                break;
            }
        }
        let len = bytes.len();
        let mut text = String::from_utf8(bytes).map_err(|e| {
            let valid = e.utf8_error().valid_up_to();
            let piece = String::from_utf8_lossy(&e.as_bytes()[..valid]).into_owned();
            let (line, col) = SourceText::piece(String::new(), piece, at).line_col(valid);
            self.fail((line, col), "not UTF-8 text (a trace file is UTF-8 JSON)")
        })?;
        if text.contains("Infinity") || text.contains("NaN") {
            text = quote_infinities(&text);
        }
        Ok(Item {
            text,
            at,
            offset,
            len,
        })
    }

    /// The next value, or `None` at the end of the file.
    pub fn next_item(&mut self) -> Result<Option<Item>> {
        if self.mode == Mode::Start {
            // A UTF-8 byte-order mark (some Windows editors write one) is not text.
            if self.peek()? == Some(0xEF) {
                let bom = match self.reader.fill_buf() {
                    Ok(buf) => buf.starts_with(&[0xEF, 0xBB, 0xBF]),
                    Err(e) => return Err(self.io(e)),
                };
                if bom {
                    self.reader.consume(3);
                    self.offset += 3;
                }
            }
            self.mode = match self.skip_space()? {
                Some(b'[') => {
                    self.bump(b'[');
                    Mode::Array { first: true }
                }
                _ => Mode::Sequence,
            };
        }
        match self.mode {
            Mode::Start | Mode::Done => Ok(None),
            Mode::Sequence => match self.skip_space()? {
                None => {
                    self.mode = Mode::Done;
                    Ok(None)
                }
                Some(b',') => Err(self.fail(
                    (self.line, self.col),
                    "a comma between values: JSON Lines has one object a line and nothing between them (or put them all in one [ … ] array)",
                )),
                Some(_) => self.value().map(Some),
            },
            Mode::Array { first } => {
                let here = (self.line, self.col);
                match self.skip_space()? {
                    None => Err(self.fail(
                        here,
                        "the file ends inside the array: no closing ] — is the file cut short?",
                    )),
                    Some(b']') => {
                        if !first {
                            return Err(self.fail(
                                (self.line, self.col),
                                "a comma before the closing ]",
                            ));
                        }
                        self.bump(b']');
                        self.end_of_array()?;
                        Ok(None)
                    }
                    Some(_) => {
                        let item = self.value()?;
                        match self.skip_space()? {
                            Some(b',') => {
                                self.bump(b',');
                                self.mode = Mode::Array { first: false };
                            }
                            Some(b']') => {
                                self.bump(b']');
                                self.end_of_array()?;
                            }
                            None => {
                                return Err(self.fail(
                                    (self.line, self.col),
                                    "the file ends inside the array: no closing ] — is the file cut short?",
                                ));
                            }
                            Some(_) => {
                                return Err(self.fail(
                                    (self.line, self.col),
                                    "expected , or ] after the array's value",
                                ));
                            }
                        }
                        Ok(Some(item))
                    }
                }
            }
        }
    }

    /// After an array's `]`: nothing but white space.
    fn end_of_array(&mut self) -> Result<()> {
        self.mode = Mode::Done;
        match self.skip_space()? {
            None => Ok(()),
            Some(_) => Err(self.fail(
                (self.line, self.col),
                "more text after the array's closing ]: a trace file is one array, or JSON Lines",
            )),
        }
    }
}

/// `Infinity` and `-Infinity` outside strings as the strings `"inf"` and `"-inf"`,
/// padded with spaces to the same length, so that every later column stays where it
/// was; and `NaN` (Python's `json.dumps` of `0/0`) as the string `"nan"`, so that it is
/// graded — a wrong value, named at its pixel — not refused as unreadable.
pub fn quote_infinities(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let (mut k, mut in_string, mut escape) = (0, false, false);
    while k < bytes.len() {
        let b = bytes[k];
        if in_string {
            match b {
                _ if escape => escape = false,
                b'\\' => escape = true,
                b'"' => in_string = false,
                _ => {}
            }
        } else if b == b'"' {
            in_string = true;
        } else if bytes[k..].starts_with(b"-Infinity") {
            out.extend_from_slice(b"\"-inf\"   ");
            k += 9;
            continue;
        } else if bytes[k..].starts_with(b"Infinity") {
            out.extend_from_slice(b"\"inf\"   ");
            k += 8;
            continue;
        } else if bytes[k..].starts_with(b"NaN") {
            // Two columns longer: a later error on this line is two columns off.
            out.extend_from_slice(b"\"nan\"");
            k += 3;
            continue;
        }
        out.push(b);
        k += 1;
    }
    String::from_utf8(out).expect("ASCII replaced by ASCII")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn items(text: &str) -> Result<Vec<(String, (usize, usize))>> {
        let mut r = Items::new("t.jsonl".into(), text.as_bytes(), 1 << 20);
        let mut out = Vec::new();
        while let Some(item) = r.next_item()? {
            out.push((item.text, item.at));
        }
        Ok(out)
    }

    #[test]
    fn lines_arrays_and_multi_line_objects() {
        let v = items("{\"a\": 1}\n\n{\"b\": \"}{\"}\n").unwrap();
        assert_eq!(v[0], ("{\"a\": 1}".into(), (1, 1)));
        assert_eq!(v[1], ("{\"b\": \"}{\"}".into(), (3, 1)));
        let v = items(" [ {\"a\": [1, 2]},\n  {\"b\": 2} ] \n").unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[1].1, (2, 3));
        let v = items("{\n  \"a\": 1\n}\n{\n  \"b\": 2\n}").unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[1].1, (4, 1));
        assert!(items("").unwrap().is_empty());
        assert!(items("[]").unwrap().is_empty());
        assert_eq!(items("\u{feff}{}").unwrap()[0].1, (1, 1));
        let v = items("# my traces\n{\"a\": \"#1\"} # done\n# end").unwrap();
        assert_eq!(v, vec![("{\"a\": \"#1\"}".to_string(), (2, 1))]);
    }

    #[test]
    fn what_lies_between_values_is_checked() {
        let e = items("{\"a\": 1}\n{\"b\": [0, ").unwrap_err().to_string();
        assert!(
            e.contains("t.jsonl:2:1: the value that starts here never ends")
                && e.contains("at line 2, column 11"),
            "{e}"
        );
        assert!(e.contains("cut short"), "{e}");
        let e = items("{\"a\": 1},\n{\"b\": 2}").unwrap_err().to_string();
        assert!(e.contains("t.jsonl:1:9: a comma between values"), "{e}");
        let e = items("[{\"a\": 1},]").unwrap_err().to_string();
        assert!(e.contains("1:11: a comma before the closing ]"), "{e}");
        let e = items("[{\"a\": 1}] x").unwrap_err().to_string();
        assert!(e.contains("1:12: more text after"), "{e}");
        let e = items("[{\"a\": 1} {\"b\": 2}]").unwrap_err().to_string();
        assert!(e.contains("1:11: expected , or ]"), "{e}");
        let e = items("[{\"a\": 1}").unwrap_err().to_string();
        assert!(e.contains("no closing ]"), "{e}");
    }

    #[test]
    fn a_value_over_the_cap_is_refused_where_it_starts() {
        let mut r = Items::new("t".into(), "{}\n{\"a\": \"xxxxxxxxxxxx\"}".as_bytes(), 10);
        assert!(r.next_item().unwrap().is_some());
        let e = r.next_item().unwrap_err().to_string();
        assert!(
            e.contains("t:2:1: the value that starts here is over 10 bytes"),
            "{e}"
        );
    }

    #[test]
    fn parse_errors_give_one_position_in_the_file() {
        let mut r = Items::new(
            "t.jsonl".into(),
            "{}\n  {\"a\": 1,\n \"b\" 2}".as_bytes(),
            99,
        );
        r.next_item().unwrap();
        let e = r
            .next_item()
            .unwrap()
            .unwrap()
            .parse("t.jsonl")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("error: t.jsonl:3:6: not JSON: expected `:`\n"),
            "{e}"
        );
        assert!(!e.contains("column"), "{e}");
    }

    #[test]
    fn a_key_given_twice_is_refused_at_the_second() {
        let item = |text: &str| Item {
            text: text.into(),
            at: (3, 1),
            offset: 0,
            len: text.len(),
        };
        let e = item("{\"t\": 1, \"x\": {\"t\": 2, \"t\": 3}}")
            .parse("s")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s:3:") && e.contains("the key \"t\" is given twice"),
            "{e}"
        );
        assert!(item("{\"t\": 1, \"x\": {\"t\": 2}}").parse("s").is_ok());
        let e = item("{\"a\": 1} x").parse("s").unwrap_err().to_string();
        assert!(e.contains("trailing characters"), "{e}");
    }

    #[test]
    fn python_infinities_read_as_the_tracers_strings() {
        let v = items("{\"x\": [-Infinity, Infinity], \"s\": \"Infinity\"}").unwrap();
        let item = Item {
            len: v[0].0.len(),
            text: v[0].0.clone(),
            at: (1, 1),
            offset: 0,
        };
        let value = item.parse("t").unwrap();
        assert_eq!(value["x"], serde_json::json!(["-inf", "inf"]));
        assert_eq!(value["s"], "Infinity");
        let v = items("{\"x\": NaN, \"s\": \"NaN\"}").unwrap();
        let value = Item {
            len: v[0].0.len(),
            text: v[0].0.clone(),
            at: (1, 1),
            offset: 0,
        }
        .parse("t")
        .unwrap();
        assert_eq!(value["x"], "nan");
        assert_eq!(value["s"], "NaN");
    }
}
