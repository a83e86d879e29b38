// The msm dashboard: plain JavaScript, no build step, no outside requests.
// Pages are empty shells; this script fills them from the JSON API (with the
// server's token, when it has one, kept for this tab only) and from the
// results fragment the server renders.
"use strict";

const TERMINAL = ["succeeded", "failed", "canceled"];
const SYMBOL = { queued: "○", running: "◐", succeeded: "✓", failed: "✗", canceled: "⊘" };
const $ = (sel, root = document) => root.querySelector(sel);

// ---- access -------------------------------------------------------------
const auth = {
  get token() { return sessionStorage.getItem("msm-token") || ""; },
  set token(t) { sessionStorage.setItem("msm-token", t); },
  waiting: null,
  // Ask for the token once, however many requests were refused.
  ask() {
    if (!this.waiting) {
      this.waiting = new Promise((resolve) => {
        const form = $("#token-form");
        form.hidden = false;
        $("#token").focus();
        form.addEventListener("submit", (e) => {
          e.preventDefault();
          this.token = $("#token").value.trim();
          form.hidden = true;
          this.waiting = null;
          resolve();
        }, { once: true });
      });
    }
    return this.waiting;
  },
};

async function api(path, opts = {}) {
  for (;;) {
    const headers = Object.assign({}, opts.headers || {});
    if (auth.token) headers["Authorization"] = "Bearer " + auth.token;
    const resp = await fetch(path, Object.assign({}, opts, { headers }));
    if (resp.status !== 401) return resp;
    await auth.ask();
  }
}

window.msmApi = api;

async function apiJSON(path, opts) {
  const resp = await api(path, opts);
  const body = resp.status === 204 || resp.status === 304 ? null : await resp.json().catch(() => null);
  return { resp, body };
}

function withToken(path) {
  return auth.token ? path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(auth.token) : path;
}

// Downloads need the token too: fetch, then hand the browser the bytes.
document.addEventListener("click", async (e) => {
  const a = e.target.closest("a[data-download]");
  // without a token the plain link works, streamed by the browser itself
  if (!a || !auth.token) return;
  e.preventDefault();
  const resp = await api(a.getAttribute("href"));
  if (!resp.ok) { say("Download failed: " + resp.status); return; }
  const url = URL.createObjectURL(await resp.blob());
  const tmp = document.createElement("a");
  tmp.href = url;
  tmp.download = a.dataset.download;
  document.body.appendChild(tmp);
  tmp.click();
  tmp.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
});

// ---- small helpers ------------------------------------------------------
function el(tag, attrs = {}, ...children) {
  const n = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") n.className = v;
    else if (k === "text") n.textContent = v;
    else n.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) n.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return n;
}

function statusCell(status) {
  return el("span", { class: "status status-" + status }, (SYMBOL[status] || "") + " " + status);
}

function seconds(s) {
  if (s === null || s === undefined || !isFinite(s)) return "–";
  if (s < 1) return (1000 * s).toFixed(0) + " ms";
  if (s < 120) return s.toFixed(1) + " s";
  if (s < 7200) return (s / 60).toFixed(1) + " min";
  return (s / 3600).toFixed(1) + " h";
}

function age(iso) {
  const s = (Date.now() - Date.parse(iso)) / 1000;
  if (!isFinite(s)) return "–";
  if (s < 60) return Math.max(0, Math.round(s)) + " s ago";
  if (s < 3600) return Math.round(s / 60) + " min ago";
  if (s < 172800) return Math.round(s / 3600) + " h ago";
  return Math.round(s / 86400) + " d ago";
}

function duration(job) {
  if (!job.started_at) return "–";
  const end = job.finished_at ? Date.parse(job.finished_at) : Date.now();
  return seconds((end - Date.parse(job.started_at)) / 1000);
}

function progressBar(fraction, label) {
  const f = Math.max(0, Math.min(1, fraction || 0));
  const pct = (100 * f).toFixed(0) + " %";
  return el("span", {}, el("progress", { max: "1", value: String(f), "aria-label": label + ": " + pct }), " " + pct);
}

