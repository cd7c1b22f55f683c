//! Property test of the output-folder guard: for generated scenario names
//! and `--out` paths (`..`, `.`, dot-only names, links, files, run folders,
//! absolute paths, missing folders), `wmr-mpc run` never removes or changes
//! a file outside the new run folder, and leaves no temporary folder.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use proptest::prelude::*;

/// Builds the tree of one case below `root` (emptied first); returns the
/// working directory `root/work`:
///
/// ```text
/// root/canary.txt  root/other/o.txt  root/scen.toml
/// root/work/mine.txt  work/sub/deep.txt  work/empty/  work/run1/ (a run folder)
/// work/link -> ../other  work/flink -> mine.txt
/// ```
fn tree(root: &Path, run1: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(root);
    let work = root.join("work");
    for d in ["other", "work/sub", "work/empty", "work/run1"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    std::fs::write(root.join("canary.txt"), "canary\n").unwrap();
    std::fs::write(root.join("other/o.txt"), "other\n").unwrap();
    std::fs::write(work.join("mine.txt"), "mine\n").unwrap();
    std::fs::write(work.join("sub/deep.txt"), "deep\n").unwrap();
    for e in std::fs::read_dir(run1).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), work.join("run1").join(e.file_name())).unwrap();
    }
    std::os::unix::fs::symlink("../other", work.join("link")).unwrap();
    std::os::unix::fs::symlink("mine.txt", work.join("flink")).unwrap();
    work
}

/// A path component: ordinary and existing names, links, files, and the
/// ones the guard refuses.
fn component() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => Just("new".to_string()),
        2 => Just("sub".to_string()),
        2 => Just("run1".to_string()),
        2 => Just("empty".to_string()),
        2 => Just("link".to_string()),
        1 => Just("flink".to_string()),
        1 => Just("mine.txt".to_string()),
        1 => Just("..".to_string()),
        1 => Just(".".to_string()),
        1 => Just("...".to_string()),
        1 => Just(".r.tmp-1".to_string()),
        4 => "[a-z][a-z.]{0,2}",
    ]
}

/// `--out`: none (the default `runs/<name>`), or up to four components,
/// relative or below the case's root, with or without a trailing `/`.
fn out_path() -> impl Strategy<Value = Option<(bool, Vec<String>, bool)>> {
    proptest::option::weighted(
        0.9,
        (
            any::<bool>(),
            proptest::collection::vec(component(), 0..4),
            any::<bool>(),
        ),
    )
}

/// A scenario name: mostly valid, sometimes made of dots.
fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => "[a-z0-9][a-z0-9._-]{0,4}",
        1 => Just("..".to_string()),
        1 => Just(".".to_string()),
        1 => Just("run1".to_string()),
        1 => "[.]{1,3}[a-z]?",
    ]
}

/// Whether `path` lies in `folder` (or is it).
fn below(path: &Path, folder: &Path) -> bool {
    path.starts_with(folder)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn no_file_outside_the_new_folder_is_touched(name in name(), out in out_path()) {
        let base = temp("props");
        let run1 = base.join("template");
        std::fs::write(base.join("t.toml"), scenario("t", 4)).unwrap();
        let o = run(&base, &["run", "t.toml", "--no-png", "--out", run1.to_str().unwrap()]);
        prop_assume!(o.status.success());
        let root = base.join("case");
        let work = tree(&root, &run1);
        std::fs::write(root.join("scen.toml"), scenario("x", 4).replace("\"x\"", &format!("{name:?}"))).unwrap();
        let mut args = vec!["run".to_string(), "../scen.toml".into(), "--no-png".into()];
        let mut given = None;
        if let Some((absolute, parts, slash)) = &out {
            let mut p = if *absolute { work.to_str().unwrap().to_string() + "/" } else { String::new() };
            p.push_str(&parts.join("/"));
            if *slash { p.push('/'); }
            args.push("--out".into());
            args.push(p.clone());
            given = Some(p);
        }
        let before = snapshot(&root);
        let o = run(&work, &args.iter().map(String::as_str).collect::<Vec<_>>());
        let msg = text(&o);
        prop_assert!(!msg.contains("panicked"), "{args:?}: {msg}");
        let code = o.status.code();
        prop_assert!(code == Some(0) || code == Some(2), "{args:?}: {msg}");
        let after = snapshot(&root);
        if code == Some(2) {
            prop_assert_eq!(&after, &before, "{:?} refused but changed files: {}", args, msg);
        } else {
            let out = given.unwrap_or_else(|| format!("runs/{name}"));
            let folder = std::fs::canonicalize(work.join(&out)).unwrap();
            prop_assert!(folder.starts_with(&root), "{args:?} wrote {}", folder.display());
            prop_assert_eq!(complete_run(&folder), Ok(4), "{:?}", args);
            for (path, entry) in &before {
                if !below(path, &folder) {
                    prop_assert_eq!(after.get(path), Some(entry), "{:?} changed {}", args, path.display());
                }
            }
            for path in after.keys().filter(|p| !before.contains_key(*p)) {
                prop_assert!(
                    below(path, &folder) || (folder.starts_with(path) && after[path] == Entry::Dir),
                    "{args:?} created {}", path.display()
                );
            }
        }
        for (path, entry) in &after {
            if *entry == Entry::Dir {
                prop_assert!(temporaries(path).is_empty(), "{args:?} left {:?}", temporaries(path));
            }
        }
        prop_assert!(temporaries(&root).is_empty());
        std::fs::remove_dir_all(&base).ok();
    }
}
