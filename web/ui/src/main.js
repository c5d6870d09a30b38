// The operator UI: wires the API, the live feed and the panels together.
// Data flow: REST for the snapshot (status every 2 s and after events, plan geometry, the
// telemetry history of the run), the WebSocket for live telemetry and every event.
import "./app.css";
import { Api, ApiError, fetchConfig, fetchVehicles, getJson, loadToken, saveToken } from "./api.js";
import { FleetView } from "./fleet.js";
import { LiveFeed } from "./live.js";
import { MissionMap } from "./map.js";
import { NetView } from "./net.js";
import { PlanEditor } from "./plan_editor.js";
import { PlanUpload } from "./plan_upload.js";
import { Plots } from "./plots.js";
import { StepProgress } from "./step_progress.js";
import { el, fmtDuration, fmtNum, throttle } from "./util.js";

const $ = (id) => document.getElementById(id);
const STATUS_POLL_MS = 2000;
const VEHICLES_POLL_MS = 2000; // the shore's vehicle list also feeds the fleet map
const MAX_LOG_ROWS = 2000;
const ENDED_STATES = new Set(["completed", "aborted", "failed"]); // a run in one of these never runs again
const TELEMETRY_PAGES = 20; // at most 20 × 10000 samples of history

class App {
  constructor(config) {
    this.config = config;
    this.tokenInput = $("token");
    this.tokenInput.value = loadToken();
    this.vehicles = null;
    this.vehicle = null;
    this.api = new Api(null, () => this.token());
    this.map = new MissionMap($("map"), config, $("map-notice"));
    this.plots = new Plots();
    this.stepProgress = new StepProgress();
    this.net = new NetView($("net-view"), $("net-info"), this.api);
    this.uploaded = new Map(); // vehicle -> (plan_id -> list entry), plans uploaded from this page
    this.upload = new PlanUpload(() => this.api, (id, report) => this.onPlanUploaded(id, report));
    this.editor = new PlanEditor($("panel-editor"), {
      api: () => this.api,
      map: this.map,
      vehicleName: () => this.status?.vehicle ?? this.vehicle,
      onUploaded: (id, report) => this.onPlanUploaded(id, report, { preview: false }),
      start: (id) => { $("plan-select").value = id; return this.start(); },
    });
    this.status = null;
    this.resetRun();
    this.feed = new LiveFeed(() => this.api.wsUrl(), () => ({ run: this.run, after: this.lastSeq }), {
      onHello: (m) => this.onHello(m),
      onEvent: (m) => this.onEvent(m),
      onTelemetry: (m) => this.onTelemetry(m),
      onState: (m) => this.onState(m),
      onLink: (s) => this.setLink(s),
    });
    this.refreshStatusSoon = throttle(() => this.refreshStatus(), 400);
    this.refreshNetSoon = throttle(() => { if (this.tab === "net") this.net.refresh(); }, 1500);
    this.bindUi();
  }

  token() {
    return this.tokenInput.value.trim();
  }

  resetRun() {
    this.run = null;
    this.lastSeq = 0;
    this.planId = null;
    this.loadingHistory = false;
    this.telemetryBuffer = [];
    this.resetTelemetryClock();
  }

  /// The mission state comes from three places that can arrive out of order: `state`
  /// messages (no time, always newest), telemetry and /api/status (both with mission time t;
  /// a shore resends its latest sample, from before a state change, for a while). A state
  /// with a time is taken only if it is newer than whatever set the current one.
  ///
  /// A run that has ended does not run again: once this run is shown completed or aborted, a
  /// timed sample saying otherwise was taken before the end reached whoever sent it (a shore
  /// polls and relays on its own clock), however new its time looks. Only a `state` message
  /// (or another run) changes it.
  resetTelemetryClock() {
    this.lastSeenT = -Infinity; // newest mission time seen in telemetry or status
    this.stateT = -Infinity; // mission time the shown state is known at
  }

  acceptState(state, paused, t, run) {
    if (Number.isFinite(t)) {
      this.lastSeenT = Math.max(this.lastSeenT, t);
      if (!(t > this.stateT)) return;
      if (run != null && run === this.endedRun && !ENDED_STATES.has(state)) return;
      this.stateT = t;
    }
    this.setState(state, paused, run);
  }

