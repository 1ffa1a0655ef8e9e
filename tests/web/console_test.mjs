// The browser console in a real browser: Debian's chromium, headless, driven by playwright-core
// (apps/console/web/node_modules), against the real imavm_sim and imavm_view processes on loopback.
//
//   node tests/web/console_test.mjs CASE --bin BUILD_DIR --src SOURCE_DIR --tmp DIR
//
// CASE:
//   replay  imavm_view serves a finished run: at 200 seeded instants the robots and walkers the page
//           drew are the log's poses at that instant, and the canvas shows each robot's colour where
//           its chassis is
//   drive   imavm_sim --console --device web: the page connects, a held arrow key changes the
//           command that reaches the slave (cmd_long in the streamed log) and moves the leader,
//           releasing it stops the leader; a malformed drive message is refused with a reason;
//           a killed imavm_sim shows as a lost link
//   slave   imavm_slave --console beside imavm_master over Cyclone DDS on loopback: the page shows
//           the slave's run live, view-only (a drive message is refused), and the run's end
//   master  imavm_master --console --device web beside imavm_slave over Cyclone DDS: the page
//           drives the remote formation (a held key moves the leader the slave simulates, seen
//           back through the formation state) and a killed slave shows as a lost link
//   fifty   the 51-robot scenario live: the page receives and draws 20 rows a second; prints the
//           latency from a row's arrival to the end of the frame that drew it
// Exit 0: passed; 1: failed (the reason on stderr).
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, readdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join, resolve } from 'node:path';

const args = process.argv.slice(2);
const kase = args[0];
const opt = (name, def) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : def;
};
const bin = resolve(opt('--bin'));
const src = resolve(opt('--src'));
const tmp = mkdtempSync(join(opt('--tmp', '/tmp'), `console-${kase}-`));
if (!existsSync('/usr/bin/chromium')) {
  console.error('FAIL: /usr/bin/chromium is not installed (scripts/bootstrap.sh web installs it)');
  process.exit(1);
}
const require = createRequire(join(src, 'apps', 'console', 'web', 'package.json'));
const { chromium } = require('playwright-core');

const children = [];
function fail(msg) {
  console.error(`FAIL (${kase}): ${msg}`);
  for (const c of children) c.kill('SIGKILL');
  process.exit(1);
}
function check(cond, msg) {
  if (!cond) fail(msg);
}
process.on('unhandledRejection', (e) => fail(String(e?.stack ?? e)));

/// Starts an imavm program that prints "... at http://HOST:PORT/ ..." and resolves with its URL.
function serve(program, argv, env = process.env) {
  return new Promise((resolve, reject) => {
    const p = spawn(join(bin, 'apps', program), argv, { stdio: ['ignore', 'pipe', 'pipe'], env });
    children.push(p);
    let out = '';
    let err = '';
    const timer = setTimeout(() => reject(new Error(`${program} printed no URL in 20 s: ${out} ${err}`)), 20000);
    p.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/(http:\/\/[0-9.]+:[0-9]+\/)/);
      if (m) {
        clearTimeout(timer);
        resolve({ proc: p, url: m[1] });
      }
    });
    p.stderr.on('data', (d) => (err += d));
    p.on('exit', (code) => reject(new Error(`${program} exited (${code}) before serving: ${err}`)));
  });
}

function simRun(scenario, sets, outDir) {
  const r = spawnSync(
    join(bin, 'apps', 'imavm_sim'),
    [join(src, 'config', 'scenarios', scenario), '--out', outDir, '-q', ...sets.flatMap((s) => ['--set', s])],
    { encoding: 'utf8' },
  );
  check(r.status === 0, `imavm_sim ${scenario} exited ${r.status}: ${r.stderr}`);
  const name = readdirSync(outDir).find((d) => !d.startsWith('.'));
  return join(outDir, name);
}

async function browser() {
  const b = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--no-sandbox'] });
  const page = await b.newPage({ viewport: { width: 1280, height: 800 } });
  page.on('pageerror', (e) => fail(`page error: ${e.message}`));
  return { b, page };
}

