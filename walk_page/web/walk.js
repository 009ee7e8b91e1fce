// The walk page: the arm and its station in 3D (three.js), a timeline, and
// plots (uPlot). In `replay` mode it animates a recorded run embedded below;
// in `live` mode it follows /status (Server-Sent Events) from `armctl view`
// and sends step and stop goals. The page does no kinematics: every pose it
// draws arrives as points and axes computed by the kinematics crate.
"use strict";

const DATA = JSON.parse(document.getElementById("page-data").textContent);
const PHASE_COLOURS = {
  "idle": "#c8ccd2", "release": "#9b59b6", "retreat": "#3498db", "transfer": "#1abc9c",
  "approach": "#2e86c1", "latch": "#27ae60", "back-off": "#e74c3c", "double-support": "#7f8c8d",
  "support-swap": "#34495e", "stopping": "#c0392b",
};
const JOINT_COLOURS = ["#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
const LINK_COLOUR = 0xe8833a;
const MAGNET_COLOURS = [0x8a8f96, 0xf2d21b, 0x2ecc40]; // off, on, latched
const MAGNET_NAMES = ["off", "on", "latched"];
const POINTS = 15; // polyline points per pose, then 8 z axes

// What a test (or a curious person) can read back: `#probe` holds it as JSON.
const probe = { mode: DATA.mode, ready: false, errors: [], drawn_frames: 0 };
function publishProbe() { document.getElementById("probe").textContent = JSON.stringify(probe); }
function reportError(text) {
  probe.errors.push(String(text));
  const box = document.getElementById("errors");
  box.hidden = false;
  box.textContent = probe.errors.join("\n");
  publishProbe();
}
window.addEventListener("error", (e) => reportError(e.message || e));
window.addEventListener("unhandledrejection", (e) => reportError(e.reason));

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
const fmt = (x, d) => (x === null || x === undefined ? "-" : Number(x).toFixed(d));

// ---------------------------------------------------------------- the scene
function buildScene(THREE) {
  const host = document.getElementById("view");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(host.clientWidth, host.clientHeight);
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdfe3e8);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(2, -3, 4);
  scene.add(sun);

  const camera = new THREE.PerspectiveCamera(45, host.clientWidth / host.clientHeight, 0.01, 50);
  camera.up.set(0, 0, 1);
  const span = DATA.arm.span_m || 0.8;
  const r = span * 0.028; // link radius

  // The station: bases as discs with their frame axes, solids translucent.
  const centre = new THREE.Vector3();
  const baseMeshes = [];
  const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
  const zUp = new THREE.Vector3(0, 0, 1);
  const yUp = new THREE.Vector3(0, 1, 0);
  for (const b of DATA.station.bases) {
    const axis = v3(b.axis), pos = v3(b.position), x = v3(b.x_axis);
    centre.add(pos);
    const disc = new THREE.Mesh(new THREE.CylinderGeometry(span * 0.09, span * 0.09, span * 0.012, 40),
      new THREE.MeshLambertMaterial({ color: 0x4a5563 }));
    disc.quaternion.setFromUnitVectors(yUp, axis);
    disc.position.copy(pos).addScaledVector(axis, -span * 0.006);
    disc.userData.base = b.name;
    scene.add(disc);
    baseMeshes.push(disc);
    const len = span * 0.16;
    const y = new THREE.Vector3().crossVectors(axis, x);
    scene.add(new THREE.ArrowHelper(x, pos, len, 0xd0021b, len * 0.25, len * 0.12));
    scene.add(new THREE.ArrowHelper(y, pos, len, 0x16a34a, len * 0.25, len * 0.12));
    scene.add(new THREE.ArrowHelper(axis, pos, len, 0x1d4ed8, len * 0.25, len * 0.12));
    const label = makeLabel(THREE, b.name);
    label.position.copy(pos).addScaledVector(axis, span * 0.05).add(new THREE.Vector3(0, 0, span * 0.04));
    label.scale.set(span * 0.2, span * 0.05, 1);
    scene.add(label);
  }
  for (const s of DATA.station.solids || []) {
    const material = new THREE.MeshLambertMaterial({ color: 0x7d8aa0, transparent: true, opacity: 0.35 });
    let geometry;
    if (s.shape === "sphere") geometry = new THREE.SphereGeometry(s.size[0], 32, 16);
    else if (s.shape === "cylinder") geometry = new THREE.CylinderGeometry(s.size[0], s.size[0], s.size[1], 32);
    else geometry = new THREE.BoxGeometry(s.size[0], s.size[1], s.size[2]);
    const mesh = new THREE.Mesh(geometry, material);
    mesh.position.copy(v3(s.center));
    if (s.shape === "cylinder") mesh.quaternion.setFromUnitVectors(yUp, v3(s.axis).normalize());
    else if (s.rotation) mesh.quaternion.set(s.rotation[0], s.rotation[1], s.rotation[2], s.rotation[3]);
    scene.add(mesh);
  }
  if (DATA.station.bases.length) centre.multiplyScalar(1 / DATA.station.bases.length);
  const grid = new THREE.GridHelper(span * 4, 16, 0xaab2bd, 0xc4cad2);
  grid.quaternion.setFromUnitVectors(yUp, zUp);
  grid.position.set(centre.x, centre.y, -span * 0.013);
  scene.add(grid);

  // The arm: capsules along the link polyline, housings on the joint axes, two magnets.
  const linkMaterial = new THREE.MeshLambertMaterial({ color: LINK_COLOUR });
  const jointMaterial = new THREE.MeshLambertMaterial({ color: 0x5b6b82 });
  const unitCylinder = new THREE.CylinderGeometry(1, 1, 1, 20);
  const ball = new THREE.SphereGeometry(r, 20, 12);
  const links = [], balls = [], housings = [], magnets = [];
  for (let i = 0; i < POINTS - 1; i++) {
    const m = new THREE.Mesh(unitCylinder, linkMaterial);
    scene.add(m); links.push(m);
  }
  for (let i = 0; i < POINTS; i++) {
    const m = new THREE.Mesh(ball, linkMaterial);
    scene.add(m); balls.push(m);
  }
  for (let k = 0; k < 7; k++) {
    const m = new THREE.Mesh(unitCylinder, jointMaterial);
    m.scale.set(r * 1.45, r * 3.2, r * 1.45);
    scene.add(m); housings.push(m);
  }
  for (let e = 0; e < 2; e++) {
    const m = new THREE.Mesh(unitCylinder, new THREE.MeshLambertMaterial({ color: MAGNET_COLOURS[0] }));
    m.scale.set(r * 2.2, r * 0.9, r * 2.2);
    scene.add(m); magnets.push(m);
  }
  const a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3();
  function point(pose, k, out) { return out.set(pose[3 * k], pose[3 * k + 1], pose[3 * k + 2]); }
  function axisOf(pose, k, out) { return point(pose, POINTS + k, out); }

  function setPose(pose, magnetStates) {
    for (let i = 0; i < POINTS - 1; i++) {
      point(pose, i, a); point(pose, i + 1, b);
      d.subVectors(b, a);
      const len = d.length();
      const m = links[i];
      m.visible = len > 1e-6;
      if (!m.visible) continue;
      m.position.addVectors(a, b).multiplyScalar(0.5);
      m.quaternion.setFromUnitVectors(yUp, d.normalize());
      m.scale.set(r, len, r);
    }
    for (let i = 0; i < POINTS; i++) point(pose, i, balls[i].position);
    for (let k = 0; k < 7; k++) {
      point(pose, 2 * k, housings[k].position); // o_k: joint k+1 turns about z_k there
      housings[k].quaternion.setFromUnitVectors(yUp, axisOf(pose, k, d));
    }
    // End 0's z points into the arm, end 1's out of it: each magnet sits on the base side.
    const ends = [[0, 0, 1], [POINTS - 1, 7, -1]];
    ends.forEach(([p, zk, outward], e) => {
      axisOf(pose, zk, d);
      point(pose, p, magnets[e].position).addScaledVector(d, -outward * r * 0.45);
      magnets[e].quaternion.setFromUnitVectors(yUp, d);
      magnets[e].material.color.setHex(MAGNET_COLOURS[magnetStates[e]]);
    });
  }

  // A small orbit: drag turns, wheel zooms, all about the station's centre.
  const orbit = { azimuth: -1.15, elevation: 0.42, distance: span * 2.1, target: centre.clone() };
  orbit.target.z = Math.max(orbit.target.z, span * 0.3);
  function placeCamera() {
    const ce = Math.cos(orbit.elevation);
    camera.position.set(
      orbit.target.x + orbit.distance * ce * Math.cos(orbit.azimuth),
      orbit.target.y + orbit.distance * ce * Math.sin(orbit.azimuth),
      orbit.target.z + orbit.distance * Math.sin(orbit.elevation));
    camera.lookAt(orbit.target);
  }
  placeCamera();
  let drag = null;
  renderer.domElement.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: 0 }; });
  window.addEventListener("pointerup", (e) => {
    if (drag && drag.moved < 4 && scene.userData.onPick) {
      const rect = renderer.domElement.getBoundingClientRect();
      const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1,
        -((e.clientY - rect.top) / rect.height) * 2 + 1);
      const ray = new THREE.Raycaster();
      ray.setFromCamera(ndc, camera);
      const hit = ray.intersectObjects(baseMeshes)[0];
      if (hit) scene.userData.onPick(hit.object.userData.base);
    }
    drag = null;
  });
  window.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.moved += Math.abs(dx) + Math.abs(dy);
    drag.x = e.clientX; drag.y = e.clientY;
    orbit.azimuth -= dx * 0.008;
    orbit.elevation = Math.min(1.5, Math.max(-1.5, orbit.elevation + dy * 0.008));
    placeCamera();
  });
  renderer.domElement.addEventListener("wheel", (e) => {
    e.preventDefault();
    orbit.distance = Math.min(20, Math.max(0.05, orbit.distance * Math.exp(e.deltaY * 0.001)));
    placeCamera();
  }, { passive: false });
  window.addEventListener("resize", () => {
    renderer.setSize(host.clientWidth, host.clientHeight);
    camera.aspect = host.clientWidth / host.clientHeight;
    camera.updateProjectionMatrix();
  });
  const render = () => renderer.render(scene, camera);
  return { setPose, render, scene, canvas: renderer.domElement };
}

