//! `estimate` does not allocate once the estimator has seen a frame of that size.
mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Method};
use support::raycast::{DrillSpec, Scene, render};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn estimate_does_not_allocate_in_steady_state() {
    let frames: Vec<_> = [
        (DrillSpec::A, 0.6, 30.0),
        (DrillSpec::B, 0.8, 200.0),
        (DrillSpec::B, 0.6, 90.0),
    ]
    .into_iter()
    .map(|(d, dist, yaw)| render(&Scene::paper(d, dist, yaw)))
    .collect();
    for method in [Method::Robust, Method::Paper] {
        let mut est = GraspEstimator::new(EstimatorConfig {
            method,
            ..Default::default()
        });
        let before = ALLOCS.load(Ordering::Relaxed);
        for f in &frames {
            let img = DepthImage {
                depth: &f.depth,
                intrinsics: &f.intrinsics,
            };
            est.estimate(&img, f.loose_bbox(0.1)).expect("estimate");
        }
        let n = ALLOCS.load(Ordering::Relaxed) - before;
        assert_eq!(n, 0, "{method}: {n} allocations in estimate");
    }
    a_chain_of_refusals_does_not_allocate();
}

/// A frame refused by every fit keeps the whole chain of refusals, and building it must not
/// allocate either: refused frames come as fast as posed ones. (Called from the one test,
/// so that no other test thread allocates while it counts.)
fn a_chain_of_refusals_does_not_allocate() {
    use graspline_perception::{EstimateError, Refusal};
    let before = ALLOCS.load(Ordering::Relaxed);
    let lying = EstimateError::PartsNotSeparable {
        rule: Refusal::LyingNoGripBand,
    }
    .then(EstimateError::PartsNotSeparable {
        rule: Refusal::JoinedPiecesMisplaced,
    })
    .then(EstimateError::OrientationUndetermined {
        rule: Refusal::HiddenGripNoChuckEnd,
    });
    let e = EstimateError::TooFewPoints {
        found: 3,
        needed: 20,
        rule: Refusal::TooFewBodyPoints,
    }
    .then(lying);
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(n, 0, "{n} allocations building a chain of four refusals");
    assert_eq!(e.reason(), "too_few_points");
    assert_eq!(e.rules().len(), 4);
}
