//! The command line (clap definitions only).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use tracer::output::colormap::PngEncoding;
use tracer::precision::PrecisionChoice;
use tracer::report::{FormName, ReportConfig};
use tracer::run::Config;
use tracer::scene::PixelAt;
use tracer::stages::Stage;
use tracer::stages::render::{AccelChoice, KernelChoice};

/// An educational, step-by-step ray tracer: every stage of the "Ray Tracing Basics"
/// lecture writes its diagrams and numbers next to the final image.
#[derive(Debug, Parser)]
#[command(
    name = "tracer",
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    /// Work beside the stage run (without one, the stages run).
    #[command(subcommand)]
    pub command: Option<Command>,

    /// The stage run's flags.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Work that is not a stage run.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Speed against error: every form of every stage (ray directions, sphere, slab, render
    /// kernels) in f32 and f64 on seeded hard-case suites — report.md, report.json,
    /// report.speed_error.svg and .png.
    Report(ReportArgs),
    /// Make every documentation figure again, bit for bit, and nothing else: the runs the
    /// docs' pages print, their kept files copied into --out (run it from the
    /// repository's root, where the scenes are). With --check, write nothing and exit 1
    /// if a committed figure differs.
    Figures(FiguresArgs),
    /// Grade against the tracer: two images (PNG, PPM P3/P6, EXR with --channel) by
    /// mean |Δ|, RMSE, max and the share of pixels over the tolerance; or two traces
    /// (--pixels JSON Lines, --pixel --json objects) quantity by quantity in the
    /// lecture's order, naming the first that differs and a known mistake that explains
    /// the differences. Exit 0 within the tolerance, 1 beyond it, 2 on bad input.
    Compare(CompareArgs),
    /// Grade a class: every student's submission against one reference, as tracer
    /// compare grades it — a table (score, pass/FAIL/ERROR, the first reason) and
    /// grades.csv and grades.json in --out. Exit 0 if every student passes, 1 if not,
    /// 2 on bad input.
    Grade(GradeArgs),
    /// The course lab's command line: render IN (an Open Inventor .iv file, or TOML) at
    /// XRES × YRES with the lab's shading (colour × |N_z|, or --shading phong) and write OUT, a binary PPM
    /// with round(255·colour) in each channel, and nothing else.
    Rt(RtArgs),
    /// The lecture as an interactive page on 127.0.0.1: the render, zoomable to single
    /// pixels; click or hover a pixel to see its trace (the same as --pixel I,J --json) in
    /// the lecture's order beside the stage figures with its ray marked; edit the scene
    /// and render it again. Prints the URL; Ctrl-C stops it (docs/serve.md).
    Serve(ServeArgs),
}

/// `tracer serve`'s arguments.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The scene (.toml or .iv); the embedded default without it.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// The port on 127.0.0.1 (0: one the system chooses, printed in the URL).
    #[arg(long, value_name = "N", default_value_t = 8681)]
    pub port: u16,
}

/// `tracer rt`'s arguments, the lab's own.
#[derive(Debug, Args)]
pub struct RtArgs {
    /// The scene (.iv or .toml).
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// The image to write (a binary PPM).
    #[arg(value_name = "OUT")]
    pub output: PathBuf,
    /// Width in pixels.
    #[arg(value_name = "XRES")]
    pub xres: u32,
    /// Height in pixels.
    #[arg(value_name = "YRES")]
    pub yres: u32,
    /// The shading: normal_z (the lab's colour × |N_z|, the default), or phong or
    /// blinn_phong, lit by the file's lights with shadow rays (docs/shading.md).
    #[arg(long, value_enum, value_name = "S", default_value = "normal_z")]
    pub shading: tracer::scene::Shading,
    /// Generations of reflected and refracted rays for the lit shadings, 0–16.
    #[arg(long, value_name = "N", default_value_t = tracer::shading::DEFAULT_DEPTH,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(tracer::shading::MAX_DEPTH)))]
    pub depth: u32,
}

/// The grading rules `tracer compare` and `tracer grade` share.
#[derive(Debug, Args)]
pub struct GradingArgs {
    /// The rules of assignment N (1–7, docs/assignments/): the quantities every pixel
    /// must carry, or for the image (6) --neighbourhood 3 --max-share 0.002; the file
    /// each student hands in.
    #[arg(long, value_name = "N")]
    pub assignment: Option<u32>,

