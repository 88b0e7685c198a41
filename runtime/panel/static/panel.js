// robolang panel: one page, fed by the panel server's WebSocket (/ws).
// Numbers are written on every update (the newest sample); plots are redrawn at most
// DRAW_MS apart from the points the server already decimated.
"use strict";

const DRAW_MS = 200;
const JOINTS = ["base", "shoulder", "elbow", "pitch", "roll"];
const EXPECTED = "#d62728", ACTUAL = "#1f77b4";  // the paper's Figures 4 and 5: red expected, blue actual
const $ = (id) => document.getElementById(id);
const stats = { shown: [], lines: [], updates: 0, draws: 0, drawMs: 0, figureMs: {} };  // read by the tests and the benchmark
window.panelStats = stats;

let live = { run: null, points: [], lines: [], path: null, drawn: 0, dirty: true };
let viewing = null;           // a run's id whose figures from the log are shown, or null
let lastLive = null, lastLine = null, myConn = null, lastState = null;
let lastStatus = null, access = { control: true, watch: true, text: "" };

// -- numbers -------------------------------------------------------------------------------

function fmt(v, digits) { return (v === null || v === undefined) ? "–" : Number(v).toFixed(digits); }

function buildJointRows() {
  $("joints").innerHTML = JOINTS.map((name, i) =>
    `<tr><td>q${i + 1} ${name} °</td><td id="qref${i + 1}">–</td><td id="q${i + 1}">–</td></tr>`).join("");
}

function showLive(s) {
  if (!s) return;
  lastLive = s;
  for (let i = 0; i < 5; i++) {
    $("q" + (i + 1)).textContent = fmt(s.q_deg[i], 3);
    $("qref" + (i + 1)).textContent = fmt(s.q_ref_deg[i], 3);
  }
  $("x").textContent = fmt(s.tip_mm[0], 2);
  $("y").textContent = fmt(s.tip_mm[1], 2);
  $("z").textContent = fmt(s.tip_mm[2], 2);
  $("pitch").textContent = fmt(s.pitch_deg, 2);
  $("roll").textContent = fmt(s.roll_deg, 2);
  $("gripper").textContent = fmt(s.gripper_mm, 1);
  $("tip-error").textContent = fmt(s.tip_error_mm, 3);
  $("seq").textContent = s.seq;
  const onRun = live.run && s.run === live.run.id;
  const ended = live.run && live.run.summary && live.run.summary.duration_s !== undefined;
  // the run's last sample says `running`; once its end is known the controller is idle
  setState(onRun && ended && s.state === "running" ? "idle" : s.state);
  if (onRun && !ended) {
    const planned = live.run.planned_s || 0;
    const frac = planned > 0 ? Math.min(1, s.tau / planned) : 0;
    $("progress-bar").style.width = (100 * frac).toFixed(1) + "%";
    $("progress").textContent = `${(100 * frac).toFixed(1)} %  (τ ${s.tau.toFixed(2)} s of ${planned.toFixed(2)} s)`;
    $("cycle").textContent = s.tau.toFixed(2) + " s";
    highlight(s.line);
  }
  stats.shown.push([s.seq, Date.now()]);
  if (stats.shown.length > 20000) stats.shown.splice(0, 10000);
}

function setState(state) {
  if (state === lastState) return;
  lastState = state;
  const el = $("state");
  el.textContent = state;
  el.className = "state " + state;
}

// -- program source ------------------------------------------------------------------------

