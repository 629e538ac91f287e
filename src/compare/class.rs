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
    /// Entries of the class folder that are neither a folder nor a submission's file
    /// (`bob.txt`, a pipe), named so that nobody is left off unseen.
    #[serde(skip)]
    pub skipped: Vec<String>,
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
        let skipped = if self.skipped.is_empty() {
            String::new()
        } else {
            format!(
                "\nnot graded: {} in the class folder {} neither a student's folder nor a {} file: {}",
                self.skipped.len(),
                if self.skipped.len() == 1 { "is" } else { "are" },
                "submission's",
                self.skipped.join(", ")
            )
        };
        format!(
            "grade: {} {} — {} pass, {} FAIL, {} ERROR{}{skipped}",
            self.rows.len(),
            if self.rows.len() == 1 {
                "student"
            } else {
                "students"
            },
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

/// Folders an archive tool leaves beside the students' (macOS's zip, a version
/// control's), never a student.
const NOT_STUDENTS: &[&str] = &["__MACOSX", "__pycache__", "CVS"];

/// The students of a class folder, by name, and the entries that are neither (named in
/// a note): a student is a folder, or a regular file with a submission's extension.
fn students(class: &Path, kind: Submission) -> Result<(Vec<Student>, Vec<String>)> {
    let name = printable_path(class);
    let entries = std::fs::read_dir(class).map_err(|e| {
        Error::Input(format!(
            "error: {name}: cannot read the class folder: {e} (give the folder that holds a folder, or a file, a student)"
        ))
    })?;
    let (mut folders, mut files, mut skipped) = (Vec::new(), Vec::new(), Vec::new());
    for entry in entries {
        let entry = entry.map_err(|e| Error::Input(format!("error: {name}: {e}")))?;
        let path = entry.path();
        let file_name = entry.file_name().to_string_lossy().to_string();
        if file_name.starts_with('.') || NOT_STUDENTS.contains(&file_name.as_str()) {
            continue;
        }
        let has_extension = path
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| extensions(kind).contains(&x.to_ascii_lowercase().as_str()));
        if path.is_dir() {
            folders.push(Student {
                name: file_name,
                path,
                folder: true,
            });
        } else if path.is_file() && has_extension {
            files.push((file_name, path));
        } else {
            // A pipe or a device is never read (it could block for ever).
            skipped.push(crate::scene::printable(&file_name, 60));
        }
    }
    let mut out = folders;
    for (file_name, path) in files {
        let stem = path
            .file_stem()
            .map_or(file_name.clone(), |s| s.to_string_lossy().to_string());
        // A file named like a folder beside it keeps its whole name: two rows, told
        // apart.
        let name = if out.iter().any(|s| s.folder && s.name == stem) {
            file_name
        } else {
            stem
        };
        out.push(Student {
            name,
            path,
            folder: false,
        });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    skipped.sort();
    Ok((out, skipped))
}

/// The names of a folder's entries, for a message (at most ten).
fn listing(folder: &Path) -> String {
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| {
                    let n = crate::scene::printable(&e.file_name().to_string_lossy(), 40);
                    if e.path().is_dir() {
                        format!("{n}/")
                    } else {
                        n
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        return "the folder is empty".to_string();
    }
    let more = names.len().saturating_sub(10);
    names.truncate(10);
    format!(
        "it holds {}{}",
        names.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    )
}

/// The file a student's folder hands in: the one named, a PNG where a PPM is named (or
/// the other way round), the named file one folder down, or the folder's only file of
/// the right kind (or named as asked with one more extension: `a3.jsonl.txt`, as an
/// editor that hides extensions saves it).
fn submission(folder: &Path, file: &str, kind: Submission) -> std::result::Result<PathBuf, String> {
    let named = folder.join(file);
    if named.is_file() {
        return Ok(named);
    }
    if named.is_dir() {
        return Err(format!(
            "{file} is a folder, not a file ({})",
            listing(folder)
        ));
    }
    if kind == Submission::Image {
        for alt in ["png", "ppm"] {
            let p = named.with_extension(alt);
            if p.is_file() {
                return Ok(p);
            }
        }
    }
    let entries: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(|e| format!("cannot read the folder: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    let pick =
        |mut found: Vec<PathBuf>, what: &str| -> Option<std::result::Result<PathBuf, String>> {
            found.sort();
            match found.len() {
                0 => None,
                1 => Some(Ok(found.remove(0))),
                n => Some(Err(format!(
                    "no {file}, and {n} {what} that could be it: {}",
                    found
                        .iter()
                        .map(|p| p.strip_prefix(folder).unwrap_or(p).display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))),
            }
        };
    let below: Vec<PathBuf> = entries
        .iter()
        .filter(|p| p.is_dir())
        .map(|d| d.join(file))
        .filter(|p| p.is_file())
        .collect();
    if let Some(found) = pick(below, "files in folders below") {
        return found;
    }
    let right_kind: Vec<PathBuf> = entries
        .iter()
        .filter(|p| {
            p.is_file()
                && (p
                    .extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| extensions(kind).contains(&x.to_ascii_lowercase().as_str()))
                    || p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(&format!("{file}."))))
        })
        .cloned()
        .collect();
    if let Some(found) = pick(right_kind, "files") {
        return found;
    }
    Err(format!(
        "no submission: no {file} in the folder ({})",
        listing(folder)
    ))
}

/// A field of the CSV: quoted when it holds a comma, a semicolon (the separator of
/// spreadsheets set for it), a quote, a tab or a line break (RFC 4180), and kept from
/// being read as a formula by a spreadsheet (a leading `=`, `+`, `-`, `@`, tab or
/// carriage return gets a `'`, as OWASP advises).
fn csv_field(s: &str) -> String {
    let s = if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if s.contains([',', ';', '"', '\t', '\n', '\r']) {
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
    // The sheet never lands among the submissions (a second run would grade it as a
    // student) nor over the reference.
    let class_dir = std::fs::canonicalize(&config.class).map_err(|e| {
        Error::Input(format!(
            "error: {}: cannot read the class folder: {e}",
            printable_path(&config.class)
        ))
    })?;
    let out_dir = std::path::absolute(&config.out).unwrap_or_else(|_| config.out.clone());
    let out_dir = out_dir
        .ancestors()
        .find_map(|a| {
            std::fs::canonicalize(a)
                .ok()
                .map(|c| c.join(out_dir.strip_prefix(a).unwrap_or(Path::new(""))))
        })
        .unwrap_or(out_dir);
    if out_dir.starts_with(&class_dir) {
        return Err(Error::Input(format!(
            "error: --out {}: inside the class folder {}: the sheet would be graded as a student's file next time; write it elsewhere",
            printable_path(&config.out),
            printable_path(&config.class)
        )));
    }
    if config.out.is_dir() {
        for name in ["grades.csv", "grades.json"] {
            crate::output::check_out_file("--out", &config.out.join(name), &[reference])?;
        }
    }
    let reference_file = std::fs::canonicalize(reference).ok();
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
    // A trace submission is graded on what it carries: without a list of what it must
    // carry, a student who hands in one right quantity would pass.
    if kind == Submission::Trace && rules.trace.required.is_empty() {
        return Err(Error::Input(
            "error: tracer grade needs what every submission must carry: --assignment N, or --require Q,... (without them, a student who hands in one right quantity passes)"
                .to_string(),
        ));
    }
    let (students, skipped) = students(&config.class, kind)?;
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
            // A link out of the student's own folder (or the class's) is not their work,
            // least of all one to the reference.
            let real = std::fs::canonicalize(&path).ok();
            if real.is_some() && real == reference_file {
                return error(
                    "the submission is the reference itself (a link to it)".to_string(),
                    Some(shown),
                );
            }
            let home = if s.folder {
                std::fs::canonicalize(&s.path).ok()
            } else {
                Some(class_dir.clone())
            };
            if let (Some(real), Some(home)) = (&real, &home)
                && !real.starts_with(home)
            {
                return error(
                    format!(
                        "the submission is a link out of the student's folder, to {}",
                        printable_path(real)
                    ),
                    Some(shown),
                );
            }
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
        skipped,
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
        assert_eq!(csv_field("semi;=1+1"), "\"semi;=1+1\"");
        assert_eq!(csv_field("\t=1+1"), "\"'\t=1+1\"");
    }
}
