//! The acquisition journal: an append-only JSON-lines file, one line per acquired point,
//! flushed to disk (fsync) before the robot moves again, so a killed run can be resumed
//! without losing or repeating a point.
//!
//! The first line identifies the job and a hash of its plan; `--resume` refuses a journal
//! written for another plan. A last line cut short by a crash is discarded on resume.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use crate::role::Role;

/// The journal's first line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JournalHeader {
    /// Format version.
    pub robcal_journal: u32,
    /// The job's name.
    pub job: String,
    /// SHA-256 of the plan (targets and roles), hex.
    pub plan: String,
}

/// One acquired point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JournalEntry {
    /// Index of the point in the acquisition order.
    pub index: usize,
    /// Region (volume) name.
    pub region: String,
    /// What the point is for: `calibration`, `held-out`, `validation-nominal`,
    /// `validation-compensated`, `validation-iterated`.
    pub role: Role,
    /// Joint values the controller reported (deg, mm for prismatic joints). The calibration
    /// reads them from here, not from the values in memory, so that a resumed or re-analysed
    /// run computes from the same numbers as the run that wrote them (docs/architecture.md,
    /// "Units on the way").
    pub joints: Vec<f64>,
    /// TCP position the controller reported (mm), when it reports one.
    pub controller_tcp: Option<[f64; 3]>,
    /// Measured TCP position in the device frame (mm).
    pub measured: [f64; 3],
    /// Measured orientation (deg, fixed-axis XYZ), when the device gives one.
    pub orientation: Option<[f64; 3]>,
    /// The device's stated position σ (mm), when recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty_mm: Option<f64>,
    /// The device's stated orientation σ (rad), when it states one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_sigma_rad: Option<f64>,
    /// Seconds since the Unix epoch when the point was recorded.
    pub time: f64,
}

/// An open journal.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    entries: Vec<JournalEntry>,
    /// The line of each entry in the file.
    lines: Vec<u64>,
}

/// A journal's entries as read, with their lines, and the length of its complete lines.
#[derive(Debug, Clone)]
pub struct JournalContents {
    /// The entries in file order.
    pub entries: Vec<JournalEntry>,
    /// The line of each entry.
    pub lines: Vec<u64>,
    /// Bytes up to the end of the last complete line.
    good_len: u64,
}

fn refuse_folder(path: &Path) -> anyhow::Result<()> {
    if path.is_dir() {
        bail!(
            "{}: is a folder, where the run's journal file should be; remove or rename it",
            path.display()
        );
    }
    Ok(())
}

impl Journal {
    /// Starts a new journal at `path`; refuses to overwrite an existing one.
    pub fn create(path: &Path, header: &JournalHeader) -> anyhow::Result<Journal> {
        refuse_folder(path)?;
        let mut file = OpenOptions::new().write(true).create_new(true).open(path).with_context(|| {
            format!(
                "cannot create journal {} (if a previous run was interrupted, continue it with --resume, or remove the output folder)",
                path.display()
            )
        })?;
        writeln!(file, "{}", serde_json::to_string(header)?)?;
        file.sync_all()
            .with_context(|| format!("cannot sync {}", path.display()))?;
        Ok(Journal {
            path: path.to_path_buf(),
            file,
            entries: Vec::new(),
            lines: Vec::new(),
        })
    }

    /// Reads an existing journal without changing it; its header must match `header`. A last
    /// line cut short by a crash is left out.
    pub fn read(path: &Path, header: &JournalHeader) -> anyhow::Result<JournalContents> {
        refuse_folder(path)?;
        let size = std::fs::metadata(path)
            .with_context(|| format!("cannot open journal {}", path.display()))?
            .len();
        if size > super::limits::MAX_FILE_BYTES {
            bail!(
                "{}: larger than {} MiB, not a journal of this plan",
                path.display(),
                super::limits::MAX_FILE_BYTES >> 20
            );
        }
        let file =
            File::open(path).with_context(|| format!("cannot open journal {}", path.display()))?;
        let mut reader = BufReader::new(file);
        let mut contents = JournalContents {
            entries: Vec::new(),
            lines: Vec::new(),
            good_len: 0,
        };
        let mut line = String::new();
        let mut line_no = 0;
        loop {
            line.clear();
            let read = reader
                .read_line(&mut line)
                .with_context(|| format!("{}:{}: cannot read", path.display(), line_no + 1))?;
            if read == 0 {
                break;
            }
            line_no += 1;
            if !line.ends_with('\n') {
                // Cut short by a crash: never completed, so never counted as acquired.
                tracing::warn!(
                    "{}:{line_no}: discarding an incomplete last line",
                    path.display()
                );
                break;
            }
            if line_no == 1 {
                let found: JournalHeader = serde_json::from_str(&line).with_context(|| {
                    format!("{}:1: not a robcal journal header", path.display())
                })?;
                if &found != header {
                    bail!(
                        "{}: the journal was written for another plan (job `{}`, plan {}); this job's plan is {}",
                        path.display(),
                        found.job,
                        found.plan,
                        header.plan
                    );
                }
            } else {
                let entry: JournalEntry = serde_json::from_str(&line).with_context(|| {
                    format!("{}:{line_no}: not a journal entry", path.display())
                })?;
                contents.entries.push(entry);
                contents.lines.push(line_no);
            }
            contents.good_len += read as u64;
        }
        if line_no == 0 {
            bail!("{}: empty journal, nothing to resume", path.display());
        }
        Ok(contents)
    }

