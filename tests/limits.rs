//! Every documented input limit, accepted exactly at the limit and rejected one step
//! beyond it: one ulp for a number, one for a count.

use tracer::scene::{
    ASPECT_RANGE, FOV_Y_RANGE, MAX_COORDINATE, MAX_LABEL_CHARS, MAX_OBJECTS, MAX_PIXELS,
    MAX_SCENE_BYTES, MAX_SIDE, MIN_LENGTH, Scene,
};
use tracer::stages::camera::MIN_SIN_UP_VIEW;

/// `{:?}` prints the shortest text that reads back as exactly `x`.
fn n(x: f64) -> String {
    format!("{x:?}")
}

fn accepted(text: &str) {
    if let Err(e) = Scene::parse("limit.toml", text) {
        panic!("rejected at the limit:\n{text}\n{e}");
    }
}

fn rejected(text: &str, expect: &str) {
    match Scene::parse("limit.toml", text) {
        Ok(_) => panic!("accepted beyond the limit:\n{text}"),
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains(expect), "expected {expect:?} in:\n{m}");
            assert_eq!(e.exit_code(), 2);
        }
    }
}

/// `[lo, hi]` is a limit: both ends accepted, one ulp beyond either rejected with a
/// message containing `expect`.
fn closed_range(lo: f64, hi: f64, text: impl Fn(f64) -> String, expect: &str) {
    accepted(&text(lo));
    accepted(&text(hi));
    rejected(&text(lo.next_down()), expect);
    rejected(&text(hi.next_up()), expect);
}

fn sphere(center: f64, radius: f64) -> String {
    format!(
        "[[sphere]]\ncenter = [{}, 0, 0]\nradius = {}\n",
        n(center),
        n(radius)
    )
}

#[test]
fn coordinates_radii_and_distances() {
    let (max, min) = (MAX_COORDINATE, MIN_LENGTH);
    closed_range(-max, max, |c| sphere(c, 1.0), "sphere[0].center[0]");
    closed_range(min, max, |r| sphere(0.0, r), "sphere[0].radius");
    closed_range(
        min,
        max,
        |d| format!("[camera]\ndistance = {}\n", n(d)),
        "camera.distance",
    );
}

#[test]
fn the_eye_coi_distance() {
    // |e − COI| = 1e6 exactly, then the next double above (the COI one ulp of 1e6
    // below the origin: the difference rounds to next_up(1e6)).
    let ulp = MAX_COORDINATE.next_up() - MAX_COORDINATE;
    accepted("[camera]\neye = [0, 0, 1e6]\ncoi = [0, 0, 0]\n");
    rejected(
        &format!("[camera]\neye = [0, 0, 1e6]\ncoi = [0, 0, {}]\n", n(-ulp)),
        "may be at most 1e6 apart",
    );
    accepted(&format!(
        "[camera]\neye = [0, 0, {}]\ncoi = [0, 0, 0]\n",
        n(MIN_LENGTH)
    ));
    rejected(
        &format!(
            "[camera]\neye = [0, 0, {}]\ncoi = [0, 0, 0]\n",
            n(MIN_LENGTH.next_down())
        ),
        "must be at least 1e-6 apart",
    );
}

#[test]
fn field_of_view_and_aspect() {
    for (field, (lo, hi)) in [("fov_y", FOV_Y_RANGE), ("aspect", ASPECT_RANGE)] {
        closed_range(
            lo,
            hi,
            |x| format!("[camera]\n{field} = {}\n", n(x)),
            &format!("camera.{field}"),
        );
    }
}

#[test]
fn resolution() {
    let res = |x: u32, y: u32| format!("[camera]\nresolution = [{x}, {y}]\n");
    // MAX_SIDE × (MAX_PIXELS / MAX_SIDE) is exactly the pixel cap.
    let rows = (MAX_PIXELS / u64::from(MAX_SIDE)) as u32;
    accepted(&res(MAX_SIDE, rows));
    accepted(&res(1, 1));
    rejected(&res(MAX_SIDE + 1, 1), "has a side over the limit of 16384");
    rejected(
        &res(MAX_SIDE, rows + 1),
        "is over the limit of 33554432 (2^25) pixels",
    );
    rejected(&res(0, 1), "at least 1×1");
}

