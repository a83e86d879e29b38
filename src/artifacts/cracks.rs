//! The top view of a cracked layer as SVG, written by hand (a few hundred bytes
//! of markup per element; no plotting crate draws networks): the outline of the
//! top face, the layer's nodes at their displaced positions (displacements
//! magnified so the opening of the cracks shows), coloured by fragment, and
//! each crack (broken spring) drawn as the short segment it cuts across: its
//! dual, perpendicular to the spring through its midpoint.

use std::fmt::Write;

pub enum Outline {
    Circle { radius: f64 },
    Rect { min: [f64; 2], max: [f64; 2] },
}

pub struct TopView {
    pub title: String,
    pub outline: Outline,
    /// Displaced position and fragment of each node drawn.
    pub nodes: Vec<([f64; 2], Option<usize>)>,
    /// The two ends of each broken spring (undisplaced).
    pub cracks: Vec<([f64; 2], [f64; 2])>,
    /// Node dot radius (a0).
    pub dot: f64,
}

fn colour(k: usize) -> String {
    // golden-angle hues: neighbouring fragment ids get distinct colours
    let hue = (k as f64 * 137.508) % 360.0;
    format!("hsl({hue:.0},55%,62%)")
}

pub fn svg(view: &TopView) -> String {
    let (min, max) = match view.outline {
        Outline::Circle { radius } => ([-radius, -radius], [radius, radius]),
        Outline::Rect { min, max } => (min, max),
    };
    let size = 640.0;
    let pad = 0.04 * (max[0] - min[0]).max(max[1] - min[1]);
    let span = (max[0] - min[0]).max(max[1] - min[1]) + 2.0 * pad;
    let scale = size / span;
    // y up in the model, down in SVG
    let x = |v: f64| (v - min[0] + pad) * scale;
    let y = |v: f64| size - (v - min[1] + pad) * scale;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{h}" viewBox="0 0 {size} {h}">"#,
        h = size + 28.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="8" y="{}" font-family="sans-serif" font-size="14">{}</text>"#,
        size + 20.0,
        view.title
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    );
    match view.outline {
        Outline::Circle { radius } => {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="#f4f1ea" stroke="#555" stroke-width="1.5"/>"##,
                x(0.0),
                y(0.0),
                radius * scale
            );
        }
        Outline::Rect { min, max } => {
            let _ = writeln!(
                s,
                r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="#f4f1ea" stroke="#555" stroke-width="1.5"/>"##,
                x(min[0]),
                y(max[1]),
                (max[0] - min[0]) * scale,
                (max[1] - min[1]) * scale
            );
        }
    }
    let r = (view.dot * scale).max(0.6);
    let _ = writeln!(s, r#"<g stroke="none">"#);
    for (p, frag) in &view.nodes {
        let fill = frag.map(colour).unwrap_or_else(|| "#999".into());
        let _ = writeln!(
            s,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" fill="{fill}"/>"#,
            x(p[0]),
            y(p[1])
        );
    }
    let _ = writeln!(s, "</g>");
    let _ = writeln!(
        s,
        r##"<g stroke="#1b1b1b" stroke-width="{:.2}" stroke-linecap="round">"##,
        (0.12 * view.dot * scale * 3.0).max(1.0)
    );
    for (a, b) in &view.cracks {
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        // the dual segment: half the spring turned by 90 degrees either side
        let h = [-(b[1] - a[1]) * 0.5, (b[0] - a[0]) * 0.5];
        let _ = writeln!(
            s,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}"/>"#,
            x(m[0] - h[0]),
            y(m[1] - h[1]),
            x(m[0] + h[0]),
            y(m[1] + h[1])
        );
    }
    let _ = writeln!(s, "</g>\n</svg>");
    s
}
