//! Writing a run's files so that a fault (a full disk, a file-size limit, a vanished folder)
//! names the file and leaves what was there before whole: each file is written to a
//! temporary name beside it, flushed to the disk (fsync), and only then renamed over the old
//! one, whose folder is then flushed too, so that the rename itself survives a crash.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A file written to its temporary name and flushed to the disk, not yet renamed into place
/// ([`Staged::commit`]); dropped uncommitted, the temporary file is removed and the old file
/// is left as it was.
pub struct Staged {
    tmp: PathBuf,
    path: PathBuf,
    committed: bool,
}

/// The temporary name `path` is written to first: its extension replaced by `tmp`.
pub fn temporary(path: &Path) -> PathBuf {
    path.with_extension("tmp")
}

/// Writes `bytes` to the temporary name of `path` and flushes them to the disk.
pub fn stage(path: &Path, bytes: &[u8]) -> Result<Staged> {
    let staged = Staged {
        tmp: temporary(path),
        path: path.to_path_buf(),
        committed: false,
    };
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&staged.tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    // On an error the temporary file is removed as `staged` drops.
    written.with_context(|| {
        format!(
            "cannot write {} (through {}; the old file, if any, is kept)",
            path.display(),
            staged.tmp.display()
        )
    })?;
    Ok(staged)
}

impl Staged {
    /// Renames the written file over the old one and flushes the folder.
    pub fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("cannot rename {} to {}", self.tmp.display(), self.path.display()))?;
        self.committed = true;
        sync_folder(&self.path);
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `text` to `path` atomically: the old file stays whole until the new one is on the
/// disk whole ([`stage`], then [`Staged::commit`]).
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    stage(path, text.as_bytes())?.commit()
}

/// Flushes the folder of `path` to the disk, so that a rename into it is kept. A file system
/// that cannot sync a folder is not an error.
pub fn sync_folder(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("floc-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.csv");
        write_atomic(&path, "old\n").unwrap();
        // The temporary name is a folder: the write fails, the old file stays.
        std::fs::create_dir(temporary(&path)).unwrap();
        let e = format!("{:#}", write_atomic(&path, "new\n").unwrap_err());
        assert!(e.contains(&format!("cannot write {}", path.display())), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        std::fs::remove_dir(temporary(&path)).unwrap();
        // Staged and dropped: nothing changes, and no temporary file is left.
        drop(stage(&path, b"dropped\n").unwrap());
        assert!(!temporary(&path).exists());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        stage(&path, b"new\n").unwrap().commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
