//! A global allocator that keeps the control loop off the system allocator.
//!
//! iceoryx2 0.10 boxes one small reference-counted state per loaned sample
//! (freed when the sample is sent), so every publish makes one heap
//! allocation that no public 0.10 call avoids. A thread that calls
//! [`serve_this_thread_from_pool`] has its small allocations served from a
//! pre-allocated block pool instead: a lock-free free list, constant time, no
//! system call, no page fault. Everything is counted, so a test can prove that
//! the loop thread never reached the system allocator in steady state and see
//! how many pool blocks it used.
//!
//! Install it in a binary with
//! `#[global_allocator] static A: PoolingAllocator = PoolingAllocator;`.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr::null_mut;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// Size and alignment of one pool block.
pub const BLOCK_BYTES: usize = 256;
const BLOCK_ALIGN: usize = 64;
/// Most threads that may have a pool at once.
const MAX_POOLS: usize = 16;

/// Counts of one pool-served thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct AllocationCounts {
    /// Allocations that went to the system allocator (too large, or the pool was empty).
    pub system_allocs: u64,
    /// Frees of system memory made on this thread.
    pub system_frees: u64,
    /// Blocks handed out by the pool.
    pub pool_allocs: u64,
    /// Blocks returned to the pool (from any thread).
    pub pool_frees: u64,
}

impl AllocationCounts {
    /// Counts since `earlier`.
    pub fn since(&self, earlier: &AllocationCounts) -> AllocationCounts {
        AllocationCounts {
            system_allocs: self.system_allocs - earlier.system_allocs,
            system_frees: self.system_frees - earlier.system_frees,
            pool_allocs: self.pool_allocs - earlier.pool_allocs,
            pool_frees: self.pool_frees - earlier.pool_frees,
        }
    }
}

struct FreeBlock {
    next: *mut FreeBlock,
}

/// One thread's block pool. Only its owner takes blocks; any thread may return one.
pub struct Pool {
    start: usize,
    end: usize,
    free: AtomicPtr<FreeBlock>,
    system_allocs: AtomicU64,
    system_frees: AtomicU64,
    pool_allocs: AtomicU64,
    pool_frees: AtomicU64,
}

impl Pool {
    fn contains(&self, p: *mut u8) -> bool {
        (self.start..self.end).contains(&(p as usize))
    }

    /// Single consumer: only the owning thread pops, so there is no ABA.
    fn pop(&self) -> *mut u8 {
        let mut head = self.free.load(Ordering::Acquire);
        while !head.is_null() {
            // SAFETY: blocks on the free list are ours and hold a FreeBlock.
            let next = unsafe { (*head).next };
            match self
                .free
                .compare_exchange_weak(head, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return head as *mut u8,
                Err(h) => head = h,
            }
        }
        null_mut()
    }

    fn push(&self, p: *mut u8) {
        let block = p as *mut FreeBlock;
        let mut head = self.free.load(Ordering::Acquire);
        loop {
            // SAFETY: the block came from this pool and is no longer used by its owner.
            unsafe { (*block).next = head };
            match self
                .free
                .compare_exchange_weak(head, block, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return,
                Err(h) => head = h,
            }
        }
    }

    pub fn counts(&self) -> AllocationCounts {
        AllocationCounts {
            system_allocs: self.system_allocs.load(Ordering::Relaxed),
            system_frees: self.system_frees.load(Ordering::Relaxed),
            pool_allocs: self.pool_allocs.load(Ordering::Relaxed),
            pool_frees: self.pool_frees.load(Ordering::Relaxed),
        }
    }
}

static POOLS: [AtomicPtr<Pool>; MAX_POOLS] = [const { AtomicPtr::new(null_mut()) }; MAX_POOLS];
static POOL_COUNT: AtomicUsize = AtomicUsize::new(0);
static INSTALLED: AtomicBool = AtomicBool::new(false);

thread_local! {
    static THREAD_POOL: Cell<*const Pool> = const { Cell::new(std::ptr::null()) };
}

/// The allocator. Threads without a pool go straight to the system allocator.
pub struct PoolingAllocator;

unsafe impl GlobalAlloc for PoolingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !INSTALLED.load(Ordering::Relaxed) {
            INSTALLED.store(true, Ordering::Relaxed);
        }
        let pool = THREAD_POOL
            .try_with(|p| p.get())
            .unwrap_or(std::ptr::null());
        if !pool.is_null() {
            // SAFETY: pools are leaked, so the pointer stays valid.
            let pool = unsafe { &*pool };
            if layout.size() <= BLOCK_BYTES && layout.align() <= BLOCK_ALIGN {
                let p = pool.pop();
                if !p.is_null() {
                    pool.pool_allocs.fetch_add(1, Ordering::Relaxed);
                    return p;
                }
            }
            pool.system_allocs.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarding the caller's layout.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let count = POOL_COUNT.load(Ordering::Acquire);
        for slot in POOLS.iter().take(count) {
            let pool = slot.load(Ordering::Acquire);
            // SAFETY: registered pools are leaked and never move.
            if !pool.is_null() && unsafe { (*pool).contains(ptr) } {
                let pool = unsafe { &*pool };
                pool.push(ptr);
                pool.pool_frees.fetch_add(1, Ordering::Relaxed);
                return;
            }
        }
        let own = THREAD_POOL
            .try_with(|p| p.get())
            .unwrap_or(std::ptr::null());
        if !own.is_null() {
            // SAFETY: as above.
            unsafe { (*own).system_frees.fetch_add(1, Ordering::Relaxed) };
        }
        // SAFETY: memory not from a pool came from System with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Whether [`PoolingAllocator`] is this process's global allocator.
pub fn pooling_installed() -> bool {
    // Make sure at least one allocation went through the global allocator.
    drop(std::hint::black_box(Box::new(0u8)));
    INSTALLED.load(Ordering::Relaxed)
}

/// Gives the calling thread a pool of `blocks` blocks (allocated now, once)
/// and returns it for reading its counts. `None` when the pooling allocator is
/// not installed or every pool slot is taken.
pub fn serve_this_thread_from_pool(blocks: usize) -> Option<&'static Pool> {
    if !pooling_installed() {
        return None;
    }
    let existing = THREAD_POOL.with(|p| p.get());
    if !existing.is_null() {
        // SAFETY: pools are leaked.
        return Some(unsafe { &*existing });
    }
    let index = POOL_COUNT.fetch_add(1, Ordering::AcqRel);
    if index >= MAX_POOLS {
        POOL_COUNT.fetch_sub(1, Ordering::AcqRel);
        return None;
    }
    let layout = Layout::from_size_align(BLOCK_BYTES * blocks.max(1), BLOCK_ALIGN).ok()?;
    // SAFETY: non-zero size; the slab is leaked on purpose and lives as long as the process.
    let slab = unsafe { System.alloc(layout) };
    if slab.is_null() {
        return None; // the reserved slot stays empty; dealloc skips empty slots
    }
    let pool = Box::leak(Box::new(Pool {
        start: slab as usize,
        end: slab as usize + layout.size(),
        free: AtomicPtr::new(null_mut()),
        system_allocs: AtomicU64::new(0),
        system_frees: AtomicU64::new(0),
        pool_allocs: AtomicU64::new(0),
        pool_frees: AtomicU64::new(0),
    }));
    for i in 0..blocks.max(1) {
        // SAFETY: inside the slab, block-aligned.
        pool.push(unsafe { slab.add(i * BLOCK_BYTES) });
    }
    POOLS[index].store(pool, Ordering::Release);
    THREAD_POOL.with(|p| p.set(pool));
    Some(pool)
}
