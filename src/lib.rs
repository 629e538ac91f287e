//! `tracer`: an educational, step-by-step ray tracer.
//!
//! It follows the "Ray Tracing Basics" lecture — for every pixel, build a ray from the
//! eye, intersect every object, keep the closest hit, else paint the background — and
//! makes each step visible. The module map is the lecture:
//!
//! - [`scene`]: TOML → a validated scene;
//! - [`stages`]: one module per lecture step ([`stages::camera`], [`stages::rays`]);
//! - [`shapes`]: shape math beyond the lecture's sphere and box (transforms, cylinders);
//! - [`output`]: PNG, EXR and JSON files, written atomically;
//! - [`draw`]: the diagram toolkit (tiny-skia, embedded font);
//! - [`trace`]: the `--pixel` step-by-step trace;
//! - [`run`]: a whole run, from settings to files;
//! - [`precision`]: the `f32` / `f64` / double-double number types the math is generic
//!   over; [`raster`]: parallel per-pixel evaluation; [`error`]: errors and exit codes;
//!   [`text`]: text made safe to print; [`frame`]: the camera frame's math.
#![warn(missing_docs)]
#![deny(unsafe_code)] // except in `arch` (SIMD, madvise) and `output::temporaries` (signals)

pub mod arch;
pub mod compare;
pub mod doc_figures;
pub mod draw;
pub mod error;
pub mod frame;
pub mod limits;
pub mod measure;
pub mod memory;
pub mod output;
pub mod pixels;
pub mod precision;
pub mod raster;
pub mod report;
pub mod run;
pub mod scene;
pub mod serve;
pub mod shading;
pub mod shapes;
pub mod stages;
pub mod suggest;
pub mod text;
pub mod trace;
