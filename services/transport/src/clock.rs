//! The pipeline's clock: `CLOCK_MONOTONIC`, the same in every process of the machine.

/// Now on `CLOCK_MONOTONIC`, nanoseconds.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The wall clock (`CLOCK_REALTIME`) minus `CLOCK_MONOTONIC`, nanoseconds: what a
/// recording adds to the pipeline's times so that viewers show the date and time.
pub fn wall_minus_monotonic_ns() -> i64 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    wall - monotonic_ns() as i64
}

/// `later - earlier` in nanoseconds; `None` when either stamp is missing (0) or `later` is
/// before `earlier` (the stamps are not on one clock).
pub fn elapsed_ns(earlier_ns: u64, later_ns: u64) -> Option<u64> {
    (earlier_ns != 0 && later_ns != 0 && later_ns >= earlier_ns).then(|| later_ns - earlier_ns)
}

/// `later - earlier` in microseconds, 0 when either stamp is missing or out of order.
pub fn us_between(earlier_ns: u64, later_ns: u64) -> u64 {
    elapsed_ns(earlier_ns, later_ns).map_or(0, |n| n / 1000)
}
