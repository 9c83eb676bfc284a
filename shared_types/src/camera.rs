use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of a depth camera whose depth and colour images are registered
/// (one pixel grid for both).
///
/// The serialized form is the `camera.json` of a frame directory, so field names are part
/// of the on-disk format.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraIntrinsics {
    pub width: u32,
    pub height: u32,
    /// Focal lengths in pixels.
    pub fx: f64,
    pub fy: f64,
    /// Principal point in pixels; pixel centres are at integer coordinates.
    pub cx: f64,
    pub cy: f64,
    /// Metres per unit of the 16-bit depth image (0.001 = millimetres).
    pub depth_scale_m: f64,
}

impl Default for CameraIntrinsics {
    /// A Kinect-like VGA camera with millimetre depth.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
            depth_scale_m: 0.001,
        }
    }
}

/// Intrinsics that cannot describe a real camera's image (every problem, `; `-separated).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IntrinsicsError(pub String);

impl std::fmt::Display for IntrinsicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "camera intrinsics: {}", self.0)
    }
}

impl std::error::Error for IntrinsicsError {}

impl CameraIntrinsics {
    /// Checks that these intrinsics can describe the image they come with: a sane size (the
    /// frame messages have their own, smaller maximum), positive focal lengths giving a horizontal field of view between
    /// about 6 and 136 degrees with square-ish pixels, the principal point inside the image, and a
    /// depth unit between 10 um and 10 cm. Wrong intrinsics put every grasp metres off, so
    /// they are refused at the door rather than trusted.
    pub fn validate(&self) -> Result<(), IntrinsicsError> {
        let mut p = Vec::new();
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || w > 1 << 15 || h > 1 << 15 {
            p.push(format!("size {w}x{h}: width and height in 1..=32768"));
        }
        let wf = f64::from(w.max(1));
        for (name, f) in [("fx", self.fx), ("fy", self.fy)] {
            if !(f.is_finite() && (0.2 * wf..=10.0 * wf).contains(&f)) {
                p.push(format!(
                    "{name} = {f}: a focal length in pixels between 0.2 and 10 image widths"
                ));
            }
        }
        if self.fx.is_finite() && self.fy.is_finite() && self.fx > 0.0 {
            let aspect = self.fy / self.fx;
            if !(0.5..=2.0).contains(&aspect) {
                p.push(format!(
                    "fy / fx = {aspect}: pixels this far from square are a mistake"
                ));
            }
        }
        for (name, c, size) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            let hi = f64::from(size) - 0.5;
            if !(c.is_finite() && (-0.5..=hi).contains(&c)) {
                p.push(format!(
                    "{name} = {c}: the principal point must lie in the image, [-0.5, {hi}]"
                ));
            }
        }
        let d = self.depth_scale_m;
        if !(d.is_finite() && (1e-5..=0.1).contains(&d)) {
            p.push(format!(
                "depth_scale_m = {d}: metres per depth unit in [1e-5, 0.1]"
            ));
        }
        match p.is_empty() {
            true => Ok(()),
            false => Err(IntrinsicsError(p.join("; "))),
        }
    }

    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Projects a point in the camera optical frame to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p_m: [f64; 3]) -> Option<[f64; 2]> {
        if p_m[2] <= 0.0 {
            return None;
        }
        Some([
            self.fx * p_m[0] / p_m[2] + self.cx,
            self.fy * p_m[1] / p_m[2] + self.cy,
        ])
    }

    /// The point in the camera optical frame seen at pixel (u, v) with depth `z_m` along the optical axis.
    pub fn deproject(&self, u: f64, v: f64, z_m: f64) -> [f64; 3] {
        [
            (u - self.cx) * z_m / self.fx,
            (v - self.cy) * z_m / self.fy,
            z_m,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implausible_intrinsics_are_refused_with_every_problem() {
        CameraIntrinsics::default().validate().unwrap();
        let bad = CameraIntrinsics {
            cx: 3195.0,
            ..CameraIntrinsics::default()
        };
        assert!(bad.validate().unwrap_err().0.contains("cx = 3195"));
        let worse = CameraIntrinsics {
            width: 0,
            fx: f64::NAN,
            fy: -1.0,
            cy: 480.0,
            depth_scale_m: 0.0,
            ..CameraIntrinsics::default()
        };
        let e = worse.validate().unwrap_err().0;
        for what in ["size", "fx", "fy", "cy", "depth_scale_m"] {
            assert!(e.contains(what), "{what} missing from {e}");
        }
        // A RealSense D435 at 1280x720 (fx ~ 640) and a 848x480 stream pass.
        for (w, h, f) in [(1280, 720, 640.0), (848, 480, 425.0)] {
            let k = CameraIntrinsics {
                width: w,
                height: h,
                fx: f,
                fy: f,
                cx: f64::from(w) / 2.0,
                cy: f64::from(h) / 2.0,
                depth_scale_m: 0.001,
            };
            k.validate().unwrap();
        }
    }

    #[test]
    fn project_inverts_deproject() {
        let k = CameraIntrinsics::default();
        let p = k.deproject(100.25, 400.5, 0.8);
        let uv = k.project(p).unwrap();
        assert!((uv[0] - 100.25).abs() < 1e-9 && (uv[1] - 400.5).abs() < 1e-9);
        assert!(k.project([0.0, 0.0, -1.0]).is_none());
    }
}
