// The Plan editor tab: a plan edited on the map and in a step list whose parameter forms are
// generated from GET /api/primitives (the registry's schemas: units, ranges, choices), checked
// live by a debounced POST /api/plans/check (errors at their field and on the map; the survey
// lines drawn are the server's own geometry), then saved, uploaded or started.
import L from "leaflet";
import {
  editablePoints, errorPosition, freshId, getAt, moveAt, nearestPointer, newPlan, pointFromNe, pointNe,
  removeAt, setAt, splitIndex, walkSteps,
} from "./plan_model.js";
import { el, fmtDuration } from "./util.js";

const CHECK_DEBOUNCE_MS = 400;
const DEFAULT_SPEED_MPS = 1.0;

/// Map tools: what a click on the map does.
const TOOLS = [
  ["goto", "Goto", "Click: add a goto step to the point"],
  ["path", "Path", "Click: add a waypoint to the selected follow_path (or start a new one)"],
  ["survey", "Survey area", "Click: add a vertex to the selected survey_grid's area (or start a new survey)"],
  ["station_keep", "Station", "Click: add a station_keep step at the point"],
  ["geofence", "Geofence", "Click: add a geofence vertex"],
  ["obstacle", "Obstacle", "Click: add an obstacle (radius in its row below)"],
  ["target", "Target", "Click: add a moving target's start (for dock and intercept)"],
  ["start", "Start", "Click: set where the vehicle starts"],
];

const POINT_STYLE = {
  to: "#00607a", at: "#6a1b9a", path: "#00796b", area: "#5d6b00", geofence: "#b00020", obstacle: "#8d4b00",
  start: "#1a1a1a", target: "#ad1457",
};

export class PlanEditor {
  /// app: {api(), map (MissionMap), token(), onUploaded(id, report), start(planId), restoreMap()}.
  constructor(panel, app) {
    this.panel = panel;
    this.app = app;
    this.plan = null;
    this.primitives = null;
    this.tool = null;
    this.selected = null; // pointer of the selected step
    this.pickPointer = null; // a Point field waiting for a click on the map
    this.report = null;
    this.geometry = null;
    this.checkSeq = 0;
    this.active = false;
    this.layer = null;
    this.build();
    app.map.onRecreate.push(() => this.attachLayer());
  }

  // ---- layout ----------------------------------------------------------------------------

  build() {
    const b = (id, text, attrs = {}) => el("button", { type: "button", id, "data-testid": id, ...attrs }, text);
    this.fileInput = el("input", { type: "file", id: "ed-file", "data-testid": "ed-file", accept: ".json,.plan,application/json" });
    this.storedSelect = el("select", { id: "ed-stored", "data-testid": "ed-stored", "aria-label": "Open a plan stored on the vehicle" },
      el("option", { value: "" }, "Open stored…"));
    const toolbar = el("div", { class: "ed-tools", role: "toolbar", "aria-label": "Map tools" },
      el("span", {}, "Map:"),
      ...TOOLS.map(([tool, label, title]) =>
        b(`ed-tool-${tool}`, label, { "data-tool": tool, title, "aria-pressed": "false", class: "tool" })));
    this.verdict = el("div", { id: "ed-verdict", "data-testid": "ed-verdict", class: "ed-verdict", "aria-live": "polite" }, "No plan: press New or open one.");
    this.planFields = el("div", { class: "ed-plan-fields", id: "ed-plan-fields" });
    this.stepList = el("div", { class: "ed-steps", id: "ed-steps", "data-testid": "ed-steps" });
    this.kindSelect = el("select", { id: "ed-add-kind", "data-testid": "ed-add-kind", "aria-label": "Kind of step to add" });
    this.extras = el("div", { class: "ed-extras", id: "ed-extras" });
    this.issues = el("div", { class: "ed-issues", id: "ed-issues", "data-testid": "ed-issues" });
    this.result = el("div", { class: "ed-result", id: "ed-result", "data-testid": "ed-result", role: "status" });
    this.panel.replaceChildren(
      el("div", { class: "plan-tools" },
        b("ed-new", "New"),
        el("label", { class: "file" }, "Open file", this.fileInput),
        this.storedSelect,
        b("ed-save", "Save"),
        b("ed-upload", "Upload", { class: "primary" }),
        b("ed-start", "Upload & start")),
      this.result,
      toolbar,
      this.verdict,
      this.planFields,
      el("h3", {}, "Steps"),
      el("div", { class: "ed-add" },
        this.kindSelect,
        b("ed-add-step", "Add step"),
        b("ed-add-parallel", "Add parallel"),
        b("ed-add-repeat", "Add repeat")),
      this.stepList,
      this.extras,
      el("h3", {}, "Check"),
      this.issues);
    const $ = (id) => this.panel.querySelector(`#${id}`);
    $("ed-new").addEventListener("click", () => this.load(newPlan(this.vehicleName()), "new plan"));
    this.fileInput.addEventListener("change", (e) => this.openFile(e.target.files?.[0]));
    this.storedSelect.addEventListener("change", () => this.openStored(this.storedSelect.value));
    this.storedSelect.addEventListener("focus", () => this.refreshStored());
    $("ed-save").addEventListener("click", () => this.save());
    $("ed-upload").addEventListener("click", () => this.upload(false));
    $("ed-start").addEventListener("click", () => this.upload(true));
    $("ed-add-step").addEventListener("click", () => this.addStep(this.kindSelect.value));
    $("ed-add-parallel").addEventListener("click", () =>
      this.insertStep({ id: freshId(this.plan, "par"), parallel: [[], []] }));
    $("ed-add-repeat").addEventListener("click", () =>
      this.insertStep({ id: freshId(this.plan, "rep"), repeat: 2, steps: [] }));
    for (const btn of toolbar.querySelectorAll("button[data-tool]"))
      btn.addEventListener("click", () => this.setTool(this.tool === btn.dataset.tool ? null : btn.dataset.tool));
  }

