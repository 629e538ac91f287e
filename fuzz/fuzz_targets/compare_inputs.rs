//! Any reference and submission into `tracer compare`: it never panics, a refusal is an
//! input error naming its file, a verdict scores within its total. The input is
//! `[rules][reference length, u32 LE][reference][submission]`; `rules` picks no rules or
//! one assignment's. The seeds (fuzz/corpus/compare_inputs) are the tiny scene's traces
//! and assignment 3's, each beside a student's submission.
#![no_main]

use libfuzzer_sys::fuzz_target;
#[path = "../../tests/common/invariants.rs"]
mod invariants;

fuzz_target!(|data: &[u8]| {
    let _verdict = invariants::check_compare_input(data);
});
