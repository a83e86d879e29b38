//! Run time against error (docs/accuracy.md): each quantity the paper
//! checks, on each kind of network, plain and corrected, from 1 to 16 nodes
//! per unit length where the limits allow, with its wall time, peak memory
//! and error against theory (random networks: an ensemble of seeds, mean and
//! standard deviation). Writes docs/accuracy.md and one log-log plot of error against
//! time per quantity, with its Pareto front (docs/accuracy-*.svg), and prints the table.
//!
//! `cargo bench --bench accuracy` (`-- --quick`: up to 4 nodes per unit
//! length). One process per row, so each row's peak memory is its own.
//! `-- --plots`: only redraw the plots from the tables in docs/accuracy.md
//! (seconds; the full run draws them from the same tables).

mod common;

use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;

use msm::control::Control;
use msm::job::{self, Limits};
use serde_json::{json, Value};

/// Networks: (name, random?)
const VARIANTS: [(&str, bool); 5] = [
    ("node-centred, Eq. 20", false),
    ("node-centred, corrected", false),
    ("corner, Eq. 20", false),
    ("random A, Eq. 20", true),
    ("random A, homogenized + corrected", true),
];

const QUANTITIES: [&str; 5] = [
    "uniaxial E",
    "cantilever tip, small load",
    "cantilever tip, large load",
    "Kelvin strain",
    "drying film strain",
];

/// What the last run showed (hand-written: update it with the tables).
const FINDINGS: &str = "## Findings (the run of 2026-12-15)

