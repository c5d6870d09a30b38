// Browser test of the shore's fleet view, over TLS end to end: two `gannet sim PLAN --serve`
// vehicles speaking HTTPS only (a throwaway CA and certificate made here with the openssl CLI),
// one `gannet shore` linked to both over https:// with --tls-ca and serving its own UI over
// HTTPS, and headless Chromium (--ignore-certificate-errors: it does not know the test's CA)
// loading the shore's UI. Checks: the page and its live WebSocket (wss://) come up, both
// vehicles are on the one map with a state badge and their current step, and a click on a
// vehicle's marker selects it.
//
//   node test/browser/fleet.test.mjs --gannet build/bin/gannet --repo . --artifacts build/test-artifacts
//
// Exits 77 (ctest SKIP_RETURN_CODE) when web/ui/node_modules, /usr/bin/chromium or openssl is missing.
import { spawn, spawnSync } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { request } from "node:https";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { after, before, test } from "node:test";
import assert from "node:assert/strict";
import { pathToFileURL } from "node:url";

const CHROMIUM = "/usr/bin/chromium";
const CHROMIUM_ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
  "--ignore-certificate-errors",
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
if (spawnSync("openssl", ["version"]).status !== 0) skip("openssl missing (scripts/install-deps.sh)");
if (!(opts.gannet && existsSync(opts.gannet))) {
  console.error(`gannet binary not found: ${opts.gannet}`);
  process.exit(1);
}

const { chromium } = await import(pathToFileURL(playwrightEntry).href);
const TOKEN = `fleet-test-${process.pid}`;
const shotDir = join(opts.artifacts, "browser-fleet");
rmSync(shotDir, { recursive: true, force: true });
mkdirSync(shotDir, { recursive: true });
const work = mkdtempSync(join(tmpdir(), "gannet-fleet-ui-"));
const userDataDir = join(work, "chromium");

/// A CA and a server certificate for 127.0.0.1 signed by it.
function makePki(dir) {
  const ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-days", "1"];
  const run = (args) => {
    const r = spawnSync("openssl", args, { cwd: dir, encoding: "utf8" });
    if (r.status !== 0) throw new Error(`openssl ${args.join(" ")}: ${r.stderr}`);
  };
  run(["req", "-x509", ...ec, "-subj", "/CN=gannet-fleet-test-ca", "-keyout", "ca.key", "-out", "ca.crt"]);
  run(["req", ...ec, "-subj", "/CN=127.0.0.1", "-keyout", "server.key", "-out", "server.csr"]);
  writeFileSync(join(dir, "ext.cnf"), "subjectAltName=IP:127.0.0.1,DNS:localhost\n");
  run(["x509", "-req", "-days", "1", "-in", "server.csr", "-CA", "ca.crt", "-CAkey", "ca.key", "-CAcreateserial",
    "-extfile", "ext.cnf", "-out", "server.crt"]);
  return { ca: join(dir, "ca.crt"), cert: join(dir, "server.crt"), key: join(dir, "server.key") };
}
const pki = makePki(work);
const tlsArgs = ["--tls-cert", pki.cert, "--tls-key", pki.key];

/// GET over HTTPS verified against the test's CA (Node's fetch cannot be given a CA).
function getJson(url) {
  return new Promise((ok, fail) => {
    const req = request(url, { ca: readFileSync(pki.ca), headers: { Accept: "application/json" } }, (res) => {
      let text = "";
      res.on("data", (d) => { text += d; });
      res.on("end", () => { try { ok(JSON.parse(text)); } catch (e) { fail(e); } });
    });
    req.on("error", fail);
    req.end();
  });
}

const servers = [];
function startGannet(args, pattern) {
  return new Promise((ok, fail) => {
    const proc = spawn(opts.gannet, args, { cwd: opts.repo, env: { ...process.env, GANNET_TOKEN: TOKEN }, stdio: ["ignore", "pipe", "pipe"] });
    servers.push(proc);
    let log = "";
    const timer = setTimeout(() => fail(new Error(`gannet ${args[0]} did not print its URL in 30 s:\n${log}`)), 30000);
    proc.stdout.on("data", (d) => {
      log += d.toString();
      const m = pattern.exec(log);
      if (m) {
        clearTimeout(timer);
        ok(m[1]);
      }
    });
    proc.stderr.on("data", (d) => { log += d.toString(); });
    proc.on("exit", (code, sig) => {
      clearTimeout(timer);
      fail(new Error(`gannet ${args[0]} exited early (code ${code}, signal ${sig}):\n${log}`));
    });
  });
}

/// A plan straight out along `bearing` (north or east) for 300 m: the two vehicles part ways.
function planFile(name, to) {
  const file = join(work, `${name}.json`);
  writeFileSync(file, JSON.stringify({
    gannet_plan: 1, name, vehicle: "delfim",
    steps: [
      { id: "out", do: "goto", to, speed_mps: 1.5, radius_m: 5 },
      { id: "hold", do: "station_keep", at: to, radius_m: 5, duration_s: 600 },
    ],
  }));
  return file;
}

let page = null;
let context = null;
let shore = null;
const pageErrors = [];

