//! A global allocator that keeps the control loop off the system allocator.
//!
//! iceoryx2 0.10 boxes one small reference-counted state per loaned sample
//! (freed when the sample is sent), so every publish makes one heap
//! allocation that no public 0.10 call avoids. A thread that calls
//! [`serve_this_thread_from_pool`] has its small allocations served from a
//! pre-allocated [`BlockPool`] instead: a lock-free free list, constant time,
//! no system call, no page fault. Everything is counted, so a test can prove
//! that the loop thread never reached the system allocator in steady state and
//! see how many pool blocks it used. The lock-free parts live in
//! [`crate::rt::block_pool`].
//!
//! Install it in a binary with
//! `#[global_allocator] static A: PoolingAllocator = PoolingAllocator;`.
//!
//! Under `--cfg loom` (the build that model-checks `block_pool`) loom's
//! atomics cannot live in statics, so this allocator passes every call to
//! the system allocator and no thread gets a pool.
pub use crate::rt::block_pool::{AllocationCounts, BlockPool, BLOCK_ALIGN, BLOCK_BYTES, MAX_POOLS};

/// The allocator. Threads without a pool go straight to the system allocator.
pub struct PoolingAllocator;

#[cfg(not(loom))]
mod pooled {
    use super::PoolingAllocator;
    use crate::rt::block_pool::{BlockPool, PoolRegistry, BLOCK_ALIGN, BLOCK_BYTES};
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;
    use std::ptr::NonNull;
    use std::sync::atomic::{AtomicBool, Ordering};

    static REGISTRY: PoolRegistry = PoolRegistry::new();
    static INSTALLED: AtomicBool = AtomicBool::new(false);

    thread_local! {
        static THREAD_POOL: Cell<Option<&'static BlockPool>> = const { Cell::new(None) };
    }

    fn this_thread_pool() -> Option<&'static BlockPool> {
        THREAD_POOL.try_with(|p| p.get()).unwrap_or(None)
    }

    unsafe impl GlobalAlloc for PoolingAllocator {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            if !INSTALLED.load(Ordering::Relaxed) {
                INSTALLED.store(true, Ordering::Relaxed);
            }
            if let Some(pool) = this_thread_pool() {
                if layout.size() <= BLOCK_BYTES && layout.align() <= BLOCK_ALIGN {
                    // SAFETY: THREAD_POOL is this thread's own pool: its only consumer.
                    if let Some(p) = unsafe { pool.take() } {
                        return p.as_ptr();
                    }
                }
                pool.count_system_alloc();
            }
            // SAFETY: forwarding the caller's layout.
            unsafe { System.alloc(layout) }
        }

        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            if let Some(pool) = REGISTRY.owner_of(ptr) {
                if let Some(p) = NonNull::new(ptr) {
                    // SAFETY: the block is in this pool's slab and its user has freed it.
                    unsafe { pool.give_back(p) };
                    return;
                }
            }
            if let Some(own) = this_thread_pool() {
                own.count_system_free();
            }
            // SAFETY: memory not from a pool came from System with this layout.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    pub fn pooling_installed() -> bool {
        // Make sure at least one allocation went through the global allocator.
        drop(std::hint::black_box(Box::new(0u8)));
        INSTALLED.load(Ordering::Relaxed)
    }

    pub fn serve_this_thread_from_pool(blocks: usize) -> Option<&'static BlockPool> {
        if !pooling_installed() {
            return None;
        }
        if let Some(existing) = THREAD_POOL.with(|p| p.get()) {
            return Some(existing);
        }
        let slot = REGISTRY.reserve().ok()?;
        let blocks = blocks.max(1);
        let layout = Layout::from_size_align(BLOCK_BYTES * blocks, BLOCK_ALIGN).ok()?;
        // SAFETY: non-zero size; the slab is leaked on purpose and lives as long as the process.
        // A failure leaves the reserved slot empty; `owner_of` skips empty slots.
        let slab = NonNull::new(unsafe { System.alloc(layout) })?;
        // SAFETY: the slab is fresh, block-aligned, `blocks` blocks long and never freed.
        let pool: &'static BlockPool =
            Box::leak(Box::new(unsafe { BlockPool::over_slab(slab, blocks) }));
        REGISTRY.fill(slot, pool);
        THREAD_POOL.with(|p| p.set(Some(pool)));
        Some(pool)
    }

    pub fn pools_reserved() -> usize {
        REGISTRY.reserved()
    }
}

#[cfg(loom)]
mod pooled {
    use super::PoolingAllocator;
    use crate::rt::block_pool::BlockPool;
    use std::alloc::{GlobalAlloc, Layout, System};

    unsafe impl GlobalAlloc for PoolingAllocator {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            // SAFETY: forwarding the caller's layout.
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: forwarding the caller's pointer and layout.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    pub fn pooling_installed() -> bool {
        false
    }

    pub fn serve_this_thread_from_pool(_blocks: usize) -> Option<&'static BlockPool> {
        None
    }

    pub fn pools_reserved() -> usize {
        0
    }
}

/// Whether [`PoolingAllocator`] is this process's global allocator.
pub fn pooling_installed() -> bool {
    pooled::pooling_installed()
}

/// Gives the calling thread a pool of `blocks` blocks (allocated now, once)
/// and returns it for reading its counts; a thread that has one gets it
/// again. `None` when the pooling allocator is not installed or all
/// [`MAX_POOLS`] pool slots of the process are taken (a slot is never freed,
/// not even when its thread ends).
pub fn serve_this_thread_from_pool(blocks: usize) -> Option<&'static BlockPool> {
    pooled::serve_this_thread_from_pool(blocks)
}

/// Pool slots taken in this process so far (at most [`MAX_POOLS`]).
pub fn pools_reserved() -> usize {
    pooled::pools_reserved()
}
