//! The marker file that makes a folder this tool's: only a folder holding
//! it may be replaced or removed.

use std::fs;
use std::io::{self, Read};
use std::path::Path;

use serde::{Deserialize, Serialize};

/// The marker's file name, inside the folder.
pub const MARKER: &str = ".wmr-mpc.json";

/// The format version written into the marker.
const FORMAT: u32 = 1;

/// Largest marker file read (bytes): a marker is a few dozen.
const MAX_LEN: u64 = 4096;

/// The marker's content.
#[derive(Serialize, Deserialize)]
struct Marker {
    /// Always `wmr-mpc`.
    tool: String,
    /// Format version of the folder ([`FORMAT`]).
    format: u32,
    /// The command that wrote the folder (`run`, `compare`, ...).
    command: String,
    /// Version of the tool that wrote it.
    version: String,
}

/// Writes the marker into `dir` (a new folder of this process).
pub(super) fn write(dir: &Path, command: &str) -> io::Result<()> {
    let m = Marker {
        tool: "wmr-mpc".into(),
        format: FORMAT,
        command: command.into(),
        version: env!("CARGO_PKG_VERSION").into(),
    };
    let text = serde_json::to_string(&m).map_err(io::Error::other)?;
    fs::write(dir.join(MARKER), text + "\n")
}

/// Whether `dir` is a folder (not a symbolic link to one) holding a
/// marker that is a regular file naming this tool and a format version.
pub(super) fn is_marked(dir: &Path) -> bool {
    let is_dir = fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir());
    let file = dir.join(MARKER);
    let regular = fs::symlink_metadata(&file).is_ok_and(|m| m.is_file() && m.len() <= MAX_LEN);
    if !(is_dir && regular) {
        return false;
    }
    let mut text = String::new();
    let read = fs::File::open(&file).and_then(|f| f.take(MAX_LEN).read_to_string(&mut text));
    read.is_ok()
        && serde_json::from_str::<Marker>(&text).is_ok_and(|m| m.tool == "wmr-mpc" && m.format >= 1)
}

/// The list of the entries a command wrote into its folder, next to the
/// marker: a later command replaces the folder only if it holds nothing
/// else (a user's notes put there would be lost with it).
pub const MANIFEST: &str = ".wmr-mpc-files";

/// Writes the manifest of `dir` (a staging folder about to be committed):
/// the names of its entries, one a line. Written to a temporary file and
/// renamed, so that a manifest is never cut short.
pub(super) fn write_manifest(dir: &Path) -> io::Result<()> {
    let mut names: Vec<String> = Vec::new();
    for entry in fs::read_dir(dir)? {
        let name = entry?.file_name();
        if name != MARKER && name != MANIFEST {
            names.push(name.to_string_lossy().into_owned());
        }
    }
    names.sort();
    let temp = dir.join(format!("{MANIFEST}.tmp"));
    let mut text = String::new();
    for n in &names {
        text.push_str(n);
        text.push('\n');
    }
    fs::write(&temp, text)?;
    fs::rename(&temp, dir.join(MANIFEST))
}

/// The entries of the marked folder `dir` that its manifest does not list
/// (sorted): files a user put there. Empty for a folder without a manifest
/// (written before manifests existed, or a staging folder).
pub(super) fn unlisted(dir: &Path) -> io::Result<Vec<String>> {
    let listed = match fs::read_to_string(dir.join(MANIFEST)) {
        Ok(text) => text,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let listed: std::collections::HashSet<&str> = listed.lines().collect();
    let mut extra = Vec::new();
    for entry in fs::read_dir(dir)? {
        let name = entry?.file_name();
        let name = name.to_string_lossy();
        if name != MARKER && name != MANIFEST && !listed.contains(name.as_ref()) {
            extra.push(name.into_owned());
        }
    }
    extra.sort();
    Ok(extra)
}

/// Removes a marked folder, its marker last: a removal cut short leaves a
/// folder that is still marked, so the next run finishes it.
pub(super) fn remove_marked(dir: &Path) -> io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        if entry.file_name() == MARKER {
            continue;
        }
        let path = entry.path();
        // `file_type` does not follow symbolic links: a link is removed, not
        // what it points to (`remove_dir_all` does not follow them either).
        if entry.file_type()?.is_dir() {
            fs::remove_dir_all(&path)?;
        } else {
            fs::remove_file(&path)?;
        }
        super::pause_point("deleting");
    }
    fs::remove_file(dir.join(MARKER))?;
    fs::remove_dir(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn only_a_marker_of_this_tool_marks_a_folder() {
        let dir = std::env::temp_dir().join(format!("wmr-mpc-marker-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        assert!(!is_marked(&dir));
        for fake in [
            "{}",
            "not json",
            r#"{"tool":"other","format":1,"command":"run","version":"1"}"#,
            r#"{"tool":"wmr-mpc","format":0,"command":"run","version":"1"}"#,
        ] {
            fs::write(dir.join(MARKER), fake).unwrap();
            assert!(!is_marked(&dir), "{fake}");
        }
        write(&dir, "run").unwrap();
        assert!(is_marked(&dir));
        // A summary.json proves nothing; a link to a marked folder is not one.
        let link = dir.with_extension("link");
        let _ = fs::remove_file(&link);
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        assert!(!is_marked(&link));
        fs::write(dir.join("log.csv"), "t\n").unwrap();
        fs::create_dir(dir.join("sub")).unwrap();
        remove_marked(&dir).unwrap();
        assert!(!dir.exists());
        fs::remove_file(&link).unwrap();
    }
}
