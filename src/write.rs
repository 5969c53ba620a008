//! Writing generated files: only those whose content changed.

use std::path::{Path, PathBuf};

use crate::{Error, GeneratedFile};

/// What [`write_files`] did, file by file, in the order given.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WriteReport {
    /// Files created or replaced because their content differed (full paths).
    pub changed: Vec<PathBuf>,
    /// Files left alone because they already had this content (full paths).
    pub unchanged: Vec<PathBuf>,
}

/// Writes `contents` to `path` unless the file already holds exactly that; returns
/// whether it wrote. Missing parent folders are created.
///
/// # Errors
/// [`Error::Write`] when the folder or the file cannot be written.
pub fn write_if_changed(path: &Path, contents: &str) -> Result<bool, Error> {
    if let Ok(old) = std::fs::read(path) {
        if old == contents.as_bytes() {
            return Ok(false);
        }
    }
    let err = |source| Error::Write {
        file: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(err)?;
        }
    }
    std::fs::write(path, contents).map_err(err)?;
    Ok(true)
}

/// Writes every file under `dir` with [`write_if_changed`] and reports which changed.
///
/// # Errors
/// [`Error::Write`] for the first file that cannot be written.
pub fn write_files(dir: &Path, files: &[GeneratedFile]) -> Result<WriteReport, Error> {
    let mut report = WriteReport::default();
    for f in files {
        let path = dir.join(&f.path);
        if write_if_changed(&path, &f.contents)? {
            report.changed.push(path);
        } else {
            report.unchanged.push(path);
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_only_changes() {
        let dir = std::env::temp_dir().join(format!("baclns-write-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let files = vec![
            GeneratedFile {
                path: "a.txt".into(),
                contents: "one".into(),
            },
            GeneratedFile {
                path: "sub/b.txt".into(),
                contents: "two".into(),
            },
        ];
        let r = write_files(&dir, &files).unwrap();
        assert_eq!(r.changed.len(), 2);
        let r = write_files(&dir, &files).unwrap();
        assert_eq!(r.changed.len(), 0);
        assert_eq!(r.unchanged.len(), 2);
        let mut files2 = files.clone();
        files2[1].contents = "three".into();
        let r = write_files(&dir, &files2).unwrap();
        assert_eq!(r.changed, vec![dir.join("sub/b.txt")]);
        assert_eq!(
            std::fs::read_to_string(dir.join("sub/b.txt")).unwrap(),
            "three"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
