//! The registry of loaded plugin libraries: deduplication of the same library found twice, the
//! components offered by (kind, name), and building them.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use robcal_sdk::ComponentKind;
use robcal_sdk::abi::{Component, ComponentInfo, Kind, Manifest, PluginLibrary};
use sha2::{Digest, Sha256};

use super::search::{SearchDir, distinct_files, newest_build_copies, plugin_files, search_dirs};
use super::{PluginError, load_library};

/// What became of one plugin file.
#[derive(Debug, Clone)]
pub enum LibraryState {
    /// Loaded; its components are available.
    Loaded(PluginLibrary),
    /// Not loaded, and why.
    Failed(PluginError),
    /// The same library as an earlier file (hard link, symlink or identical copy): skipped.
    SameAs(PathBuf),
}

/// One plugin file the registry has seen.
#[derive(Debug, Clone)]
pub struct LibraryEntry {
    /// The file.
    pub path: PathBuf,
    /// What became of it.
    pub state: LibraryState,
}

impl LibraryEntry {
    /// Its manifest, if it loaded.
    pub fn manifest(&self) -> Option<&Manifest> {
        match &self.state {
            LibraryState::Loaded(library) => Some(library.manifest()),
            _ => None,
        }
    }
}

/// A component offered by more than one library.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Duplicate {
    /// Its kind.
    pub kind: ComponentKind,
    /// Its name.
    pub name: String,
    /// The libraries offering it.
    pub paths: Vec<PathBuf>,
}

/// The loaded plugin libraries and the components they offer, by (kind, name).
#[derive(Debug, Default)]
pub struct PluginRegistry {
    libraries: Vec<LibraryEntry>,
    components: BTreeMap<(ComponentKind, String), Vec<usize>>,
    /// The directories [`PluginRegistry::discover`] searched (empty for [`PluginRegistry::load`]).
    searched: Vec<SearchDir>,
}

/// Whether two files hold the same bytes (sizes first, then SHA-256).
fn same_content(a: &Path, b: &Path) -> bool {
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).ok();
    let hash = |p: &Path| {
        std::fs::read(p)
            .ok()
            .map(|bytes| <[u8; 32]>::from(Sha256::digest(&bytes)))
    };
    size(a).is_some() && size(a) == size(b) && hash(a).is_some() && hash(a) == hash(b)
}

impl PluginRegistry {
    /// Searches [`search_dirs`]`(extra_dirs)` and loads every plugin found.
    ///
    /// Fails only when an explicitly given directory is missing; a library that fails to load
    /// is kept in [`Self::libraries`] with its reason.
    pub fn discover(extra_dirs: &[PathBuf]) -> Result<Self, PluginError> {
        let dirs = search_dirs(extra_dirs);
        let files = plugin_files(&dirs)?;
        Ok(Self::load_searched(newest_build_copies(files), dirs))
    }

    /// Loads `files`, found in `dirs` (named in the error for a missing component).
    pub(super) fn load_searched(files: Vec<PathBuf>, dirs: Vec<SearchDir>) -> Self {
        let mut registry = Self::load(files);
        registry.searched = dirs;
        registry
    }

    /// Loads the given plugin files (in order), skipping repeats of the same library.
    pub fn load(files: impl IntoIterator<Item = PathBuf>) -> Self {
        let mut registry = PluginRegistry::default();
        // Distinct files that load as the same (library, version) are compared by content;
        // hashing is left to that rare case because reading every library is slow.
        let mut by_name_version: HashMap<(String, String), Vec<usize>> = HashMap::new();
        for file in distinct_files(files) {
            let (path, index) = (file.path, registry.libraries.len());
            if let Some(first) = file.same_as {
                registry.push_same_as(path, first);
                continue;
            }
            let library = match load_library(&path) {
                Ok(library) => library,
                Err(error) => {
                    // Not a warning: unrelated files fail too; a missing component says so.
                    tracing::debug!("{error}");
                    registry.libraries.push(LibraryEntry {
                        path,
                        state: LibraryState::Failed(error),
                    });
                    continue;
                }
            };
            let key = (
                library.manifest().library.clone(),
                library.manifest().version.clone(),
            );
            let earlier = by_name_version.entry(key).or_default();
            if let Some(first) = earlier
                .iter()
                .copied()
                .find(|&i| same_content(&registry.libraries[i].path, &path))
            {
                registry.push_same_as(path, first);
                continue;
            }
            earlier.push(index);
            for info in &library.manifest().components {
                registry
                    .components
                    .entry((info.kind, info.name.clone()))
                    .or_default()
                    .push(index);
            }
            registry.libraries.push(LibraryEntry {
                path,
                state: LibraryState::Loaded(library),
            });
        }
        registry
    }

    fn push_same_as(&mut self, path: PathBuf, first: usize) {
        let first_path = self.libraries[first].path.clone();
        tracing::debug!(path = %path.display(), same_as = %first_path.display(), "same plugin library found twice");
        self.libraries.push(LibraryEntry {
            path,
            state: LibraryState::SameAs(first_path),
        });
    }

    /// The folders [`Self::discover`] searched, in order (none for [`Self::load`]).
    pub fn searched(&self) -> &[SearchDir] {
        &self.searched
    }

    /// Every plugin file seen, in search order, with what became of it.
    pub fn libraries(&self) -> &[LibraryEntry] {
        &self.libraries
    }

