//! The paper's evaluation equations. All vectors in one frame (usually the camera's).

use nalgebra::{Point3, Vector3};

/// Eq. (1): Euclidean distance between estimated and true grasp positions, metres.
pub fn position_error_m(est: &Point3<f64>, truth: &Point3<f64>) -> f64 {
    (est - truth).norm()
}

/// Eq. (2) on the directions projected onto the floor plane (normal `floor_normal`, any
/// length), sign included: 0 = same direction, 180 = opposite. The paper evaluates the
/// chuck direction projected onto the floor, so tilt does not count here.
///
/// NaN when either direction has no component along the floor.
pub fn orientation_error_deg(
    est: &Vector3<f64>,
    truth: &Vector3<f64>,
    floor_normal: &Vector3<f64>,
) -> f64 {
    let n = floor_normal.normalize();
    let pe = est - n * est.dot(&n);
    let pt = truth - n * truth.dot(&n);
    angle_deg(&pe, &pt)
}

/// Eq. (2) in 3-D: the angle between the two directions, sign included, 0..180.
/// NaN when either is zero.
pub fn orientation_error_3d_deg(est: &Vector3<f64>, truth: &Vector3<f64>) -> f64 {
    angle_deg(est, truth)
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let (na, nb) = (a.norm(), b.norm());
    if !(na > 1e-12 && nb > 1e-12) {
        return f64::NAN;
    }
    // atan2 keeps precision near 0 and 180 where acos of the dot product does not.
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projected_error_ignores_tilt_keeps_sign() {
        let up = Vector3::new(0.0, -1.0, 0.0);
        let truth = Vector3::new(1.0, 0.0, 0.0);
        let tilted = Vector3::new(1.0, -0.3, 0.0);
        assert!(orientation_error_deg(&tilted, &truth, &up).abs() < 1e-9);
        assert!(orientation_error_3d_deg(&tilted, &truth) > 16.0);
        assert!((orientation_error_deg(&-truth, &truth, &up) - 180.0).abs() < 1e-9);
        let yawed = Vector3::new(1.0, 0.0, 1.0);
        assert!((orientation_error_deg(&yawed, &truth, &up) - 45.0).abs() < 1e-9);
        assert!(orientation_error_deg(&up, &truth, &up).is_nan());
        let e = position_error_m(&Point3::new(0.0, 0.0, 1.0), &Point3::new(0.0, 0.03, 0.96));
        assert!((e - 0.05).abs() < 1e-12);
    }
}
