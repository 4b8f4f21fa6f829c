// facerender studio, the page: sentence box, FAP sliders, overlap builder, library, view, export, timeline.
// Every picture comes from the server's one renderer (the face the CLI renders).
import { coalescer, download, getJSON, post } from "./api.js";
import { compose, decompose, literal, overlapSentence } from "./sentence.js";

const $ = (sel) => document.querySelector(sel);
const el = (tag, props = {}, ...children) => {
  const node = Object.assign(document.createElement(tag), props);
  for (const c of children) node.append(c);
  return node;
};

const S = {
  meta: null,
  fapNames: [],
  base: "neutral",
  overlay: new Map(),
  values: null,
  operands: [],
  active: 0,
  points: [],
  keys: [],
  playing: null,
  client: Math.random().toString(36).slice(2),
  stats: { previews: 0, previewTimes: [] },
  drag: { quality: "draft" }, // what a slider asks for while it moves (a benchmark may compare others)
};
window.studio = S;

// ---------------------------------------------------------------------------------------------- view

function viewParams() {
  const bg = $("#background").value === "custom" ? $("#bg-colour").value : $("#background").value;
  return { view: $("#view").value, size: Number($("#size").value), background: bg };
}

function sentenceParams() {
  return { sentence: $("#sentence").value, domain: $("#domain").value, on_range: $("#on-range").value };
}

// --------------------------------------------------------------------------------------- evaluation

function showError(message, sentence) {
  const box = $("#error");
  if (!message && box.hidden && !box.textContent) return; // no error shown, none to show: touch nothing
  box.hidden = !message;
  box.textContent = message || "";
  box.dataset.sentence = sentence || "";
  if (message) {
    // the table below still holds the last valid sentence's values: say so
    $("#values").classList.add("stale");
    $("#values-count").textContent = `of the last valid sentence: ${$("#values").dataset.sentence || "none"}`;
  }
}

function showValues(values, sentence) {
  S.values = values;
  const names = [];
  values.forEach((v, i) => { if (v) names.push(S.fapNames[i]); });
  const tbody = $("#values tbody");
  const rows = tbody.children;
  const same = rows.length === names.length && names.every((n, k) => rows[k].dataset.fap === n);
  if (same) {
    // a drag changes numbers, not which FAPs are set: rewrite only the cells that changed (less layout
    // and paint per preview than a new table)
    names.forEach((name, k) => {
      const v = String(values[S.fapNames.indexOf(name)]);
      if (rows[k].dataset.value !== v) {
        rows[k].dataset.value = v;
        rows[k].querySelector(".v").textContent = v;
      }
    });
  } else {
    tbody.replaceChildren();
    for (const name of names) {
      const fap = S.meta.faps[S.fapNames.indexOf(name)];
      const v = String(values[S.fapNames.indexOf(name)]);
      tbody.append(el("tr", { className: "fap-value" },
        el("td", { textContent: String(fap.number) }),
        el("td", { textContent: name, className: "n" }),
        el("td", { textContent: v, className: "v" }),
        el("td", { textContent: fap.unit })));
      tbody.lastChild.dataset.fap = name;
      tbody.lastChild.dataset.value = v;
    }
  }
  $("#values").classList.remove("stale");
  const count = names.length ? `${names.length} non-zero` : "neutral (every FAP 0)";
  if ($("#values-count").textContent !== count) $("#values-count").textContent = count;
  $("#values").dataset.sentence = sentence;
  syncSliders();
}

// ------------------------------------------------------------------------------------------ preview

let previewSeq = 0;
let shownSeq = 0; // the newest request whose answer (picture or error) is on screen

