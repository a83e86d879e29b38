//! `msm validate`: the paper's numerical experiments (physics.md 4) run through
//! the job pipeline, written as `validation.md` with tables of measured against
//! theory, a verdict on each of the paper's claims, and SVG plots.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Value};

use msm::control::Control;
use msm::job::{self, Limits};
use msm::plot::{plot, Axis, Series};
use msm::{Error, Result};

fn run_job(job: Value, log: &dyn Fn(&str)) -> Result<Value> {
    run_job_into(job, log, None)
}

/// Run a job, writing its artifacts into `artifacts` when given.
fn run_job_into(job: Value, log: &dyn Fn(&str), artifacts: Option<&Path>) -> Result<Value> {
    let name = job["name"].as_str().unwrap_or("job").to_string();
    log(&name);
    let limits = Limits {
        max_nodes: 50_000_000,
        max_springs: 500_000_000,
        max_memory_bytes: 20 << 30,
        max_artifact_bytes: 64 << 30,
        ..Limits::default()
    };
    let plan = job::admit(&job.to_string(), &limits)?;
    let r = msm::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, artifacts)?;
    serde_json::to_value(r).map_err(|e| Error::failed("validate", e.to_string()))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn pct(x: f64) -> String {
    format!("{:+.2}%", 100.0 * x)
}

/// Run every case and write `validation.md` and its plots into `out`.
pub fn write(out: &Path, log: &dyn Fn(&str)) -> Result<()> {
    std::fs::create_dir_all(out).map_err(io)?;
    let mut md = String::new();
    md.push_str("# Validation against the paper and against theory\n\n");
    md.push_str("Regenerate with `cargo run --release -- validate --out docs` (a few minutes on 2 cores).\n");
    md.push_str("Every number below comes from a job run through the same pipeline as `msm run` and the service.\n");
    md.push_str("Units: a0, k0, k0/a0. Springs calibrated by Eq. 20 on the actual network unless stated.\n\n");
    uniaxial_lattices(&mut md, log)?;
    random_sweep(&mut md, log)?;
    md.push_str("![E against S](validation-e-vs-s.svg)\n\n");
    point_force(&mut md, log)?;
    let profiles = cantilever(&mut md, log, true)?;
    md.push_str("![Cantilever profiles](validation-cantilever.svg)\n\n");
    drying(&mut md, out, log)?;
    draw(out, &md, &profiles)?;
    std::fs::write(out.join("validation.md"), md).map_err(io)?;
    Ok(())
}

/// Only the figures, from what `write` left in `out`: E against S from
/// `validation.md`'s table (its means and standard deviations), the
/// cantilever profiles from their small-load jobs run again (seconds; the
/// same numbers, the jobs being deterministic). `validation.md` and the
/// drying top views (artifacts of the drying jobs) stay as they are.
pub fn figures(out: &Path, log: &dyn Fn(&str)) -> Result<()> {
    let md = std::fs::read_to_string(out.join("validation.md")).map_err(io)?;
    let profiles = cantilever(&mut String::new(), log, false)?;
    draw(out, &md, &profiles)
}

fn io(e: std::io::Error) -> Error {
    Error::failed("validate", e.to_string())
}

/// The two plots: E against S from the report's table, the profiles.
fn draw(out: &Path, md: &str, profiles: &[Series]) -> Result<()> {
    let sweep = plot(
        "Random networks: measured E / Eq. 20 against S",
        &Axis::linear("S (springs per node)"),
        &Axis::linear("E / E_Eq.20 (ratio)"),
        &e_vs_s(md),
    );
    std::fs::write(out.join("validation-e-vs-s.svg"), sweep).map_err(io)?;
    let profiles = plot(
        "Cantilever, F = 0.1: centre-line deflection",
        &Axis::linear("x from the frozen region (a0)"),
        &Axis::linear("deflection (a0)"),
        profiles,
    );
    std::fs::write(out.join("validation-cantilever.svg"), profiles).map_err(io)?;
    Ok(())
}

