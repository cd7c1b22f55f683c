//! The temporary folders next to an output folder, and what the next run
//! does with those a killed process left behind.
//!
//! While `wmr-mpc` (process `PID`) writes output folder `NAME`, it uses
//! three siblings of it, each holding the marker:
//!
//! | name | role | left by a kill: the next run |
//! |---|---|---|
//! | `.NAME.tmp-PID` | the new folder being written | removes it |
//! | `.NAME.old-PID` | the previous folder, moved aside | moves it back to `NAME` if `NAME` is missing, else removes it |
//! | `.NAME.del-PID` | the previous folder, being removed | removes it |
//!
//! A folder counts as left behind when its process has ended (on Linux:
//! `/proc/PID` is gone); where that cannot be told, it is reported, not
//! touched. Folders without the marker are never touched.

use std::fs;
use std::path::Path;

use super::marker;
use crate::console::errln;

/// What a temporary folder is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Role {
    /// `.NAME.tmp-PID`: the new folder being written.
    Staging,
    /// `.NAME.old-PID`: the previous folder, moved aside.
    Aside,
    /// `.NAME.del-PID`: the previous folder, being removed.
    Deleting,
}

impl Role {
    const ALL: [Role; 3] = [Role::Staging, Role::Aside, Role::Deleting];

    fn tag(self) -> &'static str {
        match self {
            Role::Staging => "tmp",
            Role::Aside => "old",
            Role::Deleting => "del",
        }
    }
}

/// A temporary folder's name, taken apart.
#[derive(Debug, PartialEq, Eq)]
pub(super) struct Temporary {
    /// The output folder it belongs to.
    pub name: String,
    pub role: Role,
    pub pid: u32,
}

/// The name of the temporary folder of `name` with `role` for process `pid`.
pub(super) fn name(name: &str, role: Role, pid: u32) -> String {
    format!(".{name}.{}-{pid}", role.tag())
}

/// Takes a temporary folder's name apart (`None` for any other name).
pub(super) fn parse(file_name: &str) -> Option<Temporary> {
    let rest = file_name.strip_prefix('.')?;
    let (name, suffix) = rest.rsplit_once('.')?;
    let (tag, pid) = suffix.split_once('-')?;
    let role = Role::ALL.into_iter().find(|r| r.tag() == tag)?;
    if name.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some(Temporary {
        name: name.to_string(),
        role,
        pid: pid.parse().ok()?,
    })
}

/// Whether process `pid` is running (`None`: cannot tell here).
fn alive(pid: u32) -> Option<bool> {
    Path::new("/proc/self")
        .exists()
        .then(|| Path::new(&format!("/proc/{pid}")).exists())
}

/// The staging folders of output `name` in `parent` whose process has
/// ended, marked by this tool, sorted by name.
pub(super) fn left_staging(parent: &Path, name: &str) -> Vec<std::path::PathBuf> {
    let Ok(entries) = fs::read_dir(parent) else {
        return Vec::new();
    };
    let mut found: Vec<_> = entries
        .flatten()
        .filter(|e| {
            let n = e.file_name();
            n.to_str().and_then(parse).is_some_and(|t| {
                t.name == name
                    && t.role == Role::Staging
                    && t.pid != std::process::id()
                    && alive(t.pid) == Some(false)
            }) && marker::is_marked(&e.path())
        })
        .map(|e| e.path())
        .collect();
    found.sort();
    found
}

/// Handles the temporary folders in `parent` that ended processes left
/// (module docs), with a note on standard error for each.
pub(super) fn clean(parent: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    let me = std::process::id();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(t) = file_name.to_str().and_then(parse) else {
            continue;
        };
        let path = entry.path();
        if t.pid == me || !marker::is_marked(&path) {
            continue;
        }
        match alive(t.pid) {
            Some(false) => {}
            Some(true) => continue, // another run at work
            None => {
                errln!(
                    "note: {} was left by wmr-mpc process {} (if it has ended, remove it)",
                    path.display(),
                    t.pid
                );
                continue;
            }
        }
        let output = parent.join(&t.name);
        let restore = t.role == Role::Aside && fs::symlink_metadata(&output).is_err();
        let done = if restore {
            fs::rename(&path, &output).map(|()| "moved the previous output folder back to")
        } else {
            marker::remove_marked(&path).map(|()| "removed")
        };
        match done {
            Ok(what) if restore => errln!(
                "note: {what} {} (from {}, left by the killed wmr-mpc process {})",
                output.display(),
                path.display(),
                t.pid
            ),
            Ok(what) => errln!(
                "note: {what} {}, left by the killed wmr-mpc process {}",
                path.display(),
                t.pid
            ),
            Err(e) => errln!("warning: cannot clean up {}: {e}", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for role in Role::ALL {
            let n = name("a.b-c", role, 42);
            assert_eq!(
                parse(&n),
                Some(Temporary {
                    name: "a.b-c".into(),
                    role,
                    pid: 42
                })
            );
        }
        for other in [
            "a.tmp-1",
            ".a.tmp-",
            ".a.tmp-1x",
            "..tmp-1",
            ".a.new-1",
            ".a.tmp-99999999999",
        ] {
            assert_eq!(parse(other), None, "{other}");
        }
    }
}
