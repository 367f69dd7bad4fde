// The live view of a running `uavwarp run --serve PORT`: polls /api/live twice a second and draws
// what the run has committed (the mission map) and the kernel's figures (GVT, lag, rollbacks per
// LP). window.live exposes the latest report and how many arrived (the tests read them).

const live = { report: null, reports: 0, status: 'running', error: null };
window.live = live;

const fmt = (x, d = 3) => (typeof x === 'number' && Number.isFinite(x) ? Number(x.toPrecision(d)).toLocaleString('en') : String(x ?? '–'));

// A canvas at its displayed size, in device pixels.
function sized(canvas) {
  const r = canvas.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(r.width * dpr));
  canvas.height = Math.max(1, Math.round(r.height * dpr));
  const g = canvas.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { g, w: r.width, h: r.height };
}

function drawMap(m) {
  const { g, w, h } = sized(document.getElementById('live-map'));
  g.clearRect(0, 0, w, h);
  if (!m || !m.area) return;
  const s = Math.min(w / m.area[0], h / m.area[1]);
  const X = (x) => x * s, Y = (y) => h - y * s; // north up
  g.strokeStyle = '#d9dde1';
  g.strokeRect(X(0), Y(m.area[1]), m.area[0] * s, m.area[1] * s);
  const [x0, y0, x1, y1] = m.mission;
  g.setLineDash([4, 4]);
  g.strokeStyle = '#94a3b8';
  g.strokeRect(X(x0), Y(y1), (x1 - x0) * s, (y1 - y0) * s);
  g.setLineDash([]);
  g.fillStyle = '#6b7280';
  for (const [x, y] of m.obstacles) g.fillRect(X(x) - 2, Y(y) - 2, 4, 4);
  const vmax = Math.max(1e-9, ...m.targets.map((t) => t[2]));
  for (const [x, y, v] of m.targets) {
    g.beginPath();
    g.arc(X(x), Y(y), 2 + 5 * Math.sqrt(Math.max(0, v) / vmax), 0, 2 * Math.PI);
    g.fillStyle = v > 0 ? 'hsl(120,75%,40%)' : '#b8bec6';
    g.fill();
  }
  const arrow = (x, y, heading, size, colour) => {
    g.save();
    g.translate(X(x), Y(y));
    g.rotate(-heading);
    g.beginPath();
    g.moveTo(size, 0);
    g.lineTo(-size * 0.6, size * 0.55);
    g.lineTo(-size * 0.6, -size * 0.55);
    g.closePath();
    g.fillStyle = colour;
    g.fill();
    g.restore();
  };
  // phase: 2 mission, 3 holding; role: 1 leader, 2 member
  for (const [x, y, heading, phase, role] of m.uavs) {
    const airborne = phase === 2 || phase === 3;
    arrow(x, y, heading, 5, !airborne ? '#94a3b8' : role === 1 ? '#ea580c' : role === 2 ? '#9333ea' : '#2563eb');
  }
  for (const [x, y, heading, flying, slot] of m.externals ?? []) {
    arrow(x, y, heading, 8, flying ? '#dc2626' : '#94a3b8');
    g.fillStyle = '#dc2626';
    g.font = '12px system-ui';
    g.fillText(`ext ${slot}`, X(x) + 9, Y(y) - 6);
  }
}

// One series over wall time, scaled to the canvas.
function drawSeries(id, points, colour, label) {
  const { g, w, h } = sized(document.getElementById(id));
  g.clearRect(0, 0, w, h);
  if (points.length === 0) return;
  const xmax = Math.max(1e-9, points[points.length - 1][0]);
  const ymax = Math.max(1e-9, ...points.map((p) => p[1]));
  g.strokeStyle = colour;
  g.lineWidth = 1.5;
  g.beginPath();
  points.forEach(([x, y], i) => {
    const px = 4 + (x / xmax) * (w - 8), py = h - 14 - (y / ymax) * (h - 24);
    if (i === 0) g.moveTo(px, py);
    else g.lineTo(px, py);
  });
  g.stroke();
  g.fillStyle = '#6b7580';
  g.font = '11px system-ui';
  g.fillText(`${label} max ${fmt(ymax)} · wall ${fmt(xmax)} s`, 6, h - 3);
}

function drawBars(id, values) {
  const { g, w, h } = sized(document.getElementById(id));
  g.clearRect(0, 0, w, h);
  g.fillStyle = '#6b7580';
  g.font = '11px system-ui';
  if (!values || values.length === 0) {
    g.fillText('none: only optimistic mode rolls back', 6, h / 2);
    return;
  }
  const vmax = Math.max(1, ...values);
  const bw = (w - 8) / values.length;
  g.fillStyle = '#b42318';
  values.forEach((v, i) => {
    const bh = (v / vmax) * (h - 24);
    g.fillRect(4 + i * bw, h - 14 - bh, Math.max(1, bw - 1), bh);
  });
  g.fillStyle = '#6b7580';
  g.fillText(`${values.length} LPs · most ${fmt(vmax)} · all ${fmt(values.reduce((a, b) => a + b, 0))}`, 6, h - 3);
}

function render(r) {
  const k = r.kernel ?? {};
  document.getElementById('live-title').textContent =
    `${k.model ?? ''} · ${k.mode ?? ''} · ${k.threads ?? ''} thread(s)${k.realtime ? ` · paced at ${k.realtime}x` : ''}`;
  const eff = k.processed ? k.committed / k.processed : 1;
  const rows = [
    ['GVT', `${fmt(k.gvt, 6)} / ${fmt(k.end_time, 6)}`],
    ['committed events', fmt(k.committed, 9)],
    ['efficiency', `${(100 * eff).toFixed(1)} %`],
    ['wall', `${fmt(k.wall_seconds, 4)} s`],
    ['lag', k.realtime ? `${fmt(k.lag)} (max ${fmt(k.lag_max)})` : 'not paced'],
  ];
  document.getElementById('live-figures').innerHTML = rows.map(([a, b]) => `<span class="muted">${a}</span><span>${b}</span>`).join('');
  drawMap(r.model);
  const hist = r.history ?? [];
  drawSeries('live-gvt', hist.map((p) => [p[0], p[1]]), '#2563eb', 'GVT');
  drawSeries('live-lag', hist.map((p) => [p[0], p[2]]), '#ea580c', 'lag');
  drawBars('live-lps', k.lp_rollbacks);
}

async function poll() {
  const status = document.getElementById('live-status');
  try {
    const res = await fetch('/api/live', { cache: 'no-store' });
    const r = await res.json();
    live.report = r;
    live.reports += 1;
    live.status = r.status;
    status.textContent = r.status;
    status.className = r.status === 'running' ? 'running' : '';
    render(r);
    if (r.status === 'running') setTimeout(poll, 500);
  } catch (e) {
    // The run has ended and taken its server with it (or was never there).
    live.error = e.message;
    live.status = live.report ? 'ended' : 'unreachable';
    status.textContent = live.report ? 'the run has ended' : `cannot reach the run: ${e.message}`;
    status.className = 'gone';
  }
}

poll();
