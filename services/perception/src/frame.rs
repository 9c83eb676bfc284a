//! Building the grasp frame from an origin, a chuck direction and the support normal.

use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};

/// The grasp frame in the camera frame: origin at `origin`, z = `up`, x = `chuck`
/// projected onto the plane normal to `up`, y = z × x. `None` when `chuck` is (nearly)
/// parallel to `up`, where the projection has no direction.
pub(crate) fn grasp_frame(
    origin: &Point3<f64>,
    chuck: &Vector3<f64>,
    up: &Unit<Vector3<f64>>,
) -> Option<Isometry3<f64>> {
    let z = up.into_inner();
    let x = chuck - z * chuck.dot(&z);
    let xn = x.norm();
    if !xn.is_finite() || xn < 1e-6 {
        return None;
    }
    let x = x / xn;
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Some(Isometry3::from_parts(
        Translation3::from(origin.coords),
        UnitQuaternion::from_rotation_matrix(&rot),
    ))
}

/// Orthonormal basis of the support plane with `up`: `lateral` follows the camera's x
/// (right), `forward` = up × lateral points away from the camera.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlaneBasis {
    pub lateral: Vector3<f64>,
    pub forward: Vector3<f64>,
    pub up: Vector3<f64>,
    /// The camera's foot on the plane (camera frame).
    pub origin: Vector3<f64>,
}

impl PlaneBasis {
    /// `None` if the camera's x axis is (nearly) normal to the plane (camera rolled 90°).
    pub fn new(up: &Vector3<f64>, offset_m: f64) -> Option<Self> {
        let cam_x = Vector3::x();
        let lat = cam_x - up * cam_x.dot(up);
        let n = lat.norm();
        if n < 1e-3 {
            return None;
        }
        let lateral = lat / n;
        Some(Self {
            lateral,
            forward: up.cross(&lateral),
            up: *up,
            origin: -up * offset_m,
        })
    }

    /// (lateral, forward, height) of a camera-frame point.
    #[inline]
    pub fn coords(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let q = p - self.origin;
        Vector3::new(q.dot(&self.lateral), q.dot(&self.forward), q.dot(&self.up))
    }

    /// The camera-frame point of plane coordinates (lateral, forward, height).
    #[inline]
    pub fn point(&self, c: &Vector3<f64>) -> Vector3<f64> {
        self.origin + self.lateral * c.x + self.forward * c.y + self.up * c.z
    }

    /// A camera-frame direction from plane-frame components.
    #[inline]
    pub fn direction(&self, c: &Vector3<f64>) -> Vector3<f64> {
        self.lateral * c.x + self.forward * c.y + self.up * c.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grasp_frame_axes() {
        let up = Unit::new_normalize(Vector3::new(0.0, -1.0, 0.0));
        let iso = grasp_frame(
            &Point3::new(0.1, 0.2, 0.6),
            &Vector3::new(1.0, -0.2, 0.0),
            &up,
        )
        .unwrap();
        let x = iso.rotation * Vector3::x();
        let z = iso.rotation * Vector3::z();
        assert!((x - Vector3::x()).norm() < 1e-12 && (z - up.into_inner()).norm() < 1e-12);
        assert!(grasp_frame(&Point3::origin(), &Vector3::new(0.0, 2.0, 0.0), &up).is_none());
    }

    #[test]
    fn plane_basis_round_trip() {
        let up = Vector3::new(0.0, -0.8, -0.6);
        let b = PlaneBasis::new(&up, 0.5).unwrap();
        let p = Vector3::new(0.3, 0.1, 1.2);
        assert!((b.point(&b.coords(&p)) - p).norm() < 1e-12);
        assert!((b.coords(&Vector3::zeros()).z - 0.5).abs() < 1e-12);
        assert!(b.forward.z > 0.0, "forward points away from the camera");
    }
}
