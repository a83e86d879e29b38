//! What a probe's record tells: its dominant frequency and the arrival of a
//! wave front.
//!
//! Frequency: the peak of the Hann-windowed discrete-time Fourier transform
//! of the mean-removed signal, searched on a grid of a quarter bin and
//! refined by golden-section search on |X(f)|. For a pure tone of at least
//! a few cycles the peak lies within a small fraction of a bin (1 / record
//! length) of the tone; the window keeps a second mode's leakage from
//! pulling it. Written here because it is twenty lines over samples the
//! scene holds; an FFT crate would add a dependency for a grid search.
//!
//! Arrival: the first time the speed along the load's direction reaches half
//! its maximum over the record, linearly interpolated between samples (the
//! middle of the front's rise, which the front's own rise time shifts alike
//! at every probe, so that the speed from a line fit through the probes'
//! arrivals does not see it).

use serde::{Deserialize, Serialize};

/// A measured frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// f (1/t0).
    pub frequency: f64,
    /// Cycles of it the record holds.
    pub cycles: f64,
    /// The transform's resolution 1 / record length; the peak's error is
    /// a small fraction of it for a clean tone.
    pub resolution: f64,
}

/// Most samples the peak search reads (a longer record at a stride).
pub const MAX_SAMPLES: usize = 4096;

/// The fewest cycles a peak needs to be reported.
pub const MIN_CYCLES: f64 = 2.0;

/// The dominant frequency of `x` sampled every `dt`; None for a record
/// too short (under `MIN_CYCLES` cycles of its peak) or flat.
pub fn peak(x: &[f64], dt: f64) -> Option<Peak> {
    // a long record is read at a stride (the grid search costs n^2)
    let stride = x.len().div_ceil(MAX_SAMPLES).max(1);
    let x: Vec<f64> = x.iter().step_by(stride).copied().collect();
    let dt = dt * stride as f64;
    let n = x.len();
    if n < 8 {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|i| {
            let h = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
            h * (x[i] - mean)
        })
        .collect();
    if w.iter().all(|&v| v == 0.0) {
        return None;
    }
    let span = dt * n as f64;
    let power = |f: f64| -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        let step = 2.0 * std::f64::consts::PI * f * dt;
        let (s1, c1) = step.sin_cos();
        let (mut s, mut c) = (0.0f64, 1.0f64);
        for (i, &v) in w.iter().enumerate() {
            if i % 64 == 0 {
                // the rotation recomputed against its drift
                (s, c) = (step * i as f64).sin_cos();
            }
            re += v * c;
            im -= v * s;
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        re * re + im * im
    };
    let (df, top) = (0.25 / span, 0.5 / dt);
    let bins = (top / df) as usize;
    let (mut best, mut at) = (0.0, 0.0);
    // from one bin up: below it the window's main lobe holds the mean
    for b in 4..bins {
        let f = b as f64 * df;
        let p = power(f);
        if p > best {
            best = p;
            at = f;
        }
    }
    if best == 0.0 {
        return None;
    }
    // golden-section refinement within a grid step either side
    let (mut lo, mut hi) = (at - df, at + df);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if power(a) > power(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let f = 0.5 * (lo + hi);
    let cycles = f * span;
    (cycles >= MIN_CYCLES).then_some(Peak {
        frequency: f,
        cycles,
        resolution: 1.0 / span,
    })
}

/// The first time `s` (sampled at `times`) reaches half its largest |s|,
/// interpolated; None for a flat record.
pub fn arrival(times: &[f64], s: &[f64]) -> Option<f64> {
    let top = s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if top == 0.0 {
        return None;
    }
    let half = 0.5 * top;
    let k = s.iter().position(|v| v.abs() >= half)?;
    if k == 0 {
        return Some(times[0]);
    }
    let (a, b) = (s[k - 1].abs(), s[k].abs());
    let t = (half - a) / (b - a);
    Some(times[k - 1] + t * (times[k] - times[k - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_of_a_tone_is_its_frequency() {
        let dt = 0.01;
        for f in [0.7, 1.3, 4.1] {
            let x: Vec<f64> = (0..3000)
                .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 * dt + 0.3).cos() + 0.2)
                .collect();
            let p = peak(&x, dt).unwrap();
            assert!((p.frequency - f).abs() < 1e-3 * f, "{f}: {}", p.frequency);
        }
    }

    #[test]
    fn a_weak_second_tone_does_not_move_the_peak() {
        let dt = 0.01;
        let x: Vec<f64> = (0..4000)
            .map(|i| {
                let t = i as f64 * dt;
                (2.0 * std::f64::consts::PI * t).sin()
                    + 0.1 * (2.0 * std::f64::consts::PI * 6.3 * t).sin()
            })
            .collect();
        let p = peak(&x, dt).unwrap();
        assert!((p.frequency - 1.0).abs() < 1e-3);
    }

    #[test]
    fn too_few_cycles_give_no_peak() {
        let x: Vec<f64> = (0..100).map(|i| (0.01 * i as f64).sin()).collect();
        assert!(peak(&x, 0.1).is_none());
        assert!(peak(&[1.0; 50], 0.1).is_none());
    }

    #[test]
    fn the_arrival_is_the_half_rise() {
        let times: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let s: Vec<f64> = times
            .iter()
            .map(|&t| {
                if t < 40.0 {
                    0.0
                } else {
                    -((t - 40.0) / 10.0).min(1.0)
                }
            })
            .collect();
        assert!((arrival(&times, &s).unwrap() - 45.0).abs() < 1e-12);
    }
}
