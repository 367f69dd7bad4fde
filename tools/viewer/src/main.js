// Boots the viewer: asks the server what the run directory holds, reads what is usable, and
// builds the four tabs. Every problem found ends up in the red banner and on the terminal.
// window.viewer exposes the page state (tests read it; users can poke at it from the console).

import { escapeHtml } from './charts.js';
import { fetchCsv, fetchJson, fetchRun, parseConfig, reportProblem, Trajectory } from './data.js';
import { renderInfo } from './runinfo.js';
import { renderMission } from './mission.js';
import { ProfileView, profileMissing } from './profile.js';
import { Replay } from './replay.js';

const problems = [];
const viewer = { ready: false, problems, replay: null, profile: null, openMs: 0 };
window.viewer = viewer;

// `key`: a later problem with the same key replaces this one, so a file whose reads fail on every
// scrub shows its latest failure, not a growing list of them.
const keyed = new Map();
function showProblem(message, { echo = true, key = null } = {}) {
  if (problems.includes(message)) return;
  const at = key !== null && keyed.has(key) ? problems.indexOf(keyed.get(key)) : -1;
  if (at >= 0) problems[at] = message;
  else problems.push(message);
  if (key !== null) keyed.set(key, message);
  const el = document.getElementById('problems');
  el.hidden = false;
  el.innerHTML = `<strong>This run directory has problems; the viewer shows what it can.</strong>${problems.map(escapeHtml).join('\n')}`;
  if (echo) reportProblem(message);
}

// A file that was fine at start failed to read (deleted, replaced, truncated while served): says
// why, then asks the server to check the directory again and shows what it finds now.
function fileFailed(e) {
  showProblem(e.message, { key: e.file ?? null });
  fetchRun()
    .then((now) => { for (const p of now.problems) showProblem(p, { echo: false }); })
    .catch(() => {}); // the server is gone: the failure above already says so
}

// Reads one file the server found usable; a failure becomes a problem, not an exception.
async function load(run, name, reader) {
  const f = run.files[name];
  if (!f || f.status !== 'ok') return null;
  try {
    return await reader(name);
  } catch (e) {
    fileFailed(e);
    return null;
  }
}

function setupTabs(builders) {
  const built = new Set();
  const show = (name) => {
    for (const b of document.querySelectorAll('#tabs button')) b.classList.toggle('active', b.dataset.tab === name);
    for (const s of document.querySelectorAll('.tab')) s.classList.toggle('active', s.id === `tab-${name}`);
    // Charts size themselves to their container, so a tab is built the first time it is visible.
    if (!built.has(name) && builders[name]) {
      built.add(name);
      Promise.resolve()
        .then(builders[name])
        .catch((e) => showProblem(`${name} tab: ${e.message}`));
    }
    viewer.tab = name;
  };
  for (const b of document.querySelectorAll('#tabs button')) b.addEventListener('click', () => show(b.dataset.tab));
  viewer.showTab = show;
  return show;
}