function escapeHtml(text) {
  return text.replace(/[&<>]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;" }[c]));
}

function showSource(run) {
  $("program-file").textContent = run.filename || "";
  if (!run.source) {
    $("source").innerHTML = `<span class="muted">${run.kind === "home" ? "home move" : "loading source…"}</span>`;
    return;
  }
  $("source").innerHTML = run.source.split("\n").map((text, i) =>
    `<span class="src-line" data-line="${i + 1}"><span class="no">${i + 1}</span>${escapeHtml(text)}</span>`).join("");
  lastLine = null;
  for (const line of live.lines || []) {
    const el = document.querySelector(`.src-line[data-line="${line}"]`);
    if (el) el.classList.add("done");
  }
}

function highlight(line) {
  if (line === lastLine) return;
  const old = document.querySelector(".src-line.current");
  if (old) old.classList.remove("current");
  const el = document.querySelector(`.src-line[data-line="${line}"]`);
  if (el) {
    el.classList.add("current");
    const box = $("source");
    if (el.offsetTop < box.scrollTop || el.offsetTop > box.scrollTop + box.clientHeight - 20)
      box.scrollTop = el.offsetTop - box.clientHeight / 3;
  }
  $("line").textContent = line === null || line === undefined ? "–" : line;
  lastLine = line;
}

function markRun(lines) {  // every line the run entered since the last update, even brief ones
  for (const line of lines) {
    stats.lines.push(line);
    const el = document.querySelector(`.src-line[data-line="${line}"]`);
    if (el) el.classList.add("done");
  }
}

// -- run meta ------------------------------------------------------------------------------

function showRun(run) {
  const previous = live.run;
  live.run = run;
  if (!previous || previous.id !== run.id || previous.source !== run.source) showSource(run);
  if (!previous || previous.id !== run.id) loadRuns();
  if (run.planned_path !== live.path) { live.path = run.planned_path; live.dirty = true; }
  if (!previous || previous.planned_s !== run.planned_s) live.dirty = true;
  $("run-title").textContent = `${run.id} (${run.kind}) · ${run.status}`;
  $("policy").textContent = run.policy || $("policy").textContent;
  const s = run.summary || {};
  if (s.duration_s !== undefined && s.duration_s !== null) {
    $("cycle").textContent = `${Number(s.duration_s).toFixed(2)} s (${run.status})`;
    if (run.status === "completed") {
      $("progress-bar").style.width = "100%";
      $("progress").textContent = `100 %  (${Number(s.duration_s).toFixed(2)} s, max tip error ${fmt(s.max_tip_error_mm, 3)} mm)`;
    }
    loadRuns();
    setTimeout(loadRuns, 700);  // the log's row is written just after the event
  }
}

// -- link ----------------------------------------------------------------------------------

function showLink(link, status) {
  const badge = $("link"), banner = $("banner");
  myConn = link.conn;
  if (link.up) {
    badge.textContent = `controller ${link.address} · conn ${link.conn}`;
    badge.className = "badge up";
    banner.hidden = true;
    const stale = $("notice");  // a command refused while the link was down: old news now
    if (stale.classList.contains("bad") && stale.textContent.includes("unreachable")) notice("", true);
  } else {
    badge.textContent = `controller ${link.address} UNREACHABLE`;
    badge.className = "badge down";
    const since = new Date(link.since * 1000).toLocaleTimeString();
    banner.textContent = `Controller unreachable at ${link.address} since ${since} — retrying. ` +
      `Programs on the controller go on. (${link.error})`;
    banner.hidden = false;
  }
  if (link.access) access = link.access;
  const el = $("access");
  el.hidden = !link.access;
  el.textContent = access.control ? "control" : access.text.split(" (")[0];
  el.title = access.text;
  el.className = "badge " + (access.control ? "control" : "readonly");
  const h = link.hello;
  if (h) {
    $("controller-info").textContent =
      `${h.robot || ""} · arm ${h.arm} · time ×${h.time_scale} · policy ${h.policy}`;
    if (!live.run || !live.run.policy) $("policy").textContent = h.policy;
  }
  if (status && status.policy) $("policy").textContent = (live.run && live.run.policy) || status.policy;
}

// -- 3D view -------------------------------------------------------------------------------

function arm3d() {
  // always the same four traces (empty when there is nothing to show): a changed trace list
  // makes Plotly rebuild the WebGL scene, which costs seconds in software rendering
  const s = lastLive;
  const xyz = (pts) => ({ x: pts.map((p) => p[0]), y: pts.map((p) => p[1]), z: pts.map((p) => p[2]) });
  const travelled = live.points.map((p) => [p[11], p[12], p[13]]);
  return [
    { type: "scatter3d", mode: "lines", name: "planned path", ...xyz(live.path || []),
      line: { color: EXPECTED, width: 3, dash: "dash" } },
    { type: "scatter3d", mode: "lines", name: "travelled", ...xyz(travelled), line: { color: ACTUAL, width: 5 } },
    { type: "scatter3d", mode: "lines+markers", name: "arm", ...xyz(s ? s.frames_mm : []),
      line: { color: "#374151", width: 12 }, marker: { size: 4, color: "#111827" } },
    { type: "scatter3d", mode: "lines", name: "gripper", ...xyz(s ? s.fingers_mm : []),
      line: { color: "#f59e0b", width: 8 } },
  ];
}

function layout3d() {
  const r = 620;
  return { margin: { l: 0, r: 0, t: 0, b: 0 }, showlegend: true, uirevision: "keep",
    legend: { x: 0, y: 1, font: { size: 11 } },
    scene: { aspectmode: "manual", aspectratio: { x: 1, y: 1, z: 0.7 },
      xaxis: { range: [-r, r], title: "x mm" }, yaxis: { range: [-r, r], title: "y mm" },
      zaxis: { range: [-100, 880], title: "z mm" },
      camera: { eye: { x: 0.95, y: -1.15, z: 0.55 }, center: { x: 0, y: 0, z: -0.1 } } } };
}

// -- figures (Fig. 4 joints, Fig. 5 tool x y z, tracking error) ----------------------------

function jointTraces(points) {
  const t = points.map((p) => p[0]), traces = [];
  for (let j = 0; j < 5; j++) {
    const axis = j === 0 ? "" : String(j + 1);
    traces.push({ x: t, y: points.map((p) => p[1 + j] * 180 / Math.PI), name: "expected", legendgroup: "e",
      showlegend: j === 0, line: { color: EXPECTED, width: 1.5 }, xaxis: "x" + axis, yaxis: "y" + axis });
    traces.push({ x: t, y: points.map((p) => p[6 + j] * 180 / Math.PI), name: "actual", legendgroup: "a",
      showlegend: j === 0, line: { color: ACTUAL, width: 1.5, dash: "dot" }, xaxis: "x" + axis, yaxis: "y" + axis });
  }
  return traces;
}

function cartTraces(points) {
  const t = points.map((p) => p[0]), traces = [];
  ["x", "y", "z"].forEach((name, k) => {
    const axis = k === 0 ? "" : String(k + 1);
    traces.push({ x: t, y: points.map((p) => p[14 + k]), name: "expected", legendgroup: "e", showlegend: k === 0,
      line: { color: EXPECTED, width: 1.5 }, xaxis: "x" + axis, yaxis: "y" + axis });
    traces.push({ x: t, y: points.map((p) => p[11 + k]), name: "actual", legendgroup: "a", showlegend: k === 0,
      line: { color: ACTUAL, width: 1.5, dash: "dot" }, xaxis: "x" + axis, yaxis: "y" + axis });
  });
  return traces;
}

function errorTraces(points) {
  return [{ x: points.map((p) => p[0]), y: points.map((p) => p[17]), name: "tip error",
    line: { color: "#7c3aed", width: 1.5 }, fill: "tozeroy" }];
}

function gridLayout(rows, titles, ytitle, title, xmax) {
  const layout = { margin: { l: 52, r: 8, t: 26, b: 30 }, showlegend: true, uirevision: "keep",
    title: { text: title, font: { size: 13 }, x: 0.01 },
    legend: { orientation: "h", x: 1, xanchor: "right", y: 1.06, font: { size: 11 } },
    grid: { rows: rows, columns: 1, pattern: "independent", roworder: "top to bottom" }, annotations: [] };
  titles.forEach((name, i) => {
    const axis = i === 0 ? "" : String(i + 1);
    layout["yaxis" + axis] = { title: { text: name + " " + ytitle, font: { size: 11 } }, automargin: true };
    layout["xaxis" + axis] = { showticklabels: i === rows - 1, matches: rows > 1 && i > 0 ? "x" : undefined };
    if (xmax) layout["xaxis" + axis].range = [0, xmax];
  });
  layout["xaxis" + (rows === 1 ? "" : rows)].title = { text: "program time τ (s)", font: { size: 11 } };
  return layout;
}

const CONFIG = { displayModeBar: false, responsive: true };

function drawFigure2d(name, points, xmax) {
  if (name === "fig-joints")
    Plotly.react(name, jointTraces(points),
      gridLayout(5, JOINTS.map((n, i) => `q${i + 1}`), "°", "Joints: expected vs actual (paper Fig. 4)", xmax), CONFIG);
  else if (name === "fig-cart")
    Plotly.react(name, cartTraces(points),
      gridLayout(3, ["x", "y", "z"], "mm", "Tool tip: expected vs actual (paper Fig. 5)", xmax), CONFIG);
  else
    Plotly.react(name, errorTraces(points),
      gridLayout(1, ["error"], "mm", "Tracking error at the tool tip", xmax), CONFIG);
}

function drawFigures(points, xmax) {
  for (const name of FIGURES.slice(1)) drawFigure2d(name, points, xmax);
}

function extendFigure(name, points) {
  if (!points.length) return;
  const t = points.map((p) => p[0]);
  const xs = [], ys = [], idx = [];
  if (name === "fig-joints") {
    for (let j = 0; j < 5; j++) {
      xs.push(t, t);
      ys.push(points.map((p) => p[1 + j] * 180 / Math.PI), points.map((p) => p[6 + j] * 180 / Math.PI));
      idx.push(2 * j, 2 * j + 1);
    }
  } else if (name === "fig-cart") {
    for (let k = 0; k < 3; k++) {
      xs.push(t, t);
      ys.push(points.map((p) => p[14 + k]), points.map((p) => p[11 + k]));
      idx.push(2 * k, 2 * k + 1);
    }
  } else {
    xs.push(t); ys.push(points.map((p) => p[17])); idx.push(0);
  }
  Plotly.extendTraces(name, { x: xs, y: ys }, idx);
}

// One figure per step, so no single stretch of drawing keeps the page from writing the
// numbers for long. Figures are redrawn in full when the run or its plan changes (dirty),
// else extended with the points that came since they were last drawn.
const FIGURES = ["view3d", "fig-joints", "fig-cart", "fig-error"];
let figureTurn = 0, drawnUpTo = {}, dirtyFigures = new Set(FIGURES);

function drawStep() {
  if (typeof Plotly === "undefined") return false;
  if (live.dirty) { FIGURES.forEach((f) => dirtyFigures.add(f)); drawnUpTo = {}; live.dirty = false; }
  for (let tries = 0; tries < FIGURES.length; tries++) {
    const name = FIGURES[figureTurn];
    figureTurn = (figureTurn + 1) % FIGURES.length;
    const t0 = performance.now();
    if (drawFigure(name)) {
      stats.draws += 1;
      stats.figureMs[name] = Math.round(performance.now() - t0);
      return true;
    }
  }
  return false;
}

function drawFigure(name) {
  const n = live.points.length, from = drawnUpTo[name] || 0, dirty = dirtyFigures.has(name);
  if (name === "view3d") {
    const seq = lastLive ? lastLive.seq : null;
    if (!dirty && from === n && stats.armDrawnSeq === seq) return false;
    Plotly.react("view3d", arm3d(), layout3d(), CONFIG);
    stats.armDrawnSeq = seq;
  } else {
    if (viewing || (!dirty && from === n)) return false;
    const xmax = live.run && live.run.planned_s;
    if (dirty) drawFigure2d(name, live.points, xmax);
    else extendFigure(name, live.points.slice(from));
  }
  drawnUpTo[name] = n;
  dirtyFigures.delete(name);
  return true;
}

// Drawing takes what it takes (software WebGL on a busy machine can need 100+ ms): the next
// step waits at least as long as the last one took, so the numbers and the WebSocket are
// never starved by the plots.
function drawLoop() {
  const start = performance.now();
  let drew = false;
  try { drew = drawStep(); } finally {
    const cost = performance.now() - start;
    if (drew) stats.drawMs = cost;
    setTimeout(drawLoop, Math.max(DRAW_MS / FIGURES.length, cost));
  }
}

// -- updates from the panel server ---------------------------------------------------------

function onUpdate(msg) {
  stats.updates += 1;
  if (msg.status) lastStatus = msg.status;
  showLink(msg.link, msg.status);
  $("holder").textContent = msg.holder;
  if (msg.reset) {
    live = { run: null, points: [], lines: [], path: null, drawn: 0, dirty: true };
    lastLine = null;
    $("line").textContent = "–";
  }
  if (msg.run) showRun(msg.run);
  if (msg.points && msg.points.length) live.points.push(...msg.points);
  if (msg.lines && msg.lines.length) { live.lines = (live.lines || []).concat(msg.lines); markRun(msg.lines); }
  showLive(msg.live);
  if (msg.io) showIo(msg.io);
  $("received").textContent = msg.stats.received;
  $("rate").textContent = msg.stats.rate_hz;
  if (msg.events && msg.events.length) {
    const list = $("events");
    for (const e of msg.events) {
      const li = document.createElement("li");
      li.textContent = `${e.seq} ${e.event}${e.run !== null && e.run !== undefined ? " run " + e.run : ""} ${e.text}`;
      list.prepend(li);
    }
    while (list.children.length > 80) list.lastChild.remove();
  }
  updateButtons();
}

// The I/O strip: IN[1..16] and OUT[1..16] as lamps (green: ON), and the WAIT holding the arm.
const IO_CHANNELS = 16;
function showIo(io) {
  for (const [id, on, kind] of [["io-in", io.inputs_on || [], "IN"], ["io-out", io.outputs_on || [], "OUT"]]) {
    const box = $(id);
    if (box.children.length !== IO_CHANNELS) {
      box.textContent = "";
      for (let c = 1; c <= IO_CHANNELS; c++) {
        const lamp = document.createElement("span");
        lamp.className = "lamp";
        lamp.textContent = c;
        lamp.title = `${kind}[${c}]`;
        box.appendChild(lamp);
      }
    }
    for (let c = 1; c <= IO_CHANNELS; c++) box.children[c - 1].classList.toggle("on", on.includes(c));
  }
  const w = io.waiting;
  $("io-wait").textContent = w ? `waiting for IN[${w.channel}] ${w.on ? "ON" : "OFF"} at line ${w.line}` +
    (w.timeout_s !== null && w.timeout_s !== undefined ? ` (timeout ${w.timeout_s} s)` : "") : "no WAIT";
  $("io-wait").className = w ? "waiting" : "muted";
}

// Why a program would be refused `not_at_home` now, from the controller's status (null: it
// would not): after an unclean stop the arm's position is unknown (`homed` false); after a
// stop or a fault it rests away from home.
function homeNeeded() {
  const s = lastStatus;
  if (!s || s.state === "running" || s.state === "paused") return null;
  if (s.homed === false) return "The controller did not stop cleanly last time (a crash or a kill), so where the arm is is not known";
  if (s.at_home === false) return `The arm rests away from home (${s.state})`;
  return null;
}

const HOME_HOW = "tick “home first” and click Send (the run homes, then runs the script), or click Home";

function updateButtons() {
  const state = lastState, open = live.run && ["submitted", "running", "pausing", "paused", "stopping"].includes(live.run.status);
  const can = access.control, why = can ? "" : access.text;
  $("btn-pause").disabled = !can || state !== "running";
  $("btn-resume").disabled = !can || state !== "paused";
  $("btn-stop").disabled = !can || !(state === "running" || state === "paused");
  $("btn-home").disabled = !can || state === "running" || state === "paused" || !!(open && live.run.status === "stopping");
  $("btn-send").disabled = !can;
  for (const id of ["btn-send", "btn-pause", "btn-resume", "btn-stop", "btn-home"]) $(id).title = why;
  const need = homeNeeded(), ticked = $("home-first").checked;
  $("home-required").hidden = !need;
  $("home-why").hidden = !need;
  if (need) $("home-why").textContent = `Home required: ${need}. To run a program, ${HOME_HOW}.`;
  $("home-first-label").classList.toggle("needed", !!need && !ticked);
  $("btn-send").textContent = !need ? "Send" : ticked ? "Home first, then send" : "Send (tick home first)";
}

let socket = null;
function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  socket = new WebSocket(`${proto}//${location.host}/ws`);
  socket.onmessage = (ev) => {  // acknowledged once shown: the server sends the next then
    try { onUpdate(JSON.parse(ev.data)); } finally { socket.send("ack"); }
  };
  socket.onclose = () => {
    const banner = $("banner");
    banner.textContent = "The panel server is unreachable — retrying. Programs on the controller go on.";
    banner.hidden = false;
    $("link").className = "badge down";
    $("link").textContent = "panel server unreachable";
    setTimeout(connect, 1000);
  };
}

