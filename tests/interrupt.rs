//! Interrupted runs: a full run is cut short by SIGINT, SIGTERM or SIGKILL at seeded
//! random moments. Every output must then decode — the old complete file or the new
//! one — and SIGINT or SIGTERM must leave no temporary (exit 130 or 143). After SIGKILL,
//! which nothing can handle, the next run into the directory removes what was left.
#![cfg(unix)]

mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

const ARGS: [&str; 4] = ["--size", "1024x768", "--out", "out"];

/// The hidden temporaries in `out`.
fn temporaries(out: &Path) -> Vec<String> {
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with(".tracer-"))
        .collect()
}

/// Every output decodes as what it claims to be.
fn check_outputs(out: &Path, names: &[String], context: &str) {
    for name in names {
        let path = out.join(name);
        let ok = match path.extension().and_then(|x| x.to_str()) {
            Some("png") => image::open(&path).is_ok(),
            Some("exr") => exr::prelude::read_all_data_from_file(&path).is_ok(),
            Some("json") => {
                serde_json::from_slice::<serde_json::Value>(&std::fs::read(&path).unwrap()).is_ok()
            }
            _ => true,
        };
        assert!(ok, "{context}: {name} does not decode");
    }
}

#[test]
fn interrupted_runs_leave_complete_files_and_no_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // A complete first run: the old files, and how long a run takes.
    let start = Instant::now();
    let o = tracer(dir.path(), &ARGS);
    let full = start.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), 31, "{names:?}");

    let mut rng = Rng(0x5eed_0010);
    let signals = [libc::SIGINT, libc::SIGTERM, libc::SIGKILL];
    let mut interrupted = [0usize; 3];
    // Until each signal has cut two runs short (at most 30 rounds): a run that finishes
    // before its signal tests only that finished files decode.
    for round in 0..30 {
        if interrupted.iter().all(|&k| k >= 2) {
            break;
        }
        let which = round % 3;
        let sig = signals[which];
        // From 0.1 s in (the handlers are installed first thing, long before; a signal
        // before them would meet the default action) to near the end of a run.
        let delay = Duration::from_millis(100).max(full.mul_f64(rng.uniform(0.05, 0.9)));
        let child = Command::new(env!("CARGO_BIN_EXE_tracer"))
            .args(ARGS)
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        // SAFETY: a signal to our own child, which has not been waited for yet.
        unsafe { libc::kill(child.id() as libc::pid_t, sig) };
        let o = child.wait_with_output().unwrap();
        let context = format!("round {round}, signal {sig} after {delay:?}");
        let err = stderr(&o);
        check_outputs(&out, &names, &context);
        if o.status.success() {
            continue; // Finished before the signal: nothing was cut.
        }
        interrupted[which] += 1;
        match sig {
            libc::SIGINT | libc::SIGTERM => {
                assert_eq!(o.status.code(), Some(128 + sig), "{context}: {err}");
                assert!(
                    err.contains("tracer: interrupted by SIG"),
                    "{context}: {err}"
                );
                assert_eq!(temporaries(&out), Vec::<String>::new(), "{context}");
            }
            _ => {
                assert_eq!(o.status.signal(), Some(libc::SIGKILL), "{context}");
                // The next run, even a quick one, removes the leftovers.
                let left = temporaries(&out);
                let o = tracer(dir.path(), &["--stage", "camera", "--out", "out"]);
                assert!(o.status.success(), "{}", stderr(&o));
                assert_eq!(temporaries(&out), Vec::<String>::new(), "{context}");
                if !left.is_empty() {
                    assert!(
                        stderr(&o).contains("stale temporary"),
                        "{context}: {}",
                        stderr(&o)
                    );
                }
                check_outputs(&out, &names, &context);
            }
        }
    }
    // Each signal really cut some runs short, or the test tested nothing.
    assert!(
        interrupted.iter().all(|&k| k >= 2),
        "{interrupted:?} runs cut short"
    );
}
