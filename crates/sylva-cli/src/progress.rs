//! Progress on a terminal for work that takes over a second.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Prints a one-line status on stderr, only when stderr is a terminal and the
/// work has run for over a second; the line is cleared when done.
pub struct Progress {
    start: Instant,
    enabled: bool,
    shown: bool,
}

impl Progress {
    /// Starts the clock.
    pub fn new() -> Self {
        Progress {
            start: Instant::now(),
            enabled: std::io::stderr().is_terminal(),
            shown: false,
        }
    }

    /// Updates the status line.
    pub fn update(&mut self, message: &str) {
        if self.enabled && self.start.elapsed() > Duration::from_secs(1) {
            eprint!("\r\x1b[2K{message}");
            let _ = std::io::stderr().flush();
            self.shown = true;
        }
    }

    /// Clears the status line.
    pub fn finish(&mut self) {
        if self.shown {
            eprint!("\r\x1b[2K");
            self.shown = false;
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}
