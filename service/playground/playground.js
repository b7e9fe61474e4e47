// The Texgen playground: a scene edited through controls generated from the service's own
// JSON Schema (GET /openapi.json), rendered through POST /v1/render as the controls move.
// No framework, no build step, nothing fetched from elsewhere.

const $ = (id) => document.getElementById(id);
const state = {
  schemas: {}, // components.schemas of the OpenAPI document
  examples: {}, // name -> scene
  effects: {}, // effect name -> its layer schema
  scene: null,
  timer: null,
  controller: null,
  job: null, // the last preview's job (from the Location header)
  generation: 0,
  auth: "off", // GET /healthz: "off", or "keys" (every /v1 request needs a key)
};

// ---------------------------------------------------------------------------- schema

function resolve(schema) {
  let s = schema || {};
  while (s.$ref) s = state.schemas[s.$ref.split("/").pop()];
  return s;
}

function nullable(schema) {
  const alts = schema.anyOf || [];
  if (alts.length === 2 && alts.some((a) => a.type === "null")) {
    return resolve(alts.find((a) => a.type !== "null"));
  }
  return null;
}

function bounds(s) {
  const lo = s.minimum ?? s.exclusiveMinimum;
  const hi = s.maximum ?? s.exclusiveMaximum;
  return [lo, hi];
}

// ---------------------------------------------------------------------------- controls

function wrap(name, pointer, ...inputs) {
  const div = document.createElement("div");
  div.className = "control";
  div.dataset.pointer = pointer;
  const label = document.createElement("label");
  label.textContent = name;
  const box = document.createElement("div");
  box.append(...inputs);
  div.append(label, box);
  return div;
}

function numberInput(s, value, onInput) {
  const input = document.createElement("input");
  input.type = "number";
  input.step = s.type === "integer" ? "1" : "any";
  input.value = value ?? "";
  input.addEventListener("input", () => {
    if (input.value === "") return;
    onInput(s.type === "integer" ? parseInt(input.value, 10) : parseFloat(input.value));
  });
  return input;
}

function numberControl(name, s, value, pointer, set) {
  const [lo, hi] = bounds(s);
  const num = numberInput(s, value, (v) => {
    if (range) range.value = v;
    set(v);
  });
  num.name = pointer;
  let range = null;
  if (lo !== undefined && hi !== undefined && hi - lo <= 1e4) {
    range = document.createElement("input");
    range.type = "range";
    range.min = lo;
    range.max = hi;
    range.step = s.type === "integer" ? 1 : (hi - lo) / 500;
    range.value = value ?? lo;
    range.addEventListener("input", () => {
      const v = s.type === "integer" ? parseInt(range.value, 10) : parseFloat(range.value);
      num.value = v;
      set(v);
    });
  }
  return wrap(name, pointer, ...(range ? [range, num] : [num]));
}

