//! The scripted demonstrator's revision (`herd_demos::demonstrator_revision`, recorded in demo
//! files as `generator.revision`) is raised whenever what the script does changes: each task's
//! demos are pinned here by a fingerprint (the SHA-256 of the actions' bits of three episodes
//! from seed 0), next to the revision they were made at. A change of the script (or of the
//! simulation under it) changes the fingerprint and fails this test until the revision of the
//! tasks it touches is raised, the new fingerprint is written here and docs/demo-format.md's
//! revision log says what changed; runs that name `[demos.generator]` then refuse the demo
//! files made before it.

use herd_demos::{DemoOptions, demonstrator_revision, generate};
use herd_record::sha256_hex;
use herd_sim::Task;

#[path = "../examples/common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::config;

/// (label, task, blocks, revision, fingerprint) — the fingerprint of `fingerprint(task,
/// blocks)` at that revision.
const PINNED: [(&str, Task, usize, u32, &str); 6] = [
    (
        "reach",
        Task::Reach,
        0,
        1,
        "b793562fc6f822eae7abfaf86ed5da3b1ca2a4fa96dfce5a363ff2cd62294ff6",
    ),
    (
        "push",
        Task::Push,
        0,
        1,
        "87c761396fe77afbb480e2cef1313951408250fe0df05cbf7d95dd028676c848",
    ),
    (
        "slide",
        Task::Slide,
        0,
        1,
        "2ae52413bb20957568282fafed168be8f0c4cff064c61519cf1282370d154737",
    ),
    (
        "pick_place",
        Task::PickPlace,
        0,
        1,
        "9fb4b66007e7d96f639cdfec14b4e43b80157c973dfd79d7fea5b672c47a8b34",
    ),
    (
        "stack2",
        Task::Stack,
        2,
        1,
        "fa985ead73dfa310aa370560b0544477be75136d17eacca1dcaf68aa1ae15b71",
    ),
    (
        "stack3",
        Task::Stack,
        3,
        1,
        "833546dfa73f49a95b7bbe5a2261e5f0fafd7ca85792365cfcae6065259de2d1",
    ),
];

fn fingerprint(task: Task, blocks: usize) -> String {
    let mut arm = config(task);
    if blocks > 0 {
        arm.n_blocks = blocks;
    }
    let options = DemoOptions {
        record_scene: false,
        ..Default::default()
    };
    let generated = generate(&arm, 3, 0, &options, 1, None).unwrap();
    let bytes: Vec<u8> = generated
        .episodes
        .iter()
        .flat_map(|e| e.actions.iter().flat_map(|a| a.to_le_bytes()))
        .collect();
    sha256_hex(&bytes)
}

#[test]
fn every_tasks_demos_are_pinned_at_the_current_revision() {
    let mut stale = Vec::new();
    for (label, task, blocks, revision, pinned) in PINNED {
        let found = fingerprint(task, blocks);
        let ours = demonstrator_revision(task);
        if found != pinned || revision != ours {
            stale.push(format!(
                "{label}: fingerprint {found} at revision {ours}, pinned {pinned:?} at revision \
                 {revision}"
            ));
        }
    }
    assert!(
        stale.is_empty(),
        "the scripted demonstrator's demos changed: raise demonstrator_revision (crates/demos/\
         src/revision.rs) for the tasks whose fingerprint moved, log the change in \
         docs/demo-format.md and pin the new fingerprints and revisions here:\n{}",
        stale.join("\n")
    );
}
