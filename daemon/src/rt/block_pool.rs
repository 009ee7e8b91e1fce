//! The lock-free parts of the pooling allocator ([`crate::rt::rt_allocator`]):
//! one thread's pool of fixed-size blocks, and the registry that finds the
//! pool a freed block belongs to.
//!
//! A [`BlockPool`] is a free list threaded through the blocks themselves
//! (a Treiber stack). Only the pool's owner takes blocks (single consumer, so
//! a popped head cannot come back between the load and the exchange: no ABA);
//! any thread may give one back. A [`PoolRegistry`] is a fixed array of pool
//! slots, filled once each and never emptied.
//!
//! The atomics and the cell that holds a free block's link come from
//! [`sync`], which is `loom`'s under `--cfg loom`, so
//! `daemon/tests/rt_allocator_loom.rs` checks every interleaving of these very
//! types (see the README for the command).
use std::ptr::{null_mut, NonNull};

/// Atomics and the link cell: `std`'s, or `loom`'s under `--cfg loom`.
pub mod sync {
    #[cfg(loom)]
    pub use loom::cell::UnsafeCell as LinkCell;
    #[cfg(loom)]
    pub use loom::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering};
    #[cfg(not(loom))]
    pub use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering};

    /// A cell with `loom::cell::UnsafeCell`'s interface, over `std`'s.
    #[cfg(not(loom))]
    #[derive(Debug)]
    pub struct LinkCell<T>(std::cell::UnsafeCell<T>);

    #[cfg(not(loom))]
    impl<T> LinkCell<T> {
        pub const fn new(value: T) -> LinkCell<T> {
            LinkCell(std::cell::UnsafeCell::new(value))
        }
        pub fn with<R>(&self, f: impl FnOnce(*const T) -> R) -> R {
            f(self.0.get())
        }
        pub fn with_mut<R>(&self, f: impl FnOnce(*mut T) -> R) -> R {
            f(self.0.get())
        }
    }
}

use sync::{AtomicPtr, AtomicU64, AtomicUsize, LinkCell, Ordering};

/// Size and alignment of one pool block.
pub const BLOCK_BYTES: usize = 4096;
/// Alignment of every block (and the largest alignment a block can serve).
pub const BLOCK_ALIGN: usize = 64;
/// Most pools a [`PoolRegistry`] holds (and so most threads served from a pool at once).
pub const MAX_POOLS: usize = 16;

/// A block on the free list: its first bytes hold the link to the next one.
struct FreeBlock {
    next: LinkCell<*mut FreeBlock>,
}

const _: () = assert!(std::mem::size_of::<FreeBlock>() <= BLOCK_BYTES);
const _: () = assert!(std::mem::align_of::<FreeBlock>() <= BLOCK_ALIGN);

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

/// One thread's block pool over a slab it does not own the memory of.
pub struct BlockPool {
    start: usize,
    end: usize,
    free: AtomicPtr<FreeBlock>,
    system_allocs: AtomicU64,
    system_frees: AtomicU64,
    pool_allocs: AtomicU64,
    pool_frees: AtomicU64,
}

impl BlockPool {
    /// A pool whose free list holds every block of `slab`.
    ///
    /// # Safety
    /// `slab` is valid for reads and writes of `blocks * BLOCK_BYTES` bytes,
    /// aligned to [`BLOCK_ALIGN`], used by nothing else, and outlives the pool.
    pub unsafe fn over_slab(slab: NonNull<u8>, blocks: usize) -> BlockPool {
        let start = slab.as_ptr() as usize;
        let pool = BlockPool {
            start,
            end: start + blocks * BLOCK_BYTES,
            free: AtomicPtr::new(null_mut()),
            system_allocs: AtomicU64::new(0),
            system_frees: AtomicU64::new(0),
            pool_allocs: AtomicU64::new(0),
            pool_frees: AtomicU64::new(0),
        };
        for i in 0..blocks {
            // SAFETY: block i lies inside the slab the caller vouched for, block-aligned.
            unsafe { pool.push(slab.as_ptr().add(i * BLOCK_BYTES)) };
        }
        pool
    }

    /// Whether `p` points into this pool's slab.
    pub fn contains(&self, p: *const u8) -> bool {
        (self.start..self.end).contains(&(p as usize))
    }

    /// Blocks in the slab.
    pub fn capacity(&self) -> usize {
        (self.end - self.start) / BLOCK_BYTES
    }

    /// Takes a free block, or `None` when every block is in use.
    ///
    /// # Safety
    /// Only one thread (the pool's owner) ever calls `take` on a pool: the
    /// free list is safe against ABA only with a single consumer.
    pub unsafe fn take(&self) -> Option<NonNull<u8>> {
        let mut head = self.free.load(Ordering::Acquire);
        while !head.is_null() {
            // SAFETY: `head` is on the free list, and only this (single) consumer
            // removes blocks from it, so it stays a valid FreeBlock until our exchange.
            let next = unsafe { (*head).next.with(|p| *p) };
            match self
                .free
                .compare_exchange_weak(head, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => {
                    self.pool_allocs.fetch_add(1, Ordering::Relaxed);
                    return NonNull::new(head as *mut u8);
                }
                Err(h) => head = h,
            }
        }
        None
    }

