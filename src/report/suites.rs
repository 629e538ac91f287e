//! The hard-case suites of `tracer report`: seeded generators of rays against spheres,
//! rays against boxes, and cameras with pixels — each family built to break one form.
//!
//! Every case is made in `f64` and rounded to the run's precision when it is measured; the
//! reference is computed from the rounded values (the same inputs, one precision higher).
//! The generator's parameters and the seed are part of the report.
#![allow(non_snake_case)] // D, R are the lecture's symbols.

use glam::DVec3;
use serde_json::json;

/// The report's seed.
pub const SEED: u64 = 0x7ACE_2026_1214;

/// A small xorshift generator: the same suites on every run.
pub struct Rng(u64);

impl Rng {
    /// A generator for family `family` of the report's seed.
    pub fn new(family: u64) -> Rng {
        Rng((SEED ^ family.wrapping_mul(0x9E37_79B9_7F4A_7C15)) | 1)
    }
    fn bits(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.bits() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// `10^uniform(lo, hi)`.
    pub fn pow10(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.uniform(lo, hi))
    }
    /// Uniform in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.bits() % n
    }
    /// A uniformly random unit vector.
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let l = v.length();
            if l > 1e-3 && l <= 1.0 {
                return v / l;
            }
        }
    }
    /// A random point in the ball of radius `r` around `c`.
    pub fn in_ball(&mut self, c: DVec3, r: f64) -> DVec3 {
        c + self.unit() * (r * self.uniform(0.0, 1.0).cbrt())
    }
}

/// A ray `e + t·D` against the sphere `(c, R)`.
#[derive(Clone, Copy, Debug)]
pub struct SphereCase {
    /// Origin.
    pub e: DVec3,
    /// Direction (not normalised).
    pub D: DVec3,
    /// Centre.
    pub c: DVec3,
    /// Radius.
    pub R: f64,
}

/// A ray `o + t·D` against the box `[lo, hi]`.
#[derive(Clone, Copy, Debug)]
pub struct BoxCase {
    /// Origin.
    pub o: DVec3,
    /// Direction.
    pub D: DVec3,
    /// Minimum corner.
    pub lo: DVec3,
    /// Maximum corner.
    pub hi: DVec3,
}

/// A camera and some of its pixels.
#[derive(Clone, Debug)]
pub struct RayCase {
    /// Eye.
    pub eye: DVec3,
    /// Centre of interest.
    pub coi: DVec3,
    /// View-up.
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_y: f64,
    /// Resolution.
    pub resolution: [u32; 2],
    /// Pixels `(i, j)`.
    pub pixels: Vec<(u32, u32)>,
}

/// A family of cases.
pub struct Suite<C> {
    /// Short name.
    pub name: &'static str,
    /// What it tests, one sentence.
    pub description: &'static str,
    /// The generator's parameters (with the seed).
    pub params: serde_json::Value,
    /// The cases.
    pub cases: Vec<C>,
}

