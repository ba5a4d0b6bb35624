//! Learning the fusion weights: L2-regularised logistic regression of "is a person" on the
//! cues' l values, by Newton's method (IRLS). The fusion P ~ exp(sum w_j l_j) normalised
//! against its complement is exactly a logistic model, so its weights are the regression's.

use super::cues::{CueValues, CUE_COUNT};
use crate::{MtdtError, Result};
use nalgebra::{DMatrix, DVector};

/// Newton steps at most.
const MAX_ITERATIONS: usize = 100;
/// Stop when no weight moves more than this.
const TOLERANCE: f64 = 1e-9;

/// One labelled proposal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Its cue values (unobserved = contributes 0, as in the fusion).
    pub cues: CueValues,
    /// Whether it is a real person.
    pub person: bool,
}

/// The fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct FusionFit {
    /// Weight per cue, in cue index order.
    pub weights: [f64; CUE_COUNT],
    /// The log-odds without evidence.
    pub bias: f64,
    /// Mean log-loss on the samples.
    pub log_loss: f64,
    /// Newton steps taken.
    pub iterations: usize,
}

/// Fits the weights (and the bias when `fit_bias`; else it stays 0, the thesis's form
/// P ~ exp(sum w_j l_j)) to `samples`; `l2` penalises the weights (not the bias), which keeps
/// them finite when the cues separate the samples perfectly.
pub fn fit_fusion(samples: &[Sample], l2: f64, fit_bias: bool) -> Result<FusionFit> {
    let positives = samples.iter().filter(|s| s.person).count();
    if positives == 0 || positives == samples.len() {
        return Err(MtdtError::InvalidInput(format!(
            "need people and non-people among the samples: {positives} of {} are people",
            samples.len()
        )));
    }
    let dim = CUE_COUNT + usize::from(fit_bias);
    let x = DMatrix::from_fn(samples.len(), dim, |r, c| {
        if c == CUE_COUNT {
            1.0
        } else {
            samples[r].cues.0[c].unwrap_or(0.0)
        }
    });
    let y = DVector::from_iterator(
        samples.len(),
        samples.iter().map(|s| f64::from(u8::from(s.person))),
    );
    let mut reg = DMatrix::identity(dim, dim) * l2.max(0.0);
    if fit_bias {
        reg[(CUE_COUNT, CUE_COUNT)] = 0.0;
    }
    let mut w = DVector::zeros(dim);
    let mut iterations = 0;
    for _ in 0..MAX_ITERATIONS {
        iterations += 1;
        let p = (&x * &w).map(sigmoid);
        let grad = x.transpose() * (&p - &y) + &reg * &w;
        let s = p.map(|v| (v * (1.0 - v)).max(f64::EPSILON));
        // X^T S X without the n x n diagonal: scale X's rows by S.
        let mut sx = x.clone();
        for (mut row, &si) in sx.row_iter_mut().zip(s.iter()) {
            row *= si;
        }
        let hess = x.transpose() * sx + &reg;
        let step = hess
            .cholesky()
            .ok_or_else(|| MtdtError::InvalidInput("singular fusion fit".into()))?
            .solve(&grad);
        w -= &step;
        if step.amax() < TOLERANCE {
            break;
        }
    }
    let p = (&x * &w).map(sigmoid);
    let log_loss = p
        .iter()
        .zip(y.iter())
        .map(|(p, y)| {
            let p = p.clamp(f64::EPSILON, 1.0 - f64::EPSILON);
            -(y * p.ln() + (1.0 - y) * (1.0 - p).ln())
        })
        .sum::<f64>()
        / samples.len() as f64;
    let mut weights = [0.0; CUE_COUNT];
    weights.copy_from_slice(&w.as_slice()[..CUE_COUNT]);
    Ok(FusionFit {
        weights,
        bias: if fit_bias { w[CUE_COUNT] } else { 0.0 },
        log_loss,
        iterations,
    })
}

fn sigmoid(v: f64) -> f64 {
    1.0 / (1.0 + (-v).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::people3d::cues::Cue;

    /// Samples drawn from a known logistic model over two cues (deterministic sampler).
    fn samples(w_shape: f64, w_hog: f64, bias: f64, n: usize) -> Vec<Sample> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let mut cues = CueValues::default();
                let (shape, hog) = (uniform() * 2.0 - 1.0, uniform() * 4.0 - 2.0);
                cues.set(Cue::Shape, Some(shape));
                cues.set(Cue::Hog, Some(hog));
                let p = sigmoid(bias + w_shape * shape + w_hog * hog);
                Sample {
                    cues,
                    person: uniform() < p,
                }
            })
            .collect()
    }

    #[test]
    fn recovers_the_weights_of_a_known_model() {
        let fit = fit_fusion(&samples(2.0, 0.8, -0.5, 20_000), 1e-6, true).expect("fit");
        assert!(
            (fit.weights[Cue::Shape as usize] - 2.0).abs() < 0.15,
            "{fit:?}"
        );
        assert!(
            (fit.weights[Cue::Hog as usize] - 0.8).abs() < 0.08,
            "{fit:?}"
        );
        assert!((fit.bias + 0.5).abs() < 0.1, "{fit:?}");
        // Cues never observed get no weight.
        assert_eq!(fit.weights[Cue::Face as usize], 0.0);
        assert!(fit.log_loss < std::f64::consts::LN_2);
        // Without a bias the same data fits the weights alone.
        let unbiased = fit_fusion(&samples(2.0, 0.8, 0.0, 20_000), 1e-6, false).expect("fit");
        assert_eq!(unbiased.bias, 0.0);
        assert!(
            (unbiased.weights[Cue::Shape as usize] - 2.0).abs() < 0.15,
            "{unbiased:?}"
        );
    }

    #[test]
    fn separable_samples_stay_finite_and_one_class_is_an_error() {
        let mut sep = Vec::new();
        for i in 0..50 {
            let mut cues = CueValues::default();
            let v = i as f64 / 50.0;
            cues.set(Cue::Shape, Some(if i % 2 == 0 { v } else { -v - 0.1 }));
            sep.push(Sample {
                cues,
                person: i % 2 == 0,
            });
        }
        let fit = fit_fusion(&sep, 0.1, true).expect("fit");
        assert!(
            fit.weights.iter().all(|w| w.is_finite()) && fit.weights[Cue::Shape as usize] > 1.0
        );
        let all: Vec<Sample> = sep.iter().map(|s| Sample { person: true, ..*s }).collect();
        assert!(fit_fusion(&all, 0.1, true).is_err());
    }
}
