//! A stream allocates only its masks: once a detector has seen the frames
//! of a stream (its buffers grown to their largest), each further frame
//! allocates the mask it returns and a few small tables, whatever the
//! backend's buffers (grid, partner table, full mask, tile pairs, floor
//! estimate, level-frame cloud). Counted by a global allocator wrapper;
//! one test in this binary, so nothing else allocates while it counts.
mod common;
use obsdet::{Backend, Detector, Level, Preset};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

struct Counting;
static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call goes to the system allocator unchanged; the counter
// is only added to.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        BYTES.fetch_add(layout.size(), Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        BYTES.fetch_add(new_size, Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Beyond the mask, what a frame may allocate: small tables (a few per
/// pass, sized by threads or chunks), far below any per-pixel or per-cell
/// buffer of a 640×480 frame (300 KB and more).
const SMALL: usize = 64 << 10;

#[test]
fn a_stream_allocates_only_its_masks() {
    let (w, h) = (640u32, 480u32);
    let frames: Vec<_> = (0..5).map(|seed| common::scene(w, h, seed)).collect();
    let mut params = Preset::Kinect.params();
    params.focal = w as f64 * 0.8;
    for backend in [Backend::CpuFull, Backend::Cpu] {
        for level in [Level::Camera, Level::Auto] {
            let mut d = Detector::new(backend, params).unwrap();
            // The first pass grows every buffer to the stream's largest.
            let first: Vec<_> = frames.iter().map(|f| d.detect_with(f, level).unwrap().mask).collect();
            for (k, f) in frames.iter().enumerate() {
                let before = BYTES.load(Relaxed);
                let r = d.detect_with(f, level).unwrap();
                let bytes = BYTES.load(Relaxed) - before;
                assert_eq!(r.mask, first[k], "{backend} {level:?} frame {k}: the same mask again");
                assert!(r.mask.count() > 1000, "{backend} {level:?} frame {k}: a scene with obstacles");
                let mask = r.mask.data.len();
                assert!(
                    bytes <= mask + SMALL,
                    "{backend} {level:?} frame {k}: {bytes} bytes allocated, the mask being {mask}"
                );
            }
        }
    }
}
