//! The plugin index: what each plugin library offers, kept on disk so that a command opens only
//! the library whose component it asks for ([`super::PluginCatalog`]).
//!
//! One JSON file per user: `$ROBCAL_PLUGIN_INDEX` when set (set but empty: no index), else
//! `$XDG_CACHE_HOME/robcal/plugin-index.json`, else `$HOME/.cache/robcal/plugin-index.json`.
//! Each entry is a library file by canonical path, its [`FileStamp`] and what loading it found:
//! its manifest or why it failed; and each search folder, its stamp and the plugin file names
//! in it (a folder of a cargo build holds hundreds of files, and reading it costs more than
//! everything else before the first library is opened; adding, removing or renaming an entry
//! changes the folder's stamp). An entry whose stamp differs from the file's is stale. A
//! missing, unreadable or corrupt index reads as empty. Writing goes to a temporary file in the
//! index's folder, renamed over the old index: a reader sees the old or the new one, never a
//! part, and of two writers at once the last wins (the other's entries are found again later).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use robcal_sdk::ComponentKind;
use robcal_sdk::abi::{ComponentInfo, Manifest};
use serde::{Deserialize, Serialize};

use super::{FileStamp, LibraryState, PluginRegistry};

/// Environment variable naming the index file; set to an empty value, no index is used.
pub const PLUGIN_INDEX_ENV: &str = "ROBCAL_PLUGIN_INDEX";

/// The index file's format; an index of another format reads as empty.
const FORMAT: u32 = 1;

/// What loading a library found.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It loaded; its manifest.
    Loaded(Manifest),
    /// It failed to load; the error as the listing showed it.
    Failed(String),
}

#[derive(Debug, Clone)]
struct Entry {
    stamp: FileStamp,
    outcome: Outcome,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Folder {
    stamp: FileStamp,
    plugins: Vec<String>,
}

/// The index: entries by canonical library path, listings by folder, and where it is kept.
#[derive(Debug, Clone, Default)]
pub struct PluginIndex {
    location: Option<PathBuf>,
    entries: BTreeMap<PathBuf, Entry>,
    folders: BTreeMap<PathBuf, Folder>,
}

impl PluginIndex {
    /// Where the index is kept (see the module documentation); `None` for no index.
    pub fn default_location() -> Option<PathBuf> {
        if let Some(path) = std::env::var_os(PLUGIN_INDEX_ENV) {
            return (!path.is_empty()).then(|| PathBuf::from(path));
        }
        let cache = std::env::var_os("XDG_CACHE_HOME")
            .filter(|p| !p.is_empty())
            .map(PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|p| !p.is_empty())
                    .map(|home| PathBuf::from(home).join(".cache"))
            })?;
        Some(cache.join("robcal").join("plugin-index.json"))
    }

    /// The index kept at `location`: empty when there is none, or it cannot be read or parsed.
    pub fn read(location: Option<PathBuf>) -> PluginIndex {
        let (entries, folders) = location
            .as_deref()
            .and_then(|path| match std::fs::read(path) {
                Ok(bytes) => parse(&bytes)
                    .map_err(|e| {
                        tracing::debug!(index = %path.display(), "plugin index not usable, read as empty: {e}")
                    })
                    .ok(),
                Err(e) => {
                    tracing::debug!(index = %path.display(), "no plugin index: {e}");
                    None
                }
            })
            .unwrap_or_default();
        PluginIndex {
            location,
            entries,
            folders,
        }
    }

    /// Where this index is kept.
    pub fn location(&self) -> Option<&Path> {
        self.location.as_deref()
    }

    /// What loading the library at `canonical` found, if its entry has the file's `stamp`.
    pub fn lookup(&self, canonical: &Path, stamp: &FileStamp) -> Option<&Outcome> {
        self.entries
            .get(canonical)
            .filter(|entry| entry.stamp == *stamp)
            .map(|entry| &entry.outcome)
    }

    /// The plugin file names in folder `dir`, if its listing has the folder's `stamp`.
    pub fn listing(&self, dir: &Path, stamp: &FileStamp) -> Option<&[String]> {
        self.folders
            .get(dir)
            .filter(|folder| folder.stamp == *stamp)
            .map(|folder| folder.plugins.as_slice())
    }

    /// Records the plugin file names found in folder `dir` when it had `stamp`.
    pub fn record_listing(&mut self, dir: &Path, stamp: FileStamp, plugins: Vec<String>) {
        self.folders
            .insert(dir.to_path_buf(), Folder { stamp, plugins });
    }

    /// Records what `registry` found for each of its files, replacing their entries, and the
    /// listings of the folders it searched. A file the registry skipped as a copy of an earlier
    /// one gets that one's outcome.
    pub fn record(&mut self, registry: &PluginRegistry) {
        for dir in registry.searched() {
            // The stamp first: a folder changed while it is read is read again next time.
            if let Some(stamp) = FileStamp::of(&dir.path)
                && let Ok(names) = super::search::plugin_names(&dir.path)
            {
                self.record_listing(&dir.path, stamp, names);
            }
        }
        let libraries = registry.libraries();
        for entry in libraries {
            let outcome = match &entry.state {
                LibraryState::Loaded(library) => Outcome::Loaded(library.manifest().clone()),
                LibraryState::Failed(error) => Outcome::Failed(error.to_string()),
                LibraryState::SameAs(first) => match libraries
                    .iter()
                    .find(|e| e.path == *first)
                    .map(|e| &e.state)
                {
                    Some(LibraryState::Loaded(library)) => {
                        Outcome::Loaded(library.manifest().clone())
                    }
                    _ => continue,
                },
            };
            let (Ok(canonical), Some(stamp)) = (
                std::fs::canonicalize(&entry.path),
                FileStamp::of(&entry.path),
            ) else {
                continue;
            };
            self.entries.insert(canonical, Entry { stamp, outcome });
        }
    }

    /// Writes the index to its location, leaving out files that no longer exist: `Ok(None)`
    /// when it has no location, else the path written.
    pub fn write(&mut self) -> std::io::Result<Option<&Path>> {
        let Some(path) = self.location.as_deref() else {
            return Ok(None);
        };
        self.entries.retain(|file, _| file.exists());
        self.folders.retain(|dir, _| dir.exists());
        let text = serde_json::to_string(&IndexFile {
            format: FORMAT,
            libraries: self
                .entries
                .iter()
                .map(|(path, entry)| StoredEntry::new(path, entry))
                .collect(),
            folders: self
                .folders
                .iter()
                .map(|(path, folder)| StoredFolder {
                    path: path.clone(),
                    folder: folder.clone(),
                })
                .collect(),
        })
        .map_err(std::io::Error::other)?;
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir)?;
        }
        // Unique among the processes and threads writing at once; renamed in one step.
        static WRITES: AtomicU64 = AtomicU64::new(0);
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let temporary = path.with_file_name(format!(
            ".{name}.{}.{}.tmp",
            std::process::id(),
            WRITES.fetch_add(1, Ordering::Relaxed)
        ));
        let written =
            std::fs::write(&temporary, text).and_then(|()| std::fs::rename(&temporary, path));
        if written.is_err() {
            let _ = std::fs::remove_file(&temporary);
        }
        written.map(|()| Some(path))
    }
}

