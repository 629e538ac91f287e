//! One module per lecture stage, in the lecture's order. Each holds its math as small
//! pure functions (both formulations where the lecture's form has a robust twin) and a
//! `run` entry point that returns the stage's images and numbers as
//! [`crate::output::Artifact`]s. Stages depend on the scene and on earlier stages only.

pub mod camera;
pub mod rays;
pub mod render;
pub mod shadow;
pub mod slab2d;
pub mod slab3d;
pub mod sphere;
pub mod transform;

/// A stage to run (`--stage`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// The camera frame u, v, n and the image plane: camera.frustum.png, camera.json.
    Camera,
    /// The pixel-to-ray mapping, lecture vs camera-space form: rays.grid.png,
    /// rays.directions.png, rays.error.exr, rays.json.
    Rays,
    /// The ray–sphere discriminant cases, lecture vs stable form: sphere.cases.png,
    /// sphere.depth.exr/.png, sphere.diagram.png, sphere.error.exr, sphere.json.
    Sphere,
    /// The 2D slab method on a rectangle and teaching rays: slab2d.intervals.png,
    /// slab2d.json.
    Slab2d,
    /// The 3D slab method, lecture vs robust form: slab3d.faces.png, slab3d.depth.exr,
    /// slab3d.intervals.png, slab3d.json.
    Slab3d,
    /// The ray in an object's own space and the normal back by the inverse transpose:
    /// transform.spaces.png, transform.normals.exr/.png, transform.json.
    Transform,
    /// The closest-hit loop over every object, the final image: render.png, render.exr,
    /// render.json.
    Render,
    /// The shadow ray's self-intersection: no offset, fixed epsilons and the derived
    /// offset against a reference, on the scene and on built-in hard scenes:
    /// shadow.acne.png, shadow.offset.png, shadow.acne.exr, shadow.json.
    Shadow,
    /// Every stage above, in order (the default).
    All,
}

impl Stage {
    /// The stages this choice runs, in lecture order.
    pub fn expand(self) -> Vec<Stage> {
        match self {
            Stage::All => vec![
                Stage::Camera,
                Stage::Rays,
                Stage::Sphere,
                Stage::Slab2d,
                Stage::Slab3d,
                Stage::Transform,
                Stage::Render,
                Stage::Shadow,
            ],
            one => vec![one],
        }
    }

    /// The stage's name as on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Camera => "camera",
            Stage::Rays => "rays",
            Stage::Sphere => "sphere",
            Stage::Slab2d => "slab2d",
            Stage::Slab3d => "slab3d",
            Stage::Transform => "transform",
            Stage::Render => "render",
            Stage::Shadow => "shadow",
            Stage::All => "all",
        }
    }
}