before(async () => {
  await new Promise((ok, fail) => {
    const p = spawn(process.execPath, [join(uiDir, "build.mjs")], { cwd: uiDir, stdio: ["ignore", "inherit", "inherit"] });
    p.on("exit", (code) => (code === 0 ? ok() : fail(new Error(`UI build failed (exit ${code})`))));
  });
  const listening = /listening on (https:\/\/127\.0\.0\.1:\d+)\//;
  const alpha = await startGannet(["sim", planFile("north", { n: 300, e: 0 }), "--serve", "127.0.0.1:0", "--speedup", "2",
    "--db", join(work, "alpha.db"), "--quiet", ...tlsArgs], listening);
  const bravo = await startGannet(["sim", planFile("east", { n: 0, e: 300 }), "--serve", "127.0.0.1:0", "--speedup", "2",
    "--db", join(work, "bravo.db"), "--quiet", ...tlsArgs], listening);
  shore = await startGannet(["shore", "--vehicle", `alpha=${alpha}`, "--vehicle", `bravo=${bravo}`, "--tls-ca", pki.ca,
    ...tlsArgs, "--db", join(work, "shore.db"), "--listen", "127.0.0.1:0", "--name", "shore-ui-test"],
  /shore listening on (https:\/\/127\.0\.0\.1:\d+)\//);
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS, viewport: { width: 1600, height: 1000 }, ignoreHTTPSErrors: true,
  });
  page = context.pages()[0] ?? (await context.newPage());
  page.on("pageerror", (e) => pageErrors.push(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error" && !/Failed to load resource/.test(m.text())) pageErrors.push(`console: ${m.text()}`); });
  await context.route((url) => !url.href.startsWith(shore) && !url.href.startsWith(shore.replace("https", "wss")),
    (route) => { pageErrors.push(`external request: ${route.request().url()}`); return route.abort(); });
});

after(async () => {
  await context?.close();
  for (const proc of servers) {
    if (proc.exitCode !== null || proc.signalCode !== null) continue;
    proc.removeAllListeners("exit");
    proc.kill("SIGTERM");
  }
  rmSync(work, { recursive: true, force: true });
});

const marker = (name) => page.locator(`[data-testid="fleet-marker"][data-vehicle="${name}"]`);

test("the shore links to both vehicles over https and serves its UI and live feed over https/wss", async () => {
  for (let i = 0; i < 200; i++) {
    const v = (await getJson(`${shore}/api/vehicles`).catch(() => null))?.vehicles ?? [];
    if (v.length === 2 && v.every((x) => x.link === "up" && x.state === "running")) break;
    await new Promise((r) => setTimeout(r, 100));
  }
  const vehicles = (await getJson(`${shore}/api/vehicles`)).vehicles;
  assert.deepEqual(vehicles.map((v) => [v.name, v.link, v.url.slice(0, 8)]), [["alpha", "up", "https://"], ["bravo", "up", "https://"]]);
  await page.goto(`${shore}/?vehicle=alpha`);
  assert.equal(new URL(page.url()).protocol, "https:");
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  // The live feed is the shore's /ws, over TLS since the page is.
  await page.waitForSelector('[data-testid="link-status"][data-link="up"]', { timeout: 15000 });
});

test("both vehicles are on the one map with their state and step, and a click selects one", async () => {
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="fleet-marker"]').length === 2, null, { timeout: 15000 });
  for (const name of ["alpha", "bravo"]) {
    await page.waitForSelector(`[data-testid="fleet-marker"][data-vehicle="${name}"] [data-testid="fleet-state"][data-state="running"]`, { timeout: 15000 });
  }
  assert.equal(await marker("alpha").getAttribute("data-selected"), "true");
  assert.equal(await marker("bravo").getAttribute("data-selected"), "false");
  assert.ok(["out", "hold"].includes(await marker("bravo").locator('[data-testid="fleet-step"]').textContent()));
  // Far enough apart on screen to click one and not the other (north vs east of the start).
  await page.waitForFunction(() => {
    const [a, b] = ["alpha", "bravo"].map((n) => document.querySelector(`[data-testid="fleet-marker"][data-vehicle="${n}"]`).getBoundingClientRect());
    return Math.hypot(a.x - b.x, a.y - b.y) > 150;
  }, null, { timeout: 60000 });
  const a = await marker("alpha").getAttribute("data-n");
  const b = await marker("bravo").getAttribute("data-e");
  assert.ok(Number(a) > 20 && Number(b) > 20, `alpha went north (${a}), bravo east (${b})`);
  // Each vehicle's track so far is drawn too.
  assert.ok(await page.locator("path.fleet-track").count() >= 2);
  await page.screenshot({ path: join(shotDir, "01-fleet-alpha.png") });

  await marker("bravo").locator(".fleet-arrow").click();
  await page.waitForFunction(() => document.querySelector('[data-testid="vehicle-select"]').value === "bravo", null, { timeout: 10000 });
  await page.waitForSelector('[data-testid="fleet-marker"][data-vehicle="bravo"][data-selected="true"]', { timeout: 10000 });
  assert.equal(await marker("alpha").getAttribute("data-selected"), "false");
  assert.match(page.url(), /vehicle=bravo/);
  // The panels follow bravo now: its own marker (the mission map's) is where the fleet shows it.
  await page.waitForSelector('[data-testid="vehicle-marker"]', { timeout: 15000 });
  await page.waitForSelector('[data-testid="mission-state"][data-state="running"]', { timeout: 15000 });
  await page.screenshot({ path: join(shotDir, "02-fleet-bravo-selected.png") });
  assert.deepEqual(pageErrors, []);
});
