//! Frame timing: wall time between frames (frame time, fps) and the UI
//! thread's CPU time, both per frame (the thread's own CPU clock, so the
//! software rasteriser's threads and waits for vsync are not counted). The
//! clock is POSIX's; elsewhere there is no CPU figure, only frame times.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The calling thread's CPU time, seconds (`None` where the clock is missing).
#[cfg(unix)]
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// The calling thread's CPU time: no per-thread clock off Unix.
#[cfg(not(unix))]
pub fn thread_cpu_seconds() -> Option<f64> {
    None
}

/// Lowers the calling thread's scheduling priority (nice 5 on Linux,
/// where nice is per thread and the threads it starts inherit it: a
/// software rasteriser's workers opened from here too). The 3D view and
/// the worker call it, so that on a machine with few cores the UI thread
/// and its own rasteriser run first and the panel stays responsive while a
/// slow 3D frame is drawn. Elsewhere it does nothing. Nice 5 weighs a
/// thread at about a third of the UI's. Measured on 2 cores with llvmpipe
/// (SmallTree 13, 1280 x 800, the UI redrawing continuously), window frames
/// per second against the 3D view's at nice 0, 5 and 10: in an OpenGL
/// window (the default) 30-35 / 2.5, 49-57 / 1.6-2.2 and 63-66 / 0.9-1.1;
/// in a wgpu window 28-29 / 1.1-1.3 at nice 5, 31-35 / 0.9-1.0 at 10 and
/// 38-40 / 0.4-0.5 at 19. Nice 5 keeps the window well over 30 frames per
/// second and lets the 3D view catch up twice as fast as nice 10.
pub const LOWER_NICE: i32 = 5;

/// See [`LOWER_NICE`].
pub fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: gettid takes no arguments and cannot fail.
        let tid = unsafe { libc::syscall(libc::SYS_gettid) } as libc::id_t;
        // SAFETY: setpriority reads its three integer arguments only; a
        // failure (not allowed, say) leaves the priority as it was.
        unsafe {
            libc::setpriority(libc::PRIO_PROCESS, tid, LOWER_NICE);
        }
    }
}

/// Does this platform give the UI thread's CPU figure?
pub fn has_cpu_clock() -> bool {
    thread_cpu_seconds().is_some()
}

/// CPU seconds the calling thread spends in `f`, with its result (0 without a clock).
pub fn cpu_time<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let c0 = thread_cpu_seconds();
    let r = f();
    let spent = match (c0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => (b - a).max(0.0),
        _ => 0.0,
    };
    (r, spent)
}

/// Rolling frame statistics over the last `window` frames, and totals.
pub struct FrameStats {
    window: usize,
    last_start: Option<(Instant, f64)>,
    /// (wall seconds between frame starts, thread CPU seconds of the whole frame, CPU seconds in `ui`).
    recent: VecDeque<(f64, f64, f64)>,
    /// Frames counted.
    pub frames: u64,
    totals: (f64, f64, f64),
    ui_start_cpu: f64,
    pending_ui: f64,
    /// Since the last reset: UI-thread CPU seconds taking the wind's state
    /// (pose or lines upload), drawing the 3D view (encoding, submit),
    /// simulation steps taken and the wind thread's CPU seconds.
    parts: (f64, f64, u64, f64),
}

/// A summary of frame timings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Frames in the summary.
    pub frames: u64,
    /// Mean wall time between frames, ms.
    pub frame_ms: f64,
    /// Frames per second (1000 / frame_ms).
    pub fps: f64,
    /// Mean UI-thread CPU time per frame (everything the thread did), ms;
    /// NaN where the platform has no thread clock.
    pub thread_cpu_ms: f64,
    /// Mean CPU time of the app's own per-frame code (input, wind, upload, draw calls, UI layout), ms.
    pub ui_cpu_ms: f64,
}

impl FrameStats {
    /// Statistics over the last `window` frames.
    pub fn new(window: usize) -> FrameStats {
        FrameStats {
            window: window.max(1),
            last_start: None,
            recent: VecDeque::new(),
            frames: 0,
            totals: (0.0, 0.0, 0.0),
            ui_start_cpu: 0.0,
            pending_ui: 0.0,
            parts: (0.0, 0.0, 0, 0.0),
        }
    }

    /// Call first thing in a frame, with the CPU seconds the previous frame
    /// spent on the app's behalf after its code returned (the 3D view is
    /// recorded during eframe's paint): counted as drawing and as app code.
    pub fn begin(&mut self, draw_cpu: f64) {
        let now = (Instant::now(), thread_cpu_seconds().unwrap_or(f64::NAN));
        self.parts.1 += draw_cpu;
        if let Some((t, c)) = self.last_start {
            let sample = (
                now.0.duration_since(t).as_secs_f64(),
                (now.1 - c).max(0.0),
                self.pending_ui + draw_cpu,
            );
            self.push(sample);
        }
        self.last_start = Some(now);
        self.ui_start_cpu = now.1;
    }

    /// Call last thing in the app's frame code.
    pub fn end(&mut self) {
        let now = thread_cpu_seconds().unwrap_or(f64::NAN);
        self.pending_ui = (now - self.ui_start_cpu).max(0.0);
    }

