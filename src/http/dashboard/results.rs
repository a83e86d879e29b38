//! A job's results as an HTML fragment for the job page
//! (`GET /ui/fragments/jobs/{id}`, behind the token like the API): the
//! network and material, each scene's figures with its errors against theory
//! and its plots, the timings and the artifacts. Rendered from the stored
//! result JSON, so it shows exactly what `GET /jobs/{id}` returns.

use axum::extract::{Path, State};
use axum::response::{Html, IntoResponse, Response};
use maud::{html, Markup, PreEscaped};
use serde_json::Value;

use crate::http::dashboard::plots::{self, short};
use crate::http::error::ApiError;
use crate::http::jobs::record;
use crate::http::AppState;
use crate::plot::duration;
use crate::service::store::{JobRecord, Status};

/// The drying top view is inlined up to this size (a download above it).
const INLINE_SVG_BYTES: u64 = 4 << 20;

pub async fn fragment(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let rec = record(&st, &id).await?;
    let dir = st.artifacts.join(&rec.id);
    let html = tokio::task::spawn_blocking(move || render(&rec, &dir))
        .await
        .map_err(|e| ApiError::Internal(format!("rendering the results failed: {e}")))?;
    use axum::http::header;
    Ok((
        [
            (header::CACHE_CONTROL, crate::http::cache::REVALIDATE),
            // a fragment for the job page's script, inert when opened alone
            (
                header::CONTENT_SECURITY_POLICY,
                "default-src 'none'; style-src 'self'; img-src data:; frame-ancestors 'none'",
            ),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        Html(html.into_string()),
    )
        .into_response())
}

/// The fragment of a job in any state.
pub fn render(rec: &JobRecord, artifacts: &std::path::Path) -> Markup {
    let error = rec
        .error
        .as_deref()
        .and_then(|e| serde_json::from_str::<Value>(e).ok())
        .and_then(|e| e.get("error").cloned());
    let result = rec
        .result
        .as_deref()
        .and_then(|r| serde_json::from_str::<Value>(r).ok());
    html! {
        @if let Some(e) = &error {
            section.error-box role="alert" {
                h2 { "Job " (rec.status.as_str()) }
                p { strong { (text(e, "code")) } ": " (text(e, "message")) }
                @if let Some(f) = e.get("field").and_then(Value::as_str) { p { "Field: " code { (f) } } }
            }
        }
        @if error.is_none() && rec.status == Status::Canceled {
            section.error-box role="alert" {
                h2 { "Job canceled" }
                p { "It was stopped before it finished; nothing past the last stage it reached was kept." }
            }
        }
        @if let Some(r) = &result {
            (overview(r))
            @if let Some(scenes) = r.get("scenes").and_then(Value::as_array) {
                @for (i, s) in scenes.iter().enumerate() { (scene(i, s, r, artifacts)) }
            }
            (timings(r))
            (artifact_list(&rec.id, r))
        }
        @if result.is_none() && error.is_none() {
            @if rec.status == Status::Succeeded {
                p { "No result stored." }
            } @else {
                p.muted { "Results appear here when the job has finished." }
            }
        }
    }
}

fn text(v: &Value, key: &str) -> String {
    match v.get(key) {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None => String::new(),
        Some(other) => other.to_string(),
    }
}

/// A figure as the tables print it.
fn figure(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => short(x),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        Value::Bool(b) => if *b { "yes" } else { "no" }.into(),
        Value::Null => "–".into(),
        other => other.to_string(),
    }
}

/// The numbers, text and flags of an object, nested objects as `a.b`; arrays
/// of numbers up to 6 long inline, longer arrays and `skip`ped keys left out.
fn scalars(v: &Value, prefix: &str, skip: &[&str], out: &mut Vec<(String, String)>) {
    let Some(m) = v.as_object() else { return };
    for (k, x) in m {
        if prefix.is_empty() && skip.contains(&k.as_str()) {
            continue;
        }
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match x {
            Value::Object(_) => scalars(x, &key, skip, out),
            Value::Array(a) if a.len() <= 6 && a.iter().all(|e| e.is_number()) => {
                let parts: Vec<String> = a.iter().map(figure).collect();
                out.push((key, format!("[{}]", parts.join(", "))));
            }
            Value::Array(_) => {}
            _ => out.push((key, figure(x))),
        }
    }
}