  bindUi() {
    const saveTok = () => {
      saveToken(this.token());
      this.flash(this.token() ? "Token saved." : "Token cleared.");
      // Reads were refused (a server with --protect-reads): load everything again with it.
      if (this.readsUnauthorized) this.selectVehicle(this.vehicle);
    };
    $("token-save").addEventListener("click", saveTok);
    this.tokenInput.addEventListener("keydown", (e) => { if (e.key === "Enter") saveTok(); });
    $("btn-start").addEventListener("click", () => this.start());
    $("btn-pause").addEventListener("click", () => this.command("pause"));
    $("btn-resume").addEventListener("click", () => this.command("resume"));
    const dialog = $("abort-dialog");
    $("btn-abort").addEventListener("click", () => dialog.showModal());
    dialog.addEventListener("close", () => {
      if (dialog.returnValue === "abort") this.command("abort");
      dialog.returnValue = "";
    });
    $("plan-select").addEventListener("change", () => this.previewSelectedPlan());
    $("vehicle-select").addEventListener("change", (e) => this.selectVehicle(e.target.value));
    const tabs = [...document.querySelectorAll('[role="tab"]')];
    for (const t of tabs) {
      t.addEventListener("click", () => this.showTab(t.id.replace("tab-", "")));
      // WAI-ARIA tabs: arrow keys move between tabs, Home/End to the ends.
      t.addEventListener("keydown", (e) => {
        const i = tabs.indexOf(t);
        const j = { ArrowRight: i + 1, ArrowLeft: i - 1, Home: 0, End: tabs.length - 1 }[e.key];
        if (j === undefined) return;
        e.preventDefault();
        const next = tabs[(j + tabs.length) % tabs.length];
        this.showTab(next.id.replace("tab-", ""));
        next.focus();
      });
    }
    this.tab = "mission";
    for (const t of tabs) t.tabIndex = t.getAttribute("aria-selected") === "true" ? 0 : -1;
    for (const b of document.querySelectorAll("[data-format]")) b.addEventListener("click", () => this.downloadTrack(b.dataset.format));
    $("net-refresh").addEventListener("click", () => this.net.refresh());
    $("net-zoom-in").addEventListener("click", () => this.net.zoom(1.25));
    $("net-zoom-out").addEventListener("click", () => this.net.zoom(0.8));
    $("net-fit").addEventListener("click", () => this.net.fit());
    $("net-marked").addEventListener("click", () => this.net.showMarked());
    $("net-wide").addEventListener("click", () => this.setWide(!document.querySelector(".layout").classList.contains("wide")));
  }

  showTab(name) {
    const was = this.tab;
    this.tab = name;
    for (const t of document.querySelectorAll('[role="tab"]')) {
      const on = t.id === `tab-${name}`;
      t.setAttribute("aria-selected", String(on));
      t.tabIndex = on ? 0 : -1;
      $(t.getAttribute("aria-controls")).hidden = !on;
    }
    if (name === "net") this.net.refresh();
    else this.setWide(false);
    if (name === "editor" && was !== "editor") this.editor.activate();
    if (was === "editor" && name !== "editor") {
      this.editor.deactivate();
      this.restorePlanView();
    }
  }

  /// The map shows the run's (or the selected) plan again after the editor drew its own.
  async restorePlanView() {
    const id = this.planId;
    this.planId = null; // showPlan skips the plan it shows already
    this.map.setGeometry(null, { fit: false });
    if (id) await this.showPlan(id);
    else await this.previewSelectedPlan();
  }