function setupControls(replay) {
  const slider = document.getElementById('slider');
  const clock = document.getElementById('clock');
  const playBtn = document.getElementById('play');
  const speed = document.getElementById('speed');
  const traj = replay.traj;
  slider.max = String(traj.frames - 1);
  for (const s of Replay.speeds()) speed.add(new Option(String(s), String(s), s === replay.speed, s === replay.speed));
  speed.addEventListener('change', () => { replay.speed = Number(speed.value); });
  let hashTimer = null;
  replay.onTime = (t) => {
    slider.value = String(replay.k);
    clock.textContent = `t = ${t.toFixed(0)} s / ${traj.endTime.toFixed(0)} s`;
    clearTimeout(hashTimer);
    hashTimer = setTimeout(() => history.replaceState(null, '', `#t=${t.toFixed(0)}`), 150);
    if (replay.selected) renderSelection(replay.describe());
  };
  replay.onPlay = (on) => { playBtn.textContent = on ? '❚❚' : '▶'; };
  replay.onSelect = renderSelection;
  slider.addEventListener('input', () => replay.setTime(traj.t0 + Number(slider.value) * traj.interval));
  playBtn.addEventListener('click', () => (replay.playing ? replay.pause() : replay.play()));
  document.getElementById('step-back').addEventListener('click', () => replay.step(-1));
  document.getElementById('step-fwd').addEventListener('click', () => replay.step(1));
  window.addEventListener('keydown', (e) => {
    if (viewer.tab !== 'replay' || e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    if (e.key === 'ArrowLeft') replay.step(-1);
    else if (e.key === 'ArrowRight') replay.step(1);
    else if (e.key === ' ') { e.preventDefault(); replay.playing ? replay.pause() : replay.play(); }
  });
  // Reads each control into replay.layers now (the first setTime draws with them) and redraws on
  // every later change.
  const layer = (id, key, prop = 'checked') => {
    const el = document.getElementById(id);
    const read = () => {
      replay.layers[key] = prop === 'checked' ? el.checked : Math.max(0, Number(el.value) || 0);
    };
    el.addEventListener(prop === 'checked' ? 'change' : 'input', () => {
      read();
      replay.ensure(replay.k).then(() => replay.draw());
    });
    read();
  };
  layer('show-trails', 'trails');
  layer('trail-length', 'trailSeconds', 'value');
  layer('show-radar', 'radar');
  layer('show-radio', 'radio');
  layer('show-links', 'links');
  layer('show-obstacle-range', 'extents');
  window.addEventListener('hashchange', () => {
    const t = timeFromHash();
    if (t !== null && traj.frameOf(t) !== replay.k) replay.setTime(t);
  });
}

function renderSelection(d) {
  const el = document.getElementById('selection');
  if (!d) {
    el.innerHTML = '<span class="muted">Nothing there. Click a UAV, target or obstacle.</span>';
    return;
  }
  el.innerHTML = `<strong id="selection-title">${escapeHtml(d.title)}</strong><table>${d.rows
    .map(([k, v]) => `<tr><td class="muted">${escapeHtml(k)}</td><td>${escapeHtml(String(v))}</td></tr>`)
    .join('')}</table>`;
}

function timeFromHash() {
  const m = location.hash.match(/[#&]t=([0-9.]+)/);
  return m ? Number(m[1]) : null;
}

function legend() {
  document.getElementById('map-legend').innerHTML = [
    ['#2563eb', 'UAV, free'], ['#ea580c', 'UAV, team leader'], ['#9333ea', 'UAV, team member'],
    ['#94a3b8', 'UAV on the ground'], ['hsl(120,75%,40%)', 'target (size, colour: value left; ◆ mobile)'],
    ['#b8bec6', 'target emptied'], ['#6b7280', 'tower'], ['#dc2626', 'aircraft'],
  ].map(([c, t]) => `<div><span class="swatch" style="background:${c}"></span>${t}</div>`).join('');
}

async function main() {
  const start = performance.now();
  let run;
  try {
    run = await fetchRun();
  } catch (e) {
    showProblem(`cannot reach the viewer server: ${e.message}`, { echo: false });
    return;
  }
  viewer.run = run;
  document.getElementById('run-title').textContent = run.dir;
  for (const p of run.problems) showProblem(p, { echo: false }); // the server printed these already

  const summary = await load(run, 'summary.json', fetchJson);
  const stats = await load(run, 'stats.json', fetchJson);
  const cfg = summary && typeof summary.config === 'string' ? parseConfig(summary.config) : null;
  const utility = await load(run, 'utility.csv', fetchCsv);
  const uavRows = await load(run, 'uavs.csv', fetchCsv);
  const targetRows = await load(run, 'targets.csv', fetchCsv);
  const byId = (t, key) => new Map((t?.rows ?? []).map((r) => [r[key], r]));
  const tables = { uavs: byId(uavRows, 'uav'), targets: byId(targetRows, 'target') };
  const traj = await load(run, 'trajectory.bin', () => Trajectory.open(run.files['trajectory.bin'].size, new URLSearchParams(location.search).has('stream')));
  if (summary) {
    const k = summary.kernel ?? stats ?? {};
    document.getElementById('run-title').textContent =
      `${run.dir} · ${summary.metrics?.strategy ?? summary.model} · ${summary.uavs} UAVs · seed ${summary.seed} · ${k.mode ?? ''}`;
  }

  const show = setupTabs({
    mission: () => (summary ? renderMission(summary, utility) : null),
    // A profile can be several MB of CSV: read it when its tab is first opened.
    profile: async () => {
      const profile = run.files['profile.csv']?.status === 'ok' ? await load(run, 'profile.csv', fetchCsv) : null;
      if (!profile)
        return profileMissing(run.files['profile.csv']?.status === 'ok'
          ? 'profile.csv could not be read (see the problems above)'
          : run.files['profile.csv']?.message ?? 'no kernel profile for this run');
      viewer.profile = new ProfileView(profile.rows);
      viewer.profile.render();
    },
    info: () => renderInfo(run, summary, stats, cfg),
  });


  if (traj && cfg) {
    legend();
    const replay = new Replay(document.getElementById('map'), traj, cfg, tables);
    viewer.replay = replay;
    replay.onError = fileFailed;
    setupControls(replay);
    await replay.setTime(timeFromHash() ?? traj.t0);
  } else {
    document.getElementById('map-wrap').innerHTML =
      '<div class="note" style="padding:24px">No replay: it needs a readable trajectory.bin and summary.json (see the problems above).</div>';
  }
  show('replay');
  viewer.openMs = performance.now() - start;
  viewer.ready = true;
  document.body.dataset.ready = '1';
}

main().catch((e) => {
  showProblem(`viewer error: ${e.message}`);
  viewer.ready = true;
  document.body.dataset.ready = '1';
});
