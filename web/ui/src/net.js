// The compiled Petri net (GET /api/net) drawn by Graphviz (viz.js, WebAssembly, loaded on
// first use) with the live marking highlighted: places holding tokens and enabled
// transitions get a class (DOT node names are "p:ID" and "t:ID", as `gannet plan compile --dot`).

let vizPromise = null;
function viz() {
  vizPromise ??= import("@viz-js/viz").then((m) => m.instance());
  return vizPromise;
}

export class NetView {
  constructor(container, info, api) {
    this.container = container;
    this.info = info;
    this.api = api;
    this.scale = null; // null: fit the width on the next draw
    this.lastDot = null;
    this.busy = false;
    this.pending = false;
  }

  setApi(api) {
    this.api = api;
    this.lastDot = null;
  }

  fit() {
    const svg = this.container.querySelector("svg");
    const wPx = Number(svg?.dataset.w) * (4 / 3); // Graphviz sizes are in points
    // Fit the width, but not below half size: smaller is unreadable; scroll instead.
    this.scale = wPx > 0 ? Math.min(1.5, Math.max(0.5, (this.container.clientWidth - 8) / wPx)) : 1;
    if (svg) this.applyScale(svg);
  }

  /// Scrolls the first place holding tokens into view.
  showMarked() {
    const g = this.container.querySelector("g.node.marked");
    if (!g) return;
    const box = g.getBoundingClientRect(), view = this.container.getBoundingClientRect();
    this.container.scrollLeft += box.left - view.left - view.width / 3;
    this.container.scrollTop += box.top - view.top - view.height / 3;
  }

  zoom(f) {
    this.scale = Math.min(4, Math.max(0.1, (this.scale ?? 1) * f));
    const svg = this.container.querySelector("svg");
    if (svg) this.applyScale(svg);
  }

  applyScale(svg) {
    const w = Number(svg.dataset.w), h = Number(svg.dataset.h);
    if (w && h) {
      svg.setAttribute("width", `${w * this.scale}pt`);
      svg.setAttribute("height", `${h * this.scale}pt`);
    }
  }

  /// Fetches the net and redraws; overlapping calls collapse into one trailing refresh.
  async refresh() {
    if (this.busy) {
      this.pending = true;
      return;
    }
    this.busy = true;
    try {
      let net;
      try {
        net = await this.api.net();
      } catch (e) {
        this.container.dataset.state = "error";
        this.info.textContent = e.status === 404 ? "No run yet: the net appears when a mission starts." : e.describe?.() ?? String(e);
        if (e.status === 404) this.container.replaceChildren();
        return;
      }
      await this.draw(net);
    } finally {
      this.busy = false;
      if (this.pending) {
        this.pending = false;
        setTimeout(() => this.refresh(), 0);
      }
    }
  }

  async draw(net) {
    const marked = new Set((net.places ?? []).filter((p) => p.tokens > 0).map((p) => `p:${p.id}`));
    const enabled = new Set((net.transitions ?? []).filter((t) => t.enabled).map((t) => `t:${t.id}`));
    if (net.dot && net.dot !== this.lastDot) {
      let svg;
      try {
        svg = (await viz()).renderSVGElement(net.dot);
      } catch (e) {
        this.info.textContent = `Cannot draw the net: ${e.message ?? e}`;
        return;
      }
      svg.dataset.w = parseFloat(svg.getAttribute("width")) || 0;
      svg.dataset.h = parseFloat(svg.getAttribute("height")) || 0;
      svg.setAttribute("role", "img");
      svg.setAttribute("aria-label", "Petri net of the mission");
      this.container.replaceChildren(svg);
      if (this.scale === null) this.fit();
      else this.applyScale(svg);
      this.lastDot = net.dot;
    }
    const first = this.container.dataset.state !== "ok";
    let nMarked = 0, nEnabled = 0;
    for (const g of this.container.querySelectorAll("g.node")) {
      const name = g.querySelector("title")?.textContent ?? "";
      const isMarked = marked.has(name);
      const isEnabled = enabled.has(name);
      g.classList.toggle("marked", isMarked);
      g.classList.toggle("enabled", isEnabled);
      g.dataset.node = name;
      nMarked += isMarked;
      nEnabled += isEnabled;
    }
    const tokens = (net.places ?? []).reduce((s, p) => s + (p.tokens ?? 0), 0);
    this.container.dataset.state = "ok";
    this.container.dataset.marked = String(nMarked);
    if (first) this.showMarked();
    this.info.textContent =
      `run ${net.run ?? "—"} · ${net.places?.length ?? 0} places, ${net.transitions?.length ?? 0} transitions · ` +
      `${tokens} tokens in ${marked.size} places · ${enabled.size} enabled`;
  }
}