// One request per change: the picture with its FAP values, or the sentence's error. At most two in
// flight (one drawing, the newest waiting on the server); answers older than what is shown are dropped.
// A request's slot is free as soon as its answer has arrived: showing it (decoding, the values table)
// goes on without holding back the next request, so the server always has the newest change waiting.
const submitPreview = coalescer(async (p) => {
  const seq = ++previewSeq;
  const t0 = performance.now();
  let r;
  try {
    r = await post("/api/preview", p);
  } catch (e) {
    if (e.status === 409) return; // superseded by a newer request of this tab
    if (seq < shownSeq) return;
    if (e.status === 422 || e.status === 400 || e.status === 413) {
      shownSeq = seq;
      if (p.sentence === $("#sentence").value) showError(e.message, p.sentence);
      return;
    }
    throw e;
  }
  const values = JSON.parse(r.headers.get("X-Facerender-Values"));
  const quality = r.headers.get("X-Facerender-Quality") || "full";
  const blob = await r.blob();
  if (seq < shownSeq) return; // a newer answer is already on screen
  shownSeq = seq;
  showPreview(seq, p, values, quality, blob, t0).catch((e) => console.error(e));
}, 2);

async function showPreview(seq, p, values, quality, blob, t0) {
  const img = $("#preview");
  const url = URL.createObjectURL(blob);
  const old = img.src;
  img.src = url; // decoded once, by the <img> itself
  if (old.startsWith("blob:")) URL.revokeObjectURL(old);
  if (p.frame === undefined) {
    showError(null);
    showValues(values, p.sentence);
  }
  await img.decode().catch(() => {});
  if (seq !== shownSeq) return; // a newer picture took the <img> while this one decoded
  img.width = img.naturalWidth;
  img.height = img.naturalHeight;
  img.dataset.sentence = p.sentence;
  img.dataset.quality = quality; // "draft" while a slider moves; "full" is the CLI's picture
  img.dataset.key = JSON.stringify(p);
  S.stats.previews += 1;
  S.stats.previewTimes.push([t0, performance.now()]);
  if (S.stats.previewTimes.length > 1000) S.stats.previewTimes.shift();
}

function previewSentence(sentence, extra = {}) {
  submitPreview({ sentence, domain: $("#domain").value, on_range: $("#on-range").value, ...viewParams(),
                  client: S.client, ...extra });
}

function update(extra = {}) {
  previewSentence($("#sentence").value, extra);
}

// -------------------------------------------------------------------------------------- the sentence

function setSentence(text) {
  $("#sentence").value = text;
  update();
}

function onSentenceInput() {
  const d = decompose($("#sentence").value, S.fapNames);
  S.base = d.base;
  S.overlay = d.overlay;
  update();
}

function insertAtCursor(text) {
  const box = $("#sentence");
  const start = box.selectionStart ?? box.value.length;
  const end = box.selectionEnd ?? box.value.length;
  const before = box.value.slice(0, start);
  const after = box.value.slice(end);
  const selectedAll = start === 0 && end === box.value.length;
  box.value = selectedAll || box.value.trim() === "neutral" ? text : before + text + after;
  box.focus();
  onSentenceInput();
}

// ------------------------------------------------------------------------------------------ sliders

function domainBox() {
  return S.meta.domains[$("#domain").value];
}

function buildSliders() {
  const root = $("#sliders");
  root.replaceChildren();
  const groups = new Map();
  S.meta.faps.forEach((f, i) => {
    if (!groups.has(f.group)) groups.set(f.group, []);
    groups.get(f.group).push([f, i]);
  });
  let first = true;
  for (const [group, items] of groups) {
    const det = el("details", { open: first }, el("summary", { textContent: `group ${group}: ${S.meta.groups[group] || ""}` }));
    first = false;
    for (const [f, i] of items) {
      const input = el("input", { type: "range", step: 1, title: f.description });
      input.dataset.fap = f.name;
      input.dataset.index = String(i);
      const val = el("span", { className: "val", textContent: "0" });
      const row = el("div", { className: "slider" },
        el("span", { className: "name", textContent: `${f.number} ${f.name}`, title: f.description }),
        input, val, el("span", { className: "range" }));
      row.dataset.fap = f.name;
      input.addEventListener("input", () => {
        const v = Number(input.value);
        val.textContent = String(v);
        if (v === 0) S.overlay.delete(f.name); else S.overlay.set(f.name, v);
        row.classList.toggle("set", S.overlay.has(f.name));
        $("#sentence").value = compose(S.base, S.overlay) || "neutral";
        update(S.drag); // while dragging: a draft (lightest mesh, no MSAA, JPEG), about 4x cheaper
      });
      input.addEventListener("change", () => update()); // released: full quality, the CLI's picture and bytes
      det.append(row);
    }
    root.append(det);
  }
  setSliderRanges();
}

