// The Simulation Viewer in a real browser: Debian's Chromium driven by playwright-core (from npm,
// never a browser download). Runs a small optimistic UAV scenario with a profile, serves it with
// `uavwarp view`, and checks the page against the files, decoded here independently of the page.
//
// Environment (set by tests/viewer/CMakeLists.txt): UAVWARP (the binary), UAVWARP_SOURCE (the
// source tree), UAVWARP_ARTIFACTS (where screenshots go), CHROMIUM (default /usr/bin/chromium).
import { after, before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const BIN = process.env.UAVWARP;
const SRC = process.env.UAVWARP_SOURCE;
const ARTIFACTS = process.env.UAVWARP_ARTIFACTS ?? path.join(os.tmpdir(), 'uavwarp-viewer-artifacts');
const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';
assert.ok(BIN && SRC, 'UAVWARP and UAVWARP_SOURCE must be set');
const require = createRequire(path.join(SRC, 'tools/viewer/package.json'));
const { chromium } = require('playwright-core');

const work = fs.mkdtempSync(path.join(os.tmpdir(), 'uavwarp-viewer-'));
const runDir = path.join(work, 'run');
fs.mkdirSync(ARTIFACTS, { recursive: true });

// ---- an independent reader of trajectory.bin (model/uav/README.md) ----
function readTrajectory(file) {
  const b = fs.readFileSync(file);
  const h = {
    headerBytes: b.readUInt32LE(12), uavs: b.readUInt32LE(16), targets: b.readUInt32LE(20),
    obstacles: b.readUInt32LE(24), frameBytes: b.readUInt32LE(28), interval: b.readDoubleLE(32),
    frames: Number(b.readBigUInt64LE(48)),
  };
  h.uavAt = (k, i) => {
    const o = h.headerBytes + k * h.frameBytes + 8 + i * 28;
    return { x: b.readFloatLE(o), y: b.readFloatLE(o + 4), phase: b.readUInt8(o + 24) };
  };
  return h;
}

function startViewer(dir) {
  return new Promise((resolve, reject) => {
    const p = spawn(BIN, ['view', dir, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    p.stderr.on('data', (d) => { err += d; });
    p.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) resolve({ proc: p, url: m[0], stderr: () => err });
    });
    p.on('exit', (code) => reject(new Error(`uavwarp view exited ${code}: ${err}`)));
  });
}

async function openPage(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1300, height: 850 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.viewer?.ready === true, null, { timeout: 60000 });
  page.jsErrors = errors;
  return page;
}

const drawnUavs = (page) => page.evaluate(() => window.viewer.replay.drawn.uavs.map((u) => ({ ...u })));

// Moves the slider the way a user does (input event), then waits for that frame to be drawn.
async function scrubTo(page, frame) {
  await page.evaluate((k) => {
    const s = document.getElementById('slider');
    s.value = String(k);
    s.dispatchEvent(new Event('input'));
  }, frame);
  await page.waitForFunction((k) => window.viewer.replay.frame?.index === k, frame);
}

// Drawn positions must be the file's positions, and the canvas must show something there.
async function assertDrawnAt(page, traj, k) {
  const drawn = await drawnUavs(page);
  assert.equal(drawn.length, traj.uavs);
  for (const d of drawn) {
    const want = traj.uavAt(k, d.id);
    assert.ok(Math.abs(d.x - want.x) < 1e-3 && Math.abs(d.y - want.y) < 1e-3,
      `UAV ${d.id} at frame ${k}: drawn at (${d.x}, ${d.y}), the file says (${want.x}, ${want.y})`);
    const [sx, sy] = await page.evaluate(([x, y]) => window.viewer.replay.worldToScreen(x, y), [want.x, want.y]);
    assert.ok(Math.abs(sx - d.sx) < 0.01 && Math.abs(sy - d.sy) < 0.01);
  }
  // Pixels under airborne UAVs are painted in a UAV colour (blue/orange/purple), not the map's.
  const airborne = drawn.filter((d) => d.phase === 2);
  assert.ok(airborne.length > 0, `no UAV airborne at frame ${k}`);
  const painted = await page.evaluate((pts) => {
    const cv = document.getElementById('map');
    const c = cv.getContext('2d');
    const dpr = window.devicePixelRatio || 1;
    return pts.map(([sx, sy]) => {
      const [r, g, b] = c.getImageData(Math.round(sx * dpr), Math.round(sy * dpr), 1, 1).data;
      return { r, g, b };
    });
  }, airborne.map((d) => [d.sx, d.sy]));
  const isUavColour = ({ r, g, b }) => b > 150 && r < 160 || (r > 200 && g < 120 && b < 60) || (r > 120 && g < 80 && b > 200);
  const hits = painted.filter(isUavColour).length;
  // A UAV may be covered by another drawn on top of it; most must show.
  assert.ok(hits >= Math.ceil(airborne.length * 0.7), `only ${hits}/${airborne.length} UAV pixels painted`);
  return drawn;
}

