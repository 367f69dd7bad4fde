// Reading a run's files: the file checks from the server, CSV and JSON, the effective config,
// and the trajectory (model/uav/README.md has its format).

export class FileProblem extends Error {
  constructor(file, message) {
    super(`${file}: ${message}`);
    this.file = file;
  }
}

// The page's own findings go to the terminal too, so a user running headless sees them.
export function reportProblem(message) {
  fetch('/api/problem', { method: 'POST', body: message }).catch(() => {});
}

export async function fetchRun() {
  const r = await fetch('/api/run', { cache: 'no-store' });
  if (!r.ok) throw new Error(`/api/run: HTTP ${r.status}`);
  return r.json();
}

// A run file, or a FileProblem that says why not: the server's own words for an HTTP error, and
// a broken connection or short body (the file shrank while it was sent) named as such.
async function fetchFile(name, as, { range = null, what = '' } = {}) {
  let r;
  try {
    r = await fetch(`/run/${name}`, { cache: 'no-store', headers: range ? { Range: range } : {} });
  } catch (e) {
    throw new FileProblem(name, `cannot fetch${what} (${e.message}): is the viewer server still running?`);
  }
  if (!r.ok) throw new FileProblem(name, `HTTP ${r.status}${what}${await reason(r)}`);
  try {
    return { status: r.status, body: await (as === 'buffer' ? r.arrayBuffer() : r.text()) };
  } catch (e) {
    throw new FileProblem(name, `the transfer broke off${what} (${e.message}): did the file shrink while it was served?`);
  }
}

async function reason(r) {
  try {
    const text = (await r.text()).trim();
    return text ? `: ${text.slice(0, 400)}` : '';
  } catch {
    return '';
  }
}

export async function fetchJson(name) {
  const text = (await fetchFile(name, 'text')).body;
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new FileProblem(name, `not valid JSON (${e.message})`);
  }
}

// Rows as objects keyed by the header; numeric-looking fields become numbers ("-inf" too).
export function parseCsv(text, name) {
  const lines = text.split('\n').filter((l) => l.length > 0);
  if (lines.length === 0) throw new FileProblem(name, 'empty file');
  const header = lines[0].replace('\r', '').split(',');
  const rows = [];
  for (let i = 1; i < lines.length; i++) {
    const cells = splitCsvLine(lines[i].replace('\r', ''));
    if (cells.length !== header.length)
      throw new FileProblem(name, `line ${i + 1} has ${cells.length} fields, the header ${header.length}`);
    const row = {};
    for (let c = 0; c < header.length; c++) row[header[c]] = toValue(cells[c]);
    rows.push(row);
  }
  return { header, rows };
}

function splitCsvLine(line) {
  const out = [''];
  let quoted = false;
  for (const ch of line) {
    if (ch === '"') quoted = !quoted;
    else if (ch === ',' && !quoted) out.push('');
    else out[out.length - 1] += ch;
  }
  return out;
}

function toValue(s) {
  if (s === '') return s;
  if (s === 'inf') return Infinity;
  if (s === '-inf') return -Infinity;
  const n = Number(s);
  return Number.isNaN(n) ? s : n;
}

export async function fetchCsv(name) {
  return parseCsv((await fetchFile(name, 'text')).body, name);
}