function setSliderRanges() {
  const box = domainBox();
  for (const row of document.querySelectorAll("#sliders .slider")) {
    const input = row.querySelector("input");
    const i = Number(input.dataset.index);
    const f = S.meta.faps[i];
    input.min = String(box.lo[i]);
    input.max = String(box.hi[i]);
    row.querySelector(".range").textContent = `${f.unit}, ${$("#domain").value} range ${box.lo[i]} … ${box.hi[i]}`;
  }
  syncSliders();
}

function syncSliders() {
  if (!S.values) return;
  for (const row of document.querySelectorAll("#sliders .slider")) {
    const input = row.querySelector("input");
    const v = String(S.values[Number(input.dataset.index)]);
    if (document.activeElement !== input && input.value !== v) input.value = v;
    const val = row.querySelector(".val");
    if (val.textContent !== v) val.textContent = v; // only what changed: a drag repaints one row, not 66
    row.classList.toggle("set", S.overlay.has(input.dataset.fap));
  }
}

// -------------------------------------------------------------------------------- overlap builder

function regionOrder() {
  return S.meta.regions.map((r) => r.name);
}

function addOperand(expr = "", regions = []) {
  S.operands.push({ expr, regions: new Set(regions), priority: "" });
  S.active = S.operands.length - 1;
  renderOperands();
}

function renderOperands() {
  const root = $("#operands");
  root.replaceChildren();
  S.operands.forEach((op, k) => {
    const box = el("div", { className: "operand" + (k === S.active ? " active" : "") });
    box.dataset.index = String(k);
    const pick = el("input", { type: "radio", name: "active-operand", checked: k === S.active, className: "operand-pick" });
    pick.addEventListener("change", () => { S.active = k; renderOperands(); });
    const expr = el("input", { type: "text", className: "operand-expr", value: op.expr, placeholder: "expression" });
    expr.setAttribute("list", "library-names");
    expr.addEventListener("input", () => { op.expr = expr.value; showOverlap(); });
    const prio = el("input", { type: "number", className: "operand-priority", value: op.priority, placeholder: "auto", step: 1 });
    prio.addEventListener("input", () => { op.priority = prio.value; showOverlap(); });
    const remove = el("button", { type: "button", textContent: "×", title: "remove this operand" });
    remove.addEventListener("click", () => {
      S.operands.splice(k, 1);
      S.active = Math.max(0, Math.min(S.active, S.operands.length - 1));
      renderOperands();
    });
    const regions = el("div", { className: "regions" });
    for (const r of S.meta.regions) {
      const cb = el("input", { type: "checkbox", checked: op.regions.has(r.name) });
      cb.dataset.region = r.name;
      cb.addEventListener("change", () => {
        if (cb.checked) op.regions.add(r.name); else op.regions.delete(r.name);
        showOverlap();
      });
      regions.append(el("label", { title: r.description }, cb, r.name));
    }
    box.append(el("div", { className: "row" }, el("label", {}, pick, " on face"), expr,
      el("label", {}, "priority ", prio), remove), regions);
    root.append(box);
  });
  showOverlap();
}

function showOverlap() {
  $("#overlap-sentence").textContent = overlapSentence(S.operands, regionOrder());
}

