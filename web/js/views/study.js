// Studies: a spec (a base experiment plus grid axes and/or Monte-Carlo variations) is posted to
// POST /api/studies; the view follows GET /api/studies/{id} with progress, ETA and a cancel button,
// then plots a metric: against one axis per controller (log x where the axis spans a decade or
// more), a heatmap over two axes, or the CDF of a Monte-Carlo cloud. Every point links to its run.
import { get, post } from '../api.js';
import { h, clear, fmt, fmtDuration, controllerLabel, toast, RUN_COLORS } from '../util.js';
import { uPlot } from '../chart.js';

const KEY = 'pealab.study';
const METRICS = ['e_rms', 'e_rl', 'e_max', 'u_rms', 'du_max'];

const SINE = { duration: 5.0, settle: 1.0, dt: 0.0002, reference: { type: 'sine', amplitude: 2.0, frequency: 1.0, offset: 5.0 },
  controller: { type: 'pid_dob', params: {} }, metrics: { from: 4.0, to: 5.0 } };
// Starting points for the spec box. "robustness" (server/examples/robustness_study.json): the
// paper's sine scenarios at 1, 2 and 10 Hz for the four controllers over one cloud of 25 stages
// (stiffness, damping, gain and hysteresis each +-20 %), the same stages for every controller.
const EXAMPLES = {
  frequency: { name: 'e_rms against frequency', base: SINE,
    grid: { 'reference.frequency': { logspace: [-1, 1, 9] }, 'controller.type': ['pid_dob', 'asmc', 'olnn_smc'] } },
  gains: { name: 'PID+DOB gains', base: SINE,
    grid: { 'controller.params.kp': { linspace: [0.2, 1.2, 6] }, 'controller.params.ki': { logspace: [1, 3, 6] } } },
  robustness: { name: 'robustness: perturbed stages', base: SINE, samples: 25, seed: 1,
    grid: { 'reference.frequency': [1, 2, 10], 'controller.type': ['open_loop', 'pid_dob', 'asmc', 'olnn_smc'] },
    vary: { 'backend.plant.k': { relative: 0.2 }, 'backend.plant.b': { relative: 0.2 },
      'backend.plant.a': { relative: 0.2 }, 'backend.plant.bw_A': { relative: 0.2 } } },
};

