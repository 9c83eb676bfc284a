//! The box-shift check's second thread (`RobustConfig::box_shift_parallel`).
//!
//! The check estimates the pose twice more, from the box grown and shrunk; the two are
//! independent, so one runs here while the caller's thread runs the other. The thread is
//! started once, with its own buffers, and takes one job at a time through a one-slot
//! mailbox (a mutex and a condition variable, futexes on Linux): no thread start and no
//! allocation per frame, whatever the timing (`tests/no_alloc.rs`), unlike a scoped thread
//! per frame or a channel whose first blocking wait allocates.
//!
//! A job borrows the caller's depth image. [`ShiftWorker::start`] hands back a
//! [`Pending`] that waits for the thread's answer before it is dropped, on every path out of
//! the caller's frame (a panic included), so the borrow never outlives the image.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use nalgebra::{Point3, Unit, Vector3};
use shared_types::CameraIntrinsics;

use crate::cloud::PixelRect;
use crate::robust::{self, RobustBuffers};
use crate::{DepthImage, RobustConfig};

/// What the check needs of a shifted estimate: where it put the grip and the chuck axis, or
/// `None` when it refused.
pub(crate) type Answer = Option<(Point3<f64>, Unit<Vector3<f64>>)>;

struct Job {
    depth: *const u16,
    depth_len: usize,
    intrinsics: *const CameraIntrinsics,
    rect: PixelRect,
}

// SAFETY: the pointers are read only while the sender waits for the answer (`Pending`), so
// what they point to is alive and not written for as long as the thread uses them.
unsafe impl Send for Job {}

enum Slot {
    /// The thread has not started yet.
    Starting,
    /// Ready for a job.
    Empty,
    Job(Job),
    /// The thread took the job and is estimating.
    Busy,
    Answer(Answer),
    /// Asked to stop, or the thread ended (a panic in an estimate).
    Closed,
}

struct Mailbox {
    slot: Mutex<Slot>,
    changed: Condvar,
}

impl Mailbox {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // A panic while holding the lock leaves nothing half-written: the slot is replaced
        // whole.
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn put(&self, s: Slot) {
        *self.lock() = s;
        self.changed.notify_all();
    }