async function open(page, url) {
  await page.goto(url);
  await page.waitForFunction(() => window.imavm && (window.imavm.ready || window.imavm.error), null, {
    timeout: 20000,
  });
  const err = await page.evaluate(() => window.imavm.error);
  check(err === null, `the page failed to start: ${err}`);
}

/// A small seeded generator (mulberry32), so the instants are the same on every run.
function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

async function replay() {
  const run = simRun('walkers.yaml', ['duration=12'], join(tmp, 'out'));
  const lines = readFileSync(join(run, 'signals.csv'), 'utf8').trim().split('\n');
  const cols = lines[0].split(',');
  const rows = lines.slice(1).map((l) => l.split(',').map(Number));
  const col = (n) => cols.indexOf(n);
  const robots = ['leader', ...cols.filter((c) => /^f\d+_x$/.test(c)).map((c) => c.slice(0, -2))];
  const movers = cols.filter((c) => /^mover\d+_x$/.test(c)).length;
  check(robots.length >= 3 && movers >= 1, `the walkers run should have robots and walkers (${robots}, ${movers})`);
  const { url } = await serve('imavm_view', [run, '--port', '0']);
  // bad input: exit 2 with the reason, for a port in use and for a directory that is not a run
  const port = new URL(url).port;
  for (const [argv, why] of [
    [[run, '--port', port], /cannot serve the console on 127\.0\.0\.1:\d+: .*port in use/],
    [[tmp, '--port', '0'], /not a run directory \(no signals\.csv\)/],
  ]) {
    const r = spawnSync(join(bin, 'apps', 'imavm_view'), argv, { encoding: 'utf8', timeout: 10000 });
    check(r.status === 2 && why.test(r.stderr), `imavm_view ${argv.join(' ')}: exit ${r.status}, '${r.stderr}'`);
  }
  const { b, page } = await browser();
  // offline: every request the page makes goes to the console's own address
  const foreign = [];
  await page.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.host !== new URL(url).host) {
      foreign.push(u.href);
      return route.abort();
    }
    return route.continue();
  });
  await open(page, url);
  check((await page.evaluate(() => window.imavm.link())) === 'replay', 'the page does not read as a replay');
  check(foreign.length === 0, `the page asked for something beyond its console: ${foreign}`);
  check((await page.evaluate(() => window.imavm.rows())) === rows.length, 'the page did not load every row');
  const next = rng(36);
  const tEnd = rows[rows.length - 1][0];
  let pixelsChecked = 0;
  for (let i = 0; i < 200; ++i) {
    const t = next() * tEnd;
    // the log's row at t: the last one at or before it
    let k = 0;
    while (k + 1 < rows.length && rows[k + 1][0] <= t + 1e-9) ++k;
    const m = await page.evaluate((tt) => {
      window.imavm.seek(tt);
      return window.imavm.model();
    }, t);
    check(m.row === k, `t=${t.toFixed(3)}: the page drew row ${m.row}, the log's row is ${k}`);
    check(m.robots.length === robots.length, `t=${t}: ${m.robots.length} robots drawn, ${robots.length} logged`);
    robots.forEach((r, j) => {
      for (const f of ['x', 'y', 'theta']) {
        const want = rows[k][col(`${r}_${f}`)];
        check(m.robots[j][f] === want, `t=${t.toFixed(3)}: ${r}_${f} drawn ${m.robots[j][f]}, logged ${want}`);
      }
    });
    for (let q = 0; q < movers; ++q) {
      check(
        m.movers[q].x === rows[k][col(`mover${q}_x`)] && m.movers[q].y === rows[k][col(`mover${q}_y`)],
        `t=${t.toFixed(3)}: walker ${q} drawn at (${m.movers[q].x}, ${m.movers[q].y})`,
      );
    }
    if (i % 10 === 0) {
      // the canvas: at four points inside each chassis (a quarter of its length and width from the
      // centre, clear of the wheels and the heading line), at least three carry the robot's colour
      const bad = await page.evaluate(() => {
        const cv = document.getElementById('scene');
        const ctx = cv.getContext('2d');
        const dpr = window.devicePixelRatio || 1;
        const m = window.imavm.model();
        const out = [];
        for (const r of m.robots) {
          const want = [1, 3, 5].map((o) => parseInt(r.color.slice(o, o + 2), 16));
          const scale = window.imavm.scale();
          const [L, W] = window.imavm.footprint();
          let hits = 0;
          for (const [a, bb] of [
            [0.25, 0.25],
            [0.25, -0.25],
            [-0.25, 0.25],
            [-0.25, -0.25],
          ]) {
            const bx = a * L;
            const by = bb * W;
            const wx = Math.cos(r.theta) * bx - Math.sin(r.theta) * by;
            const wy = Math.sin(r.theta) * bx + Math.cos(r.theta) * by;
            const px = Math.round((r.px + scale * wx) * dpr);
            const py = Math.round((r.py - scale * wy) * dpr);
            const d = ctx.getImageData(px, py, 1, 1).data;
            if (Math.abs(d[0] - want[0]) + Math.abs(d[1] - want[1]) + Math.abs(d[2] - want[2]) < 24) hits++;
          }
          if (hits < 3) out.push(`${r.name}: ${hits}/4 pixels in its colour`);
        }
        return out;
      });
      check(bad.length === 0, `t=${t.toFixed(3)}: the canvas does not show the robots where the model says: ${bad}`);
      pixelsChecked++;
    }
  }
  console.log(`replay: 200 instants, every robot and walker drawn at its logged pose; canvas checked at ${pixelsChecked}`);
  await b.close();
}

