// The 3D view on a job page: each scene that kept its view (the `view`
// artifact, GET /jobs/{id}/scenes/{n}/view) drawn with three.js (vendored,
// ./three.module.min.js; no CDN). The undeformed network faint, the deformed
// one over it: nodes as points, springs as lines, coloured by a field of the
// view's header in viridis, with the header's colour bar ticks (computed by
// the server's tick chooser, src/plot/ticks.rs, so none here). Orbit, pan and
// zoom by mouse and keyboard (a few lines of our own: three's OrbitControls
// imports the bare name "three", which needs an import map, an inline script
// the page's CSP forbids). A mode shape rings with an amplitude slider;
// drying steps through its breaks. Without WebGL the page says so and
// everything else works as before. app.js calls window.msmViews(job).
import * as THREE from "./three.module.min.js";

// the colour maps, perceptual and readable by colour-blind readers, as
// evenly spaced stops interpolated in sRGB: viridis at 11 stops
// (matplotlib's), cividis at 18 (made for deuteranopes)
const VIRIDIS = [[68, 1, 84], [72, 36, 117], [65, 68, 135], [53, 95, 141], [42, 120, 142],
  [33, 145, 140], [34, 168, 132], [68, 191, 112], [122, 209, 81], [189, 223, 38], [253, 231, 37]];
const CIVIDIS = [[0, 32, 76], [0, 42, 102], [0, 52, 110], [39, 63, 108], [60, 74, 107], [76, 85, 107],
  [91, 95, 109], [104, 106, 112], [117, 117, 117], [131, 129, 120], [146, 140, 120], [161, 152, 118],
  [176, 165, 114], [192, 177, 109], [209, 191, 102], [225, 204, 92], [243, 219, 79], [255, 233, 69]];
const MAPS = { viridis: VIRIDIS, cividis: CIVIDIS };
const GREY = [0.72, 0.72, 0.72];
// colours are sRGB as given, in and out (viridis is defined in sRGB)
THREE.ColorManagement.enabled = false;
const BACKGROUND = 0xffffff;

function colour(map, t, out, o) {
  t = Number.isFinite(t) ? Math.min(1, Math.max(0, t)) : 0;
  const last = map.length - 1;
  const x = t * last, i = Math.min(last - 1, Math.floor(x)), f = x - i, a = map[i], b = map[i + 1];
  out[o] = (a[0] + (b[0] - a[0]) * f) / 255;
  out[o + 1] = (a[1] + (b[1] - a[1]) * f) / 255;
  out[o + 2] = (a[2] + (b[2] - a[2]) * f) / 255;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === false || v == null) continue;
    e.setAttribute(k, v === true ? "" : v);
  }
  e.append(...children);
  return e;
}

const SVG = "http://www.w3.org/2000/svg";
function svg(tag, attrs = {}, ...children) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

// the scale that shows the largest displacement as a tenth of the object
function tenthOf(h, size) {
  return h.max_displacement > 0 ? 0.1 * size / h.max_displacement : 1;
}

// a label in lines of at most `width` characters
function wrap(text, width) {
  const lines = [];
  for (const word of text.split(" ")) {
    const last = lines.length - 1;
    if (last >= 0 && lines[last].length + 1 + word.length <= width) lines[last] += " " + word;
    else lines.push(word);
  }
  return lines;
}

// nice ticks (1, 2, 5 x 10^k) over [lo, hi], for the live frames' colour
// bar when they outgrow the server's (whose ticks come from src/plot/ticks.rs)
function niceBar(base, lo, hi) {
  if (!(hi > lo)) hi = lo + 1;
  const raw = (hi - lo) / 5, p = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
  const a = Math.floor(lo / step) * step, b = Math.ceil(hi / step) * step, ticks = [];
  const digits = Math.max(0, -Math.floor(Math.log10(step)));
  for (let v = a; v <= b + step / 2; v += step) ticks.push([v, (Math.abs(v) < step / 2 ? 0 : v).toFixed(digits)]);
  return { ...base, lo: a, hi: b, ticks };
}

// the bytes of base64 `text` as a typed array of type T
function decode(text, T) {
  const bin = atob(text), u = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
  return new T(u.buffer, 0, Math.floor(u.length / T.BYTES_PER_ELEMENT));
}

// ---- the view file ------------------------------------------------------
export function parseView(buf) {
  const magic = String.fromCharCode(...new Uint8Array(buf, 0, 8));
  if (magic !== "MSMVIEW1") throw new Error("not a view file");
  const len = new DataView(buf).getUint32(8, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 12, len)));
  const base = 12 + len, arrays = {};
  for (const a of header.arrays) {
    const T = a.type === "u32" ? Uint32Array : Float32Array;
    arrays[a.name] = new T(buf, base + a.offset, a.count * a.components);
  }
  return { header, arrays };
}