function say(text) {
  const m = $("#message") || $("#sweep-status") || $("#list-status");
  if (m) m.textContent = text;
}

// ---- the job list -------------------------------------------------------
function jobsPage() {
  const tbody = $("#jobs tbody");
  let tag = null, query = "";
  const filters = $("#filters");
  const current = () => {
    const statuses = [...filters.querySelectorAll("input[name=status]:checked")].map((i) => i.value);
    const q = new URLSearchParams({ limit: "100" });
    if (statuses.length < 5) q.set("status", statuses.join(","));
    const prefix = $("#name-prefix").value;
    if (prefix) q.set("name_prefix", prefix);
    return q.toString();
  };
  async function refresh() {
    const q = current();
    if (q !== query) { query = q; tag = null; }
    if (!filters.querySelectorAll("input[name=status]:checked").length) {
      tbody.replaceChildren();
      $("#list-status").textContent = "No status chosen.";
      return;
    }
    const headers = tag ? { "If-None-Match": tag } : {};
    const { resp, body } = await apiJSON("/jobs?" + q, { headers });
    if (resp.status === 304) { refreshTimes(); return; }
    if (!resp.ok) { $("#list-status").textContent = "The list failed: " + (body && body.error ? body.error.message : resp.status); return; }
    tag = resp.headers.get("ETag");
    render(body);
  }
  let said = "";
  function render(page) {
    // a keyboard user on a row's link keeps the focus across a refresh
    const focused = document.activeElement && document.activeElement.closest("#jobs tr[data-id]");
    const focusId = focused ? focused.dataset.id : null;
    tbody.replaceChildren(...page.jobs.map((j) => el("tr", { "data-id": j.id, "data-status": j.status },
      el("td", {}, el("a", { href: "/ui/jobs/" + j.id }, j.name || j.id)),
      el("td", {}, statusCell(j.status)),
      el("td", { class: "age", "data-created": j.created_at }, age(j.created_at)),
      el("td", { class: "progress" }, progressBar(j.status === "succeeded" ? 1 : j.progress.fraction, "progress of " + (j.name || j.id))),
      el("td", { class: "duration" }, duration(j)),
    )));
    if (focusId) {
      const link = tbody.querySelector(`tr[data-id="${CSS.escape(focusId)}"] a`);
      if (link) link.focus();
    }
    const shown = page.jobs.length, total = page.total;
    const counts = {};
    for (const j of page.jobs) counts[j.status] = (counts[j.status] || 0) + 1;
    const text = (total === 0 ? "No jobs" : shown < total ? `${shown} of ${total} jobs` : `${total} job${total === 1 ? "" : "s"}`) +
      (total ? " (" + Object.entries(counts).map(([k, n]) => `${n} ${k}`).join(", ") + ")" : "");
    // the live region speaks when the counts change, not at every poll
    if (text !== said) { $("#list-status").textContent = text; said = text; }
  }
  function refreshTimes() {
    for (const td of tbody.querySelectorAll("td.age")) td.textContent = age(td.dataset.created);
  }
  filters.addEventListener("change", refresh);
  $("#name-prefix").addEventListener("input", refresh);
  filters.addEventListener("submit", (e) => { e.preventDefault(); refresh(); });
  $("#open-sweep").addEventListener("submit", (e) => {
    e.preventDefault();
    location.href = "/ui/sweeps/" + encodeURIComponent($("#sweep-id").value.trim());
  });
  refresh();
  setInterval(refresh, 1500);
}

