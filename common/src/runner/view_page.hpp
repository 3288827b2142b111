#pragma once
// The live view's page (HTML + JS); served by runner/view.cpp. Plots with dygraphs.
namespace teleop::runner {

inline constexpr const char* kViewPage = R"HTML(<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>teleop view</title>
<link rel="stylesheet" href="/dygraphs/dygraph.min.css">
<script src="/dygraphs/dygraph.min.js"></script>
<style>
 body { font-family: sans-serif; margin: 12px; }
 .g { width: 46%; height: 220px; display: inline-block; margin: 6px 1%; }
 .t { font-size: 13px; font-weight: bold; margin: 4px 1%; }
 #status { font-family: monospace; background: #f4f4f4; padding: 6px; }
 .box { display: inline-block; width: 46%; vertical-align: top; margin: 0 1%; }
</style></head>
<body>
<h2 id="title">teleop view</h2>
<div id="status">connecting...</div>
<div>master rows <span id="count-master">0</span>, slave rows <span id="count-slave">0</span>,
 updates <span id="updates">0</span> (events <span id="events">0</span>), mode <span id="mode">?</span></div>
<div class="box"><div class="t">positions</div><div id="g-pos" class="g" style="width:100%"></div></div>
<div class="box"><div class="t">tracking error |e| (slave - scaled master, same instant)</div><div id="g-err" class="g" style="width:100%"></div></div>
<div class="box"><div class="t">one-way delay [ms] (accepted samples)</div><div id="g-delay" class="g" style="width:100%"></div></div>
<div class="box"><div class="t">RTT at the master [ms]</div><div id="g-rtt" class="g" style="width:100%"></div></div>
<div class="box"><div class="t">node state (0 idle 1 aligning 2 engaged 3 fault 4 safe)</div><div id="g-state" class="g" style="width:100%"></div></div>
<div class="box" id="box-force" style="display:none"><div class="t">force</div><div id="g-force" class="g" style="width:100%"></div></div>
<div class="box"><div class="t">faults and state changes</div><ul id="faults"></ul></div>
<div class="box"><div class="t">emulator</div><pre id="netem">none yet</pre></div>
<pre id="last" style="display:none"></pre>
<pre id="errors" style="color:#b00"></pre>
<script>
"use strict";
window.onerror = (msg, src, line) => { document.getElementById("errors").textContent += msg + " (line " + line + ")\n"; };
window.onunhandledrejection = (e) => { document.getElementById("errors").textContent += "unhandled: " + e.reason + "\n"; };
const STEP = 10;           // every 10th row: 100 Hz per node at 1 kHz
const WINDOW_S = 30;       // seconds shown
let cols = null, traits = {slave_per_master: 1, has_force: false, position_unit: ""};
const rows = {master: [], slave: []};
const since = {master: -1, slave: -1};
let t0 = null, updates = 0, graphs = {};
function ci(name) { return cols.indexOf(name); }
function append(d) {
  if (!cols && d.columns) cols = d.columns;
  for (const who of ["master", "slave"]) {
    const part = d[who];
    if (!part) continue;
    for (const r of part.rows) rows[who].push(r);
    if (part.last_index !== undefined) since[who] = part.last_index;
    document.getElementById("count-" + who).textContent = since[who] + 1;
  }
  if (t0 === null) {
    const a = rows.master.length ? rows.master[0][ci("t_mono_s")] : null;
    const b = rows.slave.length ? rows.slave[0][ci("t_mono_s")] : null;
    if (a !== null || b !== null) t0 = Math.min(a === null ? b : a, b === null ? a : b);
  }
  updates++;
  document.getElementById("updates").textContent = updates;
  const last = {master: rows.master[rows.master.length - 1] || null, slave: rows.slave[rows.slave.length - 1] || null};
  document.getElementById("last").textContent = JSON.stringify({columns: cols, last: last});
}
function series(spec) {
  // spec: [[who, column, scale], ...] -> dygraphs rows [t, s1, s2, ...] merged on time
  const out = [];
  spec.forEach((s, k) => {
    const who = s[0], c = ci(s[1]), sc = s[2] || 1, tc = ci("t_mono_s");
    const src = rows[who];
    for (let i = 0; i < src.length; i++) {
      const v = src[i][c];
      const row = new Array(spec.length + 1).fill(null);
      row[0] = src[i][tc] - t0;
      row[k + 1] = (v === null || !isFinite(v)) ? null : v * sc;
      out.push(row);
    }
  });
  out.sort((a, b) => a[0] - b[0]);
  if (out.length) {
    const tmax = out[out.length - 1][0];
    let i = 0;
    while (i < out.length && out[i][0] < tmax - WINDOW_S) i++;
    return out.slice(i);
  }
  return out;
}
function draw(id, spec, labels) {
  if (!cols || t0 === null) return;
  const data = series(spec);
  if (!data.length) return;
  const opts = {labels: ["t [s]"].concat(labels), connectSeparatedPoints: true, drawPoints: false, legend: "always"};
  if (!graphs[id]) graphs[id] = new Dygraph(document.getElementById(id), data, opts);
  else graphs[id].updateOptions({file: data});
}
function redraw() {
  const u = traits.position_unit ? " [" + traits.position_unit + "]" : "";
  draw("g-pos", [["master", "x0", traits.slave_per_master], ["slave", "x0", 1]], ["master x0 (scaled)" + u, "slave x0" + u]);
  draw("g-err", [["slave", "err", 1]], ["|e|" + u]);
  draw("g-delay", [["slave", "one_way_ms", 1], ["master", "one_way_ms", 1]], ["m2s", "s2m"]);
  draw("g-rtt", [["master", "rtt_ms", 1]], ["rtt"]);
  draw("g-state", [["master", "state", 1], ["slave", "state", 1]], ["master", "slave"]);
  if (traits.has_force) draw("g-force", [["slave", "f0", 1], ["master", traits.master_force_column + "0", 1]],
                             ["slave f0", "master " + traits.master_force_column + "0"]);
}
function showStatus(st) {
  if (st.traits) { traits = st.traits; document.getElementById("box-force").style.display = traits.has_force ? "" : "none"; }
  document.getElementById("title").textContent = "teleop view: " + (st.name || "") + " (" + (traits.scheme || "") + ")";
  document.getElementById("status").textContent = st.line || "";
  const ul = document.getElementById("faults");
  ul.innerHTML = "";
  for (const f of (st.events || [])) {
    const li = document.createElement("li");
    li.textContent = f.t_s.toFixed(3) + " s " + f.node + " " + f.change;
    if (f.fault) li.style.color = "#b00";
    ul.appendChild(li);
  }
  // Live statistics while the emulator runs (relay: DDS topic; link: netem_live.json), its
  // netem.json once it has ended.
  const live = st.netem_live && Object.keys(st.netem_live).length ? st.netem_live : null;
  if (live && !st.netem) {
    let t = "live:\n";
    for (const d of ["m2s", "s2m"]) {
      const x = live[d];
      if (!x) continue;
      t += d + ": received " + x.received + ", dropped " + x.dropped + " (" + (100 * x.loss).toFixed(1) + " %), dup " +
           x.duplicated + ", reordered " + x.reordered + ", released " + x.released +
           (x.delay_mean_ms !== undefined ? ", delay mean " + x.delay_mean_ms.toFixed(2) + " ms, max " + x.delay_max_ms.toFixed(2) + " ms" : "") + "\n";
    }
    document.getElementById("netem").textContent = t;
  } else if (st.netem) {
    document.getElementById("netem").textContent = JSON.stringify(st.netem, null, 1);
  }
  document.getElementById("mode").textContent = (st.finished ? "recorded" : "live") + (st.mode ? " (" + st.mode + ")" : "");
}
async function init() {
  showStatus(await (await fetch("/api/status")).json());
  append(await (await fetch("/api/samples?since_master=-1&since_slave=-1&step=" + STEP)).json());
  redraw();
  // ?frames=N: stop following after N events (a headless browser then sees the network idle).
  const frames = parseInt(new URLSearchParams(location.search).get("frames") || "0");
  let got = 0;
  const es = new EventSource("/events?since_master=" + since.master + "&since_slave=" + since.slave + "&step=" + STEP);
  es.onmessage = (e) => {
    const d = JSON.parse(e.data); append(d.samples); showStatus(d.status); redraw();
    document.getElementById("events").textContent = ++got;
    if (frames && got >= frames) es.close();
  };
}
init();
</script></body></html>
)HTML";

}  // namespace teleop::runner