  vehicleName() {
    return this.app.vehicleName?.() || "delfim";
  }

  async ensurePrimitives() {
    if (this.primitives) return;
    const body = await this.app.api().get("/primitives");
    this.primitives = new Map((body?.primitives ?? []).map((k) => [k.name, k]));
    this.kindSelect.replaceChildren(...[...this.primitives.values()].map((k) =>
      el("option", { value: k.name, title: k.description }, k.name)));
  }

  /// Called when the tab opens / closes.
  async activate() {
    this.active = true;
    this.attachLayer();
    try {
      await this.ensurePrimitives();
    } catch (e) {
      this.say("error", `Cannot read the primitives' schemas: ${e.describe?.() ?? e}`);
    }
    this.refreshStored();
    if (this.plan) {
      this.app.map.setGeometry(this.geometry, { fit: false });
      this.drawPoints();
    }
  }

  deactivate() {
    this.active = false;
    this.setTool(null);
    this.layer?.remove();
  }

  attachLayer() {
    const m = this.app.map.map;
    if (!this.active) return;
    if (this.layer && this.layerMap === m) {
      if (!m.hasLayer(this.layer)) this.layer.addTo(m);
    } else {
      this.layer = L.layerGroup().addTo(m);
      this.layerMap = m;
      m.on("click", (e) => this.onMapClick(e));
    }
    this.drawPoints();
  }

  say(kind, text) {
    this.result.dataset.state = kind;
    this.result.textContent = text;
  }

  // ---- opening and saving ----------------------------------------------------------------

  async refreshStored() {
    try {
      const body = await this.app.api().plans();
      const plans = [...(body?.plans ?? [])].reverse();
      this.storedSelect.replaceChildren(el("option", { value: "" }, "Open stored…"),
        ...plans.map((p) => el("option", { value: p.plan_id }, `${p.name} · ${p.plan_id.slice(0, 8)}`)));
    } catch {
      // Reads refused or the link is down: the list stays as it was.
    }
  }

  async openStored(id) {
    if (!id) return;
    try {
      const body = await this.app.api().plan(id);
      this.load(body.plan, `stored plan ${id.slice(0, 12)}`);
    } catch (e) {
      this.say("error", `Cannot open plan ${id}: ${e.describe?.() ?? e}`);
    }
    this.storedSelect.value = "";
  }

  async openFile(file) {
    if (!file) return;
    const text = await file.text();
    this.fileInput.value = "";
    let doc;
    try {
      doc = JSON.parse(text);
    } catch (e) {
      this.say("error", `${file.name}: not JSON: ${e.message}`);
      return;
    }
    if (doc?.fileType === "Plan") {
      // A QGroundControl plan: converted by the vehicle (POST /api/plans/import).
      try {
        const name = file.name.replace(/\.plan$/i, "");
        const { body } = await this.app.api().request("POST", `/plans/import?name=${encodeURIComponent(name)}`, text);
        this.load(body.plan, `${file.name} (QGroundControl)`);
        if (body.warnings?.length) {
          // What had no equivalent, each at its pointer in the .plan (nothing is dropped silently).
          this.say("warn", `Imported ${file.name} from QGroundControl with ${body.warnings.length} warning(s):`);
          this.result.append(el("ul", { class: "issues", "data-testid": "ed-import-warnings" },
            ...body.warnings.map((w) => el("li", { "data-pointer-qgc": w.pointer, "data-code": w.code },
              el("code", {}, w.pointer), " ", w.message))));
        }
      } catch (e) {
        const details = (e.details ?? []).map((d) => `${d.pointer} ${d.message}`).join("; ");
        this.say("error", `${file.name}: ${e.describe?.() ?? e}${details ? `: ${details}` : ""}`);
      }
      return;
    }
    this.load(doc, file.name);
  }