    /// Every available component: its manifest entry and the library offering it.
    pub fn components(&self) -> Vec<(&ComponentInfo, &Path)> {
        self.libraries
            .iter()
            .filter_map(|entry| entry.manifest().map(|m| (m, entry.path.as_path())))
            .flat_map(|(m, path)| m.components.iter().map(move |c| (c, path)))
            .collect()
    }

    /// Components offered by more than one library.
    pub fn duplicates(&self) -> Vec<Duplicate> {
        self.components
            .iter()
            .filter(|(_, libraries)| libraries.len() > 1)
            .map(|((kind, name), libraries)| Duplicate {
                kind: *kind,
                name: name.clone(),
                paths: libraries
                    .iter()
                    .map(|&i| self.libraries[i].path.clone())
                    .collect(),
            })
            .collect()
    }

    /// The library offering `(kind, name)`, and its path.
    pub fn find(
        &self,
        kind: ComponentKind,
        name: &str,
    ) -> Result<(&Path, &PluginLibrary), PluginError> {
        // Only loaded libraries register components; the filter keeps the types honest.
        let offering: Vec<(&Path, &PluginLibrary)> = self
            .components
            .get(&(kind, name.to_owned()))
            .into_iter()
            .flatten()
            .filter_map(|&i| {
                let entry = &self.libraries[i];
                match &entry.state {
                    LibraryState::Loaded(library) => Some((entry.path.as_path(), library)),
                    _ => None,
                }
            })
            .collect();
        match offering.as_slice() {
            [] => {
                let available: Vec<&str> = self
                    .components
                    .keys()
                    .filter(|(k, _)| *k == kind)
                    .map(|(_, n)| n.as_str())
                    .collect();
                Err(PluginError::UnknownComponent {
                    kind,
                    name: name.to_owned(),
                    available: if available.is_empty() {
                        "none".to_owned()
                    } else {
                        available.join(", ")
                    },
                    failed: self
                        .libraries
                        .iter()
                        .filter(|e| matches!(e.state, LibraryState::Failed(_)))
                        .count(),
                    searched: (self.libraries.is_empty() && !self.searched.is_empty()).then(|| {
                        self.searched
                            .iter()
                            .map(|d| format!("{} ({})", d.path.display(), d.origin))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }),
                })
            }
            [one] => Ok(*one),
            many => Err(PluginError::DuplicateComponent {
                kind,
                name: name.to_owned(),
                paths: many.iter().map(|(path, _)| path.to_path_buf()).collect(),
            }),
        }
    }

    /// Builds component `name` of kind `K` (`dyn RobotController`, `dyn Solver`, …) from the
    /// TOML text of its settings table; `context` (the job or config file and table) prefixes
    /// the plugin's error.
    pub fn create<K: Kind + ?Sized>(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<K>, PluginError> {
        let (path, library) = self.find(K::KIND, name)?;
        library
            .create::<K>(name, settings_toml)
            .map_err(|source| PluginError::Component {
                context: context.to_owned(),
                kind: K::KIND,
                name: name.to_owned(),
                path: path.to_path_buf(),
                source,
            })
    }
}

/// Builds component `(kind, name)` of `library` (the file `path`); `context` prefixes the
/// plugin's error.
pub fn create_in(
    path: &Path,
    library: &PluginLibrary,
    kind: ComponentKind,
    name: &str,
    settings_toml: &str,
    context: &str,
) -> Result<Component, PluginError> {
    library
        .create_component(kind, name, settings_toml)
        .map_err(|source| PluginError::Component {
            context: context.to_owned(),
            kind,
            name: name.to_owned(),
            path: path.to_path_buf(),
            source,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_text_file_is_not_a_plugin_and_the_others_still_load() {
        let dir = tempfile::tempdir().unwrap();
        let bogus = dir.path().join("librobcal_bogus.so");
        std::fs::write(&bogus, "not an ELF file").unwrap();
        let registry = PluginRegistry::discover(&[dir.path().to_path_buf()]).unwrap();
        let entry = registry
            .libraries()
            .iter()
            .find(|e| e.path == bogus)
            .expect("the bogus file is listed");
        let LibraryState::Failed(err) = &entry.state else {
            panic!("expected a failure, got {:?}", entry.state)
        };
        assert!(matches!(err, PluginError::NotAPlugin { .. }), "{err:?}");
        assert!(
            err.to_string()
                .contains("librobcal_bogus.so is not a robcal plugin")
        );
    }

    #[test]
    fn a_repeated_path_or_symlink_is_the_same_library() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("librobcal_a.so");
        let b = dir.path().join("librobcal_b.so");
        std::fs::write(&a, "not a library").unwrap();
        std::os::unix::fs::symlink(&a, &b).unwrap();
        let registry = PluginRegistry::load([a.clone(), b.clone(), a.clone()]);
        let states: Vec<_> = registry.libraries().iter().map(|e| &e.state).collect();
        assert!(matches!(states[0], LibraryState::Failed(_)));
        assert!(matches!(states[1], LibraryState::SameAs(p) if *p == a));
        assert!(matches!(states[2], LibraryState::SameAs(p) if *p == a));
    }
}

#[cfg(test)]
mod thread_safety {
    /// The registry is shared by the pipeline's stages; this fails to compile if it stops being
    /// `Send + Sync`.
    #[test]
    fn registry_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<super::PluginRegistry>();
    }
}
