//! Prints the HER sampling throughput of `herd_buffers::bench::run_default`:
//! `cargo run --release -p herd-buffers --example bench_sampling`.

fn main() -> Result<(), herd_buffers::BufferError> {
    for result in herd_buffers::bench::run_default()? {
        println!(
            "rows {:5}  buffer {:8} transitions  {:10.0} samples/s  {:8.0} batches/s  ({} batches in {:.2} s)",
            result.rows,
            result.buffer_transitions,
            result.samples_per_s,
            result.batches_per_s,
            result.batches,
            result.seconds
        );
    }
    Ok(())
}