    fn push(&mut self, s: (f64, f64, f64)) {
        self.frames += 1;
        self.totals.0 += s.0;
        self.totals.1 += s.1;
        self.totals.2 += s.2;
        self.recent.push_back(s);
        while self.recent.len() > self.window {
            self.recent.pop_front();
        }
    }

    /// Forgets everything (e.g. after the first frames, which compile shaders).
    pub fn reset_totals(&mut self) {
        self.frames = 0;
        self.totals = (0.0, 0.0, 0.0);
        self.parts = (0.0, 0.0, 0, 0.0);
    }

    /// Counts `ui_cpu` seconds of uploading the wind's state on the UI
    /// thread, and `steps` steps that took `thread_cpu` on the wind thread.
    pub fn add_wind(&mut self, ui_cpu: f64, steps: u64, thread_cpu: f64) {
        self.parts.0 += ui_cpu;
        self.parts.2 += steps;
        self.parts.3 += thread_cpu;
    }

    /// Per frame since the last reset: wind upload CPU ms (UI thread), draw
    /// CPU ms, simulation steps, wind thread CPU ms.
    pub fn parts_per_frame(&self) -> (f64, f64, f64, f64) {
        let n = self.frames.max(1) as f64;
        (
            self.parts.0 * 1e3 / n,
            self.parts.1 * 1e3 / n,
            self.parts.2 as f64 / n,
            self.parts.3 * 1e3 / n,
        )
    }

    /// The recent frames.
    pub fn recent(&self) -> Summary {
        let n = self.recent.len();
        let sum = self
            .recent
            .iter()
            .fold((0.0, 0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1, a.2 + s.2));
        summary(n as u64, sum)
    }

    /// All frames since the last reset.
    pub fn total(&self) -> Summary {
        summary(self.frames, self.totals)
    }
}

fn summary(n: u64, sum: (f64, f64, f64)) -> Summary {
    if n == 0 {
        return Summary::default();
    }
    let k = 1e3 / n as f64;
    let frame_ms = sum.0 * k;
    Summary {
        frames: n,
        frame_ms,
        fps: if frame_ms > 0.0 { 1e3 / frame_ms } else { 0.0 },
        thread_cpu_ms: sum.1 * k,
        ui_cpu_ms: sum.2 * k,
    }
}

/// A value shown as text that changes every frame (frame time, simulated
/// time), refreshed at most once per `period`. Readable numbers flicker less,
/// and, more to the point, text that changes must be shaped and laid out
/// again: a handful of such strings cost the UI thread as much per frame as
/// all the panel's sliders, while held for a period they hit egui's galley
/// cache.
pub struct Readout<T> {
    period: Duration,
    shown: Option<(Instant, T)>,
}

impl<T: Clone> Readout<T> {
    /// A readout refreshed at most once per `period`.
    pub fn new(period: Duration) -> Readout<T> {
        Readout {
            period,
            shown: None,
        }
    }

    /// The value to show at `now`: the one shown, or `fresh()` once
    /// `period` has passed since it was taken.
    pub fn get(&mut self, now: Instant, fresh: impl FnOnce() -> T) -> T {
        match &self.shown {
            Some((at, v)) if now.saturating_duration_since(*at) < self.period => v.clone(),
            _ => {
                let v = fresh();
                self.shown = Some((now, v.clone()));
                v
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(unix)]
    fn the_thread_clock_counts_work_not_sleep() {
        let ((), slept) = cpu_time(|| std::thread::sleep(std::time::Duration::from_millis(30)));
        let (x, worked) = cpu_time(|| {
            let mut x = 0u64;
            let t = Instant::now();
            while t.elapsed().as_millis() < 30 {
                x = x.wrapping_add(std::hint::black_box(1));
            }
            x
        });
        assert!(x > 0);
        assert!(thread_cpu_seconds().unwrap() > 0.0);
        assert!(worked > slept, "busy {worked} s vs asleep {slept} s");
    }

    #[test]
    fn summaries_average_frames() {
        let mut s = FrameStats::new(2);
        for _ in 0..4 {
            s.begin(0.0);
            s.end();
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(s.total().frames, 3);
        assert_eq!(s.recent().frames, 2);
        let t = s.total();
        assert!(t.frame_ms >= 5.0 && t.fps > 0.0 && t.fps <= 200.0, "{t:?}");
        assert!(t.ui_cpu_ms <= t.thread_cpu_ms + 1e-9);
        s.reset_totals();
        assert_eq!(s.total(), Summary::default());
    }

    #[test]
    fn readouts_hold_their_value_for_a_period() {
        let mut r = Readout::new(Duration::from_millis(250));
        let t0 = Instant::now();
        assert_eq!(r.get(t0, || 1), 1);
        assert_eq!(r.get(t0 + Duration::from_millis(100), || 2), 1);
        assert_eq!(r.get(t0 + Duration::from_millis(249), || 3), 1);
        assert_eq!(r.get(t0 + Duration::from_millis(250), || 4), 4);
        assert_eq!(r.get(t0 + Duration::from_millis(400), || 5), 4);
        assert_eq!(r.get(t0 + Duration::from_millis(600), || 6), 6);
    }
}
