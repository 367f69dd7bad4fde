// The mission replay: a canvas map of one trajectory frame, a time slider over the whole mission,
// zoom and pan, and picking. Everything drawn is recorded in `drawn`, so tests (and users, from
// the console) can check where each object went on screen.

const ROLE = ['free', 'leader', 'member'];
const PHASE = ['waiting for route', 'waiting for take-off', 'mission', 'holding', 'landed'];
const ROLE_COLOUR = { free: '#2563eb', leader: '#ea580c', member: '#9333ea' };
const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];
// Above this many UAVs, arrows become dots and trails are sampled: the large scenario stays fluid.
const DETAIL_LIMIT = 400;

export class Replay {
  constructor(canvas, traj, cfg, tables) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.traj = traj;
    this.cfg = cfg;
    this.tables = tables; // rows of uavs.csv and targets.csv, by id (may be empty)
    this.k = 0;
    this.frame = null;
    this.selected = null;
    this.playing = false;
    this.speed = 10;
    this.drawn = { uavs: [], targets: [], obstacles: [] };
    this.lastRenderMs = 0;
    this.renders = 0;
    this.onTime = () => {};
    this.onError = () => {}; // a frame could not be read (the page shows why)
    const area = cfg.get('area.size', [1e6, 8e5, 8000]);
    this.area = { w: area[0], h: area[1] };
    this.mission = {
      x: cfg.get('area.mission_origin', [0, 0])[0], y: cfg.get('area.mission_origin', [0, 0])[1],
      w: cfg.get('area.mission_size', [area[0], area[1]])[0], h: cfg.get('area.mission_size', [area[0], area[1]])[1],
    };
    this.radar = cfg.get('sensor.radar_range', 25000);
    this.radio = cfg.get('broker.radio_range', 50000);
    this.consume = cfg.get('targets.consume_radius', 1000);
    this.layers = { trails: true, trailSeconds: 120, radar: false, radio: false, links: true, extents: true };
    this.bases = [];
    for (const u of traj.uavInfo)
      if (!this.bases.some((b) => b.x === u.bx && b.y === u.by)) this.bases.push({ x: u.bx, y: u.by });
    this.resize();
    this.fit();
    this.bindInput();
    new ResizeObserver(() => { this.resize(); this.draw(); }).observe(canvas);
  }

  static speeds() { return SPEEDS; }

  resize() {
    const r = this.canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    this.cssW = Math.max(1, r.width);
    this.cssH = Math.max(1, r.height);
    this.canvas.width = Math.round(this.cssW * dpr);
    this.canvas.height = Math.round(this.cssH * dpr);
    this.dpr = dpr;
  }

  // Whole simulation area in view, y up.
  fit() {
    const pad = 20;
    this.scale = Math.min((this.cssW - 2 * pad) / this.area.w, (this.cssH - 2 * pad) / this.area.h);
    this.cx = this.area.w / 2;
    this.cy = this.area.h / 2;
  }

  worldToScreen(x, y) {
    return [this.cssW / 2 + (x - this.cx) * this.scale, this.cssH / 2 - (y - this.cy) * this.scale];
  }

  screenToWorld(sx, sy) {
    return [this.cx + (sx - this.cssW / 2) / this.scale, this.cy - (sy - this.cssH / 2) / this.scale];
  }

  get time() { return this.traj.t0 + this.k * this.traj.interval; }

  // Jump to virtual time t (seconds); resolves once that frame is drawn, or once it is known
  // that it cannot be read: then the frame on screen stays, and the time goes back to it.
  async setTime(t, fromPlay = false) {
    if (!fromPlay) this.playT = t; // a scrub while playing continues from there
    const k = this.traj.frameOf(t);
    this.k = k;
    const ok = await this.ensure(k);
    if (this.k !== k) return; // a later call won
    if (!ok && this.frame) this.k = this.frame.index;
    this.draw();
    this.onTime(this.time);
  }

  step(slices) { return this.setTime(this.time + slices * this.traj.interval); }

  // Loads frame k and its trail; false if they cannot be read. Never rejects: callers are event
  // handlers and the play loop, which must go on (stopped, for play) after a failed read.
  async ensure(k) {
    const trailFrames = this.trailFrames();
    const k0 = Math.max(0, k - trailFrames);
    if (this.traj.viewOf(k, k) && (!trailFrames || this.traj.viewOf(k0, k0))) return true;
    try {
      await this.traj.load(k0, k);
      return true;
    } catch (e) {
      if (this.playing) this.pause();
      this.onError(e);
      return Boolean(this.traj.viewOf(k, k)); // the trail alone may be what failed
    }
  }

  trailFrames() {
    return this.layers.trails ? Math.round(this.layers.trailSeconds / this.traj.interval) : 0;
  }

  // Plays at `speed` virtual seconds per wall second; a frame is drawn whenever the slice changes.
  play() {
    if (this.playing) return;
    if (this.k >= this.traj.frames - 1) this.k = 0;
    this.playing = true;
    this.playT = this.time;
    // A pause and a play while a tick awaits a chunk must not leave that tick's loop running too.
    const loop = (this.loop = {});
    let last = performance.now();
    let busy = false;
    const tick = async (now) => {
      if (!this.playing || this.loop !== loop) return;
      // A frame's timestamp is when the frame began, often before the click that called play():
      // counted as is, the first tick would move the replay back from where it was started.
      this.playT = Math.min(this.traj.endTime, this.playT + (Math.max(0, now - last) / 1000) * this.speed);
      last = Math.max(last, now);
      if (!busy && this.traj.frameOf(this.playT) !== this.k) {
        busy = true;
        try {
          await this.setTime(this.playT, true);
        } finally {
          busy = false;
        }
      }
      if (!this.playing || this.loop !== loop) return; // paused meanwhile, by the user or by a failed read
      if (this.playT >= this.traj.endTime) return this.pause();
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
    this.onPlay(true);
  }

  pause() {
    this.playing = false;
    this.onPlay(false);
  }

  onPlay() {}

  draw() {
    const t0 = performance.now();
    const f = this.traj.frame(this.k);
    if (!f) return;
    this.frame = f;
    const c = this.ctx;
    c.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    c.clearRect(0, 0, this.cssW, this.cssH);
    this.drawArea(c);
    this.drawObstacles(c, f);
    this.drawTargets(c, f);
    if (this.layers.trails) this.drawTrails(c, f);
    if (this.layers.links) this.drawLinks(c, f);
    this.drawUavs(c, f);
    this.drawSelection(c, f);
    this.lastRenderMs = performance.now() - t0;
    this.renders++;
  }

  drawArea(c) {
    const [ax, ay] = this.worldToScreen(0, this.area.h);
    c.fillStyle = '#eef2ee';
    c.fillRect(ax, ay, this.area.w * this.scale, this.area.h * this.scale);
    const [mx, my] = this.worldToScreen(this.mission.x, this.mission.y + this.mission.h);
    c.fillStyle = '#e3ebe0';
    c.fillRect(mx, my, this.mission.w * this.scale, this.mission.h * this.scale);
    c.setLineDash([6, 4]);
    c.strokeStyle = '#7a8b72';
    c.strokeRect(mx, my, this.mission.w * this.scale, this.mission.h * this.scale);
    c.setLineDash([]);
    c.fillStyle = '#55624f';
    c.font = '11px system-ui';
    c.fillText('mission area', mx + 4, my + 13);
    for (const b of this.bases) {
      const [bx, by] = this.worldToScreen(b.x, b.y);
      c.fillStyle = '#334155';
      c.fillRect(bx - 6, by - 6, 12, 12);
      c.fillStyle = '#fff';
      c.fillText('B', bx - 3.5, by + 4);
    }
  }

  drawObstacles(c, f) {
    this.drawn.obstacles = [];
    for (const o of f.obstacles) {
      const info = this.traj.obstacleInfo[o.id];
      const [sx, sy] = this.worldToScreen(o.x, o.y);
      const r = Math.max(3, info.radius * this.scale);
      if (info.kind === 'tower') {
        c.fillStyle = '#6b7280';
        c.beginPath();
        c.arc(sx, sy, r, 0, 2 * Math.PI);
        c.fill();
      } else {
        if (this.layers.extents && info.radius * this.scale > 2) {
          c.strokeStyle = 'rgba(220,38,38,0.4)';
          c.beginPath();
          c.arc(sx, sy, info.radius * this.scale, 0, 2 * Math.PI);
          c.stroke();
        }
        this.glyph(c, sx, sy, o.heading, 7, '#dc2626');
      }
      this.drawn.obstacles.push({ id: o.id, kind: info.kind, x: o.x, y: o.y, sx, sy, r: Math.max(r, 6) });
    }
  }

  drawTargets(c, f) {
    this.drawn.targets = [];
    for (const t of f.targets) {
      const info = this.traj.targetInfo[t.id];
      const share = info.value0 > 0 ? t.value / info.value0 : 0;
      const [sx, sy] = this.worldToScreen(t.x, t.y);
      const r = 2.5 + 4.5 * share;
      c.fillStyle = t.value > 0 ? `hsl(${30 + 90 * share}, 75%, ${55 - 15 * share}%)` : '#b8bec6';
      c.strokeStyle = '#3f3f46';
      c.lineWidth = 0.8;
      c.beginPath();
      if (info.mobile) {
        c.moveTo(sx, sy - r - 1.5); c.lineTo(sx + r + 1.5, sy); c.lineTo(sx, sy + r + 1.5); c.lineTo(sx - r - 1.5, sy);
        c.closePath();
      } else {
        c.arc(sx, sy, r, 0, 2 * Math.PI);
      }
      c.fill();
      c.stroke();
      this.drawn.targets.push({ id: t.id, x: t.x, y: t.y, sx, sy, value: t.value });
    }
  }

  drawTrails(c, f) {
    const frames = this.trailFrames();
    if (!frames) return;
    const k0 = Math.max(0, this.k - frames);
    const many = f.uavs.length > DETAIL_LIMIT;
    const stride = Math.max(1, Math.floor(frames / (many ? 12 : 120)));
    c.lineWidth = 1;
    for (const u of f.uavs) {
      if (u.phase !== 2 && u.phase !== 3) continue;
      const pts = this.traj.uavTrail(u.id, k0, this.k, stride);
      if (pts.length < 4) continue;
      c.strokeStyle = 'rgba(37,99,235,0.28)';
      c.beginPath();
      for (let p = 0; p < pts.length; p += 2) {
        const [sx, sy] = this.worldToScreen(pts[p], pts[p + 1]);
        if (p === 0) c.moveTo(sx, sy); else c.lineTo(sx, sy);
      }
      c.stroke();
    }
  }

  // Members to their leader (dashed), and every UAV to the target it serves (its contract).
  drawLinks(c, f) {
    c.lineWidth = 1;
    for (const u of f.uavs) {
      if (u.phase !== 2 && u.phase !== 3) continue;
      const [sx, sy] = this.worldToScreen(u.x, u.y);
      if (u.leader >= 0 && u.leader !== u.id && u.leader < f.uavs.length) {
        const l = f.uavs[u.leader];
        const [lx, ly] = this.worldToScreen(l.x, l.y);
        c.strokeStyle = 'rgba(147,51,234,0.6)';
        c.setLineDash([4, 3]);
        c.beginPath(); c.moveTo(sx, sy); c.lineTo(lx, ly); c.stroke();
        c.setLineDash([]);
      }
      if (u.target >= 0 && u.target < f.targets.length) {
        const t = f.targets[u.target];
        const [tx, ty] = this.worldToScreen(t.x, t.y);
        c.strokeStyle = 'rgba(234,88,12,0.7)';
        c.beginPath(); c.moveTo(sx, sy); c.lineTo(tx, ty); c.stroke();
      }
    }
  }

  drawUavs(c, f) {
    this.drawn.uavs = [];
    const many = f.uavs.length > DETAIL_LIMIT;
    for (const u of f.uavs) {
      const [sx, sy] = this.worldToScreen(u.x, u.y);
      const airborne = u.phase === 2 || u.phase === 3;
      const role = ROLE[u.role] ?? 'free';
      const colour = airborne ? ROLE_COLOUR[role] : '#94a3b8';
      if (airborne && (this.layers.radar || this.layers.radio)) {
        c.lineWidth = 1;
        if (this.layers.radio) {
          c.strokeStyle = 'rgba(14,116,144,0.25)';
          c.beginPath(); c.arc(sx, sy, this.radio * this.scale, 0, 2 * Math.PI); c.stroke();
        }
        if (this.layers.radar) {
          c.fillStyle = 'rgba(37,99,235,0.06)';
          c.strokeStyle = 'rgba(37,99,235,0.35)';
          c.beginPath(); c.arc(sx, sy, this.radar * this.scale, 0, 2 * Math.PI); c.fill(); c.stroke();
        }
      }
      if (many || !airborne) {
        c.fillStyle = colour;
        c.beginPath(); c.arc(sx, sy, airborne ? 2.5 : 2, 0, 2 * Math.PI); c.fill();
      } else {
        this.glyph(c, sx, sy, u.heading, 9, colour);
      }
      this.drawn.uavs.push({ id: u.id, x: u.x, y: u.y, sx, sy, phase: u.phase, role });
    }
  }

  // An arrow pointing along the heading (counter-clockwise from +x; the screen's y points down).
  glyph(c, sx, sy, heading, size, colour) {
    const cos = Math.cos(heading), sin = -Math.sin(heading);
    const pt = (a, b) => [sx + a * cos - b * sin, sy + a * sin + b * cos];
    c.fillStyle = colour;
    c.strokeStyle = '#fff';
    c.lineWidth = 1;
    c.beginPath();
    c.moveTo(...pt(size, 0));
    c.lineTo(...pt(-size * 0.6, size * 0.55));
    c.lineTo(...pt(-size * 0.3, 0));
    c.lineTo(...pt(-size * 0.6, -size * 0.55));
    c.closePath();
    c.fill();
    c.stroke();
  }

  drawSelection(c) {
    const s = this.selectedDrawn();
    if (!s) return;
    c.strokeStyle = '#111827';
    c.lineWidth = 2;
    c.beginPath(); c.arc(s.sx, s.sy, 12, 0, 2 * Math.PI); c.stroke();
  }

  selectedDrawn() {
    if (!this.selected) return null;
    const list = this.drawn[this.selected.kind];
    return list ? list.find((d) => d.id === this.selected.id) : null;
  }

  // The nearest drawn object within 10 px of a screen point (an obstacle counts from its drawn
  // edge). A target or obstacle must be 0.5 px nearer than the best so far, so a UAV drawn on
  // top of one wins the click.
  pick(sx, sy) {
    const margin = { uavs: 0, targets: 0.5, obstacles: 0.5 };
    let best = null;
    let bestD = 10;
    for (const kind of ['uavs', 'targets', 'obstacles'])
      for (const d of this.drawn[kind]) {
        const dist = Math.hypot(d.sx - sx, d.sy - sy) - (kind === 'obstacles' ? Math.max(0, d.r - 6) : 0);
        if (dist < bestD - margin[kind]) {
          bestD = dist;
          best = { kind, id: d.id };
        }
      }
    return best;
  }

  // What the side panel shows about the selection at the current time.
  describe() {
    const f = this.frame;
    const s = this.selected;
    if (!f || !s) return null;
    const fmt = (v) => Math.round(v).toLocaleString('en-US');
    if (s.kind === 'uavs') {
      const u = f.uavs[s.id];
      const row = this.tables.uavs.get(s.id);
      return {
        title: `UAV ${u.id}`,
        rows: [
          ['phase', PHASE[u.phase] ?? u.phase], ['role', ROLE[u.role] ?? u.role],
          ['team leader', u.leader < 0 ? '—' : u.leader === u.id ? 'itself' : `UAV ${u.leader}`],
          ['current target', u.target < 0 ? '—' : `target ${u.target}`],
          ['position', `(${fmt(u.x)}, ${fmt(u.y)}, ${fmt(u.z)}) ft`],
          ['heading', `${((u.heading * 180) / Math.PI).toFixed(1)}°`],
          ['base', `${this.traj.uavInfo[u.id].base}`],
          ...(row ? [['navigation time', `${row.nt_seconds} s`], ['targets served', `${row.services}`]] : []),
        ],
      };
    }
    if (s.kind === 'targets') {
      const t = f.targets[s.id];
      const info = this.traj.targetInfo[s.id];
      const row = this.tables.targets.get(s.id);
      const served = f.uavs.filter((u) => u.target === s.id).map((u) => u.id);
      return {
        title: `Target ${t.id} (${info.mobile ? 'mobile' : 'static'})`,
        rows: [
          ['value', `${t.value.toFixed(1)} / ${info.value0}`], ['position', `(${fmt(t.x)}, ${fmt(t.y)}) ft`],
          ['engaged by', served.length ? served.map((i) => `UAV ${i}`).join(', ') : '—'],
          ...(row ? [['found', row.found_time === '' ? 'never' : `t = ${row.found_time} s by UAV ${row.found_by}`],
            ['emptied', row.emptied_time === '' ? 'never' : `t = ${row.emptied_time} s`],
            ['served by', String(row.served_by || '—').split(';').filter((x) => x !== '').map((x) => `UAV ${x}`).join(', ') || '—']] : []),
        ],
      };
    }
    const o = f.obstacles[s.id];
    const info = this.traj.obstacleInfo[s.id];
    return {
      title: `${info.kind === 'tower' ? 'Tower' : 'Aircraft'} ${o.id}`,
      rows: [['position', `(${fmt(o.x)}, ${fmt(o.y)}, ${fmt(o.z)}) ft`], ['radius', `${fmt(info.radius)} ft`],
        [info.kind === 'tower' ? 'height' : 'half height', `${fmt(info.height)} ft`],
        ...(info.kind === 'aircraft' ? [['heading', `${((o.heading * 180) / Math.PI).toFixed(1)}°`]] : [])],
    };
  }

  bindInput() {
    const cv = this.canvas;
    let drag = null;
    cv.addEventListener('mousedown', (e) => { drag = { x: e.offsetX, y: e.offsetY, cx: this.cx, cy: this.cy, moved: false }; });
    window.addEventListener('mouseup', (e) => {
      if (drag && !drag.moved && e.target === cv) {
        this.selected = this.pick(e.offsetX, e.offsetY);
        this.draw();
        this.onSelect(this.describe());
      }
      drag = null;
    });
    cv.addEventListener('mousemove', (e) => {
      if (!drag) return;
      const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
      if (!drag.moved) return;
      this.cx = drag.cx - dx / this.scale;
      this.cy = drag.cy + dy / this.scale;
      this.draw();
    });
    cv.addEventListener('wheel', (e) => {
      e.preventDefault();
      const [wx, wy] = this.screenToWorld(e.offsetX, e.offsetY);
      const factor = Math.exp(-e.deltaY * 0.0015);
      this.scale = Math.min(5, Math.max(1e-5, this.scale * factor));
      // Keep the point under the cursor where it is.
      this.cx = wx - (e.offsetX - this.cssW / 2) / this.scale;
      this.cy = wy + (e.offsetY - this.cssH / 2) / this.scale;
      this.draw();
    }, { passive: false });
    cv.addEventListener('dblclick', () => { this.fit(); this.draw(); });
  }

  onSelect() {}
}
