//! The stamp of one version of a file, by which the plugin index and the search know a
//! library or a folder has not changed.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// What identifies one version of a file: size, modification and status-change times (s, ns),
/// device and inode. Any write, replacement, rename onto it or `touch` changes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileStamp {
    /// Size (bytes).
    pub size: u64,
    /// Modification time since the Unix epoch: seconds and nanoseconds.
    pub modified: (i64, i64),
    /// Status-change time since the Unix epoch: seconds and nanoseconds (0 where unknown).
    pub changed: (i64, i64),
    /// Device and inode (0 where unknown).
    pub file: (u64, u64),
}

impl FileStamp {
    /// The stamp of the file `path` names (symbolic links followed); `None` if it cannot be read.
    pub fn of(path: &Path) -> Option<FileStamp> {
        let meta = std::fs::metadata(path).ok()?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            Some(FileStamp {
                size: meta.len(),
                modified: (meta.mtime(), meta.mtime_nsec()),
                changed: (meta.ctime(), meta.ctime_nsec()),
                file: (meta.dev(), meta.ino()),
            })
        }
        #[cfg(not(unix))]
        {
            let since = meta
                .modified()
                .ok()?
                .duration_since(std::time::UNIX_EPOCH)
                .ok()?;
            Some(FileStamp {
                size: meta.len(),
                modified: (since.as_secs() as i64, i64::from(since.subsec_nanos())),
                changed: (0, 0),
                file: (0, 0),
            })
        }
    }
}
