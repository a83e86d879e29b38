//! Minimal SVG line plots for the validation report (hand-written: a few lines
//! of SVG are simpler than a plotting dependency for two figures).

use std::fmt::Write;

pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Dashed line without markers (theory) or markers joined by a line (data).
    pub dashed: bool,
}

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f",
];

/// Text for XML (element text and attribute values): every label a caller
/// passes to [`plot`] goes through this when it did not write it itself.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The dash patterns of theory lines, in turn.
const DASHES: [&str; 4] = ["6 4", "2 3", "10 3 2 3", "1 6"];
/// Marker shapes of data series: circle, square, triangle, diamond.
const MARKERS: usize = 4;

/// One data marker of shape `m` at (x, y), with class `class`.
fn mark(s: &mut String, m: usize, x: f64, y: f64, c: &str, class: &str) {
    let _ = match m {
        0 => write!(
            s,
            r#"<circle class="{class}" cx="{x:.1}" cy="{y:.1}" r="2.5" fill="{c}"/>"#
        ),
        1 => write!(
            s,
            r#"<rect class="{class}" x="{:.1}" y="{:.1}" width="5" height="5" fill="{c}"/>"#,
            x - 2.5,
            y - 2.5
        ),
        2 => write!(
            s,
            r#"<polygon class="{class}" points="{x:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{c}"/>"#,
            y - 3.5,
            x - 3.2,
            y + 2.5,
            x + 3.2,
            y + 2.5
        ),
        _ => write!(
            s,
            r#"<polygon class="{class}" points="{x:.1},{:.1} {:.1},{y:.1} {x:.1},{:.1} {:.1},{y:.1}" fill="none" stroke="{c}" stroke-width="1.4"/>"#,
            y - 3.5,
            x + 3.5,
            y + 3.5,
            x - 3.5
        ),
    };
}

/// A line plot: `title`, axis labels and series, all already escaped for XML.
pub fn plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 440.0, 70.0, 210.0, 40.0, 50.0);
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        x1 = x0 + 1.0;
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let sx = |x: f64| ml + (x - x0) / (x1 - x0) * (w - ml - mr);
    let sy = |y: f64| mt + (y1 - y) / (y1 - y0) * (h - mt - mb);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" font-family="sans-serif" font-size="12"><title>{title}</title>"#
    );
    let _ = write!(
        s,
        r#"<rect width="{w}" height="{h}" fill="white"/><text x="{}" y="22" font-size="15" text-anchor="middle">{title}</text>"#,
        (w - mr + ml) / 2.0
    );
    let _ = write!(
        s,
        r#"<rect x="{ml}" y="{mt}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        w - ml - mr,
        h - mt - mb
    );
    for k in 0..=5 {
        let fx = x0 + (x1 - x0) * k as f64 / 5.0;
        let fy = y0 + (y1 - y0) * k as f64 / 5.0;
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            sx(fx),
            h - mb + 16.0,
            tick(fx)
        );
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            ml - 6.0,
            sy(fy) + 4.0,
            tick(fy)
        );
        let _ = write!(
            s,
            r##"<line x1="{ml}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/>"##,
            w - mr,
            sy(fy),
            sy(fy)
        );
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{xlabel}</text>"#,
        (w - mr + ml) / 2.0,
        h - 12.0
    );
    let _ = write!(
        s,
        r#"<text x="16" y="{:.1}" text-anchor="middle" transform="rotate(-90 16 {:.1})">{ylabel}</text>"#,
        (h - mb + mt) / 2.0,
        (h - mb + mt) / 2.0
    );
    // Told apart without colour: each theory line its own dash pattern, each
    // data series its own marker shape, both repeated in the legend.
    let (mut lines, mut data) = (0, 0);
    for (k, se) in series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let pts: Vec<String> = se
            .points
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
            .collect();
        let (dash, marker) = if se.dashed {
            lines += 1;
            (
                format!(
                    r#" stroke-dasharray="{}""#,
                    DASHES[(lines - 1) % DASHES.len()]
                ),
                None,
            )
        } else {
            data += 1;
            (String::new(), Some((data - 1) % MARKERS))
        };
        let _ = write!(
            s,
            r#"<g class="series" data-label="{}"><polyline points="{}" fill="none" stroke="{c}" stroke-width="1.6"{dash}/>"#,
            se.label,
            pts.join(" ")
        );
        if let Some(m) = marker {
            for (x, y) in &se.points {
                mark(&mut s, m, sx(*x), sy(*y), c, "point");
            }
        }
        s.push_str("</g>");
        let ly = mt + 16.0 * k as f64 + 8.0;
        let _ = write!(
            s,
            r#"<line x1="{:.1}" x2="{:.1}" y1="{ly:.1}" y2="{ly:.1}" stroke="{c}" stroke-width="2"{dash}/><text x="{:.1}" y="{:.1}">{}</text>"#,
            w - mr + 10.0,
            w - mr + 34.0,
            w - mr + 40.0,
            ly + 4.0,
            se.label
        );
        if let Some(m) = marker {
            mark(&mut s, m, w - mr + 22.0, ly, c, "key");
        }
    }
    s.push_str("</svg>\n");
    s
}

fn tick(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-2 || v.abs() >= 1e4) {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}