/// The sphere families, `n` cases each.
pub fn sphere_suites(n: usize) -> Vec<Suite<SphereCase>> {
    let aimed = |rng: &mut Rng, e: DVec3, c: DVec3, R: f64| {
        // Aim at a random point within 1.5 R of the centre: hits, misses and grazes.
        let aim = rng.in_ball(c, 1.5 * R);
        SphereCase {
            e,
            D: aim - e,
            c,
            R,
        }
    };
    vec![
        Suite {
            name: "far spheres",
            description: "a unit sphere 1e2 to 1e6 radii from the eye (in f32, c' = |f|² − R² loses R beyond |f| ≈ 4096 R)",
            params: json!({ "seed": SEED, "family": 1, "R": 1.0, "distance_over_R": "10^U[2, 6]", "aim": "uniform in the ball of 1.5 R" }),
            cases: {
                let mut rng = Rng::new(1);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 1.0);
                        let e = c + rng.unit() * rng.pow10(2.0, 6.0);
                        aimed(&mut rng, e, c, 1.0)
                    })
                    .collect()
            },
        },
        Suite {
            name: "tiny spheres",
            description: "radii 1e-6 to 1e-2 at distances 1 to 10",
            params: json!({ "seed": SEED, "family": 2, "R": "10^U[-6, -2]", "distance": "10^U[0, 1]" }),
            cases: {
                let mut rng = Rng::new(2);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 1.0);
                        let R = rng.pow10(-6.0, -2.0);
                        let e = c + rng.unit() * rng.pow10(0.0, 1.0);
                        aimed(&mut rng, e, c, R)
                    })
                    .collect()
            },
        },
        Suite {
            name: "huge ground spheres",
            description: "radius 1e3 to 1e6 just below the eye (height 0.1 to 10), rays forward and down to grazing",
            params: json!({ "seed": SEED, "family": 3, "R": "10^U[3, 6]", "height": "10^U[-1, 1]", "down": "U[-0.05, 0.3]" }),
            cases: {
                let mut rng = Rng::new(3);
                (0..n)
                    .map(|_| {
                        let R = rng.pow10(3.0, 6.0);
                        let c = DVec3::new(0.0, -R, 0.0);
                        let e = DVec3::new(0.0, rng.pow10(-1.0, 1.0), 0.0);
                        let phi = rng.uniform(0.0, std::f64::consts::TAU);
                        let D = DVec3::new(phi.cos(), -rng.uniform(-0.05, 0.3), phi.sin());
                        SphereCase { e, D, c, R }
                    })
                    .collect()
            },
        },
        Suite {
            name: "tangent rays",
            description: "rays tangent to the sphere in f64 (radii 1e-2 to 1e2, 1 to 1000 radii away)",
            params: json!({ "seed": SEED, "family": 4, "R": "10^U[-2, 2]", "distance_over_R": "10^U[0, 3]" }),
            cases: {
                let mut rng = Rng::new(4);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 10.0);
                        let R = rng.pow10(-2.0, 2.0);
                        let normal = rng.unit();
                        let along = normal.cross(rng.unit()).normalize();
                        let touch = c + normal * R;
                        let e = touch - along * (R * rng.pow10(0.0, 3.0));
                        SphereCase {
                            e,
                            D: along * rng.uniform(0.5, 2.0),
                            c,
                            R,
                        }
                    })
                    .collect()
            },
        },
        Suite {
            name: "eye inside",
            description: "the eye inside the sphere: only the exit root is in front",
            params: json!({ "seed": SEED, "family": 5, "R": "10^U[-1, 2]", "eye": "uniform within 0.95 R" }),
            cases: {
                let mut rng = Rng::new(5);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 10.0);
                        let R = rng.pow10(-1.0, 2.0);
                        let e = rng.in_ball(c, 0.95 * R);
                        SphereCase {
                            e,
                            D: rng.unit() * rng.uniform(0.5, 2.0),
                            c,
                            R,
                        }
                    })
                    .collect()
            },
        },
        Suite {
            name: "eye near the surface",
            description: "the eye just outside the surface (gap 1e-6 to 1e-1 R), rays into the sphere: the near root is tiny beside b, so −b − √Δ cancels in the lecture form — and c' = |f|² − R² itself cancels in every form",
            params: json!({ "seed": SEED, "family": 8, "R": "10^U[-1, 2]", "gap_over_R": "10^U[-6, -1]", "D": "into the inward hemisphere" }),
            cases: {
                let mut rng = Rng::new(8);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 10.0);
                        let R = rng.pow10(-1.0, 2.0);
                        let out = rng.unit();
                        let e = c + out * (R * (1.0 + rng.pow10(-6.0, -1.0)));
                        // A direction with a negative component along the outward normal.
                        let mut D = rng.unit();
                        if D.dot(out) > 0.0 {
                            D -= 2.0 * D.dot(out) * out;
                        }
                        SphereCase {
                            e,
                            D: D * rng.uniform(0.5, 2.0),
                            c,
                            R,
                        }
                    })
                    .collect()
            },
        },
        Suite {
            name: "both roots behind",
            description: "the sphere behind the eye, rays pointing away: two roots, both negative (or a miss)",
            params: json!({ "seed": SEED, "family": 6, "R": "10^U[-1, 1]", "gap_over_R": "10^U[-2, 2]" }),
            cases: {
                let mut rng = Rng::new(6);
                (0..n)
                    .map(|_| {
                        let c = rng.in_ball(DVec3::ZERO, 10.0);
                        let R = rng.pow10(-1.0, 1.0);
                        let away = rng.unit();
                        let e = c + away * (R * (1.0 + rng.pow10(-2.0, 2.0)));
                        let D = (away + rng.unit() * rng.uniform(0.0, 0.3)) * rng.uniform(0.5, 2.0);
                        SphereCase { e, D, c, R }
                    })
                    .collect()
            },
        },
        Suite {
            name: "log-uniform sweep",
            description: "pbrt-v4's shape-test sweep: sphere centres 10^[-8, 8] from the origin, radii 10^[-4, 4], eyes 1 to 1000 radii away",
            params: json!({ "seed": SEED, "family": 7, "centre": "10^U[-8, 8]", "R": "10^U[-4, 4]", "distance_over_R": "10^U[0.01, 3]" }),
            cases: {
                let mut rng = Rng::new(7);
                (0..n)
                    .map(|_| {
                        let c = rng.unit() * rng.pow10(-8.0, 8.0);
                        let R = rng.pow10(-4.0, 4.0);
                        let e = c + rng.unit() * (R * rng.pow10(0.01, 3.0));
                        aimed(&mut rng, e, c, R)
                    })
                    .collect()
            },
        },
    ]
}

