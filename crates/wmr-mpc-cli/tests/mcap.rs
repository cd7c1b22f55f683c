//! `run.mcap` end to end: every command that writes one leaves a complete
//! file, checked byte by byte against the MCAP specification (magic, the
//! `DataEnd` record, the summary section, its `Statistics` record and the
//! footer), not with the library that wrote it. The messages themselves are
//! decoded by independent readers in `tests/python/test_mcap.py`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// Opcodes of the MCAP records used here.
const OP_FOOTER: u8 = 0x02;
const OP_STATISTICS: u8 = 0x0B;
const OP_DATA_END: u8 = 0x0F;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr-mpc"))
        .args(args)
        .output()
        .expect("run wmr-mpc")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-mpc-mcap-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// What the summary's `Statistics` record says.
#[derive(Debug, PartialEq)]
struct Stats {
    messages: u64,
    channels: u32,
    end_time: u64,
}

/// Checks the file's frame and returns its statistics. The file ends with
/// the footer record (opcode, length 20, `summary_start`,
/// `summary_offset_start`, CRC) and the magic; the summary section starts
/// right after the `DataEnd` record (opcode, length 4, CRC) and holds
/// records `opcode u8, length u64, body` up to the summary offsets.
fn complete(path: &Path) -> Stats {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.starts_with(MAGIC), "{}: no leading magic", path.display());
    assert!(b.ends_with(MAGIC), "{}: no trailing magic", path.display());
    let footer = b.len() - MAGIC.len() - (1 + 8 + 20);
    assert_eq!(b[footer], OP_FOOTER, "{}: no footer", path.display());
    assert_eq!(u64_at(&b, footer + 1), 20);
    let summary_start = u64_at(&b, footer + 9) as usize;
    let offsets_start = u64_at(&b, footer + 17) as usize;
    assert!(summary_start > 0, "{}: no summary section", path.display());
    assert!(summary_start < offsets_start && offsets_start <= footer);
    assert_eq!(b[summary_start - 13], OP_DATA_END);
    assert_eq!(u64_at(&b, summary_start - 12), 4);
    let mut at = summary_start;
    let mut stats = None;
    while at < offsets_start {
        let (op, len) = (b[at], u64_at(&b, at + 1) as usize);
        let body = at + 9;
        if op == OP_STATISTICS {
            // message_count u64, schema_count u16, channel_count u32,
            // attachment, metadata, chunk counts u32, start and end time u64.
            stats = Some(Stats {
                messages: u64_at(&b, body),
                channels: u32_at(&b, body + 10),
                end_time: u64_at(&b, body + 14 + 12 + 8),
            });
        }
        at = body + len;
    }
    assert_eq!(at, offsets_start, "records overrun the summary section");
    stats.unwrap_or_else(|| panic!("{}: no statistics record", path.display()))
}

/// Messages of an MPC run of `steps` steps: 10 a step (tf, odom, pose,
/// joint states, cmd, status, the reference window and the prediction,
/// each path also as points) and 4 at time zero (robot description,
/// tf_static, the reference path and its points).
fn mpc_messages(steps: u64) -> u64 {
    10 * steps + 4
}

#[test]
fn run_writes_a_complete_mcap_and_no_mcap_skips_it() {
    let dir = temp("run");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "name = \"short\"\nduration = 3.0\n").unwrap();
    let out = dir.join("run");
    let args = ["run", scenario.to_str().unwrap(), "--no-png", "--out"];
    let o = run(&[&args[..], &[out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let stats = complete(&out.join("run.mcap"));
    assert_eq!(
        stats,
        Stats {
            messages: mpc_messages(60),
            channels: 14,
            end_time: 59 * 50_000_000,
        }
    );
    let o = run(&[&args[..], &[out.to_str().unwrap(), "--no-mcap"]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(!out.join("run.mcap").exists());
    assert!(out.join("log.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A run that fails (exit code 1) keeps a complete MCAP of the steps it made.
#[test]
fn a_run_that_blows_up_still_leaves_a_complete_mcap() {
    let dir = temp("boom");
    let scenario = dir.join("boom.toml");
    std::fs::write(&scenario, common::BLOW_UP).unwrap();
    let out = dir.join("run");
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let stats = complete(&out.join("run.mcap"));
    // The state blows up during step 21: 22 steps recorded.
    assert_eq!(stats.messages, mpc_messages(22));
    assert_eq!(stats.end_time, 21 * 50_000_000);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_and_sweep_write_one_complete_mcap_per_run() {
    let dir = temp("many");
    let scenario = dir.join("short.toml");
    std::fs::write(
        &scenario,
        "name = \"short\"\nduration = 1.0\n[uncertainty.success]\nafter = 0.5\n",
    )
    .unwrap();
    let out = dir.join("compare");
    let o = run(&[
        "compare",
        "--scenarios",
        scenario.to_str().unwrap(),
        "--controllers",
        "fl-mpc,kanayama",
        "--mcap",
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        complete(&out.join("short-fl-mpc.mcap")).messages,
        mpc_messages(20)
    );
    // Without a prediction: no /mpc/prediction and its points.
    assert_eq!(
        complete(&out.join("short-kanayama.mcap")).messages,
        8 * 20 + 4
    );
    let out = dir.join("sweep");
    let o = run(&[
        "sweep",
        scenario.to_str().unwrap(),
        "--runs",
        "2",
        "--keep",
        "--no-png",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for i in 0..2 {
        let run_dir = out.join(format!("run-{i:04}"));
        assert_eq!(
            complete(&run_dir.join("run.mcap")).messages,
            mpc_messages(20)
        );
        for f in ["config.toml", "log.csv"] {
            assert!(run_dir.join(f).exists(), "{f} of run {i}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
