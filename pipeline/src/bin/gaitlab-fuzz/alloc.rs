//! A counting global allocator: the largest single allocation and the peak live total of the
//! current input; either past [`LIMIT`] fails the input (the process aborts with a message, so
//! the fuzzer records a crash).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// 1 GiB: no file of the corpus needs more; more is a reader trusting a declared count.
pub const LIMIT: usize = 1 << 30;

pub struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static MAX_ONE: AtomicUsize = AtomicUsize::new(0);

fn over(size: usize) -> ! {
    // no allocation here: a fixed message through the raw stderr
    let msg = b"gaitlab-fuzz: allocation over the 1 GiB limit (single or live total)\n";
    let _ = std::io::Write::write_all(&mut std::io::stderr().lock(), msg);
    let _ = size;
    std::process::abort()
}

fn count(size: usize) {
    MAX_ONE.fetch_max(size, Relaxed);
    let live = LIVE.fetch_add(size, Relaxed) + size;
    PEAK.fetch_max(live, Relaxed);
    if size > LIMIT || live > LIMIT {
        over(size);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count(l.size());
        System.alloc(l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        count(l.size());
        System.alloc_zeroed(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_sub(l.size(), Relaxed);
        count(new);
        System.realloc(p, l, new)
    }
}

/// Start counting one input: the peak and the largest allocation restart from what is live.
pub fn reset() {
    PEAK.store(LIVE.load(Relaxed), Relaxed);
    MAX_ONE.store(0, Relaxed);
}

/// (largest single allocation, peak live bytes) since [`reset`].
pub fn stats() -> (usize, usize) {
    (MAX_ONE.load(Relaxed), PEAK.load(Relaxed))
}
