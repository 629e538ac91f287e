//! A small scene built from the input's numbers (spheres, boxes, a camera, all through
//! the scene checks): no panic, no NaN, and the packet kernel — on every instruction set
//! this CPU has, with and without the BVH — bit for bit the teaching loop.
#![no_main]

use libfuzzer_sys::fuzz_target;
#[path = "../../tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let _accepted = invariants::check_kernels_on_bytes(data);
});
