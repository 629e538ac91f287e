//! The documentation's figures: every figure a page shows exists, and every figure under
//! `docs/figures/` is shown by some page (the rest the commands also write is listed in
//! `docs/figures/.gitignore` and not committed).

mod common;

use std::path::Path;

use common::repo;

/// The text of README.md and every page under docs/.
fn pages() -> String {
    let mut text = std::fs::read_to_string(repo("README.md")).unwrap();
    for entry in std::fs::read_dir(repo("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|x| x == "md") {
            text += &std::fs::read_to_string(path).unwrap();
        }
    }
    text
}

/// Figure files under `dir`, relative to docs/figures.
fn figures(dir: &Path, base: &Path, out: &mut Vec<String>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            figures(&path, base, out);
        } else if path.extension().is_some_and(|x| x == "png" || x == "svg") {
            let rel = path
                .strip_prefix(base)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push(rel);
        }
    }
}

#[test]
fn every_figure_shown_exists_and_every_committed_figure_is_shown() {
    let text = pages();
    // Shown: `figures/<dir>/<file>.png|svg` in a link or an image.
    let shown: Vec<&str> = text
        .match_indices("figures/")
        .filter_map(|(at, _)| {
            let rest = &text[at + "figures/".len()..];
            let end = rest.find([')', ' ', '`', ']', '\n', '"'])?;
            let path = &rest[..end];
            (path.ends_with(".png") || path.ends_with(".svg")).then_some(path)
        })
        .collect();
    assert!(shown.len() >= 10, "{shown:?}");
    for path in &shown {
        assert!(
            repo(&format!("docs/figures/{path}")).exists(),
            "a page shows docs/figures/{path}, which does not exist"
        );
    }
    // Not committed: the exact paths and bare names listed in docs/figures/.gitignore.
    let ignored: Vec<String> = std::fs::read_to_string(repo("docs/figures/.gitignore"))
        .unwrap()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    let is_ignored = |rel: &str| {
        ignored.iter().any(|pattern| {
            let name = rel.rsplit('/').next().unwrap_or(rel);
            match pattern.strip_prefix('*') {
                Some(ext) => rel.ends_with(ext),
                None if pattern.contains('/') => rel == pattern,
                None => name == pattern,
            }
        })
    };
    let mut all = Vec::new();
    let base = repo("docs/figures");
    figures(&base, &base, &mut all);
    for rel in all.iter().filter(|r| !is_ignored(r)) {
        assert!(
            shown.contains(&rel.as_str()),
            "docs/figures/{rel} is shown by no page: show it, or list it in docs/figures/.gitignore"
        );
    }
}

/// The book: docs/README.md lists the chapters in order, and each chapter ends with
/// links to the one before and the one after.
#[test]
fn the_chapters_link_in_the_order_of_the_contents() {
    let contents = std::fs::read_to_string(repo("docs/README.md")).unwrap();
    let chapters: Vec<&str> = contents
        .lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let numbered = l
                .split_once(". [")
                .filter(|(n, _)| n.parse::<u32>().is_ok())?;
            let (_, rest) = numbered;
            let link = rest.split_once("](")?.1;
            link.split_once(')').map(|(target, _)| target)
        })
        .collect();
    assert_eq!(
        chapters[..6],
        [
            "camera.md",
            "rays.md",
            "sphere.md",
            "slab2d.md",
            "slab3d.md",
            "render.md"
        ],
        "the lecture's order"
    );
    for (k, page) in chapters.iter().enumerate() {
        let text = std::fs::read_to_string(repo(&format!("docs/{page}"))).unwrap();
        let nav = text.trim_end().lines().last().unwrap();
        assert!(nav.contains("[Contents](README.md)"), "{page}: {nav}");
        if k > 0 {
            assert!(
                nav.contains(&format!("]({})", chapters[k - 1])),
                "{page}: {nav}"
            );
        }
        if k + 1 < chapters.len() {
            assert!(
                nav.contains(&format!("]({}) →", chapters[k + 1])),
                "{page}: {nav}"
            );
        }
    }
}

