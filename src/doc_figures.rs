//! `tracer figures`: every figure the documentation shows, made again by the runs that
//! made it, bit for bit, and nothing else.
//!
//! [`RUNS`] is the list. Each entry is one ordinary `tracer` command line — the one the
//! page beside the figure prints, so a reader can make any figure alone — and the files
//! of that run which the docs keep (their figures, and the stage's JSON that says how
//! they were made). A run's files go first to a private scratch directory; only the kept
//! ones are copied into `--out`, each atomically, and only when their bytes changed. So
//! `tracer figures` writes exactly the committed figures, and `tracer figures --check`
//! says which committed figure differs from what the tracer makes today (exit 1).
//!
//! `tracer report`'s figures are not here: they are a measurement of this machine's
//! speed, different on every run (`tracer report --out docs/figures/report`).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::run::Config;

/// One documentation run: the flags of a `tracer` command line, the directory under
/// `docs/figures/` it writes, and the files of it that the docs keep.
#[derive(Clone, Copy, Debug)]
pub struct DocRun {
    /// The directory under the figures directory.
    pub dir: &'static str,
    /// The command line's flags, without `--out` (scene paths relative to the
    /// repository's root, where `tracer figures` runs).
    pub args: &'static [&'static str],
    /// The files kept.
    pub keep: &'static [&'static str],
}

impl DocRun {
    /// The command as the docs print it: `cargo run --release -- ARGS --out
    /// docs/figures/DIR`.
    pub fn command(&self) -> String {
        let mut words = vec!["cargo run --release --".to_string()];
        words.extend(self.args.iter().map(|a| a.to_string()));
        words.push(format!("--out docs/figures/{}", self.dir));
        words.join(" ")
    }
}

/// Every documentation run, in the book's order.
pub const RUNS: &[DocRun] = &[
    DocRun {
        dir: "camera",
        args: &["--stage", "camera", "--pixel", "480,360"],
        keep: &["camera.frustum.png", "camera.json"],
    },
    DocRun {
        dir: "camera-tiny",
        args: &[
            "--stage",
            "camera",
            "--scene",
            "scenes/tiny.toml",
            "--pixel",
            "3,2",
        ],
        keep: &["camera.frustum.png"],
    },
    DocRun {
        dir: "rays-tiny",
        args: &[
            "--stage",
            "rays",
            "--scene",
            "scenes/tiny.toml",
            "--pixel",
            "2,1",
        ],
        keep: &["rays.grid.png", "rays.json"],
    },
    DocRun {
        dir: "rays",
        args: &["--stage", "rays"],
        keep: &["rays.directions.png", "rays.json"],
    },
    DocRun {
        dir: "sphere",
        args: &["--stage", "sphere"],
        keep: &[
            "sphere.cases.png",
            "sphere.depth.png",
            "sphere.diagram.png",
            "sphere.json",
        ],
    },
    DocRun {
        dir: "sphere-far",
        args: &[
            "--stage",
            "sphere",
            "--scene",
            "scenes/far_sphere.toml",
            "--precision",
            "f32",
        ],
        keep: &[
            "sphere.cases.png",
            "sphere.cases_lecture.png",
            "sphere.json",
        ],
    },
    DocRun {
        dir: "sphere-huge",
        args: &[
            "--stage",
            "sphere",
            "--scene",
            "scenes/huge_sphere.toml",
            "--precision",
            "f32",
        ],
        keep: &["sphere.depth.png", "sphere.json"],
    },
    DocRun {
        dir: "slab2d",
        args: &["--stage", "slab2d"],
        keep: &["slab2d.intervals.png", "slab2d.json"],
    },
    DocRun {
        dir: "slab3d",
        args: &["--stage", "slab3d", "--pixel", "400,120"],
        keep: &["slab3d.faces.png", "slab3d.intervals.png", "slab3d.json"],
    },
    // The renders keep their images only: render.json holds timings.
    DocRun {
        dir: "render",
        args: &["--stage", "render"],
        keep: &["render.png"],
    },
    DocRun {
        dir: "render-facing",
        args: &["--stage", "render", "--scene", "scenes/default_facing.toml"],
        keep: &["render.png"],
    },
    DocRun {
        dir: "render-far-eye",
        args: &[
            "--stage",
            "render",
            "--scene",
            "scenes/far_eye.toml",
            "--precision",
            "f32",
        ],
        keep: &["render.png", "render.lecture.png"],
    },
    DocRun {
        dir: "transform",
        args: &["--stage", "transform", "--scene", "scenes/iv/ellipsoids.iv"],
        keep: &[
            "transform.spaces.png",
            "transform.normals.png",
            "transform.json",
        ],
    },
    DocRun {
        dir: "transform-teaching",
        args: &["--stage", "transform"],
        keep: &["transform.spaces.png"],
    },
    DocRun {
        dir: "render-far-sphere",
        args: &[
            "--stage",
            "render",
            "--scene",
            "scenes/far_sphere.toml",
            "--precision",
            "f32",
        ],
        keep: &["render.png", "render.lecture.png"],
    },
    DocRun {
        dir: "shadow",
        args: &[
            "--stage",
            "shadow",
            "--scene",
            "scenes/shadow_far.toml",
            "--precision",
            "f32",
        ],
        keep: &["shadow.acne.png", "shadow.offset.png", "shadow.json"],
    },
];