function makeLabel(THREE, text) {
  const c = document.createElement("canvas");
  c.width = 256; c.height = 64;
  const g = c.getContext("2d");
  g.font = "bold 34px sans-serif";
  g.fillStyle = "#1f2933";
  g.textAlign = "center";
  g.fillText(text, 128, 44);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c), depthTest: false }));
  return sprite;
}

// ---------------------------------------------------------------- plots
function plotBox(title) {
  const box = el("div", { class: "plot" });
  box.appendChild(el("h3", {}, title));
  document.getElementById("plots").appendChild(box);
  return box;
}
function plotWidth() { return Math.max(300, document.getElementById("plots").clientWidth - 8); }

// A vertical line at the page's current time, on plots over time.
function cursorPlugin(getT) {
  return {
    hooks: {
      draw: [(u) => {
        const t = getT();
        if (t === null) return;
        const x = u.valToPos(t, "x", true);
        const ctx = u.ctx;
        ctx.save();
        ctx.strokeStyle = "#e8833a";
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.moveTo(x, u.bbox.top);
        ctx.lineTo(x, u.bbox.top + u.bbox.height);
        ctx.stroke();
        ctx.restore();
      }],
    },
  };
}

function jointSeries(label) {
  return JOINT_COLOURS.map((c, j) => ({ label: `${label}${j + 1}`, stroke: c, width: 1.2 }));
}
function limitSeries(label) { return { label, stroke: "#888", dash: [6, 4], width: 1, points: { show: false } }; }