// A click on the picture toggles the region of the nearest feature point in the active operand's mask.
function regionAt(event) {
  const img = $("#preview");
  const size = Number(img.dataset.pointsSize || 0);
  if (!size || !S.points.length) return null;
  const x = (event.offsetX / img.clientWidth) * size;
  const y = (event.offsetY / img.clientHeight) * size;
  let best = null;
  for (const p of S.points) {
    const d = (p.x - x) ** 2 + (p.y - y) ** 2;
    if (!best || d < best.d) best = { d, region: p.region };
  }
  return best && best.d <= (0.08 * size) ** 2 ? best.region : null;
}

// The feature points of the region under the cursor, as dots over the picture (what a click would pick).
function showMarks(region) {
  const marks = $("#marks");
  if (marks.dataset.region === (region || "")) return;
  marks.dataset.region = region || "";
  marks.replaceChildren();
  const img = $("#preview");
  const size = Number(img.dataset.pointsSize || 0);
  if (!region || !size) return;
  for (const p of S.points.filter((q) => q.region === region)) {
    const dot = el("div", { className: "dot" });
    dot.style.left = `${(p.x / size) * img.clientWidth}px`;
    dot.style.top = `${(p.y / size) * img.clientHeight}px`;
    marks.append(dot);
  }
}

async function loadPoints() {
  const { view, size } = viewParams();
  const body = await getJSON(`/api/regions?view=${encodeURIComponent(view)}&size=${size}`);
  S.points = body.points;
  $("#preview").dataset.pointsSize = String(body.size);
  $("#preview").dataset.pointsView = body.view;
}

// ------------------------------------------------------------------------------------------ library

async function loadLibrary() {
  const body = await getJSON("/api/library");
  const root = $("#library");
  root.replaceChildren();
  const kinds = new Map();
  for (const e of body.entries) {
    if (!kinds.has(e.kind)) kinds.set(e.kind, []);
    kinds.get(e.kind).push(e);
  }
  const names = el("datalist", { id: "library-names" });
  for (const [kind, entries] of kinds) {
    const row = el("div", {});
    for (const e of entries) {
      const b = el("button", { type: "button", className: "lib-entry", textContent: e.signature || e.name,
                               title: e.description });
      b.dataset.name = e.name;
      b.dataset.insert = e.insert;
      b.addEventListener("click", () => insertAtCursor(e.insert));
      row.append(b);
      names.append(el("option", { value: e.name }));
    }
    root.append(el("div", { className: "lib-kind", textContent: kind }), row);
  }
  root.append(names);
}

async function defineWord() {
  const status = $("#define-status");
  try {
    const r = await post("/api/define", { text: $("#define-text").value, description: $("#define-description").value });
    const body = await r.json();
    status.textContent = body.saved_to ? `defined ${body.name}, saved to ${body.saved_to}`
      : `defined ${body.name} for this session (start the studio with --library FILE to save words)`;
    status.dataset.ok = "1";
    await loadLibrary();
  } catch (e) {
    status.textContent = e.message;
    status.dataset.ok = "0";
  }
}

// ------------------------------------------------------------------------------------------- export

async function exportFile(fmt) {
  const status = $("#export-status");
  try {
    if (fmt === "sentence") {
      download(new Blob([$("#sentence").value + "\n"], { type: "text/plain" }), "facerender-sentence.txt");
      return;
    }
    status.textContent = `exporting ${fmt}…`;
    const rig = fmt === "rig";
    const r = await post(`/api/export/${rig ? "glb" : fmt}`, { ...sentenceParams(), ...viewParams(), morph_targets: rig });
    download(await r.blob(), rig ? "facerender-rig.glb" : `facerender.${fmt}`);
    status.textContent = "";
  } catch (e) {
    status.textContent = e.message;
  }
}

// ----------------------------------------------------------------------------------------- timeline