/// The index file as stored.
#[derive(Serialize, Deserialize)]
struct IndexFile {
    format: u32,
    libraries: Vec<StoredEntry>,
    #[serde(default)]
    folders: Vec<StoredFolder>,
}

#[derive(Serialize, Deserialize)]
struct StoredFolder {
    path: PathBuf,
    #[serde(flatten)]
    folder: Folder,
}

#[derive(Serialize, Deserialize)]
struct StoredEntry {
    path: PathBuf,
    stamp: FileStamp,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    library: Option<StoredManifest>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    failed: Option<String>,
}

#[derive(Serialize, Deserialize)]
struct StoredManifest {
    library: String,
    version: String,
    sdk_version: String,
    components: Vec<StoredComponent>,
}

#[derive(Serialize, Deserialize)]
struct StoredComponent {
    kind: String,
    name: String,
    description: String,
}

impl StoredEntry {
    fn new(path: &Path, entry: &Entry) -> StoredEntry {
        let (library, failed) = match &entry.outcome {
            Outcome::Loaded(m) => (
                Some(StoredManifest {
                    library: m.library.clone(),
                    version: m.version.clone(),
                    sdk_version: m.sdk_version.clone(),
                    components: m
                        .components
                        .iter()
                        .map(|c| StoredComponent {
                            kind: c.kind.as_str().to_owned(),
                            name: c.name.clone(),
                            description: c.description.clone(),
                        })
                        .collect(),
                }),
                None,
            ),
            Outcome::Failed(reason) => (None, Some(reason.clone())),
        };
        StoredEntry {
            path: path.to_path_buf(),
            stamp: entry.stamp,
            library,
            failed,
        }
    }

    fn outcome(self) -> Result<Outcome, String> {
        match (self.library, self.failed) {
            (Some(m), None) => Ok(Outcome::Loaded(Manifest {
                library: m.library,
                version: m.version,
                sdk_version: m.sdk_version,
                components: m
                    .components
                    .into_iter()
                    .map(|c| {
                        let kind = ComponentKind::ALL
                            .into_iter()
                            .find(|k| k.as_str() == c.kind)
                            .ok_or_else(|| format!("unknown component kind `{}`", c.kind))?;
                        Ok(ComponentInfo {
                            kind,
                            name: c.name,
                            description: c.description,
                        })
                    })
                    .collect::<Result<_, String>>()?,
            })),
            (None, Some(reason)) => Ok(Outcome::Failed(reason)),
            _ => Err(format!(
                "{}: expected exactly one of `library` and `failed`",
                self.path.display()
            )),
        }
    }
}

type Parsed = (BTreeMap<PathBuf, Entry>, BTreeMap<PathBuf, Folder>);