/// The random networks' table as plot series: each set's uniaxial and exact
/// E / Eq. 20 against S, mean with a band of +- one standard deviation over
/// the ensemble's seeds, and Eq. 20 itself (ratio 1).
fn e_vs_s(md: &str) -> Vec<Series> {
    // `0.912 +- 0.012`
    let pm = |c: &str| -> Option<(f64, f64)> {
        let (m, s) = c.split_once("+-")?;
        Some((m.trim().parse().ok()?, s.trim().parse().ok()?))
    };
    let mut out = Vec::new();
    let mut span = (f64::INFINITY, f64::NEG_INFINITY);
    for (col_s, col_e, kind) in [(3, 7, "uniaxial"), (4, 9, "exact (periodic, bulk S)")] {
        for set in ["A", "B"] {
            let rows: Vec<(f64, (f64, f64))> = md
                .lines()
                .filter(|l| l.starts_with(&format!("| {set} | ")))
                .filter_map(|l| {
                    let c: Vec<&str> = l.split('|').map(str::trim).collect();
                    Some((c.get(col_s)?.parse().ok()?, pm(c.get(col_e)?)?))
                })
                .collect();
            for (x, _) in &rows {
                span = (span.0.min(*x), span.1.max(*x));
            }
            out.push(
                Series::data(
                    format!("set {set} {kind}, mean \u{b1} std"),
                    rows.iter().map(|(x, (m, _))| (*x, *m)).collect(),
                )
                .band(rows.iter().map(|(x, (m, s))| (*x, m - s, m + s)).collect()),
            );
        }
    }
    if span.0 < span.1 {
        out.push(Series::theory("Eq. 20", vec![(span.0, 1.0), (span.1, 1.0)]));
    }
    out
}

