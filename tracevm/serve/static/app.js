// tracevm workbench: the page. Plain JavaScript against the server's JSON API
// (tracevm/serve/app.py); no build step, no libraries, nothing fetched from elsewhere.
"use strict";

const $ = (id) => document.getElementById(id);
const CHANNEL = Math.random().toString(36).slice(2, 12);   // this page's job stream
const CHECK_DELAY = 150, RENDER_DELAY = 350;                // ms after the last keystroke

const S = {
  info: null, path: null, saved: "", text: "", marks: [], render: null, frame: null,
  drawPos: null, probe: null, tab: "history", timers: {}, ctl: {}, seq: {}, texels: new Map(),
  pictureData: null, renders: 0,   // renders: how many have been shown (the tests wait on it)
};

// ------------------------------------------------------------------ server calls

// One request per kind at a time: a newer one aborts the older fetch, and the server
// (same channel) kills the older job's worker.
async function call(kind, method, url, body) {
  if (S.ctl[kind]) S.ctl[kind].abort();
  const ctl = new AbortController();
  ctl.pending = true;
  S.ctl[kind] = ctl;
  const seq = (S.seq[kind] = (S.seq[kind] || 0) + 1);
  const opts = {method, signal: ctl.signal, headers: {}};
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(Object.assign({channel: CHANNEL}, body));
  }
  let resp, data;
  try {
    resp = await fetch(url, opts);
    try { data = await resp.json(); } catch (e) { data = {error: `bad answer (${resp.status})`}; }
  } catch (e) {
    if (e.name === "AbortError") return null;
    return {status: 0, data: {error: `the server does not answer (${e.message})`}};
  } finally {
    ctl.pending = false;
  }
  if (seq !== S.seq[kind]) return null;               // a newer request of this kind exists
  if (resp.status === 409) return null;               // superseded on the server
  return {status: resp.status, data};
}

function setStatus(text, cls) {
  const st = $("status");
  st.textContent = text;
  st.className = "status" + (cls ? " " + cls : "");
}

// ------------------------------------------------------------------ files and drafts

const draftKey = (p) => `tracevm.draft:${S.info ? S.info.root : ""}:${p}`;

function saveDraft() {
  if (!S.path) return;
  try {
    if (S.text === S.saved) localStorage.removeItem(draftKey(S.path));
    else localStorage.setItem(draftKey(S.path), JSON.stringify({text: S.text, base: S.saved, at: Date.now()}));
  } catch (e) {
    setStatus("this edit is too large to keep in the browser; save it", "bad");
  }
}

async function loadFiles() {
  const r = await fetch("/api/files").then((x) => x.json());
  const ul = $("file-list");
  ul.innerHTML = "";
  for (const f of r.files) {
    const li = document.createElement("li");
    const slash = f.path.lastIndexOf("/");
    li.innerHTML = (slash >= 0 ? `<span class="dir">${TraceHighlight.escapeHtml(f.path.slice(0, slash + 1))}</span>` : "")
      + TraceHighlight.escapeHtml(f.path.slice(slash + 1));
    li.dataset.path = f.path;
    li.title = f.path + (f.expectations ? " (its folder has golden expectations)" : "");
    if (f.expectations) li.classList.add("golden");
    li.onclick = () => openFile(f.path);
    ul.appendChild(li);
  }
  return r.files;
}

async function openFile(path) {
  if (S.path === path) return;
  const r = await fetch("/api/file?path=" + encodeURIComponent(path));
  const data = await r.json();
  if (!r.ok) { setStatus(data.error, "bad"); return; }
  S.path = path; S.saved = data.text; S.mtime = data.mtime; S.frame = null; S.drawPos = null; S.probe = null;
  S.render = null; S.marks = []; S.texels.clear();
  let text = data.text;
  let restored = false;
  try {
    const d = JSON.parse(localStorage.getItem(draftKey(path)) || "null");
    if (d && typeof d.text === "string" && d.text !== data.text) { text = d.text; restored = true; }
  } catch (e) { /* an unreadable draft is ignored */ }
  $("restored").hidden = !restored;
  $("filename").textContent = path;
  document.title = `${path} -- tracevm workbench`;
  for (const li of document.querySelectorAll("#file-list li")) li.classList.toggle("active", li.dataset.path === path);
  try { localStorage.setItem(`tracevm.last:${S.info.root}`, path); } catch (e) { /* full */ }
  history.replaceState(null, "", "#" + encodeURIComponent(path));
  $("code").value = text;
  $("code").scrollTop = 0;
  $("history").textContent = "click a pixel of the picture";
  clearMarker();
  onText(true);
}

