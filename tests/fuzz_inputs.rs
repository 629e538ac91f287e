//! The fuzz targets' invariants (`tests/common/invariants.rs`) on a fixed number of
//! generated inputs, in every `cargo test`: arbitrary bytes and mutated shipped scenes
//! into the parser, and generated scenes into the kernels. The seed is fixed, so a
//! failure reproduces; cargo-fuzz (`fuzz/`, nightly) explores much further.

mod common;

use common::invariants::{
    check_compare_bytes, check_compare_input, check_kernels_on_bytes, check_scene_bytes,
};
use common::*;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x7ace_0010),
        // Nothing is written into the source tree; the seed reproduces a failure.
        failure_persistence: None,
        ..Config::default()
    }
}

/// The shipped scenes, the starting points of the mutations.
fn shipped() -> Vec<Vec<u8>> {
    let mut scenes: Vec<Vec<u8>> = std::fs::read_dir(repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    scenes.sort();
    scenes
}

/// Fragments a mutation may insert: the syntax, the keys, the hard numbers, bytes that
/// are not UTF-8, NUL and other controls.
const FRAGMENTS: &[&[u8]] = &[
    b"[",
    b"]",
    b"=",
    b"\"",
    b",",
    b"{",
    b"}",
    b"#",
    b"\n",
    b".",
    b"[[sphere]]\n",
    b"[[box]]\n",
    b"[camera]\n",
    b"[slab2d]\n",
    b"[[slab2d.ray]]\n",
    b"radius = ",
    b"center = [0, 0, 0, 0]",
    b"resolution = [16385, 1]",
    b"label = \"",
    b"nan",
    b"-inf",
    b"1e400",
    b"-0",
    b"0x7fffffffffffffff",
    b"1e6",
    b"1.0000000000000002e6",
    b"\0",
    b"\xff",
    b"\xc3",
    b"\xe2\x80\xae",
    b"\r",
    b"\t",
    "é".as_bytes(),
];

/// One edit of a scene's bytes.
#[derive(Clone, Debug)]
enum Edit {
    Delete { at: usize, len: usize },
    Insert { at: usize, fragment: usize },
    Replace { at: usize, byte: u8 },
    Duplicate { at: usize, len: usize },
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1..40usize).prop_map(|(at, len)| Edit::Delete { at, len }),
        (any::<usize>(), 0..FRAGMENTS.len())
            .prop_map(|(at, fragment)| Edit::Insert { at, fragment }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Replace { at, byte }),
        (any::<usize>(), 1..80usize).prop_map(|(at, len)| Edit::Duplicate { at, len }),
    ]
}

fn apply(mut text: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = text.len().max(1);
        match *e {
            Edit::Delete { at, len } => {
                let a = at % n;
                let b = (a + len).min(text.len());
                text.drain(a.min(text.len())..b);
            }
            Edit::Insert { at, fragment } => {
                let a = (at % n).min(text.len());
                text.splice(a..a, FRAGMENTS[fragment].iter().copied());
            }
            Edit::Replace { at, byte } => {
                if !text.is_empty() {
                    let a = at % text.len();
                    text[a] = byte;
                }
            }
            Edit::Duplicate { at, len } => {
                let a = (at % n).min(text.len());
                let b = (a + len).min(text.len());
                let copy: Vec<u8> = text[a..b].to_vec();
                text.splice(b..b, copy);
            }
        }
    }
    text
}

/// Draw `cases` values of `strategy` with the fixed seed and count how many `check`
/// accepted: a harness whose inputs were all rejected (or all accepted) would test
/// little, so the callers bound the share.
fn run<S: Strategy>(cases: u32, strategy: S, check: impl Fn(S::Value) -> bool) -> f64 {
    let mut runner = proptest::test_runner::TestRunner::new(config(cases));
    let accepted = (0..cases)
        .filter(|_| check(strategy.new_tree(&mut runner).unwrap().current()))
        .count();
    accepted as f64 / f64::from(cases)
}

#[test]
fn arbitrary_bytes_never_panic_and_are_rejected_with_a_location() {
    run(
        10_000,
        proptest::collection::vec(any::<u8>(), 0..600),
        |data| check_scene_bytes(&data),
    );
}

/// Text soup: the UTF-8 fragments, letters, digits and spaces, so that every input gets
/// past the UTF-8 check into the TOML parser, and many into the scene checks.
fn soup() -> impl Strategy<Value = Vec<u8>> {
    let text: Vec<&[u8]> = FRAGMENTS
        .iter()
        .copied()
        .filter(|f| std::str::from_utf8(f).is_ok())
        .collect();
    let piece = prop_oneof![
        proptest::sample::select(text).prop_map(<[u8]>::to_vec),
        proptest::sample::select(b"abcdefghijklmnopqrstuvwxyz_0123456789 .-+e".to_vec())
            .prop_map(|c| vec![c]),
    ];
    proptest::collection::vec(piece, 0..80).prop_map(|v| v.concat())
}