// -- commands ------------------------------------------------------------------------------

function notice(text, ok) {
  const el = $("notice");
  el.textContent = text;
  el.className = "notice " + (ok ? "ok" : "bad");
}

async function post(path, body) {
  try {
    const reply = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body || {}) });
    return await reply.json();
  } catch (err) {
    return { ok: false, error: { code: "unreachable", message: "the panel server is unreachable" } };
  }
}

async function command(cmd, body) {
  const reply = await post(`/api/command/${cmd}`, body);
  if (reply.ok) {
    const run = reply.run_id !== undefined && reply.run_id !== null ? ` (run ${reply.run_id})` : "";
    notice(`${cmd}: ok${run}${reply.state ? " → " + reply.state : ""}`, true);
  } else {
    const e = reply.error || {};
    const held = e.code === "busy" ? ` — the run is held by ${$("holder").textContent}` : "";
    const how = e.code === "not_at_home" ? ` — ${HOME_HOW}` : "";
    notice(`${cmd} refused: ${e.message || e.code}${held}${how}`, false);
  }
  return reply;
}

async function send() {
  const source = $("script").value;
  if (!source.trim()) { notice("the editor is empty: open or paste a script first", false); return; }
  const reply = await command("submit", { source, filename: $("filename").value, home_first: $("home-first").checked });
  if (!reply.ok && reply.error && reply.error.code === "check_failed") showDiagnostics(reply.error.diagnostics || []);
  else if (reply.ok) showDiagnostics(reply.warnings || []);
}

