// Unit test of web/ui/src/plan_model.js: the plan editor's JSON-pointer model. Plain node.
import { test } from "node:test";
import assert from "node:assert/strict";
import {
  editablePoints, errorPosition, freshId, getAt, moveAt, nearestPointer, pointFromNe, pointNe, removeAt, setAt, walkSteps,
} from "../../web/ui/src/plan_model.js";

const plan = () => ({
  gannet_plan: 1, name: "p", vehicle: "delfim",
  limits: { geofence: [{ n: -10, e: -10 }, { n: -10, e: 10 }, { n: 10, e: 10 }] },
  targets: { "ship/1": { start: { n: 5, e: 5 }, heading_deg: 0, speed_mps: 1 } },
  steps: [
    { id: "a", do: "goto", to: { n: 1, e: 2 }, speed_mps: 1 },
    { id: "par", parallel: [[{ id: "b", do: "station_keep", at: { n: 3, e: 4 }, duration_s: 5 }], [{ id: "c", do: "wait", duration_s: 1 }]] },
    { id: "rep", repeat: 2, steps: [{ id: "d", do: "follow_path", path: [{ n: 0, e: 0 }, { n: 9, e: 9 }], speed_mps: 1 }] },
  ],
});

test("pointers read, write, delete and move, with RFC 6901 escapes", () => {
  const p = plan();
  assert.equal(getAt(p, "/steps/1/parallel/0/0/id"), "b");
  assert.equal(getAt(p, "/targets/ship~11/speed_mps"), 1);
  assert.equal(getAt(p, "/steps/9/id"), undefined);
  setAt(p, "/steps/0/speed_mps", 2);
  assert.equal(p.steps[0].speed_mps, 2);
  setAt(p, "/steps/0/speed_mps", undefined);
  assert.equal("speed_mps" in p.steps[0], false);
  removeAt(p, "/limits/geofence/0");
  assert.equal(p.limits.geofence.length, 2);
  assert.equal(moveAt(p, "/steps/0", 1), "/steps/1");
  assert.deepEqual(p.steps.map((s) => s.id), ["par", "a", "rep"]);
  assert.equal(moveAt(p, "/steps/0", -1), "/steps/0"); // already first
});

test("steps are walked depth-first with their pointers; fresh ids are unused", () => {
  const ptrs = walkSteps(plan()).map((s) => `${s.step.id}@${s.pointer}`);
  assert.deepEqual(ptrs, ["a@/steps/0", "par@/steps/1", "b@/steps/1/parallel/0/0", "c@/steps/1/parallel/1/0", "rep@/steps/2", "d@/steps/2/steps/0"]);
  const p = plan();
  p.steps.push({ id: "goto1" });
  assert.equal(freshId(p, "goto"), "goto2");
});

test("editable points carry their pointer and role; lat/lon points go through the origin", () => {
  const pts = editablePoints(plan());
  const roles = Object.fromEntries(pts.map((q) => [q.pointer, q.role]));
  assert.equal(roles["/steps/0/to"], "to");
  assert.equal(roles["/steps/1/parallel/0/0/at"], "at");
  assert.equal(roles["/steps/2/steps/0/path/1"], "path");
  assert.equal(roles["/limits/geofence/2"], "geofence");
  assert.equal(roles["/targets/ship~11/start"], "target");
  const geo = { origin: { lat: 38.7, lon: -9.4 } };
  const ne = pointNe(geo, { lat: 38.701, lon: -9.4 });
  assert.ok(Math.abs(ne[0] - 111.3) < 0.5 && Math.abs(ne[1]) < 1e-9, `${ne}`); // 0.001° of latitude ≈ 111 m
  const back = pointFromNe(geo, ne, { lat: 0, lon: 0 });
  assert.ok(Math.abs(back.lat - 38.701) < 1e-7 && Math.abs(back.lon + 9.4) < 1e-7);
  assert.deepEqual(pointFromNe(geo, [1.23, 4.56]), { n: 1.2, e: 4.6 });
  assert.equal(pointNe({}, { lat: 1, lon: 2 }), null); // no origin: cannot be placed
});

test("errors find their field (or its nearest holder) and their position", () => {
  const have = new Set(["/steps/0", "/steps/0/speed_mps", ""]);
  assert.equal(nearestPointer("/steps/0/speed_mps", (p) => have.has(p)), "/steps/0/speed_mps");
  assert.equal(nearestPointer("/steps/0/to/n", (p) => have.has(p)), "/steps/0");
  assert.equal(nearestPointer("/nothing", (p) => have.has(p)), "");
  const p = plan();
  assert.deepEqual(errorPosition(p, "/steps/0/to"), [1, 2]);
  assert.deepEqual(errorPosition(p, "/steps/0/speed_mps"), [1, 2]); // the step's own point
  assert.deepEqual(errorPosition(p, "/steps/2/steps/0/path"), [0, 0]);
  assert.equal(errorPosition(p, "/vehicle"), null);
});
