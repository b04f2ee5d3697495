//! `sylva view` in a real X11 window (and one scripted run on Wayland). Each test uses `DISPLAY` when it is
//! set, otherwise starts its own Xvfb on a free display number (and fails,
//! saying what to install, when Xvfb is missing). Keys are typed with
//! xdotool; screenshots come from the viewer itself (`--screenshot`) or from
//! ImageMagick's `import`. The viewer's `--log` lines on stderr say which
//! tree (seed, fingerprint) it shows and which grammar errors it saw.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The windows of these tests share a display: one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

const INSTALL: &str = "apt-get install -y xvfb xdotool xclip imagemagick x11-utils \
(and Mesa's software Vulkan: mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri)";

/// A display to open windows on: `DISPLAY`, or a private Xvfb (stopped on drop).
struct Display {
    name: String,
    xvfb: Option<Child>,
    _runtime: tempfile::TempDir,
}

impl Display {
    fn get() -> Display {
        let runtime = tempfile::tempdir().unwrap();
        if let Some(d) = std::env::var_os("DISPLAY").filter(|d| !d.is_empty()) {
            return Display {
                name: d.to_string_lossy().into_owned(),
                xvfb: None,
                _runtime: runtime,
            };
        }
        // Xvfb picks a free display itself (`-displayfd`: it skips live
        // servers and clears stale locks) and writes its number once it
        // accepts connections.
        let child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn();
        let mut child = match child {
            Ok(c) => c,
            Err(e) => panic!(
                "the viewer tests need an X display: DISPLAY is unset and Xvfb cannot be started ({e}). Install it: {INSTALL}"
            ),
        };
        let out = child.stdout.take().expect("Xvfb's stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(out).read_line(&mut line);
            let _ = tx.send(line);
        });
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(line) if line.trim().parse::<u32>().is_ok() => Display {
                name: format!(":{}", line.trim()),
                xvfb: Some(child),
                _runtime: runtime,
            },
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("Xvfb did not report a display within 10 s");
            }
        }
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", &self.name)
            .env("XDG_RUNTIME_DIR", self._runtime.path())
            .env_remove("WAYLAND_DISPLAY")
            // No desktop session here: the viewer's file dialog is its own.
            .env_remove("DBUS_SESSION_BUS_ADDRESS")
            .env_remove("XDG_CURRENT_DESKTOP");
        c
    }

    /// Runs a helper tool (xdotool, import), failing clearly when it is missing.
    fn tool(&self, program: &str, args: &[&str]) -> String {
        let out = self
            .command(program)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {program} ({e}); install it: {INSTALL}"));
        assert!(
            out.status.success(),
            "{program} {args:?} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Display {
    /// Stops Xvfb with SIGTERM, so that it removes its lock file and socket
    /// (SIGKILL left one /tmp/.X*-lock per test run behind).
    fn drop(&mut self) {
        if let Some(c) = &mut self.xvfb {
            let _ = Command::new("kill")
                .args(["-TERM", &c.id().to_string()])
                .status();
            let deadline = Instant::now() + Duration::from_secs(5);
            while Instant::now() < deadline {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A running viewer and its `--log` lines.
struct Viewer {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Viewer {
    fn start(d: &Display, args: &[&str]) -> Viewer {
        Viewer::start_in(d, Path::new("."), args)
    }

    /// Starts the viewer in folder `dir` (where relative export paths go).
    fn start_in(d: &Display, dir: &Path, args: &[&str]) -> Viewer {
        let mut child = d
            .command(env!("CARGO_BIN_EXE_sylva"))
            .current_dir(dir)
            .arg("view")
            .args(args)
            .arg("--log")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start sylva view");
        let err = child.stderr.take().unwrap();
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Viewer {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits for a log line containing `needle`; returns it.
    fn wait_for(&mut self, needle: &str, secs: u64) -> String {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(needle) {
                        return l;
                    }
                }
                Err(RecvTimeoutError::Timeout) => panic!(
                    "no `{needle}` from the viewer within {secs} s; it said:\n{}",
                    self.seen.join("\n")
                ),
                Err(RecvTimeoutError::Disconnected) => panic!(
                    "the viewer exited ({:?}) before saying `{needle}`; it said:\n{}",
                    self.child.try_wait(),
                    self.seen.join("\n")
                ),
            }
        }
    }

    /// Like [`Viewer::wait_for`], but `None` on timeout.
    fn try_wait_for(&mut self, needle: &str, secs: u64) -> Option<String> {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(needle) {
                        return Some(l);
                    }
                }
                Err(_) => return None,
            }
        }
    }

    /// Takes the log lines said so far, without waiting.
    fn drain(&mut self) {
        while let Ok(l) = self.lines.try_recv() {
            self.seen.push(l);
        }
    }

    /// Where the viewer last said widget `name` is (`widget NAME at X,Y`,
    /// window pixels), waiting for it when it has not said yet.
    fn widget(&mut self, name: &str) -> (i32, i32) {
        self.drain();
        let needle = format!("widget {name} at ");
        let line = match self.seen.iter().rev().find(|l| l.contains(&needle)) {
            Some(l) => l.clone(),
            None => self.wait_for(&needle, 30),
        };
        let at = &line[line.find(&needle).unwrap() + needle.len()..];
        let (x, y) = at.trim().split_once(',').unwrap();
        (
            x.parse::<f32>().unwrap() as i32,
            y.parse::<f32>().unwrap() as i32,
        )
    }

    /// Clicks widget `name` of a page just opened, once the page's layout
    /// has settled (a grid sizes its columns over its first frames, which
    /// can take a second on a loaded machine).
    fn click_settled(&mut self, d: &Display, win: &str, name: &str) {
        self.drain();
        let needle = format!("widget {name} at ");
        if !self.seen.iter().any(|l| l.contains(&needle)) {
            self.wait_for(&needle, 30);
        }
        std::thread::sleep(Duration::from_millis(800));
        self.click(d, win, name);
    }

    /// Clicks widget `name` of window `win`.
    fn click(&mut self, d: &Display, win: &str, name: &str) {
        let (x, y) = self.widget(name);
        d.tool(
            "xdotool",
            &[
                "mousemove",
                "--window",
                win,
                &x.to_string(),
                &y.to_string(),
                "click",
                "1",
            ],
        );
    }

    fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// The window's id (xdotool), once it is mapped.
    fn window(&self, d: &Display) -> String {
        let pid = self.child.id().to_string();
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let out = d
                .command("xdotool")
                .args(["search", "--onlyvisible", "--pid", &pid])
                .output()
                .unwrap_or_else(|e| panic!("cannot run xdotool ({e}); install it: {INSTALL}"));
            let s = String::from_utf8_lossy(&out.stdout);
            if let Some(w) = s.lines().next() {
                return w.trim().to_string();
            }
            assert!(
                Instant::now() < deadline,
                "the viewer's window never appeared"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The `key value` after `key ` in a log line.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    let at = line
        .find(&format!("{key} "))
        .unwrap_or_else(|| panic!("no {key} in `{line}`"));
    line[at + key.len() + 1..]
        .split_whitespace()
        .next()
        .unwrap()
}

fn near(p: &image::Rgba<u8>, c: [u8; 3], tol: i32) -> bool {
    (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= tol)
}

/// Fractions of the pixels of `img` in the box that satisfy `f`.
fn fraction(
    img: &image::RgbaImage,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    f: impl Fn(&image::Rgba<u8>) -> bool,
) -> f64 {
    let (mut n, mut hit) = (0u64, 0u64);
    for y in y0..y1.min(img.height()) {
        for x in x0..x1.min(img.width()) {
            n += 1;
            hit += f(img.get_pixel(x, y)) as u64;
        }
    }
    hit as f64 / n.max(1) as f64
}

const SKY: [u8; 3] = [135, 206, 235];

/// The 3D view shows sky, ground and, in its middle, a tree.
fn assert_world_with_tree(img: &image::RgbaImage, view_x: u32, min_tree: f64) {
    let (w, h) = img.dimensions();
    let whole = (view_x, 0, w, h);
    let sky = fraction(img, whole, |p| near(p, SKY, 12));
    let ground = fraction(img, whole, |p| {
        let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
        g > r + 30 && g > b + 30 && g > 120
    });
    // Bark (red above green above blue), leaves and their shadows (dark green).
    let tree = fraction(img, whole, |p| {
        let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
        (r > g + 15 && r > b + 30) || (g >= r && g >= b && g < 120)
    });
    assert!(sky > 0.15, "sky covers {sky:.3} of the view");
    assert!(ground > 0.15, "ground covers {ground:.3} of the view");
    assert!(
        tree > min_tree,
        "tree pixels cover {tree:.4} of the view, want > {min_tree}"
    );
}

/// The side panel: mostly egui's dark grey, with light text.
fn assert_side_panel(img: &image::RgbaImage) {
    let h = img.height();
    let panel = (0, 0, 260, h);
    let dark = fraction(img, panel, |p| p[0].max(p[1]).max(p[2]) < 70);
    let text = fraction(img, panel, |p| p[0].min(p[1]).min(p[2]) > 140);
    assert!(dark > 0.6, "the panel is dark on {dark:.3} of its area");
    assert!(text > 0.005, "the panel has text on {text:.4} of its area");
}

fn screenshot(d: &Display, dir: &Path, name: &str) -> image::RgbaImage {
    let path = dir.join(name);
    d.tool("import", &["-window", "root", path.to_str().unwrap()]);
    image::open(&path).unwrap().to_rgba8()
}

/// Runs `sylva view --scene d2` scripted through `cmd` (the display set),
/// with `extra` arguments, and checks its screenshot for the panel and a
/// tree; returns what it printed on stdout.
fn scripted_d2_shot(mut cmd: Command, extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let out = cmd
        .args([
            "view",
            "--scene",
            "d2",
            "--size",
            "1024x640",
            "--no-settings",
        ])
        .args(extra)
        .args(["--quit-after-frames", "30", "--screenshot"])
        .arg(&shot)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sylva view failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (1024, 640));
    assert_side_panel(&img);
    assert_world_with_tree(&img, 460, 0.05);
    // Nothing but the screenshot in the folder: written atomically.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn scripted_run_screenshots_the_panel_and_a_tree() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let stdout = scripted_d2_shot(d.command(env!("CARGO_BIN_EXE_sylva")), &["--stats"]);
    assert!(stdout.contains("(OpenGL "), "an OpenGL window: {stdout}");
}

/// The window drawn by wgpu instead (`--window-renderer wgpu`), where the
/// 3D view's frame goes through the viewer's own pipeline (`view::blit`):
/// the same screenshot, the panel and the tree in it.
#[test]
fn scripted_run_in_a_wgpu_window() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let stdout = scripted_d2_shot(
        d.command(env!("CARGO_BIN_EXE_sylva")),
        &["--window-renderer", "wgpu", "--stats"],
    );
    assert!(stdout.contains("Vulkan)"), "a wgpu window: {stdout}");
}

/// The same scripted run as a native Wayland client, on a headless weston
/// (`apt-get install -y weston`): the path where presenting a frame hands
/// over shared memory instead of writing it through the X socket.
#[test]
fn scripted_run_on_wayland() {
    let runtime = tempfile::tempdir().unwrap();
    let socket = "sylva-test-wayland";
    let weston = Command::new("weston")
        .args([
            "--backend=headless-backend.so",
            "--width=1280",
            "--height=800",
            "--idle-time=0",
            &format!("--socket={socket}"),
        ])
        .env("XDG_RUNTIME_DIR", runtime.path())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot start weston ({e}); install it: apt-get install -y weston")
        });
    struct Stop(Child);
    impl Drop for Stop {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut weston = Stop(weston);
    let deadline = Instant::now() + Duration::from_secs(20);
    while !runtime.path().join(socket).exists() {
        assert!(
            weston.0.try_wait().unwrap().is_none(),
            "weston exited before listening"
        );
        assert!(
            Instant::now() < deadline,
            "weston did not listen within 20 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sylva"));
    cmd.env("XDG_RUNTIME_DIR", runtime.path())
        .env("WAYLAND_DISPLAY", socket)
        .env_remove("DISPLAY");
    let stdout = scripted_d2_shot(cmd, &["--stats"]);
    assert!(stdout.contains("UI thread CPU"), "{stdout}");
}

/// Starts the viewer with `args` and waits for its first tree and its window.
fn viewer_with_window(d: &Display, args: &[&str]) -> (Viewer, String, String) {
    let mut v = Viewer::start(d, args);
    let first = v.wait_for("tree 1:", 90);
    let win = v.window(d);
    d.tool("xdotool", &["windowfocus", "--sync", &win]);
    std::thread::sleep(Duration::from_millis(300));
    (v, win, first)
}

#[test]
fn space_gives_a_different_tree() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::start(
        &d,
        &["--scene", "b2", "--size", "1024x640", "--no-settings"],
    );
    let first = v.wait_for("tree 1:", 60);
    // The screenshot below wants the 3D view's frame of it.
    v.wait_for("tree 1 drawn", 60);
    let win = v.window(&d);
    d.tool("xdotool", &["windowfocus", "--sync", &win]);
    std::thread::sleep(Duration::from_millis(500));
    let before = screenshot(&d, dir.path(), "before.png");
    d.tool("xdotool", &["key", "space"]);
    let second = v.wait_for("tree 2:", 60);
    assert_ne!(
        field(&first, "seed"),
        field(&second, "seed"),
        "{first}\n{second}"
    );
    assert_ne!(
        field(&first, "fingerprint"),
        field(&second, "fingerprint"),
        "space must grow another tree:\n{first}\n{second}"
    );
    // The 3D views differ (the panel's seed field too, but look at the tree).
    // The new tree's frame follows its build by one 3D frame or more on a
    // loaded machine: look until it shows, for up to 20 s.
    let (w, h) = (before.width().min(1024), before.height().min(640));
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    let changed = loop {
        std::thread::sleep(Duration::from_millis(500));
        let after = screenshot(&d, dir.path(), "after.png");
        let changed = fraction(&before, (460, 0, w, h), |_| true) > 0.0
            && (460..w)
                .flat_map(|x| (0..h).map(move |y| (x, y)))
                .filter(|&(x, y)| before.get_pixel(x, y) != after.get_pixel(x, y))
                .count()
                > 500;
        if changed || std::time::Instant::now() > deadline {
            break changed;
        }
    };
    assert!(changed, "the picture did not change after space");
    assert!(v.alive());
}