// Joint limits as flat lines: the extremes over the joints.
function limits() {
  const j = DATA.arm.joints;
  return {
    min: Math.min(...j.map((x) => x.min)), max: Math.max(...j.map((x) => x.max)),
    vmax: Math.max(...j.map((x) => x.max_velocity)),
  };
}

function timePlot(title, t, series, extra, getT, height) {
  const box = plotBox(title);
  const data = [t, ...series];
  const opts = {
    width: plotWidth(), height: height || 150,
    scales: { x: { time: false } },
    series: [{ label: "t (s)" }, ...extra.series],
    axes: [{}, { size: 56 }],
    legend: { show: true },
    plugins: [cursorPlugin(getT)],
  };
  for (const line of extra.lines) data.push(t.map(() => line));
  return new uPlot(opts, data, box);
}

function latencyPlot(curves) {
  const box = plotBox("Latency percentiles (us) against 1/(1-p): 1 = p0, 10 = p90, 100 = p99, 1000 = p99.9");
  const colours = ["#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#17becf"];
  const data = [curves.x, ...curves.series.map((s) => s.values)];
  const opts = {
    width: plotWidth(), height: 150,
    scales: { x: { time: false, distr: 3 }, y: { distr: 3 } },
    series: [{ label: "1/(1-p)", value: (u, v) => (v === null ? "-" : `p${fmt(100 * (1 - 1 / v), 3)}`) },
      ...curves.series.map((s, i) => ({ label: `${s.name} (n=${s.count})`, stroke: colours[i % colours.length], width: 1.5 }))],
    // Label the decades only (p0, p90, p99, ...); uPlot hands minor ticks as numbers and skipped ones as null.
    axes: [{ values: (u, vals) => vals.map((v) => (v == null || Math.abs(Math.log10(v) - Math.round(Math.log10(v))) > 1e-9 ? "" : v >= 1000 ? `${v / 1000}k` : `${v}`)) }, { size: 70 }],
  };
  return new uPlot(opts, data, box);
}