/// What `tracer figures` did, or (with `check`) found.
#[derive(Clone, Debug, Default)]
pub struct FiguresSummary {
    /// The kept files whose bytes differ from what is in the figures directory (or
    /// that are missing there): written, or with `check` only listed.
    pub changed: Vec<PathBuf>,
    /// The kept files already as the tracer makes them.
    pub unchanged: usize,
}

/// Make every figure of [`RUNS`] again and compare it with the one under `out`; unless
/// `check`, write those that differ. `config_of` turns a run's flags and a scratch
/// output directory into the run's settings (the command line's parser, which lives in
/// the binary).
pub fn regenerate(
    out: &Path,
    check: bool,
    config_of: impl Fn(&[&str], &Path) -> Result<Config>,
) -> Result<FiguresSummary> {
    // --out is checked as every run's is, before anything is made (exit 2).
    crate::output::check_out_dir(out)?;
    // Scratch directories of runs that were killed (SIGKILL leaves no chance to clean).
    crate::output::temporaries::remove_stale_scratch(&std::env::temp_dir());
    let scratch = crate::output::temporaries::scratch_dir().map_err(|source| Error::Output {
        path: std::env::temp_dir(),
        source,
    })?;
    // Every run checked (its flags, its scene) before anything is made: run from
    // elsewhere than the repository's root, the scenes are missing, and nothing may be
    // written then.
    for (k, doc) in RUNS.iter().enumerate() {
        let config = config_of(doc.args, &scratch.path().join(format!("{k}-{}", doc.dir)))?;
        crate::run::prepare(&config).map_err(|e| {
            Error::Input(format!(
                "{e}\nerror: tracer figures runs the documentation's own commands, which read scenes/ (run it from the repository's root)"
            ))
        })?;
    }
    let mut summary = FiguresSummary::default();
    for (k, doc) in RUNS.iter().enumerate() {
        let dir = scratch.path().join(format!("{k}-{}", doc.dir));
        let config = config_of(doc.args, &dir)?;
        crate::run::run(&config)?;
        for name in doc.keep {
            let made = dir.join(name);
            let bytes = std::fs::read(&made).map_err(|source| Error::Output {
                path: made.clone(),
                source,
            })?;
            let target = out.join(doc.dir).join(name);
            if std::fs::read(&target).is_ok_and(|old| old == bytes) {
                summary.unchanged += 1;
                continue;
            }
            if !check {
                let parent = out.join(doc.dir);
                std::fs::create_dir_all(&parent).map_err(|source| Error::Output {
                    path: parent.clone(),
                    source,
                })?;
                crate::output::write_atomic(&target, |w| std::io::Write::write_all(w, &bytes))?;
            }
            summary.changed.push(target);
        }
    }
    Ok(summary)
}

impl FiguresSummary {
    /// The summary line: what was written, or what differs.
    pub fn line(&self, out: &Path, check: bool) -> String {
        let out = crate::scene::printable_path(out);
        let total = self.changed.len() + self.unchanged;
        let files = crate::output::count(total, "figure file", "figure files");
        if self.changed.is_empty() {
            return format!("tracer figures: {files} in {out}, all as the tracer makes them");
        }
        let list: Vec<String> = self
            .changed
            .iter()
            .map(|p| format!("  {}", crate::scene::printable_path(p)))
            .collect();
        if check {
            format!(
                "tracer figures: {} of {files} in {out} differ from what the tracer makes (run `tracer figures --out {out}`):\n{}",
                self.changed.len(),
                list.join("\n")
            )
        } else {
            format!(
                "tracer figures: wrote {} of {files} into {out}:\n{}",
                self.changed.len(),
                list.join("\n")
            )
        }
    }
}
