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

/// How a browser session draws WebGL.
#[derive(Clone, Copy, PartialEq)]
enum Gl {
    /// `--disable-gpu`, as the tests of the 2D pages run.
    None,
    /// Software WebGL (SwiftShader through ANGLE): the 3D view's tests.
    SwiftShader,
    /// No WebGL at all: the page must say so and keep the rest.
    Off,
}

impl Gl {
    fn flags(self) -> &'static [&'static str] {
        match self {
            Gl::None => &["--disable-gpu"],
            Gl::SwiftShader => &[
                "--use-gl=angle",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--ignore-gpu-blocklist",
            ],
            Gl::Off => &["--disable-gpu", "--disable-webgl", "--disable-3d-apis"],
        }
    }
}

/// A chromedriver on a free port and one headless Chromium session.
struct Browser {
    driver: Child,
    client: Client,
    profile: PathBuf,
    shots: PathBuf,
}

impl Browser {
    async fn start(name: &str) -> Browser {
        Browser::start_with(name, Gl::None).await
    }

    /// [`Browser::start`] with WebGL as `gl` says: none (the GPU off, as the
    /// other tests run), software WebGL through SwiftShader, or WebGL off.
    async fn start_with(name: &str, gl: Gl) -> Browser {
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
        // the flags that keep Chromium off a closed network, and WebGL's
        let mut args: Vec<String> = [
            "--headless=new",
            "--no-sandbox",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--window-size=1280,1400",
        ]
        .iter()
        .chain(gl.flags())
        .map(|a| a.to_string())
        .collect();
        args.push(format!("--user-data-dir={}", profile.display()));
        let caps = json!({
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": args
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
    let b = Browser::start_with("mesh", Gl::SwiftShader).await;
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
    // the 3D view draws the mesh translucent around the network, and its
    // box takes it away
    b.until(
        "the 3D view",
        "const v = window.msmView; return v && v.ready ? v.viewers.length : -1",
        60,
        |v| v.as_i64().unwrap_or(-1) >= 1,
    )
    .await;
    let surface = b
        .eval("const v = window.msmView.viewers[0]; return [v.h.surface, !!v.surface]")
        .await;
    assert_eq!(surface[0]["triangles"], 20, "{surface}");
    assert_eq!(surface[1], true, "{surface}");
    let with = b.settled().await;
    b.eval("document.querySelector('#view3d').scrollIntoView()")
        .await;
    b.shot("view-mesh").await;
    b.click("#view0-surface").await;
    b.until(
        "the pixels without the surface",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != with,
    )
    .await;
    b.no_errors().await;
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
    // hovering a marker shows its values; a click opens its child
    use fantoccini::actions::InputSource;
    let second = b
        .client
        .find(Locator::Css("#sweep-plot .point:nth-of-type(2)"))
        .await;
    let marker = match second {
        Ok(m) => m,
        Err(_) => b
            .client
            .find(Locator::Css("#sweep-plot .point"))
            .await
            .unwrap(),
    };
    let (x, href) = (
        marker.attr("data-x").await.unwrap().unwrap(),
        marker.attr("data-href").await.unwrap().unwrap(),
    );
    let child = api["children"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["parameters"]["material.youngs_modulus"].as_f64() == x.parse().ok())
        .unwrap_or_else(|| panic!("no child at {x}: {api}"));
    assert_eq!(href, format!("/ui/jobs/{}", child["id"].as_str().unwrap()));
    b.client
        .perform_actions(fantoccini::actions::MouseActions::new("mouse".into()).then(
            fantoccini::actions::PointerAction::MoveToElement {
                element: marker.clone(),
                duration: None,
                x: 2.0,
                y: 1.0,
            },
        ))
        .await
        .unwrap();
    let tip = b
        .until(
            "the hover tip",
            "const t = document.querySelector('#plot-tip'); return t && !t.hidden ? t.textContent : ''",
            10,
            |v| v.as_str().is_some_and(|t| !t.is_empty()),
        )
        .await;
    let tip = tip.as_str().unwrap();
    assert!(
        tip.contains(&format!("material.youngs_modulus (job units) = {x}")),
        "{tip}"
    );
    assert!(tip.contains("click to open"), "{tip}");
    b.shot("sweep-hover").await;
    b.client
        .perform_actions(
            fantoccini::actions::MouseActions::new("mouse".into())
                .then(fantoccini::actions::PointerAction::Down {
                    button: fantoccini::actions::MOUSE_BUTTON_LEFT,
                })
                .then(fantoccini::actions::PointerAction::Up {
                    button: fantoccini::actions::MOUSE_BUTTON_LEFT,
                }),
        )
        .await
        .unwrap();
    b.until("the child's page", "return location.pathname", 20, |v| {
        v.as_str() == Some(href.as_str())
    })
    .await;
    b.close().await;
}

/// Post `body` and wait for the job to succeed; its id.
async fn finished_job(c: &reqwest::Client, s: &Server, body: &str) -> String {
    let (code, accepted) = post(c, s, body).await;
    assert_eq!(code, 202, "{accepted}");
    let id = accepted["id"].as_str().unwrap().to_string();
    wait_status(c, s, &id, "succeeded", 120).await;
    id
}

impl Browser {
    /// Open job `id`'s page and wait until its 3D views (`count`) have drawn
    /// something.
    async fn open_views(&self, s: &Server, id: &str, count: usize) {
        self.goto(&s.url(&format!("/ui/jobs/{id}"))).await;
        self.until(
            "the 3D views",
            "const v = window.msmView; return v && v.ready ? v.viewers.length : -1",
            60,
            |v| v.as_i64() == Some(count as i64),
        )
        .await;
        self.until(
            "a drawn canvas",
            "return window.msmView.viewers[0].inked().inked",
            30,
            |v| v.as_u64().unwrap_or(0) > 2000,
        )
        .await;
    }

    /// The first view's pixels' digest once two frames apart agree.
    async fn settled(&self) -> Value {
        let read = "return window.msmView.viewers[0].inked().digest";
        let mut last = self.eval(read).await;
        for _ in 0..50 {
            tokio::time::sleep(Duration::from_millis(100)).await;
            let now = self.eval(read).await;
            if now == last {
                return now;
            }
            last = now;
        }
        panic!("the view never settled");
    }

    async fn eval(&self, script: &str) -> Value {
        self.client.execute(script, vec![]).await.unwrap()
    }

    /// No script error on the page, nor in the views.
    async fn no_errors(&self) {
        let e = self
            .eval("return (window.__errors || []).concat((window.msmView || {errors: []}).errors)")
            .await;
        assert_eq!(e, json!([]), "script errors");
    }
}

/// A job that kept no view offers to run again with one: the button
/// submits the job as it was (`GET /jobs/{id}/spec`) with "view" among the
/// scene's artifacts, and the new job's page draws it.
#[tokio::test]
async fn a_scene_without_a_view_is_rerun_with_its_view_kept() {
    let s = Server::start(&data_dir("browser-rerun"), &[]);
    let c = reqwest::Client::new();
    let mut job: Value = serde_json::from_str(&example("cantilever.json")).unwrap();
    job["artifacts"] = json!(["summary"]);
    job["scenes"] = json!([job["scenes"][0].clone()]);
    let id = finished_job(&c, &s, &job.to_string()).await;
    // the spec is the job as it was submitted
    let spec = get_json(&c, &s.url(&format!("/jobs/{id}/spec"))).await;
    assert_eq!(spec, job);
    let b = Browser::start_with("rerun", Gl::SwiftShader).await;
    b.goto(&s.url(&format!("/ui/jobs/{id}"))).await;
    b.until_present("the rerun button", "#view0-rerun", true, 60)
        .await;
    b.click("#view0-rerun").await;
    let url = b
        .until("the new job's page", "return location.pathname", 20, |v| {
            v.as_str()
                .is_some_and(|p| p.starts_with("/ui/jobs/") && !p.ends_with(&id))
        })
        .await;
    let again = url
        .as_str()
        .unwrap()
        .trim_start_matches("/ui/jobs/")
        .to_string();
    b.until_status("succeeded", 120).await;
    let spec = get_json(&c, &s.url(&format!("/jobs/{again}/spec"))).await;
    assert_eq!(spec["scenes"][0]["artifacts"], json!(["summary", "view"]));
    b.open_views(&s, &again, 1).await;
    b.no_errors().await;
    b.close().await;
}

#[tokio::test]
async fn the_3d_view_draws_a_cantilever_a_drying_job_and_a_mode() {
    let s = Server::start(&data_dir("browser-view"), &[]);
    let c = reqwest::Client::new();
    let cantilever = finished_job(&c, &s, &example("cantilever.json")).await;
    let drying = finished_job(&c, &s, &example("drying-cubic.json")).await;
    let modes = finished_job(&c, &s, &example("modes.json")).await;
    let b = Browser::start_with("view", Gl::SwiftShader).await;

    // the cantilever: both scenes drawn, bent, coloured, with a colour bar
    b.open_views(&s, &cantilever, 2).await;
    let bar = b.text("#view3d .colour-bar").await;
    assert!(
        bar.contains("displacement") && bar.contains("(a0)"),
        "{bar}"
    );
    // changing the field changes the pixels
    let before = b.settled().await;
    let field = b.client.find(Locator::Css("#view0-field")).await.unwrap();
    field.select_by_value("strain").await.unwrap();
    b.until(
        "other pixels for the strain",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != before,
    )
    .await;
    let bar = b.text("#view3d .colour-bar").await;
    assert!(bar.contains("strain"), "{bar}");
    // the deformation slider moves the tip: none at 0, down (-y) at the top
    let set_scale = |x: &str| {
        format!(
            "const i = document.querySelector('#view0-scale'); i.value = {x}; \
             i.dispatchEvent(new Event('input')); return window.msmView.viewers[0].tip()"
        )
    };
    let rest = b.eval(&set_scale("0")).await;
    let bent = b.eval(&set_scale("i.max")).await;
    let y = |v: &Value| v["world"][1].as_f64().unwrap();
    assert!(y(&bent) < y(&rest) - 0.05, "tip {rest} -> {bent}");
    let moved = (bent["screen"][1].as_f64().unwrap() - rest["screen"][1].as_f64().unwrap()).abs()
        + (bent["screen"][0].as_f64().unwrap() - rest["screen"][0].as_f64().unwrap()).abs();
    assert!(moved > 5.0, "the tip moved {moved} px on the screen");
    b.eval(&set_scale("i.max / 4")).await;
    // orbit and reset by the keyboard: the pixels follow
    let before = b.settled().await;
    let canvas = b.client.find(Locator::Css("#view0-canvas")).await.unwrap();
    canvas.send_keys("\u{E012}\u{E012}").await.unwrap(); // two left arrows
    b.until(
        "an orbit",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != before,
    )
    .await;
    canvas.send_keys("r").await.unwrap();
    b.until(
        "the reset",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v == before,
    )
    .await;
    b.no_errors().await;

    b.eval("window.msmView.viewers[0].setField('displacement_magnitude'); document.querySelector('#view3d').scrollIntoView()").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    b.shot("view-cantilever").await;
    let png = b.client.screenshot().await.unwrap();
    std::fs::write(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/dashboard-3d.png"),
        png,
    )
    .unwrap();

    // a dynamic scene's live frames (SSE `frame` events, fed here as the
    // page's stream hands them on): every node, then the tip alone by id
    let frames = b
        .eval(
            "const v = window.msmView.viewers[0], n = v.h.nodes, P = v.a.positions; \
             const b64 = (a) => btoa(String.fromCharCode(...new Uint8Array(a.buffer))); \
             let tip = 0; for (let k = 0; k < n; k++) if (P[3 * k] > P[3 * tip]) tip = k; \
             for (let i = 0; i < 3; i++) { const u = new Float32Array(3 * n); \
               for (let k = 0; k < n; k++) u[3 * k + 2] = 0.5 * (i + 1) * P[3 * k] / P[3 * tip]; \
               window.msmFrame({scene: 0, index: i, step: 10 * i, time: 0.1 * i, skipped: 0, dim: 3, \
                 count: n, displacement: b64(u)}); } \
             window.msmFrame({scene: 0, index: 3, step: 30, time: 0.3, skipped: 2, dim: 3, count: 1, \
               ids: b64(new Uint32Array([tip])), displacement: b64(new Float32Array([0, 0, 4]))}); \
             v.setScale(1); \
             return [document.querySelector('#view0-frame').max, document.querySelector('#view0-live').textContent, \
               v.tip().world[2] - P[3 * tip + 2], v.live[3].u[3 * (tip === 0 ? 1 : 0) + 2], \
               v.live[2].u[3 * (tip === 0 ? 1 : 0) + 2]]",
        )
        .await;
    assert_eq!(frames[0], "3", "{frames}");
    let text = frames[1].as_str().unwrap();
    assert!(
        text.contains("4 of 4") && text.contains("step 30") && text.contains("2 not received"),
        "{text}"
    );
    assert!(
        (frames[2].as_f64().unwrap() - 4.0).abs() < 1e-4,
        "the tip at frame 4: {frames}"
    );
    // the frame by id moved the tip alone: the other nodes keep frame 3's
    assert_eq!(frames[3], frames[4], "{frames}");
    let live = b.settled().await;
    // scrubbed back to the first frame: the tip sinks back, the pixels change
    let first = b
        .eval(
            "const i = document.querySelector('#view0-frame'); i.value = 0; i.dispatchEvent(new Event('input')); \
             const v = window.msmView.viewers[0]; return [v.tip().world[2], v.liveAt]",
        )
        .await;
    assert_eq!(first[1], 0, "{first}");
    b.until(
        "the first frame drawn",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != live,
    )
    .await;
    // replayed: it runs to the last frame again
    b.click("#view0-replay").await;
    b.until(
        "the replay's end",
        "return window.msmView.viewers[0].liveAt",
        10,
        |v| v == 3,
    )
    .await;
    b.click("#view0-live-on").await;
    // the colour map: cividis draws other pixels than viridis
    let viridis = b.settled().await;
    let map = b.client.find(Locator::Css("#view0-map")).await.unwrap();
    map.select_by_value("cividis").await.unwrap();
    b.until(
        "cividis",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != viridis,
    )
    .await;
    let stops = b
        .eval("return window.msmView.viewers[0].bar.querySelectorAll('stop').length")
        .await;
    assert_eq!(stops, 18);
    map.select_by_value("viridis").await.unwrap();
    b.no_errors().await;

    // drying: coloured by the step each spring broke in, stepped through
    b.open_views(&s, &drying, 1).await;
    assert_eq!(
        b.eval("return window.msmView.viewers[0].field.name").await,
        "broken_step"
    );
    let last = b.settled().await;
    b.shot("view-drying").await;
    b.eval("const i = document.querySelector('#view0-step'); i.value = 0; i.dispatchEvent(new Event('input'))")
        .await;
    b.until(
        "no cracks at step 0",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != last,
    )
    .await;
    b.no_errors().await;
    b.shot("view-drying-step-0").await;

    // a mode rings: its pixels change by themselves
    b.open_views(&s, &modes, 2).await;
    let first = b
        .eval("return window.msmView.viewers[0].inked().digest")
        .await;
    b.until(
        "a ringing mode",
        "return window.msmView.viewers[0].inked().digest",
        10,
        |v| *v != first,
    )
    .await;
    b.no_errors().await;
    b.shot("view-modes").await;
    b.close().await;

    // without WebGL the page says so and shows its plots
    let b = Browser::start_with("view-off", Gl::Off).await;
    b.goto(&s.url(&format!("/ui/jobs/{cantilever}"))).await;
    b.until(
        "the no-WebGL note",
        "const v = document.querySelector('#view3d'); return v ? v.textContent : ''",
        30,
        |v| v.as_str().is_some_and(|t| t.contains("no WebGL")),
    )
    .await;
    b.until(
        "plots",
        "return document.querySelectorAll('figure.plot svg').length",
        30,
        |v| v == 2,
    )
    .await;
    b.no_errors().await;
    b.close().await;
}

/// The 3D view's speed (docs/benchmarks.md, "The dashboard's 3D view"): the
/// first render of a 10^5-node network's view after the page's navigation,
/// and frames per second while orbiting a view of about 2 x 10^5 springs,
/// in headless Chromium with software WebGL. Prints its figures; asserts
/// nothing about time. `cargo test --test browser bench_the_3d_view -- --ignored --nocapture`
#[tokio::test]
#[ignore = "a benchmark: run by hand, figures in docs/benchmarks.md"]
async fn bench_the_3d_view() {
    let s = Server::start(&data_dir("browser-view-bench"), &[]);
    let c = reqwest::Client::new();
    let job = |size: [f64; 3], artifacts: Value| {
        json!({"name": "view-bench", "network": {"kind": "cubic", "spacing": 1},
            "shape": {"kind": "box", "size": size}, "material": {"youngs_modulus": 100},
            "scenes": [{"kind": "cantilever", "force": 1.0}], "artifacts": artifacts})
        .to_string()
    };
    let big = finished_job(&c, &s, &job([100.0, 32.0, 32.0], json!(["view"]))).await;
    let lines = finished_job(&c, &s, &job([56.0, 19.0, 19.0], json!(["summary", "view"]))).await;
    let b = Browser::start_with("view-bench", Gl::SwiftShader).await;
    for (what, id) in [
        ("10^5-node network", &big),
        ("2 x 10^5-spring view", &lines),
    ] {
        let url = s.url(&format!("/jobs/{id}/scenes/0/view"));
        let bytes = c
            .get(&url)
            .send()
            .await
            .unwrap()
            .bytes()
            .await
            .unwrap()
            .len();
        // on the wire to a browser, which asks for gzip (reqwest here does
        // not inflate: these are the compressed bytes)
        let gz = c
            .get(&url)
            .header("accept-encoding", "gzip")
            .send()
            .await
            .unwrap();
        assert_eq!(gz.headers()["content-encoding"], "gzip");
        let gzipped = gz.bytes().await.unwrap().len();
        b.open_views(&s, id, 1).await;
        let counts = b
            .eval("const h = window.msmView.viewers[0].h; return [h.network_nodes, h.network_springs, h.nodes, h.springs, h.subset]")
            .await;
        let first = b.eval("return window.msmView.firstRender").await;
        b.eval(
            "const v = window.msmView.viewers[0]; window.__fps = [v.frameCount, performance.now()]; \
             window.__spin = true; (function spin() { if (!window.__spin) return; v.orbit(0.01, 0); \
             requestAnimationFrame(spin); })();",
        )
        .await;
        tokio::time::sleep(Duration::from_secs(4)).await;
        let fps = b
            .eval(
                "window.__spin = false; const v = window.msmView.viewers[0]; \
                 return (v.frameCount - window.__fps[0]) / ((performance.now() - window.__fps[1]) / 1000)",
            )
            .await;
        let (n, m) = (counts[2].as_f64().unwrap(), counts[3].as_f64().unwrap());
        println!(
            "{what}: network/view nodes, springs, subset {counts}; view {bytes} bytes, \
             {gzipped} gzipped: {:.2} of the budget 8 B/spring + 16 B/node ({:.0} bytes); \
             first render {first} ms after navigation; orbiting {fps} frames/s",
            gzipped as f64 / (8.0 * m + 16.0 * n),
            8.0 * m + 16.0 * n
        );
    }
    b.close().await;
}