fn parse(bytes: &[u8]) -> Result<Parsed, String> {
    let file: IndexFile = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    if file.format != FORMAT {
        return Err(format!("format {}, expected {FORMAT}", file.format));
    }
    let entries = file
        .libraries
        .into_iter()
        .map(|stored| {
            let (path, stamp) = (stored.path.clone(), stored.stamp);
            Ok((
                path,
                Entry {
                    stamp,
                    outcome: stored.outcome()?,
                },
            ))
        })
        .collect::<Result<_, String>>()?;
    let folders = file
        .folders
        .into_iter()
        .map(|stored| (stored.path, stored.folder))
        .collect();
    Ok((entries, folders))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder with one file that fails to load (not a library), its canonical path, and an
    /// index at `index` in that folder that has recorded it.
    fn recorded(index: &str) -> (tempfile::TempDir, PathBuf, PluginIndex) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("librobcal_broken.so");
        std::fs::write(&path, "not a library").unwrap();
        let mut recorded = PluginIndex::read(Some(dir.path().join(index)));
        recorded.record(&PluginRegistry::load([path.clone()]));
        (dir, std::fs::canonicalize(&path).unwrap(), recorded)
    }

    #[test]
    fn what_a_load_found_is_written_and_read_back_while_the_file_is_unchanged() {
        let (dir, library, mut index) = recorded("cache/robcal/plugin-index.json");
        let location = dir.path().join("cache/robcal/plugin-index.json");
        assert_eq!(index.write().unwrap(), Some(location.as_path()));
        let read = PluginIndex::read(Some(location.clone()));
        let stamp = FileStamp::of(&library).unwrap();
        let Some(Outcome::Failed(reason)) = read.lookup(&library, &stamp) else {
            panic!(
                "expected the failure, got {:?}",
                read.lookup(&library, &stamp)
            )
        };
        assert!(
            reason.contains("librobcal_broken.so is not a robcal plugin"),
            "{reason}"
        );
        // No temporary file is left beside it.
        let names: Vec<_> = std::fs::read_dir(location.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["plugin-index.json"]);
    }

    #[test]
    fn a_changed_file_has_no_entry() {
        let (_dir, library, index) = recorded("index.json");
        let before = FileStamp::of(&library).unwrap();
        assert!(index.lookup(&library, &before).is_some());
        // Same size, a new modification time.
        let file = std::fs::File::options().write(true).open(&library).unwrap();
        file.set_modified(std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(7))
            .unwrap();
        let after = FileStamp::of(&library).unwrap();
        assert_eq!(after.size, before.size);
        assert_ne!(after, before);
        assert_eq!(index.lookup(&library, &after), None);
    }

    #[test]
    fn a_corrupt_index_or_one_of_another_format_reads_as_empty() {
        let (dir, library, mut index) = recorded("index.json");
        let location = dir.path().join("index.json");
        let stamp = FileStamp::of(&library).unwrap();
        index.write().unwrap();
        let good = std::fs::read_to_string(&location).unwrap();
        let cases = [
            good[..good.len() / 2].to_owned(),
            good.replace("\"format\":1", "\"format\":2"),
            good.replace("\"failed\"", "\"neither\""),
            "\u{0}\u{1}garbage".to_owned(),
        ];
        for text in cases {
            assert_ne!(text, good);
            std::fs::write(&location, &text).unwrap();
            let read = PluginIndex::read(Some(location.clone()));
            assert_eq!(read.lookup(&library, &stamp), None, "{text}");
        }
    }

    #[test]
    fn an_unwritable_location_is_an_error_and_no_location_writes_nothing() {
        // A folder that cannot be made: its parent is a file.
        let (dir, _, mut index) = recorded("a-file/index.json");
        std::fs::write(dir.path().join("a-file"), "").unwrap();
        assert!(index.write().is_err());
        let (_dir, _, mut index) = recorded("index.json");
        index.location = None;
        assert_eq!(index.write().unwrap(), None);
    }

    #[test]
    fn a_folder_listing_holds_until_an_entry_is_added() {
        let (dir, _, mut index) = recorded("index.json");
        let folder = dir.path().join("plugins");
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("librobcal_a.so"), "").unwrap();
        let stamp = FileStamp::of(&folder).unwrap();
        index.record_listing(&folder, stamp, vec!["librobcal_a.so".into()]);
        index.write().unwrap();
        let read = PluginIndex::read(Some(dir.path().join("index.json")));
        assert_eq!(
            read.listing(&folder, &stamp),
            Some(&["librobcal_a.so".to_owned()][..])
        );
        std::fs::write(folder.join("librobcal_b.so"), "").unwrap();
        let now = FileStamp::of(&folder).unwrap();
        assert_ne!(now, stamp);
        assert_eq!(read.listing(&folder, &now), None);
    }

    #[test]
    fn files_that_are_gone_are_left_out_when_written() {
        let (dir, library, mut index) = recorded("index.json");
        let location = dir.path().join("index.json");
        let stamp = FileStamp::of(&library).unwrap();
        std::fs::remove_file(&library).unwrap();
        index.write().unwrap();
        assert_eq!(
            PluginIndex::read(Some(location)).lookup(&library, &stamp),
            None
        );
    }
}
