// The rig's live dashboard: a client of the rig's Foxglove WebSocket server (the same server the
// Foxglove app connects to). Channels are JSON; controls go through the rig's own runtime
// parameters (setParameters) and services, so the rig validates them as it validates ROS ones.
"use strict";

const DEG = 180 / Math.PI;
const HISTORY_S = 10;
const ORBIT_S = 2;
const POINCARE_MAX = 300;
// every step arrives, in batches (/blade_rig/samples): the phase plane is the orbit itself
const TOPICS = ["/blade_rig/samples", "/diagnostics", "/blade_rig/poincare", "/blade_rig/motion",
  "/joint_states", "/pitch/applied"];
const SVG = "http://www.w3.org/2000/svg";

// Everything the page knows, also for tests (window.dashboard).
const state = {
  connected: false, samples: 0, joints: [], aero: [], poincare: [], diagnostics: null,
  motion: "–", params: {}, services: {}, refused: {}, lastMessage: "",
  // the side view: the last sample of which both /joint_states and /pitch/applied came (stamp
  // [ns, as a string], β, φ, θ_con [rad]), and the one drawn
  pose: null, drawn: null, drawing: null,
};
window.dashboard = state;

const channelsById = new Map();
const topicBySubscription = new Map();
const pendingParams = new Map(); // request id → the values asked for
const pendingCalls = new Map(); // call id → service name
let ws = null;
let nextId = 1;

function say(text) {
  state.lastMessage = text;
  document.getElementById("message").textContent = text;
}

