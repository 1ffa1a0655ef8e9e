// Builds the console into OUT (default build/web of the source tree): type-checks with tsc, bundles src/main.ts
// and its npm imports with esbuild into one app.js and one app.css, copies index.html. Nothing is
// fetched at run time: the page works offline.
import { execFileSync } from 'node:child_process';
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import * as esbuild from 'esbuild';

const here = dirname(fileURLToPath(import.meta.url));
const out = resolve(process.argv[2] ?? join(here, '..', '..', '..', 'build', 'web'));
mkdirSync(out, { recursive: true });
execFileSync(process.execPath, [join(here, 'node_modules', 'typescript', 'bin', 'tsc'), '-p', here], {
  stdio: 'inherit',
});
await esbuild.build({
  entryPoints: [join(here, 'src', 'main.ts')],
  bundle: true,
  format: 'iife',
  target: 'es2020',
  minify: true,
  sourcemap: true,
  outfile: join(out, 'app.js'),
  logLevel: 'warning',
});
const css = [join(here, 'node_modules', 'uplot', 'dist', 'uPlot.min.css'), join(here, 'src', 'style.css')]
  .map((f) => readFileSync(f, 'utf8'))
  .join('\n');
writeFileSync(join(out, 'app.css'), css);
copyFileSync(join(here, 'index.html'), join(out, 'index.html'));
console.log(`console built into ${out}`);