function confirmStop() {
  const run = live.run ? `run ${live.run.id}` : "the run";
  $("confirm-text").textContent = `Stop ${run}? The arm decelerates to rest and holds; the run ends stopped.`;
  $("confirm").hidden = false;
  $("confirm-yes").focus();
}

// -- editor --------------------------------------------------------------------------------

let diagnostics = [];
function renderGutter() {
  const lines = $("script").value.split("\n").length;
  const marks = {};
  for (const d of diagnostics) {
    const line = d.span.line, kind = d.severity === "error" ? "error" : "warning";
    if (!marks[line] || kind === "error") marks[line] = { kind, code: d.code, message: d.message };
  }
  let html = "";
  for (let i = 1; i <= Math.max(lines, 1); i++) {
    const m = marks[i];
    html += m ? `<div class="${m.kind}" data-line="${i}" title="${escapeHtml(m.code + ": " + m.message)}">${m.code} ${i}</div>`
      : `<div data-line="${i}">${i}</div>`;
  }
  $("gutter").innerHTML = html;
  $("gutter").scrollTop = $("script").scrollTop;
}

function showDiagnostics(list) {
  diagnostics = list;
  const ul = $("diagnostics");
  ul.innerHTML = "";
  for (const d of list) {
    const li = document.createElement("li");
    li.className = d.severity === "error" ? "error" : "warning";
    li.dataset.line = d.span.line;
    li.textContent = `line ${d.span.line}:${d.span.column}  ${d.code} ${d.severity}: ${d.message}` + (d.help ? `  (help: ${d.help})` : "");
    li.onclick = () => jumpTo(d.span.line);
    ul.appendChild(li);
  }
  const errors = list.filter((d) => d.severity === "error").length;
  $("check-summary").textContent = list.length ? `${errors} error(s), ${list.length - errors} warning(s)` : "no problems";
  renderGutter();
}

