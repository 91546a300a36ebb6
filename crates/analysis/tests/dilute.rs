//! Contacts by distance in a dilute frame: the cell grid is sized by the spheres, not only by
//! the box, so a few primaries in a large box (a dump of anyone's) take little memory.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use floc_analysis::contacts_by_distance;
use floc_core::{DVec3, SimBox};

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
            PEAK.fetch_max(now, Ordering::SeqCst);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
            PEAK.fetch_max(now, Ordering::SeqCst);
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn a_dilute_frame_needs_memory_for_its_spheres_not_for_its_box() {
    // Three primaries of 0.1 µm in a periodic box of 1 m: 5e6 reaches per axis. A grid of
    // cells one reach wide, even capped at 1024 per axis, would be 1024³ cells (8 GiB).
    let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [true; 3]);
    let x = [
        DVec3::splat(0.5),
        DVec3::new(0.5000002, 0.5, 0.5),
        DVec3::new(0.1, 0.9, 0.2),
    ];
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let pairs = contacts_by_distance(&b, &x, &[1e-7; 3], 0.02);
    let used = PEAK.load(Ordering::SeqCst) - before;
    assert_eq!(pairs, vec![(0, 1)]);
    assert!(used < 1 << 16, "{used} bytes for three spheres");
}