#[test]
fn a_grammar_error_is_shown_and_the_window_stays_alive() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mine.lsys");
    std::fs::write(
        &file,
        "axiom: FA\ntheta: 0.4\nalpha: 0.2\ndecay: 0.9\niterations: 5\nA -> F[+FA][-FA]",
    )
    .unwrap();
    let mut v = Viewer::start(
        &d,
        &[
            file.to_str().unwrap(),
            "--model",
            "hermite",
            "--size",
            "1024x640",
            "--no-settings",
        ],
    );
    let first = v.wait_for("tree 1:", 60);
    // The screenshot below wants the 3D view's frame of it.
    v.wait_for("tree 1 drawn", 60);
    let win = v.window(&d);
    d.tool("xdotool", &["windowfocus", "--sync", &win]);
    std::thread::sleep(Duration::from_millis(300));
    // Ctrl+E puts the cursor in the editor; a line without `->` is an error.
    let mut focused = false;
    for _ in 0..5 {
        d.tool("xdotool", &["key", "ctrl+e"]);
        if v.try_wait_for("editor focused", 3).is_some() {
            focused = true;
            break;
        }
        d.tool("xdotool", &["windowfocus", "--sync", &win]);
    }
    assert!(focused, "Ctrl+E never reached the viewer: {:?}", v.seen);
    std::thread::sleep(Duration::from_millis(300));
    d.tool("xdotool", &["key", "ctrl+End", "Return"]);
    d.tool("xdotool", &["type", "--delay", "40", "oops"]);
    let err = v.wait_for("grammar error at", 30);
    assert!(
        err.contains("7:1"),
        "the error is on line 7, column 1: {err}"
    );
    assert!(err.contains("->"), "{err}");
    std::thread::sleep(Duration::from_millis(1000));
    assert!(v.alive(), "the viewer died on a grammar error");
    let img = screenshot(&d, dir.path(), "error.png");
    assert_world_with_tree(&img, 460, 0.003);
    let red = fraction(&img, (0, 0, 440, img.height()), |p| {
        p[0] > 200 && p[1] < 140 && p[2] < 130
    });
    assert!(red > 0.0005, "no red error text in the panel ({red:.5})");
    // No tree was built from the broken text.
    let at = v
        .seen
        .iter()
        .position(|l| l.contains("grammar error at"))
        .unwrap();
    assert!(
        !v.seen[at..].iter().any(|l| l.contains("tree ")),
        "{:?}",
        v.seen
    );
    // Repairing the text grows the tree again.
    d.tool(
        "xdotool",
        &[
            "key",
            "BackSpace",
            "BackSpace",
            "BackSpace",
            "BackSpace",
            "BackSpace",
        ],
    );
    v.wait_for("grammar ok", 30);
    assert!(v.alive());
    let _ = first;
}