export async function mount(root, route) {
  let studyId = route.args[0] || safeGet(KEY);
  let timer = null;
  let disposed = false;
  let plot = null;

  const exampleSel = h('select', { id: 'study-example', 'aria-label': 'Example spec' },
    Object.keys(EXAMPLES).map((k) => h('option', { value: k }, k)));
  const spec = h('textarea', { id: 'study-spec', rows: 14, spellcheck: 'false', style: { width: '100%', fontFamily: 'monospace' } });
  spec.value = JSON.stringify(EXAMPLES.frequency, null, 2);
  exampleSel.addEventListener('change', () => { spec.value = JSON.stringify(EXAMPLES[exampleSel.value], null, 2); });
  const runBtn = h('button.btn.btn-primary', { type: 'button', id: 'run-study', on: { click: start } }, 'Run study');
  const stopBtn = h('button.btn.hidden', { type: 'button', id: 'stop-study', on: { click: stop } }, 'Cancel');
  root.append(h('div.view-head', h('h1', 'Study'), h('span.spacer'), exampleSel, runBtn));
  root.append(h('p.muted', { style: { maxWidth: '900px' } },
    'A base experiment swept over config paths (grid: lists, linspace, logspace; the points are the product of the axes) ',
    'or Monte-Carlo samples (relative, uniform, normal). Same spec as ', h('code', 'pealab study SPEC.json'), '.'));
  root.append(h('section.panel', spec));
  const progressBox = h('section.panel', { id: 'study-progress' });
  const metricSel = h('select', { id: 'study-metric', 'aria-label': 'Metric' }, METRICS.map((m) => h('option', { value: m }, m)));
  const plotBox = h('section.panel', { id: 'study-plot' });
  const tableBox = h('section.panel', { id: 'study-runs' });
  root.append(progressBox, h('div.row', h('label', 'Metric ', metricSel)), plotBox, tableBox);
  let last = null;
  metricSel.addEventListener('change', () => last && render(last));

  if (studyId) poll();
  else progressBox.append(h('p.muted', 'No study yet from this browser.'));

  async function start() {
    let body;
    try { body = JSON.parse(spec.value); } catch (e) { toast(`The spec is not JSON: ${e.message}`, 'error'); return; }
    runBtn.disabled = true;
    try {
      const res = await post('/api/studies', body);
      studyId = String(res.id);
      safeSet(KEY, studyId);
      history.replaceState(null, '', `#/study/${studyId}`);
      toast(`Study ${res.id}: ${res.points} points`, 'ok');
      poll();
    } catch (e) {
      toast(`Cannot start the study: ${e.message}`, 'error');
      runBtn.disabled = false;
    }
  }

  async function stop() {
    try { await post(`/api/studies/${encodeURIComponent(studyId)}/stop`, {}); } catch (e) { toast(e.message, 'error'); }
  }

  async function poll() {
    clearTimeout(timer);
    let s;
    try { s = await get(`/api/studies/${encodeURIComponent(studyId)}`); } catch (e) {
      if (disposed) return;
      clear(progressBox).append(h('p', `Study ${studyId}: ${e.message}`));
      runBtn.disabled = false;
      return;
    }
    if (disposed) return;
    last = s;
    renderProgress(s);
    const running = s.status === 'running' || s.status === 'stopping';
    runBtn.disabled = running;
    stopBtn.classList.toggle('hidden', !running);
    if (!running) { render(s); root.dataset.ready = 'study'; }
    else timer = setTimeout(poll, 700);
  }

  function renderProgress(s) {
    const done = s.done ?? s.runs.length, total = s.points || 0;
    const pct = total ? (100 * done) / total : 0;
    const eta = s.eta_s == null ? '' : s.status === 'running' ? `ETA ${fmtDuration(s.eta_s)}` : '';
    clear(progressBox).append(h('div.row',
      h('b', `Study ${s.id}: ${s.name}`), h('span.badge', { class: `status-${s.status === 'stopping' ? 'running' : s.status}` }, s.status),
      h('div.progress', { class: s.status === 'completed' ? 'done' : undefined, role: 'progressbar', 'aria-label': 'Study progress',
        'aria-valuemin': '0', 'aria-valuemax': String(total), 'aria-valuenow': String(done) }, h('div', { style: { width: `${pct}%` } })),
      h('span.num', `${done} / ${total} points`), h('span.muted', { id: 'study-eta' }, eta), stopBtn));
  }

  function render(s) {
    if (plot) { plot.destroy(); plot = null; }
    clear(plotBox);
    const metric = metricSel.value;
    const runs = s.runs.filter((r) => r.metrics && Number.isFinite(r.metrics[metric]));
    const gridAxes = Object.keys(safeParse(s).grid || {});
    const numeric = gridAxes.filter((a) => a !== 'controller.type' && runs.every((r) => typeof r.point[a] === 'number'));
    const byCtl = groupBy(runs, (r) => r.point['controller.type'] || 'all');
    if (s.kind !== 'grid') plot = cdfPlot(plotBox, byCtl, metric);
    else if (numeric.length === 1) plot = axisPlot(plotBox, byCtl, numeric[0], metric);
    else if (numeric.length === 2) heatmap(plotBox, runs, numeric[0], numeric[1], metric);
    else plotBox.append(h('p.muted', 'Pick a grid with one or two numeric axes (optionally with controller.type) to plot.'));
    renderTable(s, metric);
  }

  function renderTable(s, metric) {
    clear(tableBox);
    const axes = s.axes || [];
    tableBox.append(h('table.table', h('thead', h('tr', h('th', '#'), ...axes.map((a) => h('th', a)), h('th', 'status'), h('th', metric), h('th', 'trace'))),
      h('tbody', s.runs.map((r) => h('tr',
        h('td', h('a', { href: `#/live/${r.run_id}` }, String(r.index))),
        ...axes.map((a) => h('td.num', typeof r.point[a] === 'number' ? fmt(r.point[a]) : controllerLabel(r.point[a]))),
        h('td', r.status), h('td.num', r.metrics ? fmt(r.metrics[metric]) : '—'),
        h('td', r.trace ? 'kept' : h('button.btn', { type: 'button', on: { click: () => rerun(r.index) } }, 'Re-run with trace')))))));
  }

  async function rerun(index) {
    try {
      const res = await post(`/api/studies/${encodeURIComponent(studyId)}/runs/${index}/rerun`, {});
      location.hash = `#/live/${res.run_id}`;
    } catch (e) { toast(e.message, 'error'); }
  }

  return () => { disposed = true; clearTimeout(timer); if (plot) plot.destroy(); };
}

function safeParse(s) { return s.spec || {}; }
function groupBy(xs, key) { const m = new Map(); for (const x of xs) { const k = key(x); if (!m.has(k)) m.set(k, []); m.get(k).push(x); } return m; }

