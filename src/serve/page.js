// tracer serve's page: it shows what the server computes and computes nothing of the
// lecture itself. Every number comes from /api/trace, which is `tracer --pixel I,J --json`.
"use strict";

const $ = (id) => document.getElementById(id);
const state = { X: 0, Y: 0, version: 0, pixel: null, files: [], hoverTimer: null, asked: 0, figuresAsked: 0 };

function settings() {
  return `precision=${$("precision").value}&pixel_at=${$("pixel-at").value}`;
}

async function getJson(url, options) {
  const response = await fetch(url, options);
  const body = await response.json();
  return { status: response.status, body };
}

async function loadState() {
  const { body } = await getJson("/api/state");
  state.X = body.resolution[0];
  state.Y = body.resolution[1];
  state.version = body.version;
  state.files = body.files;
  $("scene-name").textContent = body.scene;
  $("summary").textContent = body.summary;
  $("warnings").textContent = body.warnings.join("\n");
  if (document.activeElement !== $("scene")) {
    $("scene").value = await (await fetch("/api/scene")).text();
  }
  const list = $("files");
  list.replaceChildren();
  for (const name of body.files) {
    const li = document.createElement("li");
    const a = document.createElement("a");
    a.href = `/files/${name}`;
    a.textContent = name;
    li.append(a);
    list.append(li);
  }
  const img = $("render");
  img.src = `/files/render.png?v=${body.version}`;
  caseMaps();
  zoom();
}

function zoom() {
  const k = Number($("zoom").value);
  $("render").style.width = `${state.X * k}px`;
  $("render").style.height = `${state.Y * k}px`;
  mark();
}

// The pixel (i, j) under a pointer event: i from the left, j = 0 the bottom row.
function pixelAt(event) {
  const rect = $("render").getBoundingClientRect();
  const i = Math.floor(((event.clientX - rect.left) / rect.width) * state.X);
  const row = Math.floor(((event.clientY - rect.top) / rect.height) * state.Y);
  if (i < 0 || i >= state.X || row < 0 || row >= state.Y) return null;
  return [i, state.Y - 1 - row];
}

function mark() {
  const m = $("marker");
  if (!state.pixel) {
    m.style.display = "none";
    return;
  }
  const k = Number($("zoom").value);
  const [i, j] = state.pixel;
  m.style.display = "block";
  m.style.left = `${i * k - 1}px`;
  m.style.top = `${(state.Y - 1 - j) * k - 1}px`;
  m.style.width = `${k}px`;
  m.style.height = `${k}px`;
}

// A value as the trace has it: numbers in full, vectors as (x, y, z).
function show(v) {
  if (v === null) return "none (null)";
  if (Array.isArray(v) && v.every((x) => typeof x !== "object" || x === null)) {
    return `(${v.map(show).join(", ")})`;
  }
  return typeof v === "string" ? v : JSON.stringify(v);
}

function isLeaf(v) {
  return v === null || typeof v !== "object" || (Array.isArray(v) && v.every((x) => x === null || typeof x !== "object"));
}

// One row per quantity, in the trace's own order (the lecture's); `path` is the
// quantity's place in the JSON (data-path), its exact JSON text in data-json.
function build(parent, value, path, lectureDiffers) {
  for (const [key, v] of Object.entries(value)) {
    const p = path ? `${path}.${key}` : key;
    if (isLeaf(v)) {
      const row = document.createElement("div");
      row.className = "row";
      if (key.endsWith("_lecture")) {
        row.classList.add("lecture");
        const robust = value[key.slice(0, -"_lecture".length)];
        if (robust !== undefined && JSON.stringify(robust) !== JSON.stringify(v)) {
          row.classList.add("differs");
          lectureDiffers.push(p);
        }
      }
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = key;
      const val = document.createElement("span");
      val.className = "value";
      val.dataset.path = p;
      val.dataset.json = JSON.stringify(v);
      val.textContent = show(v);
      row.append(name, val);
      parent.append(row);
    } else {
      const group = document.createElement("div");
      group.className = "group";
      const name = document.createElement("div");
      name.className = "name";
      name.textContent = key;
      group.append(name);
      build(group, v, p, lectureDiffers);
      parent.append(group);
    }
  }
}