#[test]
fn settings_persist_between_runs() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let settings: PathBuf = dir.path().join("conf/view.json");
    let run = |args: &[&str]| {
        let out = d
            .command(env!("CARGO_BIN_EXE_sylva"))
            .arg("view")
            .args(args)
            .args(["--settings", settings.to_str().unwrap()])
            .args(["--size", "800x500", "--quit-after-frames", "5", "--log"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    run(&["--scene", "a2", "--seed", "77"]);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&settings).unwrap()).unwrap();
    assert_eq!(saved["params"]["scene"], "a2");
    assert_eq!(saved["params"]["seed"], 77);
    assert!(saved["camera"]["distance"].as_f64().unwrap() > 0.0);
    // Started again with no arguments: the same scene, seed and tree.
    let log = run(&[]);
    assert!(log.contains("seed 77"), "{log}");
    // A broken settings file is reported, not fatal, and not overwritten.
    std::fs::write(&settings, "{ broken").unwrap();
    let log = run(&["--scene", "a1"]);
    assert!(log.contains("not a viewer settings file"), "{log}");
    assert_eq!(std::fs::read_to_string(&settings).unwrap(), "{ broken");
}

#[test]
fn bad_arguments_fail_before_opening_a_window() {
    let out = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["view", "no-such-grammar.lsys", "--no-settings"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-grammar.lsys"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["view", "--scene", "d2", "--size", "10x10", "--no-settings"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--size"));
    let out = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["view", "--window-renderer", "vulkan", "--no-settings"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--window-renderer") && err.contains("glow"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["view", "--scene", "d2", "--no-settings"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("Xvfb"));
}

