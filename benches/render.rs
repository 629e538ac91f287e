//! Speed of the render loop alone (the closest-hit loop of `tracer --stage render`,
//! without file output), in rays per second: `cargo bench --bench render`.
//!
//! Scenes:
//! - the default scene (3 spheres, 2 boxes) at 1920×1080;
//! - 100 random spheres at 1920×1080;
//! - 10 000 random spheres at 640×480.
//!
//! The random scenes are generated here, from a fixed seed, by [`random_spheres`]: centres
//! uniform in [−8, 8] × [−5, 5] × [−10, 2], radii uniform in a range that keeps the
//! coverage similar (0.2 … 0.8 for 100 spheres, 0.02 … 0.12 for 10 000), camera at
//! (0, 0, 12) looking at the origin, 50° vertical field of view.

use divan::Bencher;
use divan::counter::ItemsCount;
use tracer::precision::Real;
use tracer::scene::Scene;
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::render::{RenderScene, render};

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

fn prepare<T: Real>(scene: &Scene) -> (RenderScene<T>, ImagePlane<T>) {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    (RenderScene::new(scene), ImagePlane::new(c, &frame))
}

fn bench_scene<T: Real>(bencher: Bencher, scene: Scene) {
    let (rs, plane) = prepare::<T>(&scene);
    let rays = u64::from(plane.X) * u64::from(plane.Y);
    bencher
        .counter(ItemsCount::new(rays))
        .bench(|| render(&rs, &plane, &|| ()));
}

#[divan::bench(types = [f32, f64], sample_count = 10, sample_size = 1)]
fn default_scene_1920x1080<T: Real>(bencher: Bencher) {
    let mut scene = Scene::load(None).unwrap();
    scene.set_resolution([1920, 1080]).unwrap();
    bench_scene::<T>(bencher, scene);
}

#[divan::bench(types = [f32, f64], sample_count = 5, sample_size = 1)]
fn spheres_100_1920x1080<T: Real>(bencher: Bencher) {
    let scene = Scene::parse(
        "spheres_100",
        &random_spheres(100, (0.2, 0.8), [1920, 1080]),
    )
    .unwrap();
    bench_scene::<T>(bencher, scene);
}

#[divan::bench(types = [f32, f64], sample_count = 2, sample_size = 1)]
fn spheres_10000_640x480<T: Real>(bencher: Bencher) {
    let scene = Scene::parse(
        "spheres_10000",
        &random_spheres(10_000, (0.02, 0.12), [640, 480]),
    )
    .unwrap();
    bench_scene::<T>(bencher, scene);
}