function webgl() {
  try {
    const c = document.createElement("canvas");
    return !!(c.getContext("webgl2"));
  } catch (_) {
    return false;
  }
}

// ---- one scene's viewer -------------------------------------------------
class Viewer {
  constructor(root, view, scene, index) {
    this.h = view.header;
    this.a = view.arrays;
    this.scene = scene;
    this.index = index;
    const h = this.h;
    const [lo, hi] = h.bounds;
    this.center = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    this.size = Math.max(1e-9, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
    this.frames = h.frames || null;
    this.frame = 0;
    this.step = h.steps;
    this.playing = !!this.frames;
    this.phase = 1;
    const biggest = this.frames ? this.frames.max_displacement : h.max_displacement;
    // a small displacement scaled up to a tenth of the object, a large one
    // (or a drying block's, whose cracks matter) at its true size
    const tenth = biggest > 0 ? 0.1 * this.size / biggest : 1;
    this.auto = this.frames ? tenth : h.steps > 0 ? 1 : Math.max(1, tenth);
    this.scale = this.auto;
    this.fields = this.frames ? this.frames.fields : h.fields.slice();
    this.field = this.fields[0];
    if (h.steps > 0) this.field = this.fields.find((f) => f.name === "broken_step") || this.field;
    this.clipAxis = "off";
    this.clipAt = 0.5;
    this.map = "viridis";
    // a dynamic scene's frames as they arrive (SSE `frame` events), each a
    // displacement over this view's nodes; the one shown, and whether shown
    this.live = [];
    this.liveAt = -1;
    this.liveOn = false;
    this.build(root);
    this.scenery();
    this.reset();
    this.recolour();
    this.redeform();
    this.loop();
  }

  build(root) {
    const h = this.h, n = this.index;
    const id = (s) => `view${n}-${s}`;
    this.canvas = el("canvas", { id: id("canvas"), tabindex: "0", class: "view-canvas", role: "img",
      "aria-label": `3D view of scene ${n + 1}: drag to orbit, shift-drag or right-drag to pan, wheel to zoom; ` +
        "keys: arrows orbit, shift+arrows pan, + and - zoom, r reset, x y z view along an axis" });
    this.bar = svg("svg", { class: "colour-bar", width: "150", height: "260", role: "img" });
    const field = el("select", { id: id("field") },
      ...this.fields.map((f) => el("option", { value: f.name, selected: f === this.field }, f.label)));
    field.addEventListener("change", () => this.setField(field.value));
    this.fieldSelect = field;
    const map = el("select", { id: id("map"), "aria-label": "colour map" },
      ...Object.keys(MAPS).map((k) => el("option", { value: k }, k)));
    map.addEventListener("change", () => { this.map = map.value; this.recolour(); });
    const controls = [el("label", { for: id("field") }, "Colour by "), field, " in ", map];
    const scaleOut = el("output", { for: id("scale") });
    const top = this.frames ? 4 * this.auto : Math.max(4 * this.auto, 4 * tenthOf(h, this.size));
    const scale = el("input", { id: id("scale"), type: "range", min: "0", max: String(top),
      step: String(top / 400), value: String(this.auto) });
    const showScale = () => { scaleOut.textContent = (this.frames ? "" : "× ") + Number(this.scale.toPrecision(3)); };
    scale.addEventListener("input", () => { this.scale = Number(scale.value); showScale(); this.redeform(); });
    this.scaleInput = scale;
    showScale();
    controls.push(" ", el("label", { for: id("scale") }, this.frames ? "Amplitude " : "Deformation scale "), scale, " ", scaleOut);
    const line2 = [];
    if (this.frames) {
      const modes = this.scene && Array.isArray(this.scene.modes) ? this.scene.modes : [];
      const mode = el("select", { id: id("mode") }, ...this.frames.labels.map((l, k) => {
        const m = modes[k], f = m && m.frequency;
        const type = m && m.type ? m.type.replace("_", " ") + ", " : "";
        return el("option", { value: String(k) }, l + (typeof f === "number" ? ` (${type}f = ${Number(f.toPrecision(4))} / t0)` : ""));
      }));
      mode.addEventListener("change", () => { this.setFrame(Number(mode.value)); });
      const play = el("button", { type: "button", id: id("play") }, "Pause");
      play.addEventListener("click", () => {
        this.playing = !this.playing;
        play.textContent = this.playing ? "Pause" : "Play";
        if (!this.playing) { this.phase = 1; this.redeform(); }
      });
      line2.push(el("label", { for: id("mode") }, "Mode "), mode, " ", play, " ");
    }
    if (h.steps > 0) {
      const out = el("output", { for: id("step") }, String(h.steps));
      const step = el("input", { id: id("step"), type: "range", min: "0", max: String(h.steps), step: "1", value: String(h.steps) });
      step.addEventListener("input", () => { this.step = Number(step.value); out.textContent = step.value; this.recolour(); this.redeform(); });
      line2.push(el("label", { for: id("step") }, "Drying step "), step, " ", out, " ");
    }
    const buttons = [["reset", "Reset view", () => this.reset()], ["x", "Along x", () => this.along("x")],
      ["y", "Along y", () => this.along("y")], ["z", "Along z", () => this.along("z")]].map(([k, text, f]) => {
      const b = el("button", { type: "button", id: id(k) }, text);
      b.addEventListener("click", () => { f(); this.canvas.focus(); });
      return b;
    });
    const clip = el("select", { id: id("clip") }, ...["off", "x", "y", "z"].map((a) => el("option", { value: a }, a === "off" ? "no clipping" : "clip across " + a)));
    const clipAt = el("input", { id: id("clip-at"), type: "range", min: "0", max: "1", step: "0.01", value: "0.5", "aria-label": "clipping plane position" });
    clip.addEventListener("change", () => { this.clipAxis = clip.value; this.clipping(); });
    clipAt.addEventListener("input", () => { this.clipAt = Number(clipAt.value); this.clipping(); });
    line2.push(...buttons.flatMap((b) => [b, " "]), el("label", { for: id("clip") }, "Clipping "), clip, " ", clipAt);
    if (h.surface && h.surface.shown) {
      const show = el("input", { id: id("surface"), type: "checkbox", checked: true });
      show.addEventListener("change", () => { if (this.surface) { this.surface.visible = show.checked; this.dirty = true; } });
      line2.push(" ", show, el("label", { for: id("surface") }, " mesh surface"));
    }
    const notes = [];
    if (h.surface && !h.surface.shown) notes.push(el("p", { class: "note" }, `The mesh's surface (${h.surface.triangles} triangles) is not drawn: the view draws at most 200 000.`));
    if (h.subset !== "all") notes.push(el("p", { class: "note" }, "Shown: " + h.note + "."));
    if (h.steps > 0) notes.push(el("p", { class: "note" }, "Springs broken by the chosen step are coloured by their step (the others grey) or, for other fields, left out; the displacement is the final state's."));
    this.section = el("section", { class: "view3d", "aria-label": `3D view of scene ${n + 1}` },
      el("h3", {}, `Scene ${n + 1}${this.scene && this.scene.kind ? " (" + this.scene.kind + ")" : ""} in 3D`),
      el("p", { class: "view-counts" }, `${h.nodes} nodes, ${h.springs} springs`),
      ...notes,
      el("div", { class: "view-row" }, el("div", { class: "view-stage" }, this.canvas), this.bar),
      el("p", { class: "view-controls" }, ...controls),
      el("p", { class: "view-controls" }, ...line2),
      this.liveLine = el("p", { class: "view-controls", id: id("live"), hidden: true }));
    root.append(this.section);
    this.listen();
  }

  scenery() {
    const h = this.h, a = this.a;
    // multisampling costs a software renderer (SwiftShader) most on a big
    // view: on for small ones only
    const smooth = h.springs <= 50000;
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: smooth, preserveDrawingBuffer: true });
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.renderer.setClearColor(BACKGROUND, 1);
    this.renderer.localClippingEnabled = true;
    this.world = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, this.size / 1000, this.size * 100);
    this.camera.up.set(0, 0, 1);
    const n = h.nodes, m = h.springs;
    this.plane = new THREE.Plane(new THREE.Vector3(1, 0, 0), 0);
    // the undeformed network: its springs, faint
    const g0 = new THREE.BufferGeometry();
    g0.setAttribute("position", new THREE.BufferAttribute(a.positions, 3));
    g0.setIndex(new THREE.BufferAttribute(a.springs, 1));
    this.m0 = new THREE.LineBasicMaterial({ color: 0x9a9a9a, transparent: true, opacity: 0.25, depthWrite: false });
    this.world.add(new THREE.LineSegments(g0, this.m0));
    // the deformed one: a vertex pair per spring (a spring field's colour
    // is the spring's), a point per node
    this.lineXYZ = new Float32Array(6 * m);
    this.lineRGB = new Float32Array(6 * m);
    const g1 = new THREE.BufferGeometry();
    g1.setAttribute("position", new THREE.BufferAttribute(this.lineXYZ, 3));
    g1.setAttribute("color", new THREE.BufferAttribute(this.lineRGB, 3));
    this.m1 = new THREE.LineBasicMaterial({ vertexColors: true });
    this.lines = new THREE.LineSegments(g1, this.m1);
    this.lines.frustumCulled = false;
    this.world.add(this.lines);
    this.nodeXYZ = new Float32Array(3 * n);
    this.nodeRGB = new Float32Array(3 * n);
    const g2 = new THREE.BufferGeometry();
    g2.setAttribute("position", new THREE.BufferAttribute(this.nodeXYZ, 3));
    g2.setAttribute("color", new THREE.BufferAttribute(this.nodeRGB, 3));
    this.m2 = new THREE.PointsMaterial({ size: n > 20000 ? 2 : 4, sizeAttenuation: false, vertexColors: true });
    this.points = new THREE.Points(g2, this.m2);
    this.points.frustumCulled = false;
    this.world.add(this.points);
    // a mesh shape's surface, translucent around the network (undeformed:
    // it is the object the network fills)
    if (a.surface_positions && a.surface_triangles) {
      const g3 = new THREE.BufferGeometry();
      g3.setAttribute("position", new THREE.BufferAttribute(a.surface_positions, 3));
      g3.setIndex(new THREE.BufferAttribute(a.surface_triangles, 1));
      this.m3 = new THREE.MeshBasicMaterial({ color: 0x4a7ab0, transparent: true, opacity: 0.16, depthWrite: false, side: THREE.DoubleSide });
      this.surface = new THREE.Mesh(g3, this.m3);
      this.surface.renderOrder = 2;
      this.world.add(this.surface);
    }
    this.resize();
    new ResizeObserver(() => this.resize()).observe(this.canvas.parentElement);
  }

  resize() {
    const w = Math.max(200, this.canvas.parentElement.clientWidth), hgt = Math.round(Math.min(520, Math.max(260, w * 0.6)));
    this.renderer.setSize(w, hgt, true);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // the displacement shown now: the scene's, or the current mode's frame
  displacement() {
    if (this.liveOn && this.liveAt >= 0) return this.live[this.liveAt].u;
    if (!this.frames) return this.a.displacement;
    const n = this.h.nodes;
    return this.a.frames.subarray(3 * n * this.frame, 3 * n * (this.frame + 1));
  }

  // a spring left out of the deformed network: lost with a detached piece,
  // or broken by the step shown (unless colouring by the broken step)
  hidden(e) {
    const b = this.a.broken_step;
    if (!b) return false;
    if (b[e] < 0) return true;
    return b[e] > 0 && b[e] <= this.step && this.field.name !== "broken_step";
  }

  redeform() {
    const P = this.a.positions, U = this.displacement(), S = this.a.springs;
    const n = this.h.nodes, m = this.h.springs, X = this.nodeXYZ, L = this.lineXYZ;
    const s = this.scale * this.phase;
    for (let i = 0; i < 3 * n; i++) X[i] = P[i] + s * U[i];
    for (let e = 0; e < m; e++) {
      const a = 3 * S[2 * e], b = this.hidden(e) ? a : 3 * S[2 * e + 1], o = 6 * e;
      L[o] = X[a]; L[o + 1] = X[a + 1]; L[o + 2] = X[a + 2];
      L[o + 3] = X[b]; L[o + 4] = X[b + 1]; L[o + 5] = X[b + 2];
    }
    this.lines.geometry.attributes.position.needsUpdate = true;
    this.points.geometry.attributes.position.needsUpdate = true;
    this.dirty = true;
  }

  // the value of field f at item k
  value(f, k) {
    const arr = this.a[f.array];
    if (f.component === "value") return arr[k];
    const src = f.array === "frames" || f.array === "displacement" ? this.displacement() : arr;
    if (f.component === "magnitude") return Math.hypot(src[3 * k], src[3 * k + 1], src[3 * k + 2]);
    return src[3 * k + Number(f.component)];
  }

  recolour() {
    const f = this.bar1(), map = MAPS[this.map], S = this.a.springs, n = this.h.nodes, m = this.h.springs;
    const span = f.hi - f.lo || 1, C = this.nodeRGB, L = this.lineRGB;
    const grey = (out, o) => { out[o] = GREY[0]; out[o + 1] = GREY[1]; out[o + 2] = GREY[2]; };
    if (f.on === "node") {
      for (let k = 0; k < n; k++) colour(map, (this.value(f, k) - f.lo) / span, C, 3 * k);
      for (let e = 0; e < m; e++) {
        const a = 3 * S[2 * e], b = 3 * S[2 * e + 1], o = 6 * e;
        L[o] = C[a]; L[o + 1] = C[a + 1]; L[o + 2] = C[a + 2];
        L[o + 3] = C[b]; L[o + 4] = C[b + 1]; L[o + 5] = C[b + 2];
      }
    } else {
      for (let k = 0; k < n; k++) grey(C, 3 * k);
      const broken = f.name === "broken_step";
      for (let e = 0; e < m; e++) {
        const v = this.value(f, e), o = 6 * e;
        if (broken && !(v > 0 && v <= this.step)) { grey(L, o); grey(L, o + 3); continue; }
        colour(map, (v - f.lo) / span, L, o);
        L[o + 3] = L[o]; L[o + 4] = L[o + 1]; L[o + 5] = L[o + 2];
      }
    }
    this.lines.geometry.attributes.color.needsUpdate = true;
    this.points.geometry.attributes.color.needsUpdate = true;
    this.drawBar(f);
    this.dirty = true;
  }

  // the field shown and its colour bar: the header's, or over a live
  // frame's displacement when that outgrows it
  bar1() {
    const f = this.field;
    if (!this.liveOn || f.array !== "displacement") return f;
    const U = this.displacement(), n = this.h.nodes;
    let lo = Infinity, hi = -Infinity;
    for (let k = 0; k < n; k++) { const v = this.value(f, k); if (v < lo) lo = v; if (v > hi) hi = v; }
    if (!(lo <= hi) || (lo >= f.lo && hi <= f.hi && hi - lo > 0.2 * (f.hi - f.lo))) return f;
    if (U.length === 0) return f;
    return niceBar(f, lo, hi);
  }

  drawBar(f) {
    const H = 200, x = 10, w = 18, stops = MAPS[this.map];
    const grad = svg("linearGradient", { id: `view${this.index}-grad`, x1: "0", y1: "1", x2: "0", y2: "0" },
      ...stops.map((c, i) => svg("stop", { offset: String(i / (stops.length - 1)), "stop-color": `rgb(${c.join(",")})` })));
    const unit = f.unit ? ` (${f.unit})` : "";
    const lines = wrap(f.label + unit, 22).slice(0, 3);
    const title = svg("text", { x: "2", y: "0", class: "bar-title" },
      ...lines.map((l, i) => svg("tspan", { x: "2", y: String(13 + 14 * i) }, l)));
    const top = 14 * lines.length + 10;
    const span = f.hi - f.lo || 1;
    const ticks = f.ticks.flatMap(([v, label]) => {
      const y = top + H * (1 - (v - f.lo) / span);
      return [svg("line", { x1: String(x + w), x2: String(x + w + 5), y1: String(y), y2: String(y), stroke: "#222" }),
        svg("text", { x: String(x + w + 8), y: String(y + 4), class: "bar-tick" }, label)];
    });
    this.bar.setAttribute("aria-label", `colour bar: ${f.label}${unit}, from ${f.ticks[0] ? f.ticks[0][1] : f.lo} to ${f.ticks.length ? f.ticks[f.ticks.length - 1][1] : f.hi}`);
    this.bar.setAttribute("height", String(top + H + 10));
    this.bar.replaceChildren(svg("defs", {}, grad), title,
      svg("rect", { x: String(x), y: String(top), width: String(w), height: String(H), fill: `url(#view${this.index}-grad)`, stroke: "#222" }),
      ...ticks);
  }

  setField(name) {
    this.field = this.fields.find((f) => f.name === name) || this.field;
    this.fieldSelect.value = this.field.name;
    this.recolour();
    this.redeform();
  }

  setFrame(k) {
    this.frame = k;
    this.fields = this.frames.fields;
    this.field = this.fields[k];
    this.fieldSelect.replaceChildren(el("option", { value: this.field.name, selected: true }, this.field.label));
    this.recolour();
    this.redeform();
  }

  setScale(s) {
    this.scale = s;
    this.scaleInput.value = String(s);
    this.redeform();
  }

  // ---- the camera: orbit about a target, z up -----------------------------
  reset() {
    this.target = this.center.clone();
    this.azimuth = -Math.PI / 3;
    // a drying block from above, where it cracks
    this.elevation = this.h.steps > 0 ? 0.95 : 0.45;
    const fov = this.camera.fov * Math.PI / 180;
    this.distance = 0.5 * this.size / Math.tan(fov / 2);
    this.place();
  }

  along(axis) {
    this.target = this.center.clone();
    if (axis === "x") { this.azimuth = Math.PI; this.elevation = 0; }
    if (axis === "y") { this.azimuth = -Math.PI / 2; this.elevation = 0; }
    if (axis === "z") { this.azimuth = -Math.PI / 2; this.elevation = Math.PI / 2 - 1e-3; }
    this.place();
  }

  place() {
    const lim = Math.PI / 2 - 1e-3;
    this.elevation = Math.max(-lim, Math.min(lim, this.elevation));
    const c = Math.cos(this.elevation);
    const dir = new THREE.Vector3(c * Math.cos(this.azimuth), c * Math.sin(this.azimuth), Math.sin(this.elevation));
    this.camera.position.copy(this.target).addScaledVector(dir, this.distance);
    this.camera.lookAt(this.target);
    this.dirty = true;
  }

  orbit(dx, dy) { this.azimuth -= dx; this.elevation += dy; this.place(); }

  pan(dx, dy) {
    const right = new THREE.Vector3().setFromMatrixColumn(this.camera.matrixWorld, 0);
    const up = new THREE.Vector3().setFromMatrixColumn(this.camera.matrixWorld, 1);
    const k = this.distance * 0.0015;
    this.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
    this.place();
  }

  zoom(f) { this.distance = Math.max(this.size * 0.02, Math.min(this.size * 50, this.distance * f)); this.place(); }

  listen() {
    const c = this.canvas;
    let last = null, mode = null;
    c.addEventListener("contextmenu", (e) => e.preventDefault());
    c.addEventListener("pointerdown", (e) => {
      c.setPointerCapture(e.pointerId);
      last = [e.clientX, e.clientY];
      mode = e.button === 2 || e.shiftKey ? "pan" : "orbit";
      c.focus();
    });
    c.addEventListener("pointermove", (e) => {
      if (!last) return;
      const dx = e.clientX - last[0], dy = e.clientY - last[1];
      last = [e.clientX, e.clientY];
      if (mode === "pan") this.pan(dx, dy); else this.orbit(dx * 0.008, dy * 0.008);
    });
    const end = () => { last = null; };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    c.addEventListener("wheel", (e) => { e.preventDefault(); this.zoom(Math.exp(Math.sign(e.deltaY) * 0.1)); }, { passive: false });
    c.addEventListener("keydown", (e) => {
      const step = 0.08, px = 30;
      const act = {
        ArrowLeft: () => (e.shiftKey ? this.pan(-px, 0) : this.orbit(-step, 0)),
        ArrowRight: () => (e.shiftKey ? this.pan(px, 0) : this.orbit(step, 0)),
        ArrowUp: () => (e.shiftKey ? this.pan(0, -px) : this.orbit(0, step)),
        ArrowDown: () => (e.shiftKey ? this.pan(0, px) : this.orbit(0, -step)),
        "+": () => this.zoom(0.9), "=": () => this.zoom(0.9), "-": () => this.zoom(1 / 0.9),
        r: () => this.reset(), x: () => this.along("x"), y: () => this.along("y"), z: () => this.along("z"),
      }[e.key];
      if (act) { e.preventDefault(); act(); }
    });
  }

  clipping() {
    const mats = [this.m0, this.m1, this.m2, this.m3].filter((m) => m);
    if (this.clipAxis === "off") {
      for (const m of mats) m.clippingPlanes = [];
    } else {
      const k = { x: 0, y: 1, z: 2 }[this.clipAxis];
      const [lo, hi] = this.h.bounds;
      const normal = new THREE.Vector3(k === 0 ? -1 : 0, k === 1 ? -1 : 0, k === 2 ? -1 : 0);
      this.plane.set(normal, lo[k] + this.clipAt * (hi[k] - lo[k]));
      for (const m of mats) m.clippingPlanes = [this.plane];
    }
    for (const m of mats) m.needsUpdate = true;
    this.dirty = true;
  }

  loop() {
    const t0 = performance.now();
    const tick = (now) => {
      if (this.frames && this.playing) {
        this.phase = Math.sin(2 * Math.PI * (now - t0) / 1600);
        this.redeform();
      }
      if (this.dirty) {
        this.dirty = false;
        this.renderer.render(this.world, this.camera);
        this.frameCount = (this.frameCount || 0) + 1;
        // milliseconds from the page's navigation to its first drawn view
        if (state.firstRender === undefined) state.firstRender = performance.now();
      }
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  // ---- live frames (a dynamic scene's, over the job's SSE stream) --------
  // network node id -> this view's node (-1: not in the view), or null when
  // the view has every node in the network's order
  netMap() {
    if (this.netIndex !== undefined) return this.netIndex;
    const ids = this.a.ids;
    if (!ids) return (this.netIndex = null);
    const map = new Int32Array(this.h.network_nodes).fill(-1);
    for (let k = 0; k < ids.length; k++) map[ids[k]] = k;
    return (this.netIndex = map);
  }

  // frame `fr` (decoded: dim, ids or null, displacement) as a displacement
  // over this view's nodes; nodes the frame leaves out keep the last one's
  addFrame(fr) {
    const n = this.h.nodes, u = new Float32Array(3 * n), map = this.netMap(), d = fr.dim;
    if (this.live.length) u.set(this.live[this.live.length - 1].u);
    const D = fr.displacement, ids = fr.ids, count = Math.floor(D.length / d);
    let biggest = this.liveMax || 0;
    for (let k = 0; k < count; k++) {
      const g = ids ? ids[k] : k, v = map ? (g < map.length ? map[g] : -1) : (g < n ? g : -1);
      if (v < 0) continue;
      for (let c = 0; c < 3; c++) u[3 * v + c] = c < d ? D[d * k + c] : 0;
      const m = Math.hypot(u[3 * v], u[3 * v + 1], u[3 * v + 2]);
      if (m > biggest) biggest = m;
    }
    this.liveMax = biggest;
    this.liveSkipped = (this.liveSkipped || 0) + (fr.skipped || 0);
    this.live.push({ u, index: fr.index, step: fr.step, time: fr.time });
    if (this.live.length === 1) this.liveControls();
    const slider = this.liveSlider;
    const following = this.liveAt === this.live.length - 2 && !this.replaying;
    slider.max = String(this.live.length - 1);
    if (following || this.liveAt < 0) this.showFrame(this.live.length - 1);
    else this.liveText();
  }

  liveControls() {
    const id = (s) => `view${this.index}-${s}`;
    this.liveOn = true;
    if (this.field.array !== "displacement") this.setField("displacement_magnitude");
    // a small motion scaled up to a tenth of the object, a large one as is
    if (this.liveMax > 0) {
      this.auto = Math.max(1, 0.1 * this.size / this.liveMax);
      this.scaleInput.max = String(Math.max(Number(this.scaleInput.max), 4 * this.auto));
      this.scaleInput.step = String(Number(this.scaleInput.max) / 400);
      this.setScale(this.auto);
    }
    const slider = el("input", { id: id("frame"), type: "range", min: "0", max: "0", step: "1", value: "0", "aria-label": "frame" });
    slider.addEventListener("input", () => { this.replaying = false; this.showFrame(Number(slider.value)); });
    const play = el("button", { type: "button", id: id("replay") }, "Replay");
    play.addEventListener("click", () => this.replay());
    const on = el("input", { type: "checkbox", id: id("live-on"), checked: true });
    on.addEventListener("change", () => { this.liveOn = on.checked; this.recolour(); this.redeform(); });
    this.liveSlider = slider;
    this.liveOut = el("output", { for: id("frame") });
    this.liveLine.replaceChildren(el("label", { for: id("frame") }, "Frame "), slider, " ", this.liveOut, " ", play, " ",
      on, el("label", { for: id("live-on") }, " show the frames (off: the final state)"));
    this.liveLine.hidden = false;
  }

  liveText() {
    const f = this.live[this.liveAt];
    if (!f) return;
    const skipped = this.liveSkipped ? ` · ${this.liveSkipped} not received` : "";
    this.liveOut.textContent = `${this.liveAt + 1} of ${this.live.length} · step ${f.step} · t = ${Number(Number(f.time).toPrecision(4))} t0${skipped}`;
  }

  showFrame(k) {
    this.liveAt = Math.max(0, Math.min(this.live.length - 1, k));
    this.liveSlider.value = String(this.liveAt);
    this.liveText();
    if (!this.liveOn) return;
    this.recolour();
    this.redeform();
  }

  // the received frames again from the first, at 20 a second
  replay() {
    this.replaying = true;
    let k = 0;
    const next = () => {
      if (!this.replaying) return;
      this.showFrame(k++);
      if (k < this.live.length) setTimeout(next, 50);
      else this.replaying = false;
    };
    next();
  }

  // ---- for tests ---------------------------------------------------------
  // pixels unlike the background
  inked() {
    const c = this.canvas, tmp = document.createElement("canvas");
    tmp.width = c.width; tmp.height = c.height;
    const g = tmp.getContext("2d");
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, tmp.width, tmp.height).data;
    let inked = 0, sum = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] < 250 || d[i + 1] < 250 || d[i + 2] < 250) inked++;
      sum = (sum + d[i] * 3 + d[i + 1] * 5 + d[i + 2] * 7 + i) % 1000000007;
    }
    return { inked, digest: sum, frames: this.frameCount || 0 };
  }

  // the deformed position of the node farthest along x, on the screen
  tip() {
    const P = this.a.positions;
    let best = 0;
    for (let k = 0; k < this.h.nodes; k++) if (P[3 * k] > P[3 * best]) best = k;
    const v = new THREE.Vector3(this.nodeXYZ[3 * best], this.nodeXYZ[3 * best + 1], this.nodeXYZ[3 * best + 2]);
    const world = v.toArray();
    v.project(this.camera);
    return { world, screen: [(v.x + 1) / 2 * this.canvas.clientWidth, (1 - v.y) / 2 * this.canvas.clientHeight] };
  }
}