#[test]
fn an_opened_file_is_reloaded_when_it_changes_on_disk() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("live.lsys");
    let grammar = |n: u32| format!("axiom: FA\ntheta: 0.5\niterations: {n}\nA -> F[+FA][-FA]\n");
    std::fs::write(&file, grammar(3)).unwrap();
    let mut v = Viewer::start(
        &d,
        &[file.to_str().unwrap(), "--size", "800x500", "--no-settings"],
    );
    let first = v.wait_for("tree 1:", 60);
    std::thread::sleep(Duration::from_millis(1100)); // a later modification time
    std::fs::write(&file, grammar(5)).unwrap();
    v.wait_for("reloaded", 30);
    let second = v.wait_for("tree 2:", 30);
    assert_ne!(
        field(&first, "nodes"),
        field(&second, "nodes"),
        "{first}\n{second}"
    );
    assert!(v.alive());
}

/// Drops `path` on window `target` as a file manager would, through the
/// XDND protocol (enter, position, the selection's `text/uri-list`, drop).
fn drop_file(display: &str, target: u32, path: &Path) {
    use x11rb::connection::Connection;
    use x11rb::protocol::xproto::{
        ClientMessageEvent, ConnectionExt, CreateWindowAux, EventMask, PropMode,
        SelectionNotifyEvent, WindowClass, SELECTION_NOTIFY_EVENT,
    };
    use x11rb::protocol::Event;
    use x11rb::wrapper::ConnectionExt as _;
    let (conn, screen) = x11rb::connect(Some(display)).expect("connect to the X display");
    let root = conn.setup().roots[screen].root;
    let me = conn.generate_id().unwrap();
    conn.create_window(
        x11rb::COPY_DEPTH_FROM_PARENT,
        me,
        root,
        0,
        0,
        1,
        1,
        0,
        WindowClass::INPUT_OUTPUT,
        0,
        &CreateWindowAux::new(),
    )
    .unwrap();
    let atom = |n: &str| {
        conn.intern_atom(false, n.as_bytes())
            .unwrap()
            .reply()
            .unwrap()
            .atom
    };
    let [selection, enter, position, status, drop, finished, uri_list, copy] = [
        "XdndSelection",
        "XdndEnter",
        "XdndPosition",
        "XdndStatus",
        "XdndDrop",
        "XdndFinished",
        "text/uri-list",
        "XdndActionCopy",
    ]
    .map(atom);
    conn.set_selection_owner(me, selection, x11rb::CURRENT_TIME)
        .unwrap();
    let send = |kind: u32, data: [u32; 5]| {
        let ev = ClientMessageEvent::new(32, target, kind, data);
        conn.send_event(false, target, EventMask::NO_EVENT, ev)
            .unwrap();
        conn.flush().unwrap();
    };
    let uri = format!("file://{}\r\n", path.display());
    send(enter, [me, 5 << 24, uri_list, 0, 0]);
    send(position, [me, 0, (700 << 16) | 400, 0, copy]);
    let (mut served, mut accepted, mut done) = (false, false, false);
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut dropped_at = None;
    while !done {
        assert!(
            Instant::now() < deadline,
            "the window did not finish the drop (selection served: {served}, accepted: {accepted})"
        );
        match conn.poll_for_event().unwrap() {
            Some(Event::SelectionRequest(r)) => {
                conn.change_property8(
                    PropMode::REPLACE,
                    r.requestor,
                    r.property,
                    r.target,
                    uri.as_bytes(),
                )
                .unwrap();
                let notify = SelectionNotifyEvent {
                    response_type: SELECTION_NOTIFY_EVENT,
                    sequence: 0,
                    time: r.time,
                    requestor: r.requestor,
                    selection: r.selection,
                    target: r.target,
                    property: r.property,
                };
                conn.send_event(false, r.requestor, EventMask::NO_EVENT, notify)
                    .unwrap();
                conn.flush().unwrap();
                served = true;
            }
            Some(Event::ClientMessage(m)) if m.type_ == status => {
                accepted = m.data.as_data32()[1] & 1 == 1;
            }
            Some(Event::ClientMessage(m)) if m.type_ == finished => done = true,
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(10)),
        }
        if served && accepted && dropped_at.is_none() {
            // Let the window read the selection before the drop.
            std::thread::sleep(Duration::from_millis(500));
            send(drop, [me, 0, 0, 0, 0]);
            dropped_at = Some(Instant::now());
        }
    }
}

