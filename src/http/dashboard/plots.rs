//! Each scene's plot, from its result as the service stores it (JSON): the
//! cantilever's profile against Euler-Bernoulli and Timoshenko, uniaxial
//! stress against strain with the fitted and the material E, the point
//! force's strain along the ray against Kelvin, the drying's broken springs
//! step by step. Drawn by `plot` (which escapes every text).

use serde_json::Value;

use crate::plot::{plot, Axis, Series};

fn num(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64).filter(|x| x.is_finite())
}

fn series(label: &str, points: Vec<(f64, f64)>, dashed: bool) -> Series {
    match dashed {
        true => Series::theory(label, points),
        false => Series::data(label, points),
    }
}

/// The plots of scene `index` (kind, result), each with a caption.
pub fn scene(index: usize, scene: &Value) -> Vec<(String, String)> {
    let title = |t: &str| format!("Scene {}: {t}", index + 1);
    let kind = scene.get("kind").and_then(Value::as_str).unwrap_or("");
    let mut out = Vec::new();
    match kind {
        "cantilever" => {
            if let Some(svg) = cantilever(&title("cantilever profile"), scene) {
                out.push(("Deflection along the beam: the network's nodes (markers) against Euler-Bernoulli and Timoshenko beam theory (dashed).".into(), svg));
            }
        }
        "uniaxial" => {
            if let Some(svg) = uniaxial(&title("uniaxial stress against strain"), scene) {
                out.push(("Axial stress against axial strain: the measured state (marker), the fitted modulus, and the material's (dashed).".into(), svg));
            }
        }
        "point_force" => {
            if let Some(svg) = kelvin(&title("strain along the ray"), scene) {
                out.push(("The largest strain component on the [1,1,1] ray over the compared window: measured (markers) against Kelvin's solution, pointwise and through the same estimator (dashed).".into(), svg));
            }
        }
        "drying" => {
            if let Some(svg) = drying(&title("broken springs"), scene) {
                out.push((
                    "Broken springs after each drying step (cumulative).".into(),
                    svg,
                ));
            }
        }
        _ => {}
    }
    out
}

/// The profile: x against the measured deflection, and both beam theories.
pub fn cantilever(title: &str, scene: &Value) -> Option<String> {
    let profile = scene.get("profile")?.as_array()?;
    let pick = |key: &str| -> Vec<(f64, f64)> {
        profile
            .iter()
            .filter_map(|p| Some((num(p, "x")?, num(p, key)?)))
            .collect()
    };
    let measured = pick("deflection");
    if measured.is_empty() {
        return None;
    }
    Some(plot(
        title,
        &Axis::linear("x (a0)"),
        &Axis::linear("deflection (a0)"),
        &[
            series("network", measured, false),
            series("Euler-Bernoulli", pick("euler_bernoulli"), true),
            series("Timoshenko", pick("timoshenko"), true),
        ],
    ))
}

/// The measured (strain, stress), the line of the fitted E through it, and
/// the material's E (and the closed form's, when there is one).
pub fn uniaxial(title: &str, scene: &Value) -> Option<String> {
    let strain = num(scene, "axial_strain")?;
    let stress = num(scene, "stress")?;
    let fitted = num(scene, "youngs_modulus")?;
    if strain == 0.0 {
        return None;
    }
    let end = 1.25 * strain;
    let line = |e: f64| vec![(0.0, 0.0), (end, e * end)];
    let mut s = vec![
        series(
            &format!("measured (E = {})", short(fitted)),
            vec![(0.0, 0.0), (strain, stress)],
            false,
        ),
        series(&format!("fitted E = {}", short(fitted)), line(fitted), true),
    ];
    for (key, label) in [("material", "material"), ("closed_form", "closed form")] {
        if let Some(e) = scene.get(key).and_then(|m| num(m, "youngs_modulus")) {
            s.push(series(&format!("{label} E = {}", short(e)), line(e), true));
        }
    }
    Some(plot(
        title,
        &Axis::linear("axial strain (1)"),
        &Axis::linear("axial stress (k0/a0)"),
        &s,
    ))
}

