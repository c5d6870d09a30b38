// Browser test of the Plan editor tab against the real vehicle API: starts
// `gannet sim --serve 127.0.0.1:0 --speedup 20`, drives Debian's headless Chromium with
// playwright-core, and plans on the map as an operator would: a survey polygon drawn by clicks
// (its transects drawn from the server's own survey geometry), goto waypoints, an error seen
// at its field and on the map, fixed, a point dragged and one deleted by right-click, upload,
// start, the vehicle moving, the run's track downloaded as GeoJSON, a QGroundControl .plan opened.
//
//   node test/browser/editor.test.mjs --gannet build/bin/gannet --repo . --artifacts build/test-artifacts
//
// Exits 77 (ctest SKIP_RETURN_CODE) when web/ui/node_modules or /usr/bin/chromium is missing.
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { after, before, test } from "node:test";
import assert from "node:assert/strict";
import { pathToFileURL } from "node:url";

const CHROMIUM = "/usr/bin/chromium";
const CHROMIUM_ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
];

function parseArgs(argv) {
  const out = { gannet: null, repo: resolve(import.meta.dirname, "../.."), artifacts: null };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i].replace(/^--/, "");
    if (!(k in out)) throw new Error(`unknown option ${argv[i]}`);
    out[k] = argv[++i];
  }
  out.repo = resolve(out.repo);
  if (out.gannet) out.gannet = resolve(out.gannet);
  out.artifacts = resolve(out.artifacts ?? join(out.repo, "build", "test-artifacts"));
  return out;
}

const opts = parseArgs(process.argv);
const uiDir = join(opts.repo, "web", "ui");
const playwrightEntry = join(uiDir, "node_modules", "playwright-core", "index.mjs");
function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(77);
}
if (!existsSync(playwrightEntry)) skip(`${playwrightEntry} missing: run scripts/build-ui.sh (npm ci in web/ui)`);
if (!existsSync(CHROMIUM)) skip(`${CHROMIUM} missing: apt-get install chromium (scripts/install-deps.sh)`);
if (!(opts.gannet && existsSync(opts.gannet))) {
  console.error(`gannet binary not found: ${opts.gannet}`);
  process.exit(1);
}

const { chromium } = await import(pathToFileURL(playwrightEntry).href);
const TOKEN = `editor-test-${process.pid}`;
const shotDir = join(opts.artifacts, "browser-editor");
rmSync(shotDir, { recursive: true, force: true });
mkdirSync(shotDir, { recursive: true });
const userDataDir = mkdtempSync(join(tmpdir(), "gannet-editor-chromium-"));
const allowedOrigins = [];
const pageErrors = [];
let server = null, baseUrl = null, context = null, page = null;

async function buildUi() {
  await new Promise((ok, fail) => {
    const p = spawn(process.execPath, [join(uiDir, "build.mjs")], { cwd: uiDir, stdio: ["ignore", "inherit", "inherit"] });
    p.on("exit", (code) => (code === 0 ? ok() : fail(new Error(`UI build failed (exit ${code})`))));
  });
}

function startServer() {
  return new Promise((ok, fail) => {
    server = spawn(opts.gannet, ["sim", "--serve", "127.0.0.1:0", "--speedup", "20"], {
      cwd: opts.repo, env: { ...process.env, GANNET_TOKEN: TOKEN }, stdio: ["ignore", "pipe", "pipe"],
    });
    let log = "";
    const timer = setTimeout(() => fail(new Error(`server did not print its URL in 30 s:\n${log}`)), 30000);
    server.stdout.on("data", (d) => {
      log += d.toString();
      const m = /listening on (http:\/\/127\.0\.0\.1:\d+\/)/.exec(log);
      if (m) {
        clearTimeout(timer);
        allowedOrigins.push(m[1], m[1].replace("http", "ws"));
        ok(m[1]);
      }
    });
    server.stderr.on("data", (d) => { log += d.toString(); });
    server.on("exit", (code, sig) => {
      clearTimeout(timer);
      fail(new Error(`server exited early (code ${code}, signal ${sig}):\n${log}`));
      pageErrors.push(`server died (code ${code}, signal ${sig}):\n${log}`);
    });
  });
}

async function shot(name) {
  await page.screenshot({ path: join(shotDir, `${name}.png`), fullPage: true });
}

const byTestId = (id) => page.locator(`[data-testid="${id}"]`);