function control(name, schema, value, pointer, set) {
  const s = resolve(schema);
  const inner = nullable(s);
  if (inner) {
    const given = value !== null && value !== undefined;
    const on = document.createElement("input");
    on.type = "checkbox";
    on.checked = given;
    on.title = "set (unchecked: the default)";
    const sub = control(name, inner, given ? value : defaultOf(inner), pointer, set);
    for (const el of sub.querySelectorAll("input, select, textarea")) {
      el.disabled = !given;
      if (!given && el.type === "number") el.value = "";
    }
    sub.querySelector("label").prepend(on);
    on.addEventListener("change", () => set(on.checked ? defaultOf(inner) : null, true));
    return sub;
  }
  const choice = presetOrObject(s);
  if (choice) return presetControl(name, choice, value ?? s.default, pointer, set);
  if (s.const !== undefined) {
    const span = document.createElement("span");
    span.textContent = s.const;
    return wrap(name, pointer, span);
  }
  if (s.enum) {
    const select = document.createElement("select");
    select.name = pointer;
    for (const v of s.enum) select.add(new Option(String(v), JSON.stringify(v)));
    select.value = JSON.stringify(value ?? s.default);
    select.addEventListener("change", () => set(JSON.parse(select.value)));
    return wrap(name, pointer, select);
  }
  if (s.type === "boolean") {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.name = pointer;
    box.checked = Boolean(value ?? s.default);
    box.addEventListener("change", () => set(box.checked));
    return wrap(name, pointer, box);
  }
  if (s.type === "number" || s.type === "integer") {
    return numberControl(name, s, value ?? s.default, pointer, set);
  }
  if (s.type === "array" && s.prefixItems && s.prefixItems.every((p) => resolve(p).type === "number")) {
    const vec = (value ?? s.default ?? s.prefixItems.map(() => 0)).slice();
    const div = document.createElement("div");
    div.className = "vector";
    vec.forEach((x, k) => {
      const input = numberInput({ type: "number" }, x, (v) => {
        vec[k] = v;
        set(vec.slice());
      });
      input.step = "0.05";
      input.name = `${pointer}/${k}`;
      div.append(input);
    });
    return wrap(name, pointer, div);
  }
  if (s.properties) {
    const obj = value && typeof value === "object" ? value : defaultOf(s);
    const box = document.createElement("fieldset");
    objectControls(box, s, obj, pointer);
    const div = wrap(name, pointer, box);
    if (obj !== value) set(obj); // the object the controls edit is the scene's
    return div;
  }
  if (s.type === "string" && name === "texture") {
    const select = document.createElement("select");
    select.name = pointer;
    for (const t of Object.keys(state.scene.textures || {})) select.add(new Option(t, t));
    select.value = value;
    select.addEventListener("change", () => set(select.value));
    return wrap(name, pointer, select);
  }
  if (s.type === "string") {
    const input = document.createElement("input");
    input.name = pointer;
    input.value = value ?? s.default ?? "";
    input.addEventListener("change", () => set(input.value));
    return wrap(name, pointer, input);
  }
  const text = document.createElement("textarea"); // anything else: JSON
  text.name = pointer;
  text.rows = 3;
  text.value = JSON.stringify(value ?? s.default ?? null);
  text.addEventListener("change", () => {
    try {
      set(JSON.parse(text.value));
    } catch (err) {
      showErrors([{ pointer, message: `not JSON: ${err.message}` }]);
    }
  });
  return wrap(name, pointer, text);
}

// A union of presets (string enums or consts) and one or more objects: the quality (a preset
// or its knobs), a projector's occlusion and falloff ("none" or their knobs). Found from the
// schema's shape, not from field names, so a new field of that shape gets the same control.
function presetOrObject(s) {
  const alts = (s.oneOf || s.anyOf || []).map(resolve);
  const isPreset = (a) => a.enum !== undefined || a.const !== undefined;
  const presets = alts.filter(isPreset).flatMap((a) => a.enum ?? [a.const]);
  const objects = alts.filter((a) => a.properties);
  const whole = presets.length && objects.length && alts.every((a) => isPreset(a) || a.properties);
  return whole ? { presets, objects } : null;
}

// The property that tells an object variant apart (a `const`, such as occlusion's
// mode "depth"): [name, value], or null.
function discriminator(object) {
  for (const [name, prop] of Object.entries(object.properties)) {
    const p = resolve(prop);
    if (p.const !== undefined) return [name, p.const];
  }
  return null;
}

// Which of the union's objects a value is: the one whose discriminator it carries.
function variantOf(objects, value) {
  const k = objects.findIndex((o) => {
    const tag = discriminator(o);
    return tag && value[tag[0]] === tag[1];
  });
  return Math.max(k, 0);
}

// "…" marks a choice that opens its own controls.
function variantLabel(object, count) {
  const tag = discriminator(object);
  if (tag) return `${tag[1]}…`;
  return count > 1 ? `${object.title}…` : "custom…";
}

function presetControl(name, choice, value, pointer, set) {
  const select = document.createElement("select");
  select.name = pointer;
  for (const v of choice.presets) select.add(new Option(String(v), JSON.stringify(v)));
  choice.objects.forEach((o, k) => select.add(new Option(variantLabel(o, choice.objects.length), `object:${k}`)));
  const custom = value !== null && typeof value === "object";
  const k = custom ? variantOf(choice.objects, value) : -1;
  select.value = custom ? `object:${k}` : JSON.stringify(value);
  select.addEventListener("change", () => {
    const [kind, index] = select.value.split(":");
    // an object starts as its required fields at their defaults, which the service accepts
    const picked = kind === "object" ? defaultOf(choice.objects[Number(index)]) : JSON.parse(select.value);
    set(picked, true); // structural: the object's controls appear or go
  });
  const div = wrap(name, pointer, select);
  if (custom) {
    const box = document.createElement("fieldset");
    objectControls(box, choice.objects[k], value, pointer);
    div.append(box);
  }
  return div;
}

