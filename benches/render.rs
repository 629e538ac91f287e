//! Speed of the render's trace (what `render.json` calls `trace`: the closest-hit loop
//! writing `t` and the object id per pixel, no image output), in rays per second, for
//! every kernel this CPU runs: `cargo bench --bench render`.
//!
//! Kernels: `scalar` (the teaching loop), then the packet kernel on each instruction set
//! (`portable`, `sse2`, `avx2`, `avx512`, as available), each without and with the BVH
//! (`+bvh`). Every kernel is checked against the teaching loop before it is timed (as
//! tinybvh's speed test does): a speed is never reported for a wrong answer.
//!
//! Scenes:
//! - the default scene (3 spheres, 2 boxes) at 1920×1080;
//! - 100, and 10 000, random spheres at 1920×1080;
//! - 1 to 8 random spheres at 960×540 (`threshold_*`: where the BVH starts to pay);
//! - building the BVH of 10 000 spheres.
//!
//! The random scenes come from [`random_spheres`], from a fixed seed: centres uniform in
//! [−8, 8] × [−5, 5] × [−10, 2], radii uniform in a range that keeps the coverage similar
//! (0.2 … 0.8 for 100 spheres, 0.02 … 0.12 for 10 000), camera at (0, 0, 12) looking at
//! the origin, 50° vertical field of view. `benches/vs_mitsuba.py` builds the same scenes.
#![allow(non_snake_case)] // D is the lecture's symbol.

use divan::Bencher;
use divan::counter::ItemsCount;
use tracer::arch::{Element, Isa};
use tracer::scene::Scene;
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::render::bvh::Bvh;
use tracer::stages::render::{Kernel, RenderScene, closest_hit, trace};

fn main() {
    divan::main();
}

/// A small xorshift generator, so the scenes are the same on every run.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A scene of `n` random spheres (TOML text), seed 2026.
pub fn random_spheres(n: usize, radius: (f64, f64), size: [u32; 2]) -> String {
    let mut rng = Rng(2026);
    let mut text = format!(
        "[camera]\neye = [0, 0, 12]\ncoi = [0, 0, 0]\nfov_y = 50\nresolution = [{}, {}]\n",
        size[0], size[1]
    );
    for _ in 0..n {
        let c = [
            rng.uniform(-8.0, 8.0),
            rng.uniform(-5.0, 5.0),
            rng.uniform(-10.0, 2.0),
        ];
        let r = rng.uniform(radius.0, radius.1);
        let col = [
            rng.uniform(0.1, 1.0),
            rng.uniform(0.1, 1.0),
            rng.uniform(0.1, 1.0),
        ];
        text.push_str(&format!(
            "[[sphere]]\ncenter = [{}, {}, {}]\nradius = {r}\ncolor = [{}, {}, {}]\n",
            c[0], c[1], c[2], col[0], col[1], col[2]
        ));
    }
    text
}

/// Every kernel of this CPU, as bench arguments: `scalar`, then `<isa>` and `<isa>+bvh`.
fn kernels() -> Vec<String> {
    let mut v = vec!["scalar".to_string()];
    for isa in Isa::available() {
        v.push(isa.name().to_string());
        v.push(format!("{}+bvh", isa.name()));
    }
    v
}

/// The kernel and whether it uses the BVH, from a bench argument.
fn parse(arg: &str) -> (Kernel, bool) {
    let (isa, bvh) = match arg.strip_suffix("+bvh") {
        Some(isa) => (isa, true),
        None => (arg, false),
    };
    if isa == "scalar" {
        (Kernel::Scalar, false)
    } else {
        (
            Kernel::Packet(Isa::named(isa).expect("listed by kernels()")),
            bvh,
        )
    }
}

