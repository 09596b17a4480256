//! The `.npz` reader and its restricted unpickler on hostile input: a zip bomb, trailing
//! bytes, and property tests that mutate valid files (numpy's own, from `tests/data/`).
//!
//! Every mutated input must give either episodes that validate or an error naming the file;
//! never a panic. The default suite runs a few thousand cases in seconds; `HERD_LONG=1`
//! runs fifty times as many. A counting allocator measures the peak memory of a read against
//! the archive's size (`the_peak_memory_of_a_read_is_a_small_multiple_of_the_archive`).

#[path = "common/peak_alloc.rs"]
mod peak_alloc;

#[global_allocator]
static ALLOC: peak_alloc::Counting = peak_alloc::Counting;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use herd_record::pickle::unpickle;
use herd_record::{INFLATION_SLACK, MAX_INFLATION, RecordError, import_npz_bytes};
use npyz::zip::write::FileOptions;
use npyz::zip::{CompressionMethod, ZipArchive, ZipWriter};
use proptest::prelude::*;

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

/// The entries of an archive, in order.
fn entries(archive: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut zip = ZipArchive::new(std::io::Cursor::new(archive)).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut entry = zip.by_index(i).unwrap();
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).unwrap();
            (entry.name().to_string(), bytes)
        })
        .collect()
}

fn archive(entries: &[(String, Vec<u8>)], method: CompressionMethod) -> Vec<u8> {
    let mut zip = ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = FileOptions::default().compression_method(method);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

fn long() -> bool {
    std::env::var("HERD_LONG").is_ok_and(|v| v == "1")
}

fn cases(default: u32) -> u32 {
    if long() { default * 50 } else { default }
}

const NAME: &str = "fuzzed.npz";

/// The property every input must satisfy: episodes that validate, or an error naming the file.
fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
    match import_npz_bytes(Path::new(NAME), bytes) {
        Ok(episodes) => {
            for episode in &episodes {
                prop_assert!(episode.validate().is_ok());
            }
        }
        Err(err) => {
            let message = err.to_string();
            prop_assert!(
                message.contains(NAME),
                "error without the file name: {message}"
            );
        }
    }
    Ok(())
}

#[test]
fn a_zip_bomb_is_refused_after_a_bounded_read() {
    // 64 MiB of zeros deflate to about 64 KiB: far beyond 32 times the archive.
    let mut entries = entries(&fixture("reference_pick_place.npz"));
    let zeros = vec![0u8; 64 << 20];
    let mut bomb = b"\x93NUMPY\x01\x00".to_vec();
    let header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({},), }}",
        zeros.len() / 8
    );
    let header = format!("{header:<117}\n");
    bomb.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bomb.extend_from_slice(header.as_bytes());
    bomb.extend_from_slice(&zeros);
    entries.retain(|(name, _)| name != "acs.npy");
    entries.insert(0, ("acs.npy".into(), bomb));
    let bytes = archive(&entries, CompressionMethod::Deflated);
    let limit = bytes.len() as u64 * MAX_INFLATION + INFLATION_SLACK;
    assert!(
        limit < zeros.len() as u64 / 4,
        "the test's archive is too large to be a bomb"
    );
    let err = import_npz_bytes(Path::new("bomb.npz"), &bytes).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("bomb.npz")
            && message.contains("`acs`")
            && message.contains("inflates to more than"),
        "{message}"
    );
}

#[test]
fn trailing_bytes_after_an_array_are_refused() {
    for (name, key) in [
        ("stacked_f64.npz", "acs"),
        ("reference_pick_place.npz", "obs"),
    ] {
        let mut entries = entries(&fixture(name));
        let entry = entries
            .iter_mut()
            .find(|(n, _)| n == &format!("{key}.npy"))
            .unwrap();
        entry.1.extend_from_slice(&[0u8; 8]);
        let bytes = archive(&entries, CompressionMethod::Stored);
        let err = import_npz_bytes(Path::new(name), &bytes).unwrap_err();
        let message = err.to_string();
        assert!(
            matches!(err, RecordError::NpzArray { key: ref k, .. } if k == key)
                && message.contains("trailing"),
            "{name}: {message}"
        );
    }
}