async function save(force) {
  if (!S.path) return;
  setStatus("saving…", "busy");
  const text = S.text;
  const r = await call("save", "PUT", "/api/file", {path: S.path, text, base_mtime: S.mtime, force: !!force});
  if (!r) return;
  if (r.status === 412 && !force) {
    const ok = await confirmDialog(`${S.path} changed on disk since this page read it. `
      + "Overwrite it with the editor's text?", "Overwrite");
    if (ok) save(true); else setStatus("not saved: the file changed on disk", "bad");
    return;
  }
  if (r.status !== 200) { setStatus(`not saved: ${r.data.error}`, "bad"); return; }
  S.saved = text;
  S.mtime = r.data.mtime;
  saveDraft();
  updateDirty();
  setStatus(`saved ${S.path}`);
  if (S.tab === "golden") loadGolden();
}

function updateDirty() {
  const dirty = S.text !== S.saved;
  $("dirty").hidden = !dirty;
  $("save").disabled = !dirty;
  $("restored").hidden = $("restored").hidden || !dirty;
  for (const b of document.querySelectorAll(".accept")) b.disabled = dirty;
}

// ------------------------------------------------------------------ the editor

const PLAIN_OVER = 1 << 20;      // characters: larger texts are shown without highlighting
const GUTTER_MAX = 200000;       // line numbers drawn at most

function paintEditor() {
  const text = S.text;
  $("highlight").innerHTML = text.length > PLAIN_OVER ? TraceHighlight.escapeHtml(text)
    : TraceHighlight.render(text, S.marks);
  const n = Math.min(GUTTER_MAX, text.split("\n").length);
  const errs = new Map();
  for (const m of S.marks) if (!errs.has(m.line) || m.severity === "error") errs.set(m.line, m.severity);
  const g = [];
  for (let i = 1; i <= n; i++) {
    const sev = errs.get(i);
    g.push(sev ? `<div class="${sev === "error" ? "err" : "warn"}">${i}</div>` : `<div>${i}</div>`);
  }
  $("gutter").innerHTML = g.join("");
  syncScroll();
}

function syncScroll() {
  const ta = $("code");
  $("highlight").scrollTop = ta.scrollTop;
  $("highlight").scrollLeft = ta.scrollLeft;
  $("gutter").scrollTop = ta.scrollTop;
}

function onText(initial) {
  S.text = $("code").value;
  if (!initial) saveDraft();
  updateDirty();
  paintEditor();
  clearTimeout(S.timers.check);
  clearTimeout(S.timers.render);
  if (S.text.length > S.info.max_body) {
    // not sent: the server would answer 413 anyway
    showDiagnostics([{severity: "error", line: 0, col: 0, message:
      `the text is ${S.text.length.toLocaleString()} characters, over the server's request limit of ${S.info.max_body.toLocaleString()} bytes: not checked or rendered`}]);
    setStatus("too large to render", "bad");
    return;
  }
  S.timers.check = setTimeout(runCheck, initial ? 0 : CHECK_DELAY);
  S.timers.render = setTimeout(runRender, initial ? 0 : RENDER_DELAY);
}

function marksFrom(diags) {
  return diags.filter((d) => d.line > 0 && d.file === S.path).map((d) => ({
    line: d.line, col: d.col, endLine: d.end_line, endCol: d.end_col, severity: d.severity, message: d.message}));
}

function showDiagnostics(diags) {
  const box = $("diagnostics");
  box.innerHTML = "";
  if (!diags.length) { box.innerHTML = '<div class="muted">no diagnostics</div>'; return; }
  for (const d of diags) {
    const div = document.createElement("div");
    div.className = "d " + d.severity;
    const where = d.line ? `${d.file || S.path}:${d.line}:${d.col}: ` : "";
    div.innerHTML = `${TraceHighlight.escapeHtml(where)}<span class="sev">${d.severity}</span>: ${TraceHighlight.escapeHtml(d.message)}`;
    if (d.line && d.file === S.path) {
      div.dataset.line = String(d.line);
      div.onclick = () => goTo(d.line, d.col);
    }
    box.appendChild(div);
  }
  markCaretLine();
}

