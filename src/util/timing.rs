//! Elapsed wall-clock time in milliseconds, for the timings that reports
//! and `--report` files carry.

use std::time::Instant;

/// Milliseconds since `t`.
pub fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Milliseconds since `t`, rounded to the microsecond (as `report.json`
/// stores them).
pub fn ms_rounded(t: Instant) -> f64 {
    (t.elapsed().as_secs_f64() * 1e6).round() / 1e3
}
