//! `tracer grade REF CLASS`: every student's submission graded against one reference,
//! as a score sheet — a table on stdout, and `grades.csv` and `grades.json` for a
//! course's grade book.
//!
//! `CLASS` holds a folder per student (the folder's name is the student's, the file in
//! it the one the assignment names), or the submissions themselves as files (the
//! file's name, without its extension, is the student's). The reference is read once
//! and every student is graded against it exactly as `tracer compare` would, on every
//! core, in the class's order.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::json;

use super::{CompareConfig, Loaded, Rules, assignment::Submission};
use crate::error::{Error, Result};
use crate::scene::printable_path;

/// The settings of a class's grading.
#[derive(Clone, Debug)]
pub struct ClassConfig {
    /// The reference and the rules, as `tracer compare` takes them (its `test` unused).
    pub compare: CompareConfig,
    /// The class folder.
    pub class: PathBuf,
    /// The file each student hands in (the assignment's without it).
    pub file: Option<String>,
    /// Where `grades.csv` and `grades.json` go.
    pub out: PathBuf,
}

/// One student's line of the sheet.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// The student (the folder's or the file's name).
    pub student: String,
    /// `pass`, `FAIL` (graded, beyond the tolerance) or `ERROR` (no submission, or one
    /// that cannot be read).
    pub result: &'static str,
    /// Pixels right.
    pub score: u64,
    /// Pixels graded.
    pub total: u64,
    /// The first reason it fails (empty on a pass).
    pub reason: String,
    /// The file graded, when there was one.
    pub file: Option<String>,
}

/// The whole class.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Sheet {
    /// One row a student, in the class folder's order (by name).
    pub rows: Vec<Row>,
    /// The files written.
    #[serde(skip)]
    pub written: Vec<PathBuf>,
}

impl Sheet {
    /// Whether every student passed.
    pub fn all_pass(&self) -> bool {
        self.rows.iter().all(|r| r.result == "pass")
    }

    /// The table a teacher reads.
    pub fn table(&self) -> String {
        let width = self
            .rows
            .iter()
            .map(|r| r.student.chars().count())
            .max()
            .unwrap_or(0)
            .clamp(7, 32);
        let mut lines = vec![format!(
            "{:<width$}  {:<6}  {:>11}  first reason",
            "student", "result", "score"
        )];
        for r in &self.rows {
            let score = format!("{}/{}", r.score, r.total);
            lines.push(
                format!(
                    "{:<width$}  {:<6}  {score:>11}  {}",
                    crate::scene::printable(&r.student, 32),
                    r.result,
                    r.reason
                )
                .trim_end()
                .to_string(),
            );
        }
        lines.join("\n")
    }