/// The box families, `n` cases each.
pub fn box_suites(n: usize) -> Vec<Suite<BoxCase>> {
    let random_box = |rng: &mut Rng| {
        let lo = DVec3::new(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
        );
        let size = DVec3::new(
            rng.pow10(-1.0, 1.0),
            rng.pow10(-1.0, 1.0),
            rng.pow10(-1.0, 1.0),
        );
        (lo, lo + size)
    };
    vec![
        Suite {
            name: "edges and corners",
            description: "rays aimed exactly at a box edge or corner from 10 to 1e5 away (in exact arithmetic tnear = tfar)",
            params: json!({ "seed": SEED, "family": 11, "distance": "10^U[1, 5]", "corner_fraction": 0.25 }),
            cases: {
                let mut rng = Rng::new(11);
                (0..n)
                    .map(|_| {
                        let (lo, hi) = random_box(&mut rng);
                        let free = if rng.below(4) == 0 {
                            3
                        } else {
                            rng.below(3) as usize
                        };
                        let mut target = DVec3::ZERO;
                        for k in 0..3 {
                            target[k] = if k == free {
                                rng.uniform(lo[k], hi[k])
                            } else if rng.below(2) == 0 {
                                lo[k]
                            } else {
                                hi[k]
                            };
                        }
                        let o = target + rng.unit() * rng.pow10(1.0, 5.0);
                        BoxCase {
                            o,
                            D: (target - o).normalize() * rng.uniform(0.5, 2.0),
                            lo,
                            hi,
                        }
                    })
                    .collect()
            },
        },
        Suite {
            name: "origin on a slab plane",
            description: "the origin exactly on a slab plane with that direction component ±0 (0·∞ in the slab arithmetic)",
            params: json!({ "seed": SEED, "family": 12 }),
            cases: {
                let mut rng = Rng::new(12);
                (0..n)
                    .map(|_| {
                        let (lo, hi) = random_box(&mut rng);
                        let k = rng.below(3) as usize;
                        let mut o = rng.in_ball((lo + hi) * 0.5, 10.0);
                        o[k] = if rng.below(2) == 0 { lo[k] } else { hi[k] };
                        let mut D = rng.in_ball((lo + hi) * 0.5, (hi - lo).length()) - o;
                        D[k] = if rng.below(2) == 0 { 0.0 } else { -0.0 };
                        BoxCase { o, D, lo, hi }
                    })
                    .collect()
            },
        },
        Suite {
            name: "direction components ±0",
            description: "one or two direction components exactly ±0, the origin inside or outside those slabs",
            params: json!({ "seed": SEED, "family": 13 }),
            cases: {
                let mut rng = Rng::new(13);
                (0..n)
                    .map(|_| {
                        let (lo, hi) = random_box(&mut rng);
                        let o = rng.in_ball((lo + hi) * 0.5, 2.0 * (hi - lo).length());
                        let mut D = rng.in_ball((lo + hi) * 0.5, (hi - lo).length()) - o;
                        let zeros = 1 + rng.below(2) as usize;
                        let skip = rng.below(3) as usize;
                        for z in 0..zeros {
                            D[(skip + z) % 3] = if rng.below(2) == 0 { 0.0 } else { -0.0 };
                        }
                        BoxCase { o, D, lo, hi }
                    })
                    .collect()
            },
        },
        Suite {
            name: "flat boxes",
            description: "boxes of zero thickness along one axis, rays through and beside them",
            params: json!({ "seed": SEED, "family": 14 }),
            cases: {
                let mut rng = Rng::new(14);
                (0..n)
                    .map(|_| {
                        let (lo, mut hi) = random_box(&mut rng);
                        let k = rng.below(3) as usize;
                        hi[k] = lo[k];
                        let aim = rng.in_ball((lo + hi) * 0.5, 0.75 * (hi - lo).length());
                        let o = aim + rng.unit() * rng.pow10(0.0, 2.0);
                        BoxCase {
                            o,
                            D: aim - o,
                            lo,
                            hi,
                        }
                    })
                    .collect()
            },
        },
        Suite {
            name: "far boxes",
            description: "boxes 1e3 to 1e6 away, rays aimed within 20 % of their size",
            params: json!({ "seed": SEED, "family": 15, "distance": "10^U[3, 6]" }),
            cases: {
                let mut rng = Rng::new(15);
                (0..n)
                    .map(|_| {
                        let (lo, hi) = random_box(&mut rng);
                        let aim = rng.in_ball((lo + hi) * 0.5, 0.6 * (hi - lo).length());
                        let o = aim + rng.unit() * rng.pow10(3.0, 6.0);
                        BoxCase {
                            o,
                            D: aim - o,
                            lo,
                            hi,
                        }
                    })
                    .collect()
            },
        },
    ]
}