#[test]
fn a_shape_larger_than_the_data_allocates_nothing() {
    // A header claiming 2^40 float64 values over 8 bytes of data.
    let mut entries = entries(&fixture("stacked_f64.npz"));
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let header = format!(
        "{:<117}\n",
        "{'descr': '<f8', 'fortran_order': False, 'shape': (1099511627776,), }"
    );
    npy.extend_from_slice(&(header.len() as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend_from_slice(&[0u8; 8]);
    entries.retain(|(n, _)| n != "acs.npy");
    entries.insert(0, ("acs.npy".into(), npy));
    let err = import_npz_bytes(
        Path::new("huge.npz"),
        &archive(&entries, CompressionMethod::Stored),
    )
    .unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
}

/// The most a read of an archive may hold, as a multiple of the decompressed bytes it may
/// read (at most [`MAX_INFLATION`] times the archive, plus [`INFLATION_SLACK`]): those
/// bytes, the decoded arrays and the episodes built from them.
const PEAK_LIMIT: f64 = 4.0 * MAX_INFLATION as f64;

#[test]
fn the_peak_memory_of_a_read_is_a_small_multiple_of_the_archive() {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let fixtures: Vec<Vec<u8>> = [
        "reference_pick_place.npz",
        "reference_pickled.npz",
        "stacked_f64.npz",
    ]
    .iter()
    .map(|name| fixture(name))
    .collect();
    let cases = cases(1000);
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[5; 32]),
    );
    let worst = std::cell::Cell::new(0.0f64);
    let worst_bytes = std::cell::Cell::new(0usize);
    let start = std::time::Instant::now();
    runner
        .run(
            &(0usize..3, any::<usize>(), mutation(), any::<bool>()),
            |(f, entry_index, m, rezip)| {
                // Either a mutated entry re-zipped (past the CRC) or mutated archive bytes.
                let bytes = if rezip {
                    let mut entries = entries(&fixtures[f]);
                    let i = entry_index % entries.len();
                    let m = aimed(&m, entries[i].1.len());
                    entries[i].1 = apply(&entries[i].1, &m);
                    archive(&entries, CompressionMethod::Deflated)
                } else {
                    apply(&fixtures[f], &m)
                };
                let (result, peak) =
                    peak_alloc::peak_during(|| import_npz_bytes(Path::new(NAME), &bytes));
                let ratio = peak as f64 / bytes.len().max(1) as f64;
                worst.set(worst.get().max(ratio));
                worst_bytes.set(worst_bytes.get().max(peak));
                let bound = PEAK_LIMIT
                    * (bytes.len() as f64 + INFLATION_SLACK as f64 / MAX_INFLATION as f64);
                prop_assert!(
                    peak as f64 <= bound,
                    "held {peak} bytes for an archive of {}",
                    bytes.len()
                );
                if let Err(e) = result {
                    prop_assert!(e.to_string().contains(NAME), "{}", e);
                }
                Ok(())
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "fuzz npz memory: {cases} cases in {:.1} s, archives {}..{} bytes, peak held by one read {:.1} x the archive size ({} bytes at most)",
        start.elapsed().as_secs_f64(),
        fixtures.iter().map(Vec::len).min().unwrap(),
        fixtures.iter().map(Vec::len).max().unwrap(),
        worst.get(),
        worst_bytes.get()
    );
}

/// A mutation: overwrite bytes at positions (taken modulo the length), then maybe cut.
#[derive(Debug, Clone)]
struct Mutation {
    writes: Vec<(usize, u8)>,
    cut: Option<usize>,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (
        prop::collection::vec((any::<usize>(), any::<u8>()), 1..6),
        prop::option::weighted(0.1, any::<usize>()),
    )
        .prop_map(|(writes, cut)| Mutation { writes, cut })
}

fn apply(bytes: &[u8], m: &Mutation) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if out.is_empty() {
        return out;
    }
    for &(pos, byte) in &m.writes {
        let len = out.len();
        out[pos % len] = byte;
    }
    if let Some(cut) = m.cut {
        out.truncate(cut % (out.len() + 1));
    }
    out
}

/// Where the interesting bytes of a `.npy` entry are: its header and, for a pickle, the
/// opcodes of the first objects; mutations are aimed there half of the time.
fn aimed(m: &Mutation, len: usize) -> Mutation {
    let window = len.min(600);
    Mutation {
        writes: m
            .writes
            .iter()
            .map(|&(p, b)| (p % window.max(1), b))
            .collect(),
        cut: m.cut,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(1500), failure_persistence: None, ..ProptestConfig::default() })]

    /// Mutations of one `.npy` entry, re-zipped so that the zip CRC does not catch them.
    #[test]
    fn mutated_entries_never_panic(fixture_index in 0usize..3, entry_index in any::<usize>(), m in mutation(), aim in any::<bool>()) {
        let name = ["reference_pick_place.npz", "reference_pickled.npz", "stacked_f64.npz"][fixture_index];
        let mut entries = entries(&fixture(name));
        let i = entry_index % entries.len();
        let m = if aim { aimed(&m, entries[i].1.len()) } else { m };
        entries[i].1 = apply(&entries[i].1, &m);
        check(&archive(&entries, CompressionMethod::Stored))?;
    }

    /// Mutations of the archive bytes themselves (zip headers, directory, compressed data).
    #[test]
    fn mutated_archives_never_panic(fixture_index in 0usize..2, m in mutation()) {
        let name = ["reference_pickled.npz", "stacked_f64.npz"][fixture_index];
        check(&apply(&fixture(name), &m))?;
    }

    /// Mutations of the pickles numpy wrote, straight into the unpickler.
    #[test]
    fn mutated_pickles_never_panic(key in 1usize..3, protocol2 in any::<bool>(), m in mutation()) {
        let name = if protocol2 { "reference_pick_place_protocol2.npz" } else { "reference_pick_place.npz" };
        let entries = entries(&fixture(name));
        let (_, npy) = &entries[key % entries.len()];
        let start = npy.iter().position(|&b| b == b'\n').map_or(0, |p| p + 1);
        let pickle = &npy[start..];
        let m = aimed(&m, pickle.len());
        let _ = unpickle(&apply(pickle, &m));
    }
}
