// The shore station's fleet view: every vehicle the shore follows on the one map, each with
// its track, a state badge, its current step and its alarms; a click on a vehicle selects it
// (the panels then follow that one). Fed by GET /api/vehicles, one request for the whole fleet
// (each entry carries the vehicle's position, heading, step and alarms, docs/api.md), and once
// per vehicle and run by that run's mirrored telemetry for the track so far.
//
// Each vehicle reports metres in its own plan's NED frame. When that plan and the one the map
// is drawn in both have a geodetic origin, positions are carried over through lat/lon (the
// flat-earth approximation the map uses); otherwise they are drawn as reported.
import L from "leaflet";
import { reframe } from "./frames.js";

const DECIMATE_M = 0.5;

const escapeHtml = (s) => String(s ?? "").replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);

export class FleetView {
  /// map: the MissionMap; get(path): JSON of a shore path (with the token); onSelect(name).
  constructor(map, { get, onSelect }) {
    this.map = map;
    this.get = get;
    this.onSelect = onSelect;
    this.vehicles = new Map(); // name -> {entry, track: [[n, e]], run, marker, line, origin}
    this.origins = new Map(); // plan_id -> origin | null (a pending fetch: undefined)
    this.selected = null;
    this.layer = L.layerGroup().addTo(map.map);
    this.frame = null;
    map.onRecreate.push((leaflet) => {
      this.layer = L.layerGroup().addTo(leaflet);
      for (const v of this.vehicles.values()) {
        v.marker = null;
        v.line = null;
      }
      this.redraw();
    });
  }

  /// The map's own frame: the origin of the plan it draws (null: plain NED).
  mapOrigin() {
    return this.map.geometry?.origin ?? null;
  }

  toLatLng(v, p) {
    return this.map.proj.toLatLng(reframe(p, v.origin, this.mapOrigin()));
  }

  /// entries: GET /api/vehicles's `vehicles`; selected: the name the panels follow.
  update(entries, selected) {
    this.selected = selected;
    const seen = new Set();
    for (const entry of entries) {
      seen.add(entry.name);
      let v = this.vehicles.get(entry.name);
      if (!v) {
        v = { entry, track: [], run: undefined, marker: null, line: null, origin: null };
        this.vehicles.set(entry.name, v);
      }
      v.entry = entry;
      this.learnOrigin(v);
      if (entry.run !== v.run) {
        v.run = entry.run;
        v.track = [];
        if (v.line) v.line.setLatLngs([]);
        if (entry.run != null) this.loadTrack(v, entry.run);
      }
      const pos = entry.position;
      if (pos && Number.isFinite(pos.n) && Number.isFinite(pos.e)) this.push(v, [pos.n, pos.e]);
    }
    for (const [name, v] of this.vehicles) {
      if (seen.has(name)) continue;
      v.marker?.remove();
      v.line?.remove();
      this.vehicles.delete(name);
    }
    const frame = JSON.stringify([this.mapOrigin(), this.map.proj.geo]);
    if (frame !== this.frame) this.redraw();
    else for (const v of this.vehicles.values()) this.draw(v);
  }

  learnOrigin(v) {
    const id = v.entry.plan_id;
    if (!id) return;
    if (this.origins.has(id)) {
      const o = this.origins.get(id);
      if (o !== undefined && v.origin !== o) {
        v.origin = o;
        this.redrawOne(v);
      }
      return;
    }
    this.origins.set(id, undefined);
    this.get(`/api/vehicles/${encodeURIComponent(v.entry.name)}/plans/${encodeURIComponent(id)}`)
      .then((p) => this.origins.set(id, p?.geometry?.origin ?? null))
      .catch(() => this.origins.delete(id)); // asked again at the next update
  }

  async loadTrack(v, run) {
    try {
      const body = await this.get(`/api/vehicles/${encodeURIComponent(v.entry.name)}/runs/${run}/telemetry?limit=10000`);
      if (v.run !== run) return;
      const history = [];
      for (const m of body?.telemetry ?? []) if (m.est) history.push([m.est.n, m.est.e]);
      const live = v.track;
      v.track = [];
      for (const p of [...history, ...live]) this.pushQuiet(v.track, p);
      this.redrawOne(v);
    } catch {
      // The track then starts from the positions polled from now on.
    }
  }

