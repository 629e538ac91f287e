//! What a run needs in memory, estimated before any work starts, and what it may use.
//!
//! A stage's peak is `BASE + per pixel · X·Y + per object · N + per object and thread ·
//! N · threads`. The stages run one after another and each lets go of its data once its
//! files are written, so a run needs its largest stage's peak. The coefficients are
//! measured ([`cost`]; `scripts/memory.sh` measures them again) and rounded up by about
//! a tenth, so the estimate is an upper bound of what was measured; `tests/memory.rs`
//! checks that real runs stay under it, and not far under.
//!
//! Before any work, a run compares its estimate with what it may use: `--memory`, or
//! else what the machine has available (Linux: `MemAvailable` in `/proc/meminfo`, or
//! the cgroup's `memory.max` less its `memory.current` when that is smaller). A run that
//! would need more is refused with exit 2, instead of aborting on an allocation midway.

use crate::stages::Stage;

/// What every run holds whatever its size: the program, its fonts, the figures' canvases
/// (measured: 14.6 MB for `--stage camera` and 17.8 MB for `--stage slab2d` at any
/// size), rounded up.
pub const BASE: u64 = 24 << 20;

/// The memory one stage takes, by precision: `[f32, f64]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cost {
    /// Bytes a pixel.
    pub per_pixel: [u64; 2],
    /// Bytes an object, the loaded scene included.
    pub per_object: u64,
    /// Bytes an object on each thread (a stage that solves every object for each ray
    /// keeps each thread's solves).
    pub per_object_thread: [u64; 2],
}

/// The measured cost of `stage` (peak resident memory by `/usr/bin/time -v`, on the
/// default scene and on one whose objects fill the view, at 1024² and 2048² (sphere: to
/// 4096²), the larger per-pixel slope, and on 10 000 and 100 000
/// objects at 32 × 32 on one and two threads for the per-object ones; Intel Xeon, 2
/// threads), rounded up; measured figures in brackets:
///
/// | stage | B/pixel f32 | f64 | B/object | B/object/thread f32 | f64 |
/// |---|---|---|---|---|---|
/// | camera, slab2d | 0 | 0 | 96 (85) | 0 | 0 |
/// | rays | 24 (21.8) | 24 (21.9) | 96 (90) | 0 | 0 |
/// | sphere | 63 (57) | 63 (57) | 96 (85) | 100 (91) | 224 (205) |
/// | slab3d | 43 (39) | 43 (39) | 310 (282: the BVH over its boxes) | 0 | 0 |
/// | transform | 25 (22.1) | 29 (26.3) | 560 (as render's: the same scene and BVH) | 0 | 0 |
/// | render | 14 (12.5) | 18 (16.5) | 560 (520) | 0 | 64 (60) |
/// | shadow | 40 (26) | 44 (30) | 1200 | 0 | 0 |
///
/// The shadow stage's row is derived and then checked: its hits (8 or 12 bytes a
/// pixel), six classes and an offset (10 bytes), held twice while the bands are joined,
/// the scene's BVH twice (the camera rays' and the shadow rays') and the reference's copy
/// of the scene (twice the render's 560 bytes an object, rounded up); measured in
/// brackets on `scenes/lit.toml` at 2048 × 2048 (124 MB in `f32`, 141 MB in `f64`).
pub fn cost(stage: Stage) -> Cost {
    let c = |per_pixel, per_object, per_object_thread| Cost {
        per_pixel,
        per_object,
        per_object_thread,
    };
    match stage {
        Stage::Camera | Stage::Slab2d | Stage::All => c([0, 0], 96, [0, 0]),
        Stage::Rays => c([24, 24], 96, [0, 0]),
        Stage::Sphere => c([63, 63], 96, [100, 224]),
        Stage::Slab3d => c([43, 43], 310, [0, 0]),
        Stage::Transform => c([25, 29], 560, [0, 0]),
        Stage::Render => c([14, 18], 560, [0, 64]),
        Stage::Shadow => c([40, 44], 1200, [0, 0]),
    }
}

