//! A run of the tracer: resolved settings in, files and a summary out.
//!
//! Everything that can be wrong with the input — the scene, `--size`, the camera frame,
//! `--pixel` — is checked before the first file is written, so a rejected run leaves the
//! output directory exactly as it was.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::output::{self, Artifact, Metadata};
use crate::precision::{Precision, Real};
use crate::scene::Scene;
use crate::scene::{Ray2d, check_dir2};
use crate::stages::camera::{self, Frame, ImagePlane};
use crate::stages::{Stage, rays, slab2d, slab3d, sphere};
use crate::trace::PixelTrace;

/// The settings of one run, resolved from the command line.
#[derive(Clone, Debug)]
pub struct Config {
    /// Which stage(s) to run.
    pub stage: Stage,
    /// The scene file; `None` for the embedded default.
    pub scene: Option<PathBuf>,
    /// The output directory.
    pub out: PathBuf,
    /// The pixel to trace, `(i, j)` with `j = 0` the bottom row.
    pub pixel: Option<(u32, u32)>,
    /// Print the trace as JSON instead of text.
    pub json: bool,
    /// Override the scene's resolution.
    pub size: Option<[u32; 2]>,
    /// Arithmetic precision of the ray stages.
    pub precision: Precision,
    /// Extra 2D rays for the `slab2d` stage (`--ray2d ox,oy,dx,dy`).
    pub rays2d: Vec<[f64; 4]>,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            stage: Stage::All,
            scene: None,
            out: PathBuf::from("out"),
            pixel: None,
            json: false,
            size: None,
            precision: Precision::F32,
            rays2d: Vec::new(),
        }
    }
}

/// What a successful run did.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Files written, in order.
    pub written: Vec<PathBuf>,
    /// The `--pixel` trace (text or JSON), if one was asked for; printed on stdout.
    pub trace: Option<String>,
    /// The one-line summary printed on stderr.
    pub line: String,
}

/// A scene loaded, overridden and checked: everything a stage needs.
pub struct Prepared {
    /// The scene with `--size` applied.
    pub scene: Scene,
    /// Its camera frame.
    pub frame: Frame,
    /// The `--ray2d` rays, checked.
    pub rays2d: Vec<Ray2d>,
}

/// Load the scene, apply `--size`, build the camera frame and check `--pixel`.
pub fn prepare(config: &Config) -> Result<Prepared> {
    let mut scene = Scene::load(config.scene.as_deref())?;
    if let Some(size) = config.size {
        scene
            .set_resolution(size)
            .map_err(|m| Error::Input(format!("error: --size: {m}")))?;
    }
    let spec = &scene.camera;
    let frame = camera::camera_frame(spec.eye, spec.coi, spec.up)
        .map_err(|e| scene.error_at(e.field(), &e.to_string()))?;
    let stages = config.stage.expand();
    if config.pixel.is_some() && stages == [Stage::Slab2d] {
        return Err(Error::Input(
            "error: --pixel does not apply to --stage slab2d (its rays are not pixels); use --ray2d ox,oy,dx,dy"
                .to_string(),
        ));
    }
    if !config.rays2d.is_empty() && !stages.contains(&Stage::Slab2d) {
        return Err(Error::Input(format!(
            "error: --ray2d only applies to the slab2d stage, not to --stage {}",
            config.stage.name()
        )));
    }
    let mut rays2d = Vec::with_capacity(config.rays2d.len());
    for (k, &[ox, oy, dx, dy]) in config.rays2d.iter().enumerate() {
        if ![ox, oy, dx, dy].iter().all(|x| x.is_finite()) {
            return Err(Error::Input(format!(
                "error: --ray2d {ox},{oy},{dx},{dy}: every number must be finite"
            )));
        }
        check_dir2([dx, dy]).map_err(|m| {
            Error::Input(format!(
                "error: --ray2d {ox},{oy},{dx},{dy}: the direction {m}"
            ))
        })?;
        rays2d.push(Ray2d {
            label: format!("--ray2d #{}", k + 1),
            origin: [ox, oy],
            dir: [dx, dy],
        });
    }
    if let Some((i, j)) = config.pixel {
        let [x, y] = spec.resolution;
        if i >= x || j >= y {
            return Err(Error::Input(format!(
                "error: --pixel {i},{j} is outside the {x} × {y} image: i must be in 0..={} and j in 0..={}",
                x - 1,
                y - 1
            )));
        }
    }
    Ok(Prepared {
        scene,
        frame,
        rays2d,
    })
}

/// Run the configured stages and write their files.
pub fn run(config: &Config) -> Result<Summary> {
    let start = Instant::now();
    let prepared = prepare(config)?;
    match config.precision {
        Precision::F32 => run_at::<f32>(config, &prepared, start),
        Precision::F64 => run_at::<f64>(config, &prepared, start),
    }
}

fn run_at<T: Real>(config: &Config, prepared: &Prepared, start: Instant) -> Result<Summary> {
    let Prepared {
        scene,
        frame,
        rays2d,
    } = prepared;
    let stages = config.stage.expand();
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let pixel_ray = config.pixel.map(|(i, j)| {
        let s = rays::pixel_point(&ImagePlane::<f64>::new(&scene.camera, frame), i, j);
        (i, j, s)
    });

    let mut written = Vec::new();
    for &stage in &stages {
        let artifacts: Vec<Artifact> = match stage {
            Stage::Camera => camera::run(scene, frame, pixel_ray),
            Stage::Rays => rays::run::<T>(scene, frame, config.pixel),
            Stage::Sphere => sphere::run::<T>(scene, frame),
            Stage::Slab2d => slab2d::run(scene.slab2d.as_ref(), rays2d),
            Stage::Slab3d => slab3d::run::<T>(scene, frame, config.pixel),
            Stage::All => unreachable!("expand() never yields All"),
        };
        let meta = Metadata {
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene: scene.source.name.clone(),
            stage: stage.name().to_string(),
            precision: T::NAME.to_string(),
            size: scene.camera.resolution,
        };
        written.extend(output::write_all(&config.out, &artifacts, &meta)?);
    }

    let trace = config.pixel.map(|(i, j)| {
        let mut t = PixelTrace::<T>::new(frame, &plane, i, j);
        if stages.contains(&Stage::Sphere) {
            t.add_spheres(scene, &plane);
        }
        if stages.contains(&Stage::Slab3d) {
            t.add_boxes(scene, &plane);
        }
        if config.json {
            t.to_json()
        } else {
            t.to_text(&scene.source.name, scene.camera.resolution)
        }
    });

    let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
    let [x, y] = scene.camera.resolution;
    let line = format!(
        "tracer: {} → {} ({} files) in {:.2} s · {x}×{y}, {} objects, {}",
        names.join(", "),
        config.out.display(),
        written.len(),
        start.elapsed().as_secs_f64(),
        scene.object_count(),
        T::NAME,
    );
    Ok(Summary {
        written,
        trace,
        line,
    })
}