// ---------------------------------------------------------------- timeline
function drawTimeline(canvas, tl, t0, t1, now) {
  const w = canvas.clientWidth;
  canvas.width = w * (window.devicePixelRatio || 1);
  canvas.height = 92 * (window.devicePixelRatio || 1);
  const g = canvas.getContext("2d");
  g.setTransform(window.devicePixelRatio || 1, 0, 0, window.devicePixelRatio || 1, 0, 0);
  g.clearRect(0, 0, w, 92);
  const left = 64, width = w - left - 6;
  const x = (t) => left + ((t - t0) / Math.max(1e-9, t1 - t0)) * width;
  const rows = [["goal", tl.goals, () => "#5b6b82"], ["phase", tl.phases, (s) => PHASE_COLOURS[s.label] || "#999"],
    ["support", tl.support, (s) => (s.label === "end 0" ? "#7aa6c2" : "#c29a7a")]];
  g.font = "11px sans-serif";
  rows.forEach(([name, segs, colour], i) => {
    const y = 4 + i * 21;
    g.fillStyle = "#333"; g.fillText(name, 4, y + 13);
    for (const s of segs) {
      g.fillStyle = colour(s);
      const xa = x(s.t0), xb = Math.max(x(s.t1), xa + 1);
      g.fillRect(xa, y, xb - xa, 17);
      if (xb - xa > 50) { g.fillStyle = "#fff"; g.fillText(s.label, xa + 3, y + 13); }
    }
  });
  const y = 4 + 3 * 21;
  g.fillStyle = "#333"; g.fillText("events", 4, y + 13);
  for (const e of tl.events) {
    g.fillStyle = e.label.includes("latched on") ? "#27ae60" : e.label.includes("unlatched") ? "#8e44ad"
      : (e.label === "back-off" || e.label === "stopping") ? "#c0392b" : "#888";
    g.fillRect(x(e.t) - 1, y, 2, 17);
  }
  if (now !== null) {
    g.fillStyle = "#e8833a";
    g.fillRect(x(now) - 1, 0, 2, 92);
  }
  return { left, width, x, t0, t1 };
}

function segmentAt(segs, t) {
  for (const s of segs) if (t >= s.t0 && t <= s.t1) return s;
  return null;
}

