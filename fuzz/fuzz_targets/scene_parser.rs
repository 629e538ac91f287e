//! Any bytes into the scene loader: it never panics, and a rejection is an input error
//! (exit status 2) whose message starts with the file name and, but for the size cap,
//! a line and column. An accepted scene holds only values inside the documented limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
#[path = "../../tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let _accepted = invariants::check_scene_bytes(data);
});