#[test]
fn a_grammar_file_dropped_on_the_window_opens() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("dropped.lsys");
    std::fs::write(
        &file,
        "axiom: FFA\ntheta: 0.6\niterations: 4\nA -> F[+A][-A]FA\n",
    )
    .unwrap();
    let mut v = Viewer::start(&d, &["--scene", "c2", "--size", "800x500", "--no-settings"]);
    v.wait_for("tree 1:", 60);
    let win: u32 = v.window(&d).parse().unwrap();
    drop_file(&d.name, win, &file);
    v.wait_for("opened", 30);
    v.wait_for("tree 2:", 30);
    assert!(
        v.seen.iter().any(|l| l.contains("dropped.lsys")),
        "{:?}",
        v.seen
    );
}

/// Defect 1: a 13-iteration SmallTree no longer freezes the window. The 3D
/// view draws on its own thread with less detail and the scripted run ends
/// with the tree in its screenshot. Its time and the window's frame rate
/// are printed, not asserted (speed is measured, see the README's
/// Performance: 3 to 4 s, and 45 window frames per second while the 3D
/// view catches up, on the 2-core development VM with llvmpipe);
/// `--nocapture` shows them.
#[test]
fn a_big_tree_leaves_the_window_responsive() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("s.png");
    let t = Instant::now();
    let out = d
        .command(env!("CARGO_BIN_EXE_sylva"))
        .args(["view", "small-tree", "-n", "13", "--no-settings", "--stats"])
        .args([
            "--size",
            "1280x800",
            "--quit-after-frames",
            "30",
            "--screenshot",
        ])
        .arg(&shot)
        .output()
        .unwrap();
    let took = t.elapsed();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("small-tree -n 13 scripted run: {took:?}\n{stdout}");
    let img = image::open(&shot).unwrap().to_rgba8();
    // Its first frames are at the view's least detail (no leaves, the
    // thinnest branches cut): the bark alone covers about 1.5 % of the view.
    assert_world_with_tree(&img, 400, 0.008);
    // The figures are there to be read.
    assert!(
        stdout.lines().any(|l| l.starts_with("window on"))
            && stdout.lines().any(|l| l.starts_with("3D view")),
        "no frame figures in {stdout}"
    );
}

/// Defect 2: text typed and a click within one frame are applied in
/// order: the whole path reaches the file field before Open opens it.
#[test]
fn typing_then_clicking_in_one_frame_loses_nothing() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("xyz.lsys");
    std::fs::write(&file, "axiom: FA\niterations: 3\nA -> F[+A][-A]\n").unwrap();
    let args = [
        "--scene",
        "c1",
        "--size",
        "1024x640",
        "--no-settings",
        "--test-frame-delay",
        "1500",
    ];
    let (mut v, win, _) = viewer_with_window(&d, &args);
    v.click(&d, &win, "tab-grammar");
    let (fx, fy) = v.widget("file-field");
    let (ox, oy) = v.widget("open-file");
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            &fx.to_string(),
            &fy.to_string(),
            "click",
            "1",
        ],
    );
    std::thread::sleep(Duration::from_millis(3500));
    let path = file.to_str().unwrap();
    // The keys and the click, back to back: they land within one slow frame.
    d.tool("xdotool", &["type", "--delay", "1", path]);
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            &ox.to_string(),
            &oy.to_string(),
            "click",
            "1",
        ],
    );
    let opened = v.wait_for("opened", 30);
    assert!(opened.ends_with(&format!("opened {path}")), "{opened}");
    v.wait_for("tree 2:", 30);
}

