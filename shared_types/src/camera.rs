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

impl CameraIntrinsics {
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
    fn project_inverts_deproject() {
        let k = CameraIntrinsics::default();
        let p = k.deproject(100.25, 400.5, 0.8);
        let uv = k.project(p).unwrap();
        assert!((uv[0] - 100.25).abs() < 1e-9 && (uv[1] - 400.5).abs() < 1e-9);
        assert!(k.project([0.0, 0.0, -1.0]).is_none());
    }
}
