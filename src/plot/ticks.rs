//! The tick chooser: where an axis starts and ends, its labelled ticks and
//! their labels, and its minor ticks.
//!
//! Linear axes: Heckbert's "nice numbers" (Graphics Gems, 1990, "Nice
//! numbers for graph labels"), loose labelling, with 2.5 added to his 1, 2
//! and 5. The data's range is rounded up to a nice number, a fifth of it is
//! rounded to the nearest nice step, and the axis runs from the multiple of
//! the step at or below the smallest value to the one at or above the
//! largest: the ticks cover the data and every tick is a label. Written by
//! hand: `plotters` picks its own ticks (in steps of 1, 2 and 5 only, with
//! no control over the label's digits), draws through its own backend, and
//! has no decade labels with superscripts; this is forty lines.
//!
//! Log axes: the decades covering the data, labelled 10^k (every decade, or
//! every 2nd, 5th, 10th, ... when there are many), with minor ticks at 2..9
//! times each decade when every decade is labelled.
//!
//! Labels carry as many digits as the step needs: a step of m x 10^k (m in
//! 1, 2, 2.5, 5) needs max(0, -k) decimals, one more for m = 2.5. Labels of
//! ticks at least 10^5 or below 10^-3 in size read `2.5e-4`. NaN and
//! infinite values are ignored; so are values <= 0 on a log axis.

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    Linear,
    /// Base 10; only positive values are drawn.
    Log,
}

/// A labelled tick's text.
#[derive(Clone, Debug, PartialEq)]
pub enum Label {
    /// A number, with U+2212 for the minus sign.
    Number(String),
    /// 10 to this power.
    Decade(i32),
}

impl Label {
    /// The label as plain text: `2.5`, `−3`, `1e-3` (decades).
    pub fn text(&self) -> String {
        match self {
            Label::Number(s) => s.clone(),
            Label::Decade(k) => format!("1e{k}"),
        }
    }
}

/// An axis's extent and ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    pub scale: Scale,
    /// The axis's ends (data units; for log axes the values, not their logs).
    pub lo: f64,
    pub hi: f64,
    /// The labelled ticks, in increasing order.
    pub major: Vec<(f64, Label)>,
    /// Unlabelled ticks.
    pub minor: Vec<f64>,
}

/// The nice mantissas a linear step may take.
pub const MANTISSAS: [f64; 4] = [1.0, 2.0, 2.5, 5.0];

/// The nice step nearest `x` > 0 as (mantissa, exponent): 1, 2, 2.5, 5 or
/// 10 times 10^k, cut at the geometric midpoints.
fn nice(x: f64) -> (f64, i32) {
    let mut k = x.log10().floor() as i32;
    let f = x / 10f64.powi(k);
    let cuts = [2f64.sqrt(), 5f64.sqrt(), 12.5f64.sqrt(), 50f64.sqrt()];
    let m = if f <= cuts[0] * (1.0 + 1e-12) {
        1.0
    } else if f <= cuts[1] * (1.0 + 1e-12) {
        2.0
    } else if f <= cuts[2] * (1.0 + 1e-12) {
        2.5
    } else if f <= cuts[3] * (1.0 + 1e-12) {
        5.0
    } else {
        k += 1;
        1.0
    };
    (m, k)
}

/// The finite values' smallest and largest, or None.
fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// Linear ticks covering `values`; `integer`: the quantity takes integer
/// values (counts, steps), so the step is a whole number.
pub fn linear(values: impl IntoIterator<Item = f64>, integer: bool) -> Ticks {
    let (mut min, mut max) = extent(values).unwrap_or((0.0, 1.0));
    if max - min <= 1e-12 * max.abs().max(min.abs()) {
        // one value: a small range around it
        let d = if integer || min == 0.0 {
            1.0
        } else {
            0.1 * min.abs()
        };
        (min, max) = (min - d, max + d);
    }
    let (mut m, mut k) = nice((max - min) / 5.0);
    if integer && m * 10f64.powi(k) < 1.0 {
        (m, k) = (1.0, 0);
    }
    if integer && (m, k) == (2.5, 0) {
        m = 2.0;
    }
    let step = m * 10f64.powi(k);
    let first = (min / step + 1e-9).floor() as i64;
    let last = (max / step - 1e-9).ceil() as i64;
    let values: Vec<f64> = (first..=last).map(|i| i as f64 * step).collect();
    let big = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let sci = !(1e-3..1e5).contains(&big);
    let extra = usize::from(m == 2.5);
    let major = values
        .iter()
        .map(|&v| {
            let s = if v.abs() < 0.5 * step {
                "0".to_string()
            } else if sci {
                let e = (v.abs() * (1.0 + 1e-9)).log10().floor() as i32;
                let d = ((e - k).max(0) as usize) + extra;
                let mant = format!("{:.d$}", v / 10f64.powi(e));
                let mant = if mant.contains('.') {
                    mant.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    mant
                };
                format!("{mant}e{e}")
            } else {
                let d = ((-k).max(0) as usize) + extra;
                format!("{v:.d$}")
            };
            (v, Label::Number(s.replace('-', "\u{2212}")))
        })
        .collect();
    Ticks {
        scale: Scale::Linear,
        lo: first as f64 * step,
        hi: last as f64 * step,
        major,
        minor: Vec::new(),
    }
}