// ---- one job ------------------------------------------------------------
function jobPage(id) {
  const eid = encodeURIComponent(id);
  const stages = new Map(); // stage -> {start, end, fraction}
  let job = null, stream = null, resultsShown = false, retry = 500;
  window.msmJobId = id;

  function facts(j) {
    const dl = $("#facts");
    const rows = [["name", j.name || "–"], ["status", statusCell(j.status)], ["created", j.created_at],
      ["started", j.started_at || "–"], ["finished", j.finished_at || "–"], ["duration", duration(j)], ["attempts", j.attempts]];
    dl.replaceChildren(...rows.map(([k, v]) => el("div", {}, el("dt", {}, k), el("dd", { "data-fact": k }, v))));
    document.title = (j.name || "Job") + " · " + j.status + " · msm";
    if (j.name) $("#title").replaceChildren(j.name + " ", el("code", {}, id));
    $("#cancel").disabled = TERMINAL.includes(j.status);
    $("#delete").disabled = !TERMINAL.includes(j.status);
  }

  function overall(fraction) {
    const f = Math.max(0, Math.min(1, fraction));
    $("#overall").value = f;
    $("#overall").setAttribute("aria-valuetext", (100 * f).toFixed(0) + " %");
    $("#overall-text").textContent = (100 * f).toFixed(0) + " %";
  }

  function stage(d) {
    const now = performance.now();
    if (d.stage && !stages.has(d.stage)) {
      for (const s of stages.values()) if (s.end === null) s.end = now;
      stages.set(d.stage, { start: now, end: null, fraction: 0 });
    }
    const s = stages.get(d.stage);
    if (s) s.fraction = d.stage_fraction;
    $("#stage-line").hidden = false;
    $("#stage").textContent = d.stage || "–";
    $("#eta").textContent = d.eta_seconds ? "(about " + seconds(d.eta_seconds) + " left)" : "";
    overall(d.fraction);
    drawStages();
  }

  function drawStages() {
    const now = performance.now();
    $("#stages").hidden = stages.size === 0;
    $("#stages tbody").replaceChildren(...[...stages].map(([name, s]) => el("tr", {},
      el("th", { scope: "row" }, name),
      el("td", {}, seconds(((s.end ?? now) - s.start) / 1000)),
      el("td", {}, s.end !== null || s.fraction >= 1 ? "✓ done" : (100 * s.fraction).toFixed(0) + " %"))));
  }

  async function load() {
    const { resp, body } = await apiJSON(`/jobs/${eid}?view=summary`);
    if (resp.status === 404) { say("No job with id " + id + " (it may have been deleted)."); $("#cancel").disabled = $("#delete").disabled = true; return null; }
    if (!resp.ok) { say("Could not read the job: " + resp.status); return null; }
    job = body;
    facts(job);
    if (job.status === "succeeded") overall(1);
    else if (!TERMINAL.includes(job.status)) overall(job.progress.fraction);
    return job;
  }

  async function results() {
    if (resultsShown) return;
    const resp = await api(`/ui/fragments/jobs/${eid}`);
    if (!resp.ok) return;
    $("#results").innerHTML = await resp.text();
    resultsShown = true;
    // the 3D view (view.js, a module loaded beside this script)
    window.msmJobShown = job;
    if (window.msmViews) window.msmViews(job);
    // the result's own timings replace the ones this page measured
    for (const s of stages.values()) if (s.end === null) s.end = performance.now();
    drawStages();
  }

  function follow() {
    stream = new EventSource(withToken(`/jobs/${eid}/events`));
    stream.addEventListener("progress", (e) => stage(JSON.parse(e.data)));
    // a dynamic scene's frames, for the 3D view (view.js)
    stream.addEventListener("frame", (e) => { if (window.msmFrame) window.msmFrame(JSON.parse(e.data)); });
    stream.addEventListener("scene", (e) => say("Scene " + (JSON.parse(e.data).index + 1) + " done."));
    stream.addEventListener("status", async (e) => {
      const d = JSON.parse(e.data);
      if (job) { job.status = d.status; facts(job); }
      if (TERMINAL.includes(d.status)) {
        stream.close();
        if (d.status === "succeeded") overall(1);
        say("The job " + d.status + ".");
        await load();
        await results();
      }
    });
    // EventSource reconnects by itself with Last-Event-ID; when it gives up
    // (the job was deleted, say), read the job once more.
    stream.onerror = () => {
      if (stream.readyState !== EventSource.CLOSED) return;
      retry = Math.min(2 * retry, 30000);
      setTimeout(() => load().then((j) => {
        if (!j) return;
        if (TERMINAL.includes(j.status)) results();
        else follow();
      }), retry);
    };
    stream.onopen = () => { retry = 500; };
  }

  $("#cancel").addEventListener("click", async () => {
    $("#cancel").disabled = true;
    const { body } = await apiJSON(`/jobs/${eid}/cancel`, { method: "POST" });
    say(body && body.message ? "Cancel: " + body.message : "Cancel sent.");
  });
  $("#delete").addEventListener("click", async () => {
    if (!confirm("Delete this job with its events and artifacts?")) return;
    const { resp, body } = await apiJSON(`/jobs/${eid}`, { method: "DELETE" });
    if (resp.status === 204) { say("Deleted."); location.href = "/"; }
    else say("Not deleted: " + (body && body.error ? body.error.message : resp.status));
  });

  load().then((j) => {
    if (!j) return;
    if (TERMINAL.includes(j.status)) results();
    else follow();
  });
}