    /// Waits until `pick` returns something (it may change the slot when it does).
    fn take<T>(&self, mut pick: impl FnMut(&mut Slot) -> Option<T>) -> T {
        let mut g = self.lock();
        loop {
            if let Some(t) = pick(&mut g) {
                return t;
            }
            g = self.changed.wait(g).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// Marks the mailbox closed when the thread ends, by return or by panic, so a caller
/// waiting for an answer wakes up.
struct CloseOnExit(Arc<Mailbox>);

impl Drop for CloseOnExit {
    fn drop(&mut self) {
        self.0.put(Slot::Closed);
    }
}

pub(crate) struct ShiftWorker {
    mailbox: Arc<Mailbox>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for ShiftWorker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShiftWorker").finish_non_exhaustive()
    }
}

impl ShiftWorker {
    /// Starts the thread; `None` where no thread can be started (the check then runs both
    /// estimates on the caller's thread).
    pub fn spawn(cfg: &RobustConfig) -> Option<Self> {
        let mailbox = Arc::new(Mailbox {
            slot: Mutex::new(Slot::Starting),
            changed: Condvar::new(),
        });
        let cfg = cfg.clone();
        let mut buf = RobustBuffers::new(&cfg);
        let mb = mailbox.clone();
        let thread = std::thread::Builder::new()
            .name("box-shift".into())
            .spawn(move || {
                let _close = CloseOnExit(mb.clone());
                mb.put(Slot::Empty);
                loop {
                    let job = mb.take(|s| match std::mem::replace(s, Slot::Busy) {
                        Slot::Job(j) => Some(Some(j)),
                        Slot::Closed => {
                            *s = Slot::Closed;
                            Some(None)
                        }
                        other => {
                            *s = other;
                            None
                        }
                    });
                    let Some(job) = job else { return };
                    // SAFETY: see `Job`: the sender keeps the image alive and unchanged
                    // until it has this job's answer.
                    let depth = unsafe {
                        DepthImage {
                            depth: std::slice::from_raw_parts(job.depth, job.depth_len),
                            intrinsics: &*job.intrinsics,
                        }
                    };
                    let answer = robust::estimate_in(&cfg, &mut buf, &depth, &job.rect)
                        .ok()
                        .map(|g| (g.position_m, g.chuck_axis));
                    mb.put(Slot::Answer(answer));
                }
            })
            .ok()?;
        // The thread's own start-up allocates: wait for it here, not in the first frame.
        let started = mailbox.take(|s| match s {
            Slot::Empty => Some(true),
            Slot::Closed => Some(false),
            _ => None,
        });
        let worker = Self {
            mailbox,
            thread: Some(thread),
        };
        started.then_some(worker)
    }

    /// Starts estimating from `rect` of `depth` on the thread. The answer is the
    /// `Pending`'s; `depth` stays borrowed until then. `None`: the thread is gone (it
    /// panicked on an earlier frame); estimate on the caller's thread instead.
    pub fn start<'w, 'd>(
        &'w self,
        depth: &'d DepthImage<'d>,
        rect: PixelRect,
    ) -> Option<Pending<'w, 'd>> {
        let mut g = self.mailbox.lock();
        if !matches!(*g, Slot::Empty) {
            return None;
        }
        *g = Slot::Job(Job {
            depth: depth.depth.as_ptr(),
            depth_len: depth.depth.len(),
            intrinsics: depth.intrinsics,
            rect,
        });
        drop(g);
        self.mailbox.changed.notify_all();
        Some(Pending {
            worker: self,
            waiting: true,
            _depth: std::marker::PhantomData,
        })
    }
}

impl Drop for ShiftWorker {
    fn drop(&mut self) {
        self.mailbox.put(Slot::Closed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A job on the thread; waits for it when dropped unanswered.
pub(crate) struct Pending<'w, 'd> {
    worker: &'w ShiftWorker,
    waiting: bool,
    _depth: std::marker::PhantomData<&'d DepthImage<'d>>,
}

impl Pending<'_, '_> {
    /// The shifted estimate, or `None` when it refused. A thread that died (a panic in the
    /// estimate) answers `None` too: the check then calls the pose unstable.
    pub fn wait(mut self) -> Answer {
        self.take()
    }

    fn take(&mut self) -> Answer {
        if !std::mem::take(&mut self.waiting) {
            return None;
        }
        self.worker.mailbox.take(|s| match s {
            Slot::Answer(a) => {
                let a = *a;
                *s = Slot::Empty;
                Some(a)
            }
            Slot::Closed => Some(None),
            // Still queued or being estimated.
            _ => None,
        })
    }
}

impl Drop for Pending<'_, '_> {
    fn drop(&mut self) {
        let _ = self.take();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_worker_answers_refusals_and_stops_when_dropped() {
        let cfg = RobustConfig::default();
        let w = ShiftWorker::spawn(&cfg).expect("a thread");
        let k = CameraIntrinsics::default();
        let depth = vec![0u16; (k.width * k.height) as usize];
        let img = DepthImage {
            depth: &depth,
            intrinsics: &k,
        };
        let rect = crate::cloud::clip_box(
            &crate::PixelBox {
                x0: 100.0,
                y0: 100.0,
                x1: 200.0,
                y1: 200.0,
            },
            &k,
        )
        .unwrap();
        // No depth in the box: the estimate refuses, and the next job is taken as well.
        for _ in 0..3 {
            assert_eq!(w.start(&img, rect).expect("running").wait(), None);
        }
        // Dropped unanswered, a job is still waited for.
        drop(w.start(&img, rect));
        drop(w);
    }
}
