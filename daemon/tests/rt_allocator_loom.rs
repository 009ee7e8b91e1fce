//! Every interleaving of the block pool and the pool registry, checked with
//! loom. Runs only in the loom build:
//! `RUSTFLAGS="--cfg loom" cargo test -p inchworm-daemon --test rt_allocator_loom --release`.
//! Loom also checks the free list's memory ordering: a block's link is a
//! `loom::cell::UnsafeCell`, so a read not ordered after its write fails the test.
#![cfg(loom)]
use inchworm_daemon::rt::block_pool::{
    BlockPool, PoolRegistry, BLOCK_ALIGN, BLOCK_BYTES, MAX_POOLS,
};
use loom::sync::Arc;
use loom::thread;
use std::alloc::Layout;
use std::collections::BTreeSet;
use std::ptr::NonNull;

/// Raw block addresses cross threads as integers (pointers are not `Send`).
type Addr = usize;

fn leaked_pool(blocks: usize) -> &'static BlockPool {
    let layout = Layout::from_size_align(blocks * BLOCK_BYTES, BLOCK_ALIGN).unwrap();
    // SAFETY: non-zero size; leaked so that it outlives the pool.
    let slab = NonNull::new(unsafe { std::alloc::alloc(layout) }).expect("slab");
    // SAFETY: fresh, aligned, `blocks` blocks long, never freed.
    Box::leak(Box::new(unsafe { BlockPool::over_slab(slab, blocks) }))
}

fn take(pool: &BlockPool) -> Option<Addr> {
    // SAFETY: each test takes on one thread only (the owner).
    unsafe { pool.take() }.map(|p| p.as_ptr() as Addr)
}

fn give_back(pool: &BlockPool, a: Addr) {
    // SAFETY: `a` was taken from `pool` and is handed back once.
    unsafe { pool.give_back(NonNull::new(a as *mut u8).unwrap()) }
}

/// Takes every free block, checking none is handed out twice.
fn drain(pool: &BlockPool, seen: &mut BTreeSet<Addr>) {
    while let Some(a) = take(pool) {
        assert!(pool.contains(a as *const u8));
        assert!(seen.insert(a), "block {a:#x} handed out twice");
    }
}

/// Checks `f` under every interleaving loom explores (at most 3 preemptions
/// per execution) and prints how many executions that was.
fn model(f: impl Fn() + Sync + Send + 'static) {
    let executions = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counter = executions.clone();
    let mut builder = loom::model::Builder::new();
    builder.preemption_bound = Some(3);
    builder.check(move || {
        counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        f()
    });
    eprintln!(
        "loom: {} executions",
        executions.load(std::sync::atomic::Ordering::Relaxed)
    );
}

#[test]
fn the_owner_takes_while_another_thread_gives_a_block_back() {
    model(|| {
        let pool = leaked_pool(2);
        let a = take(&pool).unwrap();
        let b = take(&pool).unwrap();
        assert_eq!(take(&pool), None, "a pool of 2 is exhausted after 2");
        let foreign = thread::spawn(move || give_back(pool, a));
        // The owner frees its own block and takes one while `a` comes back.
        give_back(pool, b);
        let got = take(&pool).unwrap();
        assert!(got == a || got == b);
        foreign.join().unwrap();
        let mut seen = BTreeSet::from([got]);
        drain(pool, &mut seen);
        assert_eq!(seen, BTreeSet::from([a, b]), "no block lost, none twice");
        let c = pool.counts();
        assert_eq!((c.pool_allocs, c.pool_frees), (2 + 1 + 1, 2));
    });
}

#[test]
fn two_threads_give_back_while_the_owner_takes() {
    model(|| {
        let pool = leaked_pool(3);
        let blocks: Vec<Addr> = (0..3).map(|_| take(&pool).unwrap()).collect();
        let (x, y, z) = (blocks[0], blocks[1], blocks[2]);
        let t1 = thread::spawn(move || give_back(pool, x));
        let t2 = thread::spawn(move || give_back(pool, y));
        // The owner may find 0, 1 or 2 blocks back; each at most once.
        let mut seen = BTreeSet::new();
        if let Some(got) = take(&pool) {
            assert!(got == x || got == y, "only given-back blocks are free");
            seen.insert(got);
        }
        t1.join().unwrap();
        t2.join().unwrap();
        drain(pool, &mut seen);
        assert_eq!(seen, BTreeSet::from([x, y]));
        give_back(pool, z);
    });
}

#[test]
fn a_block_freed_on_a_thread_is_found_in_a_pool_registered_on_another() {
    model(|| {
        let registry: &'static PoolRegistry = Box::leak(Box::new(PoolRegistry::new()));
        let owner = thread::spawn(move || {
            let pool = leaked_pool(1);
            let slot = registry.reserve().unwrap();
            registry.fill(slot, pool);
            take(pool).unwrap()
        });
        // Concurrently: a lookup of an unrelated address never finds a pool.
        let stranger = 0x10usize;
        assert!(registry.owner_of(stranger as *const u8).is_none());
        let block = owner.join().unwrap();
        let pool = registry
            .owner_of(block as *const u8)
            .expect("registered before join");
        give_back(pool, block);
        assert_eq!(pool.counts().pool_frees, 1);
    });
}

#[test]
fn two_threads_race_for_the_last_pool_slot_and_one_wins() {
    model(|| {
        let registry = Arc::new(PoolRegistry::new());
        for _ in 0..MAX_POOLS - 1 {
            registry.reserve().unwrap();
        }
        let other = {
            let registry = registry.clone();
            thread::spawn(move || registry.reserve().ok().map(|s| s.index()))
        };
        let mine = registry.reserve().ok().map(|s| s.index());
        let theirs = other.join().unwrap();
        assert!(
            mine.is_some() != theirs.is_some(),
            "exactly one wins: {mine:?} {theirs:?}"
        );
        assert_eq!(mine.or(theirs), Some(MAX_POOLS - 1));
        assert_eq!(registry.reserved(), MAX_POOLS);
        assert!(registry.reserve().is_err());
        assert_eq!(registry.reserved(), MAX_POOLS);
    });
}
