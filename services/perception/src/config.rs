//! Estimator settings. Every struct has a `Default` that is the tuned value and is
//! `Deserialize` with `#[serde(default)]`, so a TOML file only names what it changes.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Which algorithm turns the box crop into a grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper as written: level camera, pass-through filter, slices, k-means, PCA.
    Paper,
    /// Support-plane RANSAC, segmentation, part profile, symmetric fits (the default).
    #[default]
    Robust,
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "paper" => Ok(Self::Paper),
            "robust" => Ok(Self::Robust),
            other => Err(format!(
                "unknown method {other:?} (expected \"paper\" or \"robust\")"
            )),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Paper => "paper",
            Self::Robust => "robust",
        })
    }
}

/// Top-level settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    pub method: Method,
    pub paper: PaperConfig,
    pub robust: RobustConfig,
    /// Pixels per frame the buffers are sized for in `GraspEstimator::new` (VGA by default);
    /// a larger image makes them grow once, never shrink.
    pub buffer_pixels: usize,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            method: Method::default(),
            paper: PaperConfig::default(),
            robust: RobustConfig::default(),
            buffer_pixels: 640 * 480,
        }
    }
}

impl EstimatorConfig {
    /// The defaults for a camera whose depth has no mixed pixels at edges (a renderer's
    /// exact depth, with or without axial noise): every box pixel is kept
    /// (`RobustConfig::edge_jump_rel` = 0).
    pub fn ideal_camera() -> Self {
        let mut cfg = Self::default();
        cfg.robust.edge_jump_rel = 0.0;
        cfg
    }
}

/// The paper's method. Only what the paper leaves open is configurable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperConfig {
    /// How far the bottom of the pass-through box is raised above the lowest point, to
    /// drop the floor (the paper raises it "until the floor is gone").
    pub pass_through_margin_m: f64,
    /// Slice thickness along the up axis.
    pub slice_m: f64,
    /// k-means iteration cap (it converges in a handful on 20-30 slices).
    pub kmeans_max_iterations: usize,
    /// Fewer points than this after the pass-through is refused.
    pub min_points: usize,
}

impl Default for PaperConfig {
    fn default() -> Self {
        Self {
            pass_through_margin_m: 0.015,
            slice_m: 0.01,
            kmeans_max_iterations: 100,
            min_points: 50,
        }
    }
}