// ---------------------------------------------------------------- replay
function startReplay(view) {
  const R = DATA.replay;
  const anim = R.animation;
  const t0 = anim.t[0], t1 = anim.t[anim.t.length - 1];
  const state = { t: t0, playing: true, speed: 1 };
  const hash = /t=([0-9.]+)/.exec(location.hash);
  if (hash) { state.t = Math.min(t1, t0 + Number(hash[1])); state.playing = false; }

  const controls = document.getElementById("controls");
  const play = el("button", {}, state.playing ? "pause" : "play");
  const speed = el("select", {});
  for (const s of [0.25, 0.5, 1, 2, 4, 8]) {
    const o = el("option", { value: s }, `${s}x`);
    if (s === 1) o.selected = true;
    speed.appendChild(o);
  }
  const slider = el("input", { type: "range", min: t0, max: t1, step: 0.001, value: state.t });
  const clock = el("span", {}, "");
  controls.append(play, speed, slider, clock);
  play.onclick = () => {
    if (!state.playing && state.t >= t1) state.t = t0;
    state.playing = !state.playing;
    play.textContent = state.playing ? "pause" : "play";
  };
  speed.onchange = () => { state.speed = Number(speed.value); };
  slider.oninput = () => { state.t = Number(slider.value); };

  // Beside the timeline: the summary, the joints now, the events (click to seek).
  const below = document.getElementById("below");
  const joints = el("div", { class: "box", id: "joints" });
  const events = el("div", { class: "box", id: "events" });
  const info = el("div", { class: "box" });
  const s = R.summary || {};
  info.textContent = `${R.ticks} ticks over ${fmt(R.duration_s, 2)} s at ${s.rate_hz || "?"} Hz; `
    + `${s.missed_deadlines ?? "?"} missed deadlines; telemetry dropped ${s.telemetry_dropped ?? "?"}; `
    + `drawn end 1 within ${fmt(R.end1_mismatch_m * 1000, 2)} mm of the recorded one`;
  for (const w of R.warnings) reportWarning(w);
  for (const e of R.timeline.events) {
    const row = el("div", {}, `${fmt(e.t, 3).padStart(8)} s  ${e.label}`);
    row.onclick = () => { state.t = e.t; state.playing = false; play.textContent = "play"; };
    events.appendChild(row);
  }
  below.append(info, joints, events);

  // Plots over the trajectory clock.
  const P = R.plots;
  const L = limits();
  const getT = () => state.t;
  const plots = [
    timePlot("Joint positions, measured (rad), against the limits", P.t, P.q_measured,
      { series: [...jointSeries("q"), limitSeries("min"), limitSeries("max")], lines: [L.min, L.max] }, getT, 125),
    timePlot("Joint velocities, commanded (rad/s), against the limits", P.t, P.qd_set,
      { series: [...jointSeries("qd"), limitSeries("-max"), limitSeries("+max")], lines: [-L.vmax, L.vmax] }, getT, 110),
    timePlot("Tracking error: setpoint minus measured (rad)", P.t, P.tracking_error,
      { series: jointSeries("e"), lines: [] }, getT, 95),
  ];
  if (R.latency.series.length) latencyPlot(R.latency);

  const tlCanvas = document.getElementById("timeline");
  let tlGeometry = null;
  const tip = document.getElementById("timeline-tip");
  const seek = (ev) => {
    if (!tlGeometry) return null;
    const rect = tlCanvas.getBoundingClientRect();
    const f = (ev.clientX - rect.left - tlGeometry.left) / tlGeometry.width;
    return t0 + Math.min(1, Math.max(0, f)) * (t1 - t0);
  };
  tlCanvas.onclick = (ev) => { const t = seek(ev); if (t !== null) state.t = t; };
  tlCanvas.onmousemove = (ev) => {
    const t = seek(ev);
    if (t === null) return;
    const near = R.timeline.events.filter((e) => Math.abs(e.t - t) < (t1 - t0) / 200).map((e) => e.label);
    const phase = segmentAt(R.timeline.phases, t);
    tip.style.display = "block";
    tip.style.left = `${ev.offsetX + 10}px`;
    tip.style.top = `${tlCanvas.offsetTop - 22}px`;
    tip.textContent = `${fmt(t, 2)} s ${phase ? phase.label : ""} ${near.join("; ")}`;
  };
  tlCanvas.onmouseleave = () => { tip.style.display = "none"; };

  let frame = -1, lastPlotT = null, last = performance.now();
  function frameAt(t) {
    let lo = 0, hi = anim.t.length - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (anim.t[mid] <= t) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function tick(now) {
    const dt = Math.min(0.1, (now - last) / 1000);
    last = now;
    if (state.playing) {
      state.t += dt * state.speed;
      if (state.t >= t1) { state.t = t1; state.playing = false; play.textContent = "play"; }
    }
    const f = frameAt(state.t);
    if (f !== frame) {
      frame = f;
      view.setPose(anim.poses[f], anim.magnets[f]);
      const q = anim.q[f];
      joints.textContent = q.map((v, j) => `q${j + 1} ${fmt(v, 3).padStart(7)}`).join("\n");
      const phase = segmentAt(R.timeline.phases, state.t);
      const goal = segmentAt(R.timeline.goals, state.t);
      document.getElementById("status").textContent =
        `t ${fmt(state.t, 2)} s  phase ${phase ? phase.label : "-"}  support end ${anim.support_end[f]}  `
        + `magnets ${MAGNET_NAMES[anim.magnets[f][0]]}/${MAGNET_NAMES[anim.magnets[f][1]]}  ${goal ? goal.label : ""}`;
      slider.value = state.t;
      clock.textContent = `${fmt(state.t - t0, 2)} / ${fmt(t1 - t0, 2)} s`;
      Object.assign(probe, { frame: f, t: anim.t[f], q, magnets: anim.magnets[f], tip: anim.poses[f].slice(42, 45) });
      probe.drawn_frames += 1;
      publishProbe();
    }
    if (lastPlotT === null || Math.abs(state.t - lastPlotT) > 0.05) {
      lastPlotT = state.t;
      for (const p of plots) p.redraw(false, false);
    }
    tlGeometry = drawTimeline(tlCanvas, R.timeline, t0, t1, state.t);
    view.render();
    requestAnimationFrame(tick);
  }
  requestAnimationFrame(tick);
}

function reportWarning(text) {
  const box = document.getElementById("below");
  box.prepend(el("div", { class: "box", style: "background:#fff3cd" }, `warning: ${text}`));
}

// ---------------------------------------------------------------- live
function startLive(view) {
  const controls = document.getElementById("controls");
  const stop = el("button", {}, "stop");
  const estop = el("button", { id: "estop", style: "background:#c0392b;color:#fff;font-weight:bold" }, "EMERGENCY STOP");
  controls.append(stop, estop);
  // The live page has no recorded run to lay out on a timeline.
  document.getElementById("timeline").hidden = true;
  const below = document.getElementById("below");
  const outcome = el("div", { class: "box", id: "outcome" }, "click a base to step onto it");
  const joints = el("div", { class: "box", id: "joints" });
  below.append(outcome, joints);
  probe.messages = 0;
  let pending = null; // goal id sent from this page, awaiting its outcome
  let latest = null;

  async function send(path, body) {
    try {
      const response = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body || {}) });
      return await response.json();
    } catch (e) {
      return { accepted: false, reason: `no answer from armctl view: ${e}` };
    }
  }
  view.scene.userData.onPick = async (base) => {
    outcome.textContent = `step to ${base}: sent`;
    const r = await send("step", { base });
    if (r.accepted) { pending = { id: r.goal_id, base }; outcome.textContent = `step to ${base}: accepted as goal ${r.goal_id}`; }
    else outcome.textContent = `step to ${base}: rejected: ${r.reason}`;
    probe.last_command = r; publishProbe();
  };
  stop.onclick = async () => {
    const r = await send("stop");
    outcome.textContent = r.accepted ? "stop: the arm decelerates to a hold" : `stop refused: ${r.reason}`;
    probe.last_command = r; publishProbe();
  };
  // The same command as `armctl estop`, through the same gate as the others.
  estop.onclick = async () => {
    const r = await send("estop");
    outcome.textContent = r.accepted ? "EMERGENCY STOP: the arm decelerates at its limits, then brakes; `armctl estop --release`, then `armctl reset`"
      : `emergency stop refused: ${r.reason}`;
    probe.last_command = r; publishProbe();
  };

  // A rolling plot of the joints against the limits.
  const L = limits();
  const window_s = 20;
  const buf = [[], [], [], [], [], [], [], []];
  const plot = timePlot("Joint positions (rad), the last 20 s, against the limits", [], [[], [], [], [], [], [], []],
    { series: [...jointSeries("q"), limitSeries("min"), limitSeries("max")], lines: [L.min, L.max] }, () => (latest ? latest.t : null), 220);
  let plotDue = 0;

  // `?messages=N` stops following after N messages (a snapshot; what a headless test needs).
  const limit = Number(new URLSearchParams(location.search).get("messages")) || Infinity;
  const arrivals = [];
  const source = new EventSource("status");
  source.onopen = () => { probe.connected = true; publishProbe(); };
  // Greyed while what is drawn is not the arm now: no daemon, a silent or late status, no view.
  const setStale = (stale) => { document.body.classList.toggle("stale", stale); probe.stale = stale; };
  source.onerror = () => { probe.connected = false; setStale(true); document.getElementById("status").textContent = "no connection to armctl view; retrying"; publishProbe(); };
  source.addEventListener("daemon", (e) => {
    const message = JSON.parse(e.data).message;
    document.getElementById("status").textContent = message;
    setStale(message !== "");
    publishProbe();
  });
  source.onmessage = (e) => {
    const s = JSON.parse(e.data);
    setStale(false);
    latest = s;
    view.setPose(s.pose, s.magnets);
    const now = performance.now();
    arrivals.push(now);
    while (arrivals.length && now - arrivals[0] > 1000) arrivals.shift();
    probe.messages += 1;
    Object.assign(probe, { tick: s.tick, q: s.q, magnets: s.magnets, tip: s.pose.slice(42, 45), support_end: s.support_end, phase: s.phase, rate_hz: arrivals.length });
    probe.drawn_frames += 1;
    const goal = s.goal_active ? `goal ${s.active_goal_id} step ${s.steps_done + 1}/${s.steps_total} to ${s.target_base} (${fmt(100 * s.step_progress, 0)}%)`
      : `last goal ${s.last_goal_id}: ${s.last_outcome}${s.last_reason ? ": " + s.last_reason : ""}`;
    const halted = s.estop !== "clear" ? `  EMERGENCY STOP ${s.estop}${s.brakes_engaged ? " (braked)" : ""}` : "";
    probe.estop = s.estop;
    document.getElementById("status").textContent = `${DATA.instance}  tick ${s.tick}  phase ${s.phase}  support end ${s.support_end}  `
      + `magnets ${MAGNET_NAMES[s.magnets[0]]}/${MAGNET_NAMES[s.magnets[1]]}  ${goal}${halted}`;
    joints.textContent = s.q.map((v, j) => `q${j + 1} ${fmt(v, 3).padStart(7)}`).join("\n");
    if (pending && s.last_goal_id === pending.id && !s.goal_active && s.last_outcome !== "none") {
      outcome.textContent = `goal ${pending.id} (step to ${pending.base}): ${s.last_outcome}${s.last_reason ? ": " + s.last_reason : ""}`;
      probe.outcome = s.last_outcome;
      pending = null;
    }
    buf[0].push(s.t);
    s.q.forEach((v, j) => buf[j + 1].push(v));
    while (buf[0].length && buf[0][0] < s.t - window_s) buf.forEach((b) => b.shift());
    if (now > plotDue) {
      plotDue = now + 200;
      plot.setData([buf[0], ...buf.slice(1), buf[0].map(() => L.min), buf[0].map(() => L.max)]);
    }
    if (probe.messages >= limit) {
      source.close();
      probe.connected = false;
      outcome.textContent = `stopped following after ${limit} messages (?messages=${limit}); reload to follow again`;
    }
    publishProbe();
  };
  function frame() { view.render(); requestAnimationFrame(frame); }
  requestAnimationFrame(frame);
}