// The diagnostics of the caret's line are picked out in the list (the marks themselves sit
// under the textarea, where no tooltip can reach them).
function markCaretLine() {
  const ta = $("code");
  const line = S.text.slice(0, ta.selectionStart).split("\n").length;
  for (const div of document.querySelectorAll("#diagnostics .d")) {
    div.classList.toggle("here", Number(div.dataset.line) === line);
  }
}

function goTo(line, col) {
  const ta = $("code");
  const lines = S.text.split("\n");
  let pos = 0;
  for (let i = 0; i < line - 1 && i < lines.length; i++) pos += lines[i].length + 1;
  pos += Math.max(0, col - 1);
  ta.focus();
  ta.setSelectionRange(pos, pos);
  const lh = parseFloat(getComputedStyle(ta).lineHeight) || 18;
  ta.scrollTop = Math.max(0, (line - 5) * lh);
  syncScroll();
}

async function runCheck() {
  const r = await call("check", "POST", "/api/check", {path: S.path, text: S.text});
  if (!r) return;
  if (r.status !== 200) { showDiagnostics([{severity: "error", line: 0, message: r.data.error}]); return; }
  const diags = r.data.diagnostics.concat(r.data.warnings || []);
  S.checkDiags = diags;
  S.marks = marksFrom(diags);
  paintEditor();
  if (!S.lastRenderFailed) showDiagnostics(diags.concat(S.runWarnings || []));
}

// ------------------------------------------------------------------ rendering

async function runRender() {
  setStatus("rendering…", "busy");
  const t0 = performance.now();
  const sent = S.text;
  const r = await call("render", "POST", "/api/render", {path: S.path, text: sent, frame: S.frame});
  if (!r) return;
  const ms = Math.round(performance.now() - t0);
  const res = r.data;
  if (r.status !== 200) {
    S.lastRenderFailed = true;
    setStale(true);
    showDiagnostics([{severity: "error", line: 0, message: res.error || `error ${r.status}`}]);
    setStatus(res.error || `error ${r.status}`, "bad");
    return;
  }
  const diags = (res.diagnostics || []).concat(res.warnings || []);
  if (!res.ok) {
    S.lastRenderFailed = true;
    S.marks = marksFrom(diags);
    paintEditor();
    showDiagnostics(diags.length ? diags : [{severity: "error", line: 0, message: res.message || "the trace did not run"}]);
    setStale(true);
    setStatus(`not rendered: ${diags.filter((d) => d.severity === "error").length || 1} error(s)`, "bad");
    return;
  }
  S.lastRenderFailed = false;
  S.runWarnings = res.warnings || [];
  S.marks = marksFrom(diags);
  paintEditor();
  showDiagnostics(diags);
  const prev = S.render;
  res.sourceText = sent;
  S.render = res;
  S.texels.clear();
  setStale(false);
  const atEnd = S.drawPos === null || !prev || S.drawPos >= prev.draws.length;
  S.drawPos = atEnd ? res.draws.length : Math.min(S.drawPos, res.draws.length);
  fillFrameControls();
  showDraw();
  S.renders++;
  setStatus(`rendered in ${ms} ms · ${res.frames} frame(s) · ${res.draw_count} draw(s) · ${res.calls} calls · ${res.renderer}`);
  if (S.probe) runProbe(S.probe.x, S.probe.y);
  if (S.tab === "golden") loadGolden();
  if (S.tab === "mesa") loadMesa();
}

function setStale(stale) {
  $("picture-box").classList.toggle("stale", stale && !!S.render);
  $("stale").hidden = !(stale && S.render);
}

function fillFrameControls() {
  const res = S.render;
  const sel = $("frame");
  sel.innerHTML = "";
  const n = Math.max(res.frames, 1);
  for (let i = 0; i < n; i++) {
    const o = document.createElement("option");
    o.value = String(i);
    o.textContent = res.frames ? String(i) : "end";
    sel.appendChild(o);
  }
  sel.value = String(res.frame === null ? 0 : res.frame);
  $("frame-count").textContent = res.frames ? `of ${res.frames}` : "(never presented)";
  const sc = $("scrub");
  sc.max = String(res.draws.length);
  sc.value = String(S.drawPos);
  sc.disabled = res.draws.length === 0;
}

function selectedDraw() {
  const res = S.render;
  if (!res || !res.draws.length) return null;
  return res.draws[Math.min(S.drawPos, res.draws.length - 1)];
}