    /// Returns a block to the free list; any thread may.
    ///
    /// # Safety
    /// `p` came from [`take`](Self::take) on this pool and nothing uses it any more.
    pub unsafe fn give_back(&self, p: NonNull<u8>) {
        // SAFETY: forwarded from the caller.
        unsafe { self.push(p.as_ptr()) };
        self.pool_frees.fetch_add(1, Ordering::Relaxed);
    }

    /// # Safety
    /// `p` is a block of this pool that is not on the free list and not in use.
    unsafe fn push(&self, p: *mut u8) {
        let block = p as *mut FreeBlock;
        let mut head = self.free.load(Ordering::Relaxed);
        // SAFETY: the block is ours to write (caller's contract) and large enough.
        unsafe {
            block.write(FreeBlock {
                next: LinkCell::new(head),
            })
        };
        loop {
            // Release publishes the link written above to the consumer's Acquire load.
            match self
                .free
                .compare_exchange_weak(head, block, Ordering::AcqRel, Ordering::Relaxed)
            {
                Ok(_) => return,
                Err(h) => {
                    head = h;
                    // SAFETY: still ours: the exchange failed, so nobody can see it.
                    unsafe { (*block).next.with_mut(|p| *p = h) };
                }
            }
        }
    }

    /// Counts one allocation served by the system allocator on the owner's thread.
    pub fn count_system_alloc(&self) {
        self.system_allocs.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts one free of system memory on the owner's thread.
    pub fn count_system_free(&self) {
        self.system_frees.fetch_add(1, Ordering::Relaxed);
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

/// Every slot of a [`PoolRegistry`] is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("all {max} pool slots are taken")]
pub struct RegistryFull {
    pub max: usize,
}

/// A reserved, not yet filled slot of a [`PoolRegistry`].
#[derive(Debug, PartialEq, Eq)]
pub struct Slot(usize);

impl Slot {
    pub fn index(&self) -> usize {
        self.0
    }
}

/// The pools of a process, so that a block freed on any thread finds its pool.
pub struct PoolRegistry {
    slots: [AtomicPtr<BlockPool>; MAX_POOLS],
    reserved: AtomicUsize,
}

impl PoolRegistry {
    /// An empty registry (a `const fn` outside loom, for a `static`).
    #[cfg(not(loom))]
    pub const fn new() -> PoolRegistry {
        PoolRegistry {
            slots: [const { AtomicPtr::new(null_mut()) }; MAX_POOLS],
            reserved: AtomicUsize::new(0),
        }
    }

    /// An empty registry (loom's atomics have no `const` constructor).
    #[cfg(loom)]
    pub fn new() -> PoolRegistry {
        PoolRegistry {
            slots: std::array::from_fn(|_| AtomicPtr::new(null_mut())),
            reserved: AtomicUsize::new(0),
        }
    }

    /// Reserves a slot for a pool about to be made. A reserved slot stays
    /// reserved for the life of the registry, filled or not.
    pub fn reserve(&self) -> Result<Slot, RegistryFull> {
        let index = self.reserved.fetch_add(1, Ordering::AcqRel);
        if index >= MAX_POOLS {
            self.reserved.fetch_sub(1, Ordering::AcqRel);
            return Err(RegistryFull { max: MAX_POOLS });
        }
        Ok(Slot(index))
    }

    /// Fills a reserved slot; from now on [`owner_of`](Self::owner_of) finds `pool`.
    pub fn fill(&self, slot: Slot, pool: &'static BlockPool) {
        self.slots[slot.0].store(
            pool as *const BlockPool as *mut BlockPool,
            Ordering::Release,
        );
    }

    /// Slots reserved so far (at most [`MAX_POOLS`]).
    pub fn reserved(&self) -> usize {
        self.reserved.load(Ordering::Acquire).min(MAX_POOLS)
    }

    /// The pool whose slab holds `p`, if any.
    pub fn owner_of(&self, p: *const u8) -> Option<&'static BlockPool> {
        for slot in self.slots.iter().take(self.reserved()) {
            let pool = slot.load(Ordering::Acquire);
            // SAFETY: a filled slot holds a `&'static BlockPool` (see `fill`).
            if let Some(pool) = unsafe { pool.as_ref() } {
                if pool.contains(p) {
                    return Some(pool);
                }
            }
        }
        None
    }
}

#[cfg(not(loom))]
impl Default for PoolRegistry {
    fn default() -> Self {
        PoolRegistry::new()
    }
}
