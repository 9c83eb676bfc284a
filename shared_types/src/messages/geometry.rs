use std::fmt;

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// A rigid transform `a_from_b` as it travels in a message: it maps coordinates in frame `b`
/// to frame `a`. The field that holds it names both frames (`camera_from_grasp`).
///
/// `rotation_xyzw` is a unit quaternion in nalgebra's storage order `[i, j, k, w]` (note that
/// `Quaternion::new` takes `w` first).
#[repr(C)]
#[derive(Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("graspline.Pose3.v1")]
pub struct Pose3 {
    pub translation_m: [f32; 3],
    pub rotation_xyzw: [f32; 4],
}

impl Pose3 {
    pub const IDENTITY: Self = Self {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// The isometry; the quaternion is re-normalized (f32 storage rounds it).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.rotation_xyzw.map(f64::from);
        let t = self.translation_m.map(f64::from);
        Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }
}

impl From<&Isometry3<f64>> for Pose3 {
    fn from(iso: &Isometry3<f64>) -> Self {
        let q = iso.rotation.quaternion();
        let t = iso.translation.vector;
        Self {
            translation_m: [t.x as f32, t.y as f32, t.z as f32],
            rotation_xyzw: [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
        }
    }
}

impl From<Pose3> for Isometry3<f64> {
    fn from(p: Pose3) -> Self {
        p.to_isometry()
    }
}

impl From<Pose3> for Isometry3<f32> {
    fn from(p: Pose3) -> Self {
        p.to_isometry().cast()
    }
}

impl Default for Pose3 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl fmt::Debug for Pose3 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pose3")
            .field("translation_m", &self.translation_m)
            .field("rotation_xyzw", &self.rotation_xyzw)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    #[test]
    fn round_trips_an_isometry_in_xyzw_order() {
        let iso = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.9),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.7),
        );
        let p = Pose3::from(&iso);
        // A rotation about +y has only j and w components.
        assert!(p.rotation_xyzw[0].abs() < 1e-7 && p.rotation_xyzw[2].abs() < 1e-7);
        assert!((p.rotation_xyzw[1] - (0.35f32).sin()).abs() < 1e-6);
        assert!((p.rotation_xyzw[3] - (0.35f32).cos()).abs() < 1e-6);
        let back = p.to_isometry();
        let q = Point3::new(0.3, 0.4, -0.5);
        assert!((back * q - iso * q).norm() < 1e-6);
        assert_eq!(Pose3::IDENTITY.to_isometry(), Isometry3::identity());
    }
}