/// The page position of local NED metres on the map.
async function mapXY(n, e) {
  return page.evaluate(([n, e]) => {
    const m = window.gannet.map;
    const p = m.map.latLngToContainerPoint(m.proj.toLatLng([n, e]));
    const r = document.getElementById("map").getBoundingClientRect();
    return { x: r.left + p.x, y: r.top + p.y };
  }, [n, e]);
}

async function clickMap(n, e, button = "left") {
  const { x, y } = await mapXY(n, e);
  await page.mouse.click(x, y, { button });
}

/// Waits for the editor's next check answer after `action`.
async function checked(action) {
  const before = Number((await byTestId("ed-verdict").getAttribute("data-checked")) ?? 0);
  await action();
  await page.waitForFunction((b) => Number(document.querySelector('[data-testid="ed-verdict"]').dataset.checked ?? 0) > b &&
    document.querySelector('[data-testid="ed-verdict"]').dataset.state !== "checking", before, { timeout: 15000 });
}

const editorPlan = () => page.evaluate(() => structuredClone(window.gannet.editor.plan));
const verdict = () => byTestId("ed-verdict").getAttribute("data-state");

before(async () => {
  await buildUi();
  baseUrl = await startServer();
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS, viewport: { width: 1600, height: 1000 }, acceptDownloads: true,
  });
  page = context.pages()[0] ?? (await context.newPage());
  page.on("pageerror", (e) => pageErrors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error" && !/Failed to load resource/.test(m.text())) pageErrors.push(`console: ${m.text()}`); });
  await context.route((url) => !allowedOrigins.some((o) => url.href.startsWith(o)) && !url.href.startsWith("blob:"),
    (route) => { pageErrors.push(`external request: ${route.request().url()}`); return route.abort(); });
});

after(async () => {
  await context?.close();
  rmSync(userDataDir, { recursive: true, force: true });
  if (server && server.exitCode === null && server.signalCode === null) {
    server.removeAllListeners("exit");
    server.kill("SIGTERM");
  }
});

test("the editor's step kinds and forms come from GET /api/primitives", async () => {
  await page.goto(baseUrl);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await byTestId("token").fill(TOKEN);
  await byTestId("token-save").click();
  await byTestId("tab-editor").click();
  await page.waitForSelector('[data-testid="ed-add-kind"] option', { state: "attached", timeout: 10000 });
  const kinds = await page.$$eval('[data-testid="ed-add-kind"] option', (os) => os.map((o) => o.value));
  const served = (await (await fetch(new URL("/api/primitives", baseUrl))).json()).primitives.map((k) => k.name);
  assert.deepEqual(kinds, served);
  await checked(() => byTestId("ed-new").click());
  assert.equal(await verdict(), "invalid"); // no steps yet
  assert.ok(await page.locator('[data-testid="ed-error"][data-code="plan.no_steps"]').count() >= 1);
});

test("a survey polygon drawn on the map shows the server's transects", async () => {
  await byTestId("ed-tool-survey").click();
  const corners = [[100, 100], [100, 300], [260, 300], [260, 100]];
  for (const [n, e] of corners.slice(0, 3)) await clickMap(n, e);
  await checked(() => clickMap(...corners[3]));
  const plan = await editorPlan();
  assert.equal(plan.steps.length, 1);
  assert.equal(plan.steps[0].do, "survey_grid");
  assert.equal(plan.steps[0].area.length, 4);
  for (let i = 0; i < 4; i++) {
    assert.ok(Math.abs(plan.steps[0].area[i].n - corners[i][0]) < 4 && Math.abs(plan.steps[0].area[i].e - corners[i][1]) < 4,
      `vertex ${i}: ${JSON.stringify(plan.steps[0].area[i])}`);
  }
  // The lines are the server's: geometry of POST /api/plans/check, drawn as the map draws plans.
  const survey = await page.evaluate(() => window.gannet.editor.geometry.paths.find((p) => p.kind === "survey_grid"));
  assert.ok(survey && survey.points.length >= 10, `survey path: ${JSON.stringify(survey)?.slice(0, 200)}`);
  assert.equal(await page.locator("path.plan-path.kind-survey_grid").count(), 1);
  const lines = Number((await byTestId("ed-survey-lines").textContent()).match(/(\d+) survey lines/)[1]);
  assert.ok(lines >= 7 && lines <= 9, `survey lines ${lines}`); // 160 m (or 200 m) across at 20 m spacing
  assert.match(await byTestId("ed-verdict").textContent(), /^✔ valid and verified · \d+ m · .+ · \d+ survey lines( · \d+ warnings?)?$/);
  // Spacing changed in the form: the server regenerates the lines.
  await checked(() => page.locator('[data-testid="ed-field"][data-pointer="/steps/0/spacing_m"] input').fill("40"));
  const fewer = Number((await byTestId("ed-survey-lines").textContent()).match(/(\d+) survey lines/)[1]);
  assert.ok(fewer < lines && fewer >= 3, `lines at 40 m: ${fewer} (at 20 m: ${lines})`);
  assert.equal(await verdict(), "verified");
  await shot("01-survey");
});