- Uniaxial E: corner placement and the corrected node-centred lattice are exact at every resolution (round-off and 3e-5); node-centred with Eq. 20 converges in first order (+29.6% at 1 node per unit length, +1.4% at 16). Random set A with the homogenized calibration and the corrected surface is -1.0% +- 1.0% at 4 nodes per unit length (12 node spacings across), where Eq. 20 stays 8% soft.
- Cantilever, small load: node-centred with Eq. 20 crosses zero between 4 and 6 nodes across and is at -1.1% at 16 (Eq. 20's k, stiff by a term in 1/n, against a bending deficit in 1/n^2: it returns to zero only as 1/n); the corrected lattice converges in second order from the soft side (+56% at 2 nodes across, +2.1% at 8, -0.2% at 16: its rows hold E I short by about (a/h)^2, docs/physics.md 3.6); corner placement in first order from the stiff side (-48% at 1, -1.6% at 16).
- Cantilever, large load (against the extrapolated corrected tip): corrected within 2.4% from 8 nodes across, corner within 1.5% from 4.
- Kelvin strain (smoothing corrected): corrected and corner lattices reach 1.6-1.7% at 8 nodes per unit length, node-centred with Eq. 20 4.2%; random networks 16-17% at 4.
- Drying film strain: every lattice within 0.2% at every resolution (a local eigenstrain response); random networks 15-17% low (their top layer relaxes non-affinely).
- Pareto fronts: for uniaxial E the corner and corrected lattices own the front at every time; in bending, node-centred Eq. 20 is the cheapest way to about 1% (through its sign change), the corrected lattice the steady way below it.

";

/// Seeds of the random networks' ensembles.
const SEEDS: [u64; 3] = [1, 2, 3];

/// Most nodes a row may build (the rest are reported as skipped).
const MAX_NODES: f64 = 600_000.0;

/// Set A (minL 0.8, maxL 1.5 at 1.29 nodes per unit volume), in units of
/// its node spacing l = n^(-1/3): scaled to `n` nodes per unit length.
fn random_network(variant: usize, n: f64) -> Value {
    let l0 = 1.29f64.powf(-1.0 / 3.0);
    let mut net = json!({
        "kind": "random",
        "min_distance": 0.8 / l0 / n,
        "max_distance": 1.5 / l0 / n,
        "density": n * n * n,
        "seeds": SEEDS,
        "prune_floppy": true,
    });
    if variant == 4 {
        net["surface"] = json!("corrected");
    }
    net
}

fn network(variant: usize, n: f64) -> Value {
    match variant {
        0 => json!({"kind": "cubic", "spacing": 1.0 / n}),
        1 => json!({"kind": "cubic", "spacing": 1.0 / n, "surface": "corrected"}),
        2 => json!({"kind": "cubic", "spacing": 1.0 / n, "placement": "corner"}),
        _ => random_network(variant, n),
    }
}

/// The job of a row and its node count bound (volume times n^3).
fn job(variant: usize, quantity: usize, n: f64) -> (Value, f64) {
    let calibration = if variant == 4 { "homogenized" } else { "eq20" };
    let (shape, e, scene, volume) = match quantity {
        0 => (
            json!({"kind": "box", "size": [12, 3, 3]}),
            250.0,
            json!({"kind": "uniaxial"}),
            108.0,
        ),
        1 | 2 => (
            json!({"kind": "box", "size": [4, 1, 1]}),
            250.0,
            if quantity == 1 {
                json!({"kind": "cantilever", "force": 0.1})
            } else {
                json!({"kind": "cantilever", "force": 4.1, "nonlinear": true})
            },
            4.0,
        ),
        3 => (
            json!({"kind": "sphere", "radius": 5}),
            100.0,
            json!({"kind": "point_force", "outer": "kelvin"}),
            523.6,
        ),
        _ => (
            // radius / height 7.5: the rim's relaxation leaves the centre
            // within 0.3% of the film (docs/validation.md)
            json!({"kind": "cylinder", "radius": 15, "height": 2}),
            100.0,
            // thresholds out of reach: the film check on the intact block
            json!({"kind": "drying", "shrinkage": 0.05, "depth": 0.5, "steps": 1,
                   "threshold": 0.9, "base_depth": 0.5}),
            1413.7,
        ),
    };
    let job = json!({
        "network": network(variant, n),
        "shape": shape,
        "material": {"youngs_modulus": e, "calibration": calibration},
        "scenes": [scene],
    });
    (job, volume * n * n * n)
}

/// The row's error against theory, from one member's scene result (the
/// large-load cantilever: its tip against `reference`).
fn error(quantity: usize, scene: &Value, reference: f64) -> f64 {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    match quantity {
        0 => f(&scene["youngs_modulus"]) / 250.0 - 1.0,
        1 => f(&scene["error"]["tip_vs_timoshenko"]),
        2 => f(&scene["tip_deflection"]) / reference - 1.0,
        3 => f(&scene["deviation_smoothed"]["strain_relative"]),
        _ => f(&scene["error"]["central_strain_vs_film"]),
    }
}

/// The large-load reference: Richardson's extrapolation of the corrected
/// lattice's tips at 8 and 16 nodes per unit length (its error is second
/// order in the spacing, physics.md 3.6).
fn large_load_reference() -> f64 {
    let tip = |n: f64| {
        let (j, _) = job(1, 2, n);
        let r = run_job(&j);
        r["scenes"][0]["tip_deflection"].as_f64().unwrap()
    };
    let (t8, t16) = (tip(8.0), tip(16.0));
    (4.0 * t16 - t8) / 3.0
}

fn run_job(job: &Value) -> Value {
    let limits = Limits {
        max_memory_bytes: 20 << 30,
        ..Limits::default()
    };
    let plan = job::admit(&job.to_string(), &limits).unwrap();
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&|_| {}, &cancel);
    serde_json::to_value(msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, None).unwrap()).unwrap()
}