#[test]
fn token_soup_never_panics_and_is_rejected_with_a_location() {
    let checked = std::cell::Cell::new(0u32);
    run(10_000, soup(), |data| {
        // An error of the scene checks, past the TOML syntax.
        let semantic =
            tracer::scene::Scene::parse_bytes("soup.toml", data.clone()).is_err_and(|e| {
                let m = e.to_string();
                m.contains("unknown field") || m.contains(" must ") || m.contains("missing field")
            });
        checked.set(checked.get() + u32::from(semantic));
        check_scene_bytes(&data)
    });
    // Enough of it must reach the scene checks, or this tests only the TOML parser.
    assert!(
        checked.get() > 1_000,
        "{} of 10 000 reached the checks",
        checked.get()
    );
}

#[test]
fn mutated_shipped_scenes_never_panic_and_are_rejected_with_a_location() {
    let scenes = shipped();
    let strategy = (any::<usize>(), proptest::collection::vec(edit(), 1..6));
    let share = run(10_000, strategy, |(which, edits)| {
        check_scene_bytes(&apply(scenes[which % scenes.len()].clone(), &edits))
    });
    assert!(
        (0.05..0.95).contains(&share),
        "{share} of the mutations accepted"
    );
}

#[test]
fn generated_scenes_trace_the_same_in_every_kernel() {
    let share = run(
        10_000,
        proptest::collection::vec(any::<u8>(), 0..160),
        |data| check_kernels_on_bytes(&data),
    );
    assert!(share > 0.1, "only {share} of the generated scenes accepted");
}

/// The same mutations through the binary: exit 0 or 2, never a panic, and a rejected
/// run leaves the output directory exactly as it was.
#[test]
fn mutated_scenes_through_the_binary_exit_0_or_2() {
    let scenes = shipped();
    let mut runner = proptest::test_runner::TestRunner::new(config(24));
    // Different mutations from the in-process test's: another seed.
    runner = proptest::test_runner::TestRunner::new(Config {
        rng_seed: RngSeed::Fixed(0xb1_0a27),
        ..runner.config().clone()
    });
    let strategy = (any::<usize>(), proptest::collection::vec(edit(), 1..4));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("camera.json"), b"an earlier file").unwrap();
    let (mut accepted, mut rejected) = (0, 0);
    for _ in 0..24 {
        let (which, edits) = strategy.new_tree(&mut runner).unwrap().current();
        let text = apply(scenes[which % scenes.len()].clone(), &edits);
        std::fs::write(dir.path().join("m.toml"), &text).unwrap();
        let before = snapshot(&out);
        let o = tracer(
            dir.path(),
            &["--scene", "m.toml", "--stage", "camera", "--size", "8x6"],
        );
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{err}");
        match o.status.code() {
            Some(0) => accepted += 1,
            Some(2) => {
                rejected += 1;
                assert!(err.starts_with("error: m.toml:"), "{err}");
                assert_eq!(snapshot(&out), before, "a rejected run changed --out");
            }
            other => panic!("exit {other:?}: {err}"),
        }
    }
    assert!(
        rejected > 0,
        "no mutation was rejected ({accepted} accepted)"
    );
}

/// Every input the fuzzers ever failed on (`fuzz/regressions/TARGET/`), kept so that it
/// stays fixed: the first was a parser-recovered integer whose raw NUL bytes reached an
/// error message.
#[test]
fn fuzz_findings_stay_fixed() {
    let mut seen = 0;
    for (target, check) in [
        ("scene_parser", check_scene_bytes as fn(&[u8]) -> bool),
        ("intersections", check_kernels_on_bytes),
        ("compare_inputs", check_compare_input),
    ] {
        for entry in std::fs::read_dir(repo(&format!("fuzz/regressions/{target}"))).unwrap() {
            let path = entry.unwrap().path();
            if path
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            {
                continue;
            }
            check(&std::fs::read(&path).unwrap());
            seen += 1;
        }
    }
    assert!(seen >= 1, "the regression inputs are missing");
}

/// Fragments of Open Inventor a mutation of an `.iv` scene may insert.
const IV_FRAGMENTS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b"\"",
    b"#",
    b"Separator {",
    b"Group {",
    b"DEF A ",
    b"USE A ",
    b"Transform { scaleFactor 1 2 1 }",
    b"Rotation { rotation 0 0 0 1 }",
    b"RotationXYZ { axis W angle 1 }",
    b"Sphere { radius 0 }",
    b"Cube { width -1 }",
    b"PerspectiveCamera { heightAngle 4 }",
    b"Material { diffuseColor [ 1 2 3, 4 5 6 ] }",
    b"nan",
    b"1e400",
    b"\xff",
];