test("goto waypoints are added by clicks, with forms from the schema", async () => {
  await byTestId("ed-tool-goto").click();
  await clickMap(300, 0);
  await checked(() => clickMap(0, 0));
  const plan = await editorPlan();
  assert.deepEqual(plan.steps.map((s) => s.do), ["survey_grid", "goto", "goto"]);
  const speed = page.locator('[data-testid="ed-field"][data-pointer="/steps/1/speed_mps"]');
  assert.equal(await speed.locator(".ed-unit").textContent(), "m/s");
  assert.equal(await speed.locator("input").getAttribute("max"), "20");
  assert.equal(await page.locator('[data-testid="ed-field"][data-pointer="/steps/1/radius_m"] input').getAttribute("placeholder"), "default 5");
  assert.equal(await page.locator('[data-testid="ed-field"][data-pointer="/steps/1/on_fail"] select').count(), 1);
  assert.equal(await verdict(), "verified");
});

test("an error shows at its field and on the map, and goes once fixed", async () => {
  const field = page.locator('[data-testid="ed-field"][data-pointer="/steps/1/speed_mps"]');
  await checked(() => field.locator("input").fill("50"));
  assert.equal(await verdict(), "invalid");
  const errs = await field.locator('[data-testid="ed-error"]').evaluateAll((es) => es.map((e) => e.dataset.code));
  assert.ok(errs.includes("param.range"), `errors at the field: ${errs}`);
  assert.match(await field.locator(".ed-hint").textContent(), /≤ 20/); // the schema's range, shown at once
  assert.ok(await byTestId("ed-map-error").count() >= 1, "the error is marked on the map");
  await shot("02-error");
  await checked(() => field.locator("input").fill("1.5"));
  assert.equal(await verdict(), "verified");
  assert.equal(await field.locator('[data-testid="ed-error"]').count(), 0);
  assert.equal(await byTestId("ed-map-error").count(), 0);
});

test("a point is dragged on the map, and right-click deletes a step's point", async () => {
  const marker = page.locator('[data-testid="ed-point"][data-pointer="/steps/2/to"]');
  const box = await marker.boundingBox();
  const from = { x: box.x + box.width / 2, y: box.y + box.height / 2 };
  const to = await mapXY(-40, 60);
  await checked(async () => {
    await page.mouse.move(from.x, from.y);
    await page.mouse.down();
    await page.mouse.move((from.x + to.x) / 2, (from.y + to.y) / 2, { steps: 4 });
    await page.mouse.move(to.x, to.y, { steps: 4 });
    await page.mouse.up();
  });
  const moved = (await editorPlan()).steps[2].to;
  assert.ok(Math.abs(moved.n + 40) < 5 && Math.abs(moved.e - 60) < 5, `dragged to ${JSON.stringify(moved)}`);
  await byTestId("ed-tool-station_keep").click();
  await checked(() => clickMap(-60, 150));
  assert.equal((await editorPlan()).steps.length, 4);
  await checked(() => page.locator('[data-testid="ed-point"][data-pointer="/steps/3/at"]').click({ button: "right" }));
  assert.deepEqual((await editorPlan()).steps.map((s) => s.do), ["survey_grid", "goto", "goto"]);
  // A survey vertex deleted by right-click: the area loses one corner.
  await byTestId("ed-tool-survey").click(); // and off again: clicks on the map add nothing
  await byTestId("ed-tool-survey").click();
  await checked(() => page.locator('[data-testid="ed-point"][data-pointer="/steps/0/area/3"]').click({ button: "right" }));
  assert.equal((await editorPlan()).steps[0].area.length, 3);
  assert.equal(await verdict(), "verified");
});