async function waitFor(page, fn, arg, what, timeout = 10000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch {
    fail(`timed out waiting for ${what}`);
  }
}

async function drive() {
  const { proc, url } = await serve('imavm_sim', [
    join(src, 'config', 'scenarios', 'corridor.yaml'),
    '--out',
    join(tmp, 'out'),
    '--console',
    '--console-port',
    '0',
    '--device',
    'web',
    '--console-bind',
    '0.0.0.0',
    '--console-token',
    'let-me-drive',
    '--set',
    'duration=60',
  ]);
  const { b, page } = await browser();
  // a gamepad the test holds: the Gamepad API's object, its left stick set from window.__stick
  await page.addInitScript(() => {
    window.__stick = null;
    navigator.getGamepads = () => (window.__stick ? [{ id: 'test pad', axes: window.__stick, buttons: [] }] : []);
  });
  await open(page, url);
  await waitFor(page, () => window.imavm.link() === 'live' && window.imavm.rows() > 10, null, 'a live link with rows');
  check(await page.evaluate(() => window.imavm.mayDrive()), 'a loopback page may not drive');
  const x0 = await page.evaluate(() => window.imavm.latest('leader_x'));
  // the leader's P_aug, drawn live: its returns lie on the scene's walls (a wrong frame or a
  // stale scan would put them in free space)
  await waitFor(page, () => (window.imavm.model().scan?.points ?? 0) > 50, null, "the leader's P_aug drawn");
  const onWalls = await page.evaluate(async () => {
    const scene = await (await fetch('api/scene')).json();
    const pts = window.imavm.scanPoints();
    const dist = (x, y) => {
      let d = Infinity;
      for (const o of scene.obstacles) {
        if (o.type === 'cylinder') {
          d = Math.min(d, Math.abs(Math.hypot(x - o.x, y - o.y) - o.r));
          continue;
        }
        const c = Math.cos(o.yaw);
        const s = Math.sin(o.yaw);
        const u = Math.abs(c * (x - o.x) + s * (y - o.y)) - o.w / 2;
        const v = Math.abs(-s * (x - o.x) + c * (y - o.y)) - o.h / 2;
        d = Math.min(d, u > 0 || v > 0 ? Math.hypot(Math.max(u, 0), Math.max(v, 0)) : -Math.max(u, v));
      }
      return d;
    };
    let on = 0;
    for (let i = 0; i < pts.length; i += 2) if (dist(pts[i], pts[i + 1]) < 0.05) on++;
    return [on, pts.length / 2];
  });
  check(onWalls[0] >= 0.8 * onWalls[1], `of the leader's ${onWalls[1]} P_aug points only ${onWalls[0]} lie on a wall`);
  // no key: no command, the leader stays
  await page.waitForTimeout(1000);
  const still = await page.evaluate(() => [window.imavm.latest('cmd_long'), window.imavm.latest('leader_x')]);
  check(Math.abs(still[0]) < 1e-9 && Math.abs(still[1] - x0) < 0.02, `without a key the leader moved: ${still}, ${x0}`);
  await page.keyboard.down('ArrowUp');
  await waitFor(page, () => window.imavm.latest('intent_long') > 0.49, null, 'the intent of the held key');
  await waitFor(page, () => window.imavm.latest('cmd_long') > 0.4, null, 'the held key reaching the slave as cmd_long');
  await page.waitForTimeout(1500);
  await page.keyboard.up('ArrowUp');
  await waitFor(page, () => Math.abs(window.imavm.latest('cmd_long')) < 0.02, null, 'the command back to 0 after release');
  const x1 = await page.evaluate(() => window.imavm.latest('leader_x'));
  check(x1 - x0 > 0.3, `the leader moved ${x1 - x0} m while the key was held`);
  // the gamepad's left stick: pushed left (axis 0 at -1) is a lateral intent to the left
  await page.evaluate(() => (window.__stick = [-1, 0, 0, 0]));
  await waitFor(page, () => window.imavm.latest('intent_lat') > 0.49, null, "the gamepad stick's lateral intent");
  await page.evaluate(() => (window.__stick = [0, 0, 0, 0]));
  await waitFor(page, () => Math.abs(window.imavm.latest('intent_lat')) < 1e-9, null, 'the stick back at rest');
  // a malformed message is refused with a reason
  const why = await page.evaluate(
    () =>
      new Promise((resolve) => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        ws.onmessage = (e) => {
          if (!String(e.data).startsWith('{')) return; // a log row
          const m = JSON.parse(e.data);
          if (m.type === 'error') resolve(m.why);
        };
        ws.onopen = () => ws.send(JSON.stringify({ type: 'drive', v: [1] }));
        setTimeout(() => resolve('no answer'), 3000);
      }),
  );
  check(/two finite numbers/.test(why), `a malformed drive message was not refused with a reason: ${why}`);
  // from another address the console is view-only, unless the page gives the token
  const ip = (spawnSync('hostname', ['-I'], { encoding: 'utf8' }).stdout || '')
    .split(/\s+/)
    .find((a) => /^\d+\.\d+\.\d+\.\d+$/.test(a) && !a.startsWith('127.'));
  let remote = 'skipped: this machine has no non-loopback IPv4 address';
  if (ip) {
    const other = await b.newPage();
    await other.goto(url.replace('127.0.0.1', ip));
    await waitFor(other, () => window.imavm && window.imavm.ready && window.imavm.link() === 'live', null, 'the remote page');
    check(!(await other.evaluate(() => window.imavm.mayDrive())), 'a page from another address may drive without the token');
    const answers = await other.evaluate(
      () =>
        new Promise((resolve) => {
          const ws = new WebSocket(`ws://${location.host}/ws`);
          const got = [];
          ws.onmessage = (e) => {
            if (!String(e.data).startsWith('{')) return;
            const m = JSON.parse(e.data);
            if (m.type === 'error' || m.type === 'token') got.push(m.type === 'token' ? `token ${m.ok}` : m.why);
            if (got.length === 1) ws.send(JSON.stringify({ type: 'token', token: 'wrong' }));
            if (got.length === 2) ws.send(JSON.stringify({ type: 'token', token: 'let-me-drive' }));
            if (got.length === 3) ws.send(JSON.stringify({ type: 'drive', v: [0, 0] }));
          };
          ws.onopen = () => ws.send(JSON.stringify({ type: 'drive', v: [0, 0] }));
          setTimeout(() => resolve(got), 3000);
        }),
    );
    check(
      answers.length === 3 && /view only/.test(answers[0]) && answers[1] === 'token false' && answers[2] === 'token true',
      `remote page: refused, wrong token, right token, then driving expected; got ${JSON.stringify(answers)}`,
    );
    await other.close();
    // the page itself gives the token of its address (?token=T)
    const tokenPage = await b.newPage();
    await tokenPage.goto(url.replace('127.0.0.1', ip) + '?token=let-me-drive');
    await waitFor(tokenPage, () => window.imavm && window.imavm.ready && window.imavm.mayDrive(), null, 'the page with ?token to drive');
    await tokenPage.close();
    remote = `a page from ${ip} was view-only until it gave the token (by message and by ?token=)`;
  }
  // the slave dies: the page says the link is lost
  proc.kill('SIGKILL');
  await waitFor(page, () => window.imavm.link() === 'lost', null, 'the lost link after imavm_sim was killed', 3000);
  console.log(
    `drive: P_aug ${onWalls[0]}/${onWalls[1]} points on the walls; key held -> cmd_long ${'>'} 0.4 at the slave, ` +
      `leader moved ${(x1 - x0).toFixed(2)} m; ${remote}; killed slave -> lost`,
  );
  await b.close();
}

