// Small DOM and formatting helpers shared by the panels.

/// el("tr", {class: "x", "data-seq": 3}, child, "text", …): builds an element. Text children
/// become text nodes (never parsed as HTML), so server strings are safe to pass.
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    e.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children) {
    if (c === undefined || c === null || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

/// Seconds as "1 h 02 min", "12 min 05 s" or "42 s"; "—" for null.
export function fmtDuration(s) {
  if (s === null || s === undefined || !Number.isFinite(Number(s))) return "—";
  s = Math.max(0, Math.round(Number(s)));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  if (h) return `${h} h ${String(m).padStart(2, "0")} min`;
  if (m) return `${m} min ${String(sec).padStart(2, "0")} s`;
  return `${sec} s`;
}

export function fmtNum(v, digits = 1) {
  return Number.isFinite(Number(v)) && v !== null ? Number(v).toFixed(digits) : "—";
}

/// Calls fn at most once per `ms`, with a trailing call so the last request is never lost.
export function throttle(fn, ms) {
  let last = 0, timer = null;
  return () => {
    const now = Date.now();
    if (timer) return;
    const wait = Math.max(0, last + ms - now);
    timer = setTimeout(() => {
      timer = null;
      last = Date.now();
      fn();
    }, wait);
  };
}
