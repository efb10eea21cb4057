// racingline report: builds the charts from REPORT (written by racingline.report.html) and runs
// the replay. Plain browser JavaScript, no network.
(function () {
  "use strict";
  const R = REPORT;
  const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
                  "#e377c2"];
  const laps = R.laps;
  const S = R.track.s_m;
  const L = R.track.length_m;
  const kmh = (v) => (v === null ? null : v * 3.6);
  const close = (a) => a.concat([a[0]]);
  const config = { scrollZoom: true, displaylogo: false, responsive: true };
  const color = (i) => COLORS[i % COLORS.length];

  // ---- the map ----------------------------------------------------------------------------
  let vmin = Infinity, vmax = -Infinity;
  laps.forEach((lap) => lap.ch.v_mps.forEach((v) => {
    if (v !== null) { vmin = Math.min(vmin, v * 3.6); vmax = Math.max(vmax, v * 3.6); }
  }));
  const mapTraces = [
    { x: close(R.track.left[0]), y: close(R.track.left[1]), mode: "lines", name: "edge",
      line: { color: "#555", width: 1 }, hoverinfo: "skip", showlegend: false },
    { x: close(R.track.right[0]), y: close(R.track.right[1]), mode: "lines", name: "edge",
      line: { color: "#555", width: 1 }, hoverinfo: "skip", showlegend: false },
    { x: close(R.track.centre[0]), y: close(R.track.centre[1]), mode: "lines",
      name: "centre", line: { color: "#bbb", width: 1, dash: "dot" }, hoverinfo: "skip",
      showlegend: false },
  ];
  laps.forEach((lap, i) => {
    const ch = lap.ch;
    const has = (k) => Array.isArray(ch[k]);
    const custom = S.map((s, k) => [s, kmh(ch.v_mps[k]), ch.offset_m[k],
      has("gear") ? ch.gear[k] : null, has("throttle") ? ch.throttle[k] : null,
      has("brake") ? ch.brake[k] : null, lap.t[k]]);
    let hover = "<b>" + lap.name + "</b><br>s %{customdata[0]:.0f} m<br>" +
      "%{customdata[1]:.1f} km/h<br>offset %{customdata[2]:.2f} m<br>t %{customdata[6]:.2f} s";
    if (has("gear")) {
      hover += "<br>gear %{customdata[3]}<br>throttle %{customdata[4]:.2f}" +
        "<br>brake %{customdata[5]:.2f}";
    }
    mapTraces.push({
      x: close(lap.x), y: close(lap.y), mode: "lines+markers", name: lap.name,
      line: { color: color(i), width: 1 },
      marker: { size: 4, color: close(ch.v_mps.map(kmh)), colorscale: "Jet", cmin: vmin,
                cmax: vmax, showscale: i === 0,
                colorbar: { title: { text: "km/h" }, len: 0.5, thickness: 12 } },
      customdata: close(custom), hovertemplate: hover + "<extra></extra>",
    });
  });
  mapTraces.push({ x: R.corners.map((c) => c.x), y: R.corners.map((c) => c.y), mode: "text",
    text: R.corners.map((c) => c.name), textfont: { size: 11, color: "#000" },
    hoverinfo: "skip", showlegend: false, name: "corners" });
  const CAR = mapTraces.length;
  mapTraces.push({ x: [null], y: [null], mode: "markers", name: "car", showlegend: false,
    hoverinfo: "skip",
    marker: { size: 18, symbol: "arrow", angle: 0, color: "#000",
              line: { color: "#fff", width: 1 } } });
  Plotly.newPlot("map", mapTraces, {
    xaxis: { scaleanchor: "y", scaleratio: 1, showgrid: false, zeroline: false,
             title: { text: "x (m)" } },
    yaxis: { showgrid: false, zeroline: false, title: { text: "y (m)" } },
    dragmode: "pan", hovermode: "closest", margin: { l: 50, r: 10, t: 10, b: 40 },
    legend: { orientation: "h", y: -0.12 },
  }, config);

  // ---- traces against distance --------------------------------------------------------------
  const selA = document.getElementById("cmp-a");
  const selB = document.getElementById("cmp-b");
  laps.forEach((lap, i) => {
    selA.add(new Option(lap.name, i));
    selB.add(new Option(lap.name, i));
  });
  const best = laps.reduce((b, lap, i) => (lap.lap_time_s < laps[b].lap_time_s ? i : b), 0);
  selA.value = String(R.pair ? R.pair[0] : best);
  selB.value = String(R.pair ? R.pair[1] : (laps.length > 1 ? (best === 0 ? 1 : 0) : 0));

  function traceData() {
    const a = Number(selA.value);
    const out = [];
    laps.forEach((lap, i) => {
      const common = { x: S, name: lap.name, legendgroup: lap.name, mode: "lines",
                       line: { color: color(i), width: 1.3 } };
      out.push(Object.assign({}, common, { y: lap.ch.v_mps.map(kmh), yaxis: "y",
        hovertemplate: "%{y:.1f} km/h" }));
      out.push(Object.assign({}, common, { y: lap.ch.ax_g, yaxis: "y2", showlegend: false,
        hovertemplate: "%{y:.2f} g" }));
      out.push(Object.assign({}, common, { y: lap.ch.ay_g, yaxis: "y3", showlegend: false,
        hovertemplate: "%{y:.2f} g" }));
      out.push(Object.assign({}, common, { y: lap.t.map((t, k) => t - laps[a].t[k]),
        yaxis: "y4", showlegend: false, hovertemplate: "%{y:+.3f} s" }));
    });
    return out;
  }
  const cursor = { type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1,
                   line: { color: "#000", width: 1, dash: "dot" }, visible: false };
  const sectorShapes = R.corners.map((c) => ({ type: "line", xref: "x", yref: "paper",
    x0: c.sector_start_m, x1: c.sector_start_m, y0: 0, y1: 1,
    line: { color: "#ddd", width: 1 } }));
  const traceLayout = {
    hovermode: "x unified", margin: { l: 70, r: 10, t: 14, b: 40 },
    legend: { orientation: "h", y: -0.16 },
    xaxis: { title: { text: "distance along the track (m)" }, range: [0, L], anchor: "y4" },
    yaxis: { domain: [0.58, 1], title: { text: "km/h" } },
    yaxis2: { domain: [0.40, 0.55], title: { text: "a_x (g)" } },
    yaxis3: { domain: [0.22, 0.37], title: { text: "a_y (g)" } },
    yaxis4: { domain: [0, 0.19], title: { text: "Δt (s)" } },
    shapes: [cursor].concat(sectorShapes),
    annotations: R.corners.map((c) => ({ x: c.s_apex_m, y: 1, xref: "x", yref: "paper",
      text: c.name, showarrow: false, font: { size: 10, color: "#666" }, yanchor: "bottom" })),
  };
  Plotly.newPlot("traces", traceData(), traceLayout, config);

  // ---- lap table and g-g ----------------------------------------------------------------------
  const lt = document.getElementById("laps-table");
  lt.innerHTML = "<tr><th>lap</th><th>kind</th><th>time (s)</th><th>to best (s)</th></tr>" +
    laps.map((lap, i) => "<tr><td><span class='swatch' style='background:" + color(i) +
      "'></span>" + lap.name + "</td><td>" + lap.kind + "</td><td>" +
      lap.lap_time_s.toFixed(3) + "</td><td>" +
      (lap.lap_time_s - laps[best].lap_time_s).toFixed(3) + "</td></tr>").join("");
  Plotly.newPlot("gg", laps.map((lap, i) => ({ x: lap.ch.ay_g, y: lap.ch.ax_g, mode: "markers",
    name: lap.name, marker: { size: 3, color: color(i) },
    hovertemplate: "a_y %{x:.2f} g, a_x %{y:.2f} g<extra>" + lap.name + "</extra>" })), {
    xaxis: { title: { text: "lateral (g)" }, zeroline: true, scaleanchor: "y", scaleratio: 1 },
    yaxis: { title: { text: "longitudinal (g)" }, zeroline: true },
    margin: { l: 50, r: 10, t: 10, b: 40 }, showlegend: false,
  }, config);

  // ---- time per corner between two laps ----------------------------------------------------
  function sectorTable() {
    const a = laps[Number(selA.value)], b = laps[Number(selB.value)];
    const diffs = R.corners.map((c, k) => b.sectors_s[k] - a.sectors_s[k]);
    const worst = diffs.map((d, k) => k).filter((k) => diffs[k] > 0.0005)
      .sort((i, j) => diffs[j] - diffs[i]).slice(0, 3);
    document.getElementById("sector-worst").textContent = worst.length
      ? b.name + " loses most in " + worst.map((k) => R.corners[k].name + " (+" +
        diffs[k].toFixed(3) + " s)").join(", ") + " against " + a.name
      : b.name + " loses in no corner against " + a.name;
    const rows = R.corners.map((c, k) => {
      const d = diffs[k];
      const cls = worst.includes(k) ? "loss worst" : (d > 0.0005 ? "loss" :
        (d < -0.0005 ? "gain" : ""));
      return "<tr><td>" + c.name + " (" + c.direction + ", " + c.sector_start_m.toFixed(0) +
        "-" + c.sector_end_m.toFixed(0) + " m)</td><td>" + a.sectors_s[k].toFixed(3) +
        "</td><td>" + b.sectors_s[k].toFixed(3) + "</td><td class='" + cls + "'>" +
        (d >= 0 ? "+" : "") + d.toFixed(3) + "</td></tr>";
    });
    const total = b.lap_time_s - a.lap_time_s;
    document.getElementById("sector-table").innerHTML =
      "<tr><th>corner (sector)</th><th>" + a.name + " (s)</th><th>" + b.name +
      " (s)</th><th>difference (s)</th></tr>" + rows.join("") +
      "<tr><td><b>lap</b></td><td>" + a.lap_time_s.toFixed(3) + "</td><td>" +
      b.lap_time_s.toFixed(3) + "</td><td><b>" + (total >= 0 ? "+" : "") + total.toFixed(3) +
      "</b></td></tr>";
  }
  selA.addEventListener("change", () => {
    Plotly.react("traces", traceData(), traceLayout, config);
    sectorTable();
  });
  selB.addEventListener("change", sectorTable);
  sectorTable();

  // ---- replay -----------------------------------------------------------------------------
  const withReplay = laps.map((lap, i) => i).filter((i) => laps[i].replay);
  const selR = document.getElementById("replay-lap");
  const slider = document.getElementById("replay-slider");
  const play = document.getElementById("replay-play");
  const speed = document.getElementById("replay-speed");
  const label = document.getElementById("replay-time");
  const state = { lap: null, frame: 0, playing: false, last: null, t: 0 };
  if (withReplay.length === 0) {
    document.getElementById("replay-controls").style.display = "none";
  }
  withReplay.forEach((i) => selR.add(new Option(laps[i].name, i)));

  function setFrame(k) {
    if (state.lap === null) return;
    const rp = laps[state.lap].replay;
    k = Math.max(0, Math.min(rp.t_s.length - 1, Math.round(k)));
    state.frame = k;
    state.t = rp.t_s[k];
    slider.value = String(k);
    const angle = 90 - rp.yaw_rad[k] * 180 / Math.PI;
    Plotly.restyle("map", { x: [[rp.x_m[k]]], y: [[rp.y_m[k]]], "marker.angle": [angle] }, [CAR]);
    Plotly.relayout("traces", { "shapes[0].x0": rp.s_m[k], "shapes[0].x1": rp.s_m[k],
                                "shapes[0].visible": true });
    label.textContent = rp.t_s[k].toFixed(2) + " s, " + (rp.v_mps[k] * 3.6).toFixed(0) +
      " km/h, s " + rp.s_m[k].toFixed(0) + " m";
  }
  function chooseLap(i) {
    state.lap = i;
    slider.max = String(laps[i].replay.t_s.length - 1);
    setFrame(0);
  }
  function tick(now) {
    if (!state.playing) return;
    const rp = laps[state.lap].replay;
    if (state.last !== null) {
      state.t += (now - state.last) / 1000 * Number(speed.value);
    }
    state.last = now;
    let k = state.frame;
    while (k < rp.t_s.length - 1 && rp.t_s[k + 1] <= state.t) k++;
    if (k >= rp.t_s.length - 1) { state.t = 0; k = 0; }
    const t = state.t;
    setFrame(k);
    state.t = t;
    window.setTimeout(() => window.requestAnimationFrame(tick), 40);
  }
  play.addEventListener("click", () => {
    state.playing = !state.playing;
    play.textContent = state.playing ? "Pause" : "Play";
    state.last = null;
    if (state.playing) window.requestAnimationFrame(tick);
  });
  slider.addEventListener("input", () => setFrame(Number(slider.value)));
  selR.addEventListener("change", () => chooseLap(Number(selR.value)));
  if (withReplay.length) chooseLap(withReplay[0]);

  // ---- a 3-D track's road: height and banking against distance --------------------------
  if (R.road) {
    document.getElementById("road-section").hidden = false;
    Plotly.newPlot("road", [
      { x: S, y: R.road.z_m, name: "height (m)", mode: "lines", line: { color: "#2ca02c" },
        customdata: R.road.slope_pct, hovertemplate: "%{y:.1f} m, slope %{customdata:.1f} %" },
      { x: S, y: R.road.banking_deg, name: "banking (deg, left edge up +)", mode: "lines",
        yaxis: "y2", line: { color: "#9467bd" }, hovertemplate: "%{y:.1f} deg" },
    ], {
      hovermode: "x unified", margin: { l: 60, r: 60, t: 10, b: 40 },
      legend: { orientation: "h", y: -0.25 },
      xaxis: { title: { text: "distance along the track (m)" }, range: [0, L] },
      yaxis: { title: { text: "height above the lowest point (m)" } },
      yaxis2: { title: { text: "banking (deg)" }, overlaying: "y", side: "right" },
    }, config);
  }

  // for tests and the console
  window.racingline = { setFrame: setFrame, state: state, carTrace: CAR, data: R };
})();
