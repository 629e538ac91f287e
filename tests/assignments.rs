//! The assignments' handouts (docs/assignments/): every command they print runs; the
//! reference passes its own grading; a wrong submission fails, with the quantity named;
//! and scripts/grade.sh grades a class.
#![cfg(unix)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::repo;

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

/// Every command of a handout's ```sh blocks, in order (comments skipped).
fn commands(handout: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(handout).unwrap();
    let mut out = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        if line.starts_with("```sh") {
            inside = true;
        } else if line.starts_with("```") {
            inside = false;
        } else if inside && !line.trim().is_empty() && !line.starts_with('#') {
            out.push(line.trim().to_string());
        }
    }
    out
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

/// Write `reference` (a trace or a PNG) to `submission` as a student would: traces as
/// they are, a PNG as a binary PPM.
fn submit(reference: &Path, submission: &Path, wrong: bool) {
    std::fs::create_dir_all(submission.parent().unwrap()).unwrap();
    if submission.extension().is_some_and(|x| x == "ppm") {
        let mut img = image::open(reference).unwrap().to_rgb8();
        if wrong {
            for y in 10..30 {
                for x in 10..30 {
                    img.put_pixel(x, y, image::Rgb([255, 0, 255]));
                }
            }
        }
        let (w, h) = img.dimensions();
        let mut ppm = format!("P6\n{w} {h}\n255\n").into_bytes();
        ppm.extend_from_slice(img.as_raw());
        std::fs::write(submission, ppm).unwrap();
        return;
    }
    let text = std::fs::read_to_string(reference).unwrap();
    let mut lines: Vec<serde_json::Value> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    if wrong {
        // The pixel's point s off by a tenth (of its size, when that is over 1), in the
        // last trace: what a wrong pitch does.
        let last = lines.last_mut().unwrap();
        let x = last["ray"]["s"][0].as_f64().unwrap();
        last["ray"]["s"][0] = serde_json::json!(x + 0.1 * x.abs().max(1.0));
    }
    let out: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(submission, out).unwrap();
}

#[test]
fn every_handout_command_runs_and_grades_right_and_wrong() {
    let handouts = handouts();
    assert_eq!(handouts.len(), 6, "one handout per lecture step");
    for handout in &handouts {
        let name = handout.file_name().unwrap().to_string_lossy().to_string();
        let cmds = commands(handout);
        assert!(
            cmds.iter().any(|c| c.starts_with("tracer compare ")),
            "{name} has no grading command"
        );
        let dir = workdir();
        for cmd in &cmds {
            let words: Vec<&str> = cmd.split_whitespace().collect();
            if words[..2] == ["tracer", "compare"] {
                let (reference, submission) =
                    (dir.path().join(words[2]), dir.path().join(words[3]));
                // The reference passes its own grading…
                submit(&reference, &submission, false);
                let o = sh(dir.path(), cmd);
                assert_eq!(
                    o.status.code(),
                    Some(0),
                    "{name}: {cmd}\n{}{}",
                    common::stdout(&o),
                    common::stderr(&o)
                );
                // …and a wrong submission fails, naming what is wrong.
                submit(&reference, &submission, true);
                let o = sh(dir.path(), cmd);
                assert_eq!(
                    o.status.code(),
                    Some(1),
                    "{name}: {cmd}\n{}",
                    common::stdout(&o)
                );
                let out = common::stdout(&o);
                assert!(
                    out.contains("ray.s differs") || out.contains("BEYOND the tolerance"),
                    "{name}: {out}"
                );
            } else {
                let o = sh(dir.path(), cmd);
                assert!(o.status.success(), "{name}: {cmd}\n{}", common::stderr(&o));
            }
        }
    }
}

/// The handouts do not print the answers: no number of a reference trace appears in
/// them (the eye, the scene's inputs and the tolerances may).
#[test]
fn handouts_do_not_print_the_answers() {
    let dir = workdir();
    std::fs::create_dir(dir.path().join("ref")).unwrap();
    for handout in handouts() {
        let text = std::fs::read_to_string(&handout).unwrap();
        for cmd in commands(&handout)
            .iter()
            .filter(|c| c.contains("--pixels all >"))
        {
            assert!(sh(dir.path(), cmd).status.success());
            let out = cmd.rsplit('>').next().unwrap().trim();
            let first = std::fs::read_to_string(dir.path().join(out)).unwrap();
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

#[test]
fn grade_sh_grades_a_class() {
    let class = tempfile::tempdir().unwrap();
    let dir = workdir();
    let o = sh(
        dir.path(),
        "tracer --scene scenes/assignments/a2_rays.toml --precision f64 --pixels all > ref.jsonl",
    );
    assert!(o.status.success());
    submit(
        &dir.path().join("ref.jsonl"),
        &class.path().join("alice/a2.jsonl"),
        false,
    );
    submit(
        &dir.path().join("ref.jsonl"),
        &class.path().join("bob/a2.jsonl"),
        true,
    );
    std::fs::create_dir(class.path().join("carol")).unwrap();
    std::fs::write(class.path().join("carol/a2.jsonl"), "{\"pixel\": [0, ").unwrap();
    let o = Command::new("bash")
        .arg(repo("scripts/grade.sh"))
        .args(["2", class.path().to_str().unwrap()])
        .env("TRACER", env!("CARGO_BIN_EXE_tracer"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let table = common::stdout(&o);
    let row = |who: &str| {
        table
            .lines()
            .find(|l| l.starts_with(who))
            .unwrap_or("")
            .to_string()
    };
    assert!(
        row("alice").contains("pass") && row("alice").contains("48 of 48 pixels agree"),
        "{table}"
    );
    assert!(
        row("bob").contains("FAIL") && row("bob").contains("pixel (7,5): ray.s differs"),
        "{table}"
    );
    assert!(
        row("carol").contains("ERROR") && row("carol").contains("a2.jsonl:1:"),
        "{table}"
    );
}