/// A run's estimate: the bytes its largest stage needs, and which stage that is (`None`
/// for a run of traces only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Need {
    /// Bytes.
    pub bytes: u64,
    /// The stage that needs them.
    pub stage: Option<Stage>,
}

/// What a lit shading (`phong`, `blinn_phong`) adds to the render: every pixel's colour,
/// held once for the three images (3 `f32`: 12 bytes a pixel), and a second BVH for the
/// shadow rays, 256 bytes an object — derived, not measured: a bound of 104 bytes, about
/// half a 64-byte node per object (leaves of up to 4), a placed object's 96-byte shape.
pub const LIT: Cost = Cost {
    per_pixel: [12, 12],
    per_object: 256,
    per_object_thread: [0, 0],
};

/// How many plain objects' memory a placed object (an ellipsoid, an oriented box, a
/// cylinder, a cone) costs: 3. Its placement — `A`, `A⁻¹`, `A⁻ᵀ`, `c`, `−A⁻¹c` and `κ`, 16
/// numbers — is held by the render's scene, the packet kernel's and the lecture forms'
/// (280 bytes each in `f64`) and by the reference of the error sample (twice that, in
/// double-double): 1.4 KB in `f64`, against a plain object's 560 B. Measured: 100 000
/// ellipsoids at 64 × 64 peak at 146 MB in `f64` against 70 MB for 100 000 spheres,
/// loading included (`/usr/bin/time`, Intel Xeon).
pub const PLACED_WEIGHT: u64 = 3;

/// What running `stages` at `pixels` pixels on a scene of `objects` objects with
/// `threads` threads needs, in `f64` if `wide`.
pub fn need(stages: &[Stage], pixels: u64, objects: u64, threads: u64, wide: bool) -> Need {
    let p = usize::from(wide);
    let of = |stage: Stage| {
        let c = cost(stage);
        BASE.saturating_add(c.per_pixel[p].saturating_mul(pixels))
            .saturating_add(c.per_object.saturating_mul(objects))
            .saturating_add(
                c.per_object_thread[p]
                    .saturating_mul(objects)
                    .saturating_mul(threads),
            )
    };
    let traces = Need {
        bytes: of(Stage::Camera),
        stage: None,
    };
    let largest = stages
        .iter()
        .map(|&s| Need {
            bytes: of(s),
            stage: Some(s),
        })
        .fold(traces, |a, b| if b.bytes > a.bytes { b } else { a });
    // What the stages before and after it leave behind: memory they free is not all
    // given back to the system (the allocator keeps some of its heap), measured 7–13 %
    // of their peaks (`--stage all` at 2048 × 2048: 544 MB against 492 MB for the sphere
    // stage alone; at 2048 × 1536, 439 against 373); a sixth of the others' is counted.
    let others: u64 = stages
        .iter()
        .map(|&s| of(s) - BASE)
        .fold(0u64, u64::saturating_add)
        .saturating_sub(largest.bytes.saturating_sub(BASE));
    Need {
        bytes: largest.bytes.saturating_add(others / RETAINED_SHARE),
        ..largest
    }
}

/// One in this many bytes of the other stages' peaks is counted as kept ([`need`]).
const RETAINED_SHARE: u64 = 6;

/// What the machine has available, in bytes, and where that figure comes from; `None`
/// where it cannot be read (not Linux).
pub fn available() -> Option<(u64, &'static str)> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let mem = meminfo
        .as_deref()
        .and_then(|m| kib_field(m, "MemAvailable:"));
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
    };
    // cgroup v2: `max` (no limit) does not parse and is skipped.
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .map(|max| max.saturating_sub(read("/sys/fs/cgroup/memory.current").unwrap_or(0)));
    match (mem, cgroup) {
        (Some(m), Some(c)) if c < m => Some((c, "its cgroup's memory.max less memory.current")),
        (Some(m), _) => Some((m, "MemAvailable in /proc/meminfo")),
        (None, Some(c)) => Some((c, "its cgroup's memory.max less memory.current")),
        (None, None) => None,
    }
}

