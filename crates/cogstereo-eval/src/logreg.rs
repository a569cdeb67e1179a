//! Multinomial logistic regression with L2, the classifier of the few-shot baseline `hog+logreg`.
//!
//! A small documented implementation (linfa-logistic would bring ndarray and argmin for about
//! a hundred lines): features standardised by the training set's mean and std; weights `W`
//! (classes x features) and biases `b` minimise the mean cross-entropy of the softmax plus
//! `L2 / 2 |W|^2`, with `L2 = 1 / (C n)` and `C = 1` (scikit-learn's `LogisticRegression` default,
//! where the loss is summed); Nesterov's accelerated gradient descent for a fixed
//! [`ITERATIONS`], with the step 1 / L from the Lipschitz bound `L = lambda_max(X^T X / n) + 1 +
//! L2` (the softmax's Hessian is at most the identity; the 1 is the biases' column of ones),
//! `lambda_max` by power iteration, and the momentum `(sqrt(k) - 1) / (sqrt(k) + 1)` of a
//! `L2`-strongly convex problem of condition `k = L / L2`. The problem is strictly convex, so the
//! result does not depend on a seed.

use crate::{EvalError, Result};

/// Gradient steps (fixed: the result depends on nothing else).
pub const ITERATIONS: usize = 500;
/// scikit-learn's default inverse regularisation strength C.
pub const INVERSE_L2: f64 = 1.0;
/// Power iterations for the largest eigenvalue of `X^T X / n`.
const POWER_ITERATIONS: usize = 50;
/// A feature's std below this counts as constant (it is centred, not scaled).
const STD_MIN: f64 = 1e-9;

/// A trained classifier.
#[derive(Debug, Clone)]
pub struct LogisticRegression {
    classes: usize,
    dim: usize,
    mean: Vec<f64>,
    scale: Vec<f64>,
    /// Row-major `classes x dim`.
    weights: Vec<f64>,
    bias: Vec<f64>,
}

/// `x` standardised by `mean` and `scale`.
fn standardise(x: &[f64], mean: &[f64], scale: &[f64]) -> Vec<f64> {
    x.iter().zip(mean).zip(scale).map(|((v, m), s)| (v - m) / s).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Softmax of `z` in place (shifted by its max, so that `exp` cannot overflow).
fn softmax(z: &mut [f64]) {
    let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut total = 0.0;
    for v in z.iter_mut() {
        *v = (*v - m).exp();
        total += *v;
    }
    z.iter_mut().for_each(|v| *v /= total);
}

impl LogisticRegression {
    /// Trains on `samples` (vector, class index below `classes`). Needs at least two classes
    /// present and vectors of one length.
    pub fn fit(samples: &[(usize, &[f64])], classes: usize) -> Result<Self> {
        let bad = |reason: String| EvalError::InvalidParameter {
            name: "logistic regression",
            reason,
        };
        let dim = samples
            .first()
            .map(|(_, v)| v.len())
            .ok_or_else(|| bad("no training samples".into()))?;
        if let Some((_, v)) = samples.iter().find(|(_, v)| v.len() != dim) {
            return Err(bad(format!(
                "a training vector has {} values, the first {dim}",
                v.len()
            )));
        }
        if let Some((c, _)) = samples.iter().find(|(c, _)| *c >= classes) {
            return Err(bad(format!("class {c} is not below the {classes} classes")));
        }
        let present = (0..classes).filter(|c| samples.iter().any(|(l, _)| l == c)).count();
        if present < 2 {
            return Err(bad(format!("needs two classes to tell apart, has {present}")));
        }
        let n = samples.len() as f64;
        let mut mean = vec![0.0; dim];
        for (_, v) in samples {
            mean.iter_mut().zip(*v).for_each(|(m, x)| *m += x / n);
        }
        let mut scale = vec![0.0; dim];
        for (_, v) in samples {
            scale
                .iter_mut()
                .zip(v.iter().zip(&mean))
                .for_each(|(s, (x, m))| *s += (x - m).powi(2) / n);
        }
        scale
            .iter_mut()
            .for_each(|s| *s = if s.sqrt() > STD_MIN { s.sqrt() } else { 1.0 });
        let xs: Vec<Vec<f64>> = samples.iter().map(|(_, v)| standardise(v, &mean, &scale)).collect();
        let ys: Vec<usize> = samples.iter().map(|(c, _)| *c).collect();
        let l2 = 1.0 / (INVERSE_L2 * n);
        // The bias's column of ones is part of X for the bound.
        let lipschitz = largest_eigenvalue(&xs, dim) + 1.0 + l2;
        let step = 1.0 / lipschitz;
        let root = (lipschitz / l2).sqrt();
        let momentum = (root - 1.0) / (root + 1.0);
        let len = classes * (dim + 1);
        // Parameters: weights row-major, then biases.
        let (mut theta, mut previous) = (vec![0.0; len], vec![0.0; len]);
        let mut grad = vec![0.0; len];
        let mut probs = vec![0.0; classes];
        for _ in 0..ITERATIONS {
            // Nesterov: the gradient at the extrapolated point.
            let look: Vec<f64> = theta
                .iter()
                .zip(&previous)
                .map(|(a, b)| a + momentum * (a - b))
                .collect();
            grad.iter_mut().for_each(|g| *g = 0.0);
            let (w, b) = look.split_at(classes * dim);
            for (x, &y) in xs.iter().zip(&ys) {
                for (k, p) in probs.iter_mut().enumerate() {
                    *p = dot(&w[k * dim..(k + 1) * dim], x) + b[k];
                }
                softmax(&mut probs);
                for (k, p) in probs.iter().enumerate() {
                    let e = (p - f64::from(u8::from(k == y))) / n;
                    grad[k * dim..(k + 1) * dim]
                        .iter_mut()
                        .zip(x)
                        .for_each(|(g, xi)| *g += e * xi);
                    grad[classes * dim + k] += e;
                }
            }
            grad[..classes * dim]
                .iter_mut()
                .zip(w)
                .for_each(|(g, wi)| *g += l2 * wi);
            previous.clone_from(&theta);
            theta = look.iter().zip(&grad).map(|(p, g)| p - step * g).collect();
        }
        let bias = theta.split_off(classes * dim);
        Ok(Self {
            classes,
            dim,
            mean,
            scale,
            weights: theta,
            bias,
        })
    }

    /// The class probabilities of `x` (softmax), in class order.
    pub fn probabilities(&self, x: &[f64]) -> Result<Vec<f64>> {
        if x.len() != self.dim {
            return Err(EvalError::InvalidParameter {
                name: "logistic regression",
                reason: format!("a vector of {} values, the model has {}", x.len(), self.dim),
            });
        }
        let z = standardise(x, &self.mean, &self.scale);
        let mut p: Vec<f64> = (0..self.classes)
            .map(|k| dot(&self.weights[k * self.dim..(k + 1) * self.dim], &z) + self.bias[k])
            .collect();
        softmax(&mut p);
        Ok(p)
    }

    /// The most probable class.
    pub fn predict(&self, x: &[f64]) -> Result<usize> {
        let p = self.probabilities(x)?;
        Ok(p.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(k, _)| k))
    }
}