// ---------------------------------------------------------------- without WebGL
// A browser without WebGL (off, blocked, or no GPU and no software renderer)
// gets everything else: plots, timeline, events, the joints; the 3D view says why it is empty.
function webglAvailable() {
  try {
    const c = document.createElement("canvas");
    return !!(c.getContext("webgl2") || c.getContext("webgl"));
  } catch (e) {
    return false;
  }
}
function flatView() {
  const host = document.getElementById("view");
  host.classList.add("no-webgl");
  host.appendChild(el("p", { id: "no-webgl" },
    "The 3D view needs WebGL, which this browser does not provide; the plots, timeline and events do not."));
  return { setPose() {}, render() {}, scene: { userData: {} }, canvas: null };
}

// ---------------------------------------------------------------- start
async function main() {
  document.getElementById("title").textContent = DATA.mode === "live"
    ? `live: ${DATA.instance} (${DATA.arm.name} arm, ${DATA.station.name} station)`
    : `replay (${DATA.arm.name} arm, ${DATA.station.name} station)`;
  // three.js is an ES module: load it from its embedded text, which works from file:// too.
  const source = document.getElementById("three-src").textContent;
  const url = URL.createObjectURL(new Blob([source], { type: "text/javascript" }));
  const THREE = await import(url);
  probe.webgl = webglAvailable();
  const view = probe.webgl ? buildScene(THREE) : flatView();
  if (view.canvas) {
    const r = view.canvas.getBoundingClientRect();
    probe.canvas = [Math.round(r.left), Math.round(r.top), Math.round(r.width), Math.round(r.height)];
  }
  if (DATA.mode === "live") startLive(view); else startReplay(view);
  probe.ready = true;
  publishProbe();
}
main().catch((e) => reportError(e && e.stack ? e.stack : e));
