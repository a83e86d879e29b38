//! Line plots as plain inline SVG (no script, no external reference: what
//! the dashboard's CSP allows): axes from [`ticks`](super::ticks), linear or
//! log, series told apart without colour (data by marker shape, theory by
//! dash pattern, both repeated in the legend), shaded bands for ensembles,
//! and a legend below the plot that wraps and never clips. Every text it is
//! given is escaped here.
//!
//! Machine-readable marks for tests (tests/figures.rs): tick labels carry
//! `class="tick x linear"` (axis, scale), axis labels `class="label x"`.

use std::fmt::Write;

use super::ticks::{self, Label, Scale, Ticks};
use super::xml::escape;

/// An axis: its label (with units), scale and whether it counts.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub scale: Scale,
    /// Integer quantities (counts, steps): whole-number ticks.
    pub integer: bool,
}

impl Axis {
    pub fn linear(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            scale: Scale::Linear,
            integer: false,
        }
    }
    pub fn log(label: impl Into<String>) -> Axis {
        Axis {
            scale: Scale::Log,
            ..Axis::linear(label)
        }
    }
    /// A linear axis of whole numbers.
    pub fn integer(label: impl Into<String>) -> Axis {
        Axis {
            integer: true,
            ..Axis::linear(label)
        }
    }
}

/// One curve.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// A dashed line without markers (theory), or markers joined by a line
    /// (data).
    pub dashed: bool,
    /// A shaded band (x, low, high) behind the curve: an ensemble's mean
    /// +- std, say (the label says which). On a log axis a low edge below
    /// the axis (or <= 0) is drawn at the axis.
    pub band: Vec<(f64, f64, f64)>,
    /// Per point a page its marker opens (a sweep's child), `""` for none;
    /// empty for no links.
    pub links: Vec<String>,
}

impl Series {
    /// Measured points: markers joined by a line.
    pub fn data(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            ..Series::default()
        }
    }
    /// A theory curve: a dashed line.
    pub fn theory(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            dashed: true,
            ..Series::data(label, points)
        }
    }
    /// With a link per point (see [`Series::links`]).
    pub fn links(mut self, links: Vec<String>) -> Series {
        self.links = links;
        self
    }
    /// With a band (x, low, high).
    pub fn band(mut self, band: Vec<(f64, f64, f64)>) -> Series {
        self.band = band;
        self
    }
}

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f",
];
/// The dash patterns of theory lines, in turn.
const DASHES: [&str; 4] = ["6 4", "2 3", "10 3 2 3", "1 6"];
/// Marker shapes of data series: circle, square, triangle, diamond.
const MARKERS: usize = 4;

/// Width of the figure, its plot area's height, the plot's top.
const W: f64 = 720.0;
const PH: f64 = 300.0;
const TOP: f64 = 40.0;
const RIGHT: f64 = 24.0;
/// Width of a character of 12 px sans-serif, generously.
const CHAR: f64 = 7.0;

/// One data marker of shape `m` at (x, y), with class `class` and the
/// attributes `attrs` (escaped by the caller; empty or starting with a space).
fn mark(s: &mut String, m: usize, x: f64, y: f64, c: &str, class: &str, attrs: &str) {
    let _ = match m {
        0 => write!(
            s,
            r#"<circle class="{class}"{attrs} cx="{x:.1}" cy="{y:.1}" r="3" fill="{c}"/>"#
        ),
        1 => write!(
            s,
            r#"<rect class="{class}"{attrs} x="{:.1}" y="{:.1}" width="6" height="6" fill="{c}"/>"#,
            x - 3.0,
            y - 3.0
        ),
        2 => write!(
            s,
            r#"<polygon class="{class}"{attrs} points="{x:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{c}"/>"#,
            y - 4.0,
            x - 3.7,
            y + 3.0,
            x + 3.7,
            y + 3.0
        ),
        _ => write!(
            s,
            r#"<polygon class="{class}"{attrs} points="{x:.1},{:.1} {:.1},{y:.1} {x:.1},{:.1} {:.1},{y:.1}" fill="none" stroke="{c}" stroke-width="1.4"/>"#,
            y - 4.0,
            x + 4.0,
            y + 4.0,
            x - 4.0
        ),
    };
}

/// Where a value falls on an axis, 0 to 1 (None: not drawable there).
fn unit(t: &Ticks, v: f64) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    match t.scale {
        Scale::Linear => Some((v - t.lo) / (t.hi - t.lo)),
        Scale::Log if v > 0.0 => Some((v / t.lo).log10() / (t.hi / t.lo).log10()),
        Scale::Log => None,
    }
}