/// The robust method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobustConfig {
    /// Target number of depth samples inside the box; the pixel stride is chosen from it.
    pub max_box_samples: usize,
    /// Target number of samples in the floor band around and below the box.
    pub max_band_samples: usize,
    /// Box pixels on a depth edge are not sampled: a pixel with a row or column neighbour
    /// more than this share of its depth nearer or farther. A real camera's depth at an
    /// edge mixes the two sides (flying pixels of active stereo and time of flight, a
    /// structured-light camera's interpolation), points in mid-air that widen the drill's
    /// profile. 0 keeps every pixel: an ideal camera has no such pixels, and the paper
    /// protocol's ideal frames are measured that way (with 0.05 there, its largest errors
    /// grow from 9.8 mm / 1.93 deg to 10.0 mm / 2.12 deg, the drill losing its silhouette).
    /// Chosen on the development set (household seed 0, random seed 0 and lying seed 1).
    pub edge_jump_rel: f64,
    /// The pose is estimated again from the box grown and from it shrunk by this many
    /// pixels on every side; if either refuses, or moves the grip more than 2 cm or turns
    /// the chuck more than 10 deg, the pose is not to be trusted (`stability.rs`). 0 turns
    /// the check off (it costs up to two more estimates per posed frame).
    pub box_shift_px: f64,
    /// Run the two shifted estimates at once, one on a second thread: the same results,
    /// about one estimate's latency less on a machine with a core to spare (the detector's
    /// cores are idle while the estimator works).
    pub box_shift_parallel: bool,
    /// Clutter set against the drill (`robust/touching.rs`): fit again without the pieces
    /// of the drill's component that stand on the floor apart from the drill in space,
    /// where the part fit refuses the component, and where a standing fit held but those
    /// pieces hold at least 5 % of its points (they pull the grip centre toward them). On
    /// held-out household scenes (seed 1000, 500 frames, labelled boxes) the first took
    /// 62.8 -> 72.0 % posed, 171 -> 192 poses at confidence >= 0.5; the second, see the
    /// README. False is the method without either.
    pub split_touching: bool,
    /// A box that clips the drill (`robust/grow.rs`): where every fit in the box refused,
    /// fit again in the box grown to the object in its middle. Poses made in the box as
    /// given are unchanged. False is the method without it.
    pub grow_box: bool,
    /// The floor band reaches this fraction of the box height below the box ...
    pub band_below_frac: f64,
    /// ... and this fraction of the box width to either side.
    pub band_side_frac: f64,
    /// RANSAC hypotheses for the support plane.
    pub plane_iterations: usize,
    /// Plane inlier tolerance: `plane_tol_m + plane_tol_per_m2 * z^2` (depth noise grows as z^2).
    pub plane_tol_m: f64,
    pub plane_tol_per_m2: f64,
    /// The support normal must be within this angle of the camera's up (-y).
    pub max_plane_tilt_deg: f64,
    /// ... or, for a camera looking down steeply at a table (a robot's head or arm camera),
    /// within this one: searched only when the first search explains little of the floor
    /// band, and taken only when it explains much more (a wider search alone picks slanted
    /// surfaces of clutter in ordinary views).
    pub steep_plane_tilt_deg: f64,
    /// Points lower than this above the plane are floor (plus the noise allowance below).
    pub min_height_m: f64,
    pub min_height_per_m2: f64,
    /// Points higher than this above the plane cannot be a drill on the floor.
    pub max_height_m: f64,
    /// Cell size of the floor-plane occupancy grid used to separate objects.
    pub grid_cell_m: f64,
    /// Pieces whose lowest point is higher than this do not stand on the floor ...
    pub floating_m: f64,
    /// ... and join the drill when their footprint comes this close to it.
    pub merge_gap_m: f64,
    /// Slice thickness of the part profiles (at least two sample rows, see `estimate`).
    pub profile_slice_m: f64,
    /// The grip band ends where the mean point of consecutive slices jumps this much.
    pub band_jump_m: f64,
    /// A drill whose 80th-percentile point height is below this is lying on its side.
    pub lying_height_m: f64,
    /// Lying, pieces within `merge_gap_m` whose lowest point is above this join the drill's
    /// component when the drill is not found in it alone. The hidden part's visible top
    /// often reaches down to 1-2 cm at its ends, so 0 (any piece): the fit on the joined
    /// cloud is checked for where the pieces and the grip lie instead.
    pub lying_hidden_foot_m: f64,
    /// Where the standing fit fails on a drill whose 80th-percentile height is below
    /// `lying_handle_h80_m` and median below `lying_handle_h50_m`, it is fitted lying: a
    /// side handle standing up from a lying drill lifts the 80th percentile, not the
    /// median (lying 6-7 cm; standing drills seen in part, 6-12 cm, have an 80th
    /// percentile of 16 cm or more where their median is this low).
    pub lying_handle_h80_m: f64,
    pub lying_handle_h50_m: f64,
    /// Assumed ratio of the grip's depth (along the chuck) to its width, used to undo the
    /// one-sided view of the grip (the camera sees its near half only).
    pub grip_aspect: f64,
    /// Half-width of the strip around a candidate chuck line through the grip.
    pub axis_strip_half_width_m: f64,
    /// Weight of body points in the strip against free-space violations of the mirror.
    pub strip_weight: f64,
    /// Mirror-test cost of a reflection onto a pixel without depth (1 = as bad as seeing
    /// through it, 0 = no evidence: dropouts are common at edges).
    pub mirror_no_return: f64,
    /// Looking within acos(this) of the chuck axis, the mirror test fixes the direction
    /// instead of the body's cross-sections.
    pub axial_view_cos: f64,
    /// Length of the front part of the body whose cross-sections fix the chuck tilt.
    pub chuck_length_m: f64,
    /// Body reaching further than this from the grip along the axis is the chuck side;
    /// nearer is the back of the motor housing.
    pub tip_reach_m: f64,
    /// Nearest depth the camera returns (0.4 m for a Kinect-like structured-light camera;
    /// 0 if it sees down to the lens). Where 20 or more of the drill's body points lie
    /// within 5 mm of it, its end toward the camera is taken as cut off there, and how far
    /// it reaches says nothing (`standing.rs`, `NEAR_CUT_POINTS` / `NEAR_CUT_MARGIN_M`).
    pub min_range_m: f64,
    /// Depth noise the fits allow for, sigma(z) = a + b (z - 0.4)^2 + c z^2 (axial noise
    /// plus disparity quantisation of a structured-light camera; 0 for an ideal one).
    pub depth_noise_m: f64,
    pub depth_noise_per_m2: f64,
    pub depth_quant_per_m2: f64,
    /// Fewer drill points than this are refused.
    pub min_points: usize,
    /// Seed of the per-frame RANSAC generator (results are deterministic per frame).
    pub seed: u64,
}