/// The peak resident memory of this process so far (`VmHWM`), where it can be read.
pub fn peak() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    kib_field(&status, "VmHWM:")
}

/// A `Name:   1234 kB` line of a `/proc` file, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line[name.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib.saturating_mul(1024))
}

/// A size as `--memory` takes it: a whole or decimal number with an optional unit, `K`,
/// `M`, `G` or `T` (powers of 1024, as `ulimit` and container limits count), with or
/// without `iB` or `B`: `8G`, `1.5GiB`, `512M`, `1000000000`.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let x: f64 = number
        .parse()
        .map_err(|_| format!("`{s}` is not a size: give e.g. 8G, 1.5GiB or 512M"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => return Err(format!("`{s}` has an unknown unit: use K, M, G or T")),
    };
    let bytes = x * (1u64 << shift) as f64;
    // At least 1 MiB (a run needs more than BASE anyway), at most 2⁶³ bytes.
    if !(bytes >= f64::from(1 << 20) && bytes < 9.2e18) {
        return Err(format!("`{s}` is not a size from 1M to 8E bytes"));
    }
    Ok(bytes as u64)
}

/// Bytes for people: `1.21 GB`, `84.3 MB` (powers of 1000, three digits).
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    let (x, unit) = if b >= 1e12 {
        (b / 1e12, "TB")
    } else if b >= 1e9 {
        (b / 1e9, "GB")
    } else if b >= 1e6 {
        (b / 1e6, "MB")
    } else {
        (b / 1e3, "kB")
    };
    if x >= 100.0 {
        format!("{x:.0} {unit}")
    } else if x >= 10.0 {
        format!("{x:.1} {unit}")
    } else {
        format!("{x:.2} {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_read_in_powers_of_1024() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("512 MB"), Ok(512 << 20));
        assert_eq!(parse_size("2000000"), Ok(2_000_000));
        for bad in ["", "G", "-1G", "1X", "1.2.3G", "100", "1e30", "nan"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_largest_stage_sets_the_need() {
        let all = Stage::All.expand();
        let n = need(&all, 1 << 20, 5, 2, false);
        assert_eq!(n.stage, Some(Stage::Sphere));
        let sphere = (63 << 20) + 96 * 5 + 100 * 5 * 2;
        // camera, slab2d: 96 an object; rays 24 a pixel and 96 an object; slab3d 43 and
        // 310; transform 25 and 560; render 14 and 560; shadow 40 and 1200.
        let others = 2 * 96 * 5
            + (24 << 20)
            + 96 * 5
            + (43 << 20)
            + 310 * 5
            + (25 << 20)
            + 560 * 5
            + (14 << 20)
            + 560 * 5
            + (40 << 20)
            + 1200 * 5;
        assert_eq!(n.bytes, BASE + sphere + others / 6);
        // Many objects and few pixels: the render's BVH, or the sphere stage's solves.
        let n = need(&[Stage::Render], 1024, 1_000_000, 2, false);
        assert_eq!(n.bytes, BASE + 14 * 1024 + 560 * 1_000_000);
        assert_eq!(need(&[], 1 << 30, 5, 2, true).stage, None);
        assert_eq!(need(&all, u64::MAX, u64::MAX, 64, true).bytes, u64::MAX);
    }

    #[test]
    fn proc_fields_are_read_in_bytes() {
        assert_eq!(
            kib_field("VmPeak:\t 10 kB\nVmHWM:\t  2048 kB\n", "VmHWM:"),
            Some(2 << 20)
        );
        assert_eq!(kib_field("VmPeak: 10 kB\n", "VmHWM:"), None);
        assert_eq!(human(1_210_000_000), "1.21 GB");
        assert_eq!(human(84_300_000), "84.3 MB");
    }
}
