//! Lloyd's k-means with caller-given initial centres (the paper seeds it deterministically).

use nalgebra::Vector4;

/// Clusters `features` into `centres.len()` groups, starting from `centres`, and writes
/// each feature's cluster index into `labels`. A cluster that loses all members keeps its
/// previous centre. Returns the number of iterations run.
pub(crate) fn kmeans(
    features: &[Vector4<f64>],
    centres: &mut [Vector4<f64>],
    labels: &mut Vec<usize>,
    max_iterations: usize,
) -> usize {
    labels.clear();
    labels.resize(features.len(), usize::MAX);
    let k = centres.len();
    for iter in 0..max_iterations.max(1) {
        let mut changed = false;
        for (f, l) in features.iter().zip(labels.iter_mut()) {
            let best = (0..k)
                .min_by(|&a, &b| {
                    (f - centres[a])
                        .norm_squared()
                        .total_cmp(&(f - centres[b]).norm_squared())
                })
                .unwrap_or(0);
            if *l != best {
                *l = best;
                changed = true;
            }
        }
        if !changed {
            return iter;
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let mut sum = Vector4::zeros();
            let mut n = 0usize;
            for (f, _) in features.iter().zip(labels.iter()).filter(|(_, l)| **l == c) {
                sum += f;
                n += 1;
            }
            if n > 0 {
                *centre = sum / n as f64;
            }
        }
    }
    max_iterations
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_three_groups() {
        let mut f = Vec::new();
        for g in 0..3 {
            for i in 0..5 {
                f.push(Vector4::new(g as f64 + 0.01 * i as f64, 0.0, 0.0, 0.0));
            }
        }
        let mut c = [f[0], f[7], f[14]];
        let mut labels = Vec::new();
        kmeans(&f, &mut c, &mut labels, 50);
        for (i, l) in labels.iter().enumerate() {
            assert_eq!(*l, i / 5);
        }
    }
}