/// One row, in this process: `ROW variant quantity n nodes seconds peak
/// mean std` on one line.
fn case(arg: &str) {
    let parts: Vec<&str> = arg.split(':').collect();
    let (variant, quantity, n, reference): (usize, usize, f64, f64) = (
        parts[0].parse().unwrap(),
        parts[1].parse().unwrap(),
        parts[2].parse().unwrap(),
        parts[3].parse().unwrap(),
    );
    let (j, _) = job(variant, quantity, n);
    let t = std::time::Instant::now();
    let r = run_job(&j);
    let seconds = t.elapsed().as_secs_f64();
    let errors: Vec<f64> = match r.get("ensemble") {
        Some(e) => {
            // each member's scene, rebuilt from the summary's values
            let members = e["seeds"].as_array().unwrap().len();
            (0..members)
                .map(|m| error(quantity, &member(&e["scenes"][0], m), reference))
                .collect()
        }
        None => vec![error(quantity, &r["scenes"][0], reference)],
    };
    let k = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / k;
    let std = if errors.len() > 1 {
        (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt()
    } else {
        0.0
    };
    println!(
        "ROW\t{variant}\t{quantity}\t{n}\t{}\t{seconds:.3}\t{:.0}\t{mean:e}\t{std:e}",
        r["network"]["nodes"],
        common::peak_rss_mib()
    );
}

/// Member `m` of an ensemble summary: every `{mean, values}` replaced by
/// its m-th value.
fn member(summary: &Value, m: usize) -> Value {
    match summary {
        Value::Object(o) if o.contains_key("values") && o.contains_key("mean") => {
            o["values"][m].clone()
        }
        Value::Object(o) if o.len() == 1 && o.contains_key("values") => o["values"][m].clone(),
        Value::Object(o) => {
            Value::Object(o.iter().map(|(k, v)| (k.clone(), member(v, m))).collect())
        }
        Value::Array(a) => Value::Array(a.iter().map(|v| member(v, m)).collect()),
        v => v.clone(),
    }
}

struct Row {
    variant: usize,
    quantity: usize,
    n: f64,
    nodes: f64,
    seconds: f64,
    peak: f64,
    mean: f64,
    std: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        case(&args[i + 1]);
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    if args.iter().any(|a| a == "--plots") {
        let md = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
        draw(&dir, &md);
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let resolutions: &[f64] = if quick {
        &[1.0, 2.0, 4.0]
    } else {
        &[1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0]
    };
    eprintln!("large-load reference ...");
    let reference = large_load_reference();
    eprintln!("reference tip {reference:.6}");
    let exe = std::env::current_exe().unwrap();
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for (q, quantity) in QUANTITIES.iter().enumerate() {
        for (v, (name, random)) in VARIANTS.iter().enumerate() {
            for &n in resolutions {
                let (_, nodes) = job(v, q, n);
                // random rows: ensembles, at 1, 2 and 4 nodes per unit length
                if nodes > MAX_NODES || (*random && ![1.0, 2.0, 4.0].contains(&n)) {
                    skipped.push(format!("{} / {name} / {n}", quantity));
                    continue;
                }
                eprintln!("{} / {name} / n = {n}", quantity);
                let out = std::process::Command::new(&exe)
                    .args(["--case", &format!("{v}:{q}:{n}:{reference}")])
                    .output()
                    .unwrap();
                let text = String::from_utf8_lossy(&out.stdout);
                let Some(line) = text.lines().find(|l| l.starts_with("ROW\t")) else {
                    let why = String::from_utf8_lossy(&out.stderr);
                    let why = why
                        .lines()
                        .rev()
                        .find(|l| !l.trim().is_empty())
                        .unwrap_or("");
                    skipped.push(format!("{} / {name} / {n}: failed ({why})", quantity));
                    continue;
                };
                let f: Vec<&str> = line.split('\t').collect();
                rows.push(Row {
                    variant: v,
                    quantity: q,
                    n,
                    nodes: f[4].parse().unwrap_or(f64::NAN),
                    seconds: f[5].parse().unwrap(),
                    peak: f[6].parse().unwrap(),
                    mean: f[7].parse().unwrap(),
                    std: f[8].parse().unwrap(),
                });
            }
        }
    }
    let md = report(&rows, &skipped, reference, quick);
    print!("{md}");
    print!("{}", model(&rows));
    if !quick {
        std::fs::write(dir.join("accuracy.md"), &md).unwrap();
        draw(&dir, &md);
    }
}

/// The plots of docs/accuracy.md, from its tables.
fn draw(dir: &std::path::Path, md: &str) {
    let rows = table_rows(md);
    for q in 0..QUANTITIES.len() {
        std::fs::write(dir.join(svg_name(q)), svg(&rows, q)).unwrap();
    }
}

/// The rows of the tables `report` writes (seconds to 0.01, errors to
/// 0.001%), read back: the one source of the plots.
fn table_rows(md: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut quantity = None;
    for line in md.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            quantity = QUANTITIES.iter().position(|q| *q == h);
            continue;
        }
        let c: Vec<&str> = line.split('|').map(str::trim).collect();
        let (Some(q), 9) = (quantity, c.len()) else {
            continue;
        };
        let Some(variant) = VARIANTS.iter().position(|(name, _)| *name == c[1]) else {
            continue;
        };
        let percent = |s: &str| s.trim_end_matches('%').parse::<f64>().map(|x| x / 100.0);
        let (Ok(n), Ok(seconds), Ok(mean)) = (c[2].parse(), c[4].parse(), percent(c[6])) else {
            continue;
        };
        rows.push(Row {
            variant,
            quantity: q,
            n,
            nodes: c[3].parse().unwrap_or(f64::NAN),
            seconds,
            peak: c[5].parse().unwrap_or(f64::NAN),
            mean,
            std: percent(c[7]).unwrap_or(0.0),
        });
    }
    rows
}

