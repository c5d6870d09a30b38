// Progress and ETA of the current step, estimated in the browser: the API reports them for the
// whole mission only (docs/api.md /api/status). For a step with a path in the plan geometry
// the vehicle's estimated position is projected onto that path — searching forward from the
// last projection, so parallel survey lines do not make it jump — and the rest of the path is
// divided by the step's planned speed. A step with a `duration_s` (station keeping) uses the
// time since it started. Anything else: unknown.

export class StepProgress {
  constructor() {
    this.reset(null, null);
  }

  /// geometry: GEOMETRY of /api/plans/{id}; plan: the plan JSON.
  reset(geometry, plan) {
    this.geometry = geometry;
    this.plan = plan;
    this.cursor = new Map(); // step id -> {seg, s}: last projection along its path
    this.paths = new Map();
    for (const p of geometry?.paths ?? []) {
      if (!p.points || p.points.length < 2) continue;
      const cum = [0];
      for (let i = 1; i < p.points.length; i++) {
        const [a, b] = [p.points[i - 1], p.points[i]];
        cum.push(cum[i - 1] + Math.hypot(b[0] - a[0], b[1] - a[1]));
      }
      if (!this.paths.has(p.step)) this.paths.set(p.step, { points: p.points, cum, total: cum[cum.length - 1] });
    }
  }

  /// Forgets the projections (a new run of the same plan).
  restart() {
    this.cursor.clear();
  }

  /// {pct, eta_s} or null when it cannot tell. pos: {n, e}; elapsed_s: time in the step.
  estimate(stepId, pos, elapsed_s, speed_mps) {
    if (!stepId) return null;
    const spec = findStep(this.plan?.steps, stepId);
    const path = this.paths.get(stepId);
    if (path && path.total > 0 && pos && Number.isFinite(pos.n) && Number.isFinite(pos.e)) {
      const s = this.project(stepId, path, [pos.n, pos.e]);
      const speed = Number(spec?.speed_mps) > 0 ? Number(spec.speed_mps) : Math.max(0.1, Number(speed_mps) || 0);
      return { pct: (100 * s) / path.total, eta_s: (path.total - s) / speed, how: "path" };
    }
    const duration = Number(spec?.duration_s);
    if (duration > 0 && Number.isFinite(elapsed_s)) {
      const t = Math.min(duration, Math.max(0, elapsed_s));
      return { pct: (100 * t) / duration, eta_s: duration - t, how: "duration" };
    }
    return null;
  }

  project(stepId, path, p) {
    const known = this.cursor.get(stepId);
    const c = known ?? { seg: 0, s: 0 };
    const { points, cum } = path;
    let best = { d: Infinity, seg: c.seg, s: c.s };
    // Forward window: up to 400 m of path beyond the last projection; the whole path the
    // first time (a page loaded in the middle of a step).
    const horizon = known ? c.s + 400 : Infinity;
    for (let i = c.seg; i < points.length - 1 && cum[i] <= horizon; i++) {
      const [a, b] = [points[i], points[i + 1]];
      const dx = b[0] - a[0], dy = b[1] - a[1];
      const len2 = dx * dx + dy * dy;
      const u = len2 > 0 ? Math.min(1, Math.max(0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2)) : 0;
      const d = Math.hypot(a[0] + u * dx - p[0], a[1] + u * dy - p[1]);
      if (d < best.d) best = { d, seg: i, s: cum[i] + u * Math.sqrt(len2) };
    }
    if (best.s < c.s) best.s = c.s; // never go backwards
    this.cursor.set(stepId, { seg: best.seg, s: best.s });
    return best.s;
  }
}

/// The step object with this id anywhere in the plan (parallel branches, repeat bodies).
function findStep(node, id) {
  if (Array.isArray(node)) {
    for (const n of node) {
      const f = findStep(n, id);
      if (f) return f;
    }
  } else if (node && typeof node === "object") {
    if (node.id === id && typeof node.do === "string") return node;
    for (const v of Object.values(node)) {
      if (v && typeof v === "object") {
        const f = findStep(v, id);
        if (f) return f;
      }
    }
  }
  return null;
}