/// The Voigt component with the largest Kelvin strain over the window: the
/// network's against Kelvin's, pointwise and smoothed, against r.
pub fn kelvin(title: &str, scene: &Value) -> Option<String> {
    const VOIGT: [&str; 6] = ["xx", "yy", "zz", "yz", "xz", "xy"];
    let samples = scene.get("samples")?.as_array()?;
    let window = scene.get("window").and_then(Value::as_array);
    let (first, last) = match window.map(|w| w.iter().filter_map(Value::as_u64).collect::<Vec<_>>())
    {
        Some(w) if w.len() == 2 => (w[0] as usize, w[1] as usize),
        _ => (0, samples.len().saturating_sub(1)),
    };
    let inside: Vec<&Value> = samples
        .iter()
        .enumerate()
        .filter(|(i, _)| (first..=last).contains(i))
        .map(|(_, s)| s)
        .collect();
    let comp = |s: &Value, key: &str, c: usize| {
        s.get(key)?
            .as_array()?
            .get(c)?
            .as_f64()
            .filter(|x| x.is_finite())
    };
    let c = (0..6).max_by(|&a, &b| {
        let size = |c| -> f64 {
            inside
                .iter()
                .filter_map(|s| comp(s, "kelvin_strain_smoothed", c))
                .map(f64::abs)
                .sum()
        };
        size(a).total_cmp(&size(b))
    })?;
    let pick = |key: &str| -> Vec<(f64, f64)> {
        inside
            .iter()
            .filter_map(|s| Some((num(s, "r")?, comp(s, key, c)?)))
            .collect()
    };
    let measured = pick("strain");
    if measured.is_empty() {
        return None;
    }
    let name = format!("strain {} (1)", VOIGT[c]);
    Some(plot(
        title,
        &Axis::linear("r (a0)"),
        &Axis::linear(name),
        &[
            series("network", measured, false),
            series("Kelvin", pick("kelvin_strain"), true),
            series("Kelvin, smoothed", pick("kelvin_strain_smoothed"), true),
        ],
    ))
}

/// Broken springs after each step.
pub fn drying(title: &str, scene: &Value) -> Option<String> {
    let log = scene.get("log")?.as_array()?;
    let points: Vec<(f64, f64)> = log
        .iter()
        .filter_map(|s| Some((num(s, "step")?, num(s, "broken")?)))
        .collect();
    if points.is_empty() {
        return None;
    }
    Some(plot(
        title,
        &Axis::integer("drying step (count)"),
        &Axis::integer("broken springs (count)"),
        &[series("broken springs", points, false)],
    ))
}

/// A number in four significant figures.
pub fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.3e}");
    }
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_cantilever_plot_has_one_marker_per_profile_point() {
        let profile: Vec<Value> = (0..7)
            .map(|i| {
                let x = i as f64 * 0.5;
                json!({"x": x, "deflection": -x * x, "euler_bernoulli": -0.9 * x * x, "timoshenko": -x * x})
            })
            .collect();
        let svg = cantilever("t", &json!({"profile": profile})).unwrap();
        assert_eq!(svg.matches(r#"class="point""#).count(), 7);
        assert_eq!(svg.matches(r#"class="series""#).count(), 3);
        assert!(svg.contains("Timoshenko") && svg.contains("<title>t</title>"));
    }

    #[test]
    fn labels_are_escaped_and_numbers_short() {
        let svg = drying("a<b", &json!({"log": [{"step": 1, "broken": 0}]})).unwrap();
        assert!(svg.contains("<title>a&lt;b</title>"));
        assert_eq!(short(249.99999), "250.0");
        assert_eq!(short(0.0123456), "0.01235");
        assert_eq!(short(-1.5e-7), "-1.500e-7");
    }

    #[test]
    fn kelvin_picks_the_largest_component_over_the_window() {
        let samples: Vec<Value> = (1..=10)
            .map(|i| {
                let r = i as f64;
                let k = [0.0, -1.0 / (r * r), 0.1 / r, 0.0, 0.0, 0.0];
                json!({"r": r, "strain": k, "kelvin_strain": k, "kelvin_strain_smoothed": k})
            })
            .collect();
        let svg = kelvin("t", &json!({"samples": samples, "window": [2, 5]})).unwrap();
        assert!(svg.contains("strain yy"));
        assert_eq!(svg.matches(r#"class="point""#).count(), 4);
    }
}