function showDraw() {
  const res = S.render;
  if (!res) return;
  const n = res.draws.length;
  let img = "frame", label;
  if (S.drawPos >= n) {
    label = n ? `whole frame · ${n} draw${n > 1 ? "s" : ""}` : "no draws";
  } else {
    const d = res.draws[S.drawPos];
    label = `after draw ${S.drawPos + 1}/${n}: call ${d.call} ${d.name} (line ${d.line})`;
    if (d.has_image) img = `draw${S.drawPos}`;
  }
  $("draw-label").textContent = label;
  loadPicture(`/api/result/${res.result}/image/${img}.png`);
  const d = selectedDraw();
  $("state").textContent = d ? d.state : "(no draw in this frame)";
  $("equations").textContent = d ? d.explain.join("\n") : "(no draw in this frame)";
  $("dataflow").innerHTML = "";
  if (d) {
    const im = document.createElement("img");
    im.alt = "data-flow picture of the combiner";
    im.src = "data:image/svg+xml;charset=utf-8," + encodeURIComponent(d.svg);
    $("dataflow").appendChild(im);
  }
  showTextures(d);
}

function loadPicture(url) {
  const im = new Image();
  im.onload = () => {
    const cv = $("picture"), mk = $("marker");
    cv.width = mk.width = im.naturalWidth;
    cv.height = mk.height = im.naturalHeight;
    const tmp = document.createElement("canvas");
    tmp.width = im.naturalWidth; tmp.height = im.naturalHeight;
    const tctx = tmp.getContext("2d");
    tctx.drawImage(im, 0, 0);
    S.pictureData = tctx.getImageData(0, 0, tmp.width, tmp.height);   // the true RGBA
    cv.dataset.src = url;
    paintPicture();
    fitPicture();
    drawMarker();
  };
  im.src = url;
}

// The framebuffer's alpha is data, not coverage: shown opaque unless "alpha" is ticked.
function paintPicture() {
  if (!S.pictureData) return;
  const src = S.pictureData;
  const show = new ImageData(new Uint8ClampedArray(src.data), src.width, src.height);
  if (!$("show-alpha").checked) for (let i = 3; i < show.data.length; i += 4) show.data[i] = 255;
  $("picture").getContext("2d").putImageData(show, 0, 0);
}

// Whole-pixel enlargement of small targets, shrinking of large ones, within the box.
function fitPicture() {
  const cv = $("picture"), mk = $("marker");
  const box = $("picture-wrap").getBoundingClientRect();
  const s = Math.min((box.width - 24) / cv.width, (box.height - 24) / cv.height);
  const scale = s >= 1 ? Math.min(4, Math.floor(s)) : s;
  for (const c of [cv, mk]) {
    c.style.width = `${Math.round(cv.width * scale)}px`;
    c.style.height = `${Math.round(cv.height * scale)}px`;
  }
}

function pixelAt(ev) {
  const cv = $("picture");
  const r = cv.getBoundingClientRect();
  const x = Math.floor((ev.clientX - r.left) / r.width * cv.width);
  const y = Math.floor((ev.clientY - r.top) / r.height * cv.height);
  if (x < 0 || y < 0 || x >= cv.width || y >= cv.height) return null;
  return {x, y};
}

function onPictureMove(ev) {
  const p = pixelAt(ev);
  if (!p || !S.pictureData) return;
  const i = (p.y * S.pictureData.width + p.x) * 4;
  const v = S.pictureData.data;
  $("pixel-readout").textContent = `(${p.x}, ${p.y}) = (${v[i]}, ${v[i + 1]}, ${v[i + 2]}, ${v[i + 3]})`
    + `  ·  (${[v[i], v[i + 1], v[i + 2], v[i + 3]].map((c) => (c / 255).toFixed(4)).join(", ")})`;
}

function onPictureClick(ev) {
  const p = pixelAt(ev);
  if (!p) return;
  S.probe = p;
  drawMarker();
  selectTab("history");
  runProbe(p.x, p.y);
}

function clearMarker() {
  const mk = $("marker");
  mk.getContext("2d").clearRect(0, 0, mk.width, mk.height);
}

function drawMarker() {
  clearMarker();
  if (!S.probe) return;
  const ctx = $("marker").getContext("2d");
  const {x, y} = S.probe;
  ctx.fillStyle = "rgba(255, 60, 200, 0.9)";
  ctx.fillRect(x - 6, y, 4, 1); ctx.fillRect(x + 3, y, 4, 1);
  ctx.fillRect(x, y - 6, 1, 4); ctx.fillRect(x, y + 3, 1, 4);
}