  load(plan, what) {
    if (!plan || typeof plan !== "object" || Array.isArray(plan)) {
      this.say("error", `${what}: not a plan object`);
      return;
    }
    this.plan = structuredClone(plan);
    if (!Array.isArray(this.plan.steps)) this.plan.steps = [];
    this.selected = null;
    this.report = null;
    this.geometry = null;
    this.say("info", `Editing ${what}.`);
    this.renderAll();
    this.app.map.setGeometry(null, { fit: false });
    this.check(true);
  }

  text() {
    return JSON.stringify(this.plan, null, 2) + "\n";
  }

  save() {
    if (!this.plan) return;
    const blob = new Blob([this.text()], { type: "application/json" });
    const a = el("a", { href: URL.createObjectURL(blob), download: `${this.plan.name || "plan"}.json` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
    this.say("ok", `Saved ${a.download}.`);
  }

  async upload(thenStart) {
    if (!this.plan) return;
    try {
      const { body } = await this.app.api().uploadPlan(this.text());
      this.say("ok", `Plan uploaded: ${body.plan_id}${thenStart ? "; starting…" : ""}`);
      this.result.dataset.planId = body.plan_id;
      await this.app.onUploaded(body.plan_id, body.report);
      await this.refreshStored();
      if (thenStart) await this.app.start(body.plan_id);
    } catch (e) {
      this.say("error", e.describe?.() ?? String(e));
    }
  }

  // ---- edits -----------------------------------------------------------------------------

  changed({ structure = false } = {}) {
    if (structure) this.renderAll();
    else this.drawPoints();
    this.check();
  }

  /// The list a new step goes into: the selected step's list (after it), else the main steps.
  insertStep(step) {
    if (!this.plan) this.load(newPlan(this.vehicleName()), "new plan");
    let list = "/steps", index = this.plan.steps.length;
    if (this.selected && getAt(this.plan, this.selected)) {
      const s = splitIndex(this.selected);
      list = s.list;
      index = s.index + 1;
    }
    getAt(this.plan, list).splice(index, 0, step);
    this.selected = `${list}/${index}`;
    this.changed({ structure: true });
    return this.selected;
  }

  addStep(kind, at = null) {
    const k = this.primitives?.get(kind);
    if (!k) return null;
    const step = { id: freshId(this.plan ?? newPlan(), kind.replace(/_.*/, "")), do: kind };
    for (const p of k.params) {
      if (!p.required) continue;
      if (p.kind === "number" || p.kind === "integer") {
        step[p.name] = p.name === "speed_mps" ? DEFAULT_SPEED_MPS : p.name === "spacing_m" ? 20 : p.name === "duration_s" ? 60 : (p.min ?? 0);
      } else if (p.kind === "point") {
        step[p.name] = at ? pointFromNe(this.plan ?? {}, at) : { n: 0, e: 0 };
      } else if (p.kind === "point_list") {
        step[p.name] = at ? [pointFromNe(this.plan ?? {}, at)] : [];
      } else if (p.kind === "choice") {
        step[p.name] = p.choices[0];
      } else if (p.kind === "target") {
        step[p.name] = Object.keys(this.plan?.targets ?? {})[0] ?? "";
      } else {
        step[p.name] = "";
      }
    }
    return this.insertStep(step);
  }

  setTool(tool) {
    this.tool = tool;
    this.pickPointer = null;
    for (const btn of this.panel.querySelectorAll("button[data-tool]")) btn.setAttribute("aria-pressed", String(btn.dataset.tool === tool));
    this.app.map.el.dataset.editTool = tool ?? "";
  }

  onMapClick(e) {
    if (!this.active || !this.plan) return;
    const ne = this.app.map.proj.toNed(e.latlng);
    if (this.pickPointer) {
      const old = getAt(this.plan, this.pickPointer);
      setAt(this.plan, this.pickPointer, pointFromNe(this.plan, ne, old));
      this.pickPointer = null;
      this.changed({ structure: true });
      return;
    }
    const sel = this.selected ? getAt(this.plan, this.selected) : null;
    const P = (like) => pointFromNe(this.plan, ne, like);
    switch (this.tool) {
      case "goto":
      case "station_keep":
        this.addStep(this.tool, ne);
        break;
      case "path":
        if (sel?.do === "follow_path" && Array.isArray(sel.path)) {
          sel.path.push(P(sel.path[0]));
          this.changed({ structure: true });
        } else {
          this.addStep("follow_path", ne);
        }
        break;
      case "survey":
        if (sel?.do === "survey_grid" && Array.isArray(sel.area)) {
          sel.area.push(P(sel.area[0]));
          this.changed({ structure: true });
        } else {
          this.addStep("survey_grid", ne);
        }
        break;
      case "geofence":
        this.plan.limits ??= {};
        this.plan.limits.geofence ??= [];
        this.plan.limits.geofence.push(P(this.plan.limits.geofence[0]));
        this.changed({ structure: true });
        break;
      case "obstacle":
        this.plan.obstacles ??= [];
        this.plan.obstacles.push({ center: P(null), radius_m: 10 });
        this.changed({ structure: true });
        break;
      case "target": {
        this.plan.targets ??= {};
        let n = 1;
        while (`target${n}` in this.plan.targets) n++;
        this.plan.targets[`target${n}`] = { start: P(null), heading_deg: 0, speed_mps: 0.5 };
        this.changed({ structure: true });
        break;
      }
      case "start":
        this.plan.start = P(null);
        this.changed({ structure: true });
        break;
      default:
        break;
    }
  }

  /// Right-click on a point: delete the vertex, or the step/obstacle/target it belongs to.
  deletePoint(pt) {
    const ptr = pt.pointer;
    switch (pt.role) {
      case "path":
      case "area":
      case "geofence":
        removeAt(this.plan, ptr);
        if (pt.role === "geofence" && !this.plan.limits.geofence.length) delete this.plan.limits.geofence;
        break;
      case "to":
      case "at":
        removeAt(this.plan, pt.step);
        if (this.selected === pt.step) this.selected = null;
        break;
      case "obstacle":
        removeAt(this.plan, ptr.replace(/\/center$/, ""));
        if (!this.plan.obstacles.length) delete this.plan.obstacles;
        break;
      case "target":
        removeAt(this.plan, ptr.replace(/\/start$/, ""));
        break;
      case "start":
        delete this.plan.start;
        break;
      default:
        return;
    }
    this.changed({ structure: true });
  }

  // ---- the map ---------------------------------------------------------------------------

  drawPoints() {
    if (!this.layer || !this.active) return;
    this.layer.clearLayers();
    if (!this.plan) return;
    const P = this.app.map.proj.toLatLng;
    const points = editablePoints(this.plan);
    // Outline what is being drawn (the server's geometry, with survey lines, follows the check).
    const groups = new Map();
    for (const p of points) {
      if (!["path", "area", "geofence"].includes(p.role)) continue;
      const key = `${p.role}:${p.step ?? ""}`;
      if (!groups.has(key)) groups.set(key, []);
      groups.get(key).push(p.ne);
    }
    for (const [key, pts] of groups) {
      const role = key.split(":")[0];
      const opts = { color: POINT_STYLE[role], weight: 1.5, dashArray: "3 4", interactive: false, className: `ed-outline ed-outline-${role}` };
      (role === "path" ? L.polyline(pts.map(P), opts) : L.polygon(pts.map(P), { ...opts, fill: false })).addTo(this.layer);
    }
    for (const pt of points) {
      const selected = pt.step && pt.step === this.selected;
      const icon = L.divIcon({
        className: `ed-point ed-point-${pt.role}${selected ? " selected" : ""}`,
        html: `<span style="border-color:${POINT_STYLE[pt.role]}"></span>`,
        iconSize: [14, 14],
        iconAnchor: [7, 7],
      });
      const m = L.marker(P(pt.ne), { icon, draggable: true, keyboard: false, title: `${pt.pointer} (right-click deletes)` });
      m.on("dragend", () => {
        const old = getAt(this.plan, pt.pointer);
        setAt(this.plan, pt.pointer, pointFromNe(this.plan, this.app.map.proj.toNed(m.getLatLng()), old));
        this.changed({ structure: true });
      });
      m.on("contextmenu", (e) => {
        L.DomEvent.preventDefault(e.originalEvent ?? e);
        this.deletePoint(pt);
      });
      m.on("click", () => {
        if (pt.step) this.select(pt.step);
      });
      m.addTo(this.layer);
      const elm = m.getElement();
      if (elm) {
        elm.dataset.testid = "ed-point";
        elm.dataset.pointer = pt.pointer;
        elm.dataset.role = pt.role;
      }
    }
    // Errors with a position: a red ring on the map, the message as its tooltip.
    for (const d of this.report?.errors ?? []) {
      const ne = errorPosition(this.plan, d.pointer ?? "");
      if (!ne) continue;
      L.circleMarker(P(ne), { radius: 12, className: "ed-error-ring", weight: 3, fill: false })
        .bindTooltip(`${d.pointer} ${d.code}: ${d.message}`)
        .addTo(this.layer)
        .getElement()?.setAttribute("data-testid", "ed-map-error");
    }
  }

  select(ptr) {
    this.selected = ptr;
    for (const c of this.stepList.querySelectorAll(".ed-step")) c.classList.toggle("selected", c.dataset.pointer === ptr);
    this.drawPoints();
  }

  // ---- forms -----------------------------------------------------------------------------

  renderAll() {
    this.renderPlanFields();
    this.renderSteps();
    this.renderExtras();
    this.drawPoints();
    this.showIssues();
  }

  /// A labelled input bound to the value at `ptr`. spec: {kind, unit, min, max, exclusive_min,
  /// required, choices, label, title}.
  field(ptr, spec) {
    const value = getAt(this.plan, ptr);
    const label = spec.label ?? ptr.split("/").pop();
    let input;
    const write = (v) => {
      if (v === undefined) removeAt(this.plan, ptr);
      else setAt(this.plan, ptr, v);
      this.check();
    };
    if (spec.kind === "choice" || spec.kind === "target") {
      const choices = spec.kind === "target" ? Object.keys(this.plan.targets ?? {}) : spec.choices;
      input = el("select", {},
        ...(spec.required ? [] : [el("option", { value: "" }, spec.default != null ? `(default ${spec.default})` : "(none)")]),
        ...choices.map((c) => el("option", { value: c, selected: c === value }, c)));
      if (value !== undefined && !choices.includes(value)) input.append(el("option", { value, selected: true }, `${value} (unknown)`));
      input.addEventListener("change", () => write(input.value === "" ? undefined : input.value));
    } else if (spec.kind === "number" || spec.kind === "integer") {
      input = el("input", {
        type: "number", step: spec.kind === "integer" ? "1" : "any", value: value ?? "",
        min: spec.min ?? undefined, max: spec.max ?? undefined, placeholder: spec.default != null ? `default ${spec.default}` : "",
        inputmode: "decimal",
      });
      input.addEventListener("input", () => {
        const v = input.value.trim() === "" ? undefined : Number(input.value);
        // The schema's range, at once; the server's check confirms it.
        let bad = null;
        if (v === undefined && spec.required) bad = "required";
        else if (v !== undefined && !Number.isFinite(v)) bad = "not a number";
        else if (v !== undefined && spec.min != null && (spec.exclusive_min ? v <= spec.min : v < spec.min)) bad = `must be ${spec.exclusive_min ? ">" : "≥"} ${spec.min}`;
        else if (v !== undefined && spec.max != null && v > spec.max) bad = `must be ≤ ${spec.max}`;
        else if (v !== undefined && spec.kind === "integer" && !Number.isInteger(v)) bad = "must be an integer";
        input.setCustomValidity(bad ? `${bad}${spec.unit ? " " + spec.unit : ""}` : "");
        wrap.dataset.range = bad ? "bad" : "";
        hint.textContent = bad ? `${bad}${spec.unit ? " " + spec.unit : ""}` : "";
        write(v === undefined || Number.isFinite(v) ? v : input.value);
      });
    } else if (spec.kind === "boolean") {
      input = el("input", { type: "checkbox", checked: value === true || (value === undefined && spec.default === true) });
      input.addEventListener("change", () => write(input.checked));
    } else if (spec.kind === "point") {
      const ne = pointNe(this.plan, value);
      input = el("span", { class: "ed-point-field" },
        el("span", {}, ne ? `N ${ne[0].toFixed(1)}, E ${ne[1].toFixed(1)}` : "not set"), " ",
        el("button", { type: "button", class: "pick", "data-testid": "ed-pick" }, "Place on map"));
      input.querySelector("button").addEventListener("click", () => {
        this.setTool(null);
        this.pickPointer = ptr;
        if (value === undefined) setAt(this.plan, ptr, { n: 0, e: 0 });
        this.say("info", `Click on the map to place ${ptr}.`);
      });
    } else if (spec.kind === "point_list") {
      const n = Array.isArray(value) ? value.length : 0;
      input = el("span", { class: "ed-point-field" }, `${n} point${n === 1 ? "" : "s"}${spec.min_items ? ` (at least ${spec.min_items})` : ""} — on the map`);
    } else {
      input = el("input", { type: "text", value: value ?? "", spellcheck: "false" });
      input.addEventListener("input", () => write(input.value === "" && !spec.required ? undefined : input.value));
    }
    const hint = el("span", { class: "ed-hint" });
    const wrap = el("label", { class: "ed-field", "data-pointer": ptr, "data-testid": "ed-field", title: spec.title ?? "" },
      el("span", { class: "ed-label" }, label, spec.required ? " *" : ""),
      input,
      el("span", { class: "ed-unit" }, spec.unit ?? ""),
      hint,
      el("span", { class: "ed-field-errors", "data-testid": "ed-field-errors" }));
    return wrap;
  }

  renderPlanFields() {
    if (!this.plan) {
      this.planFields.replaceChildren();
      return;
    }
    const p = this.plan;
    const originBtn = el("button", { type: "button", "data-testid": "ed-origin-toggle" }, p.origin ? "Remove origin" : "Add origin");
    originBtn.addEventListener("click", () => {
      if (p.origin) delete p.origin;
      else p.origin = { lat: 38.7, lon: -9.4 };
      this.changed({ structure: true });
    });
    this.planFields.replaceChildren(
      el("div", { class: "ed-row" },
        this.field("/name", { kind: "text", required: true, label: "name" }),
        this.field("/vehicle", { kind: "text", required: true, label: "vehicle" })),
      el("div", { class: "ed-row", "data-pointer": "/origin" },
        ...(p.origin ? [this.field("/origin/lat", { kind: "number", unit: "°", min: -90, max: 90, required: true, label: "origin lat" }),
          this.field("/origin/lon", { kind: "number", unit: "°", min: -180, max: 180, required: true, label: "origin lon" })] : []),
        originBtn),
      el("div", { class: "ed-row", "data-pointer": "/limits" },
        this.field("/start", { kind: "point", label: "start" }),
        ...(p.limits ? [this.field("/limits/max_duration_s", { kind: "number", unit: "s", min: 0, label: "max duration" }),
          this.field("/limits/max_speed_mps", { kind: "number", unit: "m/s", min: 0, label: "max speed" })] : [])));
    if (!p.limits) {
      const b = el("button", { type: "button" }, "Add limits");
      b.addEventListener("click", () => { p.limits = {}; this.changed({ structure: true }); });
      this.planFields.lastChild.append(b);
    }
  }

  renderSteps() {
    this.stepList.replaceChildren();
    if (!this.plan) return;
    this.stepList.append(this.stepListEl(this.plan.steps, "/steps", "main mission"));
    const abort = el("details", { class: "ed-abort", open: Boolean(this.plan.on_abort?.length) },
      el("summary", {}, "on_abort (default: stop and hold)"));
    if (this.plan.on_abort) abort.append(this.stepListEl(this.plan.on_abort, "/on_abort", "on_abort"));
    const b = el("button", { type: "button" }, this.plan.on_abort ? "Remove on_abort" : "Add on_abort");
    b.addEventListener("click", () => {
      if (this.plan.on_abort) delete this.plan.on_abort;
      else this.plan.on_abort = [];
      this.changed({ structure: true });
    });
    abort.append(b);
    this.stepList.append(abort);
  }

  stepListEl(list, ptr, label) {
    const ol = el("ol", { class: "ed-step-list", "data-pointer": ptr, "aria-label": label });
    list.forEach((step, i) => ol.append(el("li", {}, this.stepCard(step, `${ptr}/${i}`))));
    if (!list.length) {
      const add = el("button", { type: "button", class: "ed-add-here", "data-testid": "ed-add-here" }, `+ ${this.kindSelect.value || "step"} here`);
      add.addEventListener("click", () => {
        this.selected = null;
        const k = this.kindSelect.value;
        const step = { id: freshId(this.plan, k.replace(/_.*/, "")), do: k };
        list.push(step);
        for (const p of this.primitives?.get(k)?.params ?? []) if (p.required && (p.kind === "number")) step[p.name] = p.name === "speed_mps" ? DEFAULT_SPEED_MPS : p.name === "duration_s" ? 60 : (p.min ?? 0);
        this.selected = `${ptr}/${list.length - 1}`;
        this.changed({ structure: true });
      });
      ol.append(el("li", { class: "empty" }, add));
    }
    return ol;
  }

  stepCard(step, ptr) {
    if (!step || typeof step !== "object" || Array.isArray(step)) {
      return el("div", { class: "ed-step has-error", "data-pointer": ptr, "data-testid": "ed-step" }, `not a step: ${JSON.stringify(step)}`);
    }
    const card = el("div", { class: `ed-step${ptr === this.selected ? " selected" : ""}`, "data-pointer": ptr, "data-testid": "ed-step", "data-id": step?.id ?? "" });
    const btn = (text, title, fn) => {
      const b = el("button", { type: "button", title, "aria-label": title }, text);
      b.addEventListener("click", (e) => { e.stopPropagation(); fn(); });
      return b;
    };
    const kind = step.parallel ? "parallel" : "repeat" in step ? "repeat" : step.do ?? "?";
    card.append(el("div", { class: "ed-step-head" },
      this.field(`${ptr}/id`, { kind: "text", required: true, label: "id" }),
      el("span", { class: "ed-kind" }, kind),
      btn("↑", "Move up", () => { this.selected = moveAt(this.plan, ptr, -1); this.changed({ structure: true }); }),
      btn("↓", "Move down", () => { this.selected = moveAt(this.plan, ptr, 1); this.changed({ structure: true }); }),
      btn("✕", "Delete step", () => { removeAt(this.plan, ptr); this.selected = null; this.changed({ structure: true }); })));
    card.addEventListener("click", (e) => {
      if (e.target.closest(".ed-step") === card) this.select(ptr);
    });
    if (step.parallel) {
      step.parallel.forEach((branch, k) => {
        const bptr = `${ptr}/parallel/${k}`;
        card.append(el("div", { class: "ed-branch", "data-pointer": bptr }, el("span", { class: "ed-label" }, `branch ${k + 1}`),
          btn("✕ branch", "Delete branch", () => { step.parallel.splice(k, 1); this.changed({ structure: true }); }),
          this.stepListEl(branch, bptr, `branch ${k + 1}`)));
      });
      card.append(btn("+ branch", "Add a branch", () => { step.parallel.push([]); this.changed({ structure: true }); }));
    } else if ("repeat" in step) {
      card.append(this.field(`${ptr}/repeat`, { kind: "integer", min: 1, max: 1000, required: true, label: "times" }),
        this.stepListEl(step.steps ?? (step.steps = []), `${ptr}/steps`, "repeated steps"));
    } else {
      const k = this.primitives?.get(step.do);
      const params = el("div", { class: "ed-params" });
      if (!k) params.append(el("span", { class: "err" }, `unknown kind ${step.do}`));
      for (const p of k?.params ?? []) {
        params.append(this.field(`${ptr}/${p.name}`, { ...p, label: p.name.replace(/_(m|s|mps|deg)$/, ""), title: p.description }));
      }
      params.append(this.field(`${ptr}/timeout_s`, { kind: "number", unit: "s", min: 0, label: "timeout" }));
      params.append(this.onFailField(ptr));
      card.append(params);
    }
    return card;
  }

  onFailField(ptr) {
    const fptr = `${ptr}/on_fail`;
    const value = getAt(this.plan, fptr) ?? "abort";
    const retries = /^retry:(\d+)$/.exec(value)?.[1] ?? "1";
    const sel = el("select", {}, ...["abort", "continue", "retry"].map((v) =>
      el("option", { value: v, selected: value === v || (v === "retry" && value.startsWith("retry")) }, v)));
    const n = el("input", { type: "number", min: 1, max: 100, step: 1, value: retries, hidden: !value.startsWith("retry"), "aria-label": "retries" });
    const write = () => {
      n.hidden = sel.value !== "retry";
      const v = sel.value === "retry" ? `retry:${n.value}` : sel.value;
      if (v === "abort") removeAt(this.plan, fptr);
      else setAt(this.plan, fptr, v);
      this.check();
    };
    sel.addEventListener("change", write);
    n.addEventListener("input", write);
    return el("label", { class: "ed-field", "data-pointer": fptr, "data-testid": "ed-field" },
      el("span", { class: "ed-label" }, "on_fail"), sel, n, el("span", { class: "ed-unit" }),
      el("span", { class: "ed-hint" }), el("span", { class: "ed-field-errors", "data-testid": "ed-field-errors" }));
  }

  renderExtras() {
    this.extras.replaceChildren();
    if (!this.plan) return;
    const p = this.plan;
    const fence = p.limits?.geofence?.length ?? 0;
    const rows = [el("h3", {}, "Geofence, obstacles, targets"),
      el("p", { "data-pointer": "/limits/geofence", class: "ed-field" }, `Geofence: ${fence} vertices${fence ? "" : " (none)"} — draw with the Geofence tool; right-click a vertex deletes it.`,
        el("span", { class: "ed-field-errors", "data-testid": "ed-field-errors" }))];
    (p.obstacles ?? []).forEach((o, i) => rows.push(el("div", { class: "ed-row", "data-pointer": `/obstacles/${i}` },
      el("span", { class: "ed-label" }, `obstacle ${i + 1}`),
      this.field(`/obstacles/${i}/center`, { kind: "point", label: "center" }),
      this.field(`/obstacles/${i}/radius_m`, { kind: "number", unit: "m", min: 0, exclusive_min: true, required: true, label: "radius" }))));
    for (const [name, target] of Object.entries(p.targets ?? {})) {
      const t = `/targets/${name}`;
      // A target bound to a contact (by name or MMSI) has only its binding; a scripted one its motion.
      const fields = target && "contact" in target
        ? [this.field(`${t}/contact`, { kind: "string", required: true, label: "contact", title: "the vessel's name, as AIS carries it" })]
        : target && "mmsi" in target
          ? [this.field(`${t}/mmsi`, { kind: "integer", min: 1, max: 999999999, required: true, label: "MMSI" })]
          : [this.field(`${t}/start`, { kind: "point", label: "start" }),
            this.field(`${t}/heading_deg`, { kind: "number", unit: "deg", min: 0, max: 360, required: true, label: "heading" }),
            this.field(`${t}/speed_mps`, { kind: "number", unit: "m/s", min: 0, required: true, label: "speed" })];
      rows.push(el("div", { class: "ed-row", "data-pointer": t }, el("span", { class: "ed-label" }, `target ${name}`), ...fields));
    }
    this.extras.append(...rows);
  }

  // ---- live check ------------------------------------------------------------------------

  check(now = false) {
    clearTimeout(this.checkTimer);
    // Numbered when scheduled: an answer to an older plan is dropped even if it arrives first.
    const seq = ++this.checkSeq;
    this.verdict.dataset.state = "checking";
    this.checkTimer = setTimeout(() => this.runCheck(seq), now ? 0 : CHECK_DEBOUNCE_MS);
  }

  async runCheck(seq) {
    if (!this.plan || seq !== this.checkSeq) return;
    const text = this.text();
    let body;
    try {
      ({ body } = await this.app.api().request("POST", "/plans/check", text));
    } catch (e) {
      if (seq !== this.checkSeq) return;
      this.verdict.dataset.state = "error";
      this.verdict.textContent = `Check failed: ${e.describe?.() ?? e}`;
      return;
    }
    if (seq !== this.checkSeq) return; // an older answer: a newer check is on its way
    this.report = body.report;
    this.geometry = body.geometry;
    if (this.active) this.app.map.setGeometry(this.geometry, { fit: false });
    this.renderVerdict();
    this.showIssues();
    this.drawPoints();
    this.verdict.dataset.checked = String(seq);
  }

  renderVerdict() {
    const r = this.report;
    const state = !r.valid ? "invalid" : r.verified ? "verified" : "unverified";
    this.verdict.dataset.state = state;
    const s = r.stats ?? {};
    this.verdict.replaceChildren(...[
      el("strong", { "data-testid": "ed-verdict-text" },
        state === "verified" ? "✔ valid and verified" : state === "invalid" ? `✘ invalid: ${r.errors.length} error${r.errors.length === 1 ? "" : "s"}` : "✘ valid, verification FAILED"),
      " · ", el("span", { "data-testid": "ed-length" }, `${Number(s.length_m ?? 0).toFixed(0)} m`),
      " · ", el("span", { "data-testid": "ed-duration" }, fmtDuration(s.duration_s)),
      s.survey_lines ? el("span", { "data-testid": "ed-survey-lines" }, ` · ${s.survey_lines} survey lines`) : null,
      r.warnings?.length ? ` · ${r.warnings.length} warning${r.warnings.length === 1 ? "" : "s"}` : null,
    ].filter((c) => c !== null)); // replaceChildren would write "null"
  }

  /// Every error and warning at its field (the nearest element with its pointer), and listed.
  showIssues() {
    for (const e of this.panel.querySelectorAll(".ed-field-errors")) e.replaceChildren();
    for (const e of this.panel.querySelectorAll(".has-error")) e.classList.remove("has-error");
    const r = this.report;
    if (!r || !this.plan) {
      this.issues.replaceChildren();
      return;
    }
    const byPointer = new Map();
    for (const n of this.panel.querySelectorAll("[data-pointer]")) {
      if (this.issues.contains(n) || n.closest(".ed-field-errors")) continue; // the lists themselves
      if (!byPointer.has(n.dataset.pointer)) byPointer.set(n.dataset.pointer, n);
    }
    const place = (d, kind) => {
      const at = nearestPointer(d.pointer ?? "", (p) => byPointer.has(p));
      const host = at === null ? null : byPointer.get(at);
      if (!host) return;
      if (kind === "error") host.classList.add("has-error");
      let slot = host.querySelector(":scope > .ed-field-errors");
      if (!slot) {
        slot = el("span", { class: "ed-field-errors", "data-testid": "ed-field-errors" });
        host.append(slot);
      }
      slot.append(el("span", { class: kind, "data-code": d.code, "data-pointer": d.pointer, "data-testid": `ed-${kind}` }, `${d.code}: ${d.message}`));
    };
    for (const d of r.errors ?? []) place(d, "error");
    for (const d of r.warnings ?? []) place(d, "warning");
    const li = (d, kind) => {
      const item = el("li", { class: kind, "data-pointer": d.pointer, "data-code": d.code },
        el("button", { type: "button", class: "pointer" }, d.pointer || "/"), " ", el("code", {}, d.code), " ", d.message);
      item.querySelector("button").addEventListener("click", () => {
        const at = nearestPointer(d.pointer ?? "", (p) => byPointer.has(p));
        const host = byPointer.get(at);
        host?.scrollIntoView({ block: "center" });
        host?.querySelector("input, select")?.focus();
      });
      return item;
    };
    this.issues.replaceChildren(
      ...(r.errors?.length || r.warnings?.length ? [el("ul", { class: "issues", "data-testid": "ed-issue-list" },
        ...(r.errors ?? []).map((d) => li(d, "error")), ...(r.warnings ?? []).map((d) => li(d, "warning")))] : [el("p", {}, "No errors or warnings.")]));
    if (r.verification && !r.verification.passed) {
      const v = r.verification;
      const props = ["bounded", "one_safe", "deadlock_free", "can_complete", "can_always_finish", "abort_always_reachable", "single_actuator_owner"];
      const failed = props.filter((k) => v[k] === false), unknown = props.filter((k) => k in v && v[k] === null);
      this.issues.append(el("p", { class: "err", "data-testid": "ed-verification" }, `Verification (${v.method}): ` +
        [failed.length ? failed.join(", ") + " failed" : "", unknown.length ? unknown.join(", ") + " unknown" : ""]
          .filter((x) => x).join("; ")));
    }
  }

  /// Every step pointer (for tests and the console).
  steps() {
    return this.plan ? walkSteps(this.plan).map((s) => s.pointer) : [];
  }
}