  pushQuiet(track, p) {
    const last = track[track.length - 1];
    if (last && Math.hypot(p[0] - last[0], p[1] - last[1]) < DECIMATE_M) return false;
    track.push(p);
    return true;
  }

  push(v, p) {
    if (this.pushQuiet(v.track, p) && v.line) v.line.addLatLng(this.toLatLng(v, p));
  }

  redraw() {
    this.frame = JSON.stringify([this.mapOrigin(), this.map.proj.geo]);
    for (const v of this.vehicles.values()) this.redrawOne(v);
  }

  redrawOne(v) {
    if (v.line) v.line.setLatLngs(v.track.map((p) => this.toLatLng(v, p)));
    this.draw(v);
  }

  draw(v) {
    const e = v.entry;
    const pos = e.position;
    const selected = e.name === this.selected;
    if (!v.line) {
      v.line = L.polyline(v.track.map((p) => this.toLatLng(v, p)), { className: "fleet-track", weight: 2, interactive: false })
        .addTo(this.layer);
    }
    v.line.getElement()?.classList.toggle("selected", selected);
    if (!pos || !Number.isFinite(pos.n) || !Number.isFinite(pos.e)) {
      v.marker?.remove();
      v.marker = null;
      return;
    }
    const latlng = this.toLatLng(v, [pos.n, pos.e]);
    if (!v.marker) {
      v.marker = L.marker(latlng, {
        icon: L.divIcon({ className: "fleet-icon", html: "", iconSize: null, iconAnchor: [14, 14] }),
        keyboard: true,
        title: e.name,
        riseOnHover: true,
      }).addTo(this.layer);
      v.marker.on("click", () => this.onSelect(e.name));
    } else {
      v.marker.setLatLng(latlng);
    }
    const el = v.marker.getElement();
    if (!el) return;
    const state = e.state ?? "unknown";
    const alarms = Number(e.alarms ?? 0);
    el.dataset.testid = "fleet-marker";
    el.dataset.vehicle = e.name;
    el.dataset.state = state;
    el.dataset.selected = String(selected);
    el.dataset.link = e.link ?? "";
    el.dataset.n = pos.n.toFixed(2);
    el.dataset.e = pos.e.toFixed(2);
    el.setAttribute("role", "button");
    el.setAttribute("aria-label", `${e.name}: ${state}${e.step ? `, step ${e.step}` : ""}${alarms ? `, ${alarms} alarms` : ""}`);
    const alarmTitle = e.last_alarm ? `${e.last_alarm.name}: ${e.last_alarm.message ?? ""}` : "";
    el.innerHTML =
      `<div class="fleet-arrow" style="transform: rotate(${Number(e.heading_deg ?? 0)}deg)">` +
      `<svg viewBox="-12 -12 24 24" width="28" height="28" aria-hidden="true"><path d="M0,-11 L8,9 L0,4 L-8,9 Z"/></svg></div>` +
      `<div class="fleet-label"><span class="fleet-name">${escapeHtml(e.name)}</span>` +
      `<span class="badge" data-testid="fleet-state" data-state="${escapeHtml(state)}">${escapeHtml(state)}</span>` +
      (e.step ? `<span class="fleet-step" data-testid="fleet-step">${escapeHtml(e.step)}</span>` : "") +
      (alarms ? `<span class="fleet-alarms" data-testid="fleet-alarms" title="${escapeHtml(alarmTitle)}">⚠ ${alarms}</span>` : "") +
      (e.link === "down" ? `<span class="fleet-link-down">link down</span>` : "") +
      `</div>`;
    el.classList.toggle("selected", selected);
    if (selected) v.marker.setZIndexOffset(1000);
    else v.marker.setZIndexOffset(0);
  }
}