/// The largest eigenvalue of `X^T X / n` by power iteration (an upper estimate: the iteration
/// approaches it from below, so it is scaled by 1.01).
fn largest_eigenvalue(xs: &[Vec<f64>], dim: usize) -> f64 {
    let n = xs.len().max(1) as f64;
    let mut v = vec![1.0 / (dim.max(1) as f64).sqrt(); dim];
    let mut lambda = 0.0;
    for _ in 0..POWER_ITERATIONS {
        let mut next = vec![0.0; dim];
        for x in xs {
            let s = dot(x, &v) / n;
            next.iter_mut().zip(x).for_each(|(a, xi)| *a += s * xi);
        }
        lambda = dot(&next, &next).sqrt();
        if lambda <= 0.0 {
            return 0.0;
        }
        v = next.iter().map(|a| a / lambda).collect();
    }
    1.01 * lambda
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_gaussian_blobs_are_told_apart() {
        // Deterministic points around three centres.
        let centres = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]];
        let mut data: Vec<(usize, Vec<f64>)> = Vec::new();
        for (c, centre) in centres.iter().enumerate() {
            for i in 0..12 {
                let a = i as f64 * 0.7 + c as f64;
                data.push((c, vec![centre[0] + a.cos(), centre[1] + a.sin()]));
            }
        }
        let samples: Vec<(usize, &[f64])> = data.iter().map(|(c, v)| (*c, v.as_slice())).collect();
        let m = LogisticRegression::fit(&samples, 3).unwrap();
        for (c, v) in &data {
            assert_eq!(m.predict(v).unwrap(), *c, "{v:?}");
        }
        let p = m.probabilities(&[4.0, 0.0]).unwrap();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(p[1] > 0.9, "{p:?}");
    }

    #[test]
    fn the_gradient_vanishes_at_the_optimum() {
        // Overlapping classes on a line: a finite optimum; the L2 keeps it small.
        let data: Vec<(usize, Vec<f64>)> = (0..20)
            .map(|i| (usize::from(i % 3 == 0), vec![i as f64 / 10.0, ((i * 7) % 5) as f64]))
            .collect();
        let samples: Vec<(usize, &[f64])> = data.iter().map(|(c, v)| (*c, v.as_slice())).collect();
        let m = LogisticRegression::fit(&samples, 2).unwrap();
        let n = data.len() as f64;
        let l2 = 1.0 / n;
        // d loss / d w_k = mean((p_k - y_k) x) + l2 w_k, on standardised x.
        for k in 0..2 {
            for j in 0..2 {
                let mut g = l2 * m.weights[k * 2 + j];
                for (c, v) in &data {
                    let z = standardise(v, &m.mean, &m.scale);
                    let p = m.probabilities(v).unwrap();
                    g += (p[k] - f64::from(u8::from(*c == k))) * z[j] / n;
                }
                assert!(g.abs() < 1e-4, "class {k} feature {j}: gradient {g}");
            }
        }
    }

    #[test]
    fn bad_training_sets_are_errors() {
        let a = [1.0, 2.0];
        let b = [1.0];
        assert!(LogisticRegression::fit(&[], 2).is_err());
        assert!(LogisticRegression::fit(&[(0, &a[..]), (0, &a[..])], 2)
            .unwrap_err()
            .to_string()
            .contains("two classes"));
        assert!(LogisticRegression::fit(&[(0, &a[..]), (1, &b[..])], 2).is_err());
        assert!(LogisticRegression::fit(&[(0, &a[..]), (5, &a[..])], 2).is_err());
        let m = LogisticRegression::fit(&[(0, &a[..]), (1, &[3.0, 1.0][..])], 2).unwrap();
        assert!(m.probabilities(&b).is_err());
    }
}