impl Default for RobustConfig {
    fn default() -> Self {
        Self {
            max_box_samples: 10000,
            max_band_samples: 900,
            edge_jump_rel: 0.05,
            box_shift_px: 4.0,
            box_shift_parallel: true,
            grow_box: true,
            split_touching: true,
            band_below_frac: 0.5,
            band_side_frac: 0.3,
            plane_iterations: 120,
            plane_tol_m: 0.005,
            plane_tol_per_m2: 0.004,
            max_plane_tilt_deg: 50.0,
            steep_plane_tilt_deg: 80.0,
            min_height_m: 0.008,
            min_height_per_m2: 0.003,
            max_height_m: 0.45,
            grid_cell_m: 0.015,
            floating_m: 0.05,
            merge_gap_m: 0.09,
            profile_slice_m: 0.005,
            band_jump_m: 0.015,
            lying_height_m: 0.12,
            lying_hidden_foot_m: 0.0,
            lying_handle_h80_m: 0.16,
            lying_handle_h50_m: 0.07,
            grip_aspect: 1.45,
            axis_strip_half_width_m: 0.045,
            strip_weight: 0.5,
            axial_view_cos: 0.95,
            mirror_no_return: 0.5,
            chuck_length_m: 0.06,
            tip_reach_m: 0.095,
            min_range_m: 0.4,
            depth_noise_m: 0.0012,
            depth_noise_per_m2: 0.0019,
            depth_quant_per_m2: 0.0008,
            min_points: 150,
            seed: 0x5eed_d411,
        }
    }
}

impl RobustConfig {
    /// Expected depth noise (one sigma) at range `z_m`.
    pub fn depth_sigma_m(&self, z_m: f64) -> f64 {
        self.depth_noise_m
            + self.depth_noise_per_m2 * (z_m - 0.4).powi(2)
            + self.depth_quant_per_m2 * z_m * z_m
    }
}

/// One range check: `problems` gets a line when `v` is outside `[lo, hi]` or not a number.
fn check(problems: &mut Vec<String>, name: &str, v: f64, lo: f64, hi: f64) {
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        problems.push(format!("{name} = {v}: expected [{lo}, {hi}]"));
    }
}

