//! The rule every figure keeps, read back from its SVG: tick labels that
//! are nice numbers in steps of 1, 2, 2.5 or 5 times a power of ten with no
//! two equal, log axes labelled by decades, a unit in every axis label, a
//! title. Tests call [`check`] on every figure in docs/ (tests/figures.rs),
//! the dashboard's plots and the sweep plot; it reads the marks
//! [`plot`](super::plot) leaves (`class="tick x linear"`, `class="label y"`).

/// One axis's tick labels as drawn.
#[derive(Debug, PartialEq)]
pub struct Drawn {
    /// `x` or `y`.
    pub axis: String,
    pub log: bool,
    /// Each label's markup (between `<text ...>` and `</text>`).
    pub labels: Vec<String>,
}

/// The elements' contents whose start tag contains `class="{class}`.
fn texts<'a>(svg: &'a str, class: &str) -> Vec<(&'a str, &'a str)> {
    let key = format!("class=\"{class}");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find(&key) {
        let from = &rest[i..];
        let Some(close) = from.find('>') else { break };
        let Some(end) = from.find("</text>") else {
            break;
        };
        out.push((&from[..close], &from[close + 1..end]));
        rest = &from[end..];
    }
    out
}

/// The tick labels of each axis.
pub fn ticks(svg: &str) -> Vec<Drawn> {
    let mut out: Vec<Drawn> = Vec::new();
    for (tag, body) in texts(svg, "tick ") {
        let class = tag
            .split("class=\"")
            .nth(1)
            .and_then(|c| c.split('"').next())
            .unwrap_or("");
        let words: Vec<&str> = class.split_whitespace().collect();
        let (axis, log) = (
            words.get(1).copied().unwrap_or("").to_string(),
            words.get(2) == Some(&"log"),
        );
        match out.iter_mut().find(|d| d.axis == axis) {
            Some(d) => d.labels.push(body.to_string()),
            None => out.push(Drawn {
                axis,
                log,
                labels: vec![body.to_string()],
            }),
        }
    }
    out
}

/// The unescaped number in a linear tick label.
fn number(label: &str) -> Option<f64> {
    label.replace('\u{2212}', "-").parse().ok()
}

/// The exponent of a decade label `10<tspan ...>k</tspan>`.
fn decade(label: &str) -> Option<i32> {
    let rest = label.strip_prefix("10<tspan")?;
    let k = rest.split_once('>')?.1.strip_suffix("</tspan>")?;
    k.replace('\u{2212}', "-").parse().ok()
}

/// Whether `step` is 1, 2, 2.5 or 5 times a power of ten.
pub fn nice_step(step: f64) -> bool {
    if !(step.is_finite() && step > 0.0) {
        return false;
    }
    let k = (step.log10() + 1e-9).floor();
    let m = step / 10f64.powf(k);
    super::ticks::MANTISSAS.iter().any(|x| (x - m).abs() < 1e-6)
}

/// Check one axis's labels.
fn check_axis(d: &Drawn) -> Result<(), String> {
    let name = &d.axis;
    let mut seen = std::collections::HashSet::new();
    for l in &d.labels {
        if !seen.insert(l) {
            return Err(format!("axis {name}: the label {l} twice"));
        }
    }
    if d.log {
        let k: Vec<i32> = d
            .labels
            .iter()
            .map(|l| decade(l).ok_or(format!("axis {name}: {l} is not a decade 10^k")))
            .collect::<Result<_, _>>()?;
        if k.len() < 2 {
            return Err(format!("log axis {name}: fewer than two decades"));
        }
        let every = k[1] - k[0];
        // every decade, or every 2nd, 5th, 10th, 20th, ...
        let nice = every > 0 && {
            let p = 10i32.pow(every.ilog10());
            every % p == 0 && [1, 2, 5].contains(&(every / p))
        };
        if !nice || k.windows(2).any(|w| w[1] - w[0] != every) {
            return Err(format!(
                "log axis {name}: decades {k:?} not evenly 1, 2, 5, 10, ... apart"
            ));
        }
        return Ok(());
    }
    let v: Vec<f64> = d
        .labels
        .iter()
        .map(|l| number(l).ok_or(format!("axis {name}: {l} is not a number")))
        .collect::<Result<_, _>>()?;
    if v.len() < 2 {
        return Err(format!("axis {name}: fewer than two ticks"));
    }
    let step = v[1] - v[0];
    if !nice_step(step) {
        return Err(format!(
            "axis {name}: step {step} ({:?}) is not 1, 2, 2.5 or 5 x 10^k",
            d.labels
        ));
    }
    for w in v.windows(2) {
        if ((w[1] - w[0]) - step).abs() > 1e-6 * step {
            return Err(format!("axis {name}: uneven ticks {:?}", d.labels));
        }
    }
    Ok(())
}

/// Check a plot: both axes' ticks, units in both axis labels, a title.
pub fn check(svg: &str) -> Result<(), String> {
    if !svg.contains(r#"role="img""#) || !svg.contains("<title>") {
        return Err("no role=\"img\" or no <title>".into());
    }
    let drawn = ticks(svg);
    for axis in ["x", "y"] {
        let d = drawn
            .iter()
            .find(|d| d.axis == axis)
            .ok_or(format!("no tick labels on axis {axis}"))?;
        check_axis(d)?;
        let labels = texts(svg, &format!("label {axis}"));
        let [(_, label)] = labels[..] else {
            return Err(format!("axis {axis}: {} labels, not one", labels.len()));
        };
        if !(label.contains('(') && label.ends_with(')')) {
            return Err(format!(
                "axis {axis}: the label {label} names no unit in parentheses"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::{plot, Axis, Series};

    #[test]
    fn plots_pass_and_broken_figures_fail() {
        let s = [Series::data("d", vec![(1e-3, 952.35), (2.0, -45.35)])];
        let ok = plot("t", &Axis::log("t (s)"), &Axis::linear("n (count)"), &s);
        check(&ok).unwrap();
        let d = ticks(&ok);
        assert!(d[0].log && !d[1].log, "{d:?}");
        let old = ok.replace(">200<", ">199.6<");
        assert!(
            check(&old).unwrap_err().contains("uneven"),
            "{}",
            check(&old).unwrap_err()
        );
        let twice = ok.replace(">400<", ">200<");
        assert!(check(&twice).is_err());
        let unitless = ok.replace("n (count)", "n");
        assert!(check(&unitless).unwrap_err().contains("unit"));
        assert!(!nice_step(3.0) && !nice_step(0.0) && nice_step(2.5e-7) && nice_step(50.0));
    }
}
