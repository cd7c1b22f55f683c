//! Where an output path points, decided before anything is created: the
//! lexical rules, the physical location and the places never written.

use std::ffi::OsStr;
use std::fs;
use std::path::{Component, Path, PathBuf};

use super::stale;
use crate::UserError;

/// An output path resolved against the file system as it is now.
#[derive(Debug, Clone)]
pub(super) struct Resolved {
    /// The physical folder that holds the output (existing part
    /// canonicalized, missing folders appended).
    pub parent: PathBuf,
    /// The output's name in `parent`.
    pub name: String,
    /// The folders of `parent` that do not exist yet, outermost first.
    pub missing: Vec<PathBuf>,
}

impl Resolved {
    /// The physical path of the output.
    pub fn path(&self) -> PathBuf {
        self.parent.join(&self.name)
    }
}

fn refuse(shown: &Path, what: impl std::fmt::Display) -> anyhow::Error {
    UserError(format!("output folder {}: {what}", shown.display())).into()
}

/// The normal components of `path` with `.` dropped; refuses `..`, names
/// made only of dots, names that are not UTF-8 and the staging names of
/// this tool. Returns whether the path is absolute and its components.
pub(super) fn lexical(path: &Path) -> anyhow::Result<(bool, Vec<String>)> {
    let mut absolute = false;
    let mut parts = Vec::new();
    for c in path.components() {
        match c {
            Component::RootDir => absolute = true,
            Component::Prefix(_) => {
                return Err(refuse(path, "drive prefixes are not supported"));
            }
            Component::CurDir => {}
            Component::ParentDir => {
                return Err(refuse(
                    path,
                    "`..` is not accepted in an output path (before its folders exist it \
                     cannot be told where it leads); give the path without `..`",
                ));
            }
            Component::Normal(name) => parts.push(normal_name(path, name)?),
        }
    }
    Ok((absolute, parts))
}

fn normal_name(path: &Path, name: &OsStr) -> anyhow::Result<String> {
    let Some(name) = name.to_str() else {
        return Err(refuse(path, "the path is not valid UTF-8"));
    };
    if name.chars().all(|c| c == '.') {
        return Err(refuse(path, format!("{name:?} is not a folder name")));
    }
    if stale::parse(name).is_some() {
        return Err(refuse(
            path,
            format!(
                "{name:?} has the form of a staging folder of wmr-mpc (.NAME.tmp-PID), reserved"
            ),
        ));
    }
    Ok(name.to_string())
}

/// Resolves `path` (relative to the working directory `cwd`, which is
/// physical): the existing folders are followed (symbolic links
/// included), the missing ones recorded. Refuses a path below a file, the
/// root, the working directory or a folder that contains it, and the home
/// folder or a folder that contains it.
pub(super) fn resolve(path: &Path, cwd: &Path, home: Option<&Path>) -> anyhow::Result<Resolved> {
    let (absolute, mut parts) = lexical(path)?;
    let Some(name) = parts.pop() else {
        return Err(if absolute {
            refuse(path, "the root folder is never an output folder")
        } else {
            refuse(
                path,
                "it is the working directory, which is never replaced; choose a folder inside it",
            )
        });
    };
    let mut parent = if absolute {
        PathBuf::from("/")
    } else {
        cwd.to_path_buf()
    };
    let mut missing = Vec::new();
    let mut shown = PathBuf::new();
    for part in &parts {
        shown.push(part);
        let next = parent.join(part);
        if !missing.is_empty() {
            missing.push(next.clone());
            parent = next;
            continue;
        }
        match fs::metadata(&next) {
            Ok(m) if m.is_dir() => {
                parent = fs::canonicalize(&next).map_err(|e| {
                    UserError(format!(
                        "cannot resolve output folder {}: {}: {e}",
                        path.display(),
                        shown.display()
                    ))
                })?;
            }
            Ok(_) => {
                return Err(UserError(format!(
                    "cannot create output folder {}: {} is not a folder",
                    path.display(),
                    shown.display()
                ))
                .into())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                missing.push(next.clone());
                parent = next;
            }
            Err(e) => {
                return Err(UserError(format!(
                    "cannot create output folder {}: {}: {e}",
                    path.display(),
                    shown.display()
                ))
                .into())
            }
        }
    }
    let resolved = Resolved {
        parent,
        name,
        missing,
    };
    let target = resolved.path();
    if cwd.starts_with(&target) {
        return Err(refuse(
            path,
            format!(
                "it is {}, which holds the working directory and is never replaced; \
                 choose another --out",
                target.display()
            ),
        ));
    }
    if let Some(home) = home.filter(|h| h.starts_with(&target)) {
        return Err(refuse(
            path,
            format!(
                "it is {}, which holds the home folder {} and is never replaced; \
                 choose another --out",
                target.display(),
                home.display()
            ),
        ));
    }
    Ok(resolved)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(path: &str) -> String {
        let cwd = std::env::temp_dir();
        let cwd = fs::canonicalize(cwd).unwrap();
        format!("{}", resolve(Path::new(path), &cwd, None).unwrap_err())
    }

    #[test]
    fn dots_are_normalized_or_refused() {
        let (abs, parts) = lexical(Path::new("./a//b/./c/")).unwrap();
        assert!(!abs);
        assert_eq!(parts, ["a", "b", "c"]);
        for bad in ["a/../b", "..", "runs/../..", "new/../victim", "../x"] {
            assert!(err(bad).contains("`..` is not accepted"), "{bad}");
        }
        for bad in ["...", "a/..../b"] {
            assert!(err(bad).contains("is not a folder name"), "{bad}");
        }
        for bad in [".", "", "./", "././."] {
            assert!(err(bad).contains("working directory"), "{bad:?}");
        }
        assert!(err("/").contains("root folder"));
        assert!(err("a/.x.tmp-12").contains("reserved"));
    }

    #[test]
    fn folders_holding_the_working_directory_or_home_are_refused() {
        let tmp = fs::canonicalize(std::env::temp_dir()).unwrap();
        let cwd = tmp
            .join(format!("wmr-mpc-path-{}", std::process::id()))
            .join("here");
        let above = cwd.parent().unwrap().to_str().unwrap().to_string();
        let e = resolve(Path::new(&above), &cwd, None).unwrap_err();
        assert!(e.to_string().contains("working directory"), "{e}");
        let home = cwd.join("me");
        let e = resolve(Path::new("me"), &cwd, Some(&home)).unwrap_err();
        assert!(e.to_string().contains("home folder"), "{e}");
        let r = resolve(Path::new("me/x/y"), &cwd, Some(&home)).unwrap();
        assert_eq!(r.path(), cwd.join("me/x/y"));
    }

    #[test]
    fn missing_parents_are_listed_outermost_first() {
        let cwd = fs::canonicalize(std::env::temp_dir()).unwrap();
        let tag = format!("wmr-mpc-path-{}", std::process::id());
        let r = resolve(Path::new(&format!("{tag}/a/b/out")), &cwd, None).unwrap();
        assert_eq!(
            r.missing,
            [
                cwd.join(&tag),
                cwd.join(&tag).join("a"),
                cwd.join(&tag).join("a/b")
            ]
        );
        assert_eq!(r.name, "out");
    }
}
