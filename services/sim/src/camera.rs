//! Where the simulated camera is and how it looks at the world.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Pose of the camera above the floor.
///
/// World frame: metres, Z up, floor at z = 0; the camera sits at (0, 0, `height_m`) and,
/// unpitched, looks along world +Y with its x axis along world +X. So at yaw 0 a drill whose
/// chuck points along world +X points to the camera's right.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    pub height_m: f64,
    /// Rotation of the optical axis below the horizon.
    pub pitch_down_rad: f64,
    /// Rotation about the optical axis; positive turns the camera's x axis toward its y axis (down).
    pub roll_rad: f64,
}

impl CameraPose {
    pub fn level(height_m: f64) -> Self {
        Self {
            height_m,
            pitch_down_rad: 0.0,
            roll_rad: 0.0,
        }
    }

    /// World from camera optical frame (REP 103: x right, y down, z forward).
    pub fn world_from_camera(&self) -> Isometry3<f64> {
        let (s, c) = self.pitch_down_rad.sin_cos();
        let z_fwd = Vector3::new(0.0, c, -s);
        let y_down = Vector3::new(0.0, -s, -c);
        let x_right = y_down.cross(&z_fwd);
        let (sr, cr) = self.roll_rad.sin_cos();
        let x = x_right * cr + y_down * sr;
        let y = y_down * cr - x_right * sr;
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z_fwd]));
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, self.height_m),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// The camera's foot on the floor plus `forward_m` along the horizontal viewing
    /// direction and `right_m` to its right, as a world point on the floor.
    pub fn floor_point(&self, forward_m: f64, right_m: f64) -> Point3<f64> {
        Point3::new(right_m, forward_m, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_camera_axes_follow_rep103() {
        let t = CameraPose::level(0.22).world_from_camera();
        let x = t.rotation * Vector3::x();
        let y = t.rotation * Vector3::y();
        let z = t.rotation * Vector3::z();
        assert!((x - Vector3::x()).norm() < 1e-12, "x right = world +X");
        assert!((y + Vector3::z()).norm() < 1e-12, "y down = world -Z");
        assert!((z - Vector3::y()).norm() < 1e-12, "z forward = world +Y");
        assert!((t.translation.vector.z - 0.22).abs() < 1e-12);
    }

    #[test]
    fn pitch_tilts_the_optical_axis_down() {
        let pose = CameraPose {
            height_m: 1.0,
            pitch_down_rad: 30f64.to_radians(),
            roll_rad: 0.0,
        };
        let z = pose.world_from_camera().rotation * Vector3::z();
        assert!((z.z + 0.5).abs() < 1e-12 && z.y > 0.0);
    }
}
