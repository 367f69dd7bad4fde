// The mission charts tab: summary.json's numbers, utility.csv over virtual time, message counts.

import { bars, cards, lineChart, num } from './charts.js';

export function renderMission(summary, utility) {
  const m = summary.metrics ?? {};
  cards(document.getElementById('summary-cards'), [
    ['ASC (s)', num(summary.asc_seconds)], ['MNT (s)', num(summary.mnt_seconds)],
    ['mean NT (s)', num(m.nt_mean_seconds ?? '—')], ['strategy', m.strategy ?? '—'],
    ['UAVs', summary.uavs], ['targets', summary.targets], ['targets emptied', summary.targets_emptied],
    ['utility', num(summary.utility_total)], ['collisions', summary.collisions],
    ['mission end (s)', num(m.mission_end_seconds ?? '—')],
    ['50% utility at (s)', num(m.time_to_50pct_utility ?? '—')],
    ['90% utility at (s)', num(m.time_to_90pct_utility ?? '—')],
    ['UAVs per target', num(m.mean_uavs_per_target ?? '—')],
  ]);
  const chartU = document.getElementById('chart-utility');
  const chartT = document.getElementById('chart-targets');
  if (utility) {
    const rows = utility.rows;
    const x = rows.map((r) => r.time);
    lineChart(chartU, {
      title: 'Accumulated utility', xLabel: 'virtual time (s)', yLabel: 'utility (value consumed)', x,
      series: [{ label: 'utility', values: rows.map((r) => r.utility) }],
    });
    lineChart(chartT, {
      title: 'Targets and UAVs', xLabel: 'virtual time (s)', yLabel: 'count', x,
      series: [
        { label: 'targets remaining', values: rows.map((r) => summary.targets - r.targets_emptied) },
        { label: 'targets found', values: rows.map((r) => r.targets_found) },
        { label: 'UAVs airborne', values: rows.map((r) => r.uavs_airborne ?? null) },
      ],
    });
  } else {
    chartU.innerHTML = '<div class="note">utility.csv is missing or malformed (see above)</div>';
    chartT.innerHTML = '';
  }
  const counts = { ...(summary.messages_by_type ?? {}) };
  for (const [k, v] of Object.entries(m.radio_messages_by_kind ?? {})) counts[`radio: ${k}`] = v;
  // The team strategy's Contract Net: calls, bids, awards, declines, reassignments, ...
  for (const [k, v] of Object.entries(m.contract_net ?? {})) counts[`contract net: ${k}`] = v;
  bars(document.getElementById('messages'), counts);
}