let browser;
let viewer;
let traj;

before(async () => {
  const r = spawnSync(BIN, ['run', path.join(SRC, 'configs/small.toml'), '--mode', 'optimistic', '--threads', '2',
    '--lps', '4', '--set', 'kernel.window=0', '--out', runDir, '--profile', path.join(runDir, 'profile.csv'),
    '--quiet'], { encoding: 'utf8' });
  assert.equal(r.status, 0, `uavwarp run failed: ${r.stderr}`);
  traj = readTrajectory(path.join(runDir, 'trajectory.bin'));
  viewer = await startViewer(runDir);
  browser = await chromium.launch({ executablePath: CHROMIUM, args: ['--no-sandbox'] });
});

after(async () => {
  await browser?.close();
  viewer?.proc.kill('SIGINT');
  fs.rmSync(work, { recursive: true, force: true });
});

describe('replay', () => {
  test('UAVs are drawn at the recorded positions at two virtual times, and t=0 restores the start', async () => {
    // Two times with UAVs airborne, far enough apart that they have moved.
    const k1 = Math.floor(traj.frames * 0.25);
    const k2 = Math.floor(traj.frames * 0.4);
    const page = await openPage(browser, `${viewer.url}#t=${k1 * traj.interval}`);
    assert.equal(await page.evaluate(() => window.viewer.replay.frame.index), k1, 'the #t= fragment opens at that time');
    const a = await assertDrawnAt(page, traj, k1);
    await page.screenshot({ path: path.join(ARTIFACTS, 'replay-t1.png') });
    await scrubTo(page, k2);
    const b = await assertDrawnAt(page, traj, k2);
    const moved = a.filter((u, i) => Math.hypot(u.x - b[i].x, u.y - b[i].y) > 1000).length;
    assert.ok(moved > 0, 'no UAV moved between the two times');
    await page.screenshot({ path: path.join(ARTIFACTS, 'replay-t2.png') });

    await scrubTo(page, 0);
    await assertDrawnAtStart(page);
    assert.match(await page.textContent('#clock'), /^t = 0 s/);
    await page.waitForFunction(() => location.hash === '#t=0');
    await page.screenshot({ path: path.join(ARTIFACTS, 'replay-t0.png') });
    assert.deepEqual(page.jsErrors, []);
    await page.close();
  });

  test('clicking a UAV shows its id', async () => {
    const k = Math.floor(traj.frames * 0.3);
    const page = await openPage(browser, `${viewer.url}#t=${k * traj.interval}`);
    const drawn = await drawnUavs(page);
    // An airborne UAV with no other object within 14 px, so the click is unambiguous.
    const others = await page.evaluate(() => [...window.viewer.replay.drawn.targets, ...window.viewer.replay.drawn.obstacles]);
    const lone = drawn.find((u) => u.phase === 2 &&
      drawn.every((v) => v.id === u.id || Math.hypot(v.sx - u.sx, v.sy - u.sy) > 14) &&
      others.every((o) => Math.hypot(o.sx - u.sx, o.sy - u.sy) > 14));
    assert.ok(lone, 'no isolated airborne UAV to click');
    const box = await page.locator('#map').boundingBox();
    await page.mouse.click(box.x + lone.sx, box.y + lone.sy);
    await page.waitForSelector('#selection-title');
    assert.equal(await page.textContent('#selection-title'), `UAV ${lone.id}`);
    assert.match(await page.textContent('#selection'), /position/);
    await page.screenshot({ path: path.join(ARTIFACTS, 'replay-selected.png') });
    await page.close();
  });
});

