// Unit test of web/ui/src/step_progress.js: the browser's estimate of the current step's
// progress and ETA from the plan geometry. Plain node, no browser.
import { test } from "node:test";
import assert from "node:assert/strict";
import { StepProgress } from "../../web/ui/src/step_progress.js";

// Two 800 m survey lines 150 m apart joined by a 150 m leg: 1750 m in all.
const geometry = {
  paths: [{ step: "survey", kind: "survey_grid", points: [[0, 0], [0, 800], [150, 800], [150, 0]] }],
};
const plan = {
  steps: [
    { id: "survey", do: "survey_grid", speed_mps: 1.0 },
    { id: "p", do: "parallel", branches: [[{ id: "hold", do: "station_keep", duration_s: 60 }]] },
  ],
};
const close = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b} (±${tol})`);

test("progress along the path and ETA at the step's planned speed", () => {
  const sp = new StepProgress();
  sp.reset(geometry, plan);
  const r = sp.estimate("survey", { n: 2, e: 400 }, 400, 1.3);
  close(r.pct, (100 * 400) / 1750, 1e-9, "pct");
  close(r.eta_s, 1350, 1e-9, "eta at 1.0 m/s, not the current 1.3 m/s");
});

test("a page loaded mid-step finds the vehicle on the second line", () => {
  const sp = new StepProgress();
  sp.reset(geometry, plan);
  const r = sp.estimate("survey", { n: 149, e: 300 }, 1000, 1);
  close(r.pct, (100 * (800 + 150 + 500)) / 1750, 0.01, "pct");
});

test("once on the first line it does not jump to the parallel one, nor go backwards", () => {
  const sp = new StepProgress();
  sp.reset(geometry, plan);
  sp.estimate("survey", { n: 0, e: 100 }, 100, 1);
  // 76 m off the first line, 74 m off the second: still the first line, 200 m along.
  close(sp.estimate("survey", { n: 76, e: 200 }, 200, 1).pct, (100 * 200) / 1750, 0.01, "first line");
  close(sp.estimate("survey", { n: 0, e: 150 }, 250, 1).pct, (100 * 200) / 1750, 0.01, "never backwards");
  sp.restart();
  close(sp.estimate("survey", { n: 0, e: 150 }, 250, 1).pct, (100 * 150) / 1750, 0.01, "a new run starts over");
});

test("a station-keeping step, nested in a parallel branch, goes by its duration", () => {
  const sp = new StepProgress();
  sp.reset(geometry, plan);
  assert.deepEqual(sp.estimate("hold", { n: 0, e: 0 }, 15, 0), { pct: 25, eta_s: 45, how: "duration" });
  assert.equal(sp.estimate("hold", { n: 0, e: 0 }, 90, 0).pct, 100);
});

test("unknown step or no position gives null", () => {
  const sp = new StepProgress();
  sp.reset(geometry, plan);
  assert.equal(sp.estimate("nope", { n: 0, e: 0 }, 1, 1), null);
  assert.equal(sp.estimate("survey", { n: null, e: null }, 1, 1), null);
  assert.equal(sp.estimate(null, { n: 0, e: 0 }, 1, 1), null);
});