fn table(caption: &str, rows: &[(String, String)], class: &str) -> Markup {
    html! {
        @if !rows.is_empty() {
            table class=(class) {
                caption { (caption) }
                tbody {
                    @for (k, v) in rows { tr { th scope="row" { (k) } td { (v) } } }
                }
            }
        }
    }
}

fn overview(r: &Value) -> Markup {
    let pick = |v: Option<&Value>, keys: &[&str]| -> Vec<(String, String)> {
        let Some(v) = v else { return vec![] };
        keys.iter()
            .filter_map(|k| v.get(*k).map(|x| (k.replace('_', " "), figure(x))))
            .collect()
    };
    let network = pick(
        r.get("network"),
        &[
            "dimension",
            "nodes",
            "springs",
            "angular_springs",
            "mean_springs_per_node",
            "characteristic_length",
            "mean_length",
            "components",
            "floppy_nodes",
            "pruned_nodes",
            "pruned_springs",
            "rigid",
        ],
    );
    let mut material = pick(
        r.get("material"),
        &[
            "youngs_modulus",
            "poisson_ratio",
            "spring_constant",
            "angular_constant",
        ],
    );
    if let Some(m) = r.pointer("/material/calibration/method") {
        material.push(("calibration".into(), figure(m)));
    }
    if let Some(t) = r.pointer("/material/theory") {
        for k in ["youngs_modulus", "poisson_ratio"] {
            if let Some(x) = t.get(k) {
                material.push((format!("theory {}", k.replace('_', " ")), figure(x)));
            }
        }
    }
    // a mesh shape: the object as read, and how the network fills it
    let mut mesh = pick(
        r.get("mesh"),
        &[
            "format",
            "triangles",
            "components",
            "volume",
            "area",
            "volume_fraction",
        ],
    );
    for k in ["groups", "pieces", "notes"] {
        if let Some(list) = r.pointer(&format!("/mesh/{k}")).and_then(Value::as_array) {
            let items: Vec<String> = list.iter().map(figure).collect();
            mesh.push((k.into(), items.join(", ")));
        }
    }
    html! {
        section.overview aria-label="Network and material" {
            (table("Network", &network, "facts"))
            (table("Material", &material, "facts"))
            @if !mesh.is_empty() { (table("Mesh", &mesh, "facts")) }
        }
    }
}

/// A load scene's error estimate (no theory knows the object): each
/// quantity's estimated relative error, the method and the networks.
fn estimate_table(s: &Value) -> Option<Markup> {
    let e = s.get("error_estimate").filter(|e| e.is_object())?;
    let mut rows: Vec<(String, String)> = e
        .get("quantities")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .map(|q| {
            let rel = q
                .get("relative_error")
                .and_then(Value::as_f64)
                .unwrap_or(f64::NAN);
            (text(q, "name"), format!("{} %", digits3(100.0 * rel)))
        })
        .collect();
    rows.push(("method".into(), text(e, "method")));
    if let Some(n) = e.get("nodes").and_then(Value::as_array) {
        let n: Vec<String> = n.iter().map(figure).collect();
        rows.push(("nodes, fine to coarse".into(), n.join(", ")));
    }
    Some(table("Estimated error", &rows, "facts estimate"))
}

/// One comparison of a scene with theory, as the errors table shows it.
struct ErrorRow {
    /// Its key in the result, dotted (`vs_target.youngs_modulus`), as the
    /// scene's `validity` names it.
    path: String,
    label: String,
    percent: String,
    value: f64,
}