/// The camera families, about `n` pixels each.
pub fn ray_suites(n: usize) -> Vec<Suite<RayCase>> {
    let per_camera = 256;
    let cameras = n.div_ceil(per_camera).max(1);
    let camera = |rng: &mut Rng, eye: DVec3| {
        let coi = eye + rng.unit() * rng.pow10(0.0, 1.5);
        let view = (coi - eye).normalize();
        // An up vector well away from the view direction.
        let up = loop {
            let u = rng.unit();
            if u.cross(view).length() > 0.3 {
                break u;
            }
        };
        let resolution = [640, 480];
        let pixels = (0..per_camera)
            .map(|_| (rng.below(640) as u32, rng.below(480) as u32))
            .collect();
        RayCase {
            eye,
            coi,
            up,
            fov_y: rng.uniform(20.0, 100.0),
            resolution,
            pixels,
        }
    };
    vec![
        Suite {
            name: "far eyes",
            description: "the eye 1e3 to 1e6 from the origin: s − e cancels in the lecture form",
            params: json!({ "seed": SEED, "family": 21, "eye": "10^U[3, 6]", "pixels_per_camera": per_camera }),
            cases: {
                let mut rng = Rng::new(21);
                (0..cameras)
                    .map(|_| {
                        let eye = rng.unit() * rng.pow10(3.0, 6.0);
                        camera(&mut rng, eye)
                    })
                    .collect()
            },
        },
        Suite {
            name: "eyes near the origin",
            description: "ordinary cameras within 10 of the origin",
            params: json!({ "seed": SEED, "family": 22, "eye": "within 10", "pixels_per_camera": per_camera }),
            cases: {
                let mut rng = Rng::new(22);
                (0..cameras)
                    .map(|_| {
                        let eye = rng.in_ball(DVec3::ZERO, 10.0);
                        camera(&mut rng, eye)
                    })
                    .collect()
            },
        },
    ]
}
