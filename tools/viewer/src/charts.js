// Line charts (uPlot, vendored from npm) and the small HTML pieces the tabs share.

const PALETTE = ['#2563eb', '#ea580c', '#16a34a', '#9333ea', '#dc2626', '#0891b2', '#ca8a04', '#4b5563'];

export function colour(i) {
  return PALETTE[i % PALETTE.length];
}

// x: numbers; series: [{label, values, colour?}]. Returns the uPlot instance (or null with a note
// when there is nothing to plot).
export function lineChart(el, { title, xLabel, yLabel, x, series, yRange }) {
  el.innerHTML = '';
  if (!x.length) {
    el.innerHTML = `<div class="note">${title}: no data</div>`;
    return null;
  }
  const width = Math.max(320, el.clientWidth - 12);
  const opts = {
    title,
    width,
    height: 260,
    scales: { x: { time: false }, y: yRange ? { range: yRange } : {} },
    series: [{ label: xLabel }, ...series.map((s, i) => ({ label: s.label, stroke: s.colour ?? colour(i), width: 1.5, points: { show: false } }))],
    axes: [{ label: xLabel }, { label: yLabel, size: 70 }],
    legend: { live: true },
  };
  const chart = new uPlot(opts, [x, ...series.map((s) => s.values)], el);
  el.dataset.series = String(series.length);
  el.dataset.points = String(x.length);
  return chart;
}

export function cards(el, items) {
  el.className = 'cards';
  el.innerHTML = items
    .map(([k, v]) => `<div class="card"><div class="v">${escapeHtml(String(v))}</div><div class="k">${escapeHtml(k)}</div></div>`)
    .join('');
}

export function table(el, header, rows, numeric = []) {
  const head = `<tr>${header.map((h) => `<th>${escapeHtml(h)}</th>`).join('')}</tr>`;
  const body = rows
    .map((r) => `<tr>${r.map((c, i) => `<td${numeric.includes(i) ? ' class="num"' : ''}>${c}</td>`).join('')}</tr>`)
    .join('');
  el.innerHTML = head + body;
}

export function bars(el, counts) {
  const entries = Object.entries(counts).sort((a, b) => b[1] - a[1]);
  const max = Math.max(1, ...entries.map((e) => e[1]));
  el.innerHTML = entries
    .map(([name, n]) => `<div class="bar-row" data-type="${escapeHtml(name)}"><span class="name">${escapeHtml(name)}</span>` +
      `<span class="bar" style="width:${Math.max(1, (400 * n) / max)}px"></span><span class="count">${n.toLocaleString('en-US')}</span></div>`)
    .join('');
}

export function escapeHtml(s) {
  return s.replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
}

export function num(v, digits = 2) {
  if (typeof v !== 'number') return String(v);
  if (Number.isInteger(v)) return v.toLocaleString('en-US');
  return v.toLocaleString('en-US', { maximumFractionDigits: digits });
}
