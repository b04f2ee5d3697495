//! The memory model holds: each stage allocates at most what the budget's
//! figures say it needs (`sylva::budget`, `mesh::options::VERTEX_BYTES`...),
//! measured by a counting allocator, and the figures are not so loose that
//! they refuse trees that would fit. Exports stream: writing a mesh
//! allocates a bounded buffer, nothing of the mesh's size.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use sylva::budget::{
    DETERMINISTIC_BYTES_PER_SYMBOL, SIMPLIFY_BYTES_PER_NODE, SKELETON_BYTES_PER_NODE,
    STOCHASTIC_BYTES_PER_SYMBOL, TURTLE_BYTES_PER_PUSH,
};
use sylva::export::animated::{AnimationOptions, CLIP_BYTES_PER_FRAME, CLIP_BYTES_PER_NODE};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::{MeshOptions, SimParams, Tree};

/// Counts the bytes in use and their peak.
struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn add(n: usize) {
    let now = CURRENT.fetch_add(n, Ordering::SeqCst) + n;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

// SAFETY: forwards to the system allocator and only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = System.alloc(l);
        if !p.is_null() {
            add(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = System.alloc_zeroed(l);
        if !p.is_null() {
            add(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l);
        CURRENT.fetch_sub(l.size(), Ordering::SeqCst);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = System.realloc(p, l, new);
        if !q.is_null() {
            // The old and the new block may both be live during the copy.
            add(new);
            CURRENT.fetch_sub(l.size(), Ordering::SeqCst);
        }
        q
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// One measurement at a time (the tests of this file run in threads).
static LOCK: Mutex<()> = Mutex::new(());

/// Runs `f` and returns its result and the most bytes it held at once
/// beyond what was allocated before it.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let base = CURRENT.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let out = f();
    let peak = PEAK.load(Ordering::SeqCst);
    (out, peak.saturating_sub(base) as u64)
}

/// Slack for the fixed-size tables and buffers beside the counted ones
/// (rewriting tables, rayon's job lists, the export's JSON and buffer).
const SLACK: u64 = 1 << 20;

/// SmallTree grown to `iterations` (deterministic).
fn small_tree(iterations: u32) -> sylva::Grown {
    Tree::from_preset("small-tree")
        .unwrap()
        .iterations(iterations)
        .grow()
        .unwrap()
}

fn within(stage: &str, used: u64, model: u64) {
    assert!(
        used <= model + SLACK,
        "{stage}: used {used} bytes, the model says {model}"
    );
    assert!(
        model <= 4 * used.max(1) + SLACK,
        "{stage}: the model's {model} bytes are far above the {used} used"
    );
}

#[test]
fn rewriting_holds_what_the_budget_counts_per_symbol() {
    let _l = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let g = sylva::preset::get("small-tree").unwrap();
    let (d, used) = peak_of(|| derive(&g, &RewriteOptions::new(12, Mode::Deterministic)).unwrap());
    within(
        "deterministic rewriting",
        used,
        d.symbols.capacity() as u64 * DETERMINISTIC_BYTES_PER_SYMBOL,
    );
    drop(d);
    let opts = RewriteOptions::new(12, Mode::Stochastic { seed: 3 });
    let (d, used) = peak_of(|| derive(&g, &opts).unwrap());
    // Two strings at once: the last one and the one before it (its bound).
    within(
        "stochastic rewriting",
        used,
        d.symbols.capacity() as u64 * STOCHASTIC_BYTES_PER_SYMBOL,
    );
}

#[test]
fn the_turtle_and_simplification_hold_what_the_budget_counts_per_node() {
    let _l = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let tree = Tree::from_preset("small-tree").unwrap().iterations(11);
    let derived = tree.derive().unwrap();
    let letters = derived
        .symbols
        .iter()
        .filter(|b| b.is_ascii_uppercase())
        .count() as u64;
    let pushes = derived.symbols.iter().filter(|&&b| b == b'[').count() as u64;
    let g = tree.grammar();
    let (sk, used) = peak_of(|| {
        sylva::turtle::interpret(&derived.symbols, &sylva::turtle::TurtleParams::of(g)).unwrap()
    });
    assert_eq!(sk.len() as u64, letters);
    // The turtle's stack is counted for every `[` (its real depth is less).
    let model = letters * SKELETON_BYTES_PER_NODE + pushes.min(1 << 20) * TURTLE_BYTES_PER_PUSH;
    assert!(used <= model + SLACK, "turtle: used {used}, model {model}");
    within("skeleton", used, letters * SKELETON_BYTES_PER_NODE);
    let (simple, used) = peak_of(|| sk.simplified(1e-4));
    assert!(simple.len() < sk.len());
    within(
        "simplification",
        used,
        sk.len() as u64 * SIMPLIFY_BYTES_PER_NODE,
    );
}

#[test]
fn meshes_hold_what_the_counts_say_and_exports_stream() {
    let _l = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let grown = small_tree(10);
    for opts in [
        MeshOptions::default(),
        MeshOptions::new()
            .with_model(sylva::mesh::Model::Rough)
            .with_radial_divisions(8),
    ] {
        let counts = grown.mesh_counts(&opts);
        let (mesh, used) = peak_of(|| grown.mesh(&opts).unwrap());
        within("meshing", used, counts.bytes());
        let (_, used) = peak_of(|| {
            sylva::export::write_glb(&mesh, &mut std::io::sink()).unwrap();
        });
        assert!(used < SLACK, "the GLB export allocated {used} bytes");
        let (_, used) = peak_of(|| {
            sylva::export::write_obj(&mesh, "t.mtl", &mut std::io::sink()).unwrap();
        });
        assert!(used < 2 * SLACK, "the OBJ export allocated {used} bytes");
    }
}

#[test]
fn recording_holds_the_clip_and_the_animated_export_streams() {
    let _l = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let grown = small_tree(6);
    let mesh = grown.mesh(&MeshOptions::default()).unwrap();
    let opts = AnimationOptions::new(2.0, 30.0);
    let ((sim, clip), used) = peak_of(|| grown.record(&SimParams::default(), &opts).unwrap());
    drop(sim);
    let frames = clip.times.len() as u64;
    let nodes = grown.skeleton().len() as u64;
    let model = frames * (nodes * CLIP_BYTES_PER_NODE + CLIP_BYTES_PER_FRAME);
    // The simulation's own state is on top of the clip (not in this model).
    assert!(
        used >= model,
        "recording: used {used}, the clip alone {model}"
    );
    // What the export holds grows with the joints (its JSON), not with the
    // mesh: a mesh ten times as fine costs the same.
    let export_peak = |mesh: &sylva::TreeMesh| {
        peak_of(|| {
            sylva::export::animated::write_glb(grown.skeleton(), mesh, &clip, &mut std::io::sink())
                .unwrap();
        })
        .1
    };
    let fine = grown
        .mesh(
            &MeshOptions::new()
                .with_radial_divisions(24)
                .with_length_divisions(12),
        )
        .unwrap();
    let (coarse_used, fine_used) = (export_peak(&mesh), export_peak(&fine));
    let grew = fine.bark.vertex_count() as u64 - mesh.bark.vertex_count() as u64;
    assert!(
        grew > 8 * (mesh.bark.vertex_count() as u64),
        "the fine mesh is much larger"
    );
    assert!(
        fine_used <= coarse_used + (64 << 10),
        "the animated export allocated {fine_used} bytes for the fine mesh, {coarse_used} for the coarse one ({grew} vertices more)"
    );
    assert!(
        coarse_used < SLACK + nodes * 8192,
        "{coarse_used} bytes for {nodes} joints"
    );
}

#[test]
fn rigging_holds_what_rig_bytes_counts() {
    let _l = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let grown = small_tree(10);
    let mesh = grown.mesh(&MeshOptions::default()).unwrap();
    let (_, clip) = grown
        .record(&SimParams::default(), &AnimationOptions::new(1.0, 30.0))
        .unwrap();
    let sk = grown.skeleton();
    let max = 1024;
    assert!(sk.len() > 4 * max, "{} nodes", sk.len());
    let (r, used) = peak_of(|| sylva::export::rig::rig(sk, &mesh, &clip, max).unwrap());
    assert_eq!(r.len(), max);
    let model = sylva::export::rig::rig_bytes(sk.len(), max, clip.times.len());
    eprintln!(
        "rigging {} nodes into {max} bones over {} frames: used {used}, the model {model}",
        sk.len(),
        clip.times.len()
    );
    within("rigging", used, model);
}