function timelineBody() {
  const mode = document.querySelector("input[name=tl-mode]:checked").value;
  const body = { mode, easing: $("#tl-easing").value, fps: Number($("#tl-fps").value),
                 domain: $("#domain").value, on_range: $("#on-range").value, ...viewParams() };
  if (mode === "envelope") {
    Object.assign(body, { sentence: $("#sentence").value, onset: Number($("#tl-onset").value),
                          hold: Number($("#tl-hold").value), offset: Number($("#tl-offset").value) });
  } else if (mode === "stream") {
    body.sentence = $("#sentence").value;
  } else {
    body.keyframes = S.keys.map((k) => ({ time: Number(k.time), sentence: k.sentence }));
  }
  return body;
}

function renderKeys() {
  const root = $("#tl-keys");
  root.replaceChildren();
  S.keys.forEach((k, i) => {
    const time = el("input", { type: "number", className: "time", value: k.time, min: 0, step: 0.1 });
    time.addEventListener("input", () => { k.time = time.value; });
    const text = el("input", { type: "text", value: k.sentence });
    text.addEventListener("input", () => { k.sentence = text.value; });
    const remove = el("button", { type: "button", textContent: "×" });
    remove.addEventListener("click", () => { S.keys.splice(i, 1); renderKeys(); });
    root.append(el("div", { className: "key" }, time, "s", text, remove));
  });
}

async function play() {
  stop();
  const status = $("#tl-status");
  try {
    const r = await post("/api/timeline/stream", timelineBody());
    const { fps, frames } = await r.json();
    S.lastFrames = frames;
    status.textContent = `${frames.length} frames at ${fps} fps`;
    const scrub = $("#tl-scrub");
    scrub.max = String(frames.length - 1);
    const t0 = performance.now();
    const tick = () => {
      const k = Math.min(frames.length - 1, Math.floor(((performance.now() - t0) / 1000) * fps));
      showFrame(frames, k, k < frames.length - 1); // drafts while it plays, the last frame at full quality
      if (k < frames.length - 1 && S.playing) S.playing.raf = requestAnimationFrame(tick);
      else S.playing = null;
    };
    S.playing = { frames, raf: requestAnimationFrame(tick) };
  } catch (e) {
    status.textContent = e.message;
  }
}

function showFrame(frames, k, draft = false) {
  $("#tl-scrub").value = String(k);
  $("#tl-frame").textContent = `frame ${k + 1}/${frames.length}`;
  const entries = [];
  frames[k].forEach((v, i) => { if (v) entries.push([S.fapNames[i], v]); });
  previewSentence(literal(entries), { on_range: "allow", frame: k, ...(draft ? { quality: "draft" } : {}) });
}

function stop() {
  if (S.playing) cancelAnimationFrame(S.playing.raf);
  S.playing = null;
}

async function exportAnimation(fmt) {
  const status = $("#tl-status");
  status.textContent = `rendering ${fmt}…`;
  try {
    const r = await post(`/api/timeline/export/${fmt}`, timelineBody());
    download(await r.blob(), `facerender-animation.${fmt}`);
    status.textContent = `exported ${fmt}`;
  } catch (e) {
    status.textContent = e.message;
  }
}

// ------------------------------------------------------------------------------------------- start

