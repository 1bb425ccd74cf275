//! Bounds of a simulation run (docs/guarantees.md, "Which limits apply"): the number of
//! samples, and the size of `trace.csv` estimated before the run starts.

/// Most samples one run may have. The summary keeps three 8-byte values per sample (for
/// the percentiles and the settling time), so this bounds a run's memory to ~240 MB and
/// its time to a few minutes (about 70,000 samples/s).
pub const MAX_STEPS: u64 = 10_000_000;

/// `trace.csv` estimated beyond this is refused unless `--force`, `--no-trace` or
/// `--trace-every K` (2 GB).
pub const MAX_TRACE_BYTES: u64 = 2_000_000_000;

/// Estimated bytes of one `trace.csv` row for `n` states and `m` inputs: up to 24
/// characters per float (shortest round-trip, signed, with exponent) and ~48 for the
/// integer and text columns.
pub fn trace_row_bytes(n: usize, m: usize) -> u64 {
    (1 + n + m) as u64 * 24 + 48
}

/// Estimated size of a `trace.csv` of `steps` samples keeping one row in `every`.
pub fn trace_bytes(steps: u64, every: u64, n: usize, m: usize) -> u64 {
    let rows = steps.div_ceil(every.max(1));
    rows.saturating_mul(trace_row_bytes(n, m))
        .saturating_add(32 * (n + m) as u64 + 128)
}

#[cfg(test)]
mod tests {
    #[test]
    fn estimate_is_an_upper_bound_of_typical_rows() {
        // A robot row of a real trace is ~150-190 bytes.
        assert!(super::trace_row_bytes(5, 2) >= 190);
        assert_eq!(
            super::trace_bytes(10, 0, 1, 1),
            super::trace_bytes(10, 1, 1, 1)
        );
        assert!(super::trace_bytes(u64::MAX, 1, 5, 2) == u64::MAX);
    }
}