/// A quick click on a slider's rail moves the slider at a low frame rate
/// too: its press and release are handed to egui in two frames, so the
/// button is down at the end of the first, when a slider follows the
/// pointer (in one frame the click was lost).
#[test]
fn a_quick_click_on_a_slider_is_not_lost() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let args = [
        "--scene",
        "d2",
        "--size",
        "1024x640",
        "--no-settings",
        "--test-frame-delay",
        "300",
    ];
    let (mut v, win, first) = viewer_with_window(&d, &args);
    let (x, y) = v.widget("field-alpha");
    std::thread::sleep(Duration::from_millis(1000));
    // The rail's left part, left of the value box the widget is centred on.
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            &(x - 60).to_string(),
            &y.to_string(),
            "click",
            "1",
        ],
    );
    // A tree of another alpha (another fingerprint) follows; rebuilds of
    // the same tree at less detail may come first.
    let print = |l: &str| l.split("fingerprint ").nth(1).map(|f| f[..16].to_string());
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let left = deadline.saturating_duration_since(Instant::now()).as_secs();
        let next = v.wait_for("fingerprint", left.max(1));
        if print(&next) != print(&first) {
            break;
        }
    }
}

/// Defect 3: values the user did not touch are never changed: a grammar
/// over the sliders' ends keeps its values when the Tree page is shown.
#[test]
fn values_over_the_slider_ranges_are_kept() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("long.lsys");
    std::fs::write(&file, "axiom: A\nalpha: 3.5\niterations: 30\nA -> FA\n").unwrap();
    let args = [
        file.to_str().unwrap(),
        "--model",
        "skeleton",
        "--size",
        "1024x640",
        "--no-settings",
    ];
    let (mut v, win, first) = viewer_with_window(&d, &args);
    assert!(first.contains("(raw 31)"), "30 iterations, not 16: {first}");
    v.click(&d, &win, "tab-grammar");
    v.click(&d, &win, "tab-tree");
    v.widget("field-iterations");
    assert!(
        v.try_wait_for("tree 2:", 3).is_none(),
        "showing the fields rebuilt the tree: {:?}",
        v.seen
    );
}

/// Defect 4: a scene click gives that scene's tree, whatever came before.
#[test]
fn a_scene_does_not_depend_on_history() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let (fresh, _, first) = viewer_with_window(
        &d,
        &["--scene", "d2", "--size", "1024x640", "--no-settings"],
    );
    drop(fresh);
    let file = dir.path().join("five.lsys");
    std::fs::write(&file, "axiom: FA\niterations: 5\nA -> F[+A][-A]\n").unwrap();
    let (mut v, win, _) = viewer_with_window(
        &d,
        &[
            file.to_str().unwrap(),
            "--size",
            "1024x640",
            "--no-settings",
        ],
    );
    v.click(&d, &win, "scene-d2");
    let again = v.wait_for("tree 2:", 60);
    assert_eq!(
        field(&first, "nodes"),
        field(&again, "nodes"),
        "{first}\n{again}"
    );
}

/// Defect 5: panning down (a right-drag upwards) keeps the eye above the
/// ground, which stays in view.
#[test]
fn the_camera_stays_above_the_ground() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let (v, win, _) = viewer_with_window(
        &d,
        &[
            "--scene",
            "d2",
            "--size",
            "1024x640",
            "--no-settings",
            "--no-panel",
        ],
    );
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            "512",
            "500",
            "mousedown",
            "3",
        ],
    );
    for _ in 0..15 {
        d.tool("xdotool", &["mousemove_relative", "--", "0", "-20"]);
        std::thread::sleep(Duration::from_millis(60));
    }
    d.tool("xdotool", &["mouseup", "3"]);
    std::thread::sleep(Duration::from_millis(2500));
    let img = screenshot(&d, dir.path(), "panned.png");
    let ground = fraction(&img, (0, 0, 1024, 640), |p| {
        let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
        g > r + 30 && g > b + 30 && g > 120
    });
    assert!(ground > 0.1, "the ground covers {ground:.3} of the view");
    drop(v);
}

