//! Every figure a reader sees keeps the plot rule (`msm::plot::audit`): tick
//! labels that are nice numbers in steps of 1, 2, 2.5 or 5 times a power of
//! ten with no duplicates, log axes labelled by decades, units in the axis
//! labels. Checked on every plot in docs/ (read from the files as
//! committed), on the accuracy figures being log-log, and on the plots the
//! dashboard draws for each scene kind (the sweep plot: tests/sweeps.rs).

use msm::plot::audit;

fn docs() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs")
}

/// Every SVG in docs/: a plot (it has series) passes the audit; the others
/// are the drying top views, pictures without axes.
#[test]
fn every_plot_in_docs_has_nice_ticks_and_units() {
    let mut plots = 0;
    let mut views = 0;
    for entry in std::fs::read_dir(docs()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("svg") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let svg = std::fs::read_to_string(&path).unwrap();
        if svg.contains(r#"class="series""#) {
            audit::check(&svg).unwrap_or_else(|e| panic!("docs/{name}: {e}"));
            plots += 1;
        } else {
            assert!(
                name.starts_with("validation-drying-") && !svg.contains("class=\"tick"),
                "docs/{name}: neither a plot nor a top view"
            );
            views += 1;
        }
    }
    // five accuracy figures, E against S, the cantilever; two top views
    assert_eq!((plots, views), (7, 2));
}

#[test]
fn the_accuracy_figures_are_log_log() {
    for q in [
        "uniaxial",
        "cantilever-small",
        "cantilever-large",
        "kelvin",
        "film",
    ] {
        let svg = std::fs::read_to_string(docs().join(format!("accuracy-{q}.svg"))).unwrap();
        let drawn = audit::ticks(&svg);
        assert_eq!(drawn.len(), 2, "{q}");
        assert!(drawn.iter().all(|d| d.log), "accuracy-{q}.svg: {drawn:?}");
        assert!(svg.contains("wall time (s") && svg.contains("|error| (relative"));
    }
}

#[cfg(feature = "service")]
#[test]
fn the_dashboard_plots_of_every_scene_kind_have_nice_ticks() {
    use msm::http::dashboard::plots;
    use serde_json::{json, Value};
    let profile: Vec<Value> = (0..9)
        .map(|i| {
            let x = i as f64 * 0.45;
            json!({"x": x, "deflection": -0.0123 * x * x, "euler_bernoulli": -0.011 * x * x,
                   "timoshenko": -0.0125 * x * x})
        })
        .collect();
    let samples: Vec<Value> = (1..=12)
        .map(|i| {
            let r = 0.7 * i as f64;
            let k = [1e-4 / (r * r), -3e-4 / (r * r), 0.0, 0.0, 0.0, 0.0];
            json!({"r": r, "strain": k, "kelvin_strain": k, "kelvin_strain_smoothed": k})
        })
        .collect();
    let log: Vec<Value> = (1..=10)
        .map(|i| json!({"step": i, "broken": (i * i * 9 + 3) as f64}))
        .collect();
    let scenes = [
        json!({"kind": "cantilever", "profile": profile}),
        json!({"kind": "uniaxial", "axial_strain": -0.001, "stress": -0.2523, "youngs_modulus": 252.3,
               "material": {"youngs_modulus": 250.0}}),
        json!({"kind": "point_force", "samples": samples, "window": [1, 10]}),
        json!({"kind": "drying", "log": log}),
        // one step, nothing broken: a zero range on a count
        json!({"kind": "drying", "log": [{"step": 1, "broken": 0}]}),
    ];
    for (i, s) in scenes.iter().enumerate() {
        let figures = plots::scene(i, s);
        assert_eq!(figures.len(), 1, "{s}");
        for (_, svg) in figures {
            audit::check(&svg).unwrap_or_else(|e| panic!("{}: {e}\n{svg}", s["kind"]));
        }
    }
}