    /// Traces: quantities every pixel must carry, comma-separated (camera.u, ray.s,
    /// objects.disc, hit, hit.t, render.color, …); a pixel without one fails.
    #[arg(long, value_name = "Q,...", value_delimiter = ',')]
    pub require: Vec<String>,

    /// The tolerance, a number or a fraction: images, per channel in [0, 1] (default
    /// 1.5/255, one 8-bit level and a half; EXR 1e-4); traces, relative to the value's
    /// magnitude, absolute under 1 (default 1e-4).
    #[arg(long, value_name = "T", value_parser = tracer::compare::Tolerance::parse)]
    pub tolerance: Option<tracer::compare::Tolerance>,

    /// Images: match each pixel against the best of its K × K reference neighbours (K
    /// odd, 1–15), which forgives aliasing and one-pixel shifts at edges [default: 1,
    /// or the assignment's].
    #[arg(long, value_name = "K")]
    pub neighbourhood: Option<u32>,

    /// Images: the share of pixels allowed over the tolerance, in [0, 1] [default: 0,
    /// or the assignment's].
    #[arg(long, value_name = "S")]
    pub max_share: Option<f64>,

    /// EXR: compare this channel (Z, t, id, R, …) instead of R G B.
    #[arg(long, value_name = "NAME")]
    pub channel: Option<String>,
}

/// `tracer compare`'s arguments.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The reference: the tracer's image or trace.
    #[arg(value_name = "REF")]
    pub reference: PathBuf,

    /// The submission.
    #[arg(value_name = "TEST")]
    pub test: PathBuf,

    /// The rules.
    #[command(flatten)]
    pub rules: GradingArgs,

    /// Images: write the difference as a heat map (PNG) with its colour bar.
    #[arg(long, value_name = "FILE")]
    pub heatmap: Option<PathBuf>,

    /// Print the result as one JSON object (for grading scripts); an error too.
    #[arg(long)]
    pub json: bool,
}

impl GradingArgs {
    /// The settings of a comparison of `reference` and `test`.
    fn config(self, reference: PathBuf, test: PathBuf) -> tracer::compare::CompareConfig {
        tracer::compare::CompareConfig {
            reference,
            test,
            channel: self.channel,
            tolerance: self.tolerance,
            neighbourhood: self.neighbourhood,
            max_share: self.max_share,
            heatmap: None,
            json: false,
            require: self.require,
            assignment: self.assignment,
        }
    }
}

impl CompareArgs {
    /// The settings of the comparison.
    pub fn config(self) -> tracer::compare::CompareConfig {
        let mut config = self.rules.config(self.reference, self.test);
        config.heatmap = self.heatmap;
        config.json = self.json;
        config
    }
}

/// `tracer grade`'s arguments.
#[derive(Debug, Args)]
pub struct GradeArgs {
    /// The reference: the tracer's image or trace, made with the handout's command.
    #[arg(value_name = "REF")]
    pub reference: PathBuf,

    /// The class: a folder per student holding their file, or one file per student.
    #[arg(value_name = "CLASS")]
    pub class: PathBuf,

    /// The rules.
    #[command(flatten)]
    pub rules: GradingArgs,

    /// The file each student hands in [default: the assignment's, e.g. a3.jsonl].
    #[arg(long, value_name = "NAME")]
    pub file: Option<String>,

    /// Where the sheet goes: grades.csv and grades.json.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

impl GradeArgs {
    /// The settings of the class's grading.
    pub fn config(self) -> tracer::compare::class::ClassConfig {
        tracer::compare::class::ClassConfig {
            compare: self.rules.config(self.reference, PathBuf::new()),
            class: self.class,
            file: self.file,
            out: self.out,
        }
    }
}

/// `tracer figures`' flags.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// The figures directory.
    #[arg(long, value_name = "DIR", default_value = "docs/figures")]
    pub out: PathBuf,

    /// Write nothing; list the figures that differ from what the tracer makes, exit 1
    /// if any does.
    #[arg(long)]
    pub check: bool,
}

/// The settings of one documentation run: its flags parsed as a command line, with
/// `--out out`.
pub fn doc_run_config(args: &[&str], out: &std::path::Path) -> tracer::error::Result<Config> {
    let out = out.to_string_lossy();
    let argv = std::iter::once("tracer")
        .chain(args.iter().copied())
        .chain(["--out", &out]);
    Cli::try_parse_from(argv)
        .map(|cli| cli.run.config())
        .map_err(|e| {
            tracer::error::Error::Input(format!(
                "error: the documentation run `{}` does not parse: {e}",
                args.join(" ")
            ))
        })
}