// --- the protocol ----------------------------------------------------------------------------------
async function connect() {
  const config = await (await fetch("/config.json")).json();
  state.drawing = config.drawing;
  buildSideView(config.drawing);
  ws = new WebSocket(`ws://${location.hostname}:${config.ws_port}`,
    ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => {
    state.connected = true;
    const badge = document.getElementById("connection");
    badge.textContent = "live"; badge.className = "good";
    send({ op: "getParameters", parameterNames: controlNames(), id: "initial" });
  };
  ws.onclose = () => {
    state.connected = false;
    const badge = document.getElementById("connection");
    badge.textContent = "disconnected"; badge.className = "bad";
  };
  ws.onmessage = (event) => (typeof event.data === "string"
    ? onText(JSON.parse(event.data)) : onBinary(new DataView(event.data)));
}

function send(message) { ws.send(JSON.stringify(message)); }

function onText(msg) {
  switch (msg.op) {
    case "advertise": {
      const subscriptions = [];
      for (const channel of msg.channels) {
        channelsById.set(channel.id, channel);
        if (TOPICS.includes(channel.topic)) {
          const id = nextId++;
          topicBySubscription.set(id, channel.topic);
          subscriptions.push({ id, channelId: channel.id });
        }
      }
      if (subscriptions.length) send({ op: "subscribe", subscriptions });
      break;
    }
    case "advertiseServices":
      for (const service of msg.services) state.services[service.name.split("/").pop()] = service.id;
      break;
    case "parameterValues": onParameters(msg); break;
    case "status": say(msg.message); break;
    case "serviceCallFailure": say(`${pendingCalls.get(msg.callId) || "call"} failed: ${msg.message}`); break;
    default: break;
  }
}

function onBinary(view) {
  const op = view.getUint8(0);
  if (op === 1) { // message data: subscription id, log time, payload
    const topic = topicBySubscription.get(view.getUint32(1, true));
    const payload = new Uint8Array(view.buffer, view.byteOffset + 13);
    onMessage(topic, JSON.parse(new TextDecoder().decode(payload)));
  } else if (op === 3) { // service call response: service id, call id, encoding, payload
    const callId = view.getUint32(5, true);
    const encodingLength = view.getUint32(9, true);
    const payload = new Uint8Array(view.buffer, view.byteOffset + 13 + encodingLength);
    const response = JSON.parse(new TextDecoder().decode(payload));
    const name = pendingCalls.get(callId);
    pendingCalls.delete(callId);
    say(`${name}: ${response.success ? "ok" : "refused"}${response.message ? " — " + response.message : ""}`);
  }
}

function onMessage(topic, msg) {
  if (topic === "/blade_rig/samples") {
    for (let i = 0; i < msg.t.length; i++) {
      state.joints.push({ t: msg.t[i], beta: msg.beta[i], phi: msg.phi[i], phiDot: msg.phi_dot[i] });
      state.aero.push({ t: msg.t[i], alpha: msg.alpha[i], cl: msg.cl[i] });
    }
    state.samples += msg.t.length;
    trim(state.joints, HISTORY_S);
    trim(state.aero, ORBIT_S);
  } else if (topic === "/joint_states" || topic === "/pitch/applied") {
    pairPose(topic, msg);
  } else if (topic === "/blade_rig/poincare") {
    state.poincare.push({ phi: msg.position[0], phi_dot: msg.velocity[0] });
    if (state.poincare.length > POINCARE_MAX) state.poincare.shift();
  } else if (topic === "/blade_rig/motion") {
    state.motion = `${msg.class} (${msg.section_points} points)`;
  } else if (topic === "/diagnostics") {
    state.diagnostics = msg;
  }
}

// the two messages of one sample, paired by their stamp
const halves = new Map();
function pairPose(topic, msg) {
  const stamp = `${BigInt(msg.header.stamp.sec) * 1000000000n + BigInt(msg.header.stamp.nanosec)}`;
  const half = halves.get(stamp) || {};
  if (topic === "/joint_states") half.joints = msg; else half.pitch = msg;
  halves.set(stamp, half);
  if (half.joints && half.pitch) {
    state.pose = { stamp, beta: half.joints.position[0], phi: half.joints.position[1],
      thetaCon: half.pitch.position[0] };
    halves.clear();
  } else if (halves.size > 50) {
    halves.delete(halves.keys().next().value);
  }
}

function trim(list, seconds) {
  if (!list.length) return;
  const last = list[list.length - 1].t;
  let reset = -1; // a reset: time went back; keep what came after it
  for (let i = list.length - 1; i > 0; i--) if (list[i].t < list[i - 1].t) { reset = i; break; }
  if (reset > 0) list.splice(0, reset);
  let cut = 0;
  while (cut < list.length && list[cut].t < last - seconds) cut++;
  if (cut) list.splice(0, cut);
}

// --- controls -------------------------------------------------------------------------------------
function controlNames() {
  return [...new Set([...document.querySelectorAll("[data-param]")].map((e) => e.dataset.param))];
}

function onParameters(msg) {
  const asked = pendingParams.get(msg.id);
  pendingParams.delete(msg.id);
  for (const p of msg.parameters) {
    state.params[p.name] = p.value;
    const refused = asked !== undefined && p.name in asked && asked[p.name] !== p.value;
    state.refused[p.name] = refused;
    for (const input of document.querySelectorAll(`[data-param="${p.name}"]`)) {
      input.value = p.value;
      input.classList.toggle("refused", refused);
    }
    if (refused) say(`refused ${p.name} = ${asked[p.name]}; it stays ${p.value}`);
    else if (asked !== undefined && p.name in asked) say(`${p.name} = ${p.value}`);
  }
}

function setParameter(name, value) {
  if (!Number.isFinite(value)) { say(`${name}: not a number`); return; }
  const id = `set-${nextId++}`;
  pendingParams.set(id, { [name]: value });
  send({ op: "setParameters", parameters: [{ name, value }], id });
}

function callService(name, body) {
  const serviceId = state.services[name];
  if (serviceId === undefined) { say(`the rig offers no ${name} service`); return; }
  const callId = nextId++;
  pendingCalls.set(callId, name);
  const encoding = new TextEncoder().encode("json");
  const payload = new TextEncoder().encode(JSON.stringify(body));
  const frame = new DataView(new ArrayBuffer(13 + encoding.length + payload.length));
  frame.setUint8(0, 2);
  frame.setUint32(1, serviceId, true);
  frame.setUint32(5, callId, true);
  frame.setUint32(9, encoding.length, true);
  new Uint8Array(frame.buffer, 13).set(encoding);
  new Uint8Array(frame.buffer, 13 + encoding.length).set(payload);
  ws.send(frame.buffer);
}

function wireControls() {
  for (const input of document.querySelectorAll("[data-param]")) {
    input.addEventListener("change", () => setParameter(input.dataset.param, Number(input.value)));
  }
  document.getElementById("pause").addEventListener("click", () => {
    const paused = state.diagnostics && state.diagnostics.values.paused === "true";
    callService("pause", { data: !paused });
  });
  document.getElementById("step").addEventListener("click", () => callService("step", {}));
  document.getElementById("reset").addEventListener("click", () => callService("reset", {}));
  document.getElementById("record").addEventListener("click", () => {
    const on = state.diagnostics && state.diagnostics.values.recording === "true";
    callService("record", { data: !on });
  });
}

// --- the side view (geometry from the rig: /config.json's drawing) -------------------------------
const FLAP = { x: 40, y: 115, length: 280 }; // the hinge [px] and the span drawn
const SECTION = { x: 470, y: 115, chord: 250 }; // the pitch axis [px] and the chord drawn

function element(parent, name, attributes) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attributes)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}

