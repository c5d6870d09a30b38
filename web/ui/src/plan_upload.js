// Plan upload: a file picker that fills the editor, the editor itself, and the checker's
// answer — on 201 the verification verdict and plan statistics, on 422 every error with its
// JSON pointer (a click selects the offending value in the editor), on 400/401/413 the
// server's message.
import { locatePointer } from "./pointer.js";
import { el, fmtDuration } from "./util.js";

export class PlanUpload {
  /// onUploaded(plan_id, report) is called after a 201.
  constructor(getApi, onUploaded) {
    this.getApi = getApi;
    this.onUploaded = onUploaded;
    this.editor = document.getElementById("plan-editor");
    this.result = document.getElementById("plan-result");
    this.button = document.getElementById("plan-upload");
    document.getElementById("plan-file").addEventListener("change", (ev) => this.loadFile(ev.target.files?.[0]));
    this.button.addEventListener("click", () => this.upload());
  }

  async loadFile(file) {
    if (!file) return;
    this.editor.value = await file.text();
    this.show("info", [el("p", {}, `Loaded ${file.name} (${file.size} bytes). Press “Check & upload”.`)]);
  }

  show(kind, children) {
    this.result.dataset.state = kind;
    this.result.replaceChildren(...children);
  }

  async upload() {
    const text = this.editor.value;
    if (!text.trim()) {
      this.show("error", [el("p", { class: "err" }, "The editor is empty: load a plan file or paste a plan.")]);
      return;
    }
    this.button.disabled = true;
    this.show("busy", [el("p", {}, "Checking and verifying…")]);
    try {
      const { body } = await this.getApi().uploadPlan(text);
      this.showVerdict(body);
      this.onUploaded?.(body.plan_id, body.report);
    } catch (e) {
      if (e.status === 422) this.showErrors(e, text);
      else this.show("error", [el("p", { class: "err", "data-testid": "plan-error" }, e.describe ? e.describe() : String(e))]);
    } finally {
      this.button.disabled = false;
    }
  }

  showVerdict(body) {
    const r = body.report ?? {};
    const v = r.verification ?? null;
    const verified = r.verified ?? v?.passed ?? false;
    const rows = [];
    const row = (k, val) => rows.push(el("tr", {}, el("th", {}, k), el("td", {}, String(val))));
    row("Plan id", body.plan_id);
    row("Name", r.plan ?? "—");
    row("Valid", r.valid === false ? "no" : "yes");
    if (v) {
      row("Verification", `${v.passed ? "passed" : "FAILED"} (${v.method ?? "?"}, ${v.states ?? "?"} states, ${(v.seconds ?? 0).toFixed(3)} s)`);
      const props = ["bounded", "one_safe", "deadlock_free", "can_complete", "can_always_finish", "abort_always_reachable", "single_actuator_owner"];
      // A verdict is true, false, or null: unknown (the exploration stopped before it was
      // settled), which is never shown as holding.
      const bad = props.filter((p) => v[p] === false);
      const unknown = props.filter((p) => p in v && v[p] === null);
      const held = props.filter((p) => v[p] === true);
      row("Properties", [bad.length ? `violated: ${bad.join(", ")}` : "", unknown.length ? `unknown: ${unknown.join(", ")}` : "",
        held.length ? `hold: ${held.join(", ")}` : ""].filter((x) => x).join("; "));
      if (v.dead_steps === null) row("Dead steps", "unknown");
      else if (v.dead_steps?.length) row("Dead steps", v.dead_steps.join(", "));
    }
    if (r.stats) {
      row("Steps", r.stats.steps);
      row("Length", `${Number(r.stats.length_m ?? 0).toFixed(0)} m`);
      row("Planned duration", fmtDuration(r.stats.duration_s));
      if (r.stats.survey_lines) row("Survey lines", r.stats.survey_lines);
    }
    if (r.net) row("Net", `${r.net.places} places, ${r.net.transitions} transitions`);
    const children = [
      el("p", { class: verified ? "ok" : "err", "data-testid": "plan-verdict", "data-verified": String(Boolean(verified)) },
        verified ? "✔ Plan accepted: checked and verified" : "Plan stored but not verified"),
      el("table", { class: "kv" }, el("tbody", {}, ...rows)),
    ];
    if (r.warnings?.length) {
      children.push(el("h3", {}, "Warnings"), this.issueList(r.warnings, this.editor.value, "plan-warnings"));
    }
    this.show("ok", children);
  }

  showErrors(e, text) {
    const details = e.details ?? [];
    const children = [
      el("p", { class: "err", "data-testid": "plan-verdict", "data-verified": "false" },
        `✘ Plan rejected: ${details.length} error${details.length === 1 ? "" : "s"} (${e.message})`),
      this.issueList(details, text, "plan-errors"),
    ];
    const warnings = e.body?.report?.warnings ?? e.body?.error?.report?.warnings ?? [];
    if (warnings.length) children.push(el("h3", {}, "Warnings"), this.issueList(warnings, text, "plan-warnings"));
    this.show("error", children);
  }

  issueList(items, text, testid) {
    return el("ul", { class: "issues", "data-testid": testid },
      ...items.map((d) => {
        const li = el("li", { "data-pointer": d.pointer ?? "", "data-code": d.code ?? "" },
          el("button", { type: "button", class: "pointer", title: "Show in the editor" }, d.pointer || "/"),
          " ", el("code", {}, d.code ?? ""), " ", el("span", {}, d.message ?? ""));
        li.querySelector("button").addEventListener("click", () => this.select(text, d.pointer ?? ""));
        return li;
      }));
  }

  select(text, pointer) {
    if (this.editor.value !== text) return; // edited since: offsets no longer apply
    const span = locatePointer(text, pointer);
    if (!span) return;
    this.editor.focus();
    this.editor.setSelectionRange(span.start, span.end);
    // Scroll the selection into view: approximate by line number.
    const line = text.slice(0, span.start).split("\n").length - 1;
    const lh = parseFloat(getComputedStyle(this.editor).lineHeight) || 18;
    this.editor.scrollTop = Math.max(0, line * lh - this.editor.clientHeight / 3);
  }
}
