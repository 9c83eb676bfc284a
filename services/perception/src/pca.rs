//! Principal component analysis of small point sets (f64 accumulation of f32 points).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Mean and principal axes of a 3-D point set, by descending variance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pca3 {
    pub mean: Vector3<f64>,
    pub axes: [Vector3<f64>; 3],
}

/// PCA of `points`; `None` for fewer than 3 points.
pub(crate) fn pca3<'a>(points: impl Iterator<Item = &'a Vector3<f32>> + Clone) -> Option<Pca3> {
    let mut n = 0usize;
    let mut sum = Vector3::zeros();
    for p in points.clone() {
        sum += p.cast::<f64>();
        n += 1;
    }
    if n < 3 {
        return None;
    }
    let mean = sum / n as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.cast::<f64>() - mean;
        cov += d * d.transpose();
    }
    cov /= n as f64;
    Some(sorted_eigen(cov, mean))
}

fn sorted_eigen(cov: Matrix3<f64>, mean: Vector3<f64>) -> Pca3 {
    let eig = SymmetricEigen::new(cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    Pca3 {
        mean,
        axes: idx.map(|i| eig.eigenvectors.column(i).into_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_finds_line_direction() {
        let pts: Vec<Vector3<f32>> = (0..50)
            .map(|i| {
                let t = i as f32 * 0.01;
                Vector3::new(t, 2.0 * t, 0.001 * ((i % 3) as f32))
            })
            .collect();
        let p = pca3(pts.iter()).unwrap();
        let d = Vector3::new(1.0, 2.0, 0.0).normalize();
        assert!(p.axes[0].dot(&d).abs() > 0.9999);
        assert!(p.axes[2].dot(&d).abs() < 1e-3);
    }
}
