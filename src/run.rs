//! A run of the tracer: resolved settings in, files and a summary out.
//!
//! Everything that can be wrong with the input — the scene, `--size`, the camera frame,
//! `--pixel` — is checked before the first file is written, so a rejected run leaves the
//! output directory exactly as it was.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::arch::Element;
use crate::error::{Error, Result};
use crate::output::colormap::PngEncoding;
use crate::output::{self, Artifact, ExrRows, Metadata};
use crate::pixels::PixelSet;
use crate::precision::{Chosen, Precision, PrecisionChoice};
use crate::scene::{MAX_COORDINATE, Ray2d, check_dir2};
use crate::scene::{PixelAt, Scene};
use crate::stages::camera::{self, Frame, ImagePlane};
use crate::stages::render::{Accel, AccelChoice, Kernel, KernelChoice};
use crate::stages::{Stage, rays, render, shadow, slab2d, slab3d, sphere, transform};
use crate::trace::Tracer;

/// The settings of one run, resolved from the command line.
#[derive(Clone, Debug)]
pub struct Config {
    /// Which stage(s) to run.
    pub stage: Stage,
    /// The scene file; `None` for the embedded default.
    pub scene: Option<PathBuf>,
    /// The scene's text given directly, with the name its messages use, in place of
    /// `scene` (`tracer serve`'s editor).
    pub scene_text: Option<(String, Vec<u8>)>,
    /// The output directory.
    pub out: PathBuf,
    /// Whether `--out` was given (a `--pixels` dump goes to stdout otherwise).
    pub out_given: bool,
    /// Whether `--stage` was given (a `--pixels` run writes no diagrams otherwise).
    pub stage_given: bool,
    /// `--pixels all|FILE`: many traces as JSON Lines.
    pub pixels: Option<PixelSet>,
    /// The pixels to trace (`--pixel`, repeatable), `(i, j)` with `j = 0` the bottom
    /// row; diagrams mark the first.
    pub pixel: Vec<(u32, u32)>,
    /// Print the trace as JSON instead of text.
    pub json: bool,
    /// Override the scene's resolution.
    pub size: Option<[u32; 2]>,
    /// Arithmetic precision of the ray stages, or `auto`.
    pub precision: PrecisionChoice,
    /// Extra 2D rays for the `slab2d` stage (`--ray2d ox,oy,dx,dy`).
    pub rays2d: Vec<[f64; 4]>,
    /// Which code traces the render (`--kernel`).
    pub kernel: KernelChoice,
    /// Whether the render uses a BVH (`--accel`).
    pub accel: AccelChoice,
    /// Pixels per figure unit of every diagram (`--figure-scale`, 1–4).
    pub figure_scale: u32,
    /// The formats diagrams are written in, (PNG, SVG) (`--figures`).
    pub figures: (bool, bool),
    /// Where in each pixel its ray passes (`--pixel-at`).
    pub pixel_at: PixelAt,
    /// How render.png encodes linear colour in 8 bits (`--png-encoding`).
    pub png_encoding: PngEncoding,
    /// The shading in place of the scene's (`--shading`).
    pub shading: Option<crate::scene::Shading>,
    /// Generations of reflected and refracted rays (`--depth`).
    pub depth: u32,
    /// Also write render.ppm, the same 8 bits as a binary PPM (`--ppm`).
    pub ppm: bool,
    /// The most memory the run may use, in bytes (`--memory`); without it, what the
    /// machine has available ([`crate::memory::available`]).
    pub memory: Option<u64>,
    /// Keep the `--pixel` traces off stdout: the run only marks the pixel in its
    /// diagrams (`tracer serve`'s figures of a pixel).
    pub quiet_traces: bool,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            stage: Stage::All,
            scene: None,
            scene_text: None,
            out: PathBuf::from("out"),
            out_given: false,
            stage_given: false,
            pixels: None,
            pixel: Vec::new(),
            json: false,
            size: None,
            precision: PrecisionChoice::Auto,
            rays2d: Vec::new(),
            kernel: KernelChoice::Auto,
            accel: AccelChoice::Auto,
            figure_scale: 1,
            figures: (true, false),
            pixel_at: PixelAt::Center,
            png_encoding: PngEncoding::Srgb,
            shading: None,
            depth: crate::shading::DEFAULT_DEPTH,
            ppm: false,
            memory: None,
            quiet_traces: false,
        }
    }
}

