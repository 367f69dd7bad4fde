// The run info tab: everything a screenshot needs to say exactly what was run.

import { cards, escapeHtml, num, table } from './charts.js';

export function renderInfo(run, summary, stats, cfg) {
  const k = stats ?? summary?.kernel ?? {};
  cards(document.getElementById('info-cards'), [
    ['model', k.model ?? summary?.model ?? '—'], ['mode', k.mode ?? '—'], ['threads', k.threads ?? '—'],
    ['LPs', k.lps ?? '—'], ['seed', k.seed ?? summary?.seed ?? '—'],
    ['fingerprint', k.fingerprint ?? summary?.fingerprint ?? '—'],
    ['events committed', num(k.events_committed ?? '—')], ['wall time (s)', num(k.wall_seconds ?? '—', 3)],
  ]);
  const kernelRows = Object.entries(k)
    .filter(([key]) => key !== 'per_lp')
    .map(([key, v]) => [escapeHtml(key), escapeHtml(typeof v === 'object' ? JSON.stringify(v) : num(v, 6))]);
  table(document.getElementById('kernel-table'), ['statistic', 'value'], kernelRows);
  const cfgRows = cfg
    ? cfg.entries.map((e) => [escapeHtml(e.key), escapeHtml(e.text), e.isDefault ? '<span class="default-mark">default</span>' : 'set'])
    : [];
  table(document.getElementById('config-table'), ['key', 'value', 'source'], cfgRows);
  table(document.getElementById('files-table'), ['file', 'status', 'size (bytes)', 'detail'],
    Object.entries(run.files).map(([name, f]) => [escapeHtml(name), escapeHtml(f.status), num(f.size), escapeHtml(f.message)]), [2]);
}