test("upload and start from the editor: the vehicle flies the plan", async () => {
  await byTestId("ed-start").click();
  await page.waitForSelector('[data-testid="mission-state"][data-state="running"]', { timeout: 20000 });
  const id = await byTestId("ed-result").getAttribute("data-plan-id");
  const stored = await (await fetch(new URL(`/api/plans/${id}`, baseUrl))).json();
  assert.deepEqual(stored.plan, await editorPlan());
  assert.equal(await page.$eval('[data-testid="plan-select"]', (s) => s.value), id);
  const pos = () => page.evaluate(() => {
    const m = document.querySelector('[data-testid="vehicle-marker"]');
    return m ? [Number(m.dataset.n), Number(m.dataset.e)] : null;
  });
  await page.waitForFunction(() => document.querySelector('[data-testid="vehicle-marker"]'), null, { timeout: 15000 });
  const p0 = await pos();
  await page.waitForFunction((p) => {
    const m = document.querySelector('[data-testid="vehicle-marker"]');
    return m && Math.hypot(Number(m.dataset.n) - p[0], Number(m.dataset.e) - p[1]) > 5;
  }, p0, { timeout: 30000 });
  await shot("03-running");
});

test("a stored plan opens again; parallel branches with signals are edited as nested lists", async () => {
  const id = await byTestId("ed-result").getAttribute("data-plan-id");
  const before = await editorPlan();
  await checked(() => byTestId("ed-new").click());
  assert.equal((await editorPlan()).steps.length, 0);
  await checked(() => page.selectOption('[data-testid="ed-stored"]', id));
  assert.deepEqual(await editorPlan(), before);
  // A fork after the last step: one branch raises s1, the other waits for it.
  await page.locator('[data-testid="ed-step"][data-pointer="/steps/2"]').click({ position: { x: 5, y: 5 } });
  await checked(() => byTestId("ed-add-parallel").click());
  assert.deepEqual((await editorPlan()).steps[3].parallel, [[], []]);
  await page.selectOption('[data-testid="ed-add-kind"]', "signal");
  await checked(() => page.locator('[data-pointer="/steps/3/parallel/0"] [data-testid="ed-add-here"]').click());
  await page.selectOption('[data-testid="ed-add-kind"]', "wait_signal");
  await checked(() => page.locator('[data-pointer="/steps/3/parallel/1"] [data-testid="ed-add-here"]').click());
  let plan = await editorPlan();
  assert.equal(plan.steps[3].parallel[0][0].do, "signal");
  assert.equal(plan.steps[3].parallel[1][0].do, "wait_signal");
  // Their names are missing: each error is at the nested step's field.
  assert.equal(await verdict(), "invalid");
  const nameField = page.locator('[data-testid="ed-field"][data-pointer="/steps/3/parallel/1/0/name"]');
  assert.ok(await nameField.locator('[data-testid="ed-error"]').count() >= 1, "error at the wait_signal's name");
  await page.locator('[data-testid="ed-field"][data-pointer="/steps/3/parallel/0/0/name"] input').fill("s1");
  await checked(() => nameField.locator("input").fill("s1"));
  assert.equal(await verdict(), "verified");
  // Waiting for a signal nobody raises: the checker's signal.never_raised, at that field.
  await checked(() => nameField.locator("input").fill("s2"));
  const codes = await nameField.locator('[data-testid="ed-error"]').evaluateAll((es) => es.map((e) => e.dataset.code));
  assert.ok(codes.includes("signal.never_raised"), `codes at the field: ${codes}`);
  await checked(() => nameField.locator("input").fill("s1"));
  // Reordered: the fork moves up one place.
  await checked(() => page.locator('[data-testid="ed-step"][data-pointer="/steps/3"] button[title="Move up"]').first().click());
  plan = await editorPlan();
  assert.ok(Array.isArray(plan.steps[2].parallel), "the fork is now third");
  assert.equal(await verdict(), "verified");
  await shot("03b-parallel");
});

