//! Atomic file replacement: write to a temporary file in the destination directory,
//! flush it to disk, then rename it over the destination. A reader sees the old file or
//! the new one, never a truncated mix; a failed write leaves the old file untouched and
//! removes the temporary.

use std::io::{self, BufWriter, Write};
use std::path::Path;

use crate::error::{Error, Result};

/// Replace `path` with the bytes `write` produces, atomically.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<&mut std::fs::File>) -> io::Result<()>,
{
    let fail = |source: io::Error| Error::Output {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = super::temporaries::create(dir).map_err(fail)?;
    let tmp_path = tmp.path().to_path_buf();
    let result = (|| {
        {
            // The file itself, not the NamedTempFile, whose errors would name the
            // temporary's path rather than the output's.
            let mut w = BufWriter::new(tmp.as_file_mut());
            write(&mut w)?;
            w.flush()?;
        }
        tmp.as_file().sync_all()?;
        // `persist` renames within one directory, which POSIX makes atomic. On failure
        // the temporary is dropped (deleted) and the destination is untouched.
        tmp.persist(path).map(drop).map_err(|e| e.error)
    })();
    super::temporaries::forget(&tmp_path);
    result.map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomic(&path, |w| w.write_all(b"good")).unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("disk on fire"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "temporary left behind: {names:?}");
    }
}
