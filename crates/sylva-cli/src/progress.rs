//! Progress on a terminal for work that takes over a second.

use std::io::{IsTerminal, Write};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

struct Shared {
    /// The current status, and whether the work is finished.
    state: Mutex<(String, bool)>,
    wake: Condvar,
}

/// A one-line status on stderr, shown only when stderr is a terminal and the
/// work has run for over a second, refreshed by a ticker thread (so a long
/// single stage still shows what it is doing); cleared when dropped.
pub struct Progress {
    shared: Arc<Shared>,
    ticker: Option<JoinHandle<()>>,
}

impl Progress {
    /// Starts the clock (and the ticker, on a terminal).
    pub fn new() -> Self {
        let shared = Arc::new(Shared {
            state: Mutex::new((String::new(), false)),
            wake: Condvar::new(),
        });
        let ticker = std::io::stderr().is_terminal().then(|| {
            let shared = Arc::clone(&shared);
            std::thread::spawn(move || tick(&shared))
        });
        Progress { shared, ticker }
    }

    /// Sets the status line.
    pub fn update(&mut self, message: &str) {
        let mut s = self.shared.state.lock().unwrap_or_else(|e| e.into_inner());
        s.0.clear();
        s.0.push_str(message);
    }

    /// Stops the ticker and clears the line.
    pub fn finish(&mut self) {
        self.shared
            .state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .1 = true;
        self.shared.wake.notify_all();
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
    }
}

fn tick(shared: &Shared) {
    let start = Instant::now();
    let mut shown = false;
    let mut state = shared.state.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        let (s, _) = shared
            .wake
            .wait_timeout(state, Duration::from_millis(200))
            .unwrap_or_else(|e| e.into_inner());
        state = s;
        if state.1 {
            break;
        }
        if start.elapsed() > Duration::from_secs(1) && !state.0.is_empty() {
            let secs = start.elapsed().as_secs_f32();
            eprint!("\r\x1b[2K{} ({secs:.0} s)", state.0);
            let _ = std::io::stderr().flush();
            shown = true;
        }
    }
    if shown {
        eprint!("\r\x1b[2K");
        let _ = std::io::stderr().flush();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}
