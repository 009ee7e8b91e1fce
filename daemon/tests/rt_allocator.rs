//! The pooling allocator's edges with the allocator installed: an exhausted
//! pool falls back to the system allocator (counted), a block freed on another
//! thread goes back to its owner's pool, large and over-aligned allocations
//! bypass the pool, and the registry refuses a pool past its limit.
//! Interleavings are checked separately with loom (`rt_allocator_loom.rs`).
//!
//! The global cases share the process's pool slots, and the last one takes
//! them all, so they run in order inside one test.
use inchworm_daemon::rt::block_pool::{PoolRegistry, RegistryFull, MAX_POOLS};
use inchworm_daemon::rt::rt_allocator::{
    pools_reserved, serve_this_thread_from_pool, PoolingAllocator, BLOCK_BYTES,
};
use std::hint::black_box;
use std::sync::{Arc, Barrier};

#[global_allocator]
static ALLOCATOR: PoolingAllocator = PoolingAllocator;

/// Runs `f` on a fresh thread (its own pool) and returns what it returns.
fn on_a_pool_thread<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> R {
    std::thread::spawn(f).join().expect("pool thread")
}

#[test]
fn the_global_allocator_at_its_edges() {
    an_exhausted_pool_falls_back_to_the_system_allocator_and_counts_it();
    large_and_over_aligned_allocations_bypass_the_pool();
    a_block_freed_on_another_thread_returns_to_its_owners_pool();
    a_thread_asking_twice_gets_its_own_pool_again();
    past_the_process_limit_a_thread_gets_no_pool();
}

fn an_exhausted_pool_falls_back_to_the_system_allocator_and_counts_it() {
    on_a_pool_thread(|| {
        let pool = serve_this_thread_from_pool(4).expect("a pool slot");
        let before = pool.counts();
        // 64 pointers: 512 bytes, more than a block, so the Vec's buffer is the system's.
        let mut held: Vec<Box<[u8; 64]>> = black_box(Vec::with_capacity(64));
        for i in 0..4 {
            held.push(Box::new([i as u8; 64]));
        }
        let after_four = pool.counts().since(&before);
        held.push(Box::new([9; 64]));
        let after_five = pool.counts().since(&before);
        drop(held);
        let at_end = pool.counts().since(&before);

        assert_eq!(after_four.pool_allocs, 4, "{after_four:?}");
        assert_eq!(after_four.system_allocs, 1, "{after_four:?}");
        assert_eq!(after_five.pool_allocs, 4, "{after_five:?}");
        assert_eq!(
            after_five.system_allocs, 2,
            "the fifth box found the pool empty"
        );
        assert_eq!(at_end.pool_frees, 4, "{at_end:?}");
        assert_eq!(at_end.system_frees, 2, "the fifth box and the Vec");
        // Everything is back: four more fit in the pool again.
        let again: Vec<Box<u64>> = (0..3).map(Box::new).collect();
        let c = pool.counts().since(&before);
        assert_eq!(c.pool_allocs, 4 + 3 + 1, "three boxes and the 24-byte Vec");
        drop(again);
    });
}

fn large_and_over_aligned_allocations_bypass_the_pool() {
    #[repr(align(128))]
    struct Wide(#[allow(dead_code)] u8);
    on_a_pool_thread(|| {
        let pool = serve_this_thread_from_pool(8).expect("a pool slot");
        let before = pool.counts();
        drop(black_box(vec![0u8; BLOCK_BYTES + 1]));
        drop(black_box(Box::new(Wide(1))));
        drop(black_box(vec![0u8; BLOCK_BYTES]));
        let c = pool.counts().since(&before);
        assert_eq!((c.system_allocs, c.system_frees), (2, 2), "{c:?}");
        assert_eq!((c.pool_allocs, c.pool_frees), (1, 1), "{c:?}");
    });
}

fn a_block_freed_on_another_thread_returns_to_its_owners_pool() {
    on_a_pool_thread(|| {
        let pool = serve_this_thread_from_pool(1).expect("a pool slot");
        let before = pool.counts();
        let b = Box::new(41u64);
        let addr = &*b as *const u64 as usize;
        assert_eq!(pool.counts().since(&before).pool_allocs, 1);
        // Freed on a thread without a pool: the block still goes back to ours.
        // (Spawning allocates too; the pool is empty, so that is the system's.)
        std::thread::spawn(move || drop(b)).join().unwrap();
        let returned = pool.counts();
        assert_eq!(returned.since(&before).pool_frees, 1, "{returned:?}");
        // The one-block pool serves again, the very same block.
        let again = black_box(Box::new(42u64));
        assert_eq!(&*again as *const u64 as usize, addr);
        let c = pool.counts().since(&returned);
        assert_eq!((c.pool_allocs, c.system_allocs), (1, 0), "{c:?}");
    });
}

fn a_thread_asking_twice_gets_its_own_pool_again() {
    on_a_pool_thread(|| {
        let first = serve_this_thread_from_pool(2).expect("a pool slot") as *const _;
        let second = serve_this_thread_from_pool(64).expect("the same pool") as *const _;
        assert_eq!(first, second);
    });
}

#[test]
fn the_registry_refuses_a_pool_past_its_limit() {
    let registry = PoolRegistry::new();
    for i in 0..MAX_POOLS {
        assert_eq!(registry.reserve().map(|s| s.index()), Ok(i));
    }
    assert_eq!(
        registry.reserve().map(|s| s.index()),
        Err(RegistryFull { max: MAX_POOLS })
    );
    assert_eq!(registry.reserved(), MAX_POOLS, "a refusal reserves nothing");
    assert!(registry.owner_of(0x1000 as *const u8).is_none());
}

/// The process-wide limit: threads past it get no pool and are served by the
/// system allocator. Every pool slot of this process ends up taken.
fn past_the_process_limit_a_thread_gets_no_pool() {
    let threads = MAX_POOLS + 4;
    let barrier = Arc::new(Barrier::new(threads));
    let handles: Vec<_> = (0..threads)
        .map(|_| {
            let barrier = barrier.clone();
            std::thread::spawn(move || {
                let got = serve_this_thread_from_pool(1).is_some();
                barrier.wait(); // hold every slot until all have asked
                got
            })
        })
        .collect();
    let served = handles
        .into_iter()
        .map(|h| h.join().unwrap())
        .filter(|&got| got)
        .count();
    assert!(served <= MAX_POOLS, "{served} pools for {MAX_POOLS} slots");
    assert!(served < threads, "some thread was refused");
    assert_eq!(pools_reserved(), MAX_POOLS);
    assert!(on_a_pool_thread(|| serve_this_thread_from_pool(1).is_none()));
}