fn report(rows: &[Row], skipped: &[String], reference: f64, quick: bool) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Accuracy: run time against error\n\n\
         Generated by `cargo bench --bench accuracy`{} (one process per row; wall time of the whole job, \
         build and calibration included; peak resident memory of the row's process). \
         Errors are against theory: uniaxial E against the target (12 x 3 x 3, E = 250); the \
         cantilever (4 x 1 x 1, E = 250) at F = 0.1 against Timoshenko, at F = 4.1 (nonlinear) \
         against the corrected lattice's tip extrapolated from 8 and 16 nodes per unit length \
         ({reference:.5}, Richardson, second order); Kelvin's strain in a sphere of radius 5 \
         (the `kelvin` shell), the deviation against Kelvin through the same smoothing \
         (docs/physics.md 4.2); the drying film strain (a cylinder of radius 15 and height 2, \
         shrinkage 0.05, depth 0.5) against the laterally constrained film. Random networks: \
         set A scaled to n nodes per unit length (min_distance 0.87 l, max_distance 1.63 l, \
         l = 1/n), an ensemble of seeds {:?}, mean +- std of the error.\n\n\
         These rows are the error model of `accuracy` targets (`src/job/accuracy/model.rs`, `MODEL`: \
         nodes across each scene's length scale and |error|, random networks |mean| + std); the \
         bench prints them as Rust after the tables, to paste there when the physics changes.\n",
        if quick { " -- --quick" } else { "" },
        SEEDS
    );
    md.push_str(FINDINGS);
    for (q, quantity) in QUANTITIES.iter().enumerate() {
        let _ = writeln!(
            md,
            "## {quantity}\n\n![{quantity}: error against time]({})\n",
            svg_name(q)
        );
        let _ = writeln!(
            md,
            "| network | nodes per unit length | nodes | seconds | peak MiB | error | std |\n|---|---|---|---|---|---|---|"
        );
        for r in rows.iter().filter(|r| r.quantity == q) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} | {:.0} | {:+.3}% | {} |",
                VARIANTS[r.variant].0,
                r.n,
                r.nodes,
                r.seconds,
                r.peak,
                100.0 * r.mean,
                if VARIANTS[r.variant].1 {
                    format!("{:.3}%", 100.0 * r.std)
                } else {
                    "-".into()
                }
            );
        }
        let _ = writeln!(md);
    }
    if !skipped.is_empty() {
        let _ = writeln!(
            md,
            "Not run (over {MAX_NODES} nodes, random networks past 4 nodes per unit length, or failed):\n"
        );
        for s in skipped {
            let _ = writeln!(md, "- {s}");
        }
    }
    md
}