/// Defect 6: the system clipboard, both ways (X11, with xclip).
#[test]
fn the_editor_uses_the_system_clipboard() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let (mut v, _win, _) = viewer_with_window(
        &d,
        &["--scene", "c1", "--size", "1024x640", "--no-settings"],
    );
    // Copy out: Ctrl+E, Ctrl+A, Ctrl+C leaves the grammar on the X clipboard.
    d.tool("xdotool", &["key", "ctrl+e"]);
    v.wait_for("editor focused", 10);
    std::thread::sleep(Duration::from_millis(400));
    d.tool("xdotool", &["key", "ctrl+a", "ctrl+c"]);
    std::thread::sleep(Duration::from_millis(800));
    let copied = d.tool("xclip", &["-o", "-selection", "clipboard"]);
    assert!(copied.contains("axiom: BBBBBA"), "X clipboard: {copied:?}");
    // Paste in: text another program copied replaces the selection.
    // xclip serves the selection in the foreground (`-quiet`) until killed.
    let mut xclip = d
        .command("xclip")
        .args(["-quiet", "-i", "-selection", "clipboard"])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run xclip ({e}); install it: {INSTALL}"));
    use std::io::Write;
    let mut stdin = xclip.stdin.take().unwrap();
    stdin
        .write_all(b"axiom: FFFFA\niterations: 2\nA -> F[+A][-A]\n")
        .unwrap();
    drop(stdin);
    std::thread::sleep(Duration::from_millis(800));
    d.tool("xdotool", &["key", "ctrl+a", "ctrl+v"]);
    let pasted = v.try_wait_for("axiom of 5 symbols", 20);
    let _ = xclip.kill();
    let _ = xclip.wait();
    assert!(
        pasted.is_some(),
        "the X clipboard's text was not pasted: {:?}",
        v.seen
    );
}

/// Defect 7: a PNG of the view holds the 3D view only, without the
/// overlays (numbers and messages) drawn over it in the window.
#[test]
fn a_png_of_the_view_has_no_overlay() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::start_in(
        &d,
        dir.path(),
        &["--scene", "d2", "--size", "1024x640", "--no-settings"],
    );
    v.wait_for("tree 1:", 90);
    let win = v.window(&d);
    v.click(&d, &win, "tab-export");
    v.click_settled(&d, &win, "export-png");
    v.wait_for("wrote", 60);
    let png = dir.path().join("tree.png");
    let img = image::open(&png).unwrap().to_rgba8();
    assert!(
        img.width() < 1024,
        "the 3D view only, not the window: {:?}",
        img.dimensions()
    );
    // The numbers line sits in a dark box at the view's top left, over the
    // sky (blue 235): darkened or white text there is the overlay.
    let overlay = |p: &image::Rgba<u8>| p[2] < 150 || p[0].min(p[1]).min(p[2]) > 245;
    let in_png = fraction(&img, (0, 0, 300, 24), overlay);
    assert!(in_png < 0.01, "overlay pixels in the PNG: {in_png:.3}");
    assert_world_with_tree(&img, 0, 0.02);
    let window = screenshot(&d, dir.path(), "window.png");
    let x0 = window.width() - img.width();
    let in_window = fraction(&window, (x0, 0, x0 + 300, 24), overlay);
    assert!(
        in_window > 0.2,
        "the window shows the overlay ({in_window:.3})"
    );
}

/// Defect 8: a stochastic preset loads stochastic, whatever was shown before.
#[test]
fn presets_carry_their_mode() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let settings = dir.path().join("view.json");
    let s = settings.to_str().unwrap();
    let out = d
        .command(env!("CARGO_BIN_EXE_sylva"))
        .args([
            "view",
            "--scene",
            "a1",
            "--settings",
            s,
            "--size",
            "800x500",
            "--quit-after-frames",
            "3",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (mut v, _, _) = viewer_with_window(&d, &["weed", "--settings", s, "--size", "800x500"]);
    d.tool("xdotool", &["key", "space"]);
    v.wait_for("new seed", 20);
}

/// Defect 9: the editor's text, the fields and the tree agree: the scene's
/// iterations are in the text, a field edits its key in place (comments
/// kept), and a scene clears the file field.
#[test]
fn the_text_and_the_fields_agree() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let settings = dir.path().join("view.json");
    let file = dir.path().join("mine.lsys");
    std::fs::write(
        &file,
        "axiom: FA\ntheta: 0.5  # my angle\niterations: 3\nA -> F[+A][-A]\n",
    )
    .unwrap();
    let s = settings.to_str().unwrap();
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&settings).unwrap()).unwrap()
    };
    let (mut v, win, _) = viewer_with_window(
        &d,
        &[
            file.to_str().unwrap(),
            "--settings",
            s,
            "--size",
            "1024x640",
        ],
    );
    // A slider moves while the button is down during a frame: a click whose
    // press and release land in one slow frame (llvmpipe under load) leaves
    // it where it was, so the button stays down a while.
    let (tx, ty) = v.widget("field-theta");
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            &tx.to_string(),
            &ty.to_string(),
            "mousedown",
            "1",
        ],
    );
    std::thread::sleep(Duration::from_millis(600));
    d.tool("xdotool", &["mouseup", "1"]);
    v.wait_for("tree 2:", 30);
    std::thread::sleep(Duration::from_millis(1500));
    let text = read()["params"]["text"].as_str().unwrap().to_string();
    assert!(
        !text.contains("theta: 0.5 "),
        "the field wrote the text: {text}"
    );
    assert!(text.contains("  # my angle"), "comments are kept: {text}");
    v.click(&d, &win, "scene-d2");
    v.wait_for("tree 3:", 60);
    std::thread::sleep(Duration::from_millis(1500));
    let saved = read();
    assert_eq!(saved["path_field"], "", "the file field is cleared");
    let text = saved["params"]["text"].as_str().unwrap();
    assert!(
        text.contains("iterations: 7"),
        "D2's text says its 7 iterations: {text}"
    );
}