test('the chunked reader (HTTP Range, for trajectories too big to load whole) draws the same positions', async () => {
  const page = await openPage(browser, `${viewer.url}?stream`);
  assert.equal(await page.evaluate(() => window.viewer.replay.traj.whole === undefined), true, 'not in chunked mode');
  // Forward across several chunks, then back.
  for (const k of [Math.floor(traj.frames * 0.35), Math.floor(traj.frames * 0.45), Math.floor(traj.frames * 0.2)]) {
    await scrubTo(page, k);
    await assertDrawnAt(page, traj, k);
  }
  await scrubTo(page, 0);
  await assertDrawnAtStart(page);
  await page.close();
});

async function assertDrawnAtStart(page) {
  const drawn = await drawnUavs(page);
  for (const d of drawn) {
    const want = traj.uavAt(0, d.id);
    assert.ok(Math.abs(d.x - want.x) < 1e-3 && Math.abs(d.y - want.y) < 1e-3, `UAV ${d.id} not back at its start`);
  }
}

test('the kernel profile renders a row for each LP, with the CSV totals', async () => {
  const lines = fs.readFileSync(path.join(runDir, 'profile.csv'), 'utf8').trim().split('\n');
  const header = lines[0].split(',');
  const col = (name) => header.indexOf(name);
  // Per LP, from the CSV: [processed, rolled back]. Whether this run rolled back depends on thread
  // timing (under ASan it may not), so the check is the table against the CSV, not a count.
  const rolledBack = new Map();
  const processed = new Map();
  for (const line of lines.slice(1)) {
    const f = line.split(',');
    if (f[col('kind')] !== 'lp') continue;
    const id = Number(f[col('id')]);
    rolledBack.set(id, (rolledBack.get(id) ?? 0) + Number(f[col('rolled_back')]));
    processed.set(id, (processed.get(id) ?? 0) + Number(f[col('processed')]));
  }
  assert.equal(rolledBack.size, 4);
  assert.ok([...processed.values()].every((v) => v > 0), 'an LP processed nothing');
  const page = await openPage(browser, viewer.url);
  await page.click('#tabs button[data-tab="profile"]');
  await page.waitForSelector('#lp-table tr[data-lp]');
  assert.equal(await page.getAttribute('#heatmap', 'data-rows'), String(rolledBack.size));
  const rows = await page.$$eval('#lp-table tr[data-lp]', (trs) => trs.map((tr) => ({
    lp: Number(tr.dataset.lp), processed: Number(tr.children[2].textContent.replace(/,/g, '')),
    rolledBack: Number(tr.children[4].textContent.replace(/,/g, '')) })));
  assert.equal(rows.length, rolledBack.size);
  for (const r of rows) {
    assert.equal(r.processed, processed.get(r.lp), `LP ${r.lp} processed`);
    assert.equal(r.rolledBack, rolledBack.get(r.lp), `LP ${r.lp} rolled back`);
  }
  for (const id of ['chart-rb-wall', 'chart-rb-gvt', 'chart-eff', 'chart-eff-gvt', 'chart-rate', 'chart-gvt', 'chart-workers'])
    assert.ok(await page.$(`#${id} canvas`), `${id} has no chart`);
  await page.screenshot({ path: path.join(ARTIFACTS, 'profile.png'), fullPage: true });
  await page.click('#tabs button[data-tab="mission"]');
  await page.waitForSelector('#chart-utility canvas');
  assert.ok(await page.$('#messages .bar-row[data-type="tick"]'));
  // small.toml runs the team strategy: its Contract Net counts are shown with the messages.
  assert.ok(await page.$('#messages .bar-row[data-type="contract net: awards"]'));
  assert.match(await page.textContent('#summary-cards'), /90% utility at/);
  await page.screenshot({ path: path.join(ARTIFACTS, 'mission.png'), fullPage: true });
  await page.click('#tabs button[data-tab="info"]');
  const cfgText = await page.textContent('#config-table');
  assert.match(cfgText, /uav\.strategy/);
  assert.match(cfgText, /default/);
  await page.screenshot({ path: path.join(ARTIFACTS, 'info.png'), fullPage: true });
  await page.close();
});