    /// Opens an existing journal to continue it ([`Journal::read`]), dropping a torn last line.
    pub fn resume(path: &Path, header: &JournalHeader) -> anyhow::Result<Journal> {
        let contents = Self::read(path, header)?;
        let mut file = OpenOptions::new()
            .write(true)
            .open(path)
            .with_context(|| format!("cannot open journal {} to resume", path.display()))?;
        file.set_len(contents.good_len)?;
        file.seek(SeekFrom::End(0))?;
        file.sync_all()?;
        Ok(Journal {
            path: path.to_path_buf(),
            file,
            entries: contents.entries,
            lines: contents.lines,
        })
    }

    /// Appends a point and makes it durable before returning.
    pub fn append(&mut self, entry: JournalEntry) -> anyhow::Result<()> {
        let line = serde_json::to_string(&entry)? + "\n";
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.sync_data())
            .with_context(|| format!("cannot write journal {}", self.path.display()))?;
        let line = self.lines.last().map_or(2, |l| l + 1);
        self.entries.push(entry);
        self.lines.push(line);
        Ok(())
    }

    /// The recorded entry for (role, index), if any.
    pub fn find(&self, role: Role, index: usize) -> Option<&JournalEntry> {
        self.entries
            .iter()
            .find(|e| e.index == index && e.role == role)
    }

    /// Where the entry for (role, index) is in [`Journal::entries`], if any.
    pub fn position(&self, role: Role, index: usize) -> Option<usize> {
        self.entries
            .iter()
            .position(|e| e.index == index && e.role == role)
    }

    /// All entries, in the order recorded.
    pub fn entries(&self) -> &[JournalEntry] {
        &self.entries
    }

    /// The line of each entry, in the order of [`Journal::entries`].
    pub fn lines(&self) -> &[u64] {
        &self.lines
    }

    /// Where the journal is.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Seconds since the Unix epoch, now.
pub fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> JournalHeader {
        JournalHeader {
            robcal_journal: 1,
            job: "j".into(),
            plan: "abc".into(),
        }
    }

    fn entry(index: usize) -> JournalEntry {
        JournalEntry {
            index,
            region: "a".into(),
            role: Role::Calibration,
            joints: vec![1.0, 2.0],
            controller_tcp: None,
            measured: [1.0, 2.0, 3.0],
            orientation: None,
            uncertainty_mm: None,
            orientation_sigma_rad: None,
            time: 0.0,
        }
    }

    #[test]
    fn resume_keeps_points_and_drops_a_torn_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        let mut j = Journal::create(&path, &header()).unwrap();
        j.append(entry(0)).unwrap();
        j.append(entry(1)).unwrap();
        drop(j);
        let before = std::fs::read(&path).unwrap();
        // A crash in the middle of writing the third line.
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"{\"index\":2,\"reg")
            .unwrap();
        let mut j = Journal::resume(&path, &header()).unwrap();
        assert_eq!(j.entries().len(), 2);
        assert!(j.find(Role::Calibration, 1).is_some() && j.find(Role::Calibration, 2).is_none());
        j.append(entry(2)).unwrap();
        let after = std::fs::read(&path).unwrap();
        assert_eq!(&after[..before.len()], &before[..]);
        assert!(Journal::create(&path, &header()).is_err());
    }

    #[test]
    fn resume_refuses_another_plan() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        Journal::create(&path, &header()).unwrap();
        let other = JournalHeader {
            plan: "def".into(),
            ..header()
        };
        let err = Journal::resume(&path, &other).unwrap_err().to_string();
        assert!(err.contains("another plan"), "{err}");
    }

    #[test]
    fn a_folder_in_the_journal_place_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        std::fs::create_dir(&path).unwrap();
        for err in [
            Journal::create(&path, &header()).unwrap_err(),
            Journal::resume(&path, &header()).unwrap_err(),
        ] {
            let err = format!("{err:#}");
            assert!(err.contains("journal.jsonl: is a folder"), "{err}");
        }
    }
}