// ---- the page -----------------------------------------------------------
// `frames`: per scene the live frames received (decoded), kept for the
// scene's viewer, which may come after them (its view is read at the end)
const state = { viewers: [], ready: false, errors: [], frames: new Map(), loading: new Set(), tried: new Map() };
window.msmView = state;

// One `frame` event of the job's SSE stream (app.js passes each on): a
// dynamic scene's displacement at one step, over all the network's nodes or
// the subset `ids` names, base64 little-endian.
window.msmFrame = (d) => {
  try {
    const fr = { index: d.index, step: d.step, time: d.time, skipped: d.skipped || 0, dim: d.dim || 3,
      ids: d.ids ? decode(d.ids, Uint32Array) : null, displacement: decode(d.displacement, Float32Array) };
    if (!state.frames.has(d.scene)) state.frames.set(d.scene, []);
    state.frames.get(d.scene).push(fr);
    const v = state.viewers.find((x) => x.index === d.scene);
    if (v) v.addFrame(fr);
    else live(d.scene);
  } catch (e) {
    state.errors.push("a frame event: " + e);
  }
};

// the view section, shown, with its heading
function shown() {
  const root = document.getElementById("view3d");
  if (root && root.hidden) { root.hidden = false; root.replaceChildren(el("h2", {}, "3D view")); }
  return root;
}