fn bench_scene<T: Element>(bencher: Bencher, scene: Scene, arg: &str) {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(&scene);
    let (kernel, use_bvh) = parse(arg);
    let bvh = use_bvh.then(|| Bvh::build(&rs, plane.e));
    // Checked before it is timed: the same hits as the teaching loop, on every pixel of
    // every k-th row (k so that the check costs at most about 10⁹ ray–object tests).
    let (hits, _) = trace(&rs, &plane, kernel, bvh.as_ref(), &|| ());
    let objects = rs.colors.len().max(1) as u64;
    let step = (u64::from(plane.X) * u64::from(plane.Y) * objects / 1_000_000_000).max(1);
    for r in (0..plane.Y).step_by(step as usize) {
        for i in 0..plane.X {
            let D = direction_camera(&plane, i, plane.Y - 1 - r);
            let k = (r * plane.X + i) as usize;
            let want = closest_hit(&rs, plane.e, D).map(|(t, id)| (t, id as i32));
            let got = hits.hit(k).map(|(t, id)| (t, id as i32));
            assert!(
                want == got,
                "{arg} differs from the teaching loop at pixel {k}"
            );
        }
    }
    let rays = u64::from(plane.X) * u64::from(plane.Y);
    bencher
        .counter(ItemsCount::new(rays))
        .bench(|| trace(&rs, &plane, kernel, bvh.as_ref(), &|| ()));
}

#[divan::bench(types = [f32, f64], args = kernels(), sample_count = 10, sample_size = 1)]
fn default_scene_1920x1080<T: Element>(bencher: Bencher, kernel: &str) {
    let mut scene = Scene::load(None).unwrap();
    scene.set_resolution([1920, 1080]).unwrap();
    bench_scene::<T>(bencher, scene, kernel);
}

#[divan::bench(types = [f32, f64], args = kernels(), sample_count = 5, sample_size = 1)]
fn spheres_100_1920x1080<T: Element>(bencher: Bencher, kernel: &str) {
    let text = random_spheres(100, (0.2, 0.8), [1920, 1080]);
    bench_scene::<T>(bencher, Scene::parse("spheres_100", &text).unwrap(), kernel);
}

#[divan::bench(types = [f32, f64], args = ["avx512+bvh", "avx2+bvh", "sse2+bvh", "portable+bvh"], sample_count = 5, sample_size = 1)]
fn spheres_10000_1920x1080<T: Element>(bencher: Bencher, kernel: &str) {
    if Isa::named(kernel.trim_end_matches("+bvh")).is_none() {
        return; // not on this CPU
    }
    let text = random_spheres(10_000, (0.02, 0.12), [1920, 1080]);
    bench_scene::<T>(
        bencher,
        Scene::parse("spheres_10000", &text).unwrap(),
        kernel,
    );
}

/// Where the BVH starts to pay: `n` spheres, the widest instruction set, with and without.
#[divan::bench(args = [1, 2, 3, 4, 6, 8], sample_count = 20, sample_size = 1)]
fn threshold_no_bvh(bencher: Bencher, n: usize) {
    let text = random_spheres(n, (0.8, 2.0), [960, 540]);
    bench_scene::<f32>(
        bencher,
        Scene::parse("threshold", &text).unwrap(),
        Isa::widest().name(),
    );
}

/// As [`threshold_no_bvh`], with the BVH.
#[divan::bench(args = [1, 2, 3, 4, 6, 8], sample_count = 20, sample_size = 1)]
fn threshold_bvh(bencher: Bencher, n: usize) {
    let text = random_spheres(n, (0.8, 2.0), [960, 540]);
    let arg = format!("{}+bvh", Isa::widest().name());
    bench_scene::<f32>(bencher, Scene::parse("threshold", &text).unwrap(), &arg);
}

/// Building the BVH of 10 000 spheres (on the rayon pool, as a run does).
#[divan::bench(sample_count = 20, sample_size = 1)]
fn bvh_build_10000(bencher: Bencher) {
    let text = random_spheres(10_000, (0.02, 0.12), [1920, 1080]);
    let scene = Scene::parse("spheres_10000", &text).unwrap();
    let rs = RenderScene::<f32>::new(&scene);
    let e = glam::Vec3::new(0.0, 0.0, 12.0);
    bencher
        .counter(ItemsCount::new(10_000u64))
        .bench(|| Bvh::build(&rs, e));
}
