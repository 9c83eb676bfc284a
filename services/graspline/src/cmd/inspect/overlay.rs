//! The overlay of one frame: detector boxes with their scores, the labelled box, the true
//! and estimated grasps (grip centre and chuck-axis arrow, projected with the frame's
//! intrinsics), a status line per box source and a legend.

use graspline_detection::Detection;
use graspline_framedir::{GroundTruth, RgbdImage};
use graspline_perception::GraspEstimate;
use shared_types::CameraIntrinsics;

use super::draw::{self, Canvas, GLYPH_PX, Rgb};

/// The chuck-axis arrow's length in the scene.
const ARROW_M: f64 = 0.08;

const KEPT_BOX: Rgb = [255, 160, 0];
const DIM_BOX: Rgb = [130, 110, 70];
const TRUTH: Rgb = [0, 230, 0];
/// The grasp of each box source, in the order of the sources.
const ESTIMATE: [Rgb; 2] = [[255, 0, 255], [0, 220, 255]];
const TEXT: Rgb = [255, 255, 255];
const TEXT_BG: Rgb = [0, 0, 0];

/// One box source's estimate, as the overlay shows it.
pub struct Drawn {
    pub source: &'static str,
    pub estimate: Option<GraspEstimate>,
    /// The status line: posture and confidence, the refusal, or "no box".
    pub line: String,
}

/// What the overlay of every frame shares.
pub struct Overlay {
    pub k: CameraIntrinsics,
    /// Detector boxes at or above it are drawn bold, below it thin and dim.
    pub threshold: f32,
    /// Whether the detector ran (its boxes' legend is shown).
    pub detector_ran: bool,
}

impl Overlay {
    pub fn draw(
        &self,
        image: &RgbdImage,
        truth: Option<&GroundTruth>,
        dets: &[Detection],
        drawn: &[Drawn],
    ) -> Canvas {
        let mut c = Canvas::new(image.width, image.height, image.rgb.clone());
        // Dim boxes first, so kept ones and the truth are drawn over them.
        let mut order: Vec<&Detection> = dets.iter().collect();
        order.sort_by_key(|d| d.score >= self.threshold);
        for d in order {
            let kept = d.score >= self.threshold;
            let (colour, thickness) = if kept { (KEPT_BOX, 3) } else { (DIM_BOX, 1) };
            c.rect(d.bbox, colour, thickness);
            label_above(&mut c, d.bbox, &format!("{:.2}", d.score), colour);
        }
        let drill = truth.and_then(|t| t.drill.as_ref());
        if let Some(d) = drill {
            let b = d.bbox_xyxy.map(|v| v as f32);
            c.rect(b, TRUTH, 2);
            label_below(&mut c, b, "truth", TRUTH);
            if let Some(g) = &d.grasp {
                // A wider circle than the estimates', so it shows around one drawn on it.
                self.grasp_marker(&mut c, g.position_m, g.chuck_axis, TRUTH, 11.0);
            }
        }
        for (n, d) in drawn.iter().enumerate() {
            if let Some(est) = &d.estimate {
                let colour = ESTIMATE[n.min(ESTIMATE.len() - 1)];
                // The box the pose was fitted in, where the given one clipped the drill.
                if let Some(g) = est.evidence.and_then(|e| e.grown_box()) {
                    let b = [g.x0, g.y0, g.x1, g.y1];
                    c.rect(b, colour, 1);
                    label_below(&mut c, b, "grown", colour);
                }
                self.grasp_marker(
                    &mut c,
                    est.position_m.coords.into(),
                    est.chuck_axis.into_inner().into(),
                    colour,
                    6.0,
                );
            }
        }
        // The status lines at the top, the legend at the bottom.
        let max_chars = (c.width as usize / GLYPH_PX as usize).saturating_sub(1);
        let mut y = 2;
        for (n, d) in drawn.iter().enumerate() {
            let colour = if d.estimate.is_some() {
                ESTIMATE[n.min(ESTIMATE.len() - 1)]
            } else {
                TEXT
            };
            for line in draw::wrap(&d.line, max_chars) {
                c.text(2, y, &line, colour, Some(TEXT_BG));
                y += GLYPH_PX + 2;
            }
        }
        let mut x = 2;
        let y = i64::from(c.height) - GLYPH_PX - 2;
        let mut legend: Vec<(String, Rgb)> = drawn
            .iter()
            .enumerate()
            .map(|(n, d)| {
                (
                    format!("+ {} estimate", d.source),
                    ESTIMATE[n.min(ESTIMATE.len() - 1)],
                )
            })
            .collect();
        legend.push(("+ truth".into(), TRUTH));
        if self.detector_ran {
            legend.push((format!("boxes >= {}", self.threshold), KEPT_BOX));
            legend.push((format!("< {}", self.threshold), DIM_BOX));
        }
        for (s, colour) in legend {
            x += c.text(x, y, &s, colour, Some(TEXT_BG)) + GLYPH_PX;
        }
        c
    }

    /// A cross in a circle at the grip centre and an arrow along the chuck axis, projected
    /// with the frame's intrinsics.
    fn grasp_marker(
        &self,
        c: &mut Canvas,
        position_m: [f64; 3],
        axis: [f64; 3],
        colour: Rgb,
        circle_px: f64,
    ) {
        let Some(p) = self.k.project(position_m) else {
            return;
        };
        c.cross(p, 7.0, colour, 2);
        c.circle(p, circle_px, colour, 1);
        let tip_m = std::array::from_fn(|i| position_m[i] + ARROW_M * axis[i]);
        if let Some(q) = self.k.project(tip_m) {
            c.arrow(p, q, colour, 2);
        }
    }
}

/// `s` just above the box's top-left corner (inside the image).
fn label_above(c: &mut Canvas, b: [f32; 4], s: &str, colour: Rgb) {
    let y = (b[1] as i64 - GLYPH_PX - 2).max(0);
    c.text(b[0].max(0.0) as i64, y, s, colour, Some(TEXT_BG));
}

/// `s` just below the box's bottom-left corner (inside the image).
fn label_below(c: &mut Canvas, b: [f32; 4], s: &str, colour: Rgb) {
    let y = (b[3] as i64 + 3).min(i64::from(c.height) - GLYPH_PX);
    c.text(b[0].max(0.0) as i64, y, s, colour, Some(TEXT_BG));
}