/// The runs of `tracer figures` are the commands the pages print, one for one: a page
/// cannot show a command whose figure `tracer figures` does not make, and no run makes
/// a figure that no page explains. Every figure a run keeps is shown by a page, and
/// every figure a page shows (but the report's, a measurement) is kept by a run.
#[test]
fn the_figure_runs_are_the_commands_the_pages_print() {
    let text = pages();
    let mut printed: Vec<String> = text
        .lines()
        .filter_map(|l| {
            let at = l.find("cargo run --release -- ")?;
            let cmd = l[at..].split('`').next().unwrap();
            let cmd = cmd.split('#').next().unwrap().trim();
            (cmd.contains("--out docs/figures/") && !cmd.contains(" report "))
                .then(|| cmd.to_string())
        })
        .collect();
    printed.sort();
    printed.dedup();
    let mut runs: Vec<String> = tracer::doc_figures::RUNS
        .iter()
        .map(|r| r.command())
        .collect();
    runs.sort();
    assert_eq!(
        printed, runs,
        "the pages' commands and tracer figures' runs"
    );
    for run in tracer::doc_figures::RUNS {
        for name in run.keep.iter().filter(|n| n.ends_with(".png")) {
            let path = format!("figures/{}/{name}", run.dir);
            assert!(text.contains(&path), "{path} is kept but shown by no page");
        }
    }
    for (at, _) in text.match_indices("figures/") {
        let rest = &text[at + "figures/".len()..];
        let Some(end) = rest.find([')', ' ', '`', ']', '\n', '"']) else {
            continue;
        };
        let path = &rest[..end];
        if !path.ends_with(".png") || path.starts_with("report/") {
            continue;
        }
        let (dir, name) = path.split_once('/').unwrap();
        assert!(
            tracer::doc_figures::RUNS
                .iter()
                .any(|r| r.dir == dir && r.keep.contains(&name)),
            "a page shows figures/{path}, which no run of tracer figures keeps"
        );
    }
}

/// The committed figures are what the tracer makes today, bit for bit (`tracer
/// figures --check` from the repository's root).
#[test]
fn committed_figures_are_what_tracer_figures_makes() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["figures", "--check"])
        .current_dir(repo(""))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "run `cargo run --release -- figures` and commit the result:\n{}",
        common::stderr(&o)
    );
}

/// `tracer figures --out DIR` writes the kept files and nothing else; a second run
/// finds nothing to write; `--check` names a figure that differs, exits 1 and leaves it
/// as it was.
#[test]
fn tracer_figures_writes_the_kept_files_only_and_checks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
            .arg("figures")
            .args(args)
            .arg("--out")
            .arg(&out)
            .current_dir(repo(""))
            .output()
            .unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let mut written = Vec::new();
    for sub in std::fs::read_dir(&out).unwrap() {
        let sub = sub.unwrap().path();
        for f in std::fs::read_dir(&sub).unwrap() {
            let f = f.unwrap().path();
            written.push(format!(
                "{}/{}",
                sub.file_name().unwrap().to_string_lossy(),
                f.file_name().unwrap().to_string_lossy()
            ));
        }
    }
    written.sort();
    let mut kept: Vec<String> = tracer::doc_figures::RUNS
        .iter()
        .flat_map(|r| r.keep.iter().map(move |k| format!("{}/{k}", r.dir)))
        .collect();
    kept.sort();
    assert_eq!(written, kept);

    let again = run(&[]);
    assert!(
        common::stderr(&again).contains("all as the tracer makes them"),
        "{}",
        common::stderr(&again)
    );
    // Run from elsewhere, the runs' scenes are missing: exit 2 before anything is made.
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["figures", "--out", "figs"])
        .current_dir(&elsewhere)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("repository's root"),
        "{}",
        common::stderr(&o)
    );
    assert_eq!(
        std::fs::read_dir(&elsewhere).unwrap().count(),
        0,
        "nothing written"
    );

    let victim = out.join("slab2d/slab2d.intervals.png");
    std::fs::write(&victim, b"not a figure").unwrap();
    let check = run(&["--check"]);
    assert_eq!(check.status.code(), Some(1), "{}", common::stderr(&check));
    assert!(common::stderr(&check).contains("slab2d.intervals.png"));
    assert_eq!(std::fs::read(&victim).unwrap(), b"not a figure");
}

/// Every page under `docs/` (assignments included) and the README, each with its name.
fn each_page() -> Vec<(String, String)> {
    let mut out = vec![(
        "README.md".to_string(),
        std::fs::read_to_string(repo("README.md")).unwrap(),
    )];
    for dir in ["docs", "docs/assignments"] {
        let mut paths: Vec<_> = std::fs::read_dir(repo(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "md"))
            .collect();
        paths.sort();
        for p in paths {
            out.push((
                p.strip_prefix(repo("")).unwrap().display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            ));
        }
    }
    out
}