function defaultOf(s) {
  if (s.default !== undefined) return s.default;
  if (s.const !== undefined) return s.const;
  if (s.enum) return s.enum[0];
  if (s.properties) {
    const obj = {}; // the required fields, each at its own default
    for (const name of s.required || []) obj[name] = defaultOf(resolve(s.properties[name]));
    return obj;
  }
  if (s.type === "number" || s.type === "integer") return s.minimum ?? 1;
  if (s.prefixItems) return s.prefixItems.map(() => 0);
  return null;
}

function objectControls(container, schema, obj, pointer, rerender) {
  const s = resolve(schema);
  for (const [name, prop] of Object.entries(s.properties || {})) {
    const set = (v, structural) => {
      if (v === null) delete obj[name];
      else obj[name] = v;
      changed(structural);
    };
    container.append(control(name, prop, obj[name], `${pointer}/${name}`, set));
  }
  if (rerender) rerender();
}

// ---------------------------------------------------------------------------- the service

// Every /v1 request goes through api(). With keys (DESIGN §18) it carries the tab's key as a
// Bearer header. An <img src>, a download link or an EventSource cannot carry a header, so
// frames, masks and files are fetched as blobs through it, and job progress is polled.
const KEY_ITEM = "texgen.key"; // sessionStorage: this tab's alone, gone when the tab closes

function apiKey() {
  return state.auth === "keys" ? sessionStorage.getItem(KEY_ITEM) || "" : "";
}

function api(path, options = {}) {
  const headers = new Headers(options.headers);
  const key = apiKey();
  if (key) headers.set("authorization", `Bearer ${key}`);
  return fetch(path, { ...options, headers });
}

// A /v1 answer's JSON, or null once refused() has said why there is none.
async function apiJson(path, options) {
  const response = await api(path, options);
  const body = await problem(response);
  if (response.ok) return body;
  refused(response, body);
  return null;
}

// Say why the service said no. A 401 or 403 is about the key, not the scene: say so plainly
// (the 403's detail names the scope the key lacks); otherwise show the scene's errors next to
// the controls they name.
function refused(response, body) {
  const detail = body.detail || body.title || "";
  const keyProblem = response.status === 401 || response.status === 403;
  if (response.status === 401) status(`the key is missing or not valid: ${detail}`, true);
  else if (response.status === 403) status(`the key may not do this: ${detail}`, true);
  else status(`${response.status} ${body.title || ""}: ${body.detail || ""}`, true);
  if (state.auth === "keys") $("api-key").classList.toggle("invalid", keyProblem);
  if (!keyProblem) showErrors(body.errors || []);
}

// The key field, shown only when the service asks for keys. Typing a key retries the preview.
function keyField() {
  const input = $("api-key");
  $("key-box").hidden = false;
  input.value = sessionStorage.getItem(KEY_ITEM) || "";
  input.addEventListener("input", () => {
    const key = input.value.trim();
    if (key) sessionStorage.setItem(KEY_ITEM, key);
    else sessionStorage.removeItem(KEY_ITEM);
    input.classList.remove("invalid");
    changed(false);
  });
}

// A file the service holds, saved through api() (a plain link would go without the key).
async function download(href, name) {
  const response = await api(href);
  if (!response.ok) {
    refused(response, await problem(response));
    return;
  }
  const url = URL.createObjectURL(await response.blob());
  const a = Object.assign(document.createElement("a"), { href: url, download: name });
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}

// ---------------------------------------------------------------------------- the page

