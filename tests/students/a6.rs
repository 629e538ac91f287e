//! Assignment 6: the closest-hit loop, written as a PPM image.

use super::Mistake;
use super::camera::Camera;
use super::scene::Scene;
use super::vec3::V3;
use super::{a3, a5};

/// The colour of pixel (i, j): the nearest object's flat colour, else the background.
fn shade(scene: &Scene, cam: &Camera, i: usize, j: usize, mistakes: &[Mistake]) -> V3 {
    let ray = cam.ray(i, j, mistakes);
    let mut best_t = f64::INFINITY;
    let mut colour = scene.background;
    // The intersection routines only return valid hits (spheres t > 0, boxes in front),
    // so the nearest is the smallest t; the first object in the file wins a tie.
    for s in &scene.spheres {
        if let Some(t) = a3::intersect(&ray, s, mistakes).t {
            if t < best_t {
                best_t = t;
                colour = s.color;
            }
        }
    }
    for b in &scene.boxes {
        if let Some(t) = a5::intersect(&ray, b, mistakes).t {
            if t < best_t {
                best_t = t;
                colour = b.color;
            }
        }
    }
    colour
}

/// round(255·colour), clamped to [0, 1] first.
fn byte(c: f64) -> u8 {
    (255.0 * c.clamp(0.0, 1.0)).round() as u8
}

pub fn submission(scene: &Scene, mistakes: &[Mistake], p3: bool) -> Vec<u8> {
    let cam = Camera::new(&scene.camera, mistakes);
    let magic = if p3 { "P3" } else { "P6" };
    let mut out = format!("{magic}\n{} {}\n255\n", cam.x, cam.y).into_bytes();
    // the top row first: j = Y − 1 down to 0
    for j in (0..cam.y).rev() {
        let mut row = Vec::new();
        for i in 0..cam.x {
            let c = shade(scene, &cam, i, j, mistakes);
            row.extend([byte(c[0]), byte(c[1]), byte(c[2])]);
        }
        if p3 {
            // one pixel a line, so that no line is longer than 70 characters
            for px in row.chunks(3) {
                out.extend(format!("{} {} {}\n", px[0], px[1], px[2]).into_bytes());
            }
        } else {
            out.extend(row);
        }
    }
    out
}
