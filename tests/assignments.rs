//! The assignments' handouts (docs/assignments/), followed literally: every command
//! they print runs; a student's solution written from the handout alone (tests/students/,
//! which never uses the tracer) passes the handout's own grading command; each of the
//! lecture's usual mistakes fails it, named; a malformed submission fails or is refused
//! with its reason; and `tracer grade` gives a class its score sheet.
#![cfg(unix)]

mod common;
#[path = "students/mod.rs"]
mod students;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::repo;
use students::Mistake;

/// The handouts, in order.
fn handouts() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(repo("docs/assignments"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(|c: char| c.is_ascii_digit())
        })
        .collect();
    out.sort();
    out
}

/// The commands of a handout's ```sh blocks, in order (comments skipped); under
/// `heading` only, when one is given.
fn commands_under(handout: &Path, heading: Option<&str>) -> Vec<String> {
    let text = std::fs::read_to_string(handout).unwrap();
    let mut out = Vec::new();
    let (mut inside, mut here) = (false, heading.is_none());
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            here = heading.is_none_or(|want| h == want);
        } else if line.starts_with("```sh") {
            inside = true;
        } else if line.starts_with("```") {
            inside = false;
        } else if inside && here && !line.trim().is_empty() && !line.starts_with('#') {
            out.push(line.trim().to_string());
        }
    }
    out
}

/// The text of a handout's section.
fn section(handout: &Path, heading: &str) -> String {
    let text = std::fs::read_to_string(handout).unwrap();
    let start = text
        .find(&format!("## {heading}\n"))
        .unwrap_or_else(|| panic!("{} has no {heading}", handout.display()));
    let rest = &text[start + heading.len() + 4..];
    rest[..rest.find("\n## ").unwrap_or(rest.len())].to_string()
}

