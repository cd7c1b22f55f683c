//! Standard output that survives a closed pipe.
//!
//! `print!` panics when standard output is a pipe whose reader has exited
//! (`wmr-mpc run | head`). Output here goes through [`write`]: a closed pipe
//! ends it quietly (the run folder is written either way), any other write
//! error is reported once on standard error.

use std::fmt;
use std::io::{ErrorKind, Write};

/// Writes `args` to standard output (see the module docs).
pub fn write(args: fmt::Arguments) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        if e.kind() != ErrorKind::BrokenPipe {
            eprintln!("warning: cannot write to standard output: {e}");
        }
    }
}

/// `print!` through [`write`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::console::write(format_args!($($arg)*))
    };
}

/// `println!` through [`write`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::console::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