// ---- the submit form ----------------------------------------------------
// Each leaf of the example's JSON becomes an input named by its path, the
// path the service's errors name (`scenes[0].force`), so an error lands on
// its field.
function submitPage() {
  let examples = [], skeleton = {}, kind = "job";
  const fields = $("#fields"), json = $("#json");

  const child = (path, key) => typeof key === "number" ? `${path}[${key}]` : path ? `${path}.${key}` : key;
  let serial = 0;

  function leaf(path, keys, value) {
    const id = "f" + (serial++);
    const err = el("div", { class: "field-error", id: id + "-error", "data-error-for": path });
    let input;
    if (typeof value === "boolean") {
      input = el("input", { type: "checkbox", id, "data-path": path, "data-keys": JSON.stringify(keys), "data-type": "boolean", "aria-describedby": err.id });
      input.checked = value;
    } else {
      const type = typeof value === "number" ? "number" : value === null ? "null" : "string";
      input = el("input", { type: "text", id, "data-path": path, "data-keys": JSON.stringify(keys), "data-type": type, "aria-describedby": err.id,
        inputmode: type === "number" ? "decimal" : null, autocomplete: "off" });
      input.value = value === null ? "" : String(value);
    }
    return el("div", { class: "field" }, el("label", { for: id }, path), input, err);
  }

  // `keys`: the path as a list (a key may hold a dot, as a sweep's
  // parameter names do); `path` as the service writes it.
  function build(value, path, keys) {
    if (Array.isArray(value) || (value && typeof value === "object")) {
      const set = el("fieldset", { "data-path": path });
      set.append(el("legend", {}, path || "job"));
      const entries = Array.isArray(value) ? value.map((v, i) => [i, v]) : Object.entries(value);
      for (const [k, v] of entries) set.append(build(v, child(path, k), [...keys, k]));
      set.append(el("div", { class: "field-error", id: "g" + (serial++) + "-error", "data-error-for": path }));
      return set;
    }
    return leaf(path, keys, value);
  }

  function setAt(obj, keys, value) {
    let o = obj;
    for (const k of keys.slice(0, -1)) o = o[k];
    o[keys[keys.length - 1]] = value;
  }

  function collect() {
    const body = structuredClone(skeleton);
    for (const input of fields.querySelectorAll("input[data-path]")) {
      const t = input.dataset.type, v = input.value.trim();
      let value;
      if (t === "boolean") value = input.checked;
      else if (t === "number" || t === "null") value = v === "" ? (t === "null" ? null : "") : (isFinite(Number(v)) ? Number(v) : v);
      else value = input.value;
      setAt(body, JSON.parse(input.dataset.keys), value);
    }
    return body;
  }

  function show(body) {
    skeleton = body;
    serial = 0;
    const legend = el("legend", {}, "Fields (" + (kind === "sweep" ? "a sweep: POST /sweeps" : "a job: POST /jobs") + ")");
    const inner = build(body, "", []);
    fields.replaceChildren(legend, ...[...inner.childNodes].slice(1)); // without its own legend
    json.value = JSON.stringify(body, null, 2);
    clearErrors();
  }

  function clearErrors() {
    for (const e of document.querySelectorAll(".field-error")) e.textContent = "";
    for (const i of document.querySelectorAll("[aria-invalid]")) i.removeAttribute("aria-invalid");
    $("#form-error").hidden = true;
    $("#form-error").replaceChildren();
  }

  // The error's field, or its nearest enclosing group that the form shows.
  function place(field) {
    let p = field;
    while (p !== undefined && p !== null) {
      const input = fields.querySelector(`input[data-path="${CSS.escape(p)}"]`);
      if (input) return { input, slot: fields.querySelector(`[data-error-for="${CSS.escape(p)}"]`) };
      const slot = fields.querySelector(`[data-error-for="${CSS.escape(p)}"]`);
      if (slot && p !== "") return { input: null, slot };
      if (p === "") break;
      const cut = Math.max(p.lastIndexOf("."), p.lastIndexOf("["));
      p = cut > 0 ? p.slice(0, cut) : "";
    }
    return null;
  }

  function showError(error, status) {
    const box = $("#form-error");
    box.hidden = false;
    const where = error.field ? place(error.field) : null;
    const msg = error.message + (error.estimate !== undefined ? ` (estimate ${JSON.stringify(error.estimate)}, limit ${JSON.stringify(error.limit)})` : "");
    box.replaceChildren(el("p", {}, el("strong", {}, `Refused (${status} ${error.code})`),
      error.field ? " at " : "", error.field ? el("code", {}, error.field) : "", ": " + msg));
    if (where && where.slot) {
      where.slot.textContent = msg;
      // a group's error: its first field takes the focus, described by it
      const input = where.input || where.slot.closest("fieldset")?.querySelector("input");
      if (input) {
        input.setAttribute("aria-invalid", "true");
        if (!where.input) input.setAttribute("aria-describedby", [input.getAttribute("aria-describedby"), where.slot.id].filter(Boolean).join(" "));
        input.focus();
      } else box.focus();
    } else if ($("#json-details").open) {
      $("#json-error").textContent = (error.field ? error.field + ": " : "") + msg;
    } else box.focus();
  }

  fields.addEventListener("input", () => {
    // while the editor is open its text is the job: keep what was typed there
    if (!$("#json-details").open) json.value = JSON.stringify(collect(), null, 2);
  });
  // While the editor is open its text is the job; closing it rebuilds the
  // fields from the text (not on each change: the page would shift under a
  // click on Submit).
  json.addEventListener("change", () => {
    try { JSON.parse(json.value); $("#json-error").textContent = ""; }
    catch (e) { $("#json-error").textContent = "Not JSON: " + e.message; }
  });
  $("#json-details").addEventListener("toggle", () => {
    if ($("#json-details").open) return;
    try { const v = JSON.parse(json.value); kind = v && v.template ? "sweep" : "job"; show(v); }
    catch (e) { $("#json-details").open = true; $("#json-error").textContent = "Not JSON: " + e.message; }
  });
  $("#example").addEventListener("change", () => {
    const ex = examples.find((x) => x.name === $("#example").value);
    if (ex) { kind = ex.kind; show(ex.body); }
  });
  // A mesh file is uploaded as it is chosen (POST /inputs, the same
  // content twice is one input), then the job's shape names it.
  $("#mesh-file").addEventListener("change", async () => {
    const file = $("#mesh-file").files[0];
    if (!file) return;
    clearErrors();
    const status = $("#mesh-status");
    status.textContent = "Uploading " + file.name + "...";
    const { resp, body: answer } = await apiJSON("/inputs", {
      method: "POST", headers: { "Content-Type": "application/octet-stream" }, body: file });
    if (resp.status !== 200 && resp.status !== 201) {
      status.textContent = "";
      showError(answer && answer.error ? answer.error : { code: "error", message: "HTTP " + resp.status }, resp.status);
      return;
    }
    status.textContent = `${file.name}: ${answer.format}, ${answer.triangles} triangles, volume ${answer.volume.toPrecision(4)} a0^3 (${answer.id.slice(0, 15)}...)`;
    let body;
    if ($("#json-details").open) {
      try { body = JSON.parse(json.value); } catch (err) { $("#json-error").textContent = "Not JSON: " + err.message; return; }
    } else body = collect();
    const job = body && body.template ? body.template : body;
    job.shape = { kind: "mesh", input: answer.id };
    show(body);
  });
  $("#job-form").addEventListener("submit", async (e) => {
    e.preventDefault();
    clearErrors();
    let body;
    if ($("#json-details").open) {
      try { body = JSON.parse(json.value); } catch (err) { $("#json-error").textContent = "Not JSON: " + err.message; return; }
    } else body = collect();
    const target = body && body.template ? "sweeps" : "jobs";
    $("#submit").disabled = true;
    const { resp, body: answer } = await apiJSON("/" + target, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    $("#submit").disabled = false;
    if (resp.status === 202) { location.href = "/ui/" + target + "/" + answer.id; return; }
    showError(answer && answer.error ? answer.error : { code: "error", message: "HTTP " + resp.status }, resp.status);
  });

  fetch("/ui/examples.json").then((r) => r.json()).then((list) => {
    examples = list;
    const select = $("#example");
    select.replaceChildren(...list.map((x) => el("option", { value: x.name }, x.name + (x.kind === "sweep" ? " (sweep)" : ""))));
    const wanted = new URLSearchParams(location.search).get("example");
    const first = list.find((x) => x.name === wanted) || list[0];
    select.value = first.name;
    kind = first.kind;
    show(first.body);
  });
}

// ---- a sweep ------------------------------------------------------------
function sweepPage(id) {
  const eid = encodeURIComponent(id);
  let sweep = null, tag = null, timer = null, asked = 0;
  const columns = (s) => [...new Set(s.children.flatMap((c) => Object.keys(c.results || {})))];

  async function plot() {
    const x = $("#plot-x").value, y = $("#plot-y").value;
    if (!x || !y) return;
    const ask = ++asked;
    const resp = await api(`/sweeps/${eid}/plot.svg?x=${encodeURIComponent(x)}&y=${encodeURIComponent(y)}`);
    if (ask !== asked) return; // a later choice's plot is on its way
    const fig = $("#sweep-plot");
    if (resp.ok) fig.innerHTML = await resp.text(); // escaped by the server
    else fig.replaceChildren(el("p", { class: "muted" }, "No plot yet: " + ((await resp.json().catch(() => ({}))).error?.message || resp.status)));
  }

  function options(select, list, preferred) {
    const keep = select.value;
    const now = [...select.options].map((o) => o.value);
    if (now.length && now.join("\n") === list.join("\n")) return; // unchanged: an open list stays open
    select.replaceChildren(...list.map((c) => el("option", { value: c }, c)));
    const first = preferred.map((re) => list.find((c) => re.test(c))).find((c) => c !== undefined);
    select.value = list.includes(keep) ? keep : (first || list[0] || "");
  }
  const fmt = (v) => typeof v !== "number" ? "–" : Number.isInteger(v) ? String(v) : v.toPrecision(5);
  // the scenes' results first, then the network's and the material's
  const rank = (k) => k.startsWith("scenes.") ? 0 : k.startsWith("network.") ? 1 : 2;

  async function load() {
    const { resp, body } = await apiJSON(`/sweeps/${eid}`, { headers: tag ? { "If-None-Match": tag } : {} });
    if (resp.status === 304) return;
    if (resp.status === 404) { $("#sweep-status").textContent = "No sweep with id " + id + "."; clearInterval(timer); return; }
    if (!resp.ok) { $("#sweep-status").textContent = "Could not read the sweep (" + resp.status + "); trying again."; return; }
    tag = resp.headers.get("ETag");
    sweep = body;
    if (sweep.name) $("#title").replaceChildren(sweep.name + " ", el("code", {}, id));
    const c = sweep.counts;
    $("#sweep-status").replaceChildren(statusCell(sweep.status), " · ", progressBar(sweep.fraction, "sweep progress"),
      ` · ${c.succeeded || 0} succeeded, ${c.running || 0} running, ${c.queued || 0} queued, ${c.failed || 0} failed, ${c.canceled || 0} canceled`);
    const results = columns(sweep)
      .filter((k) => typeof sweep.children.find((ch) => ch.results && k in ch.results).results[k] === "number")
      .sort((a, b) => rank(a) - rank(b));
    options($("#plot-x"), [...sweep.parameters, ...results], [/./]);
    options($("#plot-y"), results, [/^scenes\.0\.error\./, /^scenes\.0\./, /./]);
    const head = ["#", "job", "status", ...sweep.parameters, ...results.slice(0, 8)];
    $("#sweep-table thead").replaceChildren(el("tr", {}, ...head.map((h) => el("th", { scope: "col" }, h))));
    $("#sweep-table tbody").replaceChildren(...sweep.children.map((ch) => el("tr", {},
      el("td", {}, ch.index), el("td", {}, el("a", { href: "/ui/jobs/" + ch.id }, ch.id.slice(0, 8) + "…")), el("td", {}, statusCell(ch.status)),
      ...sweep.parameters.map((p) => el("td", {}, JSON.stringify(ch.parameters[p]))),
      ...results.slice(0, 8).map((k) => el("td", {}, fmt(ch.results && ch.results[k]))))));
    $("#cancel").disabled = TERMINAL.includes(sweep.status);
    await plot();
    if (TERMINAL.includes(sweep.status)) clearInterval(timer);
  }
  $("#plot-form").addEventListener("change", plot);
  $("#cancel").addEventListener("click", async () => {
    const { body } = await apiJSON(`/sweeps/${eid}/cancel`, { method: "POST" });
    $("#sweep-status").textContent = body && body.message ? body.message : "Cancel sent.";
  });
  load();
  timer = setInterval(load, 2000);
}

// ---- interactive plots ----------------------------------------------------
// Over any plot (a job's, a sweep's): the values of the marker nearest the
// pointer, within 24 px, in a tip beside it; a click on a marker with a link
// (a sweep's child) opens that page. The markers carry their values
// (data-x, data-y) and link (data-href) from the server's plotter.
function nearestMarker(e) {
  const svgEl = e.target.closest && e.target.closest("figure.plot svg");
  if (!svgEl) return null;
  let best = null, dist = 24;
  for (const m of svgEl.querySelectorAll(".point[data-x]")) {
    const r = m.getBoundingClientRect();
    const d = Math.hypot(e.clientX - (r.left + r.width / 2), e.clientY - (r.top + r.height / 2));
    if (d < dist) { dist = d; best = m; }
  }
  return best && { svg: svgEl, marker: best };
}

function plotTip() {
  let tip = $("#plot-tip");
  if (!tip) { tip = el("div", { id: "plot-tip", role: "status", hidden: true }); document.body.append(tip); }
  return tip;
}

const short = (v) => { const x = Number(v); return Number.isInteger(x) ? String(x) : Number(x.toPrecision(5)).toString(); };

document.addEventListener("mousemove", (e) => {
  const hit = nearestMarker(e), tip = plotTip();
  document.querySelectorAll("figure.plot .point.hovered").forEach((m) => m.classList.remove("hovered"));
  if (!hit) { tip.hidden = true; return; }
  const m = hit.marker, series = m.closest(".series");
  const xl = hit.svg.querySelector(".label.x"), yl = hit.svg.querySelector(".label.y");
  m.classList.add("hovered");
  tip.replaceChildren(
    el("strong", {}, series ? series.dataset.label : ""), el("br"),
    `${xl ? xl.textContent : "x"} = ${short(m.dataset.x)}`, el("br"),
    `${yl ? yl.textContent : "y"} = ${short(m.dataset.y)}`,
    ...(m.dataset.href ? [el("br"), el("em", {}, "click to open this child")] : []));
  tip.style.left = (e.clientX + 14) + "px";
  tip.style.top = (e.clientY + 14) + "px";
  tip.hidden = false;
  hit.svg.style.cursor = m.dataset.href ? "pointer" : "";
});

document.addEventListener("click", (e) => {
  const hit = nearestMarker(e);
  if (hit && hit.marker.dataset.href) location.href = hit.marker.dataset.href;
});

document.addEventListener("DOMContentLoaded", () => {
  const { page, id } = document.body.dataset;
  if (page === "jobs") jobsPage();
  else if (page === "job") jobPage(id);
  else if (page === "submit") submitPage();
  else if (page === "sweep") sweepPage(id);
});
