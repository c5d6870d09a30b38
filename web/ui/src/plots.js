// Time plots of the telemetry (uPlot): speed, heading, cross-track error, thruster commands.
// x is mission time in seconds. Samples are buffered and the charts redrawn at most twice a
// second; the buffer keeps the most recent MAX_POINTS samples.
import uPlot from "uplot";

const MAX_POINTS = 10000;
const REDRAW_MS = 500;

const SPECS = [
  { id: "plot-speed", series: [["est", "#0050b3"], ["true", "#b35900"]], unit: "m/s" },
  { id: "plot-heading", series: [["est", "#0050b3"], ["true", "#b35900"]], unit: "°", range: [0, 360] },
  { id: "plot-xtrack", series: [["cross-track", "#8a1538"]], unit: "m" },
  { id: "plot-thrust", series: [["port", "#c00000"], ["stbd", "#006b2e"]], unit: "N" },
];

export class Plots {
  constructor() {
    this.t = [];
    this.cols = SPECS.map((s) => s.series.map(() => []));
    this.lastHeading = [];
    this.charts = [];
    this.dirty = false;
    this.timer = null;
    for (const spec of SPECS) {
      const el = document.getElementById(spec.id);
      const opts = {
        width: Math.max(200, el.clientWidth || 300),
        height: 150,
        scales: { x: { time: false }, y: spec.range ? { range: spec.range } : { auto: true } },
        axes: [
          { stroke: "#111", grid: { stroke: "#d0d0d0" }, label: "t (s)", labelSize: 18, size: 36 },
          { stroke: "#111", grid: { stroke: "#d0d0d0" }, size: 46 },
        ],
        legend: { show: true, live: true },
        cursor: { drag: { x: true, y: false } },
        series: [{ label: "t", value: (u, v) => (v == null ? "—" : v.toFixed(1)) },
          ...spec.series.map(([label, stroke]) => ({
            label, stroke, width: 2,
            value: (u, v) => (v == null ? "—" : `${v.toFixed(2)} ${spec.unit}`),
          }))],
      };
      this.charts.push(new uPlot(opts, [[], ...spec.series.map(() => [])], el));
    }
    this.resizeObserver = new ResizeObserver(() => this.resize());
    for (const spec of SPECS) this.resizeObserver.observe(document.getElementById(spec.id));
  }

  resize() {
    SPECS.forEach((spec, i) => {
      const el = document.getElementById(spec.id);
      const w = Math.max(200, el.clientWidth);
      if (Math.abs(this.charts[i].width - w) > 4) this.charts[i].setSize({ width: w, height: 150 });
    });
  }

  clear() {
    this.t = [];
    this.lastHeading = [];
    this.cols = SPECS.map((s) => s.series.map(() => []));
    this.flush();
  }

  /// One TELEMETRY object (docs/api.md); `quiet` defers the redraw (bulk history load).
  add(m, quiet = false) {
    if (!Number.isFinite(m.t)) return;
    const last = this.t[this.t.length - 1];
    if (last !== undefined && m.t <= last) return; // replayed or out of order
    const est = m.est ?? {};
    const tru = m.true ?? null;
    const cmd = m.cmd ?? {};
    const num = (v) => (Number.isFinite(v) ? v : null);
    this.t.push(m.t);
    const rows = [
      [num(est.speed_mps), tru ? num(tru.speed_mps) : null],
      [num(est.heading_deg), tru ? num(tru.heading_deg) : null],
      [num(m.cross_track_m)],
      [num(cmd.port_n), num(cmd.stbd_n)],
    ];
    // Heading wraps at 0/360: break the line there instead of drawing a vertical stroke.
    rows[1].forEach((v, j) => {
      if (v !== null && Math.abs(v - (this.lastHeading[j] ?? v)) > 180) rows[1][j] = null;
      if (v !== null) this.lastHeading[j] = v;
    });
    rows.forEach((r, i) => r.forEach((v, j) => this.cols[i][j].push(v)));
    if (this.t.length > MAX_POINTS) {
      const drop = this.t.length - MAX_POINTS;
      this.t.splice(0, drop);
      for (const c of this.cols) for (const s of c) s.splice(0, drop);
    }
    this.dirty = true;
    if (!quiet) this.schedule();
  }

  schedule() {
    if (this.timer) return;
    this.timer = setTimeout(() => {
      this.timer = null;
      if (this.dirty) this.flush();
    }, REDRAW_MS);
  }

  flush() {
    this.dirty = false;
    this.charts.forEach((c, i) => c.setData([this.t, ...this.cols[i]]));
    document.querySelector(".plots")?.setAttribute("data-samples", String(this.t.length));
  }
}
