//! Helpers shared by the CLI tests: run the built `sylva` binary as a user would.

use std::process::{Command, Output};

/// Runs `sylva` with `args` and waits for it.
pub fn sylva(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(args)
        .output()
        .expect("run sylva")
}

/// Its standard output and standard error, as text.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
