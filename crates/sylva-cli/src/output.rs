//! Output files of the commands: the library's checked outputs
//! ([`sylva::output::Output`], written all or none through
//! [`sylva::output::Outputs`]) with the binary's error type, and the report
//! moved to standard error when standard output is one of the outputs.

use std::io::Write;
use std::path::Path;
pub use sylva::output::{Output, Outputs};

/// Writes `path` whole or not at all (see [`sylva::output::write_atomic`]).
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    sylva::output::write_atomic(path, write)
}

/// Writes one checked output whole or not at all.
pub fn write_one(
    out: &Output,
    write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut outputs = Outputs::new();
    outputs.write(out, write)?;
    outputs.commit()?;
    Ok(())
}

/// When one of `outputs` is standard output, sends the command's own report
/// to standard error from now on, so the two never mix.
pub fn keep_stdout_for<'a>(outputs: impl IntoIterator<Item = &'a Output>) -> anyhow::Result<()> {
    if outputs.into_iter().any(Output::is_stdout) {
        report_to_stderr()?;
    }
    Ok(())
}

/// Points descriptor 1 at standard error: `println!` then reports there,
/// while an output opened on standard output keeps its own duplicate.
fn report_to_stderr() -> anyhow::Result<()> {
    std::io::stdout().flush()?;
    // SAFETY: dup2 on the process's own standard descriptors.
    if unsafe { libc::dup2(2, 1) } < 0 {
        anyhow::bail!(
            "cannot move the report to standard error: {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}