function jumpTo(line) {
  const area = $("script"), lines = area.value.split("\n");
  let pos = 0;
  for (let i = 0; i < line - 1 && i < lines.length; i++) pos += lines[i].length + 1;
  area.focus();
  area.setSelectionRange(pos, pos + (lines[line - 1] || "").length);
  area.scrollTop = Math.max(0, (line - 4) * 18);
}

async function check() {
  const reply = await post("/api/check", { source: $("script").value, filename: $("filename").value });
  if (reply.diagnostics) showDiagnostics(reply.diagnostics);
  else notice(`check failed: ${(reply.error || {}).message}`, false);
}

let checkTimer = null;
function scheduleCheck() { clearTimeout(checkTimer); checkTimer = setTimeout(check, 700); renderGutter(); }

// -- history -------------------------------------------------------------------------------

async function loadRuns() {
  let reply;
  try { reply = await (await fetch("/api/runs")).json(); } catch (err) { return; }
  if (!reply.ok) return;
  $("runs").innerHTML = reply.runs.map((r) => `<tr data-run="${r.id}" class="${r.id === viewing ? "shown" : ""}">` +
    `<td>${r.id}</td><td>${r.kind}</td><td>${escapeHtml(r.filename || "")}</td><td>${r.status}</td>` +
    `<td>${fmt(r.duration_s, 2)}</td><td>${fmt(r.max_tip_error_mm, 3)}</td><td>${escapeHtml(r.client || "")}</td></tr>`).join("");
}

