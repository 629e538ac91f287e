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
    let Some((&rules, rest)) = data.split_first() else {
        return;
    };
    let Some((len, rest)) = rest.split_first_chunk::<4>() else {
        return;
    };
    let len = (u32::from_le_bytes(*len) as usize).min(rest.len());
    let (reference, submission) = rest.split_at(len);
    let assignment = match rules % 7 {
        0 => None,
        n => Some(u32::from(n)),
    };
    invariants::check_compare_bytes(reference, submission, assignment);
});