function buildSideView(d) {
  const svg = document.getElementById("side-view");
  const rot = (id) => element(svg, "g", { id, transform: "rotate(0)" });
  // left: from downstream, the span turning about the hinge
  element(svg, "line", { x1: FLAP.x, y1: FLAP.y, x2: FLAP.x + FLAP.length, y2: FLAP.y,
    class: "reference" });
  const flap = rot("flap-blade");
  element(flap, "rect", { x: FLAP.x, y: FLAP.y - 5, width: FLAP.length, height: 10, class: "blade" });
  element(svg, "circle", { cx: FLAP.x, cy: FLAP.y, r: 6, class: "hinge" });
  // right: the tip section about the pitch axis, in the servo's frame
  const c = SECTION.chord, ax = d.axis_chords;
  const at = (x, z) => `${SECTION.x + (x - ax) * c},${SECTION.y - z * c}`;
  const servo = rot("servo-frame");
  element(servo, "line", { x1: SECTION.x - ax * c * 1.15, y1: SECTION.y,
    x2: SECTION.x + (1 - ax) * c * 1.1, y2: SECTION.y, class: "servo-chord" });
  if (d.has_freeplay) {
    const r = 0.9 * ax * c, g = d.gap_gain, k = 12;
    const lo = g * (d.phi_c_rad - d.phi_a_rad), hi = g * (d.phi_c_rad + d.phi_a_rad);
    const rim = [...Array(k + 1).keys()].map((i) => lo + ((hi - lo) * i) / k);
    const point = (a) => `${SECTION.x - r * Math.cos(a)},${SECTION.y - r * Math.sin(a)}`;
    element(servo, "path", { id: "freeplay-gap", class: "gap",
      d: `M${SECTION.x},${SECTION.y} L${rim.map(point).join(" L")} Z` });
  }
  const section = element(servo, "g", { id: "section", transform: "rotate(0)" });
  element(section, "path", { class: "blade",
    d: `M${d.outline.map(([x, z]) => at(x, z)).join(" L")} Z` });
  element(section, "line", { x1: SECTION.x - ax * c, y1: SECTION.y, x2: SECTION.x + (1 - ax) * c,
    y2: SECTION.y, class: "chord" });
  if (d.has_freeplay) {
    const needle = element(servo, "g", { id: "gap-needle", transform: "rotate(0)" });
    element(needle, "line", { x1: SECTION.x, y1: SECTION.y, x2: SECTION.x - ax * c, y2: SECTION.y,
      class: "needle" });
  }
  element(svg, "circle", { cx: SECTION.x, cy: SECTION.y, r: 4, class: "hinge" });
  element(svg, "text", { id: "pose-label", x: 10, y: 222 }).textContent = "–";
  element(svg, "text", { x: 10, y: 16 }).textContent = "from downstream: flap β";
  element(svg, "text", { x: 360, y: 16 }).textContent = d.has_freeplay
    ? `tip section: θ_con + φ; gap ±${(d.phi_a_rad * DEG).toFixed(2)}° drawn ×${d.gap_gain.toFixed(0)}`
    : "tip section: θ_con + φ (no freeplay: case B)";
}

