//! A global allocator that lets the real-time thread recycle small blocks instead of going to
//! the heap.
//!
//! Why: iceoryx2 0.10 boxes a small reference-counted state for every sample a publisher loans
//! (`ChunkMutSharedState`, freed when the sample is sent), so a loop that publishes twice a tick
//! would call the heap allocator twice a tick. With this allocator installed and
//! [`recycle_on_this_thread`] called by the loop, those blocks come from and go back to a
//! bounded per-thread free list: after the first ticks no allocation of the loop thread
//! reaches the heap (the integration test `steady_state_loop_allocations` counts them).
//!
//! How: small requests (up to [`LARGEST_CLASS`] bytes, alignment up to 16) are rounded up to a
//! size class on every thread, so any block of a class can serve any request of that class. On
//! a thread that opted in, a freed small block is kept (up to [`CACHE_DEPTH`] per class) and
//! handed out again; everything else goes straight to the inner allocator. A cached block is
//! heap memory like any other and may be freed by any thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::UnsafeCell;

/// Block sizes of the classes, bytes.
const CLASS_SIZES: [usize; 5] = [32, 64, 128, 256, 512];
/// Largest request served from a class.
pub const LARGEST_CLASS: usize = 512;
/// Largest alignment served from a class (the inner allocator's blocks are 16-byte aligned).
const CLASS_ALIGN: usize = 16;
/// Blocks kept per class and thread.
pub const CACHE_DEPTH: usize = 16;

struct ThreadCache {
    enabled: bool,
    blocks: [[*mut u8; CACHE_DEPTH]; CLASS_SIZES.len()],
    len: [usize; CLASS_SIZES.len()],
}

thread_local! {
    static CACHE: UnsafeCell<ThreadCache> = const {
        UnsafeCell::new(ThreadCache {
            enabled: false,
            blocks: [[std::ptr::null_mut(); CACHE_DEPTH]; CLASS_SIZES.len()],
            len: [0; CLASS_SIZES.len()],
        })
    };
}

/// Lets the calling thread keep and reuse its freed small blocks. For the real-time loop
/// thread, which lives as long as the process (the cached blocks of a thread that exits are
/// not returned).
pub fn recycle_on_this_thread() {
    let _ = CACHE.try_with(|cache| {
        // SAFETY: the cache is only touched by its own thread, and never re-entrantly (the
        // allocator's paths below do not allocate).
        unsafe { (*cache.get()).enabled = true };
    });
}

fn class_of(layout: &Layout) -> Option<usize> {
    if layout.align() > CLASS_ALIGN || layout.size() > LARGEST_CLASS {
        return None;
    }
    CLASS_SIZES.iter().position(|&size| layout.size() <= size)
}

fn class_layout(class: usize) -> Layout {
    // SAFETY: the class sizes are non-zero multiples of CLASS_ALIGN, a power of two.
    unsafe { Layout::from_size_align_unchecked(CLASS_SIZES[class], CLASS_ALIGN) }
}

/// The allocator; `inner` serves everything the caches do not.
pub struct RecyclingAllocator<A = System> {
    inner: A,
}

impl<A> RecyclingAllocator<A> {
    pub const fn new(inner: A) -> Self {
        Self { inner }
    }
}

impl RecyclingAllocator<System> {
    pub const fn system() -> Self {
        Self::new(System)
    }
}

// SAFETY: every block handed out comes from `inner` with the layout it is later returned to
// `inner` with (small requests always use their class's layout); a cached block is owned by
// the cache until handed out again.
unsafe impl<A: GlobalAlloc> GlobalAlloc for RecyclingAllocator<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let Some(class) = class_of(&layout) else {
            return unsafe { self.inner.alloc(layout) };
        };
        let reused = CACHE
            .try_with(|cache| {
                // SAFETY: see `recycle_on_this_thread`.
                let cache = unsafe { &mut *cache.get() };
                if cache.enabled && cache.len[class] > 0 {
                    cache.len[class] -= 1;
                    Some(cache.blocks[class][cache.len[class]])
                } else {
                    None
                }
            })
            .ok()
            .flatten();
        match reused {
            Some(block) => block,
            None => unsafe { self.inner.alloc(class_layout(class)) },
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let Some(class) = class_of(&layout) else {
            return unsafe { self.inner.dealloc(ptr, layout) };
        };
        let kept = CACHE
            .try_with(|cache| {
                // SAFETY: see `recycle_on_this_thread`.
                let cache = unsafe { &mut *cache.get() };
                if cache.enabled && cache.len[class] < CACHE_DEPTH {
                    cache.blocks[class][cache.len[class]] = ptr;
                    cache.len[class] += 1;
                    true
                } else {
                    false
                }
            })
            .unwrap_or(false);
        if !kept {
            unsafe { self.inner.dealloc(ptr, class_layout(class)) };
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller guarantees a valid layout for `new_size` with this alignment.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        let (old_class, new_class) = (class_of(&layout), class_of(&new_layout));
        if old_class.is_none() && new_class.is_none() {
            return unsafe { self.inner.realloc(ptr, layout, new_size) };
        }
        if old_class.is_some() && old_class == new_class {
            return ptr;
        }
        let new = unsafe { self.alloc(new_layout) };
        if !new.is_null() {
            let keep = layout.size().min(new_size);
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, new, keep);
                self.dealloc(ptr, layout);
            }
        }
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_request_is_served_from_the_smallest_class_that_fits() {
        assert_eq!(class_of(&Layout::from_size_align(1, 1).unwrap()), Some(0));
        assert_eq!(class_of(&Layout::from_size_align(33, 8).unwrap()), Some(1));
        assert_eq!(
            class_of(&Layout::from_size_align(512, 16).unwrap()),
            Some(4)
        );
        assert_eq!(class_of(&Layout::from_size_align(513, 8).unwrap()), None);
        assert_eq!(class_of(&Layout::from_size_align(64, 64).unwrap()), None);
    }

    #[test]
    fn a_freed_block_is_handed_out_again_on_a_recycling_thread() {
        let allocator = RecyclingAllocator::system();
        std::thread::spawn(move || {
            recycle_on_this_thread();
            let layout = Layout::from_size_align(48, 8).unwrap();
            // SAFETY: matching alloc / dealloc pairs with the same layout.
            unsafe {
                let first = allocator.alloc(layout);
                allocator.dealloc(first, layout);
                let second = allocator.alloc(layout);
                assert_eq!(first, second);
                allocator.dealloc(second, layout);
            }
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_block_grown_within_its_class_stays_in_place_and_keeps_its_bytes() {
        let allocator = RecyclingAllocator::system();
        let layout = Layout::from_size_align(40, 8).unwrap();
        // SAFETY: the block is written within its size and freed with its final layout.
        unsafe {
            let block = allocator.alloc(layout);
            block.write(7);
            let grown = allocator.realloc(block, layout, 60);
            assert_eq!(grown, block);
            let moved = allocator.realloc(grown, Layout::from_size_align(60, 8).unwrap(), 600);
            assert_eq!(moved.read(), 7);
            allocator.dealloc(moved, Layout::from_size_align(600, 8).unwrap());
        }
    }
}
