// The kernel profile tab: where and when the Time Warp kernel rolled back, from a --profile CSV
// (README.md "Output" documents its columns: a row per LP and per worker at every GVT round).

import { cards, colour, escapeHtml, lineChart, num, table } from './charts.js';

// Time buckets for the charts and the heat-map columns: about twenty GVT rounds each, so a bucket
// is never empty by accident, at most 150.
function bucketCount(rows) {
  return Math.max(20, Math.min(150, Math.floor(new Set(rows.map((r) => r.round)).size / 20)));
}

export function summarizeProfile(rows) {
  const lps = new Map();
  const workers = new Map();
  let wallMax = 0;
  let gvtMax = 0;
  for (const r of rows) {
    wallMax = Math.max(wallMax, r.wall_s);
    if (Number.isFinite(r.gvt)) gvtMax = Math.max(gvtMax, r.gvt);
    const map = r.kind === 'lp' ? lps : workers;
    let s = map.get(r.id);
    if (!s) map.set(r.id, (s = { id: r.id, worker: r.worker, processed: 0, committed: 0, rolled_back: 0, rollbacks: 0 }));
    s.processed += r.processed;
    s.committed += r.committed;
    s.rolled_back += r.rolled_back;
    s.rollbacks += r.rollbacks;
  }
  return {
    lps: [...lps.values()].sort((a, b) => a.id - b.id),
    workers: [...workers.values()].sort((a, b) => a.id - b.id),
    wallMax,
    gvtMax,
  };
}

// Sums the LP rows into buckets of `by` (wall_s or gvt); rows with a non-finite key are dropped.
function bucketize(rows, n, by, max, select = (r) => r.kind === 'lp') {
  const width = max > 0 ? max / n : 1;
  const b = { x: [], processed: new Array(n).fill(0), committed: new Array(n).fill(0), rolled_back: new Array(n).fill(0), rollbacks: new Array(n).fill(0) };
  for (let i = 0; i < n; i++) b.x.push((i + 0.5) * width);
  for (const r of rows) {
    if (!select(r) || !Number.isFinite(r[by])) continue;
    const i = Math.min(n - 1, Math.max(0, Math.floor(r[by] / width)));
    b.processed[i] += r.processed;
    b.committed[i] += r.committed;
    b.rolled_back[i] += r.rolled_back;
    b.rollbacks[i] += r.rollbacks;
  }
  b.width = width;
  return b;
}

export class ProfileView {
  constructor(rows) {
    this.rows = rows;
    this.summary = summarizeProfile(rows);
    this.buckets = bucketCount(rows);
  }

  render() {
    const { lps, workers, wallMax, gvtMax } = this.summary;
    const total = lps.reduce((a, s) => ({ processed: a.processed + s.processed, committed: a.committed + s.committed,
      rolled_back: a.rolled_back + s.rolled_back, rollbacks: a.rollbacks + s.rollbacks }), { processed: 0, committed: 0, rolled_back: 0, rollbacks: 0 });
    const rounds = new Set(this.rows.map((r) => r.round)).size;
    cards(document.getElementById('profile-cards'), [
      ['LPs', lps.length], ['workers', workers.length], ['GVT rounds', num(rounds)],
      ['events processed', num(total.processed)], ['rolled back', num(total.rolled_back)], ['rollbacks', num(total.rollbacks)],
      ['efficiency', total.processed ? `${((100 * (total.processed - total.rolled_back)) / total.processed).toFixed(2)} %` : '—'],
      ['wall time', `${wallMax.toFixed(2)} s`],
    ]);

    const w = bucketize(this.rows, this.buckets, 'wall_s', wallMax);
    lineChart(document.getElementById('chart-rb-wall'), {
      title: 'Rollbacks over wall time', xLabel: 'wall time (s)', yLabel: `per ${fmtWidth(w.width)} s`, x: w.x,
      series: [{ label: 'events rolled back', values: w.rolled_back }, { label: 'rollbacks', values: w.rollbacks }],
    });
    const g = bucketize(this.rows, this.buckets, 'gvt', gvtMax);
    lineChart(document.getElementById('chart-rb-gvt'), {
      title: 'Rollbacks over GVT (virtual time)', xLabel: 'GVT (s of virtual time)', yLabel: `per ${fmtWidth(g.width)} s`, x: g.x,
      series: [{ label: 'events rolled back', values: g.rolled_back }, { label: 'rollbacks', values: g.rollbacks }],
    });
    let cumP = 0, cumRb = 0;
    const effNow = [], effCum = [];
    for (let i = 0; i < w.x.length; i++) {
      cumP += w.processed[i];
      cumRb += w.rolled_back[i];
      effNow.push(w.processed[i] ? 100 * (1 - w.rolled_back[i] / w.processed[i]) : null);
      effCum.push(cumP ? 100 * (1 - cumRb / cumP) : null);
    }
    lineChart(document.getElementById('chart-eff'), {
      title: 'Efficiency (events not rolled back / processed)', xLabel: 'wall time (s)', yLabel: '%', x: w.x,
      series: [{ label: 'in the interval', values: effNow }, { label: 'so far', values: effCum }],
    });
    lineChart(document.getElementById('chart-eff-gvt'), {
      title: 'Efficiency over GVT', xLabel: 'GVT (s of virtual time)', yLabel: '%', x: g.x,
      series: [{ label: 'in the interval', values: g.processed.map((p, i) => (p ? 100 * (1 - g.rolled_back[i] / p) : null)) }],
    });
    lineChart(document.getElementById('chart-rate'), {
      title: 'Committed events per second', xLabel: 'wall time (s)', yLabel: 'events/s', x: w.x,
      series: [{ label: 'committed/s', values: w.committed.map((c) => c / w.width) },
        { label: 'processed/s', values: w.processed.map((c) => c / w.width) }],
    });
    const byRound = new Map();
    for (const r of this.rows)
      if (Number.isFinite(r.gvt)) {
        const prev = byRound.get(r.round);
        if (!prev || r.wall_s > prev.wall_s) byRound.set(r.round, { wall_s: r.wall_s, gvt: r.gvt });
      }
    const pts = [...byRound.values()].sort((a, b) => a.wall_s - b.wall_s);
    const step = Math.max(1, Math.floor(pts.length / 2000));
    const sampled = pts.filter((_, i) => i % step === 0);
    lineChart(document.getElementById('chart-gvt'), {
      title: 'GVT progress', xLabel: 'wall time (s)', yLabel: 'GVT (s of virtual time)', x: sampled.map((p) => p.wall_s),
      series: [{ label: 'GVT', values: sampled.map((p) => p.gvt) }],
    });
    lineChart(document.getElementById('chart-workers'), {
      title: 'Events rolled back per worker', xLabel: 'wall time (s)', yLabel: `per ${fmtWidth(w.width)} s`, x: w.x,
      series: workers.map((wk, i) => ({ label: `worker ${wk.id}`, colour: colour(i),
        values: bucketize(this.rows, this.buckets, 'wall_s', wallMax, (r) => r.kind === 'worker' && r.id === wk.id).rolled_back })),
    });
    this.heatmap(lps, wallMax);
    const lpTable = document.getElementById('lp-table');
    table(lpTable, ['LP', 'worker', 'processed', 'committed', 'rolled back', 'rollbacks', 'efficiency'],
      lps.map((s) => [s.id, s.worker, num(s.processed), num(s.committed), num(s.rolled_back), num(s.rollbacks),
        s.processed ? `${((100 * (s.processed - s.rolled_back)) / s.processed).toFixed(2)} %` : '—']), [0, 1, 2, 3, 4, 5, 6]);
    [...lpTable.querySelectorAll('tr')].slice(1).forEach((tr, i) => { tr.dataset.lp = String(lps[i].id); });
  }

