//! The dashboard in a real browser: headless Chromium driven over WebDriver
//! (chromedriver), against the real server. Needs Debian's `chromium` and
//! `chromium-driver` (`bash .ci/run` installs them). Each test saves
//! screenshots under `target/tmp/browser/`.

mod common;

use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{json, Value};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// A chromedriver on a free port and one headless Chromium session.
struct Browser {
    driver: Child,
    client: Client,
    profile: PathBuf,
    shots: PathBuf,
}

impl Browser {
    async fn start(name: &str) -> Browser {
        for bin in [CHROMIUM, CHROMEDRIVER] {
            assert!(
                std::path::Path::new(bin).exists(),
                "{bin} is missing: install Debian's chromium and chromium-driver (bash .ci/run does)"
            );
        }
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let driver = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let profile =
            std::env::temp_dir().join(format!("msm-chromium-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        let caps = json!({
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                // the flags that keep Chromium off a closed network
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                    "--window-size=1280,1400", format!("--user-data-dir={}", profile.display())]
            }
        });
        let caps: fantoccini::wd::Capabilities = caps.as_object().unwrap().clone();
        let url = format!("http://127.0.0.1:{port}");
        let deadline = Instant::now() + Duration::from_secs(30);
        let client = loop {
            let connector = hyper_util::client::legacy::connect::HttpConnector::new();
            match ClientBuilder::new(connector)
                .capabilities(caps.clone())
                .connect(&url)
                .await
            {
                Ok(c) => break c,
                Err(e) => {
                    assert!(Instant::now() < deadline, "no WebDriver session: {e}");
                    tokio::time::sleep(Duration::from_millis(200)).await;
                }
            }
        };
        let shots = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("browser");
        std::fs::create_dir_all(&shots).unwrap();
        Browser {
            driver,
            client,
            profile,
            shots,
        }
    }

    /// Open `url`, and collect the page's script errors from then on (a
    /// failed wait prints them).
    async fn goto(&self, url: &str) {
        self.client.goto(url).await.unwrap();
        let collect = "window.__errors = []; \
            window.addEventListener('error', e => window.__errors.push(e.message)); \
            window.addEventListener('unhandledrejection', e => window.__errors.push(String(e.reason)));";
        self.client.execute(collect, vec![]).await.unwrap();
    }

    /// Evaluate `script` (a function body that returns a value) until `ok`
    /// holds for it, within `secs`.
    async fn until(
        &self,
        what: &str,
        script: &str,
        secs: u64,
        ok: impl Fn(&Value) -> bool,
    ) -> Value {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let v = self
                .client
                .execute(script, vec![])
                .await
                .unwrap_or(Value::Null);
            if ok(&v) {
                return v;
            }
            if Instant::now() > deadline {
                self.shot(&format!("failed-{}", what.replace(' ', "-")))
                    .await;
                let said = self
                    .client
                    .execute("return [...document.querySelectorAll('[role=alert], [role=status]')].map(e => e.textContent).join(' | ') + ' errors: ' + (window.__errors || []).join(' | ')", vec![])
                    .await
                    .unwrap_or(Value::Null);
                panic!("{what}: still {v} after {secs} s; the page says {said}");
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Open the submit form and start from the shipped example `name`.
    async fn choose_example(&self, s: &Server, name: &str) {
        self.goto(&s.url("/ui/submit")).await;
        self.until(
            "examples listed",
            "return document.querySelectorAll('#example option').length",
            10,
            |v| v.as_u64().unwrap_or(0) >= 10,
        )
        .await;
        let select = self.client.find(Locator::Css("#example")).await.unwrap();
        select.select_by_value(name).await.unwrap();
    }

    async fn click(&self, css: &str) {
        let e = self.client.find(Locator::Css(css)).await.unwrap();
        e.click().await.unwrap();
    }

    /// Wait until an element matching `css` is there (or, `present` false,
    /// gone).
    async fn until_present(&self, what: &str, css: &str, present: bool, secs: u64) {
        let script = format!("return document.querySelector({css:?}) !== null");
        self.until(what, &script, secs, |v| v.as_bool() == Some(present))
            .await;
    }

    /// Wait until the page's status fact reads `status`.
    async fn until_status(&self, status: &str, secs: u64) {
        let script =
            "const d = document.querySelector('[data-fact=status]'); return d ? d.textContent : ''";
        self.until(&format!("status {status}"), script, secs, |v| {
            v.as_str().is_some_and(|t| t.contains(status))
        })
        .await;
    }

    async fn text(&self, css: &str) -> String {
        let script =
            format!("const e = document.querySelector({css:?}); return e ? e.textContent : null;");
        self.client
            .execute(&script, vec![])
            .await
            .unwrap()
            .as_str()
            .unwrap_or("")
            .to_string()
    }

    async fn shot(&self, name: &str) {
        if let Ok(png) = self.client.screenshot().await {
            let _ = std::fs::write(self.shots.join(format!("{name}.png")), png);
        }
    }

    async fn close(mut self) {
        let _ = self.client.clone().close().await;
        let _ = self.driver.kill();
        let _ = self.driver.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

#[tokio::test]
async fn submit_an_example_from_the_form_and_watch_it_finish() {
    let s = Server::start(&data_dir("browser-submit"), &[]);
    let b = Browser::start("submit").await;
    // the form starts from the shipped examples; choose the cantilever
    b.choose_example(&s, "cantilever.json").await;
    b.until(
        "cantilever fields",
        "const i = document.querySelector('input[data-path=\"scenes[0].force\"]'); return i ? i.value : null",
        10,
        |v| v == "0.1",
    )
    .await;
    b.shot("submit-form").await;
    b.click("#submit").await;
    let url = b
        .until("the job page", "return location.pathname", 20, |v| {
            v.as_str().is_some_and(|p| p.starts_with("/ui/jobs/"))
        })
        .await;
    let id = url
        .as_str()
        .unwrap()
        .trim_start_matches("/ui/jobs/")
        .to_string();
    b.until(
        "progress at 100 %",
        "return document.querySelector('#overall-text').textContent",
        120,
        |v| v == "100 %",
    )
    .await;
    b.until_status("succeeded", 30).await;
    assert_eq!(
        b.client
            .execute("return document.querySelector('#overall').value", vec![])
            .await
            .unwrap(),
        json!(1)
    );
    // the results: both scenes' plots, one marker per profile point
    b.until(
        "plots",
        "return document.querySelectorAll('figure.plot svg').length",
        30,
        |v| v == 2,
    )
    .await;
    let c = reqwest::Client::new();
    let job = get_json(&c, &s.url(&format!("/jobs/{id}"))).await;
    assert_eq!(job["status"], "succeeded");
    for scene in 0..2 {
        let profile = job["result"]["scenes"][scene]["profile"]
            .as_array()
            .unwrap()
            .len();
        assert!(profile > 8);
        let script = format!(
            "return document.querySelectorAll('figure.plot[data-scene=\"{scene}\"] g.series[data-label=\"network\"] .point').length"
        );
        let points = b.client.execute(&script, vec![]).await.unwrap();
        assert_eq!(points, json!(profile), "scene {scene}");
        // and the theory curves beside it
        let script = format!(
            "return [...document.querySelectorAll('figure.plot[data-scene=\"{scene}\"] g.series')].map(g => g.dataset.label)"
        );
        assert_eq!(
            b.client.execute(&script, vec![]).await.unwrap(),
            json!(["network", "Euler-Bernoulli", "Timoshenko"])
        );
    }
    // each scene's error against theory is on the page, as the API has it
    let tip = job["result"]["scenes"][0]["error"]["tip_vs_timoshenko"]
        .as_f64()
        .unwrap();
    let errors = b.text("#scene-0 table.errors").await;
    assert!(
        errors.contains(&format!("{:+.3} %", 100.0 * tip)),
        "{errors}"
    );
    // an artifact link for each file
    let names: Vec<&str> = job["result"]["artifacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    let links = b
        .client
        .execute("return [...document.querySelectorAll('a[data-download]')].map(a => a.dataset.download)", vec![])
        .await
        .unwrap();
    assert_eq!(links, json!(names));
    b.shot("job-cantilever").await;
    b.close().await;
}

#[tokio::test]
async fn a_mesh_file_chosen_in_the_form_is_uploaded_and_its_job_runs() {
    let s = Server::start(&data_dir("browser-mesh"), &[]);
    let b = Browser::start("mesh").await;
    // the example names a local file, as msm run reads it
    b.choose_example(&s, "load-l-bracket.json").await;
    let field = |path: &str| {
        format!("const i = document.querySelector('input[data-path=\"{path}\"]'); return i ? i.value : null")
    };
    b.until("the example's file", &field("shape.file"), 10, |v| {
        v == "meshes/l-bracket.obj"
    })
    .await;
    // choosing the file uploads it, and the shape names the input
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("api/examples/meshes/l-bracket.obj");
    let input = b.client.find(Locator::Css("#mesh-file")).await.unwrap();
    input.send_keys(file.to_str().unwrap()).await.unwrap();
    b.until(
        "the upload",
        "return document.querySelector('#mesh-status').textContent",
        20,
        |v| v.as_str().is_some_and(|t| t.contains("20 triangles")),
    )
    .await;
    let id = b
        .until("shape.input", &field("shape.input"), 10, |v| {
            v.as_str().is_some_and(|t| t.starts_with("sha256:"))
        })
        .await;
    let id = id.as_str().unwrap().to_string();
    assert_eq!(
        b.client
            .execute(&field("shape.file"), vec![])
            .await
            .unwrap(),
        Value::Null
    );
    let c = reqwest::Client::new();
    let meta = get_json(&c, &s.url(&format!("/inputs/{id}"))).await;
    assert_eq!(meta["triangles"], 20, "{meta}");
    let groups = meta["groups"].to_string();
    assert!(groups.contains("clamp") && groups.contains("tip"), "{meta}");
    assert_eq!(
        std::fs::read(&file).unwrap(),
        c.get(s.url(&format!("/inputs/{id}/content")))
            .send()
            .await
            .unwrap()
            .bytes()
            .await
            .unwrap()
    );
    b.shot("submit-mesh").await;
    b.click("#submit").await;
    let url = b
        .until("the job page", "return location.pathname", 20, |v| {
            v.as_str().is_some_and(|p| p.starts_with("/ui/jobs/"))
        })
        .await;
    let job_id = url
        .as_str()
        .unwrap()
        .trim_start_matches("/ui/jobs/")
        .to_string();
    b.until_status("succeeded", 120).await;
    let job = get_json(&c, &s.url(&format!("/jobs/{job_id}"))).await;
    let r = &job["result"];
    let volume = r["mesh"]["volume"].as_f64().unwrap();
    assert!((volume - 7.0).abs() < 1e-9, "{}", r["mesh"]);
    let scene = &r["scenes"][0];
    assert_eq!(scene["kind"], "load");
    assert_eq!(scene["supports"][0]["region"], "group");
    assert!(scene["error_estimate"]["relative_error"].as_f64().unwrap() > 0.0);
    // the page shows the mesh and the scene's estimated errors
    b.until_present("the estimate", "#scene-0 table.estimate", true, 30)
        .await;
    let estimate = b.text("#scene-0 table.estimate").await;
    assert!(
        estimate.contains("strain_energy") && estimate.contains("richardson"),
        "{estimate}"
    );
    let overview = b.text("section.overview").await;
    assert!(
        overview.contains("Mesh")
            && overview.contains("clamp")
            && overview.contains("volume fraction"),
        "{overview}"
    );
    b.shot("job-mesh").await;
    b.close().await;
}

#[tokio::test]
async fn cancel_a_long_job_from_its_page() {
    let s = Server::start(&data_dir("browser-cancel"), &[]);
    let c = reqwest::Client::new();
    let (code, body) = post(&c, &s, &long_job()).await;
    assert_eq!(code, 202);
    let id = body["id"].as_str().unwrap().to_string();
    let b = Browser::start("cancel").await;
    b.goto(&s.url(&format!("/ui/jobs/{id}"))).await;
    b.until(
        "live stage",
        "return document.querySelector('#stage').textContent",
        60,
        |v| v.as_str().is_some_and(|t| t != "–"),
    )
    .await;
    b.shot("job-running").await;
    b.click("#cancel").await;
    b.until_status("canceled", 60).await;
    let job = get_json(&c, &s.url(&format!("/jobs/{id}"))).await;
    assert_eq!(job["status"], "canceled");
    // the page says why, and offers delete instead of cancel
    b.until_present("the error box", "#results .error-box", true, 20)
        .await;
    let disabled = b
        .client
        .execute("return [document.querySelector('#cancel').disabled, document.querySelector('#delete').disabled]", vec![])
        .await
        .unwrap();
    assert_eq!(disabled, json!([true, false]));
    b.shot("job-canceled").await;
    b.close().await;
}

#[tokio::test]
async fn a_refused_field_shows_its_error_beside_it() {
    let s = Server::start(&data_dir("browser-invalid"), &[]);
    let b = Browser::start("invalid").await;
    b.goto(&s.url("/ui/submit?example=cantilever.json")).await;
    let field = "input[data-path=\"network.spacing\"]";
    b.until(
        "the spacing field",
        &format!("const i = document.querySelector('{field}'); return i ? i.value : null"),
        10,
        |v| v == "0.25",
    )
    .await;
    // reach the field from the keyboard: focus it, then type
    let input = b.client.find(Locator::Css(field)).await.unwrap();
    input.clear().await.unwrap();
    input.send_keys("-1").await.unwrap();
    b.click("#submit").await;
    let message = b
        .until(
            "the field's error",
            "const e = document.querySelector('[data-error-for=\"network.spacing\"]'); return e ? e.textContent : ''",
            20,
            |v| v.as_str().is_some_and(|t| !t.is_empty()),
        )
        .await;
    // the message is the server's, on the field it names, which has focus
    let c = reqwest::Client::new();
    let mut job: Value = serde_json::from_str(&example("cantilever.json")).unwrap();
    job["network"]["spacing"] = json!(-1);
    let (code, refusal) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 422);
    assert_eq!(refusal["error"]["field"], "network.spacing");
    assert_eq!(message, refusal["error"]["message"]);
    let state = b
        .client
        .execute(
            &format!("const i = document.querySelector('{field}'); return [i.getAttribute('aria-invalid'), document.activeElement === i, location.pathname]"),
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(state, json!(["true", true, "/ui/submit"]));
    // nothing was stored
    let list = get_json(&c, &s.url("/jobs")).await;
    assert_eq!(list["total"], 0);
    b.shot("submit-refused").await;
    b.close().await;
}

#[tokio::test]
async fn the_list_follows_a_job_submitted_elsewhere() {
    let s = Server::start(&data_dir("browser-list"), &[]);
    let b = Browser::start("list").await;
    b.goto(&s.url("/")).await;
    b.until(
        "an empty list",
        "return document.querySelector('#list-status').textContent",
        10,
        |v| v.as_str().is_some_and(|t| t.starts_with("No jobs")),
    )
    .await;
    let c = reqwest::Client::new();
    let mut job: Value = serde_json::from_str(&example("uniaxial-s18.json")).unwrap();
    job["name"] = json!("submitted-by-curl");
    let (code, body) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 202);
    let id = body["id"].as_str().unwrap().to_string();
    let row = format!("tr[data-id=\"{id}\"]");
    b.until(
        "the row, finished",
        &format!("const r = document.querySelector('{row}'); return r ? r.dataset.status : null"),
        60,
        |v| v == "succeeded",
    )
    .await;
    let text = b.text(&row).await;
    assert!(
        text.contains("submitted-by-curl") && text.contains("succeeded") && text.contains("100 %"),
        "{text}"
    );
    // the filters: only failed jobs hides it
    for status in ["queued", "running", "succeeded", "canceled"] {
        b.click(&format!("#filters input[value=\"{status}\"]"))
            .await;
    }
    b.until_present("the filtered list", &row, false, 10).await;
    b.click("#filters input[value=\"succeeded\"]").await;
    b.until_present("the row again", &row, true, 10).await;
    b.shot("job-list").await;
    b.close().await;
}

#[tokio::test]
async fn the_dashboard_works_behind_a_token() {
    let token = "dashboard-token-0123456789";
    let s = Server::start(&data_dir("browser-token"), &["--token", token]);
    let c = reqwest::Client::new();
    let r = c
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .bearer_auth(token)
        .body(example("cantilever.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    // the page itself is open, its data is not
    assert_eq!(status(&c, &s.url("/")).await, 200);
    assert_eq!(
        status(&c, &s.url(&format!("/ui/fragments/jobs/{id}"))).await,
        401
    );
    // a shell only for a plain id: a crafted one cannot aim the page's
    // script (and its token) at another endpoint
    assert_eq!(status(&c, &s.url("/ui/jobs/..%2Fsweeps%2Fx")).await, 404);
    assert_eq!(status(&c, &s.url("/ui/sweeps/a%3Cb")).await, 404);
    let page = c.get(s.url("/")).send().await.unwrap();
    let csp = page.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .to_string();
    for rule in [
        "script-src 'self'",
        "form-action 'self'",
        "frame-ancestors 'none'",
        "base-uri 'none'",
    ] {
        assert!(csp.contains(rule), "{csp}");
    }
    let b = Browser::start("token").await;
    b.goto(&s.url(&format!("/ui/jobs/{id}"))).await;
    b.until(
        "the token form",
        "return document.querySelector('#token-form').hidden",
        10,
        |v| v == false,
    )
    .await;
    let input = b.client.find(Locator::Css("#token")).await.unwrap();
    input.send_keys(token).await.unwrap();
    input.send_keys("\u{E007}").await.unwrap(); // Enter
    b.until(
        "the results",
        "return document.querySelectorAll('figure.plot svg').length",
        60,
        |v| v == 2,
    )
    .await;
    b.goto(&s.url("/")).await;
    b.until_present("the list", &format!("tr[data-id=\"{id}\"]"), true, 10)
        .await;
    b.shot("behind-token").await;
    b.close().await;
}

#[tokio::test]
async fn a_sweep_from_the_json_editor_and_its_plot() {
    let s = Server::start(&data_dir("browser-sweep"), &[]);
    let b = Browser::start("sweep").await;
    // the shipped sweep in the form: its parameter names hold dots, and an
    // edited field lands in the right place of the JSON
    b.goto(&s.url("/ui/submit?example=sweeps/e-against-s.json"))
        .await;
    let seed = "input[data-path=\"parameters.network.seed[2]\"]";
    b.until_present("the sweep's fields", seed, true, 10).await;
    let input = b.client.find(Locator::Css(seed)).await.unwrap();
    input.clear().await.unwrap();
    input.send_keys("4").await.unwrap();
    let text = b
        .until(
            "the JSON follows the form",
            "return document.querySelector('#json').value",
            10,
            |v| v.as_str().is_some_and(|t| t.contains('4')),
        )
        .await;
    let edited: Value = serde_json::from_str(text.as_str().unwrap()).unwrap();
    assert_eq!(edited["parameters"]["network.seed"], json!([1, 2, 4]));
    assert_eq!(
        edited["parameters"]["network.max_distance"]["step"],
        json!(0.1)
    );
    // a smaller sweep typed into the JSON editor
    let sweep = json!({"name": "three moduli",
        "template": {"network": {"kind": "cubic", "spacing": 1}, "shape": {"kind": "box", "size": [3, 3, 6]},
            "material": {"youngs_modulus": 100}, "scenes": [{"kind": "uniaxial", "axis": "z"}]},
        "parameters": {"material.youngs_modulus": [100, 200, 300]}});
    b.click("#json-details summary").await;
    let area = b.client.find(Locator::Css("#json")).await.unwrap();
    area.clear().await.unwrap();
    area.send_keys(&sweep.to_string()).await.unwrap();
    b.click("#submit").await;
    let url = b
        .until("the sweep page", "return location.pathname", 20, |v| {
            v.as_str().is_some_and(|p| p.starts_with("/ui/sweeps/"))
        })
        .await;
    let id = url
        .as_str()
        .unwrap()
        .trim_start_matches("/ui/sweeps/")
        .to_string();
    b.until(
        "the sweep done",
        "return document.querySelector('#sweep-status').textContent",
        60,
        |v| v.as_str().is_some_and(|t| t.contains("3 succeeded")),
    )
    .await;
    // the plot: a result against the swept modulus, one marker per child
    b.until(
        "the plot",
        "return document.querySelectorAll('#sweep-plot .point').length",
        20,
        |v| v == 3,
    )
    .await;
    let axes = b
        .client
        .execute("return [document.querySelector('#plot-x').value, document.querySelector('#plot-y').value]", vec![])
        .await
        .unwrap();
    assert_eq!(axes[0], "material.youngs_modulus");
    assert!(axes[1].as_str().unwrap().starts_with("scenes.0."), "{axes}");
    let c = reqwest::Client::new();
    let api = get_json(&c, &s.url(&format!("/sweeps/{id}"))).await;
    assert_eq!(api["counts"]["succeeded"], 3);
    let rows = b
        .client
        .execute(
            "return document.querySelectorAll('#sweep-table tbody tr').length",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(rows, json!(3));
    b.shot("sweep").await;
    b.close().await;
}