async function openRun(id) {
  $("figures-title").textContent = `run ${id} from the log: loading…`;
  const reply = await (await fetch(`/api/runs/${id}`)).json();
  if (!reply.ok) { $("figures-title").textContent = `run ${id}: ${(reply.error || {}).message}`; return; }
  viewing = id;
  const r = reply.run;
  drawFigures(reply.points, r.duration_s || r.planned_s);
  $("figures-title").textContent = `run ${id} from the log (${r.status}, ${fmt(r.duration_s, 2)} s, ` +
    `max tip error ${fmt(r.max_tip_error_mm, 3)} mm, ${reply.points.length} points)`;
  $("btn-live").hidden = false;
  document.querySelectorAll("#runs tr").forEach((tr) => tr.classList.toggle("shown", Number(tr.dataset.run) === id));
}

function backToLive() {
  viewing = null;
  $("figures-title").textContent = "live";
  $("btn-live").hidden = true;
  live.dirty = true;
  document.querySelectorAll("#runs tr.shown").forEach((tr) => tr.classList.remove("shown"));
}

// -- wiring --------------------------------------------------------------------------------

function wire() {
  buildJointRows();
  $("btn-send").onclick = send;
  $("btn-pause").onclick = () => command("pause");
  $("btn-resume").onclick = () => command("resume");
  $("btn-home").onclick = () => command("home");
  $("btn-stop").onclick = confirmStop;
  $("confirm-no").onclick = () => { $("confirm").hidden = true; };
  $("confirm-yes").onclick = () => { $("confirm").hidden = true; command("stop"); };
  $("btn-check").onclick = check;
  $("home-first").onchange = updateButtons;
  $("btn-refresh").onclick = loadRuns;
  $("btn-live").onclick = backToLive;
  $("runs").onclick = (ev) => { const tr = ev.target.closest("tr"); if (tr) openRun(Number(tr.dataset.run)); };
  $("script").addEventListener("input", scheduleCheck);
  $("script").addEventListener("scroll", () => { $("gutter").scrollTop = $("script").scrollTop; });
  $("file").onchange = async (ev) => {
    const file = ev.target.files[0];
    if (!file) return;
    $("script").value = await file.text();
    $("filename").value = file.name;
    check();
  };
  renderGutter();
  drawFigures([]);
  connect();
  loadRuns();
  drawLoop();
}

wire();