async function runProbe(x, y) {
  $("history").textContent = `probing pixel (${x}, ${y})…`;
  const frame = S.render && S.render.frames ? S.render.frame : null;
  const r = await call("probe", "POST", "/api/probe", {path: S.path, text: S.text, frame, x, y});
  if (!r) return;
  if (r.status !== 200) { $("history").textContent = r.data.error; return; }
  const res = r.data;
  if (!res.ok) {
    $("history").textContent = res.message || (res.diagnostics || []).map((d) => d.text).join("\n") || "the trace did not run";
    return;
  }
  $("history").textContent = res.text;
}

// ------------------------------------------------------------------ textures

function showTextures(d) {
  const box = $("textures");
  box.innerHTML = "";
  const res = S.render;
  if (!d || !d.textures.length) { box.innerHTML = '<div class="muted">no texture is read at this draw</div>'; return; }
  for (const u of d.textures) {
    const t = res.textures[u.texture];
    const div = document.createElement("div");
    div.className = "tex";
    const esc = TraceHighlight.escapeHtml;
    div.innerHTML = `<h4>unit ${u.unit}: ${esc(t.name)} · ${esc(t.describe)} · ${esc(u.filter)} · ${esc(u.address)}</h4>`;
    const depth0 = t.levels[0].depth;
    let slice = 0;
    if (depth0 > 1) {   // a 3D texture: one slice at a time
      const lab = document.createElement("label");
      lab.className = "muted";
      lab.innerHTML = `slice r <input type="number" min="0" max="${depth0 - 1}" value="0" class="slice"> of ${depth0}`;
      div.appendChild(lab);
      lab.querySelector("input").oninput = (ev) => {
        slice = Math.max(0, Math.min(depth0 - 1, parseInt(ev.target.value, 10) || 0));
        paint();
      };
    }
    const levels = document.createElement("div");
    levels.className = "levels";
    const w0 = t.levels[0].width;
    const scale = Math.max(1, Math.min(4, Math.floor(192 / w0))) * Math.min(1, 192 / w0);
    const readout = document.createElement("div");
    readout.className = "texel";
    readout.textContent = "hover a level for its texel values";
    const imgs = [];
    for (const lv of t.levels) {
      const fig = document.createElement("div");
      fig.className = "level";
      const im = document.createElement("img");
      im.style.width = `${Math.max(4, lv.width * scale)}px`;
      im.style.height = `${Math.max(4, lv.height * scale)}px`;
      const z = () => Math.floor(slice * lv.depth / depth0);
      im.onmousemove = (ev) => texelHover(ev, im, res.result, u.texture, lv, z(), t, readout);
      imgs.push([im, lv, z]);
      fig.appendChild(im);
      fig.appendChild(document.createTextNode(`level ${lv.level}: ${lv.width}x${lv.height}${lv.depth > 1 ? "x" + lv.depth : ""}`));
      levels.appendChild(fig);
    }
    const paint = () => {
      for (const [im, lv, z] of imgs) im.src = `/api/result/${res.result}/texture/${u.texture}/${lv.level}.png?slice=${z()}`;
    };
    paint();
    div.appendChild(levels);
    div.appendChild(readout);
    box.appendChild(div);
  }
}

async function texels(rid, tid, level, z) {
  const key = `${rid}/${tid}/${level}/${z}`;
  if (!S.texels.has(key)) {
    S.texels.set(key, fetch(`/api/result/${rid}/texels/${tid}/${level}?slice=${z}`).then((r) => r.ok ? r.arrayBuffer() : null)
      .then((b) => b && new Float32Array(b)));
  }
  return S.texels.get(key);
}

async function texelHover(ev, im, rid, tid, lv, z, t, readout) {
  const r = im.getBoundingClientRect();
  const s = Math.min(lv.width - 1, Math.floor((ev.clientX - r.left) / r.width * lv.width));
  const tt = Math.min(lv.height - 1, Math.floor((ev.clientY - r.top) / r.height * lv.height));
  const data = await texels(rid, tid, lv.level, z);
  if (!data) return;
  const i = (tt * lv.width + s) * 4;
  const v = [data[i], data[i + 1], data[i + 2], data[i + 3]];
  const ints = t.signed ? "" : ` = (${v.map((c) => Math.round(Math.min(Math.max(c, 0), 1) * 255)).join(", ")})`;
  const where = lv.depth > 1 ? `(${s}, ${tt}, ${z})` : `(${s}, ${tt})`;
  readout.textContent = `level ${lv.level} texel ${where} = (${v.map((c) => c.toFixed(4)).join(", ")})${ints}`;
}

