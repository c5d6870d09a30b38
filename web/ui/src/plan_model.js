// The plan editor's model: a Gannet plan (docs/plans.md) held as its JSON object, addressed by
// RFC 6901 JSON pointers (the same pointers the checker reports errors at). Pure functions, no
// DOM: unit-tested in node (test/browser/plan_model.test.mjs).

export function escapeToken(t) {
  return String(t).replace(/~/g, "~0").replace(/\//g, "~1");
}

export function parsePointer(ptr) {
  if (ptr === "") return [];
  if (!ptr.startsWith("/")) throw new Error(`not a JSON pointer: ${ptr}`);
  return ptr.slice(1).split("/").map((t) => t.replace(/~1/g, "/").replace(/~0/g, "~"));
}

export function joinPointer(base, ...tokens) {
  return base + tokens.map((t) => "/" + escapeToken(t)).join("");
}

/// The value at `ptr`, or undefined.
export function getAt(doc, ptr) {
  let v = doc;
  for (const t of parsePointer(ptr)) {
    if (v === null || typeof v !== "object") return undefined;
    v = Array.isArray(v) ? v[Number(t)] : v[t];
  }
  return v;
}

/// Sets the value at `ptr` (the parent must exist); undefined deletes an object member.
export function setAt(doc, ptr, value) {
  const tokens = parsePointer(ptr);
  const last = tokens.pop();
  const parent = getAt(doc, tokens.length ? "/" + tokens.map(escapeToken).join("/") : "");
  if (parent === null || typeof parent !== "object") throw new Error(`no parent for ${ptr}`);
  if (Array.isArray(parent)) {
    if (value === undefined) parent.splice(Number(last), 1);
    else parent[Number(last)] = value;
  } else if (value === undefined) {
    delete parent[last];
  } else {
    parent[last] = value;
  }
}

/// Removes an array element or object member at `ptr`.
export function removeAt(doc, ptr) {
  setAt(doc, ptr, undefined);
}

/// The pointer of the array holding the element at `ptr` and the element's index.
export function splitIndex(ptr) {
  const i = ptr.lastIndexOf("/");
  return { list: ptr.slice(0, i), index: Number(ptr.slice(i + 1)) };
}

/// Moves the element at `ptr` by `delta` places within its array; returns its new pointer.
export function moveAt(doc, ptr, delta) {
  const { list, index } = splitIndex(ptr);
  const arr = getAt(doc, list);
  const j = index + delta;
  if (!Array.isArray(arr) || j < 0 || j >= arr.length) return ptr;
  const [item] = arr.splice(index, 1);
  arr.splice(j, 0, item);
  return `${list}/${j}`;
}

export function newPlan(vehicle = "delfim") {
  return { gannet_plan: 1, name: "new-plan", vehicle, steps: [] };
}

/// Every step with its pointer, depth-first (parallel branches and repeat bodies included).
export function walkSteps(plan) {
  const out = [];
  const walk = (list, ptr, depth) => {
    if (!Array.isArray(list)) return;
    list.forEach((s, i) => {
      const p = `${ptr}/${i}`;
      out.push({ step: s, pointer: p, depth });
      if (Array.isArray(s?.parallel)) s.parallel.forEach((b, k) => walk(b, `${p}/parallel/${k}`, depth + 1));
      if (Array.isArray(s?.steps)) walk(s.steps, `${p}/steps`, depth + 1);
    });
  };
  walk(plan.steps, "/steps", 0);
  walk(plan.on_abort, "/on_abort", 0);
  return out;
}

/// An id not used by any step: `${prefix}${n}` with the smallest n >= 1.
export function freshId(plan, prefix) {
  const used = new Set(walkSteps(plan).map((s) => s.step?.id));
  for (let n = 1; ; n++) if (!used.has(`${prefix}${n}`)) return `${prefix}${n}`;
}

const EARTH_RADIUS_M = 6378137.0;
const DEG = 180 / Math.PI;

/// A plan POINT as [n, e] metres: {n, e} as is, {lat, lon} about the plan's origin (flat earth,
/// as the map draws it); null when it cannot be placed.
export function pointNe(plan, p) {
  if (!p || typeof p !== "object") return null;
  if (Number.isFinite(p.n) && Number.isFinite(p.e)) return [p.n, p.e];
  const o = plan.origin;
  if (Number.isFinite(p.lat) && Number.isFinite(p.lon) && o && Number.isFinite(o.lat) && Number.isFinite(o.lon)) {
    const k = Math.cos(o.lat / DEG);
    return [((p.lat - o.lat) / DEG) * EARTH_RADIUS_M, ((p.lon - o.lon) / DEG) * EARTH_RADIUS_M * k];
  }
  return null;
}

/// [n, e] back into a POINT of the same form as `like` ({lat, lon} when it was one).
export function pointFromNe(plan, [n, e], like = null) {
  const o = plan.origin;
  if (like && "lat" in like && o && Number.isFinite(o.lat)) {
    const k = Math.cos(o.lat / DEG);
    return { lat: round(o.lat + (n / EARTH_RADIUS_M) * DEG, 1e-7), lon: round(o.lon + (e / (EARTH_RADIUS_M * k)) * DEG, 1e-7) };
  }
  return { n: round(n, 0.1), e: round(e, 0.1) };
}

function round(v, unit) {
  // Through toFixed: 1.2, not 1.2000000000000002, in the saved plan.
  return Number((Math.round(v / unit) * unit).toFixed(Math.max(0, Math.ceil(-Math.log10(unit)))));
}

/// Every point the editor can drag, with its pointer and what it belongs to:
/// {pointer, ne, role: "to"|"at"|"path"|"area"|"geofence"|"obstacle"|"start"|"target", step}.
export function editablePoints(plan) {
  const out = [];
  const add = (pointer, p, role, step = null) => {
    const ne = pointNe(plan, p);
    if (ne) out.push({ pointer, ne, role, step });
  };
  if (plan.start) add("/start", plan.start, "start");
  (plan.limits?.geofence ?? []).forEach((p, i) => add(`/limits/geofence/${i}`, p, "geofence"));
  (plan.obstacles ?? []).forEach((o, i) => add(`/obstacles/${i}/center`, o?.center, "obstacle"));
  for (const [name, t] of Object.entries(plan.targets ?? {})) add(joinPointer("/targets", name, "start"), t?.start, "target");
  for (const { step, pointer } of walkSteps(plan)) {
    if (!step || typeof step !== "object") continue;
    if (step.to) add(`${pointer}/to`, step.to, "to", pointer);
    if (step.at) add(`${pointer}/at`, step.at, "at", pointer);
    (Array.isArray(step.path) ? step.path : []).forEach((p, i) => add(`${pointer}/path/${i}`, p, "path", pointer));
    (Array.isArray(step.area) ? step.area : []).forEach((p, i) => add(`${pointer}/area/${i}`, p, "area", pointer));
  }
  return out;
}

/// The longest pointer prefix of `ptr` (itself included) for which `has(prefix)` is true: where
/// an error is shown when its exact field has no element (a missing member: its object).
export function nearestPointer(ptr, has) {
  let p = ptr;
  while (true) {
    if (has(p)) return p;
    if (p === "") return null;
    p = p.slice(0, p.lastIndexOf("/"));
  }
}

/// The [n, e] an error's pointer refers to, if it names a point (or a point inside a list).
export function errorPosition(plan, ptr) {
  let p = ptr;
  for (let i = 0; i < 3 && p; i++) {
    const v = getAt(plan, p);
    const ne = pointNe(plan, v);
    if (ne) return ne;
    if (Array.isArray(v) && v.length) {
      const first = pointNe(plan, v[0]);
      if (first) return first;
    }
    // A step's own field (its speed, its id): where the step is on the map.
    if (v && typeof v === "object" && !Array.isArray(v) && (v.do || v.id)) {
      const at = pointNe(plan, v.to ?? v.at ?? (Array.isArray(v.path) ? v.path[0] : null) ?? (Array.isArray(v.area) ? v.area[0] : null));
      if (at) return at;
    }
    p = p.slice(0, p.lastIndexOf("/"));
  }
  return null;
}