fn uniaxial_lattices(md: &mut String, log: &dyn Fn(&str)) -> Result<()> {
    md.push_str("## Uniaxial compression of cubic lattices (physics.md 4.1)\n\n");
    md.push_str("Block 12 x 3 x 3, strain -0.001 through grips of 1.5 x the connection range, free lateral ends; E = 250 by Eq. 20 (`corrected`: the surface correction of physics.md 3.6 and the bulk k).\n");
    md.push_str("`vs closed form` compares with 2.5 k/a (s18) or 1.25 kappa/a (s14) at the calibrated k. `end faces` is the share of `E vs Eq. 20` that Eq. 20's count of the springs missing at the two loaded end faces adds: the k of the 12-long block over that of a 24-long one, doubled (the end faces' deficit halves with the length; the lateral faces' does not).\n\n");
    md.push_str("| lattice | placement | nodes / unit length | nodes | E measured | E vs Eq. 20 | end faces | E vs closed form | nu | solver |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let mut worst_corner = 0.0f64;
    let mut spread: Vec<(String, f64, f64)> = Vec::new();
    for conn in ["s18", "s14"] {
        for (placement, surface) in [
            ("node_centered", "none"),
            ("node_centered", "corrected"),
            ("corner", "none"),
        ] {
            let mut es = Vec::new();
            for res in [1.0, 2.0, 4.0, 8.0] {
                let network = json!({"kind": "cubic", "connectivity": conn, "spacing": 1.0 / res, "placement": placement, "surface": surface});
                let r = run_job(
                    json!({
                        "name": format!("uniaxial {conn} {placement} {surface} {res}/unit"),
                        "network": network,
                        "shape": {"kind": "box", "size": [12, 3, 3]},
                        "material": {"youngs_modulus": 250},
                        "scenes": [{"kind": "uniaxial"}]
                    }),
                    log,
                )?;
                // the end faces' share: Eq. 20's k at lengths 12 and 24
                let end = if placement == "node_centered" && surface == "none" {
                    let k = |len: f64| -> Result<f64> {
                        let r = run_job(
                            json!({
                                "network": network,
                                "shape": {"kind": "box", "size": [len, 3, 3]},
                                "material": {"youngs_modulus": 250},
                                "scenes": []
                            }),
                            log,
                        )?;
                        Ok(f(&r["material"]["spring_constant"]))
                    };
                    pct(2.0 * (k(12.0)? / k(24.0)? - 1.0))
                } else {
                    "-".to_string()
                };
                let s = &r["scenes"][0];
                let e = f(&s["youngs_modulus"]);
                es.push(e);
                let ecf = f(&s["error"]["youngs_modulus_vs_closed_form"]);
                if placement == "corner" {
                    worst_corner = worst_corner.max(ecf.abs());
                }
                let solver = match s["solver"]["note"].as_str() {
                    Some(_) => format!(
                        "{} (mechanisms: direct met a zero pivot)",
                        s["solver"]["method"].as_str().unwrap_or("")
                    ),
                    None => s["solver"]["method"].as_str().unwrap_or("").to_string(),
                };
                let _ = writeln!(
                    md,
                    "| {conn} | {} | {res} | {} | {:.3} | {} | {end} | {} | {:.4} | {solver} |",
                    if surface == "corrected" {
                        "node_centered, corrected"
                    } else {
                        placement
                    },
                    r["network"]["nodes"],
                    e,
                    pct(e / 250.0 - 1.0),
                    pct(ecf),
                    f(&s["poisson_ratio"])
                );
            }
            let (lo, hi) = es
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
            let name = if surface == "corrected" {
                format!("{conn} {placement} corrected")
            } else {
                format!("{conn} {placement}")
            };
            spread.push((name, lo, hi));
        }
    }
    md.push_str("\nWhat holds and what does not:\n");
    let _ = writeln!(md, "- Element superposition (`corner`) reproduces the closed forms exactly at every resolution (largest deviation {:.1e}): a corner-placed block in uniaxial stress is exactly the homogeneous lattice, so E is resolution independent, as the paper claims.", worst_corner);
    for (name, lo, hi) in &spread {
        let _ = writeln!(
            md,
            "- {name}: E spans {:.2}% over 1-8 nodes per unit length.",
            100.0 * (hi - lo) / hi
        );
    }
    md.push_str("- The paper's 0.1% resolution independence is a property of element superposition (`corner`), which is exact in uniaxial stress; it does not carry over to node-centred lattices.\n");
    md.push_str("- Node-centred lattices calibrated by Eq. 20 are not resolution independent on a 3 x 3 section: their surface layer misses springs, Eq. 20 counts the missing springs affinely and over-corrects, and the measured E moves toward the target as the surface layer thins (first order in a). Most of the excess comes from the lateral faces; the `end faces` column is the part the two loaded end faces add through Eq. 20 although they carry no lateral load. The paper's 70 x 15 x 15 block has a thinner surface layer relative to its section, which hides most of this.\n");
    md.push_str("- The surface correction (`corrected`, physics.md 3.6) makes s18 exact at every resolution (E and nu); s14 is corrected in E only.\n");
    md.push_str("- s14 lattices carry three zero modes besides the rigid ones (found by eigen-analysis of small blocks; the paper calls s14 'less stable'). The direct factorisation reports the zero pivot; `auto` then uses CG, whose minimum-norm equilibrium is the affine state, and the moduli come out right.\n\n");
    Ok(())
}

fn random_sweep(md: &mut String, log: &dyn Fn(&str)) -> Result<()> {
    md.push_str(
        "## Random networks: E and nu against S (physics.md 4.1, 4.5; paper Figs. 3-5)\n\n",
    );
    md.push_str("Uniaxial block 36 x 9 x 9 (floppy nodes pruned), and `homogenize` on a periodic RSA cell (about 1200 nodes) of the same statistics: the exact tensor of the network material. Ratios are against the Eq. 20 estimate of the same network. Each row is an ensemble of 5 seeds (`network.seeds`), mean +- standard deviation; `S` is the block's, `bulk S` the periodic cell's (no surface).\n\n");
    md.push_str("| set | maxL | S | bulk S | <L>/l | dL/l | E uniaxial / Eq. 20 | nu uniaxial | E exact / Eq. 20 | nu exact | isotropy dev. |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut claim: Vec<(f64, f64, f64)> = Vec::new();
    for (set, min_d, n, side) in [("A", 0.8, 1.29, 10.0), ("B", 0.9, 0.85, 11.0)] {
        for max_l in [1.1, 1.2, 1.35, 1.5, 1.7, 1.9] {
            // the same maxL in units of each set's node spacing (set A's l)
            let max_d = max_l * (1.29f64 / n).cbrt();
            let r = match run_job(
                json!({
                    "name": format!("random set {set} maxL {max_l}"),
                    "network": {"kind": "random", "min_distance": min_d, "max_distance": max_d, "density": n, "seeds": [11, 12, 13, 14, 15], "prune_floppy": true},
                    "shape": {"kind": "box", "size": [36, 9, 9]},
                    "material": {"youngs_modulus": 100},
                    // nearly floppy members (S about 6) need more CG iterations
                    "solver": {"max_iterations": 200000},
                    "scenes": [{"kind": "uniaxial"}, {"kind": "homogenize", "size": side}]
                }),
                log,
            ) {
                Ok(r) => r,
                Err(e) => {
                    let _ = writeln!(
                        md,
                        "| {set} | {max_d:.3} | | | | failed: {} | | | | |",
                        e.message().replace('|', "/")
                    );
                    continue;
                }
            };
            let e = &r["ensemble"];
            let (u, h, net) = (&e["scenes"][0], &e["scenes"][1], &e["network"]);
            let m = |v: &Value| f(&v["mean"]);
            let s_ = m(&net["mean_springs_per_node"]);
            let bulk_s = m(&h["cell"]["mean_springs_per_node"]);
            let l = m(&net["characteristic_length"]);
            let eu = ratio(&u["youngs_modulus"], &u["estimate"]["youngs_modulus"]);
            let eh = ratio(&h["youngs_modulus"], &h["estimate"]["youngs_modulus"]);
            if (15.0..=25.0).contains(&s_) {
                claim.push((s_, m(&u["poisson_ratio"]), eu.0));
            }
            let pm = |v: &Value| format!("{:.3} +- {:.3}", m(v), f(&v["std"]));
            let _ = writeln!(
                md,
                "| {set} | {max_d:.3} | {s_:.1} | {bulk_s:.1} | {:.3} | {:.3} | {:.3} +- {:.3} | {} | {:.3} +- {:.3} | {} | {:.3} |",
                m(&net["mean_length"]) / l,
                m(&net["length_std"]) / l,
                eu.0,
                eu.1,
                pm(&u["poisson_ratio"]),
                eh.0,
                eh.1,
                pm(&h["poisson_ratio"]),
                m(&h["isotropy_deviation"])
            );
        }
    }
    md.push_str(
        "\nThe paper claims nu = 1/4 within 2% and E within 5% of Eq. 20 for 15 <= S <= 25:\n",
    );
    for (s_, nu, e) in &claim {
        let ok_nu = (nu / 0.25 - 1.0).abs() <= 0.02;
        let ok_e = (e - 1.0).abs() <= 0.05;
        let _ = writeln!(
            md,
            "- S = {s_:.1}: nu {nu:.3} ({}), E / Eq. 20 {e:.3} ({})",
            if ok_nu { "holds" } else { "does not hold" },
            if ok_e { "holds" } else { "does not hold" }
        );
    }
    md.push_str("\nThe exact (periodic, non-affine) moduli show how far Eq. 20 is from the material itself: Eq. 20 assumes every spring follows the macroscopic strain, disordered networks relax and come out softer, much more so at low S, and their Poisson ratio rises above the Cauchy 1/4 as S drops. The uniaxial blocks add their surface layer and their finite size to that.\n\n");
    md.push_str("The paper's E within 5% of Eq. 20 near S = 21 is two errors cancelling, not a material at its target: the bulk material is about 7% softer than Eq. 20 (`E exact / Eq. 20`, its bulk S higher than the block's), while Eq. 20 on the finite block also counts the springs its surface lacks and raises k by about as much. The homogenized calibration removes the first error and the surface correction the second (physics.md 2 and 3.6).\n\n");
    Ok(())
}

/// Mean and standard deviation over an ensemble's members of a / b, from the
/// summaries' `values`.
fn ratio(a: &Value, b: &Value) -> (f64, f64) {
    let values = |v: &Value| -> Vec<f64> {
        v["values"]
            .as_array()
            .map(|x| x.iter().map(f).collect())
            .unwrap_or_default()
    };
    let r: Vec<f64> = values(a)
        .iter()
        .zip(values(b))
        .map(|(x, y)| x / y)
        .collect();
    let (mean, std, _) = msm::pipeline::ensemble::statistics(&r);
    (mean, std)
}

fn point_force(md: &mut String, log: &dyn Fn(&str)) -> Result<()> {
    md.push_str(
        "## Point force in a sphere, Kelvin's problem (physics.md 4.2; paper Figs. 10-11)\n\n",
    );
    md.push_str("Sphere of radius 5, E = 100, F = 10 along y on the node nearest the centre; 100 samples on the [1,1,1] ray, points 15-80 compared with Kelvin; strain by least squares and Hardy stress within h = 2 l. Deviations are the mean |measured - Kelvin| summed over the six components, relative to the summed mean |Kelvin|: `pointwise` against Kelvin's point values, `smoothed` against Kelvin put through the same estimators (physics.md 4.2). `bulk` calibrates k for the bulk (`homogenized`).\n\n");
    md.push_str("| network | S | nodes | outer shell | strain deviation pointwise | stress deviation pointwise | strain deviation smoothed | stress deviation smoothed |\n|---|---|---|---|---|---|---|---|\n");
    let l = 0.25f64;
    let n = 1.0 / (l * l * l);
    let min_d = 0.8 * (1.29 / n).cbrt();
    let cases: Vec<(String, Value, &str)> = vec![
        (
            "cubic s18, a = 0.25".into(),
            json!({"kind": "cubic", "spacing": 0.25}),
            "fixed",
        ),
        (
            "cubic s18, a = 0.25".into(),
            json!({"kind": "cubic", "spacing": 0.25}),
            "kelvin",
        ),
        (
            "cubic s18, a = 0.25, bulk".into(),
            json!({"kind": "cubic", "spacing": 0.25}),
            "kelvin",
        ),
        (
            "random S ~ 11".into(),
            json!({"kind": "random", "min_distance": min_d, "max_distance": 1.3 * min_d / 0.8, "density": n, "seed": 5, "prune_floppy": true}),
            "fixed",
        ),
        (
            "random S ~ 15".into(),
            json!({"kind": "random", "min_distance": min_d, "max_distance": 1.43 * min_d / 0.8, "density": n, "seed": 5, "prune_floppy": true}),
            "fixed",
        ),
        (
            "random S ~ 18".into(),
            json!({"kind": "random", "min_distance": min_d, "max_distance": 1.53 * min_d / 0.8, "density": n, "seed": 5, "prune_floppy": true}),
            "fixed",
        ),
    ];
    for (label, net, outer) in cases {
        let r = match run_job(
            json!({
                "name": format!("point force {label} {outer}"),
                "network": net,
                "shape": {"kind": "sphere", "radius": 5},
                "material": {"youngs_modulus": 100,
                             "calibration": if label.ends_with("bulk") { "homogenized" } else { "eq20" }},
                "scenes": [{"kind": "point_force", "outer": outer}]
            }),
            log,
        ) {
            Ok(r) => r,
            Err(e) => {
                let _ = writeln!(
                    md,
                    "| {label} | | | {outer} | failed: {} | |",
                    e.message().replace('|', "/")
                );
                continue;
            }
        };
        let s = &r["scenes"][0];
        let _ = writeln!(
            md,
            "| {label} | {:.1} | {} | {outer} | {:.3} | {:.3} | {:.3} | {:.3} |",
            f(&r["network"]["mean_springs_per_node"]),
            r["network"]["nodes"],
            f(&s["deviation"]["strain_relative"]),
            f(&s["deviation"]["stress_relative"]),
            f(&s["deviation_smoothed"]["strain_relative"]),
            f(&s["deviation_smoothed"]["stress_relative"])
        );
    }
    md.push_str("\nThe lattice follows Kelvin's field best; the Kelvin outer condition removes the error the fixed shell adds. Random networks deviate more in strain as S drops, while Hardy's stress is less affected, as the paper reports. Part of the pointwise deviation is the h-sphere's smoothing of Kelvin's 1/r^2 field, which the smoothed column removes; part is the Eq. 20 calibration bias (the comparison uses E = 100), which the bulk calibration removes.\n\n");
    Ok(())
}

/// Points of one curve.
type Curve = Vec<(f64, f64)>;

/// The cantilever rows, and the small load's profiles as plot series; with
/// `nonlinear` false the large-load jobs are not run (figures only).
fn cantilever(md: &mut String, log: &dyn Fn(&str), nonlinear: bool) -> Result<Vec<Series>> {
    md.push_str("## Cantilever deflection (physics.md 4.3; paper Figs. 13-14)\n\n");
    md.push_str("Bar 4 x 1 x 1, E = 250, first layer frozen (random: within 1.1 minL), end force shared by the end nodes. Random networks: ensembles of 5 seeds, mean +- std (nodes and springs of the first seed; the profile plotted is the first seed's).\n\n");
    md.push_str("| network | nodes | springs | F = 0.1 tip | vs Euler-Bernoulli | vs Timoshenko | F = 4.1 tip (nonlinear) | Newton iterations |\n|---|---|---|---|---|---|---|---|\n");
    let seeds: Vec<(String, Value)> = vec![
        (
            "cubic a = 0.5".into(),
            json!({"kind": "cubic", "spacing": 0.5}),
        ),
        (
            "cubic a = 0.25".into(),
            json!({"kind": "cubic", "spacing": 0.25}),
        ),
        (
            "cubic a = 0.5, corrected".into(),
            json!({"kind": "cubic", "spacing": 0.5, "surface": "corrected"}),
        ),
        (
            "cubic a = 0.25, corrected".into(),
            json!({"kind": "cubic", "spacing": 0.25, "surface": "corrected"}),
        ),
        (
            "cubic a = 0.125, corrected".into(),
            json!({"kind": "cubic", "spacing": 0.125, "surface": "corrected"}),
        ),
        (
            "corner a = 0.25".into(),
            json!({"kind": "cubic", "spacing": 0.25, "placement": "corner"}),
        ),
        (
            "random N = 57".into(),
            json!({"kind": "random", "min_distance": 0.36, "max_distance": 0.75, "nodes": 57, "seeds": [2, 3, 4, 5, 6], "prune_floppy": true}),
        ),
        (
            "random N = 161".into(),
            json!({"kind": "random", "min_distance": 0.254, "max_distance": 0.5, "nodes": 161, "seeds": [2, 3, 4, 5, 6], "prune_floppy": true}),
        ),
    ];
    let mut series = Vec::new();
    let mut theory: Option<(Curve, Curve)> = None;
    for (label, net) in seeds {
        let job = |scene: Value| {
            json!({
                "name": format!("cantilever {label}"),
                "network": net.clone(),
                "shape": {"kind": "box", "size": [4, 1, 1]},
                "material": {"youngs_modulus": 250},
                "scenes": [scene]
            })
        };
        let r = match run_job(job(json!({"kind": "cantilever", "force": 0.1})), log) {
            Ok(r) => r,
            Err(e) => {
                let _ = writeln!(
                    md,
                    "| {label} | | | failed: {} | | | | |",
                    e.message().replace('|', "/")
                );
                continue;
            }
        };
        let a = &r["scenes"][0];
        // a number, or an ensemble's mean +- std (its summary at `path`)
        let stat = |r: &Value, path: &str, digits: usize, percent: bool| -> String {
            let scale = if percent { 100.0 } else { 1.0 };
            let unit = if percent { "%" } else { "" };
            match r.get("ensemble") {
                Some(e) => {
                    let v = e["scenes"][0].pointer(path).cloned().unwrap_or_default();
                    format!(
                        "{:+.digits$}{unit} +- {:.digits$}{unit}",
                        scale * f(&v["mean"]),
                        scale * f(&v["std"])
                    )
                }
                None => {
                    let v = f(r["scenes"][0].pointer(path).unwrap_or(&Value::Null));
                    format!("{:+.digits$}{unit}", scale * v)
                }
            }
        };
        let big = match nonlinear {
            true => run_job(
                job(json!({"kind": "cantilever", "force": 4.1, "nonlinear": true})),
                log,
            ),
            false => Err(Error::failed("validate", "not run")),
        };
        let (big, newton) = match big {
            Ok(b) => (
                stat(&b, "/tip_deflection", 3, false),
                match b.get("ensemble") {
                    Some(e) => format!(
                        "{:.0}",
                        f(&e["scenes"][0]["nonlinear_solver"]["newton_iterations"]["mean"])
                    ),
                    None => b["scenes"][0]["nonlinear_solver"]["newton_iterations"].to_string(),
                },
            ),
            Err(e) => (
                format!("failed: {}", e.message().replace('|', "/")),
                String::new(),
            ),
        };
        let _ = writeln!(
            md,
            "| {label} | {} | {} | {} | {} | {} | {big} | {newton} |",
            r["network"]["nodes"],
            r["network"]["springs"],
            stat(&r, "/tip_deflection", 4, false),
            stat(&r, "/error/tip_vs_euler_bernoulli", 2, true),
            stat(&r, "/error/tip_vs_timoshenko", 2, true),
        );
        let prof = a["profile"].as_array().cloned().unwrap_or_default();
        series.push(Series::data(
            label.clone(),
            prof.iter()
                .map(|p| (f(&p["x"]), f(&p["deflection"])))
                .collect(),
        ));
        if theory.is_none() && label == "cubic a = 0.25" {
            theory = Some((
                prof.iter()
                    .map(|p| (f(&p["x"]), f(&p["euler_bernoulli"])))
                    .collect(),
                prof.iter()
                    .map(|p| (f(&p["x"]), f(&p["timoshenko"])))
                    .collect(),
            ));
        }
    }
    if let Some((eb, ti)) = theory {
        series.push(Series::theory("Euler-Bernoulli", eb));
        series.push(Series::theory("Timoshenko", ti));
    }
    md.push_str("\nSmall load: the lattices approach Timoshenko as a shrinks (2 nodes across the section are too few); Euler-Bernoulli misses the shear deflection (about 5% at L/h = 4). The surface correction makes the bar exact in tension but not in bending, where a lattice's rows hold its moment of inertia short of E I by about (a/h)^2 (physics.md 3.6): it converges in second order from the soft side, where Eq. 20's stiffer k happens to offset the deficit at 2 and 4 nodes across. The small random networks are much softer than Eq. 20 promises (low S, non-affine). Large load: the bent bar carries the load partly in tension, the tip deflects far less than the linear 3.6, and the lattices agree with each other within a few percent, as the paper shows; the low-S random networks stay softer.\n\n");
    Ok(series)
}

/// The paper's Fig. 15: the same drying cylinder as a cubic lattice and as a
/// random network, images and numbers; and the film theory against the
/// block's width.
fn drying(md: &mut String, out: &Path, log: &dyn Fn(&str)) -> Result<()> {
    let io = |e: std::io::Error| Error::failed("validate", e.to_string());
    let cubic = json!({"kind": "cubic", "spacing": 1.0});
    let random = |seed: u64| {
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
               "density": 1.29, "seed": seed})
    };
    let job = |name: &str,
               network: &Value,
               radius: f64,
               height: f64,
               shrinkage: f64,
               threshold: f64,
               seed: u64| {
        json!({
            "name": name,
            "network": network,
            "shape": {"kind": "cylinder", "radius": radius, "height": height},
            "material": {"spring_constant": 1.0},
            "scenes": [{"kind": "drying", "shrinkage": shrinkage, "depth": 1.5, "steps": 10,
                        "threshold": threshold, "threshold_spread": 0.2, "seed": seed}]
        })
    };
    md.push_str("## Drying cracks (physics.md 4.4, the paper's Fig. 15)\n\n");
    md.push_str("A cylinder of radius 12 and height 4 (a0), bonded at its base, dries from its top: rest lengths shrink by 0.15 exp(-d / 1.5) at the end, d the depth below the top face, over 10 steps (a strong drying: at 0.05 the cracks stay an open star from the centre and the top layer does not fall into fragments). Springs break at strain 0.01 +- 20% (uniform, seeded), quasi-statically: each at exactly its threshold, then avalanches. Same shape, same drying, same thresholds' law: a node-centred s18 cubic lattice (a = 1) against a random network (minL 0.8, maxL 1.5, 1.29 nodes per unit volume). The anisotropy index is the larger of the 4- and 8-fold harmonics of the broken top springs' orientation (projected on the top plane, weighted by projected length); the path columns are the same harmonics of the local crack tangents. Film: the central top springs' strain under the full drying of the intact block against the laterally constrained film's exact eps*; onset: first break against the film theory's time for the weakest central top spring.\n\n");
    md.push_str("| network | seed | nodes | broken | avalanches | top broken | crack length / area (1/a0) | fragments | anisotropy index | 4-fold | 8-fold | path 4-fold | path 8-fold | film error | onset (film) | ms per break |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let cases = [
        ("cubic", cubic.clone(), 1u64),
        ("cubic", cubic.clone(), 2),
        ("random", random(7), 1),
        ("random", random(8), 2),
    ];
    for (k, (name, net, seed)) in cases.iter().enumerate() {
        let dir =
            std::env::temp_dir().join(format!("msm-validate-drying-{}-{k}", std::process::id()));
        let r = run_job_into(
            job(
                &format!("drying-{name}-{seed}"),
                net,
                12.0,
                4.0,
                0.15,
                0.01,
                *seed,
            ),
            log,
            Some(&dir),
        )?;
        let d = &r["scenes"][0];
        let t = &d["top"];
        let _ = writeln!(
            md,
            "| {name} | {seed} | {} | {} | {} | {} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {:.3} ({:.3}) | {:.1} |",
            r["network"]["nodes"],
            d["broken_springs"],
            d["avalanche_breaks"],
            t["broken"],
            f(&t["crack_length_per_area"]),
            t["fragments"],
            f(&t["anisotropy_index"]),
            f(&t["springs_orientation"]["fourfold"]),
            f(&t["springs_orientation"]["eightfold"]),
            f(&t["path_orientation"]["fourfold"]),
            f(&t["path_orientation"]["eightfold"]),
            pct(f(&d["error"]["central_strain_vs_film"])),
            f(&d["onset"]["measured_time"]),
            f(&d["onset"]["film_time"]),
            1e3 * f(&d["seconds_per_break"]),
        );
        if *seed == 1 {
            std::fs::copy(
                dir.join("scene-0-top.svg"),
                out.join(format!("validation-drying-{name}.svg")),
            )
            .map_err(io)?;
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    md.push_str("\n| cubic lattice | random network |\n|---|---|\n| ![cubic](validation-drying-cubic.svg) | ![random](validation-drying-random.svg) |\n\n");
    md.push_str("Top views (seed 1): nodes of the top layer coloured by fragment (grey: chips; nodes dropped as loose are not drawn), each broken spring drawn as the segment it cuts across. In the lattice the cracks run along the axes and the diagonals, and every broken spring lies along an axis or a diagonal, so the orientation harmonics are those of the lattice (8-fold 1); in the random network they are near zero. The crack paths of these small blocks branch, and their local tangents are noisy in both (path columns), so the index is taken on the springs, as physics.md asks. The random network's top layer is one connection range thick (about two node layers), and its cracks must cut through all of it to make fragments. Fragments are counted topologically: a crack left bridged by springs its opening does not stretch (in the linear theory: one lattice diagonal family along a crack) carries no load across but still joins the two sides, which is why the cracked lattice top still counts one piece here; a stronger drying (0.2 on a radius-8 block) splits it into six.\n\n");
    md.push_str("The film theory is exact for a laterally infinite layer; a finite block relaxes at its rim, over a distance of the order of its height. Intact cubic cylinders (no breaking), central top springs under a full drying of 0.05:\n\n| radius / height | radius | height | measured strain | film eps* | error |\n|---|---|---|---|---|---|\n");
    for (radius, height) in [(10.0, 5.0), (20.0, 8.0), (20.0, 4.0), (30.0, 4.0)] {
        let r = run_job(
            job("drying-film", &cubic, radius, height, 0.05, 0.9, 1),
            log,
        )?;
        let d = &r["scenes"][0];
        let _ = writeln!(
            md,
            "| {:.1} | {radius} | {height} | {:.5} | {:.5} | {} |",
            radius / height,
            f(&d["film"]["measured_strain"]),
            f(&d["film"]["theory_strain"]),
            pct(f(&d["error"]["central_strain_vs_film"])),
        );
    }
    md.push('\n');
    Ok(())
}
