//! Components from the plugin libraries at the cost of what is used: the [`PluginIndex`] says
//! which library offers which component, and only the library offering a requested component
//! is opened, with the same ELF, SDK-version and layout checks as any load.
//!
//! Whenever the index cannot answer for certain, the catalog does what the [`PluginRegistry`]
//! does, loading every library, and writes the index anew from what it found: when a plugin
//! file has no entry with its current stamp (new, rebuilt, replaced or touched), when no
//! library or more than one offers the component asked for (so a missing component and a
//! conflict are reported exactly as without an index), and when the library opened fails or
//! offers other components than its entry says.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use robcal_sdk::ComponentKind;
use robcal_sdk::abi::{Manifest, PluginLibrary};

use super::FileStamp;
use super::index::{Outcome, PluginIndex};
use super::search::{
    SearchDir, distinct_files, newest_build_copies, plugin_files_listed, plugin_names, search_dirs,
};
use super::{PluginError, PluginRegistry, load_library};

/// A library the index says loads, opened when one of its components is first asked for.
#[derive(Debug)]
struct IndexedLibrary {
    path: PathBuf,
    manifest: Manifest,
    opened: OnceLock<Result<PluginLibrary, PluginError>>,
}

/// The components of the plugin libraries found in the search directories, by (kind, name),
/// each library opened when first used.
#[derive(Debug)]
pub struct PluginCatalog {
    dirs: Vec<SearchDir>,
    files: Vec<PathBuf>,
    index: PluginIndex,
    libraries: Vec<IndexedLibrary>,
    offered: BTreeMap<(ComponentKind, String), Vec<usize>>,
    /// Every library loaded, once the index could not answer.
    loaded: OnceLock<PluginRegistry>,
}

impl PluginCatalog {
    /// The plugins in [`search_dirs`]`(extra_dirs)`, with the index at its default location.
    ///
    /// Fails only when an explicitly given directory is missing.
    pub fn discover(extra_dirs: &[PathBuf]) -> Result<Self, PluginError> {
        Self::with_index(
            search_dirs(extra_dirs),
            PluginIndex::read(PluginIndex::default_location()),
        )
    }

    /// The plugins in `dirs`, looked up in `index`. Loads every library at once when a plugin
    /// file has no current entry.
    pub fn with_index(dirs: Vec<SearchDir>, mut index: PluginIndex) -> Result<Self, PluginError> {
        let mut relisted = false;
        let files = plugin_files_listed(&dirs, |dir| {
            let stamp = FileStamp::of(dir);
            if let Some(names) = stamp.and_then(|stamp| index.listing(dir, &stamp)) {
                return Ok(names.to_vec());
            }
            let names = plugin_names(dir)?;
            if let Some(stamp) = stamp {
                index.record_listing(dir, stamp, names.clone());
                relisted = true;
            }
            Ok(names)
        })?;
        let files = newest_build_copies(files);
        let mut catalog = PluginCatalog {
            dirs,
            files: files.clone(),
            index,
            libraries: Vec::new(),
            offered: BTreeMap::new(),
            loaded: OnceLock::new(),
        };
        for file in distinct_files(files) {
            if file.same_as.is_some() {
                continue;
            }
            let outcome = file
                .stamp
                .and_then(|stamp| catalog.index.lookup(&file.canonical, &stamp));
            match outcome {
                Some(Outcome::Loaded(manifest)) => {
                    let position = catalog.libraries.len();
                    for info in &manifest.components {
                        catalog
                            .offered
                            .entry((info.kind, info.name.clone()))
                            .or_default()
                            .push(position);
                    }
                    catalog.libraries.push(IndexedLibrary {
                        path: file.path,
                        manifest: manifest.clone(),
                        opened: OnceLock::new(),
                    });
                }
                Some(Outcome::Failed(_)) => {}
                None => {
                    tracing::debug!(library = %file.path.display(), "not in the plugin index as it is now: loading every plugin library");
                    catalog.load_all();
                    break;
                }
            }
        }
        if relisted && catalog.loaded.get().is_none() {
            write(&mut catalog.index.clone());
        }
        Ok(catalog)
    }

    /// Every library, loaded and checked as [`PluginRegistry`] does, and the index written from
    /// them (once); later lookups use it too.
    pub fn load_all(&self) -> &PluginRegistry {
        self.loaded.get_or_init(|| {
            let registry = PluginRegistry::load_searched(self.files.clone(), self.dirs.clone());
            let mut index = self.index.clone();
            index.record(&registry);
            write(&mut index);
            registry
        })
    }

    /// The libraries opened so far, in the order found: for a look at what a command cost.
    pub fn opened(&self) -> Vec<&Path> {
        match self.loaded.get() {
            Some(registry) => registry
                .libraries()
                .iter()
                .filter(|e| e.manifest().is_some())
                .map(|e| e.path.as_path())
                .collect(),
            None => self
                .libraries
                .iter()
                .filter(|l| matches!(l.opened.get(), Some(Ok(_))))
                .map(|l| l.path.as_path())
                .collect(),
        }
    }

    /// The library offering `(kind, name)`, and its path; errors as [`PluginRegistry::find`].
    pub fn find(
        &self,
        kind: ComponentKind,
        name: &str,
    ) -> Result<(&Path, &PluginLibrary), PluginError> {
        if self.loaded.get().is_none()
            && let Some(&[position]) = self
                .offered
                .get(&(kind, name.to_owned()))
                .map(Vec::as_slice)
        {
            let indexed = &self.libraries[position];
            match indexed.opened.get_or_init(|| load_library(&indexed.path)) {
                Ok(library) if *library.manifest() == indexed.manifest => {
                    return Ok((indexed.path.as_path(), library));
                }
                Ok(_) => {
                    tracing::debug!(library = %indexed.path.display(), "offers other components than the plugin index says")
                }
                Err(error) => tracing::debug!("{error}"),
            }
        }
        self.load_all().find(kind, name)
    }
}

/// Writes `index`; a warning when it cannot be written.
fn write(index: &mut PluginIndex) {
    if let Err(e) = index.write() {
        tracing::warn!(
            "plugin index {} not written ({e}): every command loads every plugin library until \
             it can be; set {}= (empty) to use no index",
            index
                .location()
                .map(Path::display)
                .map(|d| d.to_string())
                .unwrap_or_default(),
            super::PLUGIN_INDEX_ENV
        );
    }
}

#[cfg(test)]
mod thread_safety {
    /// The catalog is shared by the pipeline's stages like the registry.
    #[test]
    fn catalog_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<super::PluginCatalog>();
    }
}
