//! The update path allocates nothing once the learner is built (after a warm-up update).
//! A test binary of its own, because it installs a counting global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use herd_core::Batch;
use herd_learner::{BehaviourCloning, Ddpg, DdpgConfig, SupervisedCritic, Td3Options};

struct Counting;

/// Allocations of the threads of the test's rayon pool (all of them, so that a shard that
/// runs on the other thread counts too; the test harness's own threads are not counted).
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.load(Ordering::Relaxed)
}

fn batch(rows: usize) -> Batch {
    let mut b = Batch::with_capacity(25, 3, 4, rows);
    for r in 0..rows {
        let x = r as f32 * 0.01;
        b.observations.extend((0..25).map(|i| (x + i as f32).sin()));
        b.next_observations
            .extend((0..25).map(|i| (x + i as f32).cos()));
        b.desired_goals.extend([x, -x, 0.5]);
        b.actions.extend([0.1, -0.2, 0.3, x.min(1.0)]);
        b.rewards.push(-1.0);
        b.terminated.push(0.0);
        b.is_demo.push(r % 8 == 0);
    }
    b
}

#[test]
fn updates_do_not_allocate() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .start_handler(|_| COUNTED.with(|c| c.set(true)))
        .build()
        .unwrap();
    pool.install(|| {
        for threads in [1, 2] {
            check(threads);
        }
    });
}

fn check(threads: usize) {
    // 128 rows: two shards of 64 with two threads; 600 rows: three shards capped at
    // MAX_SHARD_ROWS on one thread, four on two.
    for (variant, rows) in (0..3).flat_map(|v| [(v, 128), (v, 600)]) {
        let mut config = DdpgConfig::reference(25, 3, 4, 50);
        config.hidden = vec![64, 64];
        config.batch_capacity = rows;
        config.threads = threads;
        match variant {
            1 => config.td3 = Some(Td3Options::default()),
            2 => {
                config.behaviour_cloning = Some(BehaviourCloning {
                    lambda1: 0.001,
                    lambda2: 0.06,
                    q_filter: true,
                });
                config.supervised_critic = Some(SupervisedCritic {
                    epsilon: 0.1,
                    margin: 0.5,
                    lambda: 1.0,
                });
            }
            _ => {}
        }
        let mut ddpg = Ddpg::new(config).unwrap();
        let b = batch(rows);
        ddpg.update(&b, true).unwrap();
        // rayon's idle worker may allocate now and then on its own (its work-stealing
        // queues' memory reclamation); an allocation of the update would show in every window
        // of five updates, so the quietest of three windows must be empty.
        let quietest = (0..3)
            .map(|_| {
                let before = allocations();
                for _ in 0..5 {
                    ddpg.update(&b, true).unwrap();
                }
                ddpg.update_target();
                allocations() - before
            })
            .min()
            .unwrap();
        assert_eq!(
            quietest, 0,
            "variant {variant}, {threads} thread(s): the update path allocated"
        );
    }
}