test('a broken output directory shows the problem on the page and on the terminal', async () => {
  const broken = path.join(work, 'broken');
  fs.cpSync(runDir, broken, { recursive: true });
  const t = path.join(broken, 'trajectory.bin');
  fs.truncateSync(t, fs.statSync(t).size - 100);
  fs.writeFileSync(path.join(broken, 'summary.json'), '{"asc_seconds": 1, oops');
  fs.rmSync(path.join(broken, 'utility.csv'));
  const v = await startViewer(broken);
  try {
    const page = await openPage(browser, v.url);
    const banner = await page.textContent('#problems');
    assert.ok(await page.isVisible('#problems'));
    assert.match(banner, /trajectory\.bin: truncated/);
    assert.match(banner, /summary\.json: not valid JSON/);
    assert.match(await page.textContent('#map-wrap'), /No replay/);
    await page.screenshot({ path: path.join(ARTIFACTS, 'broken.png') });
    assert.match(v.stderr(), /trajectory\.bin: malformed: truncated/);
    assert.match(v.stderr(), /summary\.json: malformed: not valid JSON/);
    // The files tab says what is missing.
    await page.click('#tabs button[data-tab="info"]');
    assert.match(await page.textContent('#files-table'), /utility\.csv\s*missing/);
    await page.close();
  } finally {
    v.proc.kill('SIGINT');
  }
});

test('a missing directory or a bad flag exits 2 with a message', () => {
  let r = spawnSync(BIN, ['view', path.join(work, 'no-such-dir')], { encoding: 'utf8' });
  assert.equal(r.status, 2);
  assert.match(r.stderr, /no-such-dir: no such directory/);
  r = spawnSync(BIN, ['view', runDir, '--port', 'eighty'], { encoding: 'utf8' });
  assert.equal(r.status, 2);
  assert.match(r.stderr, /--port eighty/);
});

// ---- a run directory that changes while it is served ----