function buildControls() {
  const cam = $("camera");
  cam.replaceChildren(Object.assign(document.createElement("legend"), { textContent: "camera" }));
  const scene = state.scene;
  scene.camera = scene.camera || {};
  const camSchema = "eye" in scene.camera || !("view" in scene.camera) ? "LookAtCamera" : "MatrixCamera";
  objectControls(cam, { $ref: `#/components/schemas/${camSchema}` }, scene.camera, "/camera");
  const settings = $("settings");
  settings.replaceChildren(Object.assign(document.createElement("legend"), { textContent: "output and quality" }));
  scene.output = scene.output || {};
  objectControls(settings, state.schemas.Scene.properties.output, scene.output, "/output");
  settings.append(
    control("quality", state.schemas.Scene.properties.quality, scene.quality, "/quality", (v) => {
      scene.quality = v;
      changed(true);
    }),
  );
  const layers = $("layers");
  layers.replaceChildren();
  const maskLayer = $("mask-layer");
  const keep = maskLayer.value;
  maskLayer.replaceChildren();
  (scene.layers || []).forEach((layer, i) => {
    const set = document.createElement("fieldset");
    set.dataset.pointer = `/layers/${i}`;
    const legend = document.createElement("legend");
    legend.textContent = `layer ${i}: ${layer.effect} `;
    const remove = document.createElement("button");
    remove.type = "button";
    remove.textContent = "remove";
    remove.addEventListener("click", () => {
      scene.layers.splice(i, 1);
      changed(true);
    });
    legend.append(remove);
    set.append(legend);
    const schema = state.effects[layer.effect];
    if (schema) objectControls(set, schema, layer, `/layers/${i}`);
    layers.append(set);
    maskLayer.add(new Option(`${i}: ${layer.effect}`, String(i)));
  });
  if (keep && Number(keep) < (scene.layers || []).length) maskLayer.value = keep;
  dragTargets();
}

function previewScene() {
  const scene = structuredClone(state.scene);
  scene.frames = { times: [parseFloat($("time").value)] };
  if ($("show-mask").checked) scene.report = { ...(scene.report || {}), mask: true };
  return scene;
}

function showSource() {
  const text = JSON.stringify(state.scene, null, 2);
  $("scene-json").textContent = text;
  const origin = window.location.origin;
  // with keys, a variable stands for the key: the page never prints a secret
  const auth = state.auth === "keys" ? `-H "authorization: Bearer $TEXGEN_KEY" ` : "";
  $("curl").textContent =
    `curl -s ${origin}/v1/render ${auth}-H 'content-type: application/json' -o frame.png \\\n` +
    `  --data-binary @- <<'EOF'\n${JSON.stringify(state.scene)}\nEOF`;
}

function changed(structural) {
  if (structural) buildControls();
  showSource();
  clearErrors();
  clearTimeout(state.timer);
  state.timer = setTimeout(render, 150);
}

function status(text, error) {
  const el = $("status");
  el.textContent = text;
  el.classList.toggle("error", Boolean(error));
}

function clearErrors() {
  for (const el of document.querySelectorAll(".control .error")) el.remove();
  for (const el of document.querySelectorAll(".control.invalid")) el.classList.remove("invalid");
}

function showErrors(errors) {
  const controls = [...document.querySelectorAll(".control[data-pointer]")];
  const unplaced = [];
  for (const e of errors) {
    const pointer = e.pointer || "";
    let best = null;
    for (const c of controls) {
      const p = c.dataset.pointer;
      if ((pointer === p || pointer.startsWith(p + "/")) && (!best || p.length > best.dataset.pointer.length)) {
        best = c;
      }
    }
    const text = `${pointer || "/"}: ${e.message}`;
    if (!best) {
      unplaced.push(text);
      continue;
    }
    const msg = document.createElement("div");
    msg.className = "error";
    msg.textContent = text;
    best.classList.add("invalid");
    best.append(msg);
  }
  if (unplaced.length) status(unplaced.join("; "), true);
}

async function problem(response) {
  try {
    const body = await response.json();
    return body;
  } catch {
    return { title: response.statusText, errors: [] };
  }
}

async function render() {
  if (state.controller) state.controller.abort();
  const controller = (state.controller = new AbortController());
  const generation = ++state.generation;
  status("rendering…");
  let response;
  try {
    response = await api("/v1/render", {
      method: "POST",
      headers: { "content-type": "application/json", accept: "image/png" },
      body: JSON.stringify(previewScene()),
      signal: controller.signal,
    });
  } catch (err) {
    if (err.name !== "AbortError") status(`cannot reach the service: ${err.message}`, true);
    return;
  }
  if (generation !== state.generation) return; // a newer request is on its way
  const location = response.headers.get("location");
  if (response.status === 200) {
    const blob = await response.blob();
    if (generation !== state.generation) return;
    const img = $("frame");
    const old = img.src;
    img.src = URL.createObjectURL(blob);
    if (old.startsWith("blob:")) URL.revokeObjectURL(old);
    img.dataset.generation = String(generation);
    status("");
    state.job = location;
    await showReport(location, generation);
    return;
  }
  if (response.status === 202) {
    status(`still rendering: ${location}`);
    return;
  }
  refused(response, await problem(response));
}

