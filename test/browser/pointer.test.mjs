// Unit test of web/ui/src/pointer.js: JSON pointers of the plan checker -> text offsets in the
// editor. Plain node, no browser.
import { test } from "node:test";
import assert from "node:assert/strict";
import { locatePointer } from "../../web/ui/src/pointer.js";

const text = `{
  "name": "p",
  "steps": [
    {"id": "a", "speed_mps": -1},
    {"id": "b~c/d", "path": [{"n": 1.5e2, "e": -3}]}
  ],
  "esc": {"a/b": true, "m~n": null, "q\\"x": "s\\u0041"}
}`;
const at = (p) => {
  const r = locatePointer(text, p);
  return r && { exact: r.exact, text: text.slice(r.start, r.end) };
};

test("exact members and array elements", () => {
  assert.deepEqual(at("/steps/0/speed_mps"), { exact: true, text: "-1" });
  assert.deepEqual(at("/steps/1/path/0/n"), { exact: true, text: "1.5e2" });
  assert.deepEqual(at("/steps/1/id"), { exact: true, text: '"b~c/d"' });
  assert.deepEqual(at("/name"), { exact: true, text: '"p"' });
});

test("RFC 6901 escapes ~0 and ~1, and JSON string escapes in keys", () => {
  assert.deepEqual(at("/esc/a~1b"), { exact: true, text: "true" });
  assert.deepEqual(at("/esc/m~0n"), { exact: true, text: "null" });
  assert.deepEqual(at('/esc/q"x'), { exact: true, text: '"s\\u0041"' });
});

test("the root pointer is the whole document", () => {
  assert.deepEqual(at(""), { exact: true, text });
});

test("a missing member points at the opening bracket of its nearest parent", () => {
  assert.deepEqual(at("/steps/0/to"), { exact: false, text: "{" });
  assert.deepEqual(at("/vehicle"), { exact: false, text: "{" });
  assert.deepEqual(at("/steps/7/id"), { exact: false, text: "[" });
});

test("text that is not JSON gives null", () => {
  assert.equal(locatePointer('{"a": ', "/a"), null);
  assert.equal(locatePointer("{'a': 1}", "/a"), null);
});