/// Log ticks covering the positive finite `values`: whole decades.
pub fn log(values: impl IntoIterator<Item = f64>) -> Ticks {
    let (min, max) = extent(values.into_iter().filter(|v| *v > 0.0)).unwrap_or((1.0, 10.0));
    let mut lo = (min.log10() + 1e-9).floor() as i32;
    let mut hi = (max.log10() - 1e-9).ceil() as i32;
    if hi <= lo {
        (lo, hi) = (lo - 1, lo + 1);
    }
    // label every decade, or every 2nd, 5th, 10th, ... up to 8 labels
    let every = [1, 2, 5, 10, 20, 50, 100]
        .into_iter()
        .find(|e| (hi - lo) / e <= 8)
        .unwrap_or(200);
    lo = lo.div_euclid(every) * every;
    hi = -((-hi).div_euclid(every) * every);
    let major = (lo..=hi)
        .filter(|d| d.rem_euclid(every) == 0)
        .map(|d| (10f64.powi(d), Label::Decade(d)))
        .collect();
    let minor = if every == 1 {
        (lo..hi)
            .flat_map(|d| (2..=9).map(move |m| m as f64 * 10f64.powi(d)))
            .collect()
    } else {
        (lo..=hi)
            .filter(|d| d.rem_euclid(every) != 0)
            .map(|d| 10f64.powi(d))
            .collect()
    };
    Ticks {
        scale: Scale::Log,
        lo: 10f64.powi(lo),
        hi: 10f64.powi(hi),
        major,
        minor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &Ticks) -> Vec<String> {
        t.major.iter().map(|(_, l)| l.text()).collect()
    }

    /// What every linear axis must show: it covers the data, its step is
    /// m x 10^k with m in 1, 2, 2.5, 5, its labels parse back to its ticks
    /// and are all different, 4 to 10 ticks (integer axes: 2 or more).
    fn check(data: &[f64], integer: bool) -> Ticks {
        let t = linear(data.iter().copied(), integer);
        let finite: Vec<f64> = data.iter().copied().filter(|v| v.is_finite()).collect();
        let n = t.major.len();
        // covered, up to round-off (a value within 1e-9 steps of a tick is on it)
        let slack = 1e-6 * (t.hi - t.lo) / n as f64;
        for v in &finite {
            assert!(
                t.lo - slack <= *v && *v <= t.hi + slack,
                "{v} outside {}..{}",
                t.lo,
                t.hi
            );
        }
        let fewest = if integer { 2 } else { 4 };
        assert!(
            (fewest..=10).contains(&n),
            "{n} ticks for {data:?}: {:?}",
            labels(&t)
        );
        let step = t.major[1].0 - t.major[0].0;
        let k = (step.log10() + 1e-9).floor();
        let m = step / 10f64.powf(k);
        assert!(
            MANTISSAS.iter().any(|x| (x - m).abs() < 1e-6),
            "step {step} for {data:?}"
        );
        if integer {
            assert!(step >= 1.0 && step.fract() == 0.0, "integer step {step}");
        }
        let mut seen = std::collections::HashSet::new();
        for (i, (v, l)) in t.major.iter().enumerate() {
            let back: f64 = l.text().replace('\u{2212}', "-").parse().unwrap();
            assert!(
                (back - v).abs() <= 1e-9 * step.max(v.abs()),
                "label {} for {v}",
                l.text()
            );
            assert!(seen.insert(l.text()), "duplicate label {}", l.text());
            if i > 0 {
                let d = v - t.major[i - 1].0;
                assert!((d - step).abs() <= 1e-6 * step, "uneven steps");
            }
        }
        t
    }

    #[test]
    fn ordinary_ranges_get_nice_steps_and_short_labels() {
        assert_eq!(
            labels(&check(&[0.0, 952.35], true)),
            ["0", "200", "400", "600", "800", "1000"]
        );
        assert_eq!(
            labels(&check(&[1.0, 10.0], true)),
            ["0", "2", "4", "6", "8", "10"]
        );
        assert_eq!(
            labels(&check(&[0.0, 1.0], false)),
            ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(
            labels(&check(&[0.1, 1.1], false)),
            ["0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2"]
        );
        assert_eq!(
            labels(&check(&[0.0, 12.0], false)),
            ["0", "2.5", "5.0", "7.5", "10.0", "12.5"]
        );
    }

    #[test]
    fn negative_values_use_the_minus_sign() {
        let t = check(&[-0.267, -0.204], false);
        assert!(labels(&t).iter().all(|l| l.starts_with('\u{2212}')));
        assert_eq!(
            labels(&check(&[-3.0, 2.0], false)),
            ["\u{2212}3", "\u{2212}2", "\u{2212}1", "0", "1", "2"]
        );
        check(&[-45.35, 952.35], true);
    }

    #[test]
    fn a_zero_range_and_one_point_get_an_axis_around_them() {
        for data in [&[0.0][..], &[5.0], &[5.0, 5.0, 5.0], &[-2e-9], &[1e12]] {
            check(data, false);
        }
        let t = check(&[7.0], true);
        assert_eq!(labels(&t), ["6", "7", "8"]);
        check(&[0.0, 0.0], true);
    }

    #[test]
    fn extreme_magnitudes_read_in_e_notation_without_duplicates() {
        let t = check(&[1e-12, 1e12], false);
        assert_eq!(labels(&t), ["0", "2e11", "4e11", "6e11", "8e11", "1e12"]);
        let t = check(&[1e-12, 3e-12], false);
        assert!(
            labels(&t).contains(&"2e\u{2212}12".to_string()),
            "{:?}",
            labels(&t)
        );
        check(&[1.0, 1.0 + 1e-6], false);
        check(&[123456.0, 123457.0], false);
        check(&[-1e-4, 2.5e-4], false);
        check(&[0.0, 7.4e-4], false);
    }

    #[test]
    fn integer_axes_step_by_whole_numbers() {
        let t = check(&[1.0, 2.0, 3.0], true);
        assert!(labels(&t).iter().all(|l| !l.contains('.')));
        for hi in [1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 12.0, 13.0, 37.0, 250.0] {
            check(&[0.0, hi], true);
        }
    }

    #[test]
    fn nan_and_infinities_are_ignored() {
        let t = check(
            &[f64::NAN, 1.0, f64::INFINITY, 3.0, f64::NEG_INFINITY],
            false,
        );
        assert_eq!(t, linear([1.0, 3.0], false));
        check(&[f64::NAN], false);
        check(&[], false);
        let l = log([f64::NAN, 0.0, -1.0, 2e-3, 5e-1, f64::INFINITY]);
        assert_eq!(l, log([2e-3, 5e-1]));
    }

    #[test]
    fn many_ranges_all_hold() {
        let mut x = 0.7e-9f64;
        while x < 1e10 {
            for lo in [0.0, -x, 0.3 * x, 17.0 * x] {
                check(&[lo, lo + x], false);
                check(&[-lo - x, -lo], false);
            }
            x *= 1.37;
        }
        for hi in 1..200 {
            check(&[0.0, hi as f64], true);
            check(&[hi as f64, 2.0 * hi as f64 + 3.0], true);
        }
    }

    #[test]
    fn log_axes_are_labelled_by_decades_with_minor_ticks() {
        let t = log([2e-3, 0.5]);
        assert_eq!(
            t.major.iter().map(|(_, l)| l.clone()).collect::<Vec<_>>(),
            [
                Label::Decade(-3),
                Label::Decade(-2),
                Label::Decade(-1),
                Label::Decade(0)
            ]
        );
        assert_eq!(t.minor.len(), 3 * 8);
        assert_eq!((t.lo, t.hi), (1e-3, 1.0));
        // exact decades stay the ends
        let t = log([1e-3, 1e-1]);
        assert_eq!((t.lo, t.hi), (1e-3, 1e-1));
        // one point, one decade value
        let t = log([1.0]);
        assert_eq!((t.lo, t.hi), (0.1, 10.0));
        // 1e-12 to 1e12: every 5th decade labelled, the others minor
        let t = log([1e-12, 1e12]);
        let d: Vec<i32> = t
            .major
            .iter()
            .map(|(_, l)| match l {
                Label::Decade(k) => *k,
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(d, [-15, -10, -5, 0, 5, 10, 15]);
        assert!(t.lo <= 1e-12 && t.hi >= 1e12);
    }
}
