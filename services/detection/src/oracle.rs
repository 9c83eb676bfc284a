//! The oracle box source: the simulator's ground-truth box, as a [`Detector`].
//!
//! It exists so that the streaming path, the demo and the tests can run where the model or
//! ONNX Runtime is not available, and so that the point-cloud stage can be measured apart
//! from detection. It never guesses: a frame without simulator truth is an error, so it
//! cannot run on a real camera by mistake.

use crate::{DetectError, Detection, Detector, RgbView, SimulatorTruth};

/// Boxes from [`RgbView::truth`], score 1.
#[derive(Debug, Default)]
pub struct OracleDetector {
    out: Vec<Detection>,
}

impl OracleDetector {
    pub fn new() -> Self {
        Self::default()
    }
}

impl Detector for OracleDetector {
    fn detect(&mut self, frame: &RgbView) -> Result<&[Detection], DetectError> {
        self.out.clear();
        match frame.truth {
            SimulatorTruth::Unknown => return Err(DetectError::NoSimulatorTruth),
            SimulatorTruth::NoDrill => {}
            SimulatorTruth::Drill(bbox) => self.out.push(Detection {
                bbox,
                score: 1.0,
                class_id: 0,
            }),
        }
        Ok(&self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_the_truth_and_refuses_a_frame_without_it() {
        let px = [0u8; 12];
        let view = RgbView::packed(&px, 2, 2);
        let mut o = OracleDetector::new();
        assert!(matches!(
            o.detect(&view),
            Err(DetectError::NoSimulatorTruth)
        ));
        assert!(
            o.detect(&view.with_truth(SimulatorTruth::NoDrill))
                .unwrap()
                .is_empty()
        );
        let b = [1.0, 2.0, 3.0, 4.0];
        let d = o
            .detect(&view.with_truth(SimulatorTruth::Drill(b)))
            .unwrap();
        assert_eq!(
            d,
            &[Detection {
                bbox: b,
                score: 1.0,
                class_id: 0
            }]
        );
    }
}
