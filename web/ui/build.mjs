// Bundles the operator UI into dist/: index.html, app.js (+ the lazily loaded Graphviz chunk),
// app.css and the Leaflet images it references. Everything is local: no CDN at run time.
import * as esbuild from "esbuild";
import { createHash } from "node:crypto";
import { mkdir, readFile, rm, writeFile } from "node:fs/promises";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const dist = join(here, "dist");
const watch = process.argv.includes("--watch");

await rm(dist, { recursive: true, force: true });
await mkdir(dist, { recursive: true });

const options = {
  absWorkingDir: here,
  entryPoints: { app: "src/main.js" }, // main.js imports app.css -> dist/app.css
  outdir: dist,
  bundle: true,
  format: "esm",
  splitting: true, // @viz-js/viz (~1.2 MB of wasm) loads only when the net view opens
  minify: !watch,
  sourcemap: true,
  target: ["chrome110", "firefox115", "safari16"],
  entryNames: "[name]",
  chunkNames: "chunks/[name]-[hash]",
  assetNames: "assets/[name]-[hash]",
  loader: { ".png": "file", ".svg": "file" },
  logLevel: "info",
};

/// index.html references app.js/app.css with ?v=CONTENT_HASH: the server lets browsers cache
/// everything but index.html, so a new build must change the URLs it loads.
async function writeIndex() {
  let html = await readFile(join(here, "src", "index.html"), "utf8");
  for (const name of ["app.js", "app.css"]) {
    const hash = createHash("sha256").update(await readFile(join(dist, name))).digest("hex").slice(0, 12);
    html = html.replace(`"${name}"`, `"${name}?v=${hash}"`);
  }
  await writeFile(join(dist, "index.html"), html);
}

const indexPlugin = { name: "index", setup(b) { b.onEnd(async (r) => { if (!r.errors.length) await writeIndex(); }); } };
options.plugins = [indexPlugin];

if (watch) {
  const ctx = await esbuild.context(options);
  await ctx.watch();
} else {
  await esbuild.build(options);
}