test("the run's track downloads as GeoJSON from the Mission tab", async () => {
  await byTestId("tab-mission").click();
  const [download] = await Promise.all([page.waitForEvent("download", { timeout: 15000 }), byTestId("download-geojson").click()]);
  const doc = JSON.parse(readFileSync(await download.path(), "utf8"));
  assert.equal(doc.type, "FeatureCollection");
  assert.equal(doc.gannet.frame, "local_ned_m"); // the drawn plan has no origin
  assert.ok(doc.features.some((f) => f.properties.feature === "estimated_track"));
  assert.match(download.suggestedFilename(), /^run-\d+\.geojson$/);
  const [gpx] = await Promise.all([byTestId("download-gpx").click(), page.waitForSelector('[data-testid="download-result"]:has-text("422")')]);
  assert.match(await byTestId("download-result").textContent(), /no "origin"/);
});

test("a QGroundControl .plan opens in the editor through the import route", async () => {
  await byTestId("tab-editor").click();
  await checked(() => page.setInputFiles('[data-testid="ed-file"]', join(opts.repo, "test/missions/qgc/survey_fence.plan")));
  const plan = await editorPlan();
  assert.equal(plan.name, "survey_fence");
  assert.deepEqual(plan.steps.map((s) => s.do), ["goto", "survey_grid", "goto"]);
  assert.match(await byTestId("ed-result").textContent(), /QGroundControl with 5 warning/);
  const warned = await page.$$eval('[data-testid="ed-import-warnings"] li', (ls) => ls.map((l) => l.dataset.pointerQgc));
  assert.ok(warned.includes("/mission/items/2/command") && warned.includes("/geoFence/polygons/1"), `warnings at ${warned}`);
  assert.equal(await verdict(), "verified");
  assert.equal(await page.locator('[data-testid="ed-point"][data-role="geofence"]').count(), 4);
  // Save downloads exactly the plan being edited.
  const [saved] = await Promise.all([page.waitForEvent("download", { timeout: 15000 }), byTestId("ed-save").click()]);
  assert.equal(saved.suggestedFilename(), "survey_fence.json");
  assert.deepEqual(JSON.parse(readFileSync(await saved.path(), "utf8")), plan);
  await shot("04-qgc");
});

test("on lat/lon with tiles: the imported plan is drawn about its origin and clicks add points there", async () => {
  // The tiles 404 on this server (no tile server here): the map still switches to Web Mercator.
  const tiles = new URL("tiles/{z}/{x}/{y}.png", baseUrl).href;
  await page.goto(`${baseUrl}?tiles=${encodeURIComponent(tiles)}`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  await byTestId("tab-editor").click();
  await page.waitForSelector('[data-testid="ed-add-kind"] option', { state: "attached", timeout: 10000 });
  await checked(() => page.setInputFiles('[data-testid="ed-file"]', join(opts.repo, "test/missions/qgc/survey_fence.plan")));
  await page.waitForSelector('#map[data-mode="tiles"]', { timeout: 10000 });
  assert.equal(await page.locator('[data-testid="ed-point"][data-role="geofence"]').count(), 4);
  assert.equal(await page.locator("path.plan-path.kind-survey_grid").count(), 1);
  // The first fence vertex is drawn where its lat/lon is on the Web-Mercator map.
  const [lat, lon] = [38.699, -9.4015];
  const drawn = await page.evaluate(() => {
    const m = document.querySelector('[data-testid="ed-point"][data-pointer="/limits/geofence/0"]');
    const r = m.getBoundingClientRect(), box = document.getElementById("map").getBoundingClientRect();
    const ll = window.gannet.map.map.containerPointToLatLng([r.left + r.width / 2 - box.left, r.top + r.height / 2 - box.top]);
    return [ll.lat, ll.lng];
  });
  assert.ok(Math.abs(drawn[0] - lat) < 2e-5 && Math.abs(drawn[1] - lon) < 2e-5, `vertex drawn at ${drawn}`);
  await page.evaluate(() => window.gannet.map.map.setView(window.gannet.map.proj.toLatLng([120, 100]), 17));
  await byTestId("ed-tool-goto").click();
  await checked(() => clickMap(120, 100));
  const plan = await editorPlan();
  const added = plan.steps[plan.steps.length - 1];
  assert.equal(added.do, "goto");
  assert.ok(Math.abs(added.to.n - 120) < 2 && Math.abs(added.to.e - 100) < 2, `goto at ${JSON.stringify(added.to)}`);
  assert.equal(await verdict(), "verified");
  await shot("05-tiles");
});

test("no page errors and no request left the server", () => {
  assert.deepEqual(pageErrors, []);
});