// Cyclone DDS confined to loopback, no multicast, on a domain of this test's own
function ddsEnv() {
  return {
    ...process.env,
    CYCLONEDDS_URI:
      '<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false' +
      '</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>' +
      '32</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>',
  };
}

async function slave() {
  const env = ddsEnv();
  const domain = String(100 + (process.pid % 100));
  const scenario = join(src, 'config', 'scenarios', 'u_trap.yaml');
  const common = ['--domain', domain, '--set', 'duration=8', '--no-realtime', '-q'];
  const { url } = await serve(
    'imavm_slave',
    [scenario, '--out', join(tmp, 'slave'), '--console', '--console-port', '0', ...common],
    env,
  );
  const { b, page } = await browser();
  await open(page, url);
  const master = spawn(join(bin, 'apps', 'imavm_master'), [scenario, '--out', join(tmp, 'master'), ...common], {
    stdio: 'ignore',
    env,
  });
  children.push(master);
  await waitFor(page, () => window.imavm.link() === 'live' && window.imavm.rows() > 20, null, 'the slave run live', 30000);
  check(!(await page.evaluate(() => window.imavm.mayDrive())), "the slave's console should be view-only");
  const m = await page.evaluate(() => window.imavm.model());
  check(m.robots.length === 3 && Number.isFinite(m.robots[0].x), `the page does not draw the slave's 3 robots: ${JSON.stringify(m)}`);
  await waitFor(page, () => (window.imavm.model().scan?.points ?? 0) > 20, null, "the slave leader's P_aug drawn", 15000);
  const why = await page.evaluate(
    () =>
      new Promise((resolve) => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        ws.onmessage = (e) => {
          if (!String(e.data).startsWith('{')) return;
          const q = JSON.parse(e.data);
          if (q.type === 'error') resolve(q.why);
        };
        ws.onopen = () => ws.send(JSON.stringify({ type: 'drive', v: [0.5, 0] }));
        setTimeout(() => resolve('no answer'), 3000);
      }),
  );
  check(/view only/.test(why), `a drive message to the slave's console was not refused: ${why}`);
  await waitFor(page, () => window.imavm.link() === 'ended', null, 'the end of the slave run', 30000);
  console.log(`slave: the DDS slave's run shown live, view-only, to its end (${await page.evaluate(() => window.imavm.rows())} rows)`);
  await b.close();
}