// SVG turns clockwise on screen: nose up is +θ, the tip up (seen from downstream) is −β
function drawSideView() {
  const p = state.pose, d = state.drawing;
  if (!p || !d || p === state.drawn) return;
  const svg = document.getElementById("side-view");
  const turn = (id, deg, x, y) => {
    const e = document.getElementById(id);
    if (e) e.setAttribute("transform", `rotate(${deg} ${x} ${y})`);
  };
  turn("flap-blade", -p.beta * DEG, FLAP.x, FLAP.y);
  turn("servo-frame", p.thetaCon * DEG, SECTION.x, SECTION.y);
  turn("section", p.phi * DEG, SECTION.x, SECTION.y);
  const needle = Math.max(-80, Math.min(80, d.gap_gain * p.phi * DEG));
  turn("gap-needle", needle, SECTION.x, SECTION.y);
  Object.assign(svg.dataset, { stamp: p.stamp, beta: `${p.beta}`, phi: `${p.phi}`,
    thetaCon: `${p.thetaCon}` });
  document.getElementById("pose-label").textContent =
    `t ${(Number(p.stamp) * 1e-9).toFixed(3)} s   β ${(p.beta * DEG).toFixed(2)}°   ` +
    `φ ${(p.phi * DEG).toFixed(2)}°   θ_con ${(p.thetaCon * DEG).toFixed(2)}°`;
  state.drawn = p;
}

// --- drawing --------------------------------------------------------------------------------------
// ticks at 1, 2 or 5 × 10^k, about n of them across [lo, hi]
function ticks(lo, hi, n = 5) {
  const raw = (hi - lo) / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(v);
  return { values: out, digits: Math.max(0, -Math.floor(Math.log10(step))) };
}

// axes with ticks, tick labels and each axis's name and unit
function frame(canvas, xs, ys, xLabel, yLabel) {
  const left = 52, bottom = 34, top = 8, right = 10;
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const finite = (a) => a.filter(Number.isFinite);
  let [x0, x1] = [Math.min(...finite(xs)), Math.max(...finite(xs))];
  let [y0, y1] = [Math.min(...finite(ys)), Math.max(...finite(ys))];
  if (!(x1 > x0)) { x0 -= 1; x1 += 1; }
  if (!(y1 > y0)) { y0 -= 1e-3; y1 += 1e-3; }
  const w = canvas.width - left - right;
  const h = canvas.height - top - bottom;
  const map = (x, y) => [left + ((x - x0) / (x1 - x0)) * w, top + (1 - (y - y0) / (y1 - y0)) * h];
  ctx.strokeStyle = "#999"; ctx.lineWidth = 1; ctx.strokeRect(left, top, w, h);
  ctx.fillStyle = "#555"; ctx.font = "11px sans-serif";
  const tx = ticks(x0, x1), ty = ticks(y0, y1);
  ctx.textAlign = "center";
  for (const v of tx.values) {
    const [u] = map(v, y0);
    ctx.beginPath(); ctx.moveTo(u, top + h); ctx.lineTo(u, top + h + 4); ctx.stroke();
    ctx.fillText(v.toFixed(tx.digits), u, top + h + 15);
  }
  ctx.fillText(xLabel, left + w / 2, canvas.height - 3);
  ctx.textAlign = "right";
  for (const v of ty.values) {
    const [, y] = map(x0, v);
    ctx.beginPath(); ctx.moveTo(left - 4, y); ctx.lineTo(left, y); ctx.stroke();
    ctx.fillText(v.toFixed(ty.digits), left - 6, y + 4);
  }
  ctx.save(); ctx.translate(11, top + h / 2); ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center"; ctx.fillText(yLabel, 0, 0); ctx.restore();
  ctx.textAlign = "left";
  return { ctx, map };
}