/// The `.iv` reader under the same invariants: mutated shipped `.iv` scenes never
/// panic, and every rejection names `fuzz.toml:line:col` (the loader's name for the
/// input) and exits 2; an accepted one is within the limits.
#[test]
fn mutated_inventor_scenes_never_panic_and_are_rejected_with_a_location() {
    let mut scenes: Vec<Vec<u8>> = std::fs::read_dir(repo("scenes/iv"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "iv"))
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 7);
    let strategy = (
        any::<usize>(),
        proptest::collection::vec((edit(), any::<usize>(), any::<bool>()), 1..6),
    );
    let share = run(10_000, strategy, |(which, edits)| {
        let mut text = scenes[which % scenes.len()].clone();
        for (e, fragment, iv) in edits {
            // Half the insertions are Inventor's own tokens.
            let e = match e {
                Edit::Insert { at, .. } if iv => {
                    let f = IV_FRAGMENTS[fragment % IV_FRAGMENTS.len()];
                    let a = (at % text.len().max(1)).min(text.len());
                    text.splice(a..a, f.iter().copied());
                    continue;
                }
                other => other,
            };
            text = apply(text, &[e]);
        }
        // Keep the header (most mutations should reach the reader, not the TOML one).
        if !text.starts_with(b"#Inventor V2.0 ascii") {
            let mut t = b"#Inventor V2.0 ascii\n".to_vec();
            t.extend(text);
            text = t;
        }
        check_scene_bytes(&text)
    });
    assert!(
        (0.05..0.95).contains(&share),
        "{share} of the mutations accepted"
    );
}

/// The reference and a student's submission, mutated, into `tracer compare`: the tiny
/// scene's traces (every stage) and the assignments' own, each submission edited by the
/// scene mutations (deleted, inserted and duplicated bytes, JSON syntax, NaN, controls,
/// bytes that are not UTF-8), graded with no rules and with each assignment's. It never
/// panics; what it refuses it refuses with the file's name.
#[test]
fn mutated_traces_into_compare_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let make = |args: &[&str]| {
        let o = tracer(dir.path(), args);
        assert!(o.status.success(), "{}", stderr(&o));
        o.stdout
    };
    let tiny = repo("scenes/tiny.toml");
    let a3 = repo("scenes/assignments/a3_sphere.toml");
    let references = [
        (
            make(&["--scene", tiny.to_str().unwrap(), "--pixels", "all"]),
            None,
        ),
        (
            make(&[
                "--scene",
                a3.to_str().unwrap(),
                "--precision",
                "f64",
                "--pixels",
                "all",
            ]),
            Some(3),
        ),
    ];
    let mut verdicts = 0;
    let mut runs = 0;
    for (reference, assignment) in &references {
        let strategy = proptest::collection::vec(edit(), 1..6);
        let mut runner = proptest::test_runner::TestRunner::new(config(150));
        for _ in 0..150 {
            let edits = strategy.new_tree(&mut runner).unwrap().current();
            let submission = apply(reference.clone(), &edits);
            for rules in [None, *assignment] {
                runs += 1;
                if check_compare_bytes(reference, &submission, rules) {
                    verdicts += 1;
                }
            }
            // A mutated reference, too: refused or graded, never a panic.
            let mutated = apply(reference.clone(), &edits[..1]);
            check_compare_bytes(&mutated, reference, None);
        }
    }
    // Edits by line and by value, which keep the JSON whole: a line dropped, doubled
    // or moved, a digit changed, a key renamed, a value nulled — graded, not refused.
    let mut graded = 0;
    for (reference, assignment) in &references {
        let lines: Vec<&[u8]> = reference
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty())
            .collect();
        let mut rng = Rng(0x7ace_0018);
        for _ in 0..200 {
            let mut sub: Vec<Vec<u8>> = lines.iter().map(|l| l.to_vec()).collect();
            for _ in 0..1 + rng.below(3) {
                let k = rng.below(sub.len() as u64) as usize;
                match rng.below(6) {
                    0 => {
                        sub.remove(k);
                    }
                    1 => {
                        let l = sub[k].clone();
                        sub.push(l);
                    }
                    2 => {
                        let j = rng.below(sub.len() as u64) as usize;
                        sub.swap(k, j);
                    }
                    3 => {
                        let digits: Vec<usize> = (0..sub[k].len())
                            .filter(|&i| sub[k][i].is_ascii_digit())
                            .collect();
                        if !digits.is_empty() {
                            let i = digits[rng.below(digits.len() as u64) as usize];
                            sub[k][i] = b'0' + rng.below(10) as u8;
                        }
                    }
                    4 => {
                        let text = String::from_utf8_lossy(&sub[k]).replacen(
                            "\"disc\"",
                            "\"discriminant\"",
                            1,
                        );
                        sub[k] = text.into_bytes();
                    }
                    _ => {
                        let text = String::from_utf8_lossy(&sub[k]).replacen(
                            "\"t\":",
                            "\"t\":null,\"x_\":",
                            1,
                        );
                        sub[k] = text.into_bytes();
                    }
                }
            }
            let submission = sub.join(&b'\n');
            for rules in [None, *assignment] {
                if check_compare_bytes(reference, &submission, rules) {
                    graded += 1;
                }
            }
        }
    }
    // Both paths are exercised: byte soup is mostly refused, line edits mostly graded.
    assert!(
        runs > verdicts && verdicts > 0,
        "{verdicts} verdicts of {runs}"
    );
    assert!(
        graded > 500,
        "{graded} of 800 line-edited submissions graded"
    );
}