// ------------------------------------------------------------------ golden expectations

async function loadGolden() {
  const box = $("golden");
  if (!S.path) return;
  box.innerHTML = '<div class="muted">checking the expectations…</div>';
  const r = await call("golden", "POST", "/api/expectations", {path: S.path, text: S.text});
  if (!r) return;
  if (r.status !== 200) { box.textContent = r.data.error; return; }
  const res = r.data;
  box.innerHTML = "";
  if (!res.ok || !res.entries.length) {
    box.innerHTML = `<div class="muted">${TraceHighlight.escapeHtml(res.message || (res.diagnostics || []).map((d) => d.text).join("\n") || "no expectations")}</div>`;
    return;
  }
  res.entries.forEach((e, i) => box.appendChild(goldenEntry(res, e, i)));
  updateDirty();
}

function goldenEntry(res, e, i) {
  const div = document.createElement("div");
  div.className = "entry";
  div.dataset.key = e.key;
  const esc = TraceHighlight.escapeHtml;
  div.innerHTML = `<div class="head"><span class="badge ${e.status}">${e.status}</span>`
    + `<b class="mono">${esc(e.key)}</b><span class="muted">${esc(e.mode)}${e.limit !== null ? " " + e.limit : ""}</span>`
    + `<span class="mono muted">${esc(e.golden)}</span></div><div class="mono msg">${esc(e.message || "")}</div>`;
  const img = (k) => `/api/result/${res.result}/image/${k}${i}.png`;
  if (e.images && e.images.includes("expected")) {
    const wrap = document.createElement("div");
    wrap.innerHTML = `<div class="swipe"><img class="base" src="${img("expected")}" alt="expected"><img class="top" src="${img("obtained")}" alt="obtained"><div class="divider"></div></div>`
      + `<div class="swipe-labels"><span>◀ expected</span><span>obtained ▶</span></div>`
      + `<input type="range" class="swipe-slider" min="0" max="100" value="50" aria-label="expected / obtained">`
      + `<div class="muted">difference</div><img class="diff" src="${img("diff")}" alt="difference">`;
    const top = wrap.querySelector("img.top");
    const slider = wrap.querySelector(".swipe-slider");
    const divider = wrap.querySelector(".divider");
    const apply = () => {
      top.style.clipPath = `inset(0 0 0 ${slider.value}%)`;
      divider.style.left = `${slider.value}%`;
    };
    slider.oninput = apply;
    apply();
    for (const im of wrap.querySelectorAll("img")) im.style.width = "240px";
    slider.style.width = "240px";
    div.appendChild(wrap);
  } else if (e.images && e.images.includes("obtained")) {
    const wrap = document.createElement("div");
    wrap.innerHTML = `<div class="muted">obtained (no golden image yet)</div><img src="${img("obtained")}" style="width:240px;image-rendering:pixelated">`;
    div.appendChild(wrap);
  }
  if (e.status !== "skip") {
    const b = document.createElement("button");
    b.className = "accept primary";
    b.textContent = "Accept as golden";
    b.title = "record the saved trace's render as this entry's golden image (tracevm test --update)";
    b.onclick = () => acceptGolden(e.key, e.mode, e.golden);
    const p = document.createElement("div");
    p.style.marginTop = "6px";
    p.appendChild(b);
    div.appendChild(p);
  }
  return div;
}

function confirmDialog(text, okLabel) {
  return new Promise((resolve) => {
    const dlg = $("confirm");
    $("confirm-text").textContent = text;
    $("confirm-ok").textContent = okLabel || "Accept as golden";
    dlg.onclose = () => resolve(dlg.returnValue === "ok");
    dlg.returnValue = "cancel";
    dlg.showModal();
  });
}

