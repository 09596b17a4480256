//! The sampling fast path does not allocate once the batch has capacity: counted by a global
//! allocator, per thread (so the test harness's own threads do not interfere).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use herd_buffers::{HerConfig, IntegratedConfig, IntegratedReplay, MixProportions, ReplayBuffer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|count| count.set(count.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|count| count.set(count.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn sampling_does_not_allocate_after_warm_up() {
    let mut buffer = ReplayBuffer::new(10_000, common::OBS_DIM, 1, 1).unwrap();
    let mut integrated = IntegratedReplay::new(
        IntegratedConfig {
            reward_threshold: -2.0,
            ..IntegratedConfig::default()
        },
        common::OBS_DIM,
        1,
        1,
    )
    .unwrap();
    for id in 0..20 {
        buffer
            .store_episode(common::episode(id, 50, false))
            .unwrap();
        integrated
            .store_episode(common::episode(id, 50, false))
            .unwrap();
        integrated
            .store_demo_episode(common::episode(100 + id, 50, false))
            .unwrap();
    }
    let reward = common::EqualityReward::default();
    let her = HerConfig::future(4.0);
    let mix = MixProportions::new(0.5, 0.25, 0.25).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut batch = buffer.new_batch(1024);
    buffer
        .sample(&mut rng, 1024, &her, Some(&reward), false, &mut batch)
        .unwrap();
    batch.clear();
    integrated
        .sample_mixed(&mut rng, 1024, &mix, &her, Some(&reward), &mut batch)
        .unwrap();

    let before = allocations();
    for _ in 0..20 {
        batch.clear();
        buffer
            .sample(&mut rng, 1024, &her, Some(&reward), false, &mut batch)
            .unwrap();
        batch.clear();
        integrated
            .sample_mixed(&mut rng, 1024, &mix, &her, Some(&reward), &mut batch)
            .unwrap();
    }
    assert_eq!(allocations() - before, 0, "allocations during sampling");
    // The counter itself works.
    let probe = vec![1u8; 16];
    assert!(allocations() > before, "{probe:?}");
}