/// A number written in words or digits.
fn count_word(w: &str) -> Option<usize> {
    let words = [
        "no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    words
        .iter()
        .position(|x| *x == w.to_lowercase())
        .or_else(|| w.parse().ok())
}

/// What the docs say about a scene is what the scene is: in every sentence that names
/// one scene file, a size `W × H` is its resolution and "N spheres" / "N boxes" its
/// counts; and the distances the pages quote are the scenes' (explicit list below).
#[test]
fn the_numbers_the_docs_quote_about_a_scene_are_the_scenes() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for (page, text) in each_page() {
        // Sentences: split at a full stop followed by a space or line break, or a blank
        // line; code blocks are commands, not claims.
        let mut prose = String::new();
        let mut code = false;
        for line in text.lines() {
            if line.starts_with("```") {
                code = !code;
                prose.push('\n');
                continue;
            }
            if !code {
                prose += line;
                prose.push('\n');
            }
        }
        for sentence in prose.split(". ").flat_map(|s| s.split("\n\n")) {
            let sentence = sentence.replace('\n', " ");
            let scenes: Vec<&str> = sentence
                .split('`')
                .filter(|w| w.starts_with("scenes/") && w.ends_with(".toml"))
                .collect();
            let mut distinct = scenes.clone();
            distinct.sort();
            distinct.dedup();
            let [scene] = distinct[..] else { continue };
            let s = tracer::scene::Scene::load(Some(&repo(scene))).unwrap();
            let words: Vec<&str> = sentence
                .split(|c: char| c.is_whitespace() || ",;:()".contains(c))
                .filter(|w| !w.is_empty())
                .collect();
            for k in 0..words.len() {
                // `W × H` (pixels, or an image): the scene's resolution.
                if k + 2 < words.len()
                    && words[k + 1] == "×"
                    && let (Ok(w), Ok(h)) = (words[k].parse::<u32>(), words[k + 2].parse::<u32>())
                {
                    checked += 1;
                    if [w, h] != s.camera.resolution {
                        problems.push(format!(
                            "{page}: {scene} is {:?}, the page says {w} × {h}: {sentence}",
                            s.camera.resolution
                        ));
                    }
                }
                // "two spheres", "three boxes".
                if k + 1 < words.len()
                    && let Some(n) = count_word(words[k])
                {
                    let noun = words[k + 1].trim_end_matches('.');
                    let actual = match noun {
                        "sphere" | "spheres" => Some(s.spheres.len()),
                        "box" | "boxes" => Some(s.boxes.len()),
                        _ => None,
                    };
                    if let Some(actual) = actual {
                        checked += 1;
                        if n != actual {
                            problems.push(format!(
                                "{page}: {scene} has {actual} {noun}, the page says {n}: {sentence}"
                            ));
                        }
                    }
                }
            }
        }
    }
    // The distances the pages quote, each against its scene.
    let scene = |name: &str| tracer::scene::Scene::load(Some(&repo(name))).unwrap();
    let far_eye = scene("scenes/far_eye.toml");
    let far_sphere = scene("scenes/far_sphere.toml");
    let huge = scene("scenes/huge_sphere.toml");
    let eye_at = (far_eye.camera.eye.length().log10() - 5.0).abs() < 0.01;
    let sphere_at = ((far_sphere.spheres[0].center - far_sphere.camera.eye)
        .length()
        .log10()
        - 4.0)
        .abs()
        < 0.01;
    let facts: [(&str, bool); 6] = [
        ("eye 10⁵ units from the origin", eye_at),
        ("eye 1e5 from the origin", eye_at),
        ("sphere 10⁴ units away", sphere_at),
        (
            "unit sphere 1e4 away",
            sphere_at && far_sphere.spheres[0].radius == 1.0,
        ),
        ("a sphere of radius 1e5", huge.spheres[0].radius == 1e5),
        (
            "eye 1 unit above",
            (huge.camera.eye - huge.spheres[0].center).length() - huge.spheres[0].radius == 1.0,
        ),
    ];
    let all: String = each_page()
        .into_iter()
        .map(|(_, t)| t.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join(" ");
    for (claim, holds) in facts {
        assert!(all.contains(claim), "no page says {claim:?} any more");
        checked += 1;
        if !holds {
            problems.push(format!("the docs say {claim:?}, the scene does not"));
        }
    }
    assert!(checked >= 12, "only {checked} claims checked");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