async function master() {
  const env = ddsEnv();
  const domain = String(100 + (process.pid % 100));
  const scenario = join(src, 'config', 'scenarios', 'corridor.yaml');
  const common = ['--domain', domain, '--set', 'duration=40', '--no-realtime', '-q'];
  const sl = spawn(join(bin, 'apps', 'imavm_slave'), [scenario, '--out', join(tmp, 'slave'), ...common], {
    stdio: 'ignore',
    env,
  });
  children.push(sl);
  const { url } = await serve(
    'imavm_master',
    [scenario, '--out', join(tmp, 'master'), '--console', '--console-port', '0', '--device', 'web', ...common],
    env,
  );
  const { b, page } = await browser();
  await open(page, url);
  await waitFor(page, () => window.imavm.link() === 'live' && window.imavm.rows() > 10, null, 'the remote run live', 30000);
  check(await page.evaluate(() => window.imavm.mayDrive()), "a loopback page may not drive the master's console");
  await waitFor(page, () => window.imavm.model().robots.length === 3, null, 'the three robots of the formation state');
  const x0 = await page.evaluate(() => window.imavm.latest('leader_x'));
  await page.keyboard.down('ArrowUp');
  await waitFor(page, () => window.imavm.latest('intent_long') > 0.49, null, 'the intent of the held key');
  await waitFor(page, () => window.imavm.latest('cmd_long') > 0.3, null, 'the command the master sends');
  await page.waitForTimeout(2000);
  await page.keyboard.up('ArrowUp');
  const x1 = await page.evaluate(() => window.imavm.latest('leader_x'));
  check(x1 - x0 > 0.3, `the remote leader moved ${x1 - x0} m while the key was held`);
  sl.kill('SIGKILL');
  await waitFor(page, () => window.imavm.link() === 'lost', null, 'the lost link after imavm_slave was killed', 3000);
  console.log(`master: key held -> the slave's leader moved ${(x1 - x0).toFixed(2)} m over DDS; killed slave -> lost`);
  await b.close();
}

