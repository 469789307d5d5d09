//! Run analysis on recorded time series (recording side only): mean and dominant period of the
//! estimated longitudinal arm force; [`crate::pendulum`] compares that period with the carried
//! bar's.

/// Mean of the values.
pub fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// The dominant period of `(t, x)` samples in [min_s, max_s]: the peak of the periodogram
/// (mean removed), scanned on a fine frequency grid. None with too few samples.
pub fn dominant_period(samples: &[(f64, f64)], min_s: f64, max_s: f64) -> Option<f64> {
    if samples.len() < 32 {
        return None;
    }
    let m = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let (f_lo, f_hi) = (1.0 / max_s, 1.0 / min_s);
    let steps = 2000;
    let mut best = (0.0, None);
    for i in 0..=steps {
        let f = f_lo + (f_hi - f_lo) * i as f64 / steps as f64;
        let w = std::f64::consts::TAU * f;
        let (mut c, mut s) = (0.0, 0.0);
        for (t, x) in samples {
            let (sn, cs) = (w * t).sin_cos();
            c += (x - m) * cs;
            s += (x - m) * sn;
        }
        let p = c * c + s * s;
        if p > best.0 {
            best = (p, Some(1.0 / f));
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_period_of_a_noisy_oscillation() {
        let mut seed = 7u64;
        let samples: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                let noise = (seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5;
                let t = i as f64 * 0.02;
                (
                    t,
                    -12.0
                        + 5.0 * (std::f64::consts::TAU * t / 1.06).sin()
                        + 2.0 * noise
                        + 3.0 * (std::f64::consts::TAU * t / 2.0).sin(),
                )
            })
            .collect();
        let p = dominant_period(&samples, 0.5, 1.8).unwrap();
        assert!((p - 1.06).abs() < 0.01, "{p}");
        assert!(
            (mean(&samples.iter().map(|s| s.1).collect::<Vec<_>>()).unwrap() + 12.0).abs() < 0.2
        );
    }
}