function legend(ctx, entries, x, y) {
  ctx.font = "11px sans-serif";
  entries.forEach(([label, colour], i) => {
    ctx.fillStyle = colour; ctx.fillRect(x, y + i * 14 - 8, 12, 3);
    ctx.fillStyle = "#333"; ctx.fillText(label, x + 16, y + i * 14 - 4);
  });
}

function line(ctx, map, xs, ys, colour) {
  ctx.strokeStyle = colour; ctx.lineWidth = 1.2; ctx.beginPath();
  xs.forEach((x, i) => { const [u, v] = map(x, ys[i]); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
  ctx.stroke();
}

function draw() {
  drawSideView();
  const j = state.joints;
  if (j.length > 1) {
    const t = j.map((s) => s.t);
    const phi = j.map((s) => s.phi * DEG);
    const beta = j.map((s) => s.beta * DEG);
    const hist = frame(document.getElementById("history"), t, phi.concat(beta), "sim time [s]",
      "angle [deg]");
    line(hist.ctx, hist.map, t, phi, "#1f77b4");
    line(hist.ctx, hist.map, t, beta, "#ff7f0e");
    legend(hist.ctx, [["φ", "#1f77b4"], ["β", "#ff7f0e"]], hist.ctx.canvas.width - 60, 24);
    const recent = j.filter((s) => s.t >= t[t.length - 1] - ORBIT_S);
    const px = recent.map((s) => s.phi * DEG);
    const py = recent.map((s) => s.phiDot);
    const sx = state.poincare.map((p) => p.phi * DEG);
    const sy = state.poincare.map((p) => p.phi_dot);
    const ph = frame(document.getElementById("phase"), px.concat(sx), py.concat(sy), "φ [deg]",
      "φ' [rad/s]");
    line(ph.ctx, ph.map, px, py, "#1f77b4");
    ph.ctx.fillStyle = "#d62728";
    sx.forEach((x, i) => { const [u, v] = ph.map(x, sy[i]); ph.ctx.fillRect(u - 1.5, v - 1.5, 3, 3); });
  }
  const a = state.aero;
  if (a.length > 1) {
    const strips = a[0].alpha.length;
    const colours = ["#1f77b4", "#2ca02c", "#9467bd", "#d62728", "#8c564b", "#e377c2"];
    const xs = a.flatMap((s) => s.alpha.map((x) => x * DEG));
    const ys = a.flatMap((s) => s.cl);
    const lp = frame(document.getElementById("loops"), xs, ys, "α [deg]", "C_l");
    const entries = [];
    for (let i = 0; i < strips; i++) {
      const colour = colours[i % colours.length];
      line(lp.ctx, lp.map, a.map((s) => s.alpha[i] * DEG), a.map((s) => s.cl[i]), colour);
      entries.push([`strip ${i + 1}${i === strips - 1 ? " (tip)" : ""}`, colour]);
    }
    legend(lp.ctx, entries, lp.ctx.canvas.width - 90, 24);
  }
  const d = state.diagnostics;
  if (d) {
    const v = d.values;
    document.getElementById("sim-time").textContent = Number(v.sim_time_s).toFixed(2);
    document.getElementById("rtf").textContent = v.real_time_factor_achieved;
    document.getElementById("rtf-set").textContent = v.real_time_factor_set;
    document.getElementById("lateness").textContent = `${v.lateness_p99_ms} / ${v.lateness_max_ms}`;
    document.getElementById("source").textContent = v.command_source;
    document.getElementById("recording").textContent = v.recording;
    document.getElementById("pause").textContent = v.paused === "true" ? "resume" : "pause";
    document.getElementById("record").textContent = v.recording === "true" ? "stop recording" : "start recording";
  }
  document.getElementById("motion").textContent = state.motion;
  requestAnimationFrame(draw);
}

wireControls();
connect().catch((error) => say(`cannot connect: ${error}`));
requestAnimationFrame(draw);