// The metric against one axis, one line per controller; a click opens the nearest point's run.
function axisPlot(el, byCtl, axis, metric) {
  const xs = [...new Set([...byCtl.values()].flat().map((r) => r.point[axis]))].sort((a, b) => a - b);
  const logX = xs[0] > 0 && xs[xs.length - 1] / xs[0] >= 10;
  const groups = [...byCtl.entries()];
  const data = [xs, ...groups.map(([, rs]) => xs.map((x) => { const r = rs.find((q) => q.point[axis] === x); return r ? r.metrics[metric] : null; }))];
  const all = data.slice(1).flat().filter((v) => v > 0);
  const logY = all.length > 1 && Math.max(...all) / Math.min(...all) >= 100;
  const u = new uPlot({
    width: Math.max(320, el.clientWidth || 600), height: 320,
    scales: { x: { time: false, distr: logX ? 3 : 1 }, y: { distr: logY ? 3 : 1 } },
    axes: [{ label: axis }, { label: metric, size: 60 }],
    series: [{ label: axis }, ...groups.map(([c], i) => ({ label: controllerLabel(c), stroke: RUN_COLORS[i % RUN_COLORS.length], points: { show: true, size: 6 } }))],
  }, data, el);
  u.over.addEventListener('click', () => {
    const i = u.cursor.idx;
    if (i == null) return;
    const [, rs] = groups.find(([, g]) => g.some((r) => r.point[axis] === xs[i])) || [];
    const r = rs && rs.find((q) => q.point[axis] === xs[i]);
    if (r) location.hash = `#/live/${r.run_id}`;
  });
  return u;
}

// Empirical CDF of the metric per controller (Monte-Carlo clouds).
function cdfPlot(el, byCtl, metric) {
  const groups = [...byCtl.entries()].map(([c, rs]) => [c, rs.map((r) => r.metrics[metric]).sort((a, b) => a - b)]);
  const xs = [...new Set(groups.flatMap(([, v]) => v))].sort((a, b) => a - b);
  const data = [xs, ...groups.map(([, v]) => xs.map((x) => { let n = 0; while (n < v.length && v[n] <= x) n++; return n / v.length; }))];
  return new uPlot({
    width: Math.max(320, el.clientWidth || 600), height: 320,
    scales: { x: { time: false, distr: xs[0] > 0 && xs[xs.length - 1] / xs[0] >= 10 ? 3 : 1 }, y: { range: [0, 1] } },
    axes: [{ label: metric }, { label: 'fraction of runs <= value', size: 60 }],
    series: [{ label: metric }, ...groups.map(([c], i) => ({ label: controllerLabel(c), stroke: RUN_COLORS[i % RUN_COLORS.length], paths: uPlot.paths.stepped({ align: 1 }) }))],
  }, data, el);
}

// A heatmap of the metric over two axes (log colour scale), each cell a link to its run.
function heatmap(el, runs, ax, ay, metric) {
  const xs = [...new Set(runs.map((r) => r.point[ax]))].sort((a, b) => a - b);
  const ys = [...new Set(runs.map((r) => r.point[ay]))].sort((a, b) => a - b);
  const vals = runs.map((r) => r.metrics[metric]).filter((v) => v > 0);
  const lo = Math.log(Math.min(...vals)), hi = Math.log(Math.max(...vals));
  const color = (v) => { const t = hi > lo ? (Math.log(v) - lo) / (hi - lo) : 0.5; return `hsl(${240 - 240 * t}, 70%, 50%)`; };
  const table = h('table.table.heatmap', h('thead', h('tr', h('th', `${ay} \\ ${ax}`), ...xs.map((x) => h('th.num', fmt(x))))),
    h('tbody', ys.slice().reverse().map((y) => h('tr', h('th.num', fmt(y)), ...xs.map((x) => {
      const r = runs.find((q) => q.point[ax] === x && q.point[ay] === y);
      return h('td.num', { style: r ? { background: color(r.metrics[metric]), color: '#fff' } : {} },
        r ? h('a', { href: `#/live/${r.run_id}`, style: { color: '#fff' } }, fmt(r.metrics[metric], 3)) : '—');
    })))));
  el.append(h('p.muted', `${metric} over ${ax} (columns) and ${ay} (rows); colour on a log scale`), table);
}

function safeGet(k) { try { return localStorage.getItem(k); } catch { return null; } }
function safeSet(k, v) { try { localStorage.setItem(k, v); } catch { /* private mode */ } }