  /// Downloads the current run's track as GeoJSON, GPX or CSV (GET /api/runs/{id}/export),
  /// through fetch so that the token goes with it on servers that protect reads.
  async downloadTrack(format) {
    const out = $("download-result");
    const run = this.run ?? this.status?.run;
    if (run == null) {
      out.textContent = "No run yet.";
      return;
    }
    const headers = {};
    if (this.token()) headers.Authorization = `Bearer ${this.token()}`;
    try {
      const res = await fetch(this.api.url(`/runs/${run}/export?format=${format}`), { headers, cache: "no-store" });
      if (!res.ok) {
        const body = await res.json().catch(() => null);
        out.textContent = `${res.status}: ${body?.error?.message ?? res.statusText}`;
        out.dataset.state = "error";
        return;
      }
      const blob = await res.blob();
      const a = el("a", { href: URL.createObjectURL(blob), download: `run-${run}.${format}` });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(a.href), 1000);
      out.textContent = `run-${run}.${format}: ${blob.size} bytes`;
      out.dataset.state = "ok";
    } catch (e) {
      out.textContent = `Download failed: ${e.message ?? e}`;
      out.dataset.state = "error";
    }
  }

  /// Widens the side panel (for the net) over most of the map, and back.
  setWide(on) {
    document.querySelector(".layout").classList.toggle("wide", on);
    $("net-wide").setAttribute("aria-pressed", String(on));
    this.map.invalidate();
  }

  async init() {
    this.vehicles = await fetchVehicles(this.token());
    if (this.vehicles) {
      const wanted = new URLSearchParams(location.search).get("vehicle");
      // A shore: every vehicle on the one map; a click selects it.
      this.fleet = new FleetView(this.map, {
        get: (path) => getJson(path, () => this.token()),
        onSelect: (name) => { if (name !== this.vehicle) this.selectVehicle(name); },
      });
      this.renderVehicles();
      $("vehicle-select-wrap").hidden = false;
      const first = this.vehicles.find((v) => v.name === wanted) ?? this.vehicles[0];
      setInterval(() => this.pollVehicles(), VEHICLES_POLL_MS);
      if (first) await this.selectVehicle(first.name);
      else this.showError(new ApiError(404, "not_found", "the shore station has no vehicles configured"));
    } else {
      await this.selectVehicle(null);
    }
    setInterval(() => this.refreshStatus(), STATUS_POLL_MS);
  }

  renderVehicles() {
    const sel = $("vehicle-select");
    const current = this.vehicle ?? sel.value;
    sel.replaceChildren(...this.vehicles.map((v) =>
      el("option", { value: v.name, selected: v.name === current },
        `${v.name} — link ${v.link ?? "?"}, ${v.state ?? "?"}`)));
  }

  async pollVehicles() {
    const v = await fetchVehicles(this.token());
    if (v) {
      this.vehicles = v;
      this.renderVehicles();
      this.fleet?.update(v, this.vehicle);
      const me = v.find((x) => x.name === this.vehicle);
      if (me) this.setVehicleLink(me.link, me.error);
    }
  }

  /// The vehicle's own name; on a shore, the shore's name for it first when they differ.
  showVehicleName(own) {
    const shore = this.vehicle;
    $("vehicle-name").textContent = shore && own && own !== shore ? `${shore} (${own})` : (shore ?? own ?? "—");
  }

  /// Shore only: the shore station's link to the selected vehicle.
  setVehicleLink(link, error) {
    const e = $("vehicle-link");
    e.hidden = !link;
    e.dataset.link = link ?? "";
    e.textContent = link === "up" ? "vehicle link up" : `vehicle link DOWN${error ? `: ${error}` : ""}`;
  }

  async selectVehicle(name) {
    this.feed.stop();
    this.vehicle = name;
    if (name !== null) {
      $("vehicle-select").value = name;
      const url = new URL(location.href);
      url.searchParams.set("vehicle", name);
      history.replaceState(null, "", url);
    }
    this.api = new Api(name, () => this.token());
    this.net.setApi(this.api);
    const me = this.vehicles?.find((x) => x.name === name);
    if (me) this.setVehicleLink(me.link, me.error);
    if (this.vehicles) this.fleet?.update(this.vehicles, name);
    this.resetRun();
    this.status = null;
    $("plan-select").value = ""; // this vehicle's own plan is chosen from its status
    $("command-result").textContent = "";
    this.hideError();
    this.clearRunViews();
    this.map.setGeometry(null);
    await this.refreshStatus();
    await this.refreshPlans();
    if (this.status?.run != null) await this.loadRun(this.status.run, this.status.plan_id);
    else await this.previewSelectedPlan();
    this.feed.start();
  }

  clearRunViews() {
    $("event-log").querySelector("tbody").replaceChildren();
    $("last-seq").textContent = "—";
    this.plots.clear();
    this.map.clearVehicle();
  }

  /// Follows run `run` from scratch: geometry, telemetry history, then (via the feed) every
  /// event from seq 0.
  async loadRun(run, planId) {
    if (run === this.run) return;
    this.run = run;
    this.lastSeq = 0;
    this.resetTelemetryClock();
    this.clearRunViews();
    this.stepProgress.restart();
    $("run-id").textContent = String(run);
    this.feed.subscribe(run, 0);
    this.refreshNetSoon();
    if (planId) await this.showPlan(planId);
    await this.loadTelemetryHistory(run);
  }

  async loadTelemetryHistory(run) {
    this.loadingHistory = true;
    this.telemetryBuffer = [];
    const est = [], tru = [];
    let from = 0;
    let lastPlotted = -Infinity;
    const api = this.api;
    try {
      for (let page = 0; page < TELEMETRY_PAGES; page++) {
        const body = await api.telemetry(run, from);
        if (run !== this.run || api !== this.api) return;
        const rows = body?.telemetry ?? [];
        for (const m of rows) {
          // Plot at most 2 samples per mission second: a long run stays within the plot buffer.
          if (!(m.t < lastPlotted + 0.5)) {
            this.plots.add(m, true);
            lastPlotted = m.t;
          }
          if (m.est) est.push([m.est.n, m.est.e]);
          if (m.true) tru.push([m.true.n, m.true.e]);
        }
        if (!body?.more || !rows.length) break;
        from = rows[rows.length - 1].t + 1e-6;
      }
      this.map.setTracks(est, tru);
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 404)) this.showError(e, "Loading the telemetry history failed");
    } finally {
      if (run === this.run && api === this.api) {
        this.loadingHistory = false;
        const buffered = this.telemetryBuffer;
        this.telemetryBuffer = [];
        for (const m of buffered) this.applyTelemetry(m);
        this.plots.flush();
      }
    }
  }

  async showPlan(planId) {
    if (planId === this.planId) return;
    this.planId = planId;
    const api = this.api;
    try {
      const plan = await api.plan(planId);
      if (this.planId !== planId || api !== this.api) return;
      // The editor owns the map while its tab is open; leaving it draws this plan again.
      if (this.tab !== "editor") this.map.setGeometry(plan.geometry ?? null);
      this.stepProgress.reset(plan.geometry ?? null, plan.plan ?? null);
      $("plan-name").textContent = plan.name ?? planId;
    } catch (e) {
      // Not an operator's command gone wrong: say it on the map, and try again next time.
      if (this.planId === planId) this.planId = null;
      this.map.notice(`Plan ${String(planId).slice(0, 12)}: no geometry to draw (${e.describe?.() ?? e}).`);
    }
  }

  async refreshPlans(selectId) {
    const api = this.api;
    let list;
    try {
      list = (await api.plans())?.plans ?? [];
      if (api !== this.api) return;
    } catch (e) {
      if (api !== this.api) return;
      this.showError(e, "Loading the plan list failed");
      return;
    }
    // A plan this page uploaded is listed even if the list does not have it yet (a shore
    // station lists the plans of its mirror, which learns of a plan when a run uses it).
    for (const [id, p] of this.uploadedHere()) if (!list.some((q) => q.plan_id === id)) list.push(p);
    const sel = $("plan-select");
    const keep = selectId || sel.value || this.status?.plan_id;
    list.sort((a, b) => (b.stored_wall_ms ?? 0) - (a.stored_wall_ms ?? 0));
    sel.replaceChildren(el("option", { value: "" }, list.length ? "(choose a plan)" : "(no plan: upload one)"),
      ...list.map((p) => el("option", { value: p.plan_id, selected: p.plan_id === keep },
        `${p.name} · ${String(p.plan_id).slice(0, 8)}${p.stored_wall_ms ? " · " + new Date(p.stored_wall_ms).toLocaleString() : ""}`)));
  }

  async previewSelectedPlan() {
    const id = $("plan-select").value;
    const active = ["running", "paused"].includes(this.status?.state);
    if (id && !active) await this.showPlan(id);
  }

  uploadedHere() {
    if (!this.uploaded.has(this.vehicle)) this.uploaded.set(this.vehicle, new Map());
    return this.uploaded.get(this.vehicle);
  }

  async onPlanUploaded(id, report, { preview = true } = {}) {
    this.uploadedHere().set(id, { plan_id: id, name: report?.plan ?? id, stored_wall_ms: Date.now() });
    await this.refreshPlans(id);
    $("plan-select").value = id;
    if (preview) await this.previewSelectedPlan();
  }

  async refreshStatus() {
    const api = this.api;
    let s;
    try {
      s = await api.status();
      if (api !== this.api) return; // another vehicle was chosen meanwhile
    } catch (e) {
      if (api !== this.api) return;
      // Polled every 2 s: report on the badge, not in the command alert it would overwrite.
      this.readsUnauthorized = e.status === 401;
      const b = $("mission-state");
      b.textContent = e.status ? `no status (${e.status})` : "no status (server unreachable)";
      b.dataset.state = "unknown";
      b.title = e.describe?.() ?? String(e);
      return;
    }
    this.readsUnauthorized = false;
    this.status = s;
    this.renderStatus(s);
    if (s.run != null && s.run !== this.run) await this.loadRun(s.run, s.plan_id);
    else if (s.plan_id && s.run != null) await this.showPlan(s.plan_id);
  }

  renderStatus(s) {
    this.acceptState(s.state, s.paused, s.t, s.run ?? null);
    if (this.vehicle !== null && "link" in s) {
      const me = this.vehicles?.find((x) => x.name === this.vehicle);
      this.setVehicleLink(s.link, s.link === "down" ? me?.error : null);
      if (me && me.link !== s.link) this.pollVehicles(); // the selector's text and the reason
    }
    this.showVehicleName(s.vehicle);
    $("plan-name").textContent = s.plan_name ?? (s.plan_id ? String(s.plan_id).slice(0, 12) : "—");
    $("run-id").textContent = s.run ?? "—";
    $("current-step").textContent = s.step ?? "—";
    this.renderKinematics(s);
    this.renderBattery(s.battery);
    this.renderProgress(s.progress_pct, s.eta_s);
    this.renderStepProgress(s.step, s.position, s.t, s.speed_mps);
    this.renderSteps(s.steps ?? []);
    this.renderAlarms(s.alarms ?? []);
    this.renderTasks(s.tasks ?? []);
    if (s.position) this.map.setVehicle({ ...s.position, heading_deg: s.heading_deg }, s.true_position ? { ...s.true_position, heading_deg: s.true_heading_deg } : null);
    if ("contacts" in s) this.map.setContacts(s.contacts);
  }

  renderKinematics(k) {
    $("mission-time").textContent = k.t != null ? `${fmtNum(k.t, 1)} s (${fmtDuration(k.t)})` : "—";
    const p = k.position;
    $("position").textContent = p ? `${fmtNum(p.n)} m, ${fmtNum(p.e)} m` : "—";
    $("heading-speed").textContent = k.heading_deg != null ? `${fmtNum(k.heading_deg)}° · ${fmtNum(k.speed_mps, 2)} m/s` : "—";
    $("cross-track").textContent = k.cross_track_m != null ? `${fmtNum(k.cross_track_m, 2)} m` : "—";
  }

  /// The battery supervisor's figures (docs/runtime.md, Battery); "—" without a battery.
  renderBattery(b) {
    const el = $("battery");
    if (!b) {
      el.textContent = "—";
      el.classList.remove("alarm");
      return;
    }
    const kwh = (wh) => (wh >= 1000 ? `${fmtNum(wh / 1000, 2)} kWh` : `${fmtNum(wh, 0)} Wh`);
    const endurance = b.endurance_s != null ? ` · endurance ${fmtDuration(b.endurance_s)}` : "";
    el.textContent = `${fmtNum(b.soc_pct, 1)} % · ${kwh(b.remaining_wh)} left, home + reserve ${kwh(b.needed_wh)}${endurance}`;
    // Warn while what is left is within a fifth of what the way home and the reserve need.
    el.classList.toggle("alarm", b.remaining_wh < 1.2 * b.needed_wh);
  }

  renderProgress(pct, eta) {
    const ok = Number.isFinite(pct);
    $("mission-progress").value = ok ? Math.max(0, Math.min(100, pct)) : 0;
    $("mission-progress-text").textContent = ok ? `${pct.toFixed(1)} %` : "—";
    $("mission-eta").textContent = fmtDuration(eta);
  }

  renderStepProgress(stepId, pos, t, speed) {
    const cur = (this.status?.steps ?? []).find((st) => st.id === stepId);
    const elapsed = cur && cur.t_start != null && t != null ? t - cur.t_start : NaN;
    $("step-elapsed").textContent = Number.isFinite(elapsed) ? fmtDuration(elapsed) : "—";
    const est = this.stepProgress.estimate(stepId, pos, elapsed, speed);
    $("step-progress").value = est ? Math.max(0, Math.min(100, est.pct)) : 0;
    $("step-progress-text").textContent = est ? `${est.pct.toFixed(1)} %` : "—";
    $("step-eta").textContent = est ? fmtDuration(est.eta_s) : "—";
    $("step-progress").dataset.how = est?.how ?? "";
  }

  /// `run`: the run the state is of (null when unknown).
  setState(state, paused, run = null) {
    const b = $("mission-state");
    const shown = paused && state === "running" ? "paused" : state ?? "unknown";
    b.textContent = shown;
    b.dataset.state = shown;
    document.body.dataset.missionState = shown;
    this.endedRun = ENDED_STATES.has(shown) && run != null ? run : null; // the run shown ended
  }

  renderSteps(steps) {
    const tbody = $("steps").querySelector("tbody");
    tbody.replaceChildren(...steps.map((st) =>
      el("tr", { "data-testid": "step-row", "data-step": st.id, "data-state": st.state, class: st.id === this.status?.step ? "current" : null },
        el("td", {}, st.id),
        el("td", {}, el("span", { class: `st st-${st.state}` }, st.state)),
        el("td", {}, st.t_start != null ? fmtNum(st.t_start) : "—"),
        el("td", {}, st.t_end != null ? fmtNum(st.t_end) : "—"))));
    if (!steps.length) tbody.append(el("tr", {}, el("td", { colspan: 4, class: "none" }, "no mission")));
  }

  renderAlarms(alarms) {
    const ul = $("alarms");
    if (!alarms.length) {
      ul.replaceChildren(el("li", { class: "none" }, "none"));
      return;
    }
    ul.replaceChildren(...[...alarms].reverse().map((a) =>
      el("li", { class: "alarm", "data-testid": "alarm" }, el("strong", {}, a.name), ` at ${fmtNum(a.t)} s: `, a.message ?? "")));
  }

  renderTasks(tasks) {
    const tbody = $("tasks").querySelector("tbody");
    tbody.replaceChildren(...tasks.map((t) => {
      const over = Number(t.exec_us_p99) > Number(t.budget_us);
      const bad = t.faults > 0 || (t.state && !["running", "ok", "idle"].includes(t.state));
      return el("tr", { "data-task": t.name, class: bad ? "bad" : over || t.overruns > 0 ? "warn" : null },
        el("td", {}, t.name), el("td", {}, t.state ?? "—"), el("td", {}, fmtNum(t.rate_hz, 0)),
        el("td", {}, fmtNum(t.exec_us_p99, 1)), el("td", {}, fmtNum(t.budget_us, 0)),
        el("td", {}, t.overruns ?? 0), el("td", {}, t.faults ?? 0));
    }));
    if (!tasks.length) tbody.append(el("tr", {}, el("td", { colspan: 7, class: "none" }, "no tasks reported")));
  }

  // ---- live feed -------------------------------------------------------------------------

  setLink(s) {
    const l = $("link-status");
    l.dataset.link = s;
    l.textContent = { up: "live", down: "link down — reconnecting", connecting: "connecting…" }[s] ?? s;
  }

  onHello(m) {
    if (m.vehicle) this.showVehicleName(m.vehicle);
    if (m.state) this.setState(m.state, m.state === "paused", m.run ?? null);
    if (m.run != null && m.run !== this.run) this.loadRun(m.run, null).then(() => this.refreshStatusSoon());
  }

  onState(m) {
    if (m.run != null && m.run !== this.run) this.loadRun(m.run, m.plan_id ?? null);
    this.setState(m.state, m.paused || m.state === "paused", m.run ?? null);
    // Nothing timed at or before now, or before the state's own time, may undo it.
    if (Number.isFinite(m.t)) this.lastSeenT = Math.max(this.lastSeenT, m.t);
    this.stateT = this.lastSeenT;
    this.refreshStatusSoon();
    this.refreshNetSoon();
  }

  onEvent(m) {
    if (m.run != null && m.run !== this.run) {
      if (this.run == null || m.run > this.run) this.loadRun(m.run, null).then(() => this.refreshStatusSoon());
      return;
    }
    if (!(m.seq > this.lastSeq)) return; // already have it (replay after reconnect)
    this.lastSeq = m.seq;
    $("last-seq").textContent = String(m.seq);
    this.appendEvent(m);
    this.refreshStatusSoon();
    this.refreshNetSoon();
  }

  appendEvent(m) {
    const tbody = $("event-log").querySelector("tbody");
    const detail = m.detail && Object.keys(m.detail).length ? JSON.stringify(m.detail) : "";
    const row = el("tr", { "data-seq": m.seq, "data-kind": m.kind, class: `ev-${m.kind}` },
      el("td", {}, m.seq), el("td", {}, fmtNum(m.t, 2)), el("td", {}, m.kind ?? ""),
      el("td", {}, m.name ?? ""), el("td", {}, m.step ?? ""), el("td", { class: "detail", title: detail || null }, detail));
    tbody.prepend(row);
    while (tbody.rows.length > MAX_LOG_ROWS) tbody.deleteRow(tbody.rows.length - 1);
  }

  onTelemetry(m) {
    if (m.run != null && m.run !== this.run) {
      if (this.run == null || m.run > this.run) this.loadRun(m.run, null).then(() => this.refreshStatusSoon());
      return;
    }
    if (this.loadingHistory) {
      this.telemetryBuffer.push(m);
      return;
    }
    this.applyTelemetry(m);
  }

  applyTelemetry(m) {
    this.map.setVehicle(m.est ? { ...m.est } : null, m.true ?? null);
    if ("contacts" in m) this.map.setContacts(m.contacts);
    this.plots.add(m);
    if (m.state) this.acceptState(m.state, m.paused, m.t, m.run ?? this.run);
    if ("progress_pct" in m || "eta_s" in m) this.renderProgress(m.progress_pct, m.eta_s);
    this.renderKinematics({
      t: m.t, position: m.est, heading_deg: m.est?.heading_deg, speed_mps: m.est?.speed_mps, cross_track_m: m.cross_track_m,
    });
    this.renderStepProgress(m.step, m.est, m.t, m.est?.speed_mps);
    if (m.step && m.step !== this.status?.step) this.refreshStatusSoon();
  }

  // ---- commands --------------------------------------------------------------------------

  async start() {
    const planId = $("plan-select").value;
    if (!planId) {
      this.showError(null, "Choose a plan to start (or upload one in the Plan upload tab).");
      return;
    }
    await this.command("start", { plan_id: planId });
  }

  async command(name, body = {}) {
    this.hideError();
    const btn = $(`btn-${name}`);
    btn.disabled = true;
    try {
      const { body: res } = await this.api.command(name, body);
      // 202: accepted, carried out by the control loop; the state badge follows the server.
      this.flash(`${name}: accepted (run ${res?.run ?? "?"})`);
      if (name === "start" && res?.run != null) await this.loadRun(res.run, body.plan_id);
      await this.refreshStatus();
    } catch (e) {
      this.showError(e, `${name[0].toUpperCase()}${name.slice(1)} refused`);
    } finally {
      btn.disabled = false;
    }
  }

  flash(text) {
    const r = $("command-result");
    r.textContent = text;
    clearTimeout(this.flashTimer);
    this.flashTimer = setTimeout(() => { r.textContent = ""; }, 8000);
  }

  showError(e, context) {
    const box = $("command-error");
    const text = e ? (e instanceof ApiError ? e.describe() : String(e.message ?? e)) : "";
    box.dataset.status = e instanceof ApiError ? String(e.status) : "";
    box.replaceChildren(
      el("span", {}, context ? `${context}${text ? ": " : ""}` : "", text),
      el("button", { type: "button", class: "close", "aria-label": "Dismiss" }, "×"));
    box.querySelector("button").onclick = () => this.hideError();
    box.hidden = false;
  }

  hideError() {
    $("command-error").hidden = true;
  }
}

async function main() {
  const config = await fetchConfig();
  const app = new App(config);
  window.gannet = app; // for debugging from the console
  await app.init();
  document.body.dataset.ready = "true";
}

main().catch((e) => {
  const box = document.getElementById("command-error");
  box.textContent = `The UI failed to start: ${e.message ?? e}`;
  box.hidden = false;
});
