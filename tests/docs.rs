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
