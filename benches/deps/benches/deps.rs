//! Whether faer and crossbeam earn a place in the product, measured on the work they would do.
//!
//! - faer: the only linear algebra per frame is 3x3 (the paper method's chuck PCA, the
//!   support plane's refit) and the scatter matrix of a few thousand points that feeds it.
//! - crossbeam: every process runs one loop on one thread, and frames cross processes by
//!   iceoryx2; a channel would only hand a frame between two threads of one process.
//!
//! `cargo bench -p graspline-deps-bench`

use std::hint::black_box;
use std::thread;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// 2,000 points shaped like a chuck's cloud (10 cm long, 3 cm across), deterministic.
fn chuck_points() -> Vec<[f64; 3]> {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..2000)
        .map(|_| [0.1 * r(), 0.03 * r(), 0.02 * r() + 0.01 * r()])
        .collect()
}

fn scatter(pts: &[[f64; 3]]) -> Matrix3<f64> {
    pts.iter().fold(Matrix3::zeros(), |c, p| {
        let v = Vector3::from(*p);
        c + v * v.transpose()
    })
}

fn linear_algebra(c: &mut Criterion) {
    let pts = chuck_points();
    let cov = scatter(&pts) / pts.len() as f64;
    let cov_faer = faer::Mat::<f64>::from_fn(3, 3, |i, j| cov[(i, j)]);
    let x_faer = faer::Mat::<f64>::from_fn(pts.len(), 3, |i, j| pts[i][j]);
    let mut g = c.benchmark_group("linear algebra");
    g.bench_function("3x3 symmetric eigen, nalgebra", |b| {
        b.iter(|| SymmetricEigen::new(black_box(cov)))
    });
    g.bench_function("3x3 symmetric eigen, faer", |b| {
        b.iter(|| {
            black_box(&cov_faer)
                .self_adjoint_eigen(faer::Side::Lower)
                .expect("symmetric")
        })
    });
    g.bench_function("2000-point scatter matrix, nalgebra", |b| {
        b.iter(|| scatter(black_box(&pts)))
    });
    g.bench_function("2000-point scatter matrix, faer", |b| {
        b.iter(|| black_box(&x_faer).transpose() * black_box(&x_faer))
    });
    g.finish();
}

/// One message to a second thread and its answer back, over two bounded(1) channels.
fn handoff(c: &mut Criterion) {
    let mut g = c.benchmark_group("thread hand-off round trip");
    {
        let (tx, rx) = crossbeam_channel::bounded::<u64>(1);
        let (back_tx, back_rx) = crossbeam_channel::bounded::<u64>(1);
        let echo = thread::spawn(move || {
            while let Ok(v) = rx.recv() {
                if back_tx.send(v).is_err() {
                    break;
                }
            }
        });
        g.bench_function("crossbeam-channel", |b| {
            b.iter(|| {
                tx.send(black_box(1)).expect("echo thread alive");
                back_rx.recv().expect("echo thread alive")
            })
        });
        drop(tx);
        echo.join().expect("echo thread");
    }
    {
        let (tx, rx) = std::sync::mpsc::sync_channel::<u64>(1);
        let (back_tx, back_rx) = std::sync::mpsc::sync_channel::<u64>(1);
        let echo = thread::spawn(move || {
            while let Ok(v) = rx.recv() {
                if back_tx.send(v).is_err() {
                    break;
                }
            }
        });
        g.bench_function("std mpsc", |b| {
            b.iter(|| {
                tx.send(black_box(1)).expect("echo thread alive");
                back_rx.recv().expect("echo thread alive")
            })
        });
        drop(tx);
        echo.join().expect("echo thread");
    }
    g.finish();
}

criterion_group!(benches, linear_algebra, handoff);
criterion_main!(benches);