async function acceptGolden(key, mode, golden) {
  if (S.text !== S.saved) { setStatus("save first: the golden is rendered from the saved file", "bad"); return; }
  const ok = await confirmDialog(`Record the current render of ${S.path} as the golden image of ${key}? `
    + `This rewrites ${golden}` + (mode === "exact" ? " and the entry's sha256 in expectations.toml." : "."));
  if (!ok) return;
  setStatus("recording the golden…", "busy");
  const r = await call("accept", "POST", "/api/accept", {path: S.path, key, confirm: true});
  if (!r) return;
  if (r.status !== 200) { setStatus(`not accepted: ${r.data.message || r.data.error}`, "bad"); return; }
  setStatus(r.data.changed ? `recorded ${r.data.golden}` : `${r.data.golden} was already this image`);
  loadGolden();
}

// ------------------------------------------------------------------ Mesa

async function loadMesa() {
  const box = $("mesa");
  if (!S.info.gl) {
    box.innerHTML = `<div class="muted">the gl backend is not available here: ${TraceHighlight.escapeHtml(S.info.gl_why || "")}</div>`;
    return;
  }
  box.innerHTML = '<div class="muted">rendering with Mesa…</div>';
  const frame = S.render && S.render.frames ? S.render.frame : null;
  const r = await call("mesa", "POST", "/api/compare", {path: S.path, text: S.text, frame});
  if (!r) return;
  if (r.status !== 200) { box.textContent = r.data.error; return; }
  const res = r.data;
  if (!res.ok) {
    box.innerHTML = `<pre class="mono">${TraceHighlight.escapeHtml(res.message || (res.diagnostics || []).map((d) => d.text).join("\n"))}</pre>`;
    return;
  }
  const img = (k) => `/api/result/${res.result}/image/${k}.png`;
  box.innerHTML = `<div class="compare-row">`
    + `<figure><img src="${img("numpy")}" alt="numpy"><figcaption>numpy (reference)</figcaption></figure>`
    + `<figure><img src="${img("gl")}" alt="gl"><figcaption>gl: ${TraceHighlight.escapeHtml(res.renderer)}</figcaption></figure>`
    + `<figure><img src="${img("diff")}" alt="difference"><figcaption>difference: blue within the tolerance, red over it, yellow on lines and points</figcaption></figure>`
    + `</div><pre class="mono">${TraceHighlight.escapeHtml(res.report)}</pre>`;
}

// ------------------------------------------------------------------ tabs and start-up

function selectTab(name) {
  S.tab = name;
  for (const b of document.querySelectorAll("#tabs button")) b.classList.toggle("active", b.dataset.tab === name);
  for (const p of document.querySelectorAll(".panel")) p.classList.toggle("active", p.dataset.panel === name);
  if (name === "golden") loadGolden();
  if (name === "mesa") loadMesa();
}

async function start() {
  S.info = await fetch("/api/info").then((r) => r.json());
  $("folder").textContent = S.info.name + "/";
  const files = await loadFiles();
  const ta = $("code");
  ta.addEventListener("input", () => onText(false));
  ta.addEventListener("scroll", syncScroll);
  for (const ev of ["keyup", "click"]) ta.addEventListener(ev, markCaretLine);
  ta.addEventListener("keydown", (ev) => {
    if (ev.key === "Tab" && !ev.ctrlKey && !ev.metaKey) {
      ev.preventDefault();
      document.execCommand("insertText", false, "    ");
    }
  });
  document.addEventListener("keydown", (ev) => {
    if ((ev.ctrlKey || ev.metaKey) && ev.key === "s") { ev.preventDefault(); save(false); }
  });
  $("save").onclick = () => save(false);
  $("discard").onclick = () => { $("code").value = S.saved; $("restored").hidden = true; onText(false); };
  $("frame").onchange = () => { S.frame = parseInt($("frame").value, 10); S.drawPos = null; runRender(); };
  $("scrub").oninput = () => { S.drawPos = parseInt($("scrub").value, 10); showDraw(); };
  $("picture").addEventListener("mousemove", onPictureMove);
  $("show-alpha").onchange = paintPicture;
  window.addEventListener("resize", fitPicture);
  $("picture").addEventListener("click", onPictureClick);
  for (const b of document.querySelectorAll("#tabs button")) b.onclick = () => selectTab(b.dataset.tab);
  window.addEventListener("beforeunload", saveDraft);
  const wanted = decodeURIComponent(location.hash.slice(1)) || localStorage.getItem(`tracevm.last:${S.info.root}`);
  const first = files.find((f) => f.path === wanted) || files[0];
  if (first) openFile(first.path);
  else setStatus("no .trace files in this folder");
}

start();
