//! Writing the JSON Lines the handouts ask for.

use super::vec3::V3;
use serde_json::{Value, json};

/// A number; an infinite one as the string "inf" or "-inf" (the handout's rule).
pub fn num(x: f64) -> Value {
    if x == f64::INFINITY {
        json!("inf")
    } else if x == f64::NEG_INFINITY {
        json!("-inf")
    } else {
        json!(x)
    }
}

pub fn v3(a: V3) -> Value {
    json!([num(a[0]), num(a[1]), num(a[2])])
}

pub fn pair(t: (f64, f64)) -> Value {
    json!([num(t.0), num(t.1)])
}

pub fn opt(x: Option<f64>) -> Value {
    x.map(num).unwrap_or(Value::Null)
}

/// One JSON object a line.
pub fn lines(objects: &[Value]) -> Vec<u8> {
    let mut out = String::new();
    for o in objects {
        out.push_str(&serde_json::to_string(o).unwrap());
        out.push('\n');
    }
    out.into_bytes()
}