  // LP × wall-time grid of rolled-back events, log colour scale; hover for the numbers.
  heatmap(lps, wallMax) {
    const canvas = document.getElementById('heatmap');
    const tip = document.getElementById('heatmap-tip');
    const index = new Map(lps.map((s, i) => [s.id, i]));
    const cols = this.buckets;
    const grid = lps.map(() => new Float64Array(cols));
    const width = wallMax > 0 ? wallMax / cols : 1;
    for (const r of this.rows) {
      if (r.kind !== 'lp') continue;
      const c = Math.min(cols - 1, Math.floor(r.wall_s / width));
      grid[index.get(r.id)][c] += r.rolled_back;
    }
    let max = 0;
    for (const row of grid) for (const v of row) max = Math.max(max, v);
    const rowH = Math.max(3, Math.min(16, Math.floor(480 / Math.max(1, lps.length))));
    const labelW = 56;
    const cssW = Math.max(400, canvas.parentElement.clientWidth - 12);
    const cssH = rowH * lps.length + 24;
    const dpr = window.devicePixelRatio || 1;
    canvas.style.height = `${cssH}px`;
    canvas.width = Math.round(cssW * dpr);
    canvas.height = Math.round(cssH * dpr);
    const c = canvas.getContext('2d');
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.clearRect(0, 0, cssW, cssH);
    const cellW = (cssW - labelW) / cols;
    c.font = '10px system-ui';
    for (let i = 0; i < lps.length; i++) {
      if (rowH >= 9 || i % Math.ceil(9 / rowH) === 0) {
        c.fillStyle = '#374151';
        c.fillText(`LP ${lps[i].id}`, 2, i * rowH + rowH - 2);
      }
      for (let j = 0; j < cols; j++) {
        const v = grid[i][j];
        c.fillStyle = v > 0 ? heat(Math.log1p(v) / Math.log1p(max)) : '#f3f4f6';
        c.fillRect(labelW + j * cellW, i * rowH, Math.ceil(cellW), rowH - (rowH > 4 ? 1 : 0));
      }
    }
    c.fillStyle = '#374151';
    c.fillText('0 s', labelW, cssH - 8);
    c.fillText(`${wallMax.toFixed(2)} s wall time`, cssW - 110, cssH - 8);
    this.heatRows = lps.length;
    canvas.dataset.rows = String(lps.length);
    canvas.onmousemove = (e) => {
      const i = Math.floor(e.offsetY / rowH);
      const j = Math.floor((e.offsetX - labelW) / cellW);
      if (i < 0 || i >= lps.length || j < 0 || j >= cols) return;
      tip.textContent = `LP ${lps[i].id} (worker ${lps[i].worker}), wall ${(j * width).toFixed(3)}–${((j + 1) * width).toFixed(3)} s: ${grid[i][j]} events rolled back`;
    };
    tip.textContent = max > 0 ? `darkest = ${num(max)} events rolled back in one cell` : 'no rollbacks in this run';
  }
}

function heat(t) {
  // light yellow -> red -> dark purple
  const h = 50 - 60 * t;
  const l = 85 - 55 * t;
  return `hsl(${h}, 90%, ${l}%)`;
}

function fmtWidth(w) {
  return w >= 1 ? w.toFixed(1) : w.toPrecision(2);
}

export function profileMissing(message) {
  const el = document.getElementById('profile-empty');
  el.hidden = false;
  el.innerHTML = escapeHtml(message);
  document.getElementById('profile-body').hidden = true;
}