/// What a successful run did.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Files written, in order.
    pub written: Vec<PathBuf>,
    /// Writing the `--pixel` traces to stdout failed (a closed pipe ends them quietly
    /// and is not this): each trace is written as it is computed, so ten traces of a
    /// large scene never sit in memory together.
    pub trace_error: Option<String>,
    /// The one-line summary printed on stderr.
    pub line: String,
    /// The scene's warnings (a colour above 1), each with its file, line and column;
    /// printed on stderr before the summary.
    pub warnings: Vec<String>,
}

/// A scene loaded, overridden and checked: everything a stage needs.
pub struct Prepared {
    /// The scene with `--size` applied.
    pub scene: Scene,
    /// Its camera frame.
    pub frame: Frame,
    /// The `--ray2d` rays, checked.
    pub rays2d: Vec<Ray2d>,
    /// The render's kernel and acceleration, resolved.
    pub kernel: (Kernel, Accel),
    /// The precision of the run, resolved (and why, for `auto`).
    pub precision: Chosen,
    /// The pixels of `--pixels`, checked (empty without it).
    pub pixel_list: Vec<(u32, u32)>,
    /// What the run is estimated to need ([`crate::memory::need`]).
    pub need: crate::memory::Need,
}

/// Load the scene, apply `--size`, build the camera frame and check `--pixel`.
pub fn prepare(config: &Config) -> Result<Prepared> {
    let mut scene = match &config.scene_text {
        Some((name, bytes)) => Scene::parse_bytes(name, bytes.clone())?,
        None => Scene::load(config.scene.as_deref())?,
    };
    if let Some(size) = config.size {
        scene
            .set_resolution(size)
            .map_err(|m| Error::Input(format!("error: --size: {m}")))?;
    }
    scene.camera.pixel_at = config.pixel_at;
    if let Some(shading) = config.shading {
        scene.shading = shading;
    }
    scene.depth = config.depth;
    let spec = &scene.camera;
    let frame = camera::camera_frame(spec.eye, spec.coi, spec.up)
        .map_err(|e| scene.error_at(e.field(), &e.to_string()))?;
    let stages = config.stage.expand();
    if (!config.pixel.is_empty() || config.pixels.is_some()) && stages == [Stage::Slab2d] {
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
        if ![ox, oy, dx, dy]
            .iter()
            .all(|x| x.is_finite() && x.abs() <= MAX_COORDINATE)
        {
            return Err(Error::Input(format!(
                "error: --ray2d {ox},{oy},{dx},{dy}: every number must be finite, with |x| ≤ {MAX_COORDINATE:e}"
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
    for &(i, j) in &config.pixel {
        let [x, y] = spec.resolution;
        if i >= x || j >= y {
            return Err(Error::Input(format!(
                "error: --pixel {i},{j} is outside the {x} × {y} image: i must be in 0..={} and j in 0..={}",
                x - 1,
                y - 1
            )));
        }
    }
    let kernel = render::resolve(config.kernel, config.accel, scene.object_count())
        .map_err(|m| Error::Input(format!("error: {m}")))?;
    crate::output::check_out_dir(&config.out)?;
    // The files a run writes are `<stage>.<what>.<ext>` and `pixels.jsonl`.
    let mut inputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(scene) = &config.scene {
        inputs.push(("--scene", scene));
    }
    if let Some(PixelSet::File(list)) = &config.pixels {
        inputs.push(("--pixels", list));
    }
    let stage_prefixes: Vec<String> = Stage::All
        .expand()
        .iter()
        .map(|s| format!("{}.", s.name()))
        .collect();
    let prefixes: Vec<&str> = stage_prefixes.iter().map(String::as_str).collect();
    crate::output::check_inputs_kept(&config.out, &inputs, &prefixes, &["pixels.jsonl"])?;
    let auto = Precision::choose(&scene);
    let precision = match config.precision {
        PrecisionChoice::Auto => auto,
        asked => Chosen {
            precision: if asked == PrecisionChoice::F64 {
                Precision::F64
            } else {
                Precision::F32
            },
            asked,
            reason: format!(
                "asked for with --precision (auto would choose {})",
                auto.precision
            ),
            ..auto
        },
    };
    if config.pixels.is_some() && !config.pixel.is_empty() {
        return Err(Error::Input(
            "error: --pixel and --pixels do not combine: list every pixel in the --pixels file"
                .to_string(),
        ));
    }
    let pixel_list = match &config.pixels {
        Some(set) => crate::pixels::resolve(set, scene.camera.resolution, scene.object_count())?,
        None => Vec::new(),
    };
    let need = check_memory(config, &scene, &precision)?;
    Ok(Prepared {
        scene,
        frame,
        rays2d,
        kernel,
        precision,
        pixel_list,
        need,
    })
}

/// Estimate what the run needs and refuse it (exit 2) if that is more than `--memory`,
/// or without it, than the machine has available.
fn check_memory(config: &Config, scene: &Scene, precision: &Chosen) -> Result<crate::memory::Need> {
    use crate::memory::{self, human};
    let writes_stages = config.pixels.is_none() || config.stage_given;
    let stages = if writes_stages {
        config.stage.expand()
    } else {
        Vec::new()
    };
    let [x, y] = scene.camera.resolution;
    // A placed object counts as PLACED_WEIGHT plain ones (its transform, held by the
    // render's scene, its kernel's and its lecture forms', and the reference's).
    let objects = (scene.spheres.len() + scene.boxes.len()) as u64
        + memory::PLACED_WEIGHT * scene.placed.len() as u64;
    let threads = rayon::current_num_threads() as u64;
    let wide = precision.precision == Precision::F64;
    let mut need = memory::need(&stages, u64::from(x) * u64::from(y), objects, threads, wide);
    let lit = matches!(
        scene.shading,
        crate::scene::Shading::Phong | crate::scene::Shading::BlinnPhong
    );
    if lit && stages.contains(&Stage::Render) {
        let lit = &memory::LIT;
        need.bytes = need.bytes.saturating_add(
            lit.per_pixel[0]
                .saturating_mul(u64::from(x) * u64::from(y))
                .saturating_add(lit.per_object.saturating_mul(objects)),
        );
    }
    let (limit, whence) = match config.memory {
        Some(m) => (m, "--memory".to_string()),
        None => match memory::available() {
            Some((m, whence)) => (m, format!("what this machine has available ({whence})")),
            None => return Ok(need),
        },
    };
    if need.bytes <= limit {
        return Ok(need);
    }
    let what = match need.stage {
        Some(stage) => {
            let c = memory::cost(stage);
            format!(
                "its {} stage: {} bytes a pixel, {} an object",
                stage.name(),
                c.per_pixel[usize::from(wide)],
                c.per_object + c.per_object_thread[usize::from(wide)] * threads
            )
        }
        None => "the scene".to_string(),
    };
    let render = memory::need(
        &[Stage::Render],
        u64::from(x) * u64::from(y),
        objects,
        threads,
        wide,
    );
    let hint = if need.stage != Some(Stage::Render) && render.bytes <= limit {
        format!(" --stage render alone needs {};", human(render.bytes))
    } else {
        String::new()
    };
    Err(Error::Input(format!(
        "error: --stage {} at {x} × {y} with {} needs about {} ({what}), more than the {} that {whence} allows;{hint} give a smaller --size, or --memory SIZE to allow more",
        config.stage.name(),
        output::count(scene.object_count(), "object", "objects"),
        human(need.bytes),
        human(limit),
    )))
}

/// Run the configured stages and write their files.
pub fn run(config: &Config) -> Result<Summary> {
    let start = Instant::now();
    let prepared = prepare(config)?;
    crate::draw::canvas::set_figure_scale(config.figure_scale);
    output::set_figure_formats(config.figures.0, config.figures.1);
    // A trace dump to stdout writes nothing into --out: its directory is not touched.
    let writes_out = config.pixels.is_none() || config.stage_given || config.out_given;
    let stale = if writes_out {
        output::temporaries::remove_stale(&config.out)
    } else {
        output::temporaries::Removed::default()
    };
    let mut summary = match prepared.precision.precision {
        Precision::F32 => run_at::<f32>(config, &prepared, start),
        Precision::F64 => run_at::<f64>(config, &prepared, start),
    }?;
    summary.line.push_str(&stale.note());
    Ok(summary)
}

/// The trace of pixel `(i, j)` as one JSON object: exactly what `tracer --pixel I,J
/// --json` prints with the same settings (`tracer serve` answers a click with it).
pub fn pixel_trace_json(config: &Config, i: u32, j: u32) -> Result<String> {
    let config = Config {
        pixel: vec![(i, j)],
        ..config.clone()
    };
    let prepared = prepare(&config)?;
    fn traced<T: Element>(config: &Config, p: &Prepared, i: u32, j: u32) -> Result<String> {
        let plane = ImagePlane::<T>::new(&p.scene.camera, &p.frame);
        let tracer = Tracer::<T>::new(&p.scene, &p.frame, &plane, &config.stage.expand());
        serde_json::to_string(&tracer.trace(i, j))
            .map_err(|e| Error::Input(format!("error: the trace of pixel ({i}, {j}): {e}")))
    }
    match prepared.precision.precision {
        Precision::F32 => traced::<f32>(&config, &prepared, i, j),
        Precision::F64 => traced::<f64>(&config, &prepared, i, j),
    }
}

fn run_at<T: Element>(config: &Config, prepared: &Prepared, start: Instant) -> Result<Summary> {
    let Prepared {
        scene,
        frame,
        rays2d,
        kernel,
        precision,
        pixel_list,
        need,
    } = prepared;
    // What the traces hold follows --stage (all without it); which stages write their
    // files too, except in a --pixels run without --stage, which writes only traces.
    let traced_stages = config.stage.expand();
    let stages = if config.pixels.is_some() && !config.stage_given {
        Vec::new()
    } else {
        traced_stages.clone()
    };
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let marked = config.pixel.first().copied();
    let pixel_ray = marked.map(|(i, j)| {
        let s = rays::pixel_point(&ImagePlane::<f64>::new(&scene.camera, frame), i, j);
        (i, j, s)
    });

    let meta = |stage: Stage| Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene.source.name.clone(),
        stage: stage.name().to_string(),
        precision: T::NAME.to_string(),
        size: scene.camera.resolution,
    };
    // One progress bar for every per-pixel pass of the run.
    let passes = stages.iter().filter(|s| {
        matches!(
            s,
            Stage::Rays
                | Stage::Sphere
                | Stage::Slab3d
                | Stage::Transform
                | Stage::Render
                | Stage::Shadow
        )
    });
    let progress = Progress::new(passes.count() as u64 * u64::from(scene.camera.resolution[1]));
    let row_done = || progress.row_done();

    // The diagnostic stages run one after another, each on every thread, and each writes
    // its files before the next starts: the run's memory peaks at its largest stage, not
    // at their sum (run concurrently, rayon's work stealing starts several at once), and
    // costs no time (measured at 2048 × 2048, --stage all: 7.77 s concurrently). The
    // render runs last, so that its timing is its own.
    let diagnostic: Vec<Result<Vec<PathBuf>>> = stages
        .iter()
        .filter(|&&stage| stage != Stage::Render)
        .map(|&stage| {
            let artifacts = match stage {
                Stage::Camera => camera::run(scene, frame, pixel_ray),
                Stage::Rays => rays::run::<T>(scene, frame, marked, &row_done),
                Stage::Sphere => sphere::run::<T>(scene, frame, &row_done),
                Stage::Slab2d => slab2d::run(scene.slab2d.as_ref(), rays2d),
                Stage::Slab3d => slab3d::run::<T>(scene, frame, marked, &row_done),
                Stage::Transform => transform::run::<T>(scene, frame, marked, *kernel, &row_done),
                Stage::Shadow => shadow::run::<T>(scene, frame, marked, *kernel, &row_done),
                Stage::Render | Stage::All => {
                    unreachable!("filtered out / never yielded by expand()")
                }
            };
            let files = output::write_all(&config.out, artifacts, &meta(stage))?;
            crate::arch::memory::release_free_memory();
            Ok(files.into_iter().map(|(p, _)| p).collect())
        })
        .collect();
    let mut written: Vec<PathBuf> = Vec::new();
    for files in diagnostic {
        written.extend(files?);
    }
    let mut render_line = String::new();
    if stages.contains(&Stage::Render) {
        let (files, line) = run_render::<T>(
            config,
            scene,
            &plane,
            *kernel,
            precision,
            &meta(Stage::Render),
            &row_done,
            start,
        )?;
        written.extend(files);
        render_line = line;
    }
    progress.finish();

    let tracer = Tracer::<T>::new(scene, frame, &plane, &traced_stages);
    let mut traced = String::new();
    if config.pixels.is_some() {
        let mut traced_note = String::new();
        let count = if config.out_given {
            std::fs::create_dir_all(&config.out).map_err(|source| Error::Output {
                path: config.out.clone(),
                source,
            })?;
            let path = config.out.join("pixels.jsonl");
            output::write_atomic(&path, |w| {
                crate::pixels::write_jsonl(&tracer, pixel_list, w, &mut 0).map(drop)
            })?;
            written.push(path.clone());
            traced = format!(
                "{} → {}",
                output::count(pixel_list.len(), "trace", "traces"),
                crate::scene::printable_path(&path)
            );
            pixel_list.len()
        } else {
            let stdout = std::io::stdout();
            let mut w = std::io::BufWriter::with_capacity(1 << 20, stdout.lock());
            let mut done = 0;
            let result = crate::pixels::write_jsonl(&tracer, pixel_list, &mut w, &mut done)
                .and_then(|n| std::io::Write::flush(&mut w).map(|()| n));
            match result {
                Ok(n) => n,
                // A closed pipe (`| head`) ends the output, as the reader asked; the
                // count is of the traces handed out before it closed (some may still
                // have been in the buffer).
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                    traced_note = format!(
                        "{} asked; stdout was closed by its reader before the end",
                        output::count(pixel_list.len(), "trace", "traces")
                    );
                    done
                }
                Err(source) => {
                    return Err(Error::Output {
                        path: PathBuf::from("<standard output>"),
                        source,
                    });
                }
            }
        };
        if !config.out_given {
            traced = if traced_note.is_empty() {
                format!("{} → stdout", output::count(count, "trace", "traces"))
            } else {
                traced_note
            };
        }
    }
    // Several --pixel traces: texts one after another, JSON one object a line, each
    // written as soon as it is computed. A closed pipe (`| head -1`) ends them quietly,
    // as the reader asked; any other failure is the run's error (exit 1).
    let mut trace_error = None;
    if !config.pixel.is_empty() && !config.quiet_traces {
        let stdout = std::io::stdout();
        let mut out = std::io::BufWriter::new(stdout.lock());
        let scene_name = crate::scene::printable(&scene.source.name, 200);
        for (k, &(i, j)) in config.pixel.iter().enumerate() {
            let t = tracer.trace(i, j);
            let written = if config.json {
                serde_json::to_writer(&mut out, &t)
                    .map_err(std::io::Error::from)
                    .and_then(|()| writeln!(out))
            } else {
                let sep = if k == 0 { "" } else { "\n" };
                write!(
                    out,
                    "{sep}{}",
                    t.to_text(&scene_name, scene.camera.resolution)
                )
            }
            .and_then(|()| out.flush());
            if let Err(e) = written {
                if e.kind() != std::io::ErrorKind::BrokenPipe {
                    trace_error = Some(e.to_string());
                }
                break;
            }
        }
    }

    let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
    let [x, y] = scene.camera.resolution;
    let what = match (stages.is_empty(), traced.is_empty()) {
        (true, _) => traced,
        (false, true) => format!(
            "{} → {} ({})",
            names.join(", "),
            crate::scene::printable_path(&config.out),
            output::count(written.len(), "file", "files")
        ),
        (false, false) => format!(
            "{} → {} ({}), {traced}",
            names.join(", "),
            crate::scene::printable_path(&config.out),
            output::count(written.len(), "file", "files")
        ),
    };
    let memory = crate::memory::peak().map_or(String::new(), |peak| {
        format!(
            " · peak memory {} (estimate {})",
            crate::memory::human(peak),
            crate::memory::human(need.bytes)
        )
    });
    let line = format!(
        "tracer: {what} in {:.2} s · {x}×{y}, {}, {}, {}{render_line}{memory}",
        start.elapsed().as_secs_f64(),
        output::count(scene.object_count(), "object", "objects"),
        T::NAME,
        output::count(rayon::current_num_threads(), "thread", "threads"),
    );
    Ok(Summary {
        written,
        trace_error,
        line,
        warnings: scene.warnings.clone(),
    })
}

/// `tracer rt IN OUT XRES YRES`, the course lab's command line: render the scene (an
/// `.iv` file, or TOML) at `XRES × YRES` with the lab's shading, `colour × |N̂_z|`, and
/// write a binary PPM to `OUT` — atomically, and nothing else. The 8 bits are
/// `round(255·x)`, linear, as the lab's own solutions write them (`colour × 255`), so a
/// student's PPM compares with it value for value. Returns the scene's warnings and
/// notes (skipped nodes), for stderr.
pub fn rt(
    input: &Path,
    output: &Path,
    size: [u32; 2],
    (shading, depth): (crate::scene::Shading, u32),
) -> Result<Vec<String>> {
    // The lab's arguments, named as the lab names them.
    crate::scene::check_resolution(size)
        .map_err(|m| Error::Input(format!("error: XRES YRES: {m}")))?;
    if !output
        .extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("ppm"))
    {
        return Err(Error::Input(format!(
            "error: OUT {}: not a .ppm name — tracer rt writes a binary PPM (P6) and nothing else: name the file .ppm",
            crate::scene::printable_path(output)
        )));
    }
    output::check_out_file("OUT", output, &[input])?;
    let out_dir = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let config = Config {
        stage: Stage::Render,
        scene: Some(input.to_path_buf()),
        size: Some(size),
        out: out_dir,
        depth,
        ..Config::default()
    };
    let mut prepared = prepare(&config)?;
    prepared.scene.shading = shading;
    let img = match prepared.precision.precision {
        Precision::F32 => rt_image::<f32>(&prepared),
        Precision::F64 => rt_image::<f64>(&prepared),
    };
    output::write_atomic(output, |w| {
        std::io::Write::write_all(w, &output::ppm_p6(&img))
    })?;
    Ok(prepared.scene.warnings.clone())
}

/// The render of `tracer rt`, encoded `round(255·x)`.
fn rt_image<T: Element>(p: &Prepared) -> image::RgbImage {
    let plane = ImagePlane::<T>::new(&p.scene.camera, &p.frame);
    let flat = render::RenderScene::<T>::new(&p.scene);
    let (kernel, accel) = p.kernel;
    let bvh = (accel == Accel::Bvh).then(|| render::bvh::Bvh::build(&flat, plane.e));
    let [x, y] = p.scene.camera.resolution;
    let mut hits = render::Hits::new(x, y);
    render::trace_into(&mut hits, &flat, &plane, kernel, bvh.as_ref(), &|| {});
    render::Shader::new(&flat, &plane, &hits, kernel).png(PngEncoding::Linear)
}

/// The render stage: build the BVH if the run uses one, trace (with a progress bar on a
/// terminal), write `render.png` and `render.exr` from the hits (concurrently), then
/// `render.json` with where the time went and what the trace cost. Returns the files
/// written and the render part of the summary line.
#[allow(clippy::too_many_arguments)] // the run's pieces, each named
fn run_render<T: Element>(
    config: &Config,
    scene: &Scene,
    plane: &ImagePlane<T>,
    (kernel, accel): (Kernel, Accel),
    precision: &Chosen,
    meta: &Metadata,
    row_done: &(dyn Fn() + Sync),
    run_start: Instant,
) -> Result<(Vec<PathBuf>, String)> {
    let [x, y] = scene.camera.resolution;
    let flat = render::RenderScene::<T>::new(scene);

    let build_start = Instant::now();
    let bvh = (accel == Accel::Bvh).then(|| render::bvh::Bvh::build(&flat, plane.e));
    let build_seconds = build_start.elapsed().as_secs_f64();

    let buffers_start = Instant::now();
    let mut hits = render::Hits::new(x, y);
    let buffers_seconds = buffers_start.elapsed().as_secs_f64();

    let trace_start = Instant::now();
    let cost = render::trace_into(&mut hits, &flat, plane, kernel, bvh.as_ref(), row_done);
    let trace_seconds = trace_start.elapsed().as_secs_f64();

    // The run's own error, beside its speed: a deterministic sample of pixels against the
    // teaching loop one precision higher.
    let error_start = Instant::now();
    let error = render::measure_error(&flat, plane, &hits, bvh.as_ref());
    let error_seconds = error_start.elapsed().as_secs_f64();

    let images_start = Instant::now();
    let shader = render::Shader::new(&flat, plane, &hits, kernel);
    // Encoded at once, so that the lecture render's picture and the EXR's blocks are
    // never held beside this one's pixels (3 bytes a pixel).
    let (png, ppm) = {
        let img = shader.png(config.png_encoding);
        let ppm = config.ppm.then(|| output::ppm_p6(&img));
        (output::png_bytes(&img), ppm)
    };
    let png_build_seconds = images_start.elapsed().as_secs_f64();
    // render.exr is never held whole: its ten channels are computed block by block from
    // the hits while it is compressed and written, beside the PNG's encoding.
    let width = x as usize;
    let fill = |row0: usize, channels: &mut [&mut [f32]]| shader.exr_rows(row0, channels);
    let exr = ExrRows {
        width,
        height: y as usize,
        channels: &render::EXR_CHANNELS,
        fill: &fill,
    };
    // The same picture by the lecture's own forms, through the BVH with the lecture
    // forms' margin: its failures (a far sphere's speckle) become visible.
    let lecture_start = Instant::now();
    let lecture = render::lecture_render_lit(
        &flat,
        plane,
        &hits,
        config.png_encoding,
        bvh.as_ref(),
        kernel,
        shader.lit_colours(),
    );
    let (lecture_png, lecture_json) = match lecture {
        Ok((img, differing)) => (
            Some(output::png_bytes(&img)),
            serde_json::json!({ "written": true, "pixels_differing": differing }),
        ),
        Err(tests) => {
            let reason = format!(
                "{tests} lecture-form tests (each tile's candidates times its pixels{}) is over the budget of {} (2^26)",
                if bvh.is_some() {
                    ""
                } else {
                    "; without a BVH, every object"
                },
                render::LECTURE_RENDER_BUDGET
            );
            (
                None,
                serde_json::json!({ "written": false, "reason": reason }),
            )
        }
    };
    let lecture_seconds = lecture_start.elapsed().as_secs_f64();

    let outputs_start = Instant::now();
    let encoded = |name: &str, bytes: Vec<u8>| Artifact {
        name: name.into(),
        data: output::ArtifactData::Encoded(bytes),
    };
    let mut pngs = Vec::new();
    if let Some(ppm) = ppm {
        pngs.push(encoded("render.ppm", ppm));
    }
    pngs.push(encoded("render.png", png));
    pngs.extend(lecture_png.map(|bytes| encoded("render.lecture.png", bytes)));
    let (png_written, exr_written) = rayon::join(
        || output::write_all(&config.out, pngs, meta),
        || output::write_exr_rows(&config.out.join("render.exr"), &exr, meta),
    );
    let (png_written, exr_seconds) = (png_written?, exr_written?);
    let outputs_seconds = outputs_start.elapsed().as_secs_f64();

    let rays = u64::from(x) * u64::from(y);
    let mrays = rays as f64 / trace_seconds.max(1e-9) / 1e6;
    let threads = rayon::current_num_threads();
    let accel_json = match &bvh {
        Some(b) => serde_json::json!({ "name": accel.name(), "bvh": b.info() }),
        None => serde_json::json!({ "name": accel.name() }),
    };
    let numbers = serde_json::json!({
        "stage": "render",
        "size": [x, y],
        "objects": { "spheres": scene.spheres.len(), "boxes": scene.boxes.len() },
        "shading": scene.shading,
        "precision": T::NAME,
        "precision_choice": precision,
        "threads": threads,
        "rays": rays,
        "error": error,
        "lecture": lecture_json,
        "kernel": {
            "name": kernel.name(),
            "isa": kernel.isa_name(),
            "lanes": kernel.lanes::<T>(),
        },
        "accel": accel_json,
        "cost": {
            "intersection_tests_per_ray": cost.tests_per_ray(),
            "bvh_nodes_per_ray": cost.nodes_per_ray(),
            "frustum_object_tests_per_ray": cost.frustum_object_tests as f64 / rays.max(1) as f64,
            "totals": cost,
        },
        "seconds": {
            "bvh_build": build_seconds,
            "hit_buffers": buffers_seconds,
            "trace": trace_seconds,
            "error_sample": error_seconds,
            "images": png_build_seconds,
            "lecture_render": lecture_seconds,
            "png": png_written[0].1,
            "exr": exr_seconds,
            "outputs": outputs_seconds,
            "total": run_start.elapsed().as_secs_f64(),
        },
        "mrays_per_second": mrays,
        "lit": shader.lit_cost().map(|(rays, seconds)| serde_json::json!({
            "shadow_rays": rays.shadow,
            "secondary_rays": rays.secondary,
            "seconds": seconds,
            "mrays_per_second": (rays.shadow + rays.secondary) as f64 / seconds.max(1e-9) / 1e6,
            "primary_shadow_rays": rays.primary_shadow,
            "primary_shadow_seconds": primary_shadow_seconds(&rays),
            "primary_shadow_mrays_per_second":
                rays.primary_shadow as f64 / primary_shadow_seconds(&rays).max(1e-9) / 1e6,
            "primary_shadow_trace_seconds": per_thread(rays.primary_shadow_trace_nanos),
            "primary_shadow_trace_mrays_per_second": rays.primary_shadow as f64
                / per_thread(rays.primary_shadow_trace_nanos).max(1e-9)
                / 1e6,
            "note": format!("the lit pass of a lit shading (phong, blinn_phong): every pixel's colour, \
                     its shadow rays (one a light facing the surface) and its reflected and \
                     refracted rays; seconds and Mrays/s count that pass, with its shading, \
                     not the primary trace. primary_shadow: the shadow rays from the camera \
                     rays' hits, which blocks of {b} x {b} pixels send together towards each light \
                     (a beam walked once through the shadow BVH, then each ray tests the \
                     objects it left, on the packet kernel's lanes a packet of rays at a time); \
                     their seconds are their own time (setting the rays up from the hits: the \
                     offset origins, the directions and whether the light faces the hit; then the \
                     beams, the walks and the tests; not the shading), summed over the threads and \
                     divided by their number; primary_shadow_trace: the part of that after the rays \
                     were set up: the beams, walks and tests; reflected and refracted rays and their \
                     shadow rays go one at a time",
                b = render::LIT_BLOCK
            ),
        })),
        "note": "seconds: bvh_build = building the BVH (0 without one); hit_buffers = allocating the \
                 per-pixel t and object id (8 or 12 bytes a pixel) and faulting their pages in, on \
                 every core; trace = the closest-hit loop only, writing t and the id of each pixel; \
                 error_sample = measuring the error (error: a deterministic sample of pixels against \
                 the teaching loop one precision higher, from the same rounded inputs); images = building the 8-bit sRGB buffer \
                 from them and encoding it as PNG; lecture_render = render.lecture.png, every pixel by the lecture's forms, encoded \
                 (lecture: whether it was made, and how many pixels show another object than render.png); png, exr = writing the PNG files and encoding and atomically writing the EXR, run side by side (the EXR's ten \
                 channels are computed from the hits while it is written); outputs = both, wall \
                 clock; total = the whole run up to here. cost: intersection tests and BVH nodes per \
                 ray count work, not time, and are the same on every machine. Timings are the only \
                 values of any output that vary between runs.",
    });
    let mut files: Vec<PathBuf> = png_written.into_iter().map(|(p, _)| p).collect();
    files.push(config.out.join("render.exr"));
    files.extend(
        output::write_all(
            &config.out,
            vec![Artifact::json("render.json", numbers)],
            meta,
        )?
        .into_iter()
        .map(|(p, _)| p),
    );
    let lanes = kernel.lanes::<T>();
    let accel_note = match &bvh {
        Some(_) => format!("bvh {:.1} ms", build_seconds * 1e3),
        None => "no bvh".to_string(),
    };
    let a = &error.accuracy;
    let wrong = a.false_hits + a.false_misses;
    let verdicts = if wrong == 0 {
        String::new()
    } else {
        format!(
            ", {}, {}",
            output::count(a.false_hits as usize, "false hit", "false hits"),
            output::count(a.false_misses as usize, "false miss", "false misses")
        )
    };
    let line = format!(
        ", render {trace_seconds:.3} s = {mrays:.1} Mrays/s ({} {}×{lanes}, {accel_note}, {:.2} tests/ray) · t error ≤ {:.1e}, surface ≤ {:.1e} (max over {} vs {}{verdicts})",
        kernel.name(),
        kernel.isa_name(),
        cost.tests_per_ray(),
        a.t_relative_error.max,
        a.surface_distance.max,
        output::count(error.pixels as usize, "pixel", "pixels"),
        error.reference,
    );
    let line = match shader.lit_cost() {
        Some((rays, seconds)) => format!(
            "{line} · lit {seconds:.3} s: {} shadow and {} secondary rays = {:.1} Mrays/s \
             (the camera hits' shadow rays alone: {:.3} s = {:.1} Mrays/s, {:.3} s = {:.1} Mrays/s \
             after their set-up)",
            rays.shadow,
            rays.secondary,
            (rays.shadow + rays.secondary) as f64 / seconds.max(1e-9) / 1e6,
            primary_shadow_seconds(&rays),
            rays.primary_shadow as f64 / primary_shadow_seconds(&rays).max(1e-9) / 1e6,
            per_thread(rays.primary_shadow_trace_nanos),
            rays.primary_shadow as f64
                / per_thread(rays.primary_shadow_trace_nanos).max(1e-9)
                / 1e6,
        ),
        None => line,
    };
    Ok((files, line))
}

/// The camera hits' shadow rays' own time ([`crate::shading::RayCounts::primary_shadow_nanos`],
/// summed over the threads), over the thread count: their share of the lit pass's wall
/// clock, were the threads kept equally busy.
fn primary_shadow_seconds(rays: &crate::shading::RayCounts) -> f64 {
    per_thread(rays.primary_shadow_nanos)
}

/// Nanoseconds summed over the threads, as seconds over the thread count.
fn per_thread(nanos: u64) -> f64 {
    nanos as f64 / 1e9 / rayon::current_num_threads() as f64
}

/// A progress bar on stderr for long runs, counting image rows over every per-pixel pass
/// (rays, sphere, slab3d, render): hidden unless stderr is a terminal and the run has
/// already taken 0.3 s (short runs stay silent).
struct Progress {
    bar: indicatif::ProgressBar,
    start: Instant,
    terminal: bool,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    fn new(rows: u64) -> Progress {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(rows),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("tracing {bar:40} {pos}/{len} rows, {eta} left")
        {
            bar.set_style(style);
        }
        Progress {
            bar,
            start: Instant::now(),
            terminal: std::io::stderr().is_terminal(),
            shown: std::sync::atomic::AtomicBool::new(false),
        }
    }

    fn row_done(&self) {
        use std::sync::atomic::Ordering;
        self.bar.inc(1);
        if self.terminal
            && !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed().as_secs_f64() > 0.3
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