/// Defect 10: a stray `]` is a grammar error at its line and column, and
/// the status agrees.
#[test]
fn a_stray_bracket_is_shown_at_its_place() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.lsys");
    std::fs::write(&good, "axiom: FA\niterations: 3\nA -> F[+A][-A]\n").unwrap();
    let (mut v, win, _) = viewer_with_window(
        &d,
        &[
            good.to_str().unwrap(),
            "--size",
            "1024x640",
            "--no-settings",
        ],
    );
    let bad = dir.path().join("bad.lsys");
    std::fs::write(&bad, "axiom: FF]A\niterations: 3\nA -> F[+A][-A]\n").unwrap();
    v.click(&d, &win, "tab-grammar");
    let (fx, fy) = v.widget("file-field");
    d.tool(
        "xdotool",
        &[
            "mousemove",
            "--window",
            &win,
            &fx.to_string(),
            &fy.to_string(),
            "click",
            "1",
        ],
    );
    std::thread::sleep(Duration::from_millis(300));
    d.tool("xdotool", &["key", "ctrl+a"]);
    d.tool("xdotool", &["type", "--delay", "20", bad.to_str().unwrap()]);
    d.tool("xdotool", &["key", "Return"]);
    let err = v.wait_for("grammar error at", 30);
    assert!(err.contains("at 1:10"), "{err}");
    std::thread::sleep(Duration::from_millis(800));
    let img = screenshot(&d, dir.path(), "stray.png");
    let red = fraction(&img, (0, 0, 400, img.height()), |p| {
        p[0] > 200 && p[1] < 140 && p[2] < 130
    });
    assert!(
        red > 0.0005,
        "the panel's status shows the error ({red:.5})"
    );
}

/// The file dialog's fallback: without a desktop portal (none runs under
/// Xvfb) Browse opens the in-window browser, which opens a file.
#[test]
fn browse_falls_back_to_the_in_window_browser() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("pick.lsys"),
        "axiom: FA\niterations: 2\nA -> F[+A]A\n",
    )
    .unwrap();
    let mut v = Viewer::start_in(
        &d,
        dir.path(),
        &["--scene", "c1", "--size", "1024x640", "--no-settings"],
    );
    v.wait_for("tree 1:", 90);
    let win = v.window(&d);
    v.click(&d, &win, "tab-grammar");
    v.click(&d, &win, "browse");
    let said = v.wait_for("file dialog:", 10);
    assert!(said.contains("in-window browser"), "{said}");
    v.click(&d, &win, "browser-pick.lsys");
    let opened = v.wait_for("opened", 20);
    assert!(opened.contains("pick.lsys"), "{opened}");
    v.wait_for("tree 2:", 30);
}

/// Friction: exports write exactly the path typed (no `-animated`), with
/// the clip's length from the page, and an export error shows in red.
#[test]
fn exports_write_where_they_are_told() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let mut v = Viewer::start_in(
        &d,
        dir.path(),
        &["--scene", "d2", "--size", "1024x640", "--no-settings"],
    );
    v.wait_for("tree 1:", 90);
    let win = v.window(&d);
    v.click(&d, &win, "tab-export");
    v.click(&d, &win, "export-glb-animated");
    let wrote = v.wait_for("wrote", 60);
    assert!(wrote.contains("10 s of wind at 30 fps"), "{wrote}");
    assert!(
        dir.path().join("tree.glb").exists(),
        "{:?}",
        std::fs::read_dir(dir.path()).unwrap().collect::<Vec<_>>()
    );
    assert!(!dir.path().join("tree-animated.glb").exists());
    // A folder where the file should go: the error is an error.
    std::fs::create_dir(dir.path().join("tree.obj")).unwrap();
    v.click(&d, &win, "export-obj");
    v.wait_for("error: export failed", 30);
}

/// Friction: a small window keeps most of its width for the 3D view (the
/// panel used to take 280 of 500 pixels).
#[test]
fn a_small_window_keeps_room_for_the_view() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("small.png");
    let out = d
        .command(env!("CARGO_BIN_EXE_sylva"))
        .args([
            "view",
            "--scene",
            "d2",
            "--size",
            "500x400",
            "--no-settings",
        ])
        .args(["--quit-after-frames", "10", "--screenshot"])
        .arg(&shot)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgba8();
    // Columns right of 200 px are the 3D view: sky, ground or tree, not the dark panel.
    let dark = fraction(&img, (200, 0, 500, 400), |p| p[0].max(p[1]).max(p[2]) < 40);
    assert!(dark < 0.05, "the panel covers {dark:.3} of x >= 200");
}

/// The wind page offers both models: D2 starts with the assignment's, a
/// preset with the physical one, and the picker switches the running tree.
#[test]
fn the_wind_page_picks_the_model() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let d = Display::get();
    let said = |v: &Viewer, what: &str| v.seen.iter().any(|l| l.contains(what));
    let (d2, _, _) = viewer_with_window(
        &d,
        &["--scene", "d2", "--size", "1024x640", "--no-settings"],
    );
    assert!(said(&d2, "wind model tp3"), "{}", d2.seen.join("\n"));
    drop(d2);
    let (mut v, win, _) =
        viewer_with_window(&d, &["small-tree", "--size", "1024x640", "--no-settings"]);
    assert!(said(&v, "wind model physical"), "{}", v.seen.join("\n"));
    v.click(&d, &win, "tab-wind");
    v.click_settled(&d, &win, "wind-model-tp3");
    v.wait_for("wind model tp3 picked", 30);
}