// Polls fn until it returns something truthy (returned), failing after ms.
async function until(fn, ms, what) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) assert.fail(`timed out after ${ms} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

const bannerMatches = (page, re) =>
  page.waitForFunction((src) => new RegExp(src).test(document.getElementById('problems').textContent), re.source,
    { timeout: 20000 });

async function serveCopy(name) {
  const dir = path.join(work, name);
  fs.cpSync(runDir, dir, { recursive: true });
  return { dir, v: await startViewer(dir) };
}

// The server must outlive whatever happened: it still runs, still ignores SIGPIPE (a browser
// closing a connection mid-file must not kill it), and answers /api/run with what it finds now.
async function assertServerUp(v) {
  assert.equal(v.proc.exitCode, null, `uavwarp view exited: ${v.stderr()}`);
  assert.equal(v.proc.signalCode, null, `uavwarp view killed: ${v.stderr()}`);
  const ignored = BigInt(`0x${fs.readFileSync(`/proc/${v.proc.pid}/status`, 'utf8').match(/^SigIgn:\s*([0-9a-f]+)/m)[1]}`);
  assert.ok(ignored & (1n << BigInt(os.constants.signals.SIGPIPE - 1)), 'uavwarp view does not ignore SIGPIPE');
  const r = await fetch(`${v.url}api/run`);
  assert.equal(r.status, 200);
  return r.json();
}

const scrub = (page, k) => page.evaluate((frame) => {
  const s = document.getElementById('slider');
  s.value = String(frame);
  s.dispatchEvent(new Event('input'));
}, k);

describe('a run directory that changes while it is served', () => {
  test('a trajectory truncated while served: an error naming it on the page, no crash', async () => {
    const { dir, v } = await serveCopy('shrinking');
    try {
      // ?stream: frames are read by Range requests as the slider moves, not once at load.
      const page = await openPage(browser, `${v.url}?stream`);
      assert.equal(await page.isVisible('#problems'), false, 'problems before anything changed');
      const cut = traj.headerBytes + Math.floor(traj.frameBytes / 2);
      fs.truncateSync(path.join(dir, 'trajectory.bin'), cut);

      // A late frame: every byte of it, and of its trail, is now past the end.
      await scrub(page, traj.frames - 10);
      await bannerMatches(page, /trajectory\.bin: HTTP 416/);
      // The page asks the server to check again, which finds the file too short for its header.
      await bannerMatches(page, /trajectory\.bin: truncated or padded/);
      const banner = await page.textContent('#problems');
      assert.ok(await page.isVisible('#problems'));
      assert.match(banner, /trajectory\.bin: HTTP 416 for bytes \d+-\d+: range bytes=\d+-\d+ is past the end of \S*trajectory\.bin, which has \d+ bytes/);
      assert.match(banner, new RegExp(`trajectory\\.bin: truncated or padded: ${traj.frames} frames need \\d+ bytes, the file has ${cut}`));
      // The page echoes what it found on the terminal.
      await until(() => /uavwarp view: page: trajectory\.bin: HTTP 416/.test(v.stderr()), 10000, 'the echo on stderr');

      // The page goes on: the frame on screen stays and the slider goes back to it; frames still
      // in memory draw; playing stops at the first frame it cannot read instead of spinning.
      assert.equal(await page.evaluate(() => window.viewer.replay.frame.index), 0);
      await page.waitForFunction(() => document.getElementById('slider').value === '0', null, { timeout: 20000 });
      await scrubTo(page, 40);
      await assertDrawnAt(page, traj, 40);
      await page.selectOption('#speed', '1000');
      await page.click('#play');
      await page.waitForFunction(() => !window.viewer.replay.playing, null, { timeout: 20000 });
      assert.equal(await page.textContent('#play'), '▶');
      const stopped = await page.evaluate(() => window.viewer.replay.frame.index);
      assert.ok(stopped >= 40 && stopped < 64, `stopped at frame ${stopped}, not within the chunk in memory`);
      assert.deepEqual(page.jsErrors, []);
      await page.screenshot({ path: path.join(ARTIFACTS, 'truncated-while-served.png') });
      await page.close();

      const run = await assertServerUp(v);
      assert.equal(run.files['trajectory.bin'].status, 'malformed');
      assert.ok(run.problems.some((p) => /^trajectory\.bin: truncated or padded/.test(p)), run.problems.join('\n'));
      // Straight to the server: a range past the end is refused with a reason, one that runs past
      // it is cut to the end (RFC 9110), and the whole file is what is left.
      let r = await fetch(`${v.url}run/trajectory.bin`, { headers: { Range: `bytes=${cut + 10}-${cut + 99}` } });
      assert.equal(r.status, 416);
      assert.equal(r.headers.get('content-range'), `bytes */${cut}`);
      assert.match(await r.text(), /is past the end of \S*trajectory\.bin, which has \d+ bytes/);
      r = await fetch(`${v.url}run/trajectory.bin`, { headers: { Range: `bytes=${cut - 10}-${cut + 99}` } });
      assert.equal(r.status, 206);
      assert.equal(r.headers.get('content-range'), `bytes ${cut - 10}-${cut - 1}/${cut}`);
      assert.equal((await r.arrayBuffer()).byteLength, 10);
      r = await fetch(`${v.url}run/trajectory.bin`);
      assert.equal(r.status, 200);
      assert.equal((await r.arrayBuffer()).byteLength, cut);
    } finally {
      v.proc.kill('SIGINT');
    }
  });

  // What a file that shrinks mid-response looks like to the page (the server can only close the
  // connection after promising a length), and a short body, made here by intercepting requests.
  test('a broken connection or a short body for a trajectory chunk: an error on the page', async () => {
    const page = await openPage(browser, `${viewer.url}?stream`);
    await page.route('**/run/trajectory.bin', (route) => route.abort('connectionreset'));
    await scrub(page, Math.floor(traj.frames * 0.6));
    await bannerMatches(page, /trajectory\.bin: cannot fetch for bytes \d+-\d+/);
    await page.unroute('**/run/trajectory.bin');
    await page.route('**/run/trajectory.bin', (route) => route.fulfill({
      status: 206, contentType: 'application/octet-stream', body: Buffer.alloc(100) }));
    await scrub(page, Math.floor(traj.frames * 0.8));
    await bannerMatches(page, /trajectory\.bin: bytes \d+-\d+: got 100 of \d+/);
    assert.equal(await page.evaluate(() => window.viewer.replay.frame.index), 0, 'the frame on screen changed');
    await page.unroute('**/run/trajectory.bin');
    // Once the file reads again, so does the page.
    await scrubTo(page, Math.floor(traj.frames * 0.3));
    await assertDrawnAt(page, traj, Math.floor(traj.frames * 0.3));
    assert.deepEqual(page.jsErrors, []);
    await page.close();
  });

  test('files deleted or replaced while served: errors naming them on the page, no crash', async () => {
    const { dir, v } = await serveCopy('vanishing');
    try {
      const page = await openPage(browser, `${v.url}?stream`);
      assert.equal(await page.isVisible('#problems'), false, 'problems before anything changed');
      fs.rmSync(path.join(dir, 'trajectory.bin'));
      fs.rmSync(path.join(dir, 'profile.csv'));
      fs.mkdirSync(path.join(dir, 'profile.csv')); // opens, but cannot be read as a file
      fs.rmSync(path.join(dir, 'uavs.csv'));
      fs.symlinkSync('nowhere.csv', path.join(dir, 'uavs.csv'));

      await scrub(page, traj.frames - 10);
      await bannerMatches(page, /trajectory\.bin: HTTP 404/);
      assert.match(await page.textContent('#problems'),
        /trajectory\.bin: HTTP 404 for bytes \d+-\d+: cannot open \S*trajectory\.bin: No such file or directory/);
      // The profile is read when its tab first opens.
      await page.click('#tabs button[data-tab="profile"]');
      await bannerMatches(page, /profile\.csv: HTTP 500/);
      assert.match(await page.textContent('#problems'), /profile\.csv: HTTP 500: \S*profile\.csv: not a regular file \(a directory\)/);
      assert.match(await page.textContent('#profile-empty'), /profile\.csv could not be read/);
      // What the server finds now, shown after the failed reads.
      await bannerMatches(page, /uavs\.csv: a symbolic link to nowhere\.csv, which does not exist/);
      assert.match(await page.textContent('#problems'), /trajectory\.bin: missing from/);
      assert.deepEqual(page.jsErrors, []);
      await page.close();

      const run = await assertServerUp(v);
      assert.equal(run.files['trajectory.bin'].status, 'missing');
      assert.equal(run.files['profile.csv'].status, 'unreadable');
      assert.equal(run.files['profile.csv'].message, 'a directory, not a file');
      assert.equal(run.files['uavs.csv'].status, 'unreadable');
      assert.ok(run.problems.some((p) => /^profile\.csv: a directory/.test(p)), run.problems.join('\n'));
    } finally {
      v.proc.kill('SIGINT');
    }
  });
});

// `uavwarp run --serve 0`: the live view of a paced optimistic run, polled while it goes on.
test('the live view follows a running run: GVT moves, UAVs are drawn, rollbacks per LP', async () => {
  const p = spawn(BIN, ['run', path.join(SRC, 'configs/small.toml'), '--mode', 'optimistic', '--threads', '2',
    '--lps', '4', '--set', 'kernel.window=0', '--set', 'run.end_time=1500', '--realtime', '250',
    '--serve', '0', '--quiet'], { stdio: ['ignore', 'ignore', 'pipe'] });
  let err = '';
  const url = await new Promise((resolve, reject) => {
    p.stderr.on('data', (d) => {
      err += d;
      const m = err.match(/live view at (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m) resolve(m[1]);
    });
    p.on('exit', (code) => reject(new Error(`uavwarp run exited ${code} before serving: ${err}`)));
  });
  const exited = new Promise((resolve) => p.on('exit', resolve));
  try {
    const page = await browser.newPage({ viewport: { width: 1300, height: 850 } });
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    await page.goto(url);
    await page.waitForFunction(() => window.live?.reports >= 2 && window.live.report.model.uavs.some((u) => u[3] === 2),
      null, { timeout: 60000 });
    const first = await page.evaluate(() => window.live.report.kernel.gvt);
    await page.waitForFunction((g) => window.live.report.kernel.gvt > g, first, { timeout: 30000 });
    const r = await page.evaluate(() => window.live.report);
    assert.equal(r.status, 'running');
    assert.equal(r.model.uavs.length, 10); // small.toml's UAVs
    assert.equal(r.kernel.lp_rollbacks.length, 4);
    assert.ok(r.history.length >= 2, 'a history of reports');
    assert.equal(r.kernel.realtime, 250);
    assert.match(await page.textContent('#live-figures'), /GVT/);
    // The map shows the airborne UAVs: blue pixels where the report puts them.
    const painted = await page.evaluate(() => {
      const c = document.getElementById('live-map');
      return c.getContext('2d').getImageData(0, 0, c.width, c.height).data.some((v, i, d) =>
        i % 4 === 0 && d[i] < 80 && d[i + 1] > 80 && d[i + 1] < 140 && d[i + 2] > 200);
    });
    assert.ok(painted, 'no UAV drawn on the live map');
    await page.screenshot({ path: path.join(ARTIFACTS, 'live.png') });
    // At the end the page says so, and the last report is the run's whole.
    const code = await exited;
    assert.equal(code, 0, err);
    await page.waitForFunction(() => window.live.status !== 'running', null, { timeout: 30000 });
    assert.match(await page.textContent('#live-status'), /complete|ended/);
    assert.deepEqual(errors, []);
    await page.close();
  } finally {
    p.kill('SIGINT');
  }
});
