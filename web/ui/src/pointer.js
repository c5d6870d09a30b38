// Finds where a JSON pointer (RFC 6901) lands in a JSON text, so an error of the plan checker
// ("/steps/0/speed_mps") can select the offending value in the editor. A small scanner that
// records the [start, end) offsets of every value; it gives up (returns null) on text that is
// not JSON, and for a pointer that names a missing member it falls back to the nearest parent.

export function locatePointer(text, pointer) {
  let spans;
  try {
    spans = scan(text);
  } catch {
    return null;
  }
  let p = pointer;
  for (;;) {
    if (spans.has(p)) {
      const [start, end] = spans.get(p);
      // A missing member: point at the opening bracket of the object that should hold it.
      return p === pointer ? { start, end, exact: true } : { start, end: start + 1, exact: false };
    }
    if (p === "") return null;
    p = p.slice(0, p.lastIndexOf("/"));
  }
}

function escapeToken(t) {
  return t.replace(/~/g, "~0").replace(/\//g, "~1");
}

function scan(text) {
  const spans = new Map();
  let i = 0;
  const ws = () => {
    while (i < text.length && " \t\n\r".includes(text[i])) i++;
  };
  const fail = () => {
    throw new Error(`bad JSON at ${i}`);
  };
  const string = () => {
    if (text[i] !== '"') fail();
    let out = "";
    i++;
    while (i < text.length && text[i] !== '"') {
      if (text[i] === "\\") {
        const c = text[i + 1];
        if (c === "u") {
          out += String.fromCharCode(parseInt(text.slice(i + 2, i + 6), 16));
          i += 6;
        } else {
          out += { n: "\n", t: "\t", r: "\r", b: "\b", f: "\f" }[c] ?? c;
          i += 2;
        }
      } else {
        out += text[i++];
      }
    }
    if (text[i] !== '"') fail();
    i++;
    return out;
  };
  const value = (ptr) => {
    ws();
    const start = i;
    const c = text[i];
    if (c === "{") {
      i++;
      ws();
      if (text[i] === "}") i++;
      else {
        for (;;) {
          ws();
          const key = string();
          ws();
          if (text[i++] !== ":") fail();
          value(`${ptr}/${escapeToken(key)}`);
          ws();
          if (text[i] === ",") { i++; continue; }
          if (text[i] === "}") { i++; break; }
          fail();
        }
      }
    } else if (c === "[") {
      i++;
      ws();
      if (text[i] === "]") i++;
      else {
        for (let k = 0; ; k++) {
          value(`${ptr}/${k}`);
          ws();
          if (text[i] === ",") { i++; continue; }
          if (text[i] === "]") { i++; break; }
          fail();
        }
      }
    } else if (c === '"') {
      string();
    } else {
      const m = /^(-?\d+(\.\d+)?([eE][+-]?\d+)?|true|false|null)/.exec(text.slice(i, i + 64));
      if (!m) fail();
      i += m[0].length;
    }
    spans.set(ptr, [start, i]);
  };
  value("");
  return spans;
}