impl EstimatorConfig {
    /// Every setting against the range it makes sense in, all problems at once (an empty
    /// list is a valid configuration). NaN or a negative tolerance would not fail loudly
    /// later: it would make every frame refuse, or accept what it should not.
    pub fn validate(&self) -> Vec<String> {
        let mut p = Vec::new();
        let pc = &self.paper;
        check(
            &mut p,
            "paper.pass_through_margin_m",
            pc.pass_through_margin_m,
            0.0,
            0.2,
        );
        check(&mut p, "paper.slice_m", pc.slice_m, 1e-4, 0.1);
        check(
            &mut p,
            "paper.kmeans_max_iterations",
            pc.kmeans_max_iterations as f64,
            1.0,
            10_000.0,
        );
        check(&mut p, "paper.min_points", pc.min_points as f64, 3.0, 1e7);
        let r = &self.robust;
        let counts = [
            ("robust.max_box_samples", r.max_box_samples, 100),
            ("robust.max_band_samples", r.max_band_samples, 10),
            ("robust.plane_iterations", r.plane_iterations, 1),
            ("robust.min_points", r.min_points, 3),
        ];
        for (name, v, lo) in counts {
            check(&mut p, name, v as f64, lo as f64, 1e7);
        }
        let ranges = [
            ("robust.band_below_frac", r.band_below_frac, 0.0, 5.0),
            ("robust.band_side_frac", r.band_side_frac, 0.0, 5.0),
            ("robust.plane_tol_m", r.plane_tol_m, 1e-4, 0.1),
            ("robust.plane_tol_per_m2", r.plane_tol_per_m2, 0.0, 0.1),
            ("robust.max_plane_tilt_deg", r.max_plane_tilt_deg, 1.0, 89.0),
            (
                "robust.steep_plane_tilt_deg",
                r.steep_plane_tilt_deg,
                1.0,
                89.0,
            ),
            ("robust.min_height_m", r.min_height_m, 0.0, 0.1),
            ("robust.min_height_per_m2", r.min_height_per_m2, 0.0, 0.1),
            ("robust.max_height_m", r.max_height_m, 0.05, 2.0),
            ("robust.grid_cell_m", r.grid_cell_m, 1e-3, 0.1),
            ("robust.floating_m", r.floating_m, 0.0, 0.5),
            ("robust.merge_gap_m", r.merge_gap_m, 0.0, 0.5),
            ("robust.profile_slice_m", r.profile_slice_m, 1e-3, 0.05),
            ("robust.band_jump_m", r.band_jump_m, 1e-3, 0.1),
            ("robust.lying_height_m", r.lying_height_m, 0.0, 0.5),
            (
                "robust.lying_hidden_foot_m",
                r.lying_hidden_foot_m,
                0.0,
                0.5,
            ),
            ("robust.lying_handle_h80_m", r.lying_handle_h80_m, 0.0, 0.5),
            ("robust.lying_handle_h50_m", r.lying_handle_h50_m, 0.0, 0.5),
            ("robust.grip_aspect", r.grip_aspect, 0.1, 10.0),
            (
                "robust.axis_strip_half_width_m",
                r.axis_strip_half_width_m,
                1e-3,
                0.3,
            ),
            ("robust.strip_weight", r.strip_weight, 0.0, 10.0),
            ("robust.mirror_no_return", r.mirror_no_return, 0.0, 1.0),
            ("robust.axial_view_cos", r.axial_view_cos, 0.0, 1.0),
            ("robust.chuck_length_m", r.chuck_length_m, 0.01, 0.3),
            ("robust.tip_reach_m", r.tip_reach_m, 0.0, 0.5),
            ("robust.min_range_m", r.min_range_m, 0.0, 5.0),
            ("robust.depth_noise_m", r.depth_noise_m, 0.0, 0.1),
            ("robust.depth_noise_per_m2", r.depth_noise_per_m2, 0.0, 0.1),
            ("robust.depth_quant_per_m2", r.depth_quant_per_m2, 0.0, 0.1),
        ];
        for (name, v, lo, hi) in ranges {
            check(&mut p, name, v, lo, hi);
        }
        check(
            &mut p,
            "buffer_pixels",
            self.buffer_pixels as f64,
            1.0,
            1280.0 * 720.0,
        );
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_nan_or_negative_settings_are_named() {
        assert_eq!(EstimatorConfig::default().validate(), Vec::<String>::new());
        let mut c = EstimatorConfig::default();
        c.robust.plane_tol_m = f64::NAN;
        c.robust.merge_gap_m = -0.01;
        c.paper.slice_m = 0.0;
        let p = c.validate();
        assert_eq!(p.len(), 3, "{p:?}");
        assert!(p[0].starts_with("paper.slice_m = 0"), "{p:?}");
        assert!(p.iter().any(|l| l.starts_with("robust.plane_tol_m = NaN")));
        assert!(
            p.iter()
                .any(|l| l.starts_with("robust.merge_gap_m = -0.01"))
        );
    }

    #[test]
    fn unknown_keys_are_refused() {
        let e = toml::from_str::<EstimatorConfig>("[robust]\nplane_tol = 0.01\n").unwrap_err();
        assert!(e.to_string().contains("plane_tol"), "{e}");
    }
}