/// A scene's relative errors against theory, as signed percentages: its
/// `error` object, or for the point force its deviations from Kelvin.
fn error_rows(scene: &Value) -> Vec<ErrorRow> {
    let mut rows: Vec<(String, String, f64)> = Vec::new();
    fn walk(v: &Value, prefix: &str, label: &str, rows: &mut Vec<(String, String, f64)>) {
        let Some(m) = v.as_object() else { return };
        for (k, x) in m {
            let (path, key) = if prefix.is_empty() {
                (k.clone(), k.clone())
            } else {
                (format!("{prefix}.{k}"), format!("{label} {k}"))
            };
            if let Some(f) = x.as_f64().or_else(|| x.get("mean").and_then(Value::as_f64)) {
                rows.push((path, key, f));
            } else if x.is_object() {
                walk(x, &path, &key, rows);
            }
        }
    }
    if let Some(e) = scene.get("error") {
        walk(e, "", "", &mut rows);
    }
    for (key, label) in [
        ("deviation", "vs Kelvin"),
        ("deviation_smoothed", "vs Kelvin smoothed"),
    ] {
        for q in ["strain_relative", "stress_relative"] {
            if let Some(f) = scene
                .get(key)
                .and_then(|d| d.get(q))
                .and_then(Value::as_f64)
            {
                rows.push((
                    format!("{key}.{q}"),
                    format!("{} {label}", q.trim_end_matches("_relative")),
                    f,
                ));
            }
        }
    }
    rows.into_iter()
        .map(|(path, k, v)| ErrorRow {
            path,
            label: k.replace('_', " "),
            percent: format!("{:+.3} %", 100.0 * v),
            value: v,
        })
        .collect()
}

/// The scene's conditions of validity (`validity`), as stored.
fn conditions(scene: &Value) -> Vec<&Value> {
    scene
        .get("validity")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default()
}

fn applies(c: &Value) -> bool {
    c.get("applies").and_then(Value::as_bool).unwrap_or(true)
}

/// What a condition measured and what it needs: `radius / height = 2, needs
/// >= 6`; a condition on the job's kind (no value) says it in words.
fn measured(c: &Value) -> String {
    let name = text(c, "measure");
    let Some(value) = c.get("value").and_then(Value::as_f64) else {
        return text(c, "condition");
    };
    let bound = |key: &str, sign: &str| {
        c.get(key)
            .and_then(Value::as_f64)
            .map(|b| format!("{sign} {}", digits3(b)))
    };
    let needs: Vec<String> = [bound("at_least", ">="), bound("at_most", "<=")]
        .into_iter()
        .flatten()
        .collect();
    if needs.is_empty() {
        format!("{name} = {}", digits3(value))
    } else {
        format!("{name} = {}, needs {}", digits3(value), needs.join(" and "))
    }
}

/// A number with three significant digits and no trailing zeros: `4`,
/// `3.75`, `0.0531`.
fn digits3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The first condition a comparison does not meet, if any.
fn unmet<'a>(path: &str, conditions: &[&'a Value]) -> Option<&'a Value> {
    conditions.iter().copied().find(|c| {
        !applies(c)
            && c.get("errors")
                .and_then(Value::as_array)
                .is_some_and(|e| e.iter().any(|k| k.as_str() == Some(path)))
    })
}