    /// One line: how many passed, failed, could not be graded.
    pub fn summary(&self) -> String {
        let count = |k: &str| self.rows.iter().filter(|r| r.result == k).count();
        format!(
            "grade: {} students — {} pass, {} FAIL, {} ERROR{}",
            self.rows.len(),
            count("pass"),
            count("FAIL"),
            count("ERROR"),
            if self.written.is_empty() {
                String::new()
            } else {
                format!(
                    " → {}",
                    self.written
                        .iter()
                        .map(|p| printable_path(p))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        )
    }
}

/// A student and where their submission is.
struct Student {
    name: String,
    /// Their folder, or their file itself.
    path: PathBuf,
    folder: bool,
}

/// The extensions a submission of each kind may have.
fn extensions(kind: Submission) -> &'static [&'static str] {
    match kind {
        Submission::Trace => &["jsonl", "json"],
        Submission::Image => &["ppm", "png"],
    }
}

/// The students of a class folder, by name.
fn students(class: &Path, kind: Submission) -> Result<Vec<Student>> {
    let name = printable_path(class);
    let entries = std::fs::read_dir(class).map_err(|e| {
        Error::Input(format!(
            "error: {name}: cannot read the class folder: {e} (give the folder that holds a folder, or a file, a student)"
        ))
    })?;
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::Input(format!("error: {name}: {e}")))?;
        let path = entry.path();
        let file_name = entry.file_name().to_string_lossy().to_string();
        if file_name.starts_with('.') {
            continue;
        }
        if path.is_dir() {
            out.push(Student {
                name: file_name,
                path,
                folder: true,
            });
        } else if path
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| extensions(kind).contains(&x.to_ascii_lowercase().as_str()))
        {
            let stem = path
                .file_stem()
                .map_or(file_name.clone(), |s| s.to_string_lossy().to_string());
            out.push(Student {
                name: stem,
                path,
                folder: false,
            });
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// The file a student's folder hands in: the one named, a PNG where a PPM is named (or
/// the other way round), or the folder's only file of the right kind.
fn submission(folder: &Path, file: &str, kind: Submission) -> std::result::Result<PathBuf, String> {
    let named = folder.join(file);
    if named.is_file() {
        return Ok(named);
    }
    if kind == Submission::Image {
        for alt in ["png", "ppm"] {
            let p = named.with_extension(alt);
            if p.is_file() {
                return Ok(p);
            }
        }
    }
    let mut candidates: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(|e| format!("cannot read the folder: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| extensions(kind).contains(&x.to_ascii_lowercase().as_str()))
        })
        .collect();
    candidates.sort();
    match candidates.len() {
        1 => Ok(candidates.remove(0)),
        0 => Err(format!("no submission: no {file} in the folder")),
        _ => Err(format!(
            "no {file}, and {} files that could be it: {}",
            candidates.len(),
            candidates
                .iter()
                .map(|p| p
                    .file_name()
                    .map_or(String::new(), |n| n.to_string_lossy().to_string()))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// A field of the CSV: quoted when it holds a comma, a quote or a line break (RFC
/// 4180), and kept from being read as a formula by a spreadsheet (a leading `=`, `+`,
/// `-` or `@` gets a `'`).
fn csv_field(s: &str) -> String {
    let s = if s.starts_with(['=', '+', '-', '@']) {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// Grade a class.
pub fn grade_class(config: &ClassConfig) -> Result<Sheet> {
    let rules = Rules::of(&config.compare)?;
    let reference = &config.compare.reference;
    if !config.class.is_dir() {
        return Err(Error::Input(format!(
            "error: {}: no such class folder (give the folder that holds a folder, or a file, a student)",
            printable_path(&config.class)
        )));
    }
    crate::output::check_out_dir(&config.out)?;
    let file = match (&config.file, rules.assignment) {
        (Some(f), _) => f.clone(),
        (None, Some(a)) => a.file.to_string(),
        (None, None) => {
            return Err(Error::Input(
                "error: tracer grade needs --assignment N or --file NAME: the file each student hands in"
                    .to_string(),
            ));
        }
    };
    let loaded = super::load_reference(reference, &rules)?;
    let (kind, total) = match &loaded {
        Loaded::Image(p, _) => (Submission::Image, u64::from(p.width) * u64::from(p.height)),
        Loaded::Trace(r) => (Submission::Trace, r.len() as u64),
    };
    let students = students(&config.class, kind)?;
    if students.is_empty() {
        return Err(Error::Input(format!(
            "error: {}: the class is empty — no student folders in it (and no {} files)",
            printable_path(&config.class),
            extensions(kind).join(" or ")
        )));
    }
    let rows: Vec<Row> = students
        .par_iter()
        .map(|s| {
            let path = if s.folder {
                submission(&s.path, &file, kind)
            } else {
                Ok(s.path.clone())
            };
            let error = |reason: String, file: Option<String>| Row {
                student: s.name.clone(),
                result: "ERROR",
                score: 0,
                total,
                reason,
                file,
            };
            let path = match path {
                Ok(p) => p,
                Err(reason) => return error(reason, None),
            };
            let shown = printable_path(&path);
            match super::grade(&loaded, reference, &path, &rules, None) {
                Ok(o) => Row {
                    student: s.name.clone(),
                    result: if o.pass { "pass" } else { "FAIL" },
                    score: o.right,
                    total: o.total,
                    reason: o.reason,
                    file: Some(shown),
                },
                Err(e) => {
                    let message = e.to_string();
                    let first = message.lines().next().unwrap_or("");
                    error(
                        first.strip_prefix("error: ").unwrap_or(first).to_string(),
                        Some(shown),
                    )
                }
            }
        })
        .collect();
    let mut sheet = Sheet {
        rows,
        written: Vec::new(),
    };
    std::fs::create_dir_all(&config.out).map_err(|source| Error::Output {
        path: config.out.clone(),
        source,
    })?;
    let mut csv = String::from("student,result,score,total,reason,file\n");
    for r in &sheet.rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{}\n",
            csv_field(&r.student),
            r.result,
            r.score,
            r.total,
            csv_field(&r.reason),
            csv_field(r.file.as_deref().unwrap_or(""))
        ));
    }
    let count = |k: &str| sheet.rows.iter().filter(|r| r.result == k).count();
    let doc = json!({
        "tracer": {"version": env!("CARGO_PKG_VERSION")},
        "reference": printable_path(reference),
        "class": printable_path(&config.class),
        "assignment": rules.assignment.map(|a| a.number),
        "file": file,
        "required": rules.trace.required,
        "counts": {"pass": count("pass"), "fail": count("FAIL"), "error": count("ERROR")},
        "students": sheet.rows,
    });
    for (name, text) in [("grades.csv", csv), ("grades.json", format!("{doc:#}\n"))] {
        let path = config.out.join(name);
        crate::output::write_atomic(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
        sheet.written.push(path);
    }
    Ok(sheet)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_and_never_formulas() {
        assert_eq!(csv_field("alice"), "alice");
        assert_eq!(csv_field("a, b"), "\"a, b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("=HYPERLINK(1)"), "'=HYPERLINK(1)");
    }
}
