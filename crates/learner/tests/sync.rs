//! The gradient seam for data-parallel workers: `update_synced` hands every gradient buffer
//! to the `GradientSync` before Adam, and with the identity it is `update`.

mod common;

use common::random_batch;
use herd_learner::{Ddpg, DdpgConfig, GradientSync, LocalSync};

fn config() -> DdpgConfig {
    let mut c = DdpgConfig::reference(5, 2, 2, 50);
    c.hidden = vec![16, 12];
    c.batch_capacity = 32;
    c.seed = 3;
    c
}

/// Records the length of every buffer it sees and scales it, as a worker group would change
/// it.
struct Recording {
    lengths: Vec<usize>,
    scale: f32,
}

impl GradientSync for Recording {
    fn average(&mut self, gradients: &mut [f32]) {
        self.lengths.push(gradients.len());
        gradients.iter_mut().for_each(|g| *g *= self.scale);
    }
}

#[test]
fn local_sync_is_the_plain_update() {
    let c = config();
    let b = random_batch(16, 0, &c, 9);
    let mut plain = Ddpg::new(c.clone()).unwrap();
    let mut synced = Ddpg::new(c).unwrap();
    for _ in 0..3 {
        plain.update(&b, false).unwrap();
        synced.update_synced(&b, false, &mut LocalSync).unwrap();
    }
    assert_eq!(plain.export_tensors(), synced.export_tensors());
}

#[test]
fn every_gradient_goes_through_the_sync_before_adam() {
    let c = config();
    let b = random_batch(16, 0, &c, 9);
    let mut ddpg = Ddpg::new(c.clone()).unwrap();
    let (critic_len, actor_len) = (ddpg.critic().n_params(), ddpg.actor().n_params());
    let mut sync = Recording {
        lengths: Vec::new(),
        scale: 0.0,
    };
    let before = ddpg.export_tensors();
    ddpg.update_synced(&b, false, &mut sync).unwrap();
    assert_eq!(sync.lengths, vec![critic_len, actor_len]);
    // Zeroed gradients: Adam's first step moves nothing, so the weights are unchanged.
    let after = ddpg.export_tensors();
    for name in ["actor", "critic"] {
        let pick = |m: &herd_learner::TensorMap| {
            m.iter()
                .filter(|(k, _)| {
                    k.starts_with(name) && !k.contains("adam") && !k.contains("target")
                })
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect::<Vec<_>>()
        };
        assert!(!pick(&before).is_empty(), "no {name} weights exported");
        assert_eq!(pick(&before), pick(&after), "{name} weights moved");
    }
}
