//! `Sim::memory_needed` against what `Sim::new` really allocates, counted by
//! a global allocator (this test binary's own), in both models.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use sylva::sim::{Sim, SimParams};
use sylva::Tree;

/// The system allocator, counting the bytes live now and the most since
/// the last reset.
struct Counting;

static LIVE: AtomicU64 = AtomicU64::new(0);
static PEAK: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is forwarded to `System` with the caller's layout and
// pointer unchanged; the counters only observe sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size() as u64, Ordering::SeqCst) + layout.size() as u64;
        PEAK.fetch_max(live, Ordering::SeqCst);
        // SAFETY: the caller's contract for `alloc` is `System::alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as u64, Ordering::SeqCst);
        // SAFETY: `ptr` came from `alloc` above, that is from `System`, with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

#[test]
fn memory_needed_bounds_what_sim_new_allocates() {
    for iterations in [6, 10] {
        let grown = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(iterations)
            .simplify(1e-4)
            .grow()
            .unwrap();
        let sk = grown.skeleton();
        for params in [SimParams::tp3(), SimParams::physical()] {
            let base = LIVE.load(Ordering::SeqCst);
            PEAK.store(base, Ordering::SeqCst);
            let sim = Sim::new(sk, params).unwrap();
            let peak = PEAK.load(Ordering::SeqCst) - base;
            let need = Sim::memory_needed(sk.len(), &params);
            // A few small fixed allocations (the wind field, the plan) on top.
            assert!(
                peak <= need + 64 * 1024,
                "{iterations} it. {:?}: {peak} > {need}",
                params.model
            );
            assert!(
                need <= 2 * peak,
                "{iterations} it. {:?}: {need} vs {peak}",
                params.model
            );
            drop(sim);
        }
    }
    assert_eq!(Sim::memory_needed(0, &SimParams::physical()), 0);
    eprintln!(
        "bytes per node: tp3 {}, physical {}",
        Sim::memory_needed(1000, &SimParams::tp3()) / 1000,
        Sim::memory_needed(1000, &SimParams::physical()) / 1000
    );
    // An axiom of 20 M segments: what it needs is known before allocating.
    let big = Sim::memory_needed(20_000_000, &SimParams::physical());
    assert!(big > 5_000_000_000 && big < 40_000_000_000, "{big}");
}
