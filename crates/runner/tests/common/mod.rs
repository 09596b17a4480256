//! What the runner's fuzz tests share: the number of cases, from `HERD_FUZZ_CASES`, else the
//! test's default, else its long count under `HERD_LONG=1`.

/// Cases per fuzzed reader: `HERD_FUZZ_CASES` if set, `long` with `HERD_LONG=1`, else
/// `default`.
pub fn fuzz_cases(default: u32, long: u32) -> u32 {
    if let Ok(text) = std::env::var("HERD_FUZZ_CASES") {
        return text.parse().expect("HERD_FUZZ_CASES is a number");
    }
    if std::env::var("HERD_LONG").is_ok_and(|v| v == "1") {
        long
    } else {
        default
    }
}