async function select(pixel, withFigures) {
  state.pixel = pixel;
  mark();
  const [i, j] = pixel;
  const asked = ++state.asked;
  const t0 = performance.now();
  $("pixel").textContent = `(${i}, ${j})`;
  const query = `i=${i}&j=${j}&${settings()}`;
  $("download").href = `/api/trace.json?${query}`;
  $("download").download = `pixel_${i}_${j}.json`;
  let { status, body } = await getJson(`/api/trace?${query}`);
  // A large scene's trace while another is being sent: ask again, if still wanted.
  // (for up to 30 s: another client may take up to 10 s + 1 s per MiB to take its own)
  for (let k = 0; status === 503 && k < 100 && asked === state.asked; k++) {
    await new Promise((done) => setTimeout(done, 300));
    ({ status, body } = await getJson(`/api/trace?${query}`));
  }
  if (asked !== state.asked) return; // a later pixel was asked meanwhile
  const trace = $("trace");
  trace.replaceChildren();
  if (status !== 200) {
    trace.textContent = body.error;
    return;
  }
  const differs = [];
  build(trace, body, "", differs);
  trace.dataset.pixel = `${i},${j}`;
  // From the request to the trace on the page, for the docs' measurement.
  trace.dataset.ms = (performance.now() - t0).toFixed(1);
  $("lecture-note").textContent =
    $("form").value === "lecture"
      ? differs.length
        ? `The lecture form differs at: ${differs.join(", ")}.`
        : "The lecture form agrees with the robust form here."
      : "";
  if (withFigures) await figures(i, j);
}

async function figures(i, j) {
  const asked = ++state.figuresAsked;
  const { status, body } = await getJson(`/api/figures?i=${i}&j=${j}`);
  if (asked !== state.figuresAsked) return; // a later pixel's figures were asked meanwhile
  const box = $("figures");
  if (status === 503) {
    // Another pixel's figures are being drawn: ask again for this one, if still wanted.
    setTimeout(() => asked === state.figuresAsked && figures(i, j), 300);
    return;
  }
  box.replaceChildren();
  if (status !== 200) {
    box.textContent = body.error;
    return;
  }
  for (const name of body.figures) {
    const img = document.createElement("img");
    img.src = `/files/${name}?p=${i},${j}`;
    img.alt = name;
    box.append(img);
  }
}

// The case maps of the whole image, where the lecture's and the robust forms differ
// (once a render).
function caseMaps() {
  const box = $("casemaps");
  box.replaceChildren();
  for (const name of state.files.filter((f) => /\.(cases|faces)\.png$/.test(f))) {
    const img = document.createElement("img");
    img.className = "casemap";
    img.src = `/files/${name}?v=${state.version}`;
    img.alt = name;
    box.append(img);
  }
}

async function render() {
  $("render-status").textContent = "rendering…";
  $("scene-error").textContent = "";
  const { status, body } = await getJson("/api/render", { method: "POST", body: $("scene").value });
  if (status === 200 && body.ok) {
    $("render-status").textContent = "rendered";
    await loadState();
    if (state.pixel) await select(state.pixel, false);
  } else {
    $("render-status").textContent = "not rendered";
    $("scene-error").textContent = body.error;
  }
}

$("render").addEventListener("click", (event) => {
  const p = pixelAt(event);
  if (p) select(p, true);
});
$("render").addEventListener("mousemove", (event) => {
  if (!$("hover").checked) return;
  clearTimeout(state.hoverTimer);
  state.hoverTimer = setTimeout(() => {
    const p = pixelAt(event);
    if (p) select(p, false);
  }, 60);
});
document.addEventListener("keydown", (event) => {
  if (event.target === $("scene") || !state.pixel) return;
  const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
  const d = moves[event.key];
  if (!d) return;
  event.preventDefault();
  const i = Math.min(state.X - 1, Math.max(0, state.pixel[0] + d[0]));
  const j = Math.min(state.Y - 1, Math.max(0, state.pixel[1] + d[1]));
  select([i, j], true);
});
for (const id of ["precision", "pixel-at"]) {
  $(id).addEventListener("change", () => state.pixel && select(state.pixel, false));
}
$("form").addEventListener("change", () => {
  document.body.classList.toggle("lecture-form", $("form").value === "lecture");
  if (state.pixel) select(state.pixel, false);
});
$("zoom").addEventListener("input", zoom);
$("render-button").addEventListener("click", render);
loadState();