/// `tracer report`'s flags.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Output directory: report.md, report.json, report.speed_error.svg and .png.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,

    /// Also measure every form on this scene's own primary rays (TOML or an Open Inventor
    /// .iv file; every pixel, up to 2²⁰ evenly spread), measure the render kernels on it
    /// instead of the default scene, and say which precision `--precision auto` picks
    /// for it.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,

    /// Fewer cases and shorter timing, for CI: 2000 cases per family instead of 100 000,
    /// 2 timed passes of at least 2 ms instead of 5 of 20 ms, the render kernels at
    /// 320×240 or less, a user scene's rays capped at 2¹⁴ instead of 2²⁰.
    #[arg(long)]
    pub quick: bool,

    /// Measure only these stages or forms (comma-separated or repeated), e.g.
    /// `--form sphere.stable,slab`; all of them without it.
    #[arg(long, value_enum, value_name = "FORM", value_delimiter = ',')]
    pub form: Vec<FormName>,
}

impl ReportArgs {
    /// The settings of the report.
    pub fn config(self) -> ReportConfig {
        ReportConfig {
            out: self.out,
            scene: self.scene,
            quick: self.quick,
            forms: self.form,
        }
    }
}

/// The stage run's flags (the main form: `tracer [flags]`).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Which lecture stage to run; `all` runs every stage in order.
    /// [default: all; with --pixels, no stage: only the traces are written]
    #[arg(long, value_enum)]
    pub stage: Option<Stage>,

    /// Scene file: TOML, or an Open Inventor .iv file (the course lab's). Without it,
    /// the embedded default scene (scenes/default.toml).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,

    /// Output directory; files are named <stage>.<what>.<ext> [default: out].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Trace pixel I,J step by step (i = column from the left, j = row from the BOTTOM).
    /// Repeatable: the traces follow one another; the diagrams mark the first.
    #[arg(long, value_name = "I,J", value_parser = parse_pixel)]
    pub pixel: Vec<(u32, u32)>,

    /// Trace many pixels as JSON Lines, one object a line with the keys of --pixel
    /// --json: `all`, or a FILE of `I,J` lines (or of JSON objects with a "pixel" key,
    /// such as a student's own traces). To stdout, or to DIR/pixels.jsonl with --out DIR;
    /// no diagrams unless --stage is given.
    #[arg(long, value_name = "all|FILE")]
    pub pixels: Option<String>,

    /// Print the --pixel traces as JSON, one object a line (for autograders).
    #[arg(long, requires = "pixel")]
    pub json: bool,

    /// Override the scene's resolution, e.g. 1920x1080.
    #[arg(long, value_name = "XxY", value_parser = parse_size)]
    pub size: Option<[u32; 2]>,

    /// Arithmetic precision of the ray stages: f32, f64, or auto — f32 unless the scene's
    /// geometry (far eye, huge or distant objects) bounds its error above 1/16 pixel.
    #[arg(long, value_enum, default_value = "auto")]
    pub precision: PrecisionChoice,

    /// Add a 2D ray o + t·D to the slab2d stage (repeatable), e.g. --ray2d 0,0,1,0.5.
    #[arg(long, value_name = "OX,OY,DX,DY", value_parser = parse_ray2d, allow_hyphen_values = true)]
    pub ray2d: Vec<[f64; 4]>,

    /// Which code traces the render: the SIMD packet kernel (auto: the instruction set
    /// chosen by measurement, today the widest; simd: the widest) or the scalar teaching
    /// loop. Every choice gives the same image, bit for bit.
    #[arg(long, value_enum, default_value = "auto")]
    pub kernel: KernelChoice,

    /// Acceleration of the packet kernel: a BVH visited once per 32×16 tile (auto: from
    /// 2 objects on), or none (every ray tests every object). Same image either way.
    #[arg(long, value_enum, default_value = "auto")]
    pub accel: AccelChoice,

    /// Draw every diagram K times larger (1–4), the same drawing at K times the
    /// resolution — 2 for slides. Per-pixel data (render.png, the EXR files) keeps its size.
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(tracer::draw::canvas::MAX_FIGURE_SCALE)))]
    pub figure_scale: u32,

    /// Write each diagram as png, svg, or png,svg. The SVG is the same drawing with its
    /// text as <text> (DejaVu Sans), editable in Inkscape or a browser; per-pixel maps
    /// are embedded in it as images.
    #[arg(long, value_name = "png|svg|png,svg", default_value = "png", value_parser = parse_figures)]
    pub figures: (bool, bool),

    /// Where in each pixel its ray passes: center, s = L + u·(i+½)·W/X + v·(j+½)·H/Y, or
    /// corner, the lecture's literal s = L + u·i·W/X + v·j·H/Y (its lower-left corner).
    /// Every stage, the render and the --pixel trace follow it.
    #[arg(long, value_enum, default_value = "center")]
    pub pixel_at: PixelAt,

    /// How render.png stores linear colour in 8 bits: srgb (the sRGB curve, how a PNG is
    /// displayed: linear 0.85 → 237) or linear (round(255·x): 0.85 → 217, what
    /// `colour × 255` gives). The EXR files are linear floats either way.
    #[arg(long, value_enum, default_value = "srgb")]
    pub png_encoding: PngEncoding,

    /// How the render colours a hit, in place of the scene's `shading`: flat, facing,
    /// normal_z, phong or blinn_phong (lit by the scene's lights, with shadow rays;
    /// docs/shading.md).
    #[arg(long, value_enum, value_name = "S")]
    pub shading: Option<tracer::scene::Shading>,

    /// Generations of reflected and refracted rays for the lit shadings, 0–16 (0: none).
    #[arg(long, value_name = "N", default_value_t = tracer::shading::DEFAULT_DEPTH,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(tracer::shading::MAX_DEPTH)))]
    pub depth: u32,

    /// Also write render.ppm: the same 8-bit image as render.png (--png-encoding
    /// applies), as a binary PPM (P6), the format of the course's lab.
    #[arg(long)]
    pub ppm: bool,

    /// The most memory the run may use, e.g. 8G, 1.5GiB, 512M (powers of 1024). The run
    /// estimates what it needs before any work and refuses (exit 2) beyond this; without
    /// it, beyond what the machine has available.
    #[arg(long, value_name = "SIZE", value_parser = tracer::memory::parse_size)]
    pub memory: Option<u64>,
}

