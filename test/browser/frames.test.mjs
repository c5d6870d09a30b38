// Unit test of web/ui/src/frames.js: the fleet view carrying a vehicle's metres from its plan's
// origin to the map's. Plain node, no browser.
import { test } from "node:test";
import assert from "node:assert/strict";
import { reframe } from "../../web/ui/src/frames.js";

const close = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b} (±${tol})`);
const A = { lat: 38.7, lon: -9.1 };
// 0.001° of latitude or longitude, in metres on the map's sphere (R = 6378137 m).
const ARC_M = (0.001 * Math.PI / 180) * 6378137;

test("unchanged without both origins, or between the same origin", () => {
  assert.deepEqual(reframe([12.5, -3], null, A), [12.5, -3]);
  assert.deepEqual(reframe([12.5, -3], A, null), [12.5, -3]);
  assert.deepEqual(reframe([12.5, -3], A, { ...A }), [12.5, -3]);
});

test("an origin 0.001° further north puts the other's origin 111 m south of it", () => {
  const [n, e] = reframe([0, 0], A, { lat: A.lat + 0.001, lon: A.lon });
  close(n, -ARC_M, 1e-6, "north");
  close(e, 0, 1e-9, "east");
});

test("an origin 0.001° further east: the metres of a degree of longitude shrink with cos(lat)", () => {
  const [n, e] = reframe([0, 0], A, { lat: A.lat, lon: A.lon + 0.001 });
  close(n, 0, 1e-9, "north");
  close(e, -ARC_M * Math.cos(A.lat * Math.PI / 180), 1e-6, "east");
});

test("there and back again is the identity (to a micrometre)", () => {
  const B = { lat: 38.705, lon: -9.093 };
  for (const p of [[0, 0], [250, -400], [-1200, 900]]) {
    const [n, e] = reframe(reframe(p, A, B), B, A);
    close(n, p[0], 1e-6, `north of ${p}`);
    close(e, p[1], 1e-6, `east of ${p}`);
  }
});
