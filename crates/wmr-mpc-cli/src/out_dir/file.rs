//! A single output file (`bench --out FILE`), replaced whole or not at all.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::UserError;

/// An output file, checked before the work and written at the end.
///
/// ```ignore
/// let file = OutFile::decide(&path)?;   // before the work: exit 2 if unusable
/// let text = long_work();
/// file.write(text.as_bytes())?;         // temporary file, then one rename
/// ```
///
/// The file is written to `.NAME.tmp-PID` next to it (created new, so no
/// link planted there is followed) and renamed over `FILE`: an existing
/// file is replaced; a symbolic link at `FILE` is replaced itself, what it
/// points to is not written.
pub struct OutFile {
    /// The path as the user gave it (for messages).
    shown: PathBuf,
    /// The path to write.
    path: PathBuf,
    /// The temporary file next to it.
    temp: PathBuf,
}

impl OutFile {
    /// Refuses a path that is a folder, that has no file name or whose
    /// folder does not exist or cannot be written.
    pub fn decide(path: &Path) -> Result<OutFile> {
        let refuse = |why: String| -> anyhow::Error {
            UserError(format!("output file {}: {why}", path.display())).into()
        };
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            return Err(refuse("has no file name".into()));
        };
        // `file_name` ignores a trailing separator, but the final rename
        // does not: `nodir/` would fail only after the work.
        if path
            .as_os_str()
            .to_string_lossy()
            .ends_with(std::path::is_separator)
        {
            return Err(refuse(
                "ends with a path separator, so it names a folder, not a file".into(),
            ));
        }
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(refuse(format!(
                "its folder {} does not exist or is not a folder",
                dir.display()
            )));
        }
        if path.is_dir() {
            return Err(refuse("is a folder".into()));
        }
        let file = OutFile {
            shown: path.to_path_buf(),
            path: path.to_path_buf(),
            temp: dir.join(format!(".{name}.tmp-{}", std::process::id())),
        };
        // Prove now that the folder takes a new file.
        file.create_temp()
            .map_err(|e| refuse(format!("cannot write in {}: {e}", dir.display())))?;
        let _ = fs::remove_file(&file.temp);
        Ok(file)
    }

    fn create_temp(&self) -> std::io::Result<fs::File> {
        fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&self.temp)
    }

    /// Writes `contents` (see the type's docs).
    pub fn write(&self, contents: &[u8]) -> Result<()> {
        let written = self.create_temp().and_then(|mut f| {
            f.write_all(contents)?;
            f.sync_all()
        });
        let result = written.and_then(|()| fs::rename(&self.temp, &self.path));
        if let Err(e) = result {
            let _ = fs::remove_file(&self.temp);
            return Err(UserError(format!("writing {}: {e}", self.shown.display())).into());
        }
        Ok(())
    }
}
