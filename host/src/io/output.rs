//! Writing output files and standard output.
//!
//! A command's files are written together ([`OutputFiles`]): each to a temporary file beside
//! its destination, then all renamed into place, so a command that fails leaves no partial
//! outputs and never replaces an existing file with half of its results. No output may be
//! one of the command's input files.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// Writes a whole file (through a temporary file and a rename, so an existing file is
/// replaced only by a complete one).
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut files = OutputFiles::new(&[]);
    files.add(path, text)?;
    files.commit()
}

/// Output files staged in memory and written all at once by [`OutputFiles::commit`].
#[derive(Debug, Default)]
pub struct OutputFiles {
    inputs: Vec<(PathBuf, PathBuf)>,
    files: Vec<(PathBuf, String)>,
}

/// `path` made absolute and with its folder's links resolved, for comparing files that may
/// not exist yet.
fn identity(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

impl OutputFiles {
    /// Outputs of a command that reads `inputs`: none of them may be written.
    pub fn new(inputs: &[&Path]) -> Self {
        OutputFiles {
            inputs: inputs
                .iter()
                .map(|p| (p.to_path_buf(), identity(p)))
                .collect(),
            files: Vec::new(),
        }
    }

    /// Stages `text` for `path`; refuses a path that is an input, a folder, or already staged.
    pub fn add(&mut self, path: &Path, text: &str) -> anyhow::Result<()> {
        if path.as_os_str().is_empty() {
            bail!("an output file name is empty");
        }
        if path.is_dir() {
            bail!(
                "cannot write {}: it is a folder, expected a file name",
                path.display()
            );
        }
        let id = identity(path);
        if let Some((input, _)) = self.inputs.iter().find(|(_, i)| *i == id) {
            bail!(
                "refusing to write {}: it is the input file {}",
                path.display(),
                input.display()
            );
        }
        if self.files.iter().any(|(p, _)| identity(p) == id) {
            bail!("{} is named for two outputs", path.display());
        }
        self.files.push((path.to_path_buf(), text.to_string()));
        Ok(())
    }

    /// Writes every staged file: first all to temporary files (removed again if one fails),
    /// then renames them into place.
    pub fn commit(self) -> anyhow::Result<()> {
        let mut written: Vec<(PathBuf, &Path)> = Vec::new();
        for (path, text) in &self.files {
            let name = path
                .file_name()
                .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
            let temp = path.with_file_name(format!(".{name}.robcal-partial"));
            let result = std::fs::write(&temp, text)
                .with_context(|| format!("cannot write {}", path.display()));
            if let Err(e) = result {
                let _ = std::fs::remove_file(&temp);
                for (t, _) in &written {
                    let _ = std::fs::remove_file(t);
                }
                return Err(e);
            }
            written.push((temp, path));
        }
        for (temp, path) in &written {
            std::fs::rename(temp, path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
}

/// Writes to standard output; a closed pipe (`| head`) is not an error.
pub fn write_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    match std::io::stdout().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(anyhow::Error::new(e).context("cannot write to standard output"))
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_is_written_when_one_output_cannot_be() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("model.toml");
        std::fs::write(&model, "old").unwrap();
        let mut files = OutputFiles::new(&[]);
        files.add(&model, "new").unwrap();
        files
            .add(&dir.path().join("missing/report.json"), "{}")
            .unwrap();
        let err = format!("{:#}", files.commit().unwrap_err());
        assert!(err.contains("missing/report.json"), "{err}");
        assert_eq!(std::fs::read_to_string(&model).unwrap(), "old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn inputs_and_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("m.csv");
        std::fs::write(&data, "q1").unwrap();
        let mut files = OutputFiles::new(&[&data]);
        let other_spelling = dir.path().join(".").join("m.csv");
        let err = files.add(&other_spelling, "x").unwrap_err().to_string();
        assert!(err.contains("is the input file"), "{err}");
        let err = files.add(dir.path(), "x").unwrap_err().to_string();
        assert!(err.contains("is a folder"), "{err}");
        files.add(&dir.path().join("out.toml"), "x").unwrap();
        files.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("out.toml")).unwrap(),
            "x"
        );
        assert_eq!(std::fs::read_to_string(&data).unwrap(), "q1");
    }
}