async function showReport(location, generation) {
  const job = await apiJson(location);
  if (!job || generation !== state.generation) return;
  $("report").textContent = JSON.stringify({ timings_ms: job.timings, qa: job.qa, work: job.work }, null, 2);
  const canvas = $("overlay");
  const ctx = canvas.getContext("2d");
  if (!$("show-mask").checked || !job.links.mask) {
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    return;
  }
  const mask = await api(job.links.mask); // a blob, not an <img src>: it needs the key
  if (!mask.ok) {
    refused(mask, await problem(mask));
    return;
  }
  const bitmap = await createImageBitmap(await mask.blob());
  if (generation !== state.generation) return;
  canvas.width = bitmap.width;
  canvas.height = bitmap.height;
  ctx.drawImage(bitmap, 0, 0);
  const data = ctx.getImageData(0, 0, canvas.width, canvas.height);
  const layer = Number($("mask-layer").value || 0);
  const channel = layer >> 3;
  const bit = 1 << (layer & 7);
  const px = data.data;
  for (let k = 0; k < px.length; k += 4) {
    const covered = px[k + 3] === 255;
    const valid = (px[k + channel] & bit) !== 0;
    px[k] = covered && !valid ? 255 : 0;
    px[k + 1] = covered && valid ? 200 : 0;
    px[k + 2] = 0;
    px[k + 3] = covered ? (valid ? 60 : 140) : 0;
  }
  ctx.putImageData(data, 0, 0);
}

// ---------------------------------------------------------------------------- files

async function makeFiles() {
  const scene = structuredClone(state.scene);
  scene.output = { ...(scene.output || {}), formats: ["png", "exr", "glb", "usdz"], texcoords: "npz" };
  status("making files…");
  let job = await apiJson("/v1/jobs", {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(scene),
  });
  while (job && !["succeeded", "failed", "cancelled"].includes(job.status)) {
    await new Promise((ok) => setTimeout(ok, 250));
    job = await apiJson(`/v1/jobs/${job.id}`); // polled: an EventSource cannot send the key
  }
  if (!job) return;
  if (job.status !== "succeeded") {
    status(`job ${job.id} ${job.status}: ${job.error?.message || ""}`, true);
    return;
  }
  const links = [
    ["PNG", job.links.frames.find((u) => u.endsWith(".png"))],
    ["EXR", job.links.frames.find((u) => u.endsWith(".exr"))],
    ["npz", job.links.texcoords],
    ["glb", job.links.scene],
    ["usdz", job.links.usd],
    ["report", job.links.report],
  ];
  const box = $("downloads");
  box.replaceChildren();
  for (const [label, href] of links) {
    if (!href) continue;
    const a = document.createElement("a");
    a.href = href;
    a.textContent = label;
    a.download = "";
    a.dataset.kind = label.toLowerCase();
    // with keys, the link itself would go without one: fetch the file through api()
    if (state.auth === "keys") {
      a.addEventListener("click", (e) => {
        e.preventDefault();
        download(href, href.split("/").pop());
      });
    }
    box.append(a);
  }
  status(`files of job ${job.id}`);
}

async function upload(file, params) {
  const body = await apiJson(`/v1/assets${params}`, { method: "POST", body: file });
  return body ? body.id : null;
}

// ---------------------------------------------------------------------------- orbit

// What a drag turns: the camera, or any layer posed by an eye and a target (a projector).
function dragged() {
  const value = $("drag-target").value;
  if (value === "camera" || value === "") return state.scene.camera;
  return (state.scene.layers || [])[Number(value)];
}

function dragTargets() {
  const select = $("drag-target");
  const keep = select.value;
  select.replaceChildren(new Option("camera", "camera"));
  (state.scene.layers || []).forEach((layer, i) => {
    const props = resolve(state.effects[layer.effect] || {}).properties || {};
    if (props.eye && props.target) select.add(new Option(`layer ${i}: ${layer.effect}`, String(i)));
  });
  select.value = [...select.options].some((o) => o.value === keep) ? keep : "camera";
}