#[test]
fn the_view_up_angle() {
    // With the view along z, V_up = (a, 0, 1) has sin∠ = a/√(1 + a²). Find the smallest
    // accepted a by bisection over the doubles, then check it is the limit: accepted,
    // its predecessor rejected, and within 4 ulps of the exact a* = s/√(1 − s²).
    let accepts = |a: f64| {
        Scene::parse(
            "limit.toml",
            &format!("[camera]\neye = [0, 0, 5]\nup = [{}, 0, 1]\n", n(a)),
        )
        .is_ok()
    };
    let (mut lo, mut hi) = (0.0f64.to_bits(), 1.0f64.to_bits());
    assert!(!accepts(f64::from_bits(lo)) && accepts(f64::from_bits(hi)));
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if accepts(f64::from_bits(mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let a = f64::from_bits(hi);
    assert!(accepts(a) && !accepts(a.next_down()));
    let s = MIN_SIN_UP_VIEW;
    let exact = s / (1.0 - s * s).sqrt();
    let ulps = (a.to_bits() as i64 - exact.to_bits() as i64).abs();
    assert!(
        ulps <= 4,
        "the limit is at {a:e}, {ulps} ulps from {exact:e}"
    );
}

#[test]
fn slab2d_directions_and_labels() {
    let ray = |dir: f64, label: &str| {
        format!(
            "[[slab2d.ray]]\norigin = [0, 0]\ndir = [{}, 0]\nlabel = \"{label}\"\n",
            n(dir)
        )
    };
    accepted(&ray(MIN_LENGTH, "x"));
    rejected(&ray(MIN_LENGTH.next_down(), "x"), "slab2d.ray[0].dir");
    // Characters, not bytes: 64 × 'é' is 128 bytes and still at the limit.
    accepted(&ray(1.0, &"é".repeat(MAX_LABEL_CHARS)));
    rejected(
        &ray(1.0, &"é".repeat(MAX_LABEL_CHARS + 1)),
        "is 65 characters long",
    );
}

#[test]
fn scene_file_size() {
    let dir = tempfile::tempdir().unwrap();
    // A valid scene padded with a comment to exactly the cap of text outside object
    // tables, then one byte more.
    let head = "# padding: ";
    let at_cap = format!("{head}{}\n", "x".repeat(MAX_SCENE_BYTES - head.len() - 1));
    assert_eq!(at_cap.len(), MAX_SCENE_BYTES);
    let path = dir.path().join("big.toml");
    std::fs::write(&path, &at_cap).unwrap();
    Scene::load(Some(&path)).expect("a scene of exactly 64 MiB is read");
    let over = format!("{at_cap}\n");
    std::fs::write(&path, &over).unwrap();
    let e = Scene::load(Some(&path)).unwrap_err().to_string();
    // Object tables may make a file up to 1 GiB (tests/bad_input.rs); the rest of its
    // text is held whole by the `toml` crate and stops here.
    assert!(
        e.contains("big.toml:2: the scene's text other than its [[sphere]], [[box]], [[cylinder]] and [[cone]] tables is over 64 MiB"),
        "{e}"
    );
    // The same cap for text given directly.
    assert!(Scene::parse("big.toml", &over).is_err());
}

/// The object cap holds on every path: objects given as one inline array, which the
/// `toml` crate reads with the rest of the file, are counted too (22 million `{}` fit in
/// 64 MiB).
#[test]
fn objects_in_an_inline_array_are_capped_too() {
    let at_cap = format!("cone = [{}]\n", "{},".repeat(MAX_OBJECTS));
    let scene = Scene::parse("inline.toml", &at_cap).expect("2^22 cones are read");
    assert_eq!(scene.object_count(), MAX_OBJECTS);
    let over = format!("cone = [{}]\n", "{},".repeat(MAX_OBJECTS + 1));
    let e = Scene::parse("inline.toml", &over).unwrap_err().to_string();
    assert!(
        e.contains("inline.toml: 4194305 objects; a scene may have at most 4194304"),
        "{e}"
    );
}