/// The errors table: a comparison whose theory does not apply here is shown
/// muted and says why, not as a failure.
fn errors_table(errors: &[ErrorRow], conditions: &[&Value]) -> Markup {
    html! {
        table.errors {
            caption { "Error against theory" }
            thead { tr { th scope="col" { "quantity" } th scope="col" { "relative error" } } }
            tbody {
                @for row in errors {
                    @let outside = unmet(&row.path, conditions);
                    @let within = row.value.abs() <= 0.05;
                    tr class=(if outside.is_some() { "outside" } else if within { "ok" } else { "off" }) {
                        th scope="row" { (row.label) }
                        td {
                            (row.percent) " "
                            @if let Some(c) = outside {
                                span.verdict title=(text(c, "condition")) {
                                    "(theory does not apply here: " (measured(c)) ")"
                                }
                            } @else {
                                span.verdict { (if within { "(within 5 %)" } else { "(over 5 %)" }) }
                            }
                        }
                    }
                }
            }
        }
        @if !conditions.is_empty() {
            details.conditions {
                summary { "When the theories apply" }
                ul {
                    @for c in conditions {
                        li class=(if applies(c) { "applies" } else { "outside" }) {
                            strong { (if applies(c) { "Applies" } else { "Does not apply" }) } ": "
                            (text(c, "condition"))
                            @if c.get("value").is_some_and(Value::is_number) { " (" (measured(c)) ")" }
                        }
                    }
                }
            }
        }
    }
}

fn scene(i: usize, s: &Value, r: &Value, artifacts: &std::path::Path) -> Markup {
    let kind = s.get("kind").and_then(Value::as_str).unwrap_or("scene");
    let errors = error_rows(s);
    let mut figures = Vec::new();
    scalars(
        s,
        "",
        &[
            "kind",
            "error",
            "validity",
            "solver",
            "nonlinear_solver",
            "top",
        ],
        &mut figures,
    );
    let mut solver = Vec::new();
    if let Some(sv) = s.get("solver").filter(|v| v.is_object()) {
        scalars(sv, "", &[], &mut solver);
        solver.retain(|(_, v)| v != "–");
    }
    let top = r
        .get("artifacts")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .find(|a| {
            a.get("scene").and_then(Value::as_u64) == Some(i as u64)
                && a.get("name")
                    .and_then(Value::as_str)
                    .is_some_and(|n| n.ends_with("-top.svg"))
        })
        .and_then(|a| a.get("name").and_then(Value::as_str));
    let top_svg = top.and_then(|name| {
        let path = artifacts.join(name);
        let size = std::fs::metadata(&path).ok()?.len();
        (size <= INLINE_SVG_BYTES)
            .then(|| std::fs::read_to_string(&path).ok())
            .flatten()
    });
    html! {
        section.scene id={ "scene-" (i) } data-kind=(kind) {
            h2 { "Scene " (i + 1) ": " (kind.replace('_', " ")) }
            @if !errors.is_empty() { (errors_table(&errors, &conditions(s))) }
            @if let Some(t) = estimate_table(s) { (t) }
            @if let Some(note) = s.get("error_estimate_note").and_then(Value::as_str) {
                p.note { "No error estimate: " (note) }
            }
            @for (caption, svg) in plots::scene(i, s) {
                figure.plot data-scene=(i) {
                    (PreEscaped(svg))
                    figcaption { (caption) }
                }
            }
            @if let Some(svg) = &top_svg {
                figure.plot.top-view data-scene=(i) {
                    (PreEscaped(svg))
                    figcaption { "Top view of the dried layer: broken springs drawn over the intact network." }
                }
            }
            details {
                summary { "All figures of this scene" }
                (table("Figures", &figures, "facts"))
                (table("Solver", &solver, "facts"))
            }
        }
    }
}

fn timings(r: &Value) -> Markup {
    let Some(t) = r.get("timings") else {
        return html! {};
    };
    let mut rows: Vec<(String, String)> = Vec::new();
    for k in ["build", "stats", "calibrate"] {
        if let Some(x) = t.get(k).and_then(Value::as_f64) {
            rows.push((k.into(), duration(x)));
        }
    }
    if let Some(scenes) = t.get("scenes").and_then(Value::as_array) {
        for (i, x) in scenes.iter().enumerate() {
            if let Some(x) = x.as_f64() {
                rows.push((format!("scene {}", i + 1), duration(x)));
            }
        }
    }
    if let Some(x) = t.get("total").and_then(Value::as_f64) {
        rows.push(("total".into(), duration(x)));
    }
    html! { section.timings { (table("Stage timings", &rows, "facts")) } }
}

