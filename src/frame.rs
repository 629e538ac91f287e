//! The camera frame `n, u, v` from the eye, the centre of interest and the view-up: the
//! lecture's first step, below the scene (whose checks reject a degenerate camera at its
//! field) and the camera stage (which draws it and re-exports it).
#![allow(non_snake_case)] // N, U are the lecture's symbols.

use glam::DVec3;

use crate::limits::{MAX_COORDINATE, MIN_LENGTH};

/// Smallest accepted `sin` of the angle between `V_up` and the view direction `n`:
/// 1e-3 (an angle of 0.0573°).
///
/// Derivation: each component of `U = V_up × n` is a difference of two products, so in
/// `f64` its error is at most `γ₂·|V_up|·|n|` per component, `|δU| ≤ √3·γ₂·|V_up|`
/// ≈ 3.8e-16·|V_up|. In exact arithmetic `U ⟂ n`, so the computed `u·n` is
/// `δU·n / |U| ≤ 3.8e-16 / sin∠(V_up, n)`. Keeping that below the promised 1e-12 needs
/// `sin ≥ 3.8e-4`; 1e-3 leaves a margin of 2.6 (measured worst case on the random
/// property test: about 1e-16). Below it the roll of the camera is also ill-determined:
/// a 1e-3 change of `V_up` would turn the image by a visible angle.
pub const MIN_SIN_UP_VIEW: f64 = 1e-3;

/// The camera frame, in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// `N = e − COI`.
    pub N: DVec3,
    /// `n = N / |N|`, pointing from the scene to the eye.
    pub n: DVec3,
    /// `U = V_up × n`.
    pub U: DVec3,
    /// `u = U / |U|`, the image's right.
    pub u: DVec3,
    /// `v = n × u`, the image's up.
    pub v: DVec3,
}

/// Why a camera has no frame.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// `e = COI`: no view direction.
    #[error("camera.coi equals camera.eye, so the view direction N = e − COI is zero")]
    EyeOnCoi,
    /// `|e − COI|` below [`MIN_LENGTH`].
    #[error(
        "camera.coi is only {distance:e} from camera.eye; they must be at least {MIN_LENGTH:e} apart"
    )]
    EyeTooCloseToCoi {
        /// `|N|`.
        distance: f64,
    },
    /// `|e − COI|` above [`MAX_COORDINATE`].
    #[error(
        "camera.coi is {distance:e} from camera.eye; they may be at most {MAX_COORDINATE:e} apart"
    )]
    EyeTooFarFromCoi {
        /// `|N|`.
        distance: f64,
    },
    /// `V_up` zero (or shorter than [`MIN_LENGTH`]).
    #[error(
        "camera.up must be a non-zero vector of length at least {MIN_LENGTH:e}, found [{:e}, {:e}, {:e}]",
        up.x, up.y, up.z
    )]
    UpZero {
        /// The `V_up` given.
        up: DVec3,
    },
    /// `V_up` parallel or nearly parallel to the view direction.
    #[error(
        "camera.up is {what} the view direction (angle {angle_deg:.4}°, sin {sin:.6e}; it must \
         be at least {min_deg:.4}°, i.e. sin ≥ {MIN_SIN_UP_VIEW:e}), so u = V_up × n is undefined",
        what = if *sin == 0.0 { "parallel to" } else { "nearly parallel to" },
        min_deg = MIN_SIN_UP_VIEW.asin().to_degrees()
    )]
    UpParallel {
        /// `sin∠(V_up, n)`.
        sin: f64,
        /// The smaller angle between the lines of `V_up` and `n`, in degrees.
        angle_deg: f64,
    },
}

impl FrameError {
    /// The scene field the error is about.
    pub fn field(&self) -> &'static str {
        match self {
            FrameError::EyeOnCoi
            | FrameError::EyeTooCloseToCoi { .. }
            | FrameError::EyeTooFarFromCoi { .. } => "camera.coi",
            FrameError::UpZero { .. } | FrameError::UpParallel { .. } => "camera.up",
        }
    }
}

/// The camera frame `n, u, v` of `docs/camera.md`, or why there is none.
pub fn camera_frame(eye: DVec3, coi: DVec3, up: DVec3) -> Result<Frame, FrameError> {
    // Step 1: the view direction, pointing back at the eye.
    let N = eye - coi;
    if N == DVec3::ZERO {
        return Err(FrameError::EyeOnCoi);
    }
    let len_N = N.length();
    if len_N < MIN_LENGTH {
        return Err(FrameError::EyeTooCloseToCoi { distance: len_N });
    }
    if len_N > MAX_COORDINATE {
        return Err(FrameError::EyeTooFarFromCoi { distance: len_N });
    }
    let n = N / len_N;

    // Step 2: the image's right, perpendicular to the view-up and to n.
    let len_up = up.length();
    if len_up < MIN_LENGTH {
        return Err(FrameError::UpZero { up });
    }
    let U = up.cross(n);
    let sin = U.length() / len_up;
    if sin < MIN_SIN_UP_VIEW {
        let angle_deg = sin.min(1.0).asin().to_degrees();
        return Err(FrameError::UpParallel { sin, angle_deg });
    }
    let u = U / U.length();

    // Step 3: the image's up completes the right-handed frame.
    let v = n.cross(u);
    Ok(Frame { N, n, U, u, v })
}

/// The orthonormality errors of a frame: `|u·v|, |u·n|, |v·n|` and `||u|−1|, ||v|−1|,
/// ||n|−1|`.
pub fn orthonormality_errors(f: &Frame) -> [f64; 6] {
    [
        f.u.dot(f.v).abs(),
        f.u.dot(f.n).abs(),
        f.v.dot(f.n).abs(),
        (f.u.length() - 1.0).abs(),
        (f.v.length() - 1.0).abs(),
        (f.n.length() - 1.0).abs(),
    ]
}
