//! Durations for people: µs, ms, s or min, with three significant digits
//! (`184 µs`, `1.85 ms`, `12.0 s`, `3.33 min`). JSON keeps seconds as numbers;
//! this is for what a reader sees (the dashboard's stage timings, the CLI's
//! progress).

/// `seconds` in the largest unit of µs, ms, s and min it reaches (below a
/// microsecond: µs), to three significant digits.
pub fn duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "–".into();
    }
    if seconds == 0.0 {
        return "0 s".into();
    }
    // round to three significant digits first, so 999.6 µs reads 1.00 ms
    let e = seconds.abs().log10().floor() as i32;
    let unit = 10f64.powi(e - 2);
    let r = (seconds / unit).round() * unit;
    let (v, name) = match r.abs() {
        a if a >= 60.0 => (r / 60.0, "min"),
        a if a >= 1.0 => (r, "s"),
        a if a >= 1e-3 => (r * 1e3, "ms"),
        _ => (r * 1e6, "µs"),
    };
    let d = match v.abs() {
        a if a >= 99.95 => 0,
        a if a >= 9.995 => 1,
        _ => 2,
    };
    format!("{v:.d$} {name}")
}

#[cfg(test)]
mod tests {
    use super::duration;

    #[test]
    fn three_significant_digits_in_the_fitting_unit() {
        assert_eq!(duration(1.8456e-4), "185 µs");
        assert_eq!(duration(1.5e-7), "0.15 µs");
        assert_eq!(duration(0.0009996), "1.00 ms");
        assert_eq!(duration(0.01234), "12.3 ms");
        assert_eq!(duration(0.5), "500 ms");
        assert_eq!(duration(1.0), "1.00 s");
        assert_eq!(duration(12.04), "12.0 s");
        assert_eq!(duration(59.96), "1.00 min");
        assert_eq!(duration(200.0), "3.33 min");
        assert_eq!(duration(7200.0), "120 min");
        assert_eq!(duration(0.0), "0 s");
        assert_eq!(duration(f64::NAN), "–");
    }
}