// The effective config as the run wrote it (summary.json "config": TOML with "# default" marks).
// Only the shape uavwarp writes is read: [section] headers and `key = value  # default` lines.
export function parseConfig(text) {
  const entries = [];
  let section = '';
  for (const raw of text.split('\n')) {
    const line = raw.trim();
    if (!line || line.startsWith('#')) continue;
    const sec = line.match(/^\[(.+)\]$/);
    if (sec) {
      section = sec[1];
      continue;
    }
    const kv = line.match(/^("?[^=]+?"?)\s*=\s*(.*)$/);
    if (!kv) continue;
    let value = kv[2];
    let isDefault = false;
    const hash = commentStart(value);
    if (hash >= 0) {
      isDefault = /#\s*default\b/.test(value.slice(hash));
      value = value.slice(0, hash).trim();
    }
    const key = (section ? section + '.' : '') + kv[1].replace(/"/g, '');
    entries.push({ key, text: value, value: tomlValue(value), isDefault });
  }
  const get = (key, fallback) => {
    const e = entries.find((x) => x.key === key);
    return e === undefined || e.value === undefined ? fallback : e.value;
  };
  return { entries, get };
}

function commentStart(value) {
  let quoted = false;
  for (let i = 0; i < value.length; i++) {
    if (value[i] === '"') quoted = !quoted;
    if (value[i] === '#' && !quoted) return i;
  }
  return -1;
}

function tomlValue(text) {
  try {
    return JSON.parse(text); // numbers, strings, booleans and arrays of them read as JSON
  } catch {
    return undefined;
  }
}

// ---- trajectory ----------------------------------------------------------------------------

const HEADER = 64;
const UAV_BYTES = 28;
const TARGET_BYTES = 16;
const OBSTACLE_BYTES = 16;
// Loaded whole below this size (the paper scenario is ~25 MB); above it, frames are fetched in
// chunks with HTTP Range requests and kept in a small cache.
export const WHOLE_FILE_LIMIT = 96 * 1024 * 1024;
const CHUNK_FRAMES = 64;
const CHUNK_CACHE = 24;

export class Trajectory {
  // stream: read in chunks even when the file is small (`?stream` in the page URL; tests use it).
  static async open(size, stream = false) {
    const t = new Trajectory();
    t.size = size;
    if (size <= WHOLE_FILE_LIMIT && !stream) {
      t.whole = (await fetchFile('trajectory.bin', 'buffer')).body;
      // What came is what is checked: the file may have changed since /api/run measured it.
      t.size = t.whole.byteLength;
      if (t.size < HEADER) throw new FileProblem('trajectory.bin', `${t.size} bytes, shorter than its ${HEADER}-byte header`);
      t.parseHeader(new DataView(t.whole));
    } else {
      const fixed = new DataView(await fetchRange(0, HEADER));
      const headerBytes = fixed.getUint32(12, true);
      t.parseHeader(new DataView(await fetchRange(0, Math.max(HEADER, headerBytes))));
      t.chunks = new Map();
    }
    return t;
  }

  parseHeader(v) {
    const magic = new TextDecoder().decode(new Uint8Array(v.buffer, v.byteOffset, 7));
    if (magic !== 'UAVTRJ1') throw new FileProblem('trajectory.bin', 'no UAVTRJ1 magic');
    const version = v.getUint32(8, true);
    if (version !== 1) throw new FileProblem('trajectory.bin', `version ${version}, this viewer reads 1`);
    this.headerBytes = v.getUint32(12, true);
    this.uavs = v.getUint32(16, true);
    this.targets = v.getUint32(20, true);
    this.obstacles = v.getUint32(24, true);
    this.frameBytes = v.getUint32(28, true);
    this.interval = v.getFloat64(32, true);
    this.t0 = v.getFloat64(40, true);
    this.frames = Number(v.getBigUint64(48, true));
    this.towers = v.getUint32(56, true);
    const expected = 8 + UAV_BYTES * this.uavs + TARGET_BYTES * this.targets + OBSTACLE_BYTES * this.obstacles;
    if (this.frameBytes !== expected)
      throw new FileProblem('trajectory.bin', `frame_bytes ${this.frameBytes}, expected ${expected}`);
    const need = this.headerBytes + this.frames * this.frameBytes;
    if (this.size !== need)
      throw new FileProblem('trajectory.bin',
        `truncated: ${this.frames} frames need ${need} bytes, the file has ${this.size}`);
    if (this.frames === 0) throw new FileProblem('trajectory.bin', 'no frames');
    let o = HEADER;
    this.obstacleInfo = [];
    for (let k = 0; k < this.obstacles; k++, o += 12)
      this.obstacleInfo.push({ radius: v.getFloat32(o, true), height: v.getFloat32(o + 4, true),
        kind: v.getUint32(o + 8, true) === 2 ? 'tower' : 'aircraft' });
    this.targetInfo = [];
    for (let j = 0; j < this.targets; j++, o += 8)
      this.targetInfo.push({ value0: v.getFloat32(o, true), mobile: v.getUint32(o + 4, true) === 1 });
    this.uavInfo = [];
    for (let i = 0; i < this.uavs; i++, o += 12)
      this.uavInfo.push({ base: v.getUint32(o, true), bx: v.getFloat32(o + 4, true), by: v.getFloat32(o + 8, true) });
  }

  get endTime() { return this.t0 + (this.frames - 1) * this.interval; }

  frameOf(time) {
    const k = Math.round((time - this.t0) / this.interval);
    return Math.min(this.frames - 1, Math.max(0, k));
  }

  // A DataView on frames [k0, k1] that is already in memory, or null (then call load()).
  viewOf(k0, k1) {
    if (this.whole) return { view: new DataView(this.whole), base: this.headerBytes, first: 0 };
    const c0 = Math.floor(k0 / CHUNK_FRAMES);
    if (c0 !== Math.floor(k1 / CHUNK_FRAMES)) return null;
    const chunk = this.chunks.get(c0);
    if (!chunk) return null;
    this.chunks.delete(c0); // LRU: re-insert as newest
    this.chunks.set(c0, chunk);
    return { view: new DataView(chunk), base: 0, first: c0 * CHUNK_FRAMES };
  }

  async load(k0, k1) {
    if (this.whole) return;
    for (let c = Math.floor(k0 / CHUNK_FRAMES); c <= Math.floor(k1 / CHUNK_FRAMES); c++) {
      if (this.chunks.has(c)) continue;
      const first = c * CHUNK_FRAMES;
      const last = Math.min(this.frames, first + CHUNK_FRAMES) - 1;
      const from = this.headerBytes + first * this.frameBytes;
      const buf = await fetchRange(from, (last - first + 1) * this.frameBytes);
      this.chunks.set(c, buf);
      while (this.chunks.size > CHUNK_CACHE) this.chunks.delete(this.chunks.keys().next().value);
    }
  }

  // Decoded frame k (it must be loaded). Arrays of plain objects: the page draws and picks them.
  frame(k) {
    const at = this.viewOf(k, k);
    if (!at) return null;
    const v = at.view;
    let o = at.base + (k - at.first) * this.frameBytes;
    const f = { index: k, time: v.getFloat64(o, true), uavs: [], targets: [], obstacles: [] };
    o += 8;
    for (let i = 0; i < this.uavs; i++, o += UAV_BYTES)
      f.uavs.push({ id: i, x: v.getFloat32(o, true), y: v.getFloat32(o + 4, true), z: v.getFloat32(o + 8, true),
        heading: v.getFloat32(o + 12, true), leader: v.getInt32(o + 16, true), target: v.getInt32(o + 20, true),
        phase: v.getUint8(o + 24), role: v.getUint8(o + 25) });
    for (let j = 0; j < this.targets; j++, o += TARGET_BYTES)
      f.targets.push({ id: j, x: v.getFloat32(o, true), y: v.getFloat32(o + 4, true),
        heading: v.getFloat32(o + 8, true), value: v.getFloat32(o + 12, true) });
    for (let k2 = 0; k2 < this.obstacles; k2++, o += OBSTACLE_BYTES)
      f.obstacles.push({ id: k2, x: v.getFloat32(o, true), y: v.getFloat32(o + 4, true), z: v.getFloat32(o + 8, true),
        heading: v.getFloat32(o + 12, true) });
    return f;
  }

  // UAV i's (x, y) over frames [k0, k1], for its trail; only what is in memory.
  uavTrail(i, k0, k1, stride) {
    const pts = [];
    for (let k = k0; k <= k1; k += stride) {
      const at = this.viewOf(k, k);
      if (!at) continue;
      const o = at.base + (k - at.first) * this.frameBytes + 8 + i * UAV_BYTES;
      pts.push(at.view.getFloat32(o, true), at.view.getFloat32(o + 4, true));
    }
    return pts;
  }
}

// Exactly `length` bytes from `from`, or a FileProblem: a server clamps a range that runs past the
// end of the file, so a short answer means the file is shorter than its header says.
async function fetchRange(from, length) {
  const bytes = `${from}-${from + length - 1}`;
  const { status, body } = await fetchFile('trajectory.bin', 'buffer', { range: `bytes=${bytes}`, what: ` for bytes ${bytes}` });
  const buf = status === 206 ? body : body.slice(from, from + length);
  if (buf.byteLength !== length)
    throw new FileProblem('trajectory.bin',
      `bytes ${bytes}: got ${buf.byteLength} of ${length}; the file ends earlier than its header says (truncated while it was served?)`);
  return buf;
}
