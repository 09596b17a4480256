//! The update path allocates nothing once the learner is built (after a warm-up update).
//! A test binary of its own, because it installs a counting global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use herd_core::Batch;
use herd_learner::{BehaviourCloning, Ddpg, DdpgConfig, SupervisedCritic, Td3Options};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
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
    for variant in 0..3 {
        let mut config = DdpgConfig::reference(25, 3, 4, 50);
        config.hidden = vec![64, 64];
        config.batch_capacity = 128;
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
        let b = batch(128);
        ddpg.update(&b, true).unwrap();
        let before = allocations();
        for _ in 0..5 {
            ddpg.update(&b, true).unwrap();
        }
        ddpg.update_target();
        assert_eq!(
            allocations() - before,
            0,
            "variant {variant}: the update path allocated"
        );
    }
}