async function fifty(measureS) {
  const { url } = await serve('imavm_sim', [
    join(src, 'config', 'scenarios', 'fifty.yaml'),
    '--out',
    join(tmp, 'out'),
    '--console',
    '--console-port',
    '0',
    '--set',
    `duration=${measureS + 15}`,
  ]);
  const { b, page } = await browser();
  await open(page, url);
  await waitFor(page, () => window.imavm.rows() > 40, null, '40 rows of the 51-robot run', 30000);
  check((await page.evaluate(() => window.imavm.model().robots.length)) === 51, 'the page does not draw 51 robots');
  const a = await page.evaluate(() => [window.imavm.lines(), window.imavm.draws(), performance.now()]);
  await page.waitForTimeout(measureS * 1000);
  const z = await page.evaluate(() => [window.imavm.lines(), window.imavm.draws(), performance.now()]);
  const lat = (await page.evaluate(() => window.imavm.latencies())).sort((p, q) => p - q);
  const dt = (z[2] - a[2]) / 1000;
  const rowsHz = (z[0] - a[0]) / dt;
  const drawsHz = (z[1] - a[1]) / dt;
  const pct = (p) => lat[Math.min(lat.length - 1, Math.floor(p * lat.length))];
  console.log(
    `fifty: 51 robots, ${dt.toFixed(1)} s: rows received ${rowsHz.toFixed(1)} Hz, frames drawn ${drawsHz.toFixed(1)} Hz; ` +
      `row arrival -> frame drawn: median ${pct(0.5).toFixed(1)} ms, p95 ${pct(0.95).toFixed(1)} ms, ` +
      `p99 ${pct(0.99).toFixed(1)} ms, max ${lat[lat.length - 1].toFixed(1)} ms (target: one control period, 50 ms)`,
  );
  check(rowsHz > 19 && drawsHz > 19, `the page keeps ${rowsHz.toFixed(1)} Hz rows and ${drawsHz.toFixed(1)} Hz frames, not 20`);
  await b.close();
}

const cases = { replay, drive, slave, master, fifty: () => fifty(4), bench: () => fifty(20) };
check(cases[kase], `unknown case '${kase}' (allowed: ${Object.keys(cases)})`);
await cases[kase]();
for (const c of children) c.kill('SIGTERM');
process.exit(0);
