//! Standard output and standard error that survive a closed pipe or a full
//! disk.
//!
//! `print!` and `eprint!` panic when a write fails: standard output a pipe
//! whose reader has exited (`wmr-mpc run | head`), standard error a full
//! device (`2>/dev/full`). Output here goes through [`write()`] and
//! [`write_err`] instead: a write to standard output that fails ends
//! quietly on a closed pipe (the output folder is written either way) and
//! is reported once on standard error otherwise; a write to standard
//! error that fails is dropped (there is nowhere left to report it). The
//! exit code is the same either way.

use std::fmt;
use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether a failed write to standard output was reported already.
static REPORTED: AtomicBool = AtomicBool::new(false);

/// Writes `args` to standard output (see the module docs).
pub fn write(args: fmt::Arguments) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        if e.kind() != ErrorKind::BrokenPipe && !REPORTED.swap(true, Ordering::Relaxed) {
            write_err(format_args!(
                "warning: cannot write to standard output: {e}\n"
            ));
        }
    }
}

/// Writes `args` to standard error, ignoring a failure (module docs).
pub fn write_err(args: fmt::Arguments) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.flush());
}

/// `print!` through [`write()`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::console::write(format_args!($($arg)*))
    };
}

/// `println!` through [`write()`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::console::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprintln!` through [`write_err`].
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::console::write_err(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {errln, out, outln};