fn ticks_of(axis: &Axis, values: Vec<f64>) -> Ticks {
    match axis.scale {
        Scale::Linear => ticks::linear(values, axis.integer),
        Scale::Log => ticks::log(values),
    }
}

/// A tick label's markup and its width in pixels.
fn label_markup(l: &Label) -> (String, f64) {
    match l {
        Label::Number(s) => (escape(s), s.chars().count() as f64 * CHAR),
        Label::Decade(k) => {
            let e = k.to_string().replace('-', "\u{2212}");
            let w = 2.0 * CHAR + e.chars().count() as f64 * 5.5;
            (
                format!(r#"10<tspan dy="-6" font-size="9.5">{e}</tspan>"#),
                w,
            )
        }
    }
}

/// The legend's rows: each entry's (row, x offset, lines of its label).
fn legend_layout(series: &[Series], width: f64) -> (Vec<(usize, f64, Vec<String>)>, usize) {
    const SAMPLE: f64 = 36.0;
    const GAP: f64 = 22.0;
    let max_chars = ((width - SAMPLE) / CHAR).floor().max(8.0) as usize;
    let mut out = Vec::new();
    let (mut row, mut x) = (0usize, 0.0f64);
    for se in series {
        // a label too long for a row is wrapped at spaces
        let mut lines: Vec<String> = vec![String::new()];
        for word in se.label.split(' ') {
            let last = lines.last_mut().unwrap();
            if !last.is_empty() && last.chars().count() + 1 + word.chars().count() > max_chars {
                lines.push(word.to_string());
            } else {
                if !last.is_empty() {
                    last.push(' ');
                }
                last.push_str(word);
            }
        }
        let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        let w = SAMPLE + chars as f64 * CHAR;
        if x > 0.0 && x + w > width {
            row += 1;
            x = 0.0;
        }
        let height = lines.len();
        out.push((row, x, lines));
        x += w + GAP;
        // an entry of several lines takes rows of its own
        if height > 1 {
            row += height;
            x = 0.0;
        }
    }
    let rows = out.iter().map(|(r, _, l)| r + l.len()).max().unwrap_or(0);
    (out, rows)
}

/// A line plot of `series` against axes `x` and `y`, titled `title`.
pub fn plot(title: &str, x: &Axis, y: &Axis, series: &[Series]) -> String {
    let xs = series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .map(|p| p.0)
                .chain(s.band.iter().map(|b| b.0))
        })
        .collect();
    // a log axis covers the bands' upper edges only: a lower edge at or
    // near zero (a spread as large as the mean) is clamped to the axis
    let log_y = y.scale == Scale::Log;
    let ys = series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .map(|p| p.1)
                .chain(
                    s.band
                        .iter()
                        .flat_map(move |b| if log_y { vec![b.2] } else { vec![b.1, b.2] }),
                )
        })
        .collect();
    let (tx, ty) = (ticks_of(x, xs), ticks_of(y, ys));
    let ylabels: Vec<(f64, String, f64)> = ty
        .major
        .iter()
        .map(|(v, l)| {
            let (m, w) = label_markup(l);
            (*v, m, w)
        })
        .collect();
    let widest = ylabels.iter().fold(0.0f64, |a, l| a.max(l.2));
    let ml = (40.0 + widest).max(64.0);
    let pw = W - ml - RIGHT;
    let bottom = TOP + PH;
    let sx = |v: f64| unit(&tx, v).map(|u| ml + u * pw);
    let sy = |v: f64| unit(&ty, v).map(|u| bottom - u * PH);
    let (entries, rows) = legend_layout(series, pw);
    let legend_top = bottom + 58.0;
    let h = (legend_top + 18.0 * rows as f64 + 8.0).ceil();
    let (title, xl, yl) = (escape(title), escape(&x.label), escape(&y.label));
    let mid = ml + pw / 2.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" role="img" font-family="sans-serif" font-size="12"><title>{title}</title><desc>{yl} against {xl}</desc>"#
    );
    let _ = write!(
        s,
        r#"<rect width="{W}" height="{h}" fill="white"/><text x="{mid:.1}" y="24" font-size="15" text-anchor="middle">{title}</text>"#
    );
    // grid and ticks
    for (v, l) in &tx.major {
        let Some(px) = sx(*v) else { continue };
        let (m, _) = label_markup(l);
        let scale = if tx.scale == Scale::Log {
            "log"
        } else {
            "linear"
        };
        let _ = write!(
            s,
            r##"<line x1="{px:.1}" x2="{px:.1}" y1="{TOP}" y2="{bottom}" stroke="#e4e4e4"/><line x1="{px:.1}" x2="{px:.1}" y1="{bottom}" y2="{:.1}" stroke="black"/><text class="tick x {scale}" x="{px:.1}" y="{:.1}" text-anchor="middle">{m}</text>"##,
            bottom - 6.0,
            bottom + 18.0
        );
    }
    for (v, m, _) in &ylabels {
        let Some(py) = sy(*v) else { continue };
        let scale = if ty.scale == Scale::Log {
            "log"
        } else {
            "linear"
        };
        let _ = write!(
            s,
            r##"<line x1="{ml}" x2="{:.1}" y1="{py:.1}" y2="{py:.1}" stroke="#e4e4e4"/><line x1="{ml}" x2="{:.1}" y1="{py:.1}" y2="{py:.1}" stroke="black"/><text class="tick y {scale}" x="{:.1}" y="{:.1}" text-anchor="end">{m}</text>"##,
            W - RIGHT,
            ml + 6.0,
            ml - 6.0,
            py + 4.0
        );
    }
    for v in &tx.minor {
        if let Some(px) = sx(*v) {
            let _ = write!(
                s,
                r#"<line class="minor" x1="{px:.1}" x2="{px:.1}" y1="{bottom}" y2="{:.1}" stroke="black"/>"#,
                bottom - 3.0
            );
        }
    }
    for v in &ty.minor {
        if let Some(py) = sy(*v) {
            let _ = write!(
                s,
                r#"<line class="minor" x1="{ml}" x2="{:.1}" y1="{py:.1}" y2="{py:.1}" stroke="black"/>"#,
                ml + 3.0
            );
        }
    }
    let _ = write!(
        s,
        r#"<rect x="{ml}" y="{TOP}" width="{pw}" height="{PH}" fill="none" stroke="black"/>"#
    );
    let _ = write!(
        s,
        r#"<text class="label x" x="{mid:.1}" y="{:.1}" font-size="13" text-anchor="middle">{xl}</text>"#,
        bottom + 40.0
    );
    let cy = TOP + PH / 2.0;
    let _ = write!(
        s,
        r#"<text class="label y" x="18" y="{cy:.1}" font-size="13" text-anchor="middle" transform="rotate(-90 18 {cy:.1})">{yl}</text>"#
    );
    // Told apart without colour: each theory line its own dash pattern, each
    // data series its own marker shape, both repeated in the legend.
    let styles: Vec<(&str, String, Option<usize>)> = {
        let (mut lines, mut data) = (0, 0);
        series
            .iter()
            .enumerate()
            .map(|(k, se)| {
                let c = COLORS[k % COLORS.len()];
                if se.dashed {
                    lines += 1;
                    let d = DASHES[(lines - 1) % DASHES.len()];
                    (c, format!(r#" stroke-dasharray="{d}""#), None)
                } else {
                    data += 1;
                    (c, String::new(), Some((data - 1) % MARKERS))
                }
            })
            .collect()
    };
    // bands first, under every line
    for (se, (c, _, _)) in series.iter().zip(&styles) {
        let at = |x: f64, y: f64| Some((sx(x)?, sy(y).unwrap_or(bottom).clamp(TOP, bottom)));
        let upper: Vec<(f64, f64)> = se.band.iter().filter_map(|b| at(b.0, b.2)).collect();
        let lower: Vec<(f64, f64)> = se.band.iter().filter_map(|b| at(b.0, b.1)).collect();
        if upper.len() >= 2 && upper.len() == lower.len() {
            let pts: Vec<String> = upper
                .iter()
                .chain(lower.iter().rev())
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect();
            let _ = write!(
                s,
                r#"<polygon class="band" points="{}" fill="{c}" fill-opacity="0.15" stroke="none"/>"#,
                pts.join(" ")
            );
        }
    }
    for (se, (c, dash, marker)) in series.iter().zip(&styles) {
        let _ = write!(
            s,
            r#"<g class="series" data-label="{}">"#,
            escape(&se.label)
        );
        // a line through consecutive drawable points (log axes drop <= 0)
        let mut runs: Vec<Vec<(f64, f64, usize)>> = vec![Vec::new()];
        for (i, (x, y)) in se.points.iter().enumerate() {
            match (sx(*x), sy(*y)) {
                (Some(px), Some(py)) => runs.last_mut().unwrap().push((px, py, i)),
                _ => runs.push(Vec::new()),
            }
        }
        for run in runs.iter().filter(|r| r.len() >= 2) {
            let pts: Vec<String> = run
                .iter()
                .map(|(x, y, _)| format!("{x:.1},{y:.1}"))
                .collect();
            let _ = write!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.6"{dash}/>"#,
                pts.join(" ")
            );
        }
        if let Some(m) = marker {
            // each marker's values (and link), for the dashboard's hover
            for (x, y, i) in runs.iter().flatten() {
                let (vx, vy) = se.points[*i];
                let mut attrs = format!(r#" data-x="{vx}" data-y="{vy}""#);
                if let Some(href) = se.links.get(*i).filter(|h| !h.is_empty()) {
                    let _ = write!(attrs, r#" data-href="{}""#, escape(href));
                }
                mark(&mut s, *m, *x, *y, c, "point", &attrs);
            }
        }
        s.push_str("</g>");
    }
    // the legend, below the plot
    for ((se, (c, dash, marker)), (row, dx, lines)) in series.iter().zip(&styles).zip(&entries) {
        let ly = legend_top + 18.0 * *row as f64;
        let x0 = ml + dx;
        let _ = write!(s, r#"<g class="key">"#);
        if !se.band.is_empty() {
            let _ = write!(
                s,
                r#"<rect x="{x0:.1}" y="{:.1}" width="28" height="12" fill="{c}" fill-opacity="0.15"/>"#,
                ly - 6.0
            );
        }
        let _ = write!(
            s,
            r#"<line x1="{x0:.1}" x2="{:.1}" y1="{ly:.1}" y2="{ly:.1}" stroke="{c}" stroke-width="2"{dash}/>"#,
            x0 + 28.0
        );
        if let Some(m) = marker {
            mark(&mut s, *m, x0 + 14.0, ly, c, "key", "");
        }
        for (i, line) in lines.iter().enumerate() {
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
                x0 + 36.0,
                ly + 4.0 + 18.0 * i as f64,
                escape(line)
            );
        }
        s.push_str("</g>");
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_text_is_escaped_and_the_figure_is_labelled() {
        let svg = plot(
            "a <b>",
            &Axis::linear("x & y (m)"),
            &Axis::linear("\"z\" (1)"),
            &[Series::data("<s>", vec![(0.0, 1.0), (1.0, 2.0)])],
        );
        assert!(svg.contains("<title>a &lt;b&gt;</title>"));
        assert!(svg.contains("x &amp; y (m)") && svg.contains("&quot;z&quot;"));
        assert!(svg.contains(r#"data-label="&lt;s&gt;""#));
        assert!(svg.contains(r#"role="img""#));
        assert!(!svg.contains("<s>") && !svg.contains("<script"));
    }

    #[test]
    fn the_legend_grows_the_figure_and_wraps() {
        let many: Vec<Series> = (0..12)
            .map(|i| {
                Series::data(
                    format!("series number {i} with a long name"),
                    vec![(0.0, i as f64)],
                )
            })
            .collect();
        let one = plot(
            "t",
            &Axis::linear("x (1)"),
            &Axis::linear("y (1)"),
            &many[..1],
        );
        let all = plot("t", &Axis::linear("x (1)"), &Axis::linear("y (1)"), &many);
        let height = |s: &str| -> f64 {
            let i = s.find("height=\"").unwrap() + 8;
            s[i..].split('"').next().unwrap().parse().unwrap()
        };
        assert!(height(&all) > height(&one) + 18.0 * 3.0);
        // every legend text ends inside the figure
        let (entries, rows) = legend_layout(&many, 600.0);
        assert!(rows >= 4);
        for (_, x, lines) in &entries {
            for l in lines {
                assert!(x + 36.0 + l.chars().count() as f64 * CHAR <= 600.0 + 1e-9);
            }
        }
        let long = [Series::data("word ".repeat(60), vec![(0.0, 0.0)])];
        let (entries, rows) = legend_layout(&long, 600.0);
        assert!(entries[0].2.len() > 1 && rows == entries[0].2.len());
    }

    #[test]
    fn log_axes_drop_values_they_cannot_show_and_draw_bands() {
        let s = Series::data("d (1)", vec![(1e-3, 0.0), (1e-2, 1e-4), (1e-1, 1e-5)])
            .band(vec![(1e-2, 5e-5, 2e-4), (1e-1, 1e-6, 2e-5)]);
        let svg = plot("t", &Axis::log("t (s)"), &Axis::log("e (1)"), &[s]);
        assert_eq!(svg.matches(r#"class="point""#).count(), 2);
        assert_eq!(svg.matches(r#"class="band""#).count(), 1);
        assert!(svg.contains(r#"class="tick y log""#) && svg.contains("10<tspan"));
    }
}