impl RunArgs {
    /// The settings of the run.
    pub fn config(self) -> Config {
        Config {
            stage: self.stage.unwrap_or(Stage::All),
            stage_given: self.stage.is_some(),
            scene: self.scene,
            scene_text: None,
            out_given: self.out.is_some(),
            out: self.out.unwrap_or_else(|| PathBuf::from("out")),
            pixels: self.pixels.as_deref().map(tracer::pixels::PixelSet::parse),
            pixel: self.pixel,
            json: self.json,
            size: self.size,
            precision: self.precision,
            rays2d: self.ray2d,
            kernel: self.kernel,
            accel: self.accel,
            figure_scale: self.figure_scale,
            figures: self.figures,
            pixel_at: self.pixel_at,
            png_encoding: self.png_encoding,
            shading: self.shading,
            depth: self.depth,
            ppm: self.ppm,
            memory: self.memory,
            quiet_traces: false,
        }
    }
}

fn parse_figures(s: &str) -> Result<(bool, bool), String> {
    let (mut png, mut svg) = (false, false);
    for part in s.split(',') {
        match part.trim() {
            "png" => png = true,
            "svg" => svg = true,
            other => {
                return Err(format!(
                    "`{}` is not a figure format: give png, svg or png,svg",
                    tracer::scene::printable(other, 20)
                ));
            }
        }
    }
    Ok((png, svg))
}

fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (i, j) = s
        .split_once(',')
        .ok_or("expected I,J (two whole numbers), e.g. 3,2")?;
    // Whole numbers as every input takes them: `2` or `2.0`.
    let num = |t: &str, name: &str| {
        let n = tracer::pixels::coordinate(t)
            .ok_or_else(|| format!("{name} = `{t}` is not a whole number ≥ 0"))?;
        u32::try_from(n)
            .map_err(|_| format!("{name} = {t} is outside every image (at most 16384 a side)"))
    };
    Ok((num(i, "I")?, num(j, "J")?))
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (x, y) = s
        .split_once(['x', 'X', '×'])
        .ok_or("expected XxY, e.g. 640x480")?;
    let num = |t: &str, name: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("{name} = `{t}` is not a whole number ≥ 0"))
    };
    Ok([num(x, "X")?, num(y, "Y")?])
}

fn parse_ray2d(s: &str) -> Result<[f64; 4], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [ox, oy, dx, dy] = parts.as_slice() else {
        return Err("expected OX,OY,DX,DY (four numbers), e.g. 0,0,1,0.5".to_string());
    };
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{t}` is not a number"))
    };
    Ok([num(ox)?, num(oy)?, num(dx)?, num(dy)?])
}