// scene n's viewer from its view file, and the frames received so far; null
// when the scene has none (yet) or another call is reading it
async function viewer(jobId, n, scene) {
  if (state.loading.has(n)) return null;
  state.loading.add(n);
  try {
    const resp = await window.msmApi(`/jobs/${encodeURIComponent(jobId)}/scenes/${n}/view`);
    if (!resp.ok) return resp;
    const view = parseView(await resp.arrayBuffer());
    const have = state.viewers.find((x) => x.index === n);
    if (have) return have;
    const v = new Viewer(shown(), view, scene, n);
    state.viewers.push(v);
    for (const fr of state.frames.get(n) || []) v.addFrame(fr);
    return v;
  } finally {
    state.loading.delete(n);
  }
}

// a running job's frames for scene n without its viewer: read its view (a
// dynamic scene's is written before it steps), at most every 3 s
function live(n) {
  const id = window.msmJobId, now = performance.now();
  if (!id || !webgl() || now - (state.tried.get(n) || -Infinity) < 3000) return;
  state.tried.set(n, now);
  viewer(id, n, null).catch((e) => state.errors.push(String(e)));
}

// a scene that kept no view: say so, and offer to run the job again with
// "view" among that scene's artifacts (GET /jobs/{id}/spec, POST /jobs)
function rerun(id, n) {
  const button = el("button", { type: "button", id: `view${n}-rerun` }, "Rerun with the 3D view kept");
  const status = el("span", { role: "status" });
  button.addEventListener("click", async () => {
    button.disabled = true;
    status.textContent = " Submitting...";
    try {
      const got = await window.msmApi(`/jobs/${id}/spec`);
      if (!got.ok) throw new Error("the job's spec: HTTP " + got.status);
      const spec = await got.json();
      const scene = (spec.scenes || [])[n];
      if (!scene) throw new Error("the job has no scene " + (n + 1));
      const had = scene.artifacts || spec.artifacts || ["summary"];
      scene.artifacts = had.includes("view") ? had : had.concat(["view"]);
      const posted = await window.msmApi("/jobs", { method: "POST",
        headers: { "Content-Type": "application/json" }, body: JSON.stringify(spec) });
      const body = await posted.json().catch(() => null);
      if (posted.status !== 202) throw new Error(body && body.error ? body.error.message : "HTTP " + posted.status);
      location.href = "/ui/jobs/" + body.id;
    } catch (e) {
      button.disabled = false;
      status.textContent = " " + e.message;
    }
  });
  return el("p", { class: "note" }, `Scene ${n + 1} kept no 3D view (kept by default on networks of at most 200 000 springs; ` +
    'a job keeps one with "view" in its artifacts, e.g. "artifacts": ["summary", "view"]). ', button, status);
}