function orbit() {
  const box = $("frame-box");
  let last = null;
  box.addEventListener("pointerdown", (e) => {
    const posed = dragged() || {};
    if (!posed.eye && "view" in posed) return; // a matrix camera does not orbit
    last = [e.clientX, e.clientY];
    box.setPointerCapture(e.pointerId);
    box.classList.add("dragging");
  });
  box.addEventListener("pointerup", () => {
    last = null;
    box.classList.remove("dragging");
  });
  box.addEventListener("pointermove", (e) => {
    if (!last) return;
    const dx = e.clientX - last[0];
    const dy = e.clientY - last[1];
    last = [e.clientX, e.clientY];
    const cam = dragged();
    const target = cam.target || [0, 0, 0];
    const eye = cam.eye || [0, 0, 3];
    const v = eye.map((x, k) => x - target[k]);
    const r = Math.hypot(...v) || 1;
    let az = Math.atan2(v[0], v[2]) - dx * 0.01;
    let el = Math.asin(Math.max(-1, Math.min(1, v[1] / r))) + dy * 0.01;
    el = Math.max(-1.5, Math.min(1.5, el));
    cam.eye = [
      target[0] + r * Math.cos(el) * Math.sin(az),
      target[1] + r * Math.sin(el),
      target[2] + r * Math.cos(el) * Math.cos(az),
    ].map((x) => Math.round(x * 1e4) / 1e4);
    changed(true);
  });
}

// ---------------------------------------------------------------------------- start

function starterLayer(effect) {
  for (const scene of Object.values(state.examples)) {
    const layer = (scene.layers || []).find((l) => l.effect === effect);
    if (layer) return structuredClone(layer);
  }
  return { effect };
}

function load(name) {
  state.scene = structuredClone(state.examples[name]);
  changed(true);
}

// The service's auth mode; one that predates keys answers without "auth": off.
async function authMode() {
  const health = await (await fetch("/healthz")).json();
  return health.auth === "keys" ? "keys" : "off";
}

async function start() {
  state.auth = await authMode();
  if (state.auth === "keys") keyField();
  const doc = await (await fetch("/openapi.json")).json();
  state.schemas = doc.components.schemas;
  const examples = doc.paths["/v1/jobs"].post.requestBody.content["application/json"].examples;
  for (const [name, ex] of Object.entries(examples)) state.examples[name] = ex.value;
  for (const ref of resolve(state.schemas.Scene.properties.layers).items.oneOf) {
    const s = resolve(ref);
    state.effects[s.properties.effect.const] = s;
  }
  const select = $("example");
  for (const name of Object.keys(state.examples)) select.add(new Option(name, name));
  const first = "projector" in state.examples ? "projector" : Object.keys(state.examples)[0];
  select.value = first;
  select.addEventListener("change", () => load(select.value));
  const add = $("add-effect");
  for (const name of Object.keys(state.effects)) add.add(new Option(name, name));
  $("add-layer").addEventListener("click", () => {
    const layer = starterLayer(add.value);
    const textures = Object.keys(state.scene.textures || {});
    if (!textures.length) {
      state.scene.textures = { checker: { builtin: "checker" } };
      textures.push("checker");
    }
    if (!textures.includes(layer.texture)) layer.texture = textures[0];
    state.scene.layers = [...(state.scene.layers || []), layer];
    changed(true);
  });
  $("time").addEventListener("input", () => {
    $("time-value").textContent = $("time").value;
    changed(false);
  });
  $("show-mask").addEventListener("change", () => changed(false));
  $("mask-layer").addEventListener("change", () => changed(false));
  $("make-files").addEventListener("click", makeFiles);
  $("mesh-file").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    if (!file) return;
    const ext = file.name.split(".").pop().toLowerCase();
    const id = await upload(file, `?format=${encodeURIComponent(ext)}`);
    if (id) {
      state.scene.mesh = { asset: id };
      changed(true);
    }
  });
  $("texture-file").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    if (!file) return;
    const id = await upload(file, "");
    if (id) {
      const name = textureName(file.name);
      state.scene.textures = { ...(state.scene.textures || {}), [name]: { asset: id } };
      changed(true);
    }
  });
  orbit();
  load(first);
}

// A texture's name in the scene: the file's stem made to fit the names the schema allows
// (letters, digits, '.', '_', '-'; a letter or digit first; at most 64), so "my photo (1).png"
// becomes "my_photo__1_" instead of a 422.
function textureName(fileName) {
  const stem = fileName.replace(/\.[^.]*$/, "");
  const safe = stem.replace(/[^A-Za-z0-9._-]/g, "_").replace(/^[._-]+/, "").slice(0, 64);
  return safe || "upload";
}

start().catch((err) => status(`the playground could not start: ${err.message}`, true));