fn artifact_list(id: &str, r: &Value) -> Markup {
    let list: Vec<&Value> = r
        .get("artifacts")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    html! {
        section.artifacts {
            h2 { "Artifacts" }
            @if list.is_empty() {
                p.muted { "This job asked for no files." }
            } @else {
                ul {
                    @for a in list {
                        @let name = text(a, "name");
                        li {
                            a href={ "/jobs/" (id) "/artifacts/" (name) } data-download=(name) { (name) }
                            " (" (bytes(a.get("bytes").and_then(Value::as_u64).unwrap_or(0))) ", scene " (a.get("scene").and_then(Value::as_u64).map_or(0, |s| s + 1)) ")"
                        }
                    }
                }
            }
        }
    }
}

fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.1} GiB", n as f64 / (1u64 << 30) as f64),
        n if n >= 1 << 20 => format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB", n as f64 / 1024.0),
        n => format!("{n} B"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn drying(radius_over_height: f64, applies: bool) -> Value {
        json!({
            "kind": "drying",
            "error": {"central_strain_vs_film": -0.369, "onset_vs_film": 0.01},
            "validity": [{
                "errors": ["central_strain_vs_film", "onset_vs_film"],
                "condition": "laterally constrained film: far from the rim",
                "measure": "radius / height",
                "value": radius_over_height,
                "at_least": 6.0,
                "at_most": null,
                "applies": applies
            }]
        })
    }

    fn rendered(s: &Value) -> String {
        scene(0, s, &json!({}), std::path::Path::new("/nonexistent")).into_string()
    }

    #[test]
    fn a_comparison_outside_its_theory_is_muted_and_says_why() {
        let html = rendered(&drying(2.0, false));
        assert!(html.contains(r#"<tr class="outside">"#), "{html}");
        assert!(!html.contains(r#"<tr class="off">"#), "{html}");
        assert!(!html.contains("(over 5 %)"), "{html}");
        assert!(
            html.contains("(theory does not apply here: radius / height = 2, needs &gt;= 6)"),
            "{html}"
        );
        assert!(html.contains("Does not apply"), "{html}");
    }

    #[test]
    fn a_comparison_inside_its_theory_is_judged_as_before() {
        let html = rendered(&drying(8.0, true));
        assert!(html.contains(r#"<tr class="off">"#), "{html}");
        assert!(
            html.contains("(over 5 %)") && html.contains("(within 5 %)"),
            "{html}"
        );
        assert!(!html.contains("does not apply here"), "{html}");
        assert!(html.contains("<strong>Applies</strong>"), "{html}");
    }

    #[test]
    fn nested_errors_are_matched_by_their_dotted_path() {
        let s = json!({
            "kind": "moduli",
            "error": {"vs_target": {"youngs_modulus": 0.2, "poisson_ratio": null},
                      "vs_closed_form": {"youngs_modulus": -0.3}},
            "validity": [{
                "errors": ["vs_target.youngs_modulus"],
                "condition": "Born moduli are affine",
                "measure": "network",
                "value": null, "at_least": null, "at_most": null,
                "applies": false
            }]
        });
        let html = rendered(&s);
        assert_eq!(html.matches(r#"<tr class="outside">"#).count(), 1, "{html}");
        assert_eq!(html.matches(r#"<tr class="off">"#).count(), 1, "{html}");
        assert!(
            html.contains("(theory does not apply here: Born moduli are affine)"),
            "{html}"
        );
    }

    #[test]
    fn measures_read_with_three_significant_digits() {
        assert_eq!(digits3(2.0), "2");
        assert_eq!(digits3(3.75), "3.75");
        assert_eq!(digits3(0.053125), "0.0531");
        assert_eq!(digits3(11.54), "11.5");
        assert_eq!(digits3(1234.6), "1235");
        assert_eq!(digits3(-0.5), "-0.5");
        assert_eq!(digits3(0.0), "0");
    }
}
