use std::fmt;

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::{LAYOUT_VERSION, StageStamps};

/// Boxes one [`Detections`] message can hold; a detector keeps the best-scoring ones.
pub const MAX_DETECTIONS: usize = 16;

/// One detector box.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("graspline.Detection.v1")]
pub struct Detection {
    /// `[x0, y0, x1, y1]` in source-image pixels.
    pub bbox_xyxy_px: [f32; 4],
    /// 0..1.
    pub score: f32,
    pub class_id: u32,
}

impl Detection {
    pub const EMPTY: Self = Self {
        bbox_xyxy_px: [0.0; 4],
        score: 0.0,
        class_id: 0,
    };
}

impl fmt::Debug for Detection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x0, y0, x1, y1] = self.bbox_xyxy_px;
        write!(
            f,
            "Detection(class {} score {:.3} box [{x0:.1}, {y0:.1}, {x1:.1}, {y1:.1}])",
            self.class_id, self.score
        )
    }
}

/// Where a [`Detections`] message's boxes came from.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("graspline.BoxSource.v1")]
pub struct BoxSource(pub u32);

impl BoxSource {
    /// The trained detector model (the product).
    pub const MODEL: Self = Self(1);
    /// The simulator's ground-truth box ("oracle boxes"): tests and demos without a model.
    pub const ORACLE: Self = Self(2);

    pub fn name(self) -> &'static str {
        match self {
            Self::MODEL => "model",
            Self::ORACLE => "oracle",
            _ => "unknown",
        }
    }
}

impl fmt::Debug for BoxSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The detector's output for one frame. An empty message (`count = 0`) is sent too, so the
/// grasp estimator can release the frame.
///
/// `next_frame_id` is the frame the detector took next, before sending this message
/// ([`NO_FRAME`] when none was waiting: it takes the next one to arrive). The estimator holds
/// frames only in shared memory until their detections come, so knowing which one the
/// detector is on lets it keep that one when the camera outruns the detector.
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("graspline.Detections.v2")]
pub struct Detections {
    pub layout_version: u32,
    /// Valid entries at the front of `boxes`, best score first.
    pub count: u32,
    pub frame_id: u64,
    pub source: BoxSource,
    pub _reserved: u32,
    pub next_frame_id: u64,
    /// Filled up to `detector_sent_ns`.
    pub stamps: StageStamps,
    pub boxes: [Detection; MAX_DETECTIONS],
}

/// `next_frame_id` when the detector had no frame waiting.
pub const NO_FRAME: u64 = u64::MAX;

impl Detections {
    pub fn new(frame_id: u64, source: BoxSource, stamps: StageStamps) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            count: 0,
            frame_id,
            source,
            _reserved: 0,
            next_frame_id: NO_FRAME,
            stamps,
            boxes: [Detection::EMPTY; MAX_DETECTIONS],
        }
    }

    /// The frame the detector took after this one, when it had one waiting.
    pub fn next_frame(&self) -> Option<u64> {
        (self.next_frame_id != NO_FRAME).then_some(self.next_frame_id)
    }

    pub fn boxes(&self) -> &[Detection] {
        &self.boxes[..(self.count as usize).min(MAX_DETECTIONS)]
    }

    /// Appends a box; false (and nothing stored) when full.
    pub fn push(&mut self, d: Detection) -> bool {
        let n = self.count as usize;
        if n >= MAX_DETECTIONS {
            return false;
        }
        self.boxes[n] = d;
        self.count += 1;
        true
    }

    /// The highest-scoring box of `class_id`.
    pub fn best(&self, class_id: u32) -> Option<&Detection> {
        self.boxes()
            .iter()
            .filter(|d| d.class_id == class_id)
            .max_by(|a, b| a.score.total_cmp(&b.score))
    }
}

impl fmt::Debug for Detections {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Detections")
            .field("frame_id", &self.frame_id)
            .field("source", &self.source)
            .field("next_frame", &self.next_frame())
            .field("boxes", &self.boxes())
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_caps_and_best_picks_class() {
        let mut d = Detections::new(3, BoxSource::MODEL, StageStamps::default());
        for i in 0..20 {
            let ok = d.push(Detection {
                bbox_xyxy_px: [0.0, 0.0, 1.0, 1.0],
                score: i as f32 / 20.0,
                class_id: i % 2,
            });
            assert_eq!(ok, i < MAX_DETECTIONS as u32);
        }
        assert_eq!(d.boxes().len(), MAX_DETECTIONS);
        assert_eq!(d.best(0).unwrap().score, 14.0 / 20.0);
        assert!(d.best(7).is_none());
        assert!(format!("{d:?}").contains("score 0.750"));
    }
}
