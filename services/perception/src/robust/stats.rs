//! Order statistics in place (the robust method's one median).

use std::cmp::Ordering;

/// Floats ordered by IEEE 754 total order, so a NaN cannot panic a selection.
pub(crate) trait TotalOrder: Copy {
    fn total(&self, other: &Self) -> Ordering;
}

impl TotalOrder for f32 {
    fn total(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

impl TotalOrder for f64 {
    fn total(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

/// The `i`-th smallest of `v` (reordered); `v` must be longer than `i`.
pub(crate) fn nth<T: TotalOrder>(v: &mut [T], i: usize) -> T {
    *v.select_nth_unstable_by(i, T::total).1
}

/// The upper median of `v` (reordered; not empty).
pub(crate) fn median<T: TotalOrder>(v: &mut [T]) -> T {
    let mid = v.len() / 2;
    nth(v, mid)
}