/// Run `cmd` with `sh` in `dir`, `tracer` being the binary under test.
fn sh(dir: &Path, cmd: &str) -> std::process::Output {
    let bin = Path::new(env!("CARGO_BIN_EXE_tracer")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    Command::new("sh")
        .args(["-c", cmd])
        .env("PATH", path)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// A work directory with the repository's scenes in it, as the handouts expect.
fn workdir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(repo("scenes"), dir.path().join("scenes")).unwrap();
    dir
}

/// The assignment's number, from its handout's name (`3-sphere.md`).
fn number(handout: &Path) -> u32 {
    handout.file_name().unwrap().to_string_lossy()[..1]
        .parse()
        .unwrap()
}

/// The scene a handout's reference command reads.
fn scene_of(cmd: &str) -> String {
    let words: Vec<&str> = cmd.split_whitespace().collect();
    let k = words.iter().position(|w| *w == "--scene").unwrap();
    std::fs::read_to_string(repo(words[k + 1])).unwrap()
}

/// A student's submission for assignment `n`: their own program's output.
fn solution(n: u32, scene: &str, mistakes: &[Mistake]) -> Vec<u8> {
    students::submission(n, scene, mistakes, n == 6)
}

/// JSON Lines, each line changed by `f` (a line `f` makes `None` is dropped).
fn each_line(text: &[u8], f: impl Fn(serde_json::Value) -> Option<serde_json::Value>) -> Vec<u8> {
    String::from_utf8_lossy(text)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .filter_map(|l| f(serde_json::from_str(l).unwrap()))
        .map(|v| format!("{v}\n"))
        .collect::<String>()
        .into_bytes()
}

/// The handout's reference commands (everything before its grading), run in `dir`.
fn make_reference(dir: &Path, handout: &Path) {
    for cmd in commands_under(handout, Some("Make the reference")) {
        let o = sh(dir, &cmd);
        assert!(o.status.success(), "{cmd}\n{}", common::stderr(&o));
    }
}

/// The lecture's usual mistakes that change what assignment `n` asks for, each with
/// the words the grader must name it by.
fn mistakes_of(n: u32) -> Vec<(Mistake, &'static str)> {
    let frame = [
        (Mistake::UvSwapped, "likely mistake: u and v are swapped"),
        (
            Mistake::UNotNormalised,
            "likely mistake: u is not normalised",
        ),
        (Mistake::NFlipped, "likely mistake: n points the wrong way"),
        (
            Mistake::CrossOrder,
            "likely mistake: the cross product is the wrong way round",
        ),
    ];
    let ray = [
        (Mistake::HalfPixel, "likely mistake: a half-pixel offset"),
        (
            Mistake::RowsFromTop,
            "likely mistake: rows counted from the top: your row j is the reference's row Y−1−j",
        ),
    ];
    let mut out: Vec<(Mistake, &str)> = frame.to_vec();
    match n {
        1 => {}
        2 | 4 => out.extend(ray),
        3 => {
            out.extend(ray);
            out.push((Mistake::LargerRoot, "likely mistake: the larger root kept"));
        }
        5 => {
            out.extend(ray);
            out.push((
                Mistake::NoTfarCheck,
                "likely mistake: a box behind the eye is hit: you test tnear ≤ tfar without tfar ≥ 0",
            ));
        }
        7 => {
            out.extend(ray);
            out.extend([
                (
                    Mistake::NormalByA,
                    "likely mistake: the normal mapped by A, like a tangent",
                ),
                (Mistake::DObjectNormalised, "likely mistake: D′ normalised"),
                (
                    Mistake::NoTranslation,
                    "likely mistake: the translation forgotten",
                ),
                (
                    Mistake::ForwardMap,
                    "likely mistake: the ray mapped by M instead of M⁻¹",
                ),
            ]);
        }
        // Shadow rays: from p itself some rays hit their own surface. (A fixed
        // epsilon passes here; the bonus's tiny scene fails it.)
        8 => return vec![(Mistake::NoOffset, "likely mistake: shadow acne")],
        // The image: some mistakes have a name, others only show as wrong pixels.
        6 => {
            return vec![
                (Mistake::UvSwapped, "BEYOND the tolerance"),
                (Mistake::UNotNormalised, "BEYOND the tolerance"),
                (Mistake::NFlipped, "BEYOND the tolerance"),
                (
                    Mistake::CrossOrder,
                    "likely mistake: the image is turned 180°",
                ),
                (
                    Mistake::RowsFromTop,
                    "likely mistake: the image is upside down",
                ),
                (Mistake::LargerRoot, "BEYOND the tolerance"),
                (Mistake::NoTfarCheck, "BEYOND the tolerance"),
            ];
        }
        _ => unreachable!(),
    }
    out
}

/// Every handout, followed literally: its reference and grading commands run as
/// printed; an independent student solution passes; each usual mistake fails with its
/// name; a submission missing a required key, with a misspelt key, empty, or cut short
/// fails (or, cut short, is refused) with its reason.
#[test]
fn every_handout_passes_a_right_solution_and_fails_each_usual_mistake() {
    let handouts = handouts();
    assert_eq!(
        handouts.len(),
        8,
        "one handout per lecture step, the first lab's, and the shadow rays'"
    );
    for handout in &handouts {
        let n = number(handout);
        let name = handout.file_name().unwrap().to_string_lossy().to_string();
        let dir = workdir();
        std::fs::create_dir_all(dir.path().join("submission")).unwrap();
        make_reference(dir.path(), handout);
        let reference_cmd = commands_under(handout, Some("Make the reference"))
            .into_iter()
            .find(|c| c.contains("--scene"))
            .unwrap();
        let scene = scene_of(&reference_cmd);
        let grade = commands_under(handout, Some("Grade"));
        assert_eq!(grade.len(), 1, "{name}: one grading command");
        let grade = &grade[0];
        assert!(
            grade.ends_with(&format!("--assignment {n}")),
            "{name}: {grade} grades by the assignment's rules"
        );
        let file = grade.split_whitespace().nth(3).unwrap().to_string();
        let run = |bytes: &[u8]| {
            std::fs::write(dir.path().join(&file), bytes).unwrap();
            sh(dir.path(), grade)
        };
        // The right solution passes.
        let right = solution(n, &scene, &[]);
        let o = run(&right);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{name}: a right solution fails: {grade}\n{}{}",
            common::stdout(&o),
            common::stderr(&o)
        );
        // A student who computes in `float` passes too, as the handouts say.
        if n <= 5 {
            let o = run(&students::float::submission(n, &scene));
            assert_eq!(
                o.status.code(),
                Some(0),
                "{name}: a right solution in float fails: {grade}\n{}{}",
                common::stdout(&o),
                common::stderr(&o)
            );
        }
        // Each usual mistake fails, named.
        for (mistake, words) in mistakes_of(n) {
            let o = run(&solution(n, &scene, &[mistake]));
            let out = common::stdout(&o);
            assert_eq!(
                o.status.code(),
                Some(1),
                "{name}: {mistake:?} passes:\n{out}"
            );
            assert!(
                out.contains(words),
                "{name}: {mistake:?} is not named {words:?}:\n{out}"
            );
        }
        // The labs' t > 0.001 gives the same shadows on a scene of ordinary size.
        if n == 8 {
            let o = run(&solution(8, &scene, &[Mistake::FixedEpsilon]));
            assert_eq!(o.status.code(), Some(0), "{}", common::stdout(&o));
        }
        // Mistakes that change nothing the assignment asks for pass (the camera frame
        // has no pixel offset or row order).
        if n == 1 {
            for m in [Mistake::HalfPixel, Mistake::RowsFromTop] {
                assert_eq!(run(&solution(n, &scene, &[m])).status.code(), Some(0));
            }
        }
        if n == 6 {
            continue;
        }
        // A required key left out of every line fails, named.
        let key = match n {
            1 => ("camera", "L"),
            2 => ("ray", "direction_lecture"),
            4 => ("objects", "y"),
            8 => ("render", "blocked_by"),
            _ => ("objects", "t"),
        };
        let drop_key = |mut v: serde_json::Value| {
            if n == 8 {
                // Each light's blocker, on every line that hits.
                if let Some(lights) = v["render"]["lit"]["lights"].as_array_mut() {
                    for l in lights {
                        l.as_object_mut().unwrap().remove("blocked_by");
                    }
                }
                return Some(v);
            }
            match &mut v[key.0] {
                serde_json::Value::Array(list) => {
                    for o in list {
                        o.as_object_mut().unwrap().remove(key.1);
                    }
                }
                o => {
                    o.as_object_mut().unwrap().remove(key.1);
                }
            }
            Some(v)
        };
        let o = run(&each_line(&right, drop_key));
        let out = common::stdout(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: without {key:?}:\n{out}");
        assert!(
            out.contains(&format!(".{} is required and missing", key.1)),
            "{name}: {out}"
        );
        // A misspelt key fails with the right name suggested.
        let (wrong, right_name) = match n {
            1 => ("Ll", "L"),
            2 => ("direction_lectur", "direction_lecture"),
            3 => ("cprime", "c_prime"),
            4 => ("Y", "y"),
            7 => ("D_objet", "D_object"),
            8 => ("blocked_bye", "blocked_by"),
            _ => ("tfarr", "tfar"),
        };
        let misspelt = String::from_utf8(right.clone())
            .unwrap()
            .replace(&format!("\"{right_name}\":"), &format!("\"{wrong}\":"));
        let o = run(misspelt.as_bytes());
        let out = common::stdout(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: misspelt:\n{out}");
        assert!(
            out.contains(&format!("did you mean `{right_name}`?")),
            "{name}: {out}"
        );
        // An empty file fails, and says so.
        let o = run(b"");
        assert_eq!(o.status.code(), Some(1), "{name}: empty");
        assert!(common::stdout(&o).contains("it is empty"), "{name}");
        // A last line cut short is refused, at its line.
        let cut = &right[..right.len() - 20];
        let lines = cut.iter().filter(|&&b| b == b'\n').count() + 1;
        let o = run(cut);
        assert_eq!(o.status.code(), Some(2), "{name}: cut short");
        let err = common::stderr(&o);
        assert!(
            err.contains(&format!(
                ":{lines}:1: the value that starts here never ends"
            )) && err.contains("cut short"),
            "{name}: {err}"
        );
    }
}

/// The bonus commands of every handout run, and a student's own bonus submission is
/// graded by them: right where the student's arithmetic is right, wrong where the
/// handout says the lecture's arithmetic fails.
#[test]
fn the_bonus_commands_grade_a_students_bonus() {
    let dir = workdir();
    let d = dir.path();
    std::fs::create_dir_all(d.join("submission")).unwrap();
    std::fs::create_dir_all(d.join("ref")).unwrap();
    for handout in handouts() {
        for cmd in commands_under(&handout, Some("Bonus: hard cases")) {
            if cmd.starts_with("tracer compare") {
                continue;
            }
            let o = sh(d, &cmd);
            assert!(o.status.success(), "{cmd}\n{}", common::stderr(&o));
        }
    }
    let scene = |p: &str| std::fs::read_to_string(repo(p)).unwrap();
    let keep = |pixels: &'static [[u64; 2]], f: fn(serde_json::Value) -> serde_json::Value| {
        move |v: serde_json::Value| {
            let p = [v["pixel"][0].as_u64()?, v["pixel"][1].as_u64()?];
            pixels.contains(&p).then(|| f(v))
        }
    };
    let t_only = |mut v: serde_json::Value| {
        for o in v["objects"].as_array_mut().unwrap() {
            let keep = serde_json::json!({"index": o["index"], "t": o["t"]});
            *o = keep;
        }
        v
    };
    // Assignment 1: the frame of an eye 1e5 away is right in doubles.
    let a1 = solution(1, &scene("scenes/far_eye.toml"), &[]);
    std::fs::write(d.join("submission/a1-far.json"), a1).unwrap();
    // Assignment 2: the camera-space direction (a student's s − e in doubles is as good).
    let a2 = each_line(
        &solution(2, &scene("scenes/far_eye.toml"), &[]),
        keep(
            &[[100, 100], [101, 100]],
            |v| serde_json::json!({"pixel": v["pixel"], "ray": {"direction": v["ray"]["direction_lecture"]}}),
        ),
    );
    std::fs::write(d.join("submission/a2-far.jsonl"), a2).unwrap();
    // Assignment 3: t of the far sphere's centre pixel, right in doubles.
    let a3 = each_line(
        &solution(3, &scene("scenes/far_sphere.toml"), &[]),
        keep(&[[160, 120]], t_only),
    );
    std::fs::write(d.join("submission/a3-far.jsonl"), a3).unwrap();
    // Assignment 5: the lecture's strict tnear ≤ tfar misses the corner of (2, 1).
    let a5 = each_line(
        &solution(5, &scene("scenes/assignments/bonus_corner.toml"), &[]),
        keep(&[[2, 2], [2, 1]], t_only),
    );
    std::fs::write(d.join("submission/a5-corner.jsonl"), a5).unwrap();
    // Assignment 7: the flat ellipsoid's normal, right by the inverse transpose.
    let a7 = each_line(
        &solution(7, &scene("scenes/assignments/bonus_flat.toml"), &[]),
        keep(&[[3, 3]], |mut v| {
            for o in v["objects"].as_array_mut().unwrap() {
                *o = serde_json::json!({"index": o["index"], "normal": o["normal"]});
            }
            v
        }),
    );
    std::fs::write(d.join("submission/a7-flat.jsonl"), a7).unwrap();
    // Assignment 8: the tiny scene's shadows, right with the derived offset.
    let tiny = scene("scenes/assignments/bonus_shadow_tiny.toml");
    std::fs::write(d.join("submission/a8-tiny.jsonl"), solution(8, &tiny, &[])).unwrap();
    for handout in handouts() {
        for cmd in commands_under(&handout, Some("Bonus: hard cases")) {
            if !cmd.starts_with("tracer compare") {
                continue;
            }
            let o = sh(d, &cmd);
            let out = common::stdout(&o);
            if cmd.contains("a5-corner") {
                assert_eq!(o.status.code(), Some(1), "{cmd}\n{out}");
                assert!(
                    out.contains("pixel (2,1): objects[0].t differs: expected 5"),
                    "{cmd}\n{out}"
                );
            } else {
                assert_eq!(
                    o.status.code(),
                    Some(0),
                    "{cmd}\n{out}{}",
                    common::stderr(&o)
                );
            }
        }
    }
    // The labs' fixed epsilon passes assignment 8's scene but leaks every shadow of the
    // tiny one, and is named.
    let grade = commands_under(
        &repo("docs/assignments/8-shadow.md"),
        Some("Bonus: hard cases"),
    )
    .into_iter()
    .find(|c| c.starts_with("tracer compare"))
    .unwrap();
    std::fs::write(
        d.join("submission/a8-tiny.jsonl"),
        solution(8, &tiny, &[Mistake::FixedEpsilon]),
    )
    .unwrap();
    let o = sh(d, &grade);
    let out = common::stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{grade}\n{out}");
    assert!(
        out.contains("likely mistake: light leaks"),
        "{grade}\n{out}"
    );
}

/// What each handout asks students to submit is what its grading requires: every
/// required quantity of `--assignment N` is named in the handout's "What to submit",
/// and the file it names is the one its grading command reads.
#[test]
fn each_handout_asks_for_what_its_grading_requires() {
    for handout in handouts() {
        let n = number(&handout);
        let a = tracer::compare::assignment::assignment(n).unwrap();
        assert_eq!(
            handout.file_name().unwrap().to_string_lossy(),
            a.handout,
            "assignment {n}'s handout"
        );
        let submit = section(&handout, "What to submit");
        for q in a.require {
            let key = q.rsplit('.').next().unwrap();
            assert!(
                submit.contains(&format!("`{key}`")),
                "{}: requires {q} but does not ask for `{key}`",
                a.handout
            );
        }
        assert!(
            submit.contains(&format!("`submission/{}`", a.file)),
            "{}: asks for another file than {}",
            a.handout,
            a.file
        );
        let reference = commands_under(&handout, Some("Make the reference"));
        assert!(
            reference.iter().any(|c| c.contains(a.scene)),
            "{}: its reference is not made from {}",
            a.handout,
            a.scene
        );
    }
}

/// The handouts do not print the answers: no number of a reference trace appears in
/// them (the eye, the scene's inputs and the tolerances may).
#[test]
fn handouts_do_not_print_the_answers() {
    for handout in handouts() {
        let dir = workdir();
        std::fs::create_dir_all(dir.path().join("submission")).unwrap();
        make_reference(dir.path(), &handout);
        let text = std::fs::read_to_string(&handout).unwrap();
        for cmd in commands_under(&handout, Some("Make the reference")) {
            let Some((_, out)) = cmd.rsplit_once('>') else {
                continue;
            };
            let first = std::fs::read_to_string(dir.path().join(out.trim())).unwrap();
            let v: serde_json::Value = serde_json::from_str(first.lines().next().unwrap()).unwrap();
            for key in ["n", "u", "v", "C", "L"] {
                for x in v["camera"][key].as_array().unwrap() {
                    let x = x.as_f64().unwrap();
                    if x.fract() != 0.0 {
                        let shown = format!("{x:.4}");
                        assert!(
                            !text.contains(&shown[..shown.len() - 1]),
                            "{} prints {key} ({shown})",
                            handout.display()
                        );
                    }
                }
            }
        }
    }
}

/// `tracer grade` grades a class: a right, a wrong, a broken and a missing submission,
/// a file submitted on its own; the table, the CSV and the JSON agree.
#[test]
fn tracer_grade_gives_a_class_its_score_sheet() {
    let dir = workdir();
    let d = dir.path();
    let a3 = repo("docs/assignments/3-sphere.md");
    std::fs::create_dir_all(d.join("submission")).unwrap();
    make_reference(d, &a3);
    let scene = std::fs::read_to_string(repo("scenes/assignments/a3_sphere.toml")).unwrap();
    let class = d.join("class");
    for (who, bytes) in [
        ("alice", Some(solution(3, &scene, &[]))),
        ("bob", Some(solution(3, &scene, &[Mistake::RowsFromTop]))),
        ("carol", Some(b"{\"pixel\": [0, ".to_vec())),
        ("dave", None),
    ] {
        std::fs::create_dir_all(class.join(who)).unwrap();
        if let Some(b) = bytes {
            std::fs::write(class.join(who).join("a3.jsonl"), b).unwrap();
        }
    }
    std::fs::write(class.join("dave/notes.txt"), "I ran out of time").unwrap();
    // Erin hands in her file itself, named as her learning platform names it.
    std::fs::write(class.join("erin.jsonl"), solution(3, &scene, &[])).unwrap();
    let o = sh(
        d,
        "tracer grade ref/a3.jsonl class --assignment 3 --out grades",
    );
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let table = common::stdout(&o);
    let row = |who: &str| {
        table
            .lines()
            .find(|l| l.starts_with(who))
            .unwrap_or_else(|| panic!("no row for {who}:\n{table}"))
            .to_string()
    };
    assert!(
        row("alice").contains("pass") && row("alice").contains("192/192"),
        "{table}"
    );
    assert!(
        row("erin").contains("pass") && row("erin").contains("192/192"),
        "{table}"
    );
    assert!(
        row("bob").contains("FAIL") && row("bob").contains("rows counted from the top"),
        "{table}"
    );
    assert!(
        row("carol").contains("ERROR") && row("carol").contains("a3.jsonl:1:1:"),
        "{table}"
    );
    assert!(
        row("dave").contains("ERROR") && row("dave").contains("no submission: no a3.jsonl"),
        "{table}"
    );
    assert!(
        common::stderr(&o).contains("5 students — 2 pass, 1 FAIL, 2 ERROR"),
        "{}",
        common::stderr(&o)
    );
    // The sheet a grade book imports.
    let csv = std::fs::read_to_string(d.join("grades/grades.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("student,result,score,total,reason,file"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 5, "{csv}");
    assert!(rows[0].starts_with("alice,pass,192,192,,"), "{csv}");
    assert!(rows[1].starts_with("bob,FAIL,"), "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("grades/grades.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["counts"],
        serde_json::json!({"pass": 2, "fail": 1, "error": 2})
    );
    assert_eq!(json["students"][1]["student"], "bob");
    assert_eq!(json["students"][1]["total"], 192);
    assert!(json["students"][1]["score"].as_u64().unwrap() < 192);
    // Every pass: exit 0.
    let solo = d.join("solo");
    std::fs::create_dir_all(solo.join("alice")).unwrap();
    std::fs::write(solo.join("alice/a3.jsonl"), solution(3, &scene, &[])).unwrap();
    let o = sh(
        d,
        "tracer grade ref/a3.jsonl solo --assignment 3 --out grades",
    );
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
    // The image of assignment 6: the reason is the share over and the worst pixel.
    let a6 = repo("docs/assignments/6-render.md");
    make_reference(d, &a6);
    let scene6 = std::fs::read_to_string(repo("scenes/assignments/a6_render.toml")).unwrap();
    let pics = d.join("pics");
    std::fs::create_dir_all(pics.join("frank")).unwrap();
    std::fs::write(
        pics.join("frank/render.ppm"),
        solution(6, &scene6, &[Mistake::NFlipped]),
    )
    .unwrap();
    let o = sh(
        d,
        "tracer grade ref/a6/render.png pics --assignment 6 --out grades6",
    );
    let table = common::stdout(&o);
    assert!(
        table.contains("FAIL") && table.contains("% allowed); worst pixel (i, j) = ("),
        "{table}"
    );
    // A class folder that is not there, or holds nobody: exit 2, said.
    let o = sh(d, "tracer grade ref/a3.jsonl nobody --assignment 3");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("nobody: no such class folder"),
        "{}",
        common::stderr(&o)
    );
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let o = sh(d, "tracer grade ref/a3.jsonl empty --assignment 3");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("the class is empty"),
        "{}",
        common::stderr(&o)
    );
}

/// A class folder as it comes off a learning platform or an archive, and an instructor's
/// slips: a link to the reference or out of the class, macOS's `__MACOSX`, a pipe, a
/// stray `bob.txt`, `a3.jsonl.txt`, the file one folder down, a folder and a file of one
/// name; `--out` inside the class or over the reference; no requirement for traces.
#[test]
fn tracer_grade_holds_on_odd_class_folders() {
    let dir = workdir();
    let d = dir.path();
    std::fs::create_dir_all(d.join("submission")).unwrap();
    make_reference(d, &repo("docs/assignments/3-sphere.md"));
    let scene = std::fs::read_to_string(repo("scenes/assignments/a3_sphere.toml")).unwrap();
    let right = solution(3, &scene, &[]);
    let class = d.join("class");
    let put = |rel: &str, bytes: &[u8]| {
        let p = class.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    };
    put("alice/a3.jsonl", &right);
    put("gina/a3.jsonl.txt", &right);
    put("frank/submission/a3.jsonl", &right);
    put("hal.jsonl", &right);
    put("hal/a3.jsonl", &right);
    put("bob.txt", &right);
    put("__MACOSX/alice/._a3.jsonl", b"\x00\x05\x16\x07");
    std::fs::create_dir_all(class.join("eve")).unwrap();
    std::os::unix::fs::symlink(d.join("ref/a3.jsonl"), class.join("eve/a3.jsonl")).unwrap();
    std::fs::create_dir_all(class.join("mallory")).unwrap();
    std::fs::write(d.join("elsewhere.jsonl"), &right).unwrap();
    std::os::unix::fs::symlink(d.join("elsewhere.jsonl"), class.join("mallory/a3.jsonl")).unwrap();
    let fifo = class.join("pipe.jsonl");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let o = sh(
        d,
        "tracer grade ref/a3.jsonl class --assignment 3 --out grades",
    );
    let (table, err) = (common::stdout(&o), common::stderr(&o));
    let row = |who: &str| {
        table
            .lines()
            .find(|l| l.split_whitespace().next() == Some(who))
            .unwrap_or_else(|| panic!("no row for {who}:\n{table}\n{err}"))
            .to_string()
    };
    for who in ["alice", "gina", "frank", "hal", "hal.jsonl"] {
        assert!(row(who).contains("pass"), "{who}:\n{table}");
    }
    assert!(
        row("eve").contains("ERROR") && row("eve").contains("the reference itself"),
        "{table}"
    );
    assert!(
        row("mallory").contains("ERROR")
            && row("mallory").contains("a link out of the student's folder"),
        "{table}"
    );
    assert!(!table.contains("__MACOSX"), "{table}");
    assert!(
        err.contains("not graded: 2 in the class folder are")
            && err.contains("bob.txt")
            && err.contains("pipe.jsonl"),
        "{err}"
    );
    assert!(
        err.contains("7 students — 5 pass, 0 FAIL, 2 ERROR"),
        "{err}"
    );
    // The instructor's slips: refused before any work.
    for (cmd, want) in [
        (
            "tracer grade ref/a3.jsonl class --assignment 3 --out class/sheet",
            "inside the class folder",
        ),
        (
            "cp ref/a3.jsonl grades/grades.json && tracer grade grades/grades.json class --assignment 3 --out grades",
            "is one of the input files",
        ),
        (
            "tracer grade ref/a3.jsonl class --file a3.jsonl",
            "needs what every submission must carry",
        ),
    ] {
        let o = sh(d, cmd);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", common::stderr(&o));
        assert!(
            common::stderr(&o).contains(want),
            "{cmd}: {}",
            common::stderr(&o)
        );
    }
}