async function start() {
  S.meta = await getJSON("/api/meta");
  S.fapNames = S.meta.faps.map((f) => f.name);
  for (const d of Object.keys(S.meta.domains)) $("#domain").append(el("option", { textContent: d }));
  for (const v of S.meta.views) $("#view").append(el("option", { textContent: v }));
  for (const s of S.meta.sizes) $("#size").append(el("option", { value: s, textContent: `${s} px` }));
  $("#size").value = String(S.meta.default_size);
  for (const e of S.meta.easings) $("#tl-easing").append(el("option", { textContent: e }));
  $("#tl-easing").value = "smooth"; // the CLI's default
  $("#status").textContent = `renderer ${S.meta.backend}; library ${S.meta.library_file || "packaged only"}`;
  buildSliders();
  await loadLibrary();
  addOperand("smile", []);
  addOperand("anger", []);
  S.active = 0;
  renderOperands();
  await loadPoints();

  $("#sentence").addEventListener("input", onSentenceInput);
  $("#domain").addEventListener("change", () => { setSliderRanges(); update(); });
  $("#on-range").addEventListener("change", update);
  for (const id of ["#view", "#size"]) $(id).addEventListener("change", () => { loadPoints(); update(); });
  $("#background").addEventListener("change", () => {
    $("#bg-colour").hidden = $("#background").value !== "custom";
    update();
  });
  $("#bg-colour").addEventListener("input", update);
  $("#add-operand").addEventListener("click", () => addOperand("", []));
  $("#use-overlap").addEventListener("click", () => {
    S.base = overlapSentence(S.operands, regionOrder()) || "neutral";
    S.overlay = new Map();
    setSentence(S.base);
  });
  const img = $("#preview");
  img.addEventListener("click", (ev) => {
    const region = regionAt(ev);
    const op = S.operands[S.active];
    if (!region || !op) return;
    if (op.regions.has(region)) op.regions.delete(region); else op.regions.add(region);
    renderOperands();
  });
  img.addEventListener("mousemove", (ev) => {
    const region = regionAt(ev);
    const hover = $("#hover");
    showMarks(region);
    hover.hidden = !region;
    if (region) {
      hover.textContent = region;
      hover.style.left = `${ev.offsetX + 12}px`;
      hover.style.top = `${ev.offsetY + 12}px`;
    }
  });
  img.addEventListener("mouseleave", () => { $("#hover").hidden = true; showMarks(null); });
  $("#define-button").addEventListener("click", defineWord);
  for (const fmt of ["png", "sentence", "fap", "glb", "rig"]) $(`#export-${fmt}`).addEventListener("click", () => exportFile(fmt));
  for (const r of document.querySelectorAll("input[name=tl-mode]")) {
    r.addEventListener("change", () => {
      const mode = document.querySelector("input[name=tl-mode]:checked").value;
      $("#tl-keyframes").hidden = mode !== "keyframes";
      $("#tl-envelope").hidden = mode !== "envelope";
    });
  }
  $("#tl-add").addEventListener("click", () => {
    S.keys.push({ time: $("#tl-add-time").value, sentence: $("#sentence").value });
    S.keys.sort((a, b) => Number(a.time) - Number(b.time));
    $("#tl-add-time").value = String(Number($("#tl-add-time").value) + 0.5);
    renderKeys();
  });
  $("#tl-play").addEventListener("click", play);
  $("#tl-stop").addEventListener("click", () => { // stopped: the frame it stopped on, at full quality
    const playing = S.playing;
    stop();
    if (playing && S.lastFrames) showFrame(S.lastFrames, Number($("#tl-scrub").value));
  });
  $("#tl-scrub").addEventListener("input", () => {
    stop();
    if (S.lastFrames) showFrame(S.lastFrames, Number($("#tl-scrub").value), true);
  });
  $("#tl-scrub").addEventListener("change", () => { // released: the frame at full quality
    if (S.lastFrames) showFrame(S.lastFrames, Number($("#tl-scrub").value));
  });
  $("#tl-gif").addEventListener("click", () => exportAnimation("gif"));
  $("#tl-mp4").addEventListener("click", () => exportAnimation("mp4"));
  $("#tl-fapfile").addEventListener("click", () => exportAnimation("fap"));
  $("#tl-glb").addEventListener("click", () => exportAnimation("glb"));
  onSentenceInput();
  document.body.dataset.ready = "1";
}

start().catch((e) => {
  $("#status").textContent = `failed to start: ${e.message}`;
  console.error(e);
});
