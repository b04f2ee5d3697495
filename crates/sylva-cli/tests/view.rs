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

const INSTALL: &str = "apt-get install -y xvfb xdotool imagemagick x11-utils \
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
            .env_remove("WAYLAND_DISPLAY");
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
        let mut child = d
            .command(env!("CARGO_BIN_EXE_sylva"))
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
    scripted_d2_shot(d.command(env!("CARGO_BIN_EXE_sylva")), &[]);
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
    std::thread::sleep(Duration::from_millis(800));
    let after = screenshot(&d, dir.path(), "after.png");
    // The 3D views differ (the panel's seed field too, but look at the tree).
    let (w, h) = (before.width().min(1024), before.height().min(640));
    let changed = fraction(&before, (460, 0, w, h), |_| true) > 0.0
        && (460..w)
            .flat_map(|x| (0..h).map(move |y| (x, y)))
            .filter(|&(x, y)| before.get_pixel(x, y) != after.get_pixel(x, y))
            .count()
            > 500;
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
