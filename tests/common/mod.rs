//! Helpers shared by the integration tests: run the real binary in a temporary
//! directory, the way a student would.
#![allow(dead_code)]

pub mod invariants;
pub mod svg;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A stage's `artifacts` written into a temporary directory, as the run writes them: the
/// files' names and bytes, by name (for comparing two ways of making the same files).
pub fn written(
    artifacts: Vec<tracer::output::Artifact>,
    stage: &str,
    precision: &str,
    size: [u32; 2],
) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = tempfile::tempdir().unwrap();
    let meta = tracer::output::Metadata {
        version: "test".into(),
        scene: "test".into(),
        stage: stage.into(),
        precision: precision.into(),
        size,
    };
    let mut files: Vec<_> = tracer::output::write_all(dir.path(), artifacts, &meta)
        .unwrap()
        .into_iter()
        .map(|(path, _)| {
            let bytes = std::fs::read(&path).unwrap();
            (path.file_name().unwrap().into(), bytes)
        })
        .collect();
    files.sort();
    files
}

/// Path of a file under the repository root.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// Run `tracer` with `args` in `dir`.
pub fn tracer(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the tracer binary runs")
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Run `tracer` with `args` and `--json` in `dir`: it must succeed and print exactly one
/// JSON object on stdout, which is returned.
pub fn pixel_json(dir: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = args.to_vec();
    all.push("--json");
    let o = tracer(dir, &all);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(stdout(&o).trim()).expect("one JSON object on stdout")
}

/// Write `text` to `dir/name`, run `tracer --scene name` with `args`, and check the
/// rejection: exit status 2, nothing on stdout. Returns stderr.
pub fn rejected_scene(dir: &Path, name: &str, text: &str, args: &[&str]) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    let mut all = vec!["--scene", name];
    all.extend_from_slice(args);
    let o = tracer(dir, &all);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
    stderr(&o)
}

/// Every file under `dir` with its bytes, sorted: a snapshot to compare before/after.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries {
            let p = e.unwrap().path();
            let kind = std::fs::symlink_metadata(&p).unwrap().file_type();
            if kind.is_symlink() {
                // A link is recorded by its target, dangling or not.
                let target = std::fs::read_link(&p).unwrap();
                out.push((p.clone(), target.into_os_string().into_encoded_bytes()));
            } else if kind.is_dir() {
                out.extend(snapshot(&p));
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// An EXR file read back with the `exr` crate (first layer, every channel).
fn read_exr(
    path: &Path,
) -> exr::prelude::Image<exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>>
{
    use exr::prelude::*;
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap_or_else(|e| panic!("{} is not a readable EXR: {e}", path.display()))
}

/// The channel names and size of an EXR file.
pub fn exr_channels(path: &Path) -> (Vec<String>, (usize, usize)) {
    let image = read_exr(path);
    let names = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let size = image.layer_data.size;
    (names, (size.0, size.1))
}

/// One channel of an EXR file as f32 samples in storage order.
pub fn exr_channel(path: &Path, name: &str) -> Vec<f32> {
    let image = read_exr(path);
    let channel = image
        .layer_data
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == name)
        .unwrap_or_else(|| panic!("no channel {name} in {}", path.display()));
    channel.sample_data.values_as_f32().collect()
}

/// A small xorshift generator: seeded, so the same cases on every run.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn bits(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        (self.bits() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    /// Uniform in 0 .. n.
    pub fn below(&mut self, n: u64) -> u64 {
        self.bits() % n
    }
    /// Log-uniform in [lo, hi).
    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.uniform(lo.ln(), hi.ln()).exp()
    }
    /// A uniformly random unit vector.
    pub fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [0, 1, 2].map(|_| 2.0 * self.next() - 1.0);
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l > 1e-3 && l <= 1.0 {
                return v.map(|x| x / l);
            }
        }
    }
}

/// Property-test settings: `cases` cases from a fixed seed (the same cases on every run
/// and in CI), no failure-persistence files.
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7ACE_2026),
        ..proptest::test_runner::Config::default()
    }
}