/// The rows as `job::accuracy::MODEL` curves: nodes across each scene's
/// length scale (the bench shape's: 3, 1, 1, 5, 0.5) and |error| (random
/// networks: |mean| + std, the ensemble's spread counted against them).
fn model(rows: &[Row]) -> String {
    let classes = [
        "cubic node_centered eq20",
        "cubic node_centered corrected",
        "cubic corner",
        "random set A eq20",
        "random set A corrected homogenized",
    ];
    let scenes = [
        "uniaxial",
        "cantilever",
        "cantilever_large",
        "point_force",
        "drying",
    ];
    let scale = [3.0, 1.0, 1.0, 5.0, 0.5];
    let mut out = String::from("\n// job::accuracy::MODEL\n");
    for (v, class) in classes.iter().enumerate() {
        for (q, scene) in scenes.iter().enumerate() {
            let points: Vec<String> = rows
                .iter()
                .filter(|r| r.variant == v && r.quantity == q && r.mean.is_finite())
                .map(|r| {
                    format!(
                        "({:?}, {:.3e})",
                        r.n * scale[q],
                        (r.mean.abs() + r.std).max(1e-12)
                    )
                })
                .collect();
            if !points.is_empty() {
                let _ = writeln!(
                    out,
                    "    Curve {{ network: {class:?}, scene: {scene:?}, points: &[{}] }},",
                    points.join(", ")
                );
            }
        }
    }
    out
}

/// Log-log error against time for one quantity: each network's rows from
/// coarse to fine (random networks: |mean| with a band of +- std over the
/// seeds, down to the axis where the std exceeds the mean), and the Pareto
/// front (the rows no other row beats in both time and error). What the
/// tables round to zero is drawn at half their last digit: 0.005 s, an
/// error of 5e-6.
fn svg(rows: &[Row], q: usize) -> String {
    use msm::plot::{plot, Axis, Series};
    const SECONDS_FLOOR: f64 = 0.005;
    const ERROR_FLOOR: f64 = 5e-6;
    let x = |r: &Row| r.seconds.max(SECONDS_FLOOR);
    let point = |r: &&Row| (x(r), r.mean.abs().max(ERROR_FLOOR));
    let of_q: Vec<&Row> = rows.iter().filter(|r| r.quantity == q).collect();
    let mut series: Vec<Series> = VARIANTS
        .iter()
        .enumerate()
        .map(|(v, (name, random))| {
            let mine: Vec<&Row> = of_q.iter().copied().filter(|r| r.variant == v).collect();
            let points = mine.iter().map(point).collect();
            if *random {
                Series::data(format!("{name} (|mean| \u{b1} std)"), points).band(
                    mine.iter()
                        .map(|r| {
                            let m = r.mean.abs();
                            (x(r), m - r.std, (m + r.std).max(ERROR_FLOOR))
                        })
                        .collect(),
                )
            } else {
                Series::data(*name, points)
            }
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    let mut front: Vec<(f64, f64)> = of_q.iter().map(point).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut best = f64::INFINITY;
    front.retain(|p| {
        let keep = p.1 < best;
        best = best.min(p.1);
        keep
    });
    series.push(Series::theory("Pareto front", front));
    plot(
        &format!("{}: error against wall time", QUANTITIES[q]),
        &Axis::log("wall time (s, floor 0.005)"),
        &Axis::log("|error| (relative, floor 5e-6)"),
        &series,
    )
}

/// The file name of a quantity's plot.
fn svg_name(q: usize) -> String {
    format!(
        "accuracy-{}.svg",
        [
            "uniaxial",
            "cantilever-small",
            "cantilever-large",
            "kelvin",
            "film"
        ][q]
    )
}
