//! Helpers that several test binaries share (`mod common;`): the random generator of the
//! randomised tests, the insta settings of the snapshot tests and the counting allocator of
//! the allocation tests. Each binary uses a part of it, hence `dead_code` is allowed.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// SplitMix64: a small deterministic generator, so that a randomised test draws the same
/// cases on every run and a failure can be replayed from its seed.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number drawn uniformly from `[lo, hi)` (53 random bits).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }
}

/// The insta settings of every snapshot test: the snapshots are in the top-level
/// `snapshots/` folder and their names are spelled out in full, without the module prefix,
/// so they depend on neither the test file's name nor its place. The path is absolute: insta
/// resolves a relative one against the file that calls `assert_snapshot!`.
pub fn snapshot_settings() -> insta::Settings {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(concat!(env!("CARGO_MANIFEST_DIR"), "/snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings
}

/// The text of a snapshot of a generated file set: each file after a
/// `// ==== <path> ====` banner, in the order given (the generator's path order).
pub fn file_set_text(files: &[baclns_codegen::GeneratedFile]) -> String {
    let mut text = String::new();
    for f in files {
        text.push_str(&format!("// ==== {} ====\n", f.path.display()));
        text.push_str(&f.contents);
    }
    text
}

/// A global allocator that counts the allocations (and reallocations) of the threads that
/// asked for it ([`count_this_thread`]), and the bytes they asked for: each thread its own
/// counts, so that the test harness's threads (which allocate when they print or wait) and
/// tests running beside each other do not add to them. A test binary installs it with
/// `#[global_allocator] static GLOBAL: common::Counting = common::Counting;`.
pub struct Counting;

thread_local! {
    /// Whether this thread's allocations are counted.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    /// This thread's allocations so far.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    /// The bytes of this thread's allocations so far (a reallocation counts its new size).
    static BYTES: Cell<usize> = const { Cell::new(0) };
}

/// From now on, count this thread's allocations.
pub fn count_this_thread() {
    COUNTED.with(|c| c.set(true));
}

/// This thread's allocations counted so far.
pub fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// The bytes of this thread's allocations counted so far.
pub fn allocated_bytes() -> usize {
    BYTES.with(Cell::get)
}

fn count_one(bytes: usize) {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        let _ = BYTES.try_with(|c| c.set(c.get().saturating_add(bytes)));
    }
}

// SAFETY: every call goes to the system allocator unchanged; counting touches only
// const-initialised thread-locals without destructors, which do not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
