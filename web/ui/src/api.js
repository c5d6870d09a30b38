// HTTP client for the vehicle API (docs/api.md). One instance per selected vehicle: on a
// shore station every route lives under /api/vehicles/{name}/…, on a vehicle under /api/….

const TOKEN_KEY = "gannet.token";

export function loadToken() {
  try {
    return localStorage.getItem(TOKEN_KEY) ?? "";
  } catch {
    return "";
  }
}

export function saveToken(token) {
  try {
    if (token) localStorage.setItem(TOKEN_KEY, token);
    else localStorage.removeItem(TOKEN_KEY);
  } catch {
    // Private mode without storage: the token still lives for this page.
  }
}

/// An API error as the server reported it: HTTP status plus the {code, message, details}
/// object of docs/api.md "Errors" (or a synthetic one when the server could not be reached).
export class ApiError extends Error {
  constructor(status, code, message, details = [], body = null) {
    super(message);
    this.status = status;
    this.code = code;
    this.details = details;
    this.body = body;
  }

  /// A sentence an operator can act on.
  describe() {
    switch (this.status) {
      case 0:
        return `Cannot reach the server: ${this.message}`;
      case 401:
        return `401 Unauthorized: the token is missing or wrong. Enter the vehicle's token in the Token field and press Save. (${this.message})`;
      case 409:
        return `409 Conflict: ${this.message}`;
      case 404:
        return `404 Not found: ${this.message}`;
      case 413:
        return `413 Too large: ${this.message}`;
      case 422:
        return `422 Invalid plan: ${this.message}`;
      case 503:
        return this.code === "unreachable"
          ? `503 Vehicle unreachable: the shore station could not reach the vehicle, nothing was sent to it. (${this.message})`
          : `503 ${this.code}: ${this.message}`;
      default:
        return `${this.status} ${this.code}: ${this.message}`;
    }
  }
}

export class Api {
  /// vehicle: null for a vehicle's own API, else the shore station's vehicle name.
  constructor(vehicle, getToken) {
    this.vehicle = vehicle;
    this.getToken = getToken;
    this.base = vehicle ? `/api/vehicles/${encodeURIComponent(vehicle)}` : "/api";
  }

  url(path) {
    return this.base + path;
  }

  wsUrl() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const params = new URLSearchParams();
    if (this.vehicle) params.set("vehicle", this.vehicle);
    const token = this.getToken();
    if (token) params.set("token", token); // only needed with --protect-reads
    const q = params.toString();
    return `${proto}//${location.host}/ws${q ? "?" + q : ""}`;
  }

  async request(method, path, body) {
    const headers = { Accept: "application/json" };
    const token = this.getToken();
    if (token) headers.Authorization = `Bearer ${token}`;
    let payload;
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      payload = typeof body === "string" ? body : JSON.stringify(body);
    }
    let res;
    try {
      res = await fetch(this.url(path), { method, headers, body: payload, cache: "no-store" });
    } catch (e) {
      throw new ApiError(0, "network", e.message || String(e));
    }
    const text = await res.text();
    let json = null;
    if (text) {
      try {
        json = JSON.parse(text);
      } catch {
        json = null;
      }
    }
    if (!res.ok) {
      const err = json && json.error ? json.error : null;
      throw new ApiError(
        res.status,
        err?.code ?? `http_${res.status}`,
        err?.message ?? (text.slice(0, 200) || res.statusText),
        Array.isArray(err?.details) ? err.details : [],
        json,
      );
    }
    return { status: res.status, body: json };
  }

  async get(path) {
    return (await this.request("GET", path)).body;
  }

  status() { return this.get("/status"); }
  plans() { return this.get("/plans"); }
  plan(id) { return this.get(`/plans/${encodeURIComponent(id)}`); }
  runs() { return this.get("/runs"); }
  net() { return this.get("/net"); }
  events(run, after = 0, limit = 1000) {
    return this.get(`/runs/${run}/events?after=${after}&limit=${limit}`);
  }
  telemetry(run, from = 0, limit = 10000) {
    return this.get(`/runs/${run}/telemetry?from=${from}&limit=${limit}`);
  }
  uploadPlan(text) { return this.request("POST", "/plans", text); }
  command(name, body = {}) { return this.request("POST", `/mission/${name}`, body); }
}

/// GET of any server path (the shore's /api/vehicles/{name}/… for the fleet view), with the
/// token when there is one. Throws ApiError like Api.request.
export function getJson(path, getToken) {
  const api = new Api(null, getToken);
  api.base = "";
  return api.get(path);
}

/// GET /api/vehicles: the shore station's vehicle list, or null on a single vehicle
/// (any 404/405, or a body without a vehicles array).
export async function fetchVehicles(token) {
  try {
    const headers = { Accept: "application/json" };
    if (token) headers.Authorization = `Bearer ${token}`;
    const res = await fetch("/api/vehicles", { headers, cache: "no-store" });
    if (!res.ok) return null;
    const body = await res.json();
    return Array.isArray(body?.vehicles) ? body.vehicles : null;
  } catch {
    return null;
  }
}

/// Optional /config.json ({"tiles": URL, "attribution": TEXT}); ?tiles=URL overrides it.
export async function fetchConfig() {
  let config = {};
  try {
    const res = await fetch("/config.json", { cache: "no-store" });
    if (res.ok) config = await res.json();
  } catch {
    config = {};
  }
  const params = new URLSearchParams(location.search);
  if (params.has("tiles")) config.tiles = params.get("tiles");
  if (params.has("attribution")) config.attribution = params.get("attribution");
  return config;
}
