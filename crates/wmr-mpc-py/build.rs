//! Lets `cargo test` run the crate's unit tests against the interpreter
//! PyO3 links to: an rpath to the directory of its `libpython` (pyenv and
//! other installs outside the loader's default path need it).

fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