async function show(job) {
  const root = document.getElementById("view3d");
  if (!root || !job || !job.result) return;
  const result = job.result;
  const kept = new Set((result.artifacts || []).filter((a) => a.format === "view").map((a) => a.scene));
  const solved = new Set((result.artifacts || []).map((a) => a.scene));
  if (kept.size === 0 && solved.size === 0) { state.ready = true; return; }
  shown();
  if (!webgl()) {
    root.append(el("p", { class: "note", role: "status" },
      "This browser has no WebGL, so the 3D view is off. The plots and tables below work as before."));
    state.ready = true;
    return;
  }
  for (const n of [...solved].sort((a, b) => a - b)) {
    const scene = (result.scenes || [])[n];
    if (!kept.has(n)) {
      root.append(rerun(job.id, n));
      continue;
    }
    if (state.viewers.some((x) => x.index === n)) continue; // live already
    // a live read of the same scene first
    while (state.loading.has(n)) await new Promise((r) => setTimeout(r, 50));
    if (state.viewers.some((x) => x.index === n)) continue;
    const got = await viewer(job.id, n, scene);
    if (got instanceof Response) {
      const body = await got.json().catch(() => null);
      root.append(el("p", { class: "note" }, `Scene ${n + 1}: ` + (body && body.error ? body.error.message : "no view (" + got.status + ")")));
    }
  }
  // viewers in the scenes' order, live ones too
  state.viewers.sort((a, b) => a.index - b.index);
  state.ready = true;
}

window.msmViews = (job) => show(job).catch((e) => {
  state.errors.push(String(e));
  state.ready = true;
  const root = document.getElementById("view3d");
  if (root) root.append(el("p", { class: "note", role: "alert" }, "The 3D view failed: " + e.message));
});
if (window.msmJobShown) window.msmViews(window.msmJobShown);
