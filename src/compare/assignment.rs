//! The eight assignments of `docs/assignments/`, as the grader knows them: what each
//! submission must carry, the file a student hands in, and how an image is graded.
//! `tracer compare … --assignment N` and `tracer grade … --assignment N` apply them; the
//! handouts print the same lists (`tests/assignments.rs` holds the two together).

/// What a submission is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Submission {
    /// JSON Lines of per-pixel quantities.
    Trace,
    /// A PPM (or PNG) image.
    Image,
}

/// One assignment.
#[derive(Clone, Copy, Debug)]
pub struct Assignment {
    /// Its number, 1 to 8.
    pub number: u32,
    /// Its title, as the handout's.
    pub title: &'static str,
    /// The handout, under `docs/assignments/`.
    pub handout: &'static str,
    /// The scene, under `scenes/assignments/`.
    pub scene: &'static str,
    /// The file each student hands in.
    pub file: &'static str,
    /// Trace or image.
    pub kind: Submission,
    /// Traces: the quantities every pixel must carry (`--require`'s names).
    pub require: &'static [&'static str],
    /// Images: the neighbourhood each pixel is matched in.
    pub neighbourhood: u32,
    /// Images: the share of pixels allowed over the tolerance.
    pub max_share: f64,
}

/// Every assignment, in the lecture's order.
pub const ASSIGNMENTS: &[Assignment] = &[
    Assignment {
        number: 1,
        title: "The camera frame",
        handout: "1-camera.md",
        scene: "scenes/assignments/a1_camera.toml",
        file: "a1.jsonl",
        kind: Submission::Trace,
        require: &[
            "camera.N", "camera.n", "camera.U", "camera.u", "camera.v", "camera.H", "camera.W",
            "camera.C", "camera.L",
        ],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 2,
        title: "From a pixel to a ray",
        handout: "2-rays.md",
        scene: "scenes/assignments/a2_rays.toml",
        file: "a2.jsonl",
        kind: Submission::Trace,
        require: &["ray.s", "ray.direction_lecture"],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 3,
        title: "The ray–sphere discriminant",
        handout: "3-sphere.md",
        scene: "scenes/assignments/a3_sphere.toml",
        file: "a3.jsonl",
        kind: Submission::Trace,
        require: &[
            "objects.a",
            "objects.b",
            "objects.c_prime",
            "objects.disc",
            "objects.case",
            "objects.roots",
            "objects.t",
        ],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 4,
        title: "Slabs in 2D",
        handout: "4-slab2d.md",
        scene: "scenes/assignments/a4_slab.toml",
        file: "a4.jsonl",
        kind: Submission::Trace,
        require: &["objects.x", "objects.y"],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 5,
        title: "Slabs in 3D",
        handout: "5-slab3d.md",
        scene: "scenes/assignments/a4_slab.toml",
        file: "a5.jsonl",
        kind: Submission::Trace,
        require: &[
            "objects.x",
            "objects.y",
            "objects.z",
            "objects.tnear",
            "objects.tfar",
            "objects.t",
        ],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 6,
        title: "The closest-hit loop",
        handout: "6-render.md",
        scene: "scenes/assignments/a6_render.toml",
        file: "render.ppm",
        kind: Submission::Image,
        require: &[],
        // Each pixel against the best of its 3 × 3 reference neighbours, and 0.2 % of
        // the pixels (38 of 160 × 120) allowed over: an outline pixel rounded the other
        // way, or a tie between two objects at one t broken the other way, passes; a
        // wrong object in front (hundreds of pixels) does not.
        neighbourhood: 3,
        max_share: 0.002,
    },
    Assignment {
        number: 7,
        title: "The ray in object space",
        handout: "7-transform.md",
        scene: "scenes/assignments/a7_transform.toml",
        file: "a7.jsonl",
        kind: Submission::Trace,
        require: &[
            "objects.e_object",
            "objects.D_object",
            "objects.t",
            "objects.normal",
        ],
        neighbourhood: 1,
        max_share: 0.0,
    },
    Assignment {
        number: 8,
        title: "Shadow rays",
        handout: "8-shadow.md",
        scene: "scenes/assignments/a8_shadow.toml",
        file: "a8.jsonl",
        kind: Submission::Trace,
        require: &[
            "render.lit.p",
            "render.lit.N",
            "render.lit.lights.L",
            "render.lit.lights.N_dot_L",
            "render.lit.lights.blocked_by",
        ],
        neighbourhood: 1,
        max_share: 0.0,
    },
];

/// Assignment `n`, or an error listing the assignments.
pub fn assignment(n: u32) -> crate::error::Result<&'static Assignment> {
    ASSIGNMENTS.iter().find(|a| a.number == n).ok_or_else(|| {
        crate::error::Error::Input(format!(
            "error: --assignment {n}: there are assignments 1 to {}: {}",
            ASSIGNMENTS.len(),
            ASSIGNMENTS
                .iter()
                .map(|a| format!("{} {}", a.number, a.title.to_lowercase()))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}
