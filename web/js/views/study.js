// Studies: a spec (a base experiment plus grid axes and/or Monte-Carlo variations) is posted to
// POST /api/studies; the view follows GET /api/studies/{id} with progress, ETA and a cancel button,
// then plots a metric: against one axis per controller (log x where the axis spans a decade or
// more), a heatmap over two axes, or the CDF of a Monte-Carlo cloud. Every point links to its run.
import { get, post, schemas } from '../api.js';
import { h, clear, fmt, fmtDuration, controllerLabel, toast, RUN_COLORS } from '../util.js';
import { uPlot } from '../chart.js';
import { METRIC_LABELS, METRIC_UNITS } from '../paper.js';
import { diagnosticBadges, warningList } from '../diagnostics.js';
import { pathLabeller, quantile, groupByGridPoint } from '../study-labels.js';

// path -> {label, unit, text} from the server's field tables (filled before the first render).
let labelOf = (path) => ({ label: path, unit: '', text: path });
const metricText = (m) => `${METRIC_LABELS[m] || m}${METRIC_UNITS[m] ? ` (${METRIC_UNITS[m]})` : ''}`;
const valueText = (axis, v) => (typeof v === 'number' ? `${fmt(v)}${labelOf(axis).unit ? ` ${labelOf(axis).unit}` : ''}` : axis === 'controller.type' ? controllerLabel(v) : String(v));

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
  const specError = h('div.error', { id: 'study-spec-error', role: 'alert' });
  const specWarnings = h('div', { id: 'study-warnings' });  // e.g. a metrics window shorter than a period, at some points
  root.append(h('section.panel', spec, specError, specWarnings));
  const labelsReady = schemas().then((sch) => { labelOf = pathLabeller(sch); }).catch(() => {});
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
    specError.textContent = '';
    spec.removeAttribute('aria-invalid');
    try { body = JSON.parse(spec.value); } catch (e) { showSpecError(`The spec is not JSON: ${e.message}`); return; }
    runBtn.disabled = true;
    try {
      const res = await post('/api/studies', body);
      clear(specWarnings);
      const wl = warningList((res.warnings || []).map((w) => ({ ...w, message: `${w.message} (${w.points} of ${res.points} points, first: point ${w.first_point})` })), { id: 'study-warning-list' });
      if (wl) specWarnings.append(wl);
      studyId = String(res.id);
      safeSet(KEY, studyId);
      history.replaceState(null, '', `#/study/${studyId}`);
      toast(`Study ${res.id}: ${res.points} points`, 'ok');
      poll();
    } catch (e) {
      // The server names the field (grid["reference.frequency"].linspace, base.controller.preset):
      // shown at the spec, where it stays until the next try, not in a toast.
      showSpecError(e.message, e.field);
      runBtn.disabled = false;
    }
  }

  function showSpecError(message, field) {
    clear(specError).append(field ? h('b', { dataset: { field } }, `${field}: `) : '', message.startsWith(`${field}: `) ? message.slice(field.length + 2) : message);
    spec.setAttribute('aria-invalid', 'true');
    if (field) {
      // Put the cursor on the spec's text for that field when it can be found.
      const key = field.match(/\["([^"]+)"\]/)?.[1] || field.split('.').pop();
      const at = spec.value.indexOf(`"${key}"`);
      if (at >= 0) { spec.focus(); spec.setSelectionRange(at, at + key.length + 2); }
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
    if (!running) { await labelsReady; if (disposed) return; render(s); root.dataset.ready = 'study'; }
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
    if (s.kind !== 'grid') plot = cdfPlot(plotBox, groupByGridPoint(runs, gridAxes), gridAxes, metric);
    else if (numeric.length === 1) plot = axisPlot(plotBox, byCtl, numeric[0], metric);
    else if (numeric.length === 2) heatmap(plotBox, runs, numeric[0], numeric[1], metric);
    else plotBox.append(h('p.muted', 'Pick a grid with one or two numeric axes (optionally with controller.type) to plot.'));
    renderTable(s, metric);
  }

  function renderTable(s, metric) {
    clear(tableBox);
    const axes = s.axes || [];
    const warned = s.runs.filter((r) => diagnosticBadges(r).length).length;
    tableBox.append(h('p.small.muted', { id: 'study-diag-summary' }, warned
      ? `${warned} of ${s.runs.length} points carry diagnostics warnings (⚠: DAC rail, chattering, ADC range); their metrics describe a saturated or chattering loop.`
      : 'No point carries a diagnostics warning.'));
    tableBox.append(h('table.table', h('thead', h('tr', h('th', '#'), ...axes.map((a) => h('th', { title: a, dataset: { axis: a } }, labelOf(a).text)),
      h('th', 'status'), h('th', metricText(metric)), h('th', 'diagnostics'), h('th', 'trace'))),
      h('tbody', s.runs.map((r) => h('tr', { dataset: { index: String(r.index) } },
        h('td', h('a', { href: `#/live/${r.run_id}` }, String(r.index))),
        ...axes.map((a) => h('td.num', valueText(a, r.point[a]))),
        h('td', r.status), h('td.num', r.metrics ? fmt(r.metrics[metric]) : '—'),
        h('td', { class: 'study-diag' }, ...diagnosticBadges(r)),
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
    axes: [{ label: labelOf(axis).text }, { label: metricText(metric), size: 60 }],
    series: [{ label: labelOf(axis).text }, ...groups.map(([c], i) => ({ label: controllerLabel(c), stroke: RUN_COLORS[i % RUN_COLORS.length], points: { show: true, size: 6 } }))],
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

// Empirical CDF of the metric per group: one curve per grid point (controller x frequency...), so
// clouds of different conditions are never pooled; a table gives each group's median and p95,
// and the 0.5 and 0.95 levels are drawn across the chart.
function cdfPlot(el, groups, gridAxes, metric) {
  const name = (g) => (g.values.length ? gridAxes.map((a, i) => valueText(a, g.values[i])).join(' · ') : 'all points');
  const sorted = groups.map((g) => ({ g, v: g.runs.map((r) => r.metrics[metric]).sort((a, b) => a - b) }));
  const xs = [...new Set(sorted.flatMap(({ v }) => v))].sort((a, b) => a - b);
  const cdf = (v) => xs.map((x) => { let n = 0; while (n < v.length && v[n] <= x) n++; return n / v.length; });
  const data = [xs, ...sorted.map(({ v }) => cdf(v)), xs.map(() => 0.5), xs.map(() => 0.95)];
  const logX = xs[0] > 0 && xs[xs.length - 1] / xs[0] >= 10;
  const box = h('div');
  el.append(box);
  const u = new uPlot({
    width: Math.max(320, el.clientWidth || 600), height: 340,
    scales: { x: { time: false, distr: logX ? 3 : 1 }, y: { range: [0, 1] } },
    axes: [{ label: metricText(metric) }, { label: 'fraction of points ≤ value', size: 60 }],
    series: [{ label: METRIC_LABELS[metric] || metric },
      ...sorted.map(({ g }, i) => ({ label: name(g), stroke: RUN_COLORS[i % RUN_COLORS.length], dash: i >= RUN_COLORS.length ? [6, 3] : undefined, paths: uPlot.paths.stepped({ align: 1 }) })),
      { label: 'median', stroke: '#888', dash: [2, 4], width: 1 }, { label: 'p95', stroke: '#888', dash: [6, 4], width: 1 }],
  }, data, box);
  el.append(h('table.table', { id: 'study-quantiles' },
    h('thead', h('tr', h('th', gridAxes.length ? gridAxes.map((a) => labelOf(a).label).join(' · ') : 'group'), h('th.num', 'points'),
      h('th.num', `median ${metricText(metric)}`), h('th.num', `p95 ${metricText(metric)}`), h('th.num', 'max'))),
    h('tbody', sorted.map(({ g, v }, i) => h('tr', { dataset: { group: JSON.stringify(g.values) } },
      h('td', h('span', { style: { color: RUN_COLORS[i % RUN_COLORS.length] } }, '■ '), name(g)), h('td.num', String(v.length)),
      h('td.num', fmt(quantile(v, 0.5), 4)), h('td.num', fmt(quantile(v, 0.95), 4)), h('td.num', fmt(v[v.length - 1], 4)))))));
  return u;
}

// A heatmap of the metric over two axes (log colour scale), each cell a link to its run.
function heatmap(el, runs, ax, ay, metric) {
  const xs = [...new Set(runs.map((r) => r.point[ax]))].sort((a, b) => a - b);
  const ys = [...new Set(runs.map((r) => r.point[ay]))].sort((a, b) => a - b);
  const vals = runs.map((r) => r.metrics[metric]).filter((v) => v > 0);
  const lo = Math.log(Math.min(...vals)), hi = Math.log(Math.max(...vals));
  const color = (v) => { const t = hi > lo ? (Math.log(v) - lo) / (hi - lo) : 0.5; return `hsl(${240 - 240 * t}, 70%, 50%)`; };
  const table = h('table.table.heatmap', h('thead', h('tr', h('th', `${labelOf(ay).text} \\ ${labelOf(ax).text}`), ...xs.map((x) => h('th.num', fmt(x))))),
    h('tbody', ys.slice().reverse().map((y) => h('tr', h('th.num', fmt(y)), ...xs.map((x) => {
      const r = runs.find((q) => q.point[ax] === x && q.point[ay] === y);
      return h('td.num', { style: r ? { background: color(r.metrics[metric]), color: '#fff' } : {} },
        r ? h('a', { href: `#/live/${r.run_id}`, style: { color: '#fff' } }, fmt(r.metrics[metric], 3)) : '—');
    })))));
  el.append(h('p.muted', `${metricText(metric)} over ${labelOf(ax).text} (columns) and ${labelOf(ay).text} (rows); colour on a log scale`), table);
}

function safeGet(k) { try { return localStorage.getItem(k); } catch { return null; } }
function safeSet(k, v) { try { localStorage.setItem(k, v); } catch { /* private mode */ } }
