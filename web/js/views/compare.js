// Compare 2-6 runs: overlaid traces and errors (zooming re-fetches that window from the server at
// full detail with min/max decimation), the metrics in Table 2's layout, e_rms bars, hysteresis
// loops x vs xd over the metrics window, the error spectrum, and the configs side by side.
import { get, query } from '../api.js';
import { h, clear, fmt, fixed, controllerLabel, scenarioLabel, statusBadge, flatten, RUN_COLORS, CONTROLLER_ORDER, SCENARIO_ORDER, toast, debounce } from '../util.js';
import { timeChart, xyChart, uPlot } from '../chart.js';
import { amplitudeSpectrum, logPeakBins } from '../series.js';
import { METRIC_LABELS, METRIC_UNITS, paperValue } from '../paper.js';
import { differences, unfinished, rankable } from '../comparable.js';
import { diagnosticBadges } from '../diagnostics.js';
import { bodeOverlay } from '../bode.js';
import { loopOverlay } from '../loop.js';
import { gainSet } from '../provenance.js';

const TABLE2_METRICS = ['e_rl', 'e_rms', 'e_max'];
const OTHER_METRICS = ['u_rms', 'du_max', 'stroke', 'samples'];
const LOWER_IS_BETTER = new Set(['e_rl', 'e_rms', 'e_max', 'u_rms', 'du_max']);
const FFT_N = 16384;
const MAX_TRACE_RUNS = 6;  // traces overlay at most this many runs; metrics compare any number (the server's max)

// More runs than the traces can overlay: their metrics side by side (GET /api/compare with
// traces=false), one row per run, sortable, the best of each column marked.
async function metricsOnly(root, ids) {
  root.append(h('div.view-head', h('h1', `Compare ${ids.length} runs`), h('span.spacer'),
    h('span.muted.small', `metrics only: traces overlay at most ${MAX_TRACE_RUNS} runs`), h('a.btn', { href: '#/runs' }, 'Change selection')));
  const box = h('section.panel', { id: 'compare-metrics-only' }, h('p.muted', 'Loading…'));
  root.append(box);
  let cmp;
  try {
    cmp = await get(`/api/compare${query({ ids: ids.join(','), traces: 'false' })}`);
  } catch (e) {
    clear(box).append(h('p', { role: 'alert' }, `Cannot compare: ${e.message}`));
    return null;
  }
  const metrics = [...TABLE2_METRICS, 'u_rms', 'du_max'];
  const value = (r, m) => (r.metrics && typeof r.metrics[m] === 'number' ? r.metrics[m] : null);
  const best = Object.fromEntries(metrics.map((m) => {
    const vs = cmp.runs.map((r) => value(r, m)).filter((v) => v !== null);
    return [m, vs.length ? Math.min(...vs) : null];
  }));
  let sortBy = 'e_rms';
  const tbody = h('tbody');
  const draw = () => {
    clear(tbody);
    const rows = [...cmp.runs].sort((a, b) => (value(a, sortBy) ?? Infinity) - (value(b, sortBy) ?? Infinity));
    for (const r of rows) {
      tbody.append(h('tr', { dataset: { id: String(r.id) } },
        h('td.num', h('a', { href: `#/live/${r.id}` }, `#${r.id}`)), h('td', r.name), h('td', controllerLabel(r.controller)),
        h('td', gainSet(r)), h('td', r.scenario ? scenarioLabel(r.scenario) : h('span.muted', '—')),
        h('td', statusBadge(r.status), ...diagnosticBadges(r)),
        metrics.map((m) => h('td.num', { dataset: { metric: m }, class: value(r, m) !== null && value(r, m) === best[m] ? 'best' : undefined }, fmt(value(r, m), 4)))));
    }
  };
  const head = h('tr', h('th.num', '#'), h('th', 'Name'), h('th', 'Controller'), h('th', 'Gains'), h('th', 'Scenario'), h('th', 'Status'),
    metrics.map((m) => h('th.num', h('button.sort', { type: 'button', dataset: { sort: m }, on: { click: () => { sortBy = m; draw(); } } },
      `${METRIC_LABELS[m] || m}${METRIC_UNITS[m] ? ` (${METRIC_UNITS[m]})` : ''}`))));
  clear(box).append(h('p.muted.small', `sorted by the clicked column, smallest first; the best value of each column is marked. Pick ${MAX_TRACE_RUNS} or fewer to overlay traces.`),
    h('div.table-wrap', h('table#compare-metrics-table', h('thead', head), tbody)));
  draw();
  root.dataset.ready = 'compare';
  return null;
}

export async function mount(root, route) {
  const t0 = performance.now();
  const ids = (route.query.get('ids') || '').split(',').map((s) => s.trim()).filter(Boolean);
  if (ids.length > MAX_TRACE_RUNS) return metricsOnly(root, ids);
  if (ids.length < 2) return picker(root, ids);

  let disposed = false;
  const charts = [];
  let zoomCtl = null;
  const head = h('div.view-head', h('h1', `Compare ${ids.length} runs`), h('span.spacer'), h('span.muted.small#compare-timing'), h('a.btn', { href: '#/runs' }, 'Change selection'));
  const legend = h('div.panel.legend-runs', { id: 'compare-legend' }, h('span.muted', 'Loading…'));
  root.append(head, legend);

  let cmp;
  const maxPoints = Math.min(4000, Math.max(1000, Math.round(window.innerWidth * 1.5)));
  try {
    cmp = await get(`/api/compare${query({ ids: ids.join(','), channels: 'xd,x,e', max_points: maxPoints })}`);
  } catch (e) {
    clear(legend).append(h('p', `Cannot compare: ${e.message}${e.field ? ` (${e.field})` : ''}`));
    return null;
  }
  if (disposed) return null;
  const runs = cmp.runs;
  const color = new Map(runs.map((r, i) => [String(r.id), RUN_COLORS[i % RUN_COLORS.length]]));
  const label = (r) => `#${r.id} ${controllerLabel(r.controller)}${r.scenario ? ` · ${scenarioLabel(r.scenario)}` : ''}`;

  clear(legend);
  for (const r of runs) {
    legend.append(h('span', h('span.swatch', { style: { background: color.get(String(r.id)), height: '4px' } }),
      h('a', { href: `#/live/${r.id}` }, label(r)), ' ', h('span.muted.small', r.name), ' ', gainSet(r), ' ', statusBadge(r.status), ...diagnosticBadges(r)));
  }
  const comparability = comparabilityPanel(runs, color);
  if (comparability) root.append(comparability);

  // ---- traces -------------------------------------------------------------------------------
  const sameRef = runs.every((r) => JSON.stringify(r.config && r.config.reference) === JSON.stringify(runs[0].config && runs[0].config.reference)
    && (r.config && r.config.dt) === (runs[0].config && runs[0].config.dt));
  const traceNote = h('span.muted.small');
  const posEl = h('div.chart'), errEl = h('div.chart');
  const resetBtn = h('button.btn.btn-sm', { type: 'button', disabled: true, on: { click: () => zoomTo(null) } }, 'Reset zoom');
  root.append(h('section.panel',
    h('h2', 'Traces', traceNote, h('span.spacer', { style: { flex: 1 } }), h('span.muted.small.hide-narrow', 'drag to zoom (re-fetches that window) · double-click to reset'), resetBtn),
    h('div.chart-box', { role: 'figure', 'aria-label': 'Position of each run against t' }, h('div.chart-title', 'Position', h('span.muted', sameRef ? 'x of each run; xd (dashed) is common' : 'x (solid) and xd (dashed) of each run')), posEl),
    h('div.chart-box', { role: 'figure', 'aria-label': 'Tracking error of each run against t' }, h('div.chart-title', 'Tracking error e', h('span.muted', 'e = x − xd')), errEl)));

  const posSeries = [];
  const errSeries = [];
  runs.forEach((r, i) => {
    const c = color.get(String(r.id));
    if (!sameRef || i === 0) posSeries.push({ label: sameRef ? 'xd' : `xd #${r.id}`, stroke: sameRef ? '#3b4654' : c, dash: [6, 3], width: 1, spanGaps: true });
    posSeries.push({ label: `x #${r.id}`, stroke: c, spanGaps: true });
    errSeries.push({ label: `e #${r.id}`, stroke: c, spanGaps: true });
  });
  const zoomTo = async (win) => {
    if (win && !(Number.isFinite(win[0]) && Number.isFinite(win[1]) && win[1] > win[0])) return;
    if (zoomCtl) zoomCtl.abort();
    zoomCtl = new AbortController();
    resetBtn.disabled = !win;
    traceNote.textContent = 'fetching…';
    try {
      const q = { ids: ids.join(','), channels: 'xd,x,e', max_points: maxPoints };
      if (win) { q.from = win[0]; q.to = win[1]; }
      const res = await get(`/api/compare${query(q)}`, { signal: zoomCtl.signal });
      setTraces(res.traces, win);
    } catch (e) {
      if (e.name !== 'AbortError') { traceNote.textContent = ''; toast(`Zoom: ${e.message}`, 'error'); }
    }
  };
  const pos = timeChart(posEl, { height: 260, y: { label: 'µm' }, series: posSeries, syncKey: 'compare', onZoom: (a, b) => zoomTo([Math.min(a, b), Math.max(a, b)]), onReset: () => zoomTo(null) });
  const err = timeChart(errEl, { height: 200, y: { label: 'µm' }, series: errSeries, syncKey: 'compare', onZoom: (a, b) => zoomTo([Math.min(a, b), Math.max(a, b)]), onReset: () => zoomTo(null) });
  charts.push(pos, err);

  // Each entry of "traces" is a trace answer ({channels, decimated, n, columns}); a bare columns
  // object is accepted too.
  const colsOf = (traces, r) => {
    const tr = traces && traces[String(r.id)];
    if (!tr) return { cols: {}, decimated: false };
    return tr.columns ? { cols: tr.columns, decimated: !!tr.decimated } : { cols: tr, decimated: false };
  };

  function setTraces(traces, win) {
    const per = runs.map((r) => colsOf(traces, r));
    const tables = per.map(({ cols: c }) => [c.t || [], c.xd || [], c.x || [], c.e || []]);
    const joined = tables.length ? uPlot.join(tables) : [[]];
    const posData = [joined[0]];
    const errData = [joined[0]];
    runs.forEach((r, i) => {
      if (!sameRef || i === 0) posData.push(joined[1 + i * 3]);
      posData.push(joined[2 + i * 3]);
      errData.push(joined[3 + i * 3]);
    });
    const n = tables.reduce((a, t) => a + t[0].length, 0);
    const decimated = per.some((p) => p.decimated);
    traceNote.textContent = `${decimated ? `min/max decimated, ≤ ${maxPoints} points per run` : 'full resolution'} · ${n.toLocaleString('en-US')} points${win ? ` · t ∈ [${win[0].toFixed(4)}, ${win[1].toFixed(4)}] s` : ''}`;
    traceNote.dataset.decimated = String(decimated);
    pos.setData(posData);
    err.setData(errData);
    root.dataset.traceWindow = win ? `${win[0]},${win[1]}` : 'all';
  }
  setTraces(cmp.traces, null);

  // ---- metrics table (Table 2 layout) -------------------------------------------------------
  const metricsBox = h('section.panel', { id: 'compare-metrics' });
  const barsBox = h('section.panel', { id: 'compare-bars' });
  root.append(h('div.grid2', metricsBox, barsBox));
  renderMetrics(metricsBox, runs, cmp.table, color);
  renderBars(barsBox, runs, color, label);

  // ---- hysteresis and spectrum (full-detail fetches over each run's metrics window) ----------
  const loopEl = h('div.chart'), fftEl = h('div.chart');
  const loopNote = h('span.muted.small'), fftNote = h('span.muted.small');
  root.append(h('div.grid2',
    h('section.panel', h('h2', 'Hysteresis loops', loopNote), h('div.chart-box', { role: 'figure', 'aria-label': 'Hysteresis loops: x against xd' }, loopEl)),
    h('section.panel', h('h2', 'Error spectrum', fftNote), h('div.chart-box', { role: 'figure', 'aria-label': 'Amplitude spectrum of the tracking error' }, fftEl))));
  // Bode overlay of the runs with a frequency response (chirp / multisine); the others are listed.
  const bodeBox = h('section.panel', { id: 'compare-bode' });
  let bodeCharts = [];  // bodeOverlay keeps this array current when the pair changes
  root.append(bodeBox);
  const bodeDone = bodeOverlay(bodeBox, runs, { label, color: (r) => color.get(String(r.id)) })
    .then((cs) => { bodeCharts = cs; }).catch((e) => { bodeBox.append(h('p.muted', `Frequency response: ${e.message}`)); });
  // The loops measured by the runs' probes (S and Nyquist with each run's Ms circle).
  const loopBox = h('section.panel', { id: 'compare-loop' });
  let loopCharts = [];
  root.append(loopBox);
  const loopDone = loopOverlay(loopBox, runs, { label, color: (r) => color.get(String(r.id)) })
    .then((cs) => { loopCharts = cs; }).catch((e) => { loopBox.append(h('p.muted', `Loops: ${e.message}`)); });
  const cfgBox = h('section.panel', { id: 'compare-configs' });
  root.append(cfgBox);
  renderConfigs(cfgBox, runs, color);

  const windows = runs.map((r) => metricsWindow(r));
  const extra = await Promise.all(runs.map((r, i) => Promise.all([
    get(`/api/runs/${r.id}/trace${query({ channels: 'xd,x', from: windows[i][0], to: windows[i][1], max_points: 3000 })}`).catch(() => null),
    get(`/api/runs/${r.id}/trace${query({ channels: 'e', from: Math.max(windows[i][0], windows[i][1] - FFT_N * (r.dt || r.config.dt)), to: windows[i][1] })}`).catch(() => null),
  ])));
  await bodeDone;
  await loopDone;
  if (disposed) return null;

  // Hysteresis: x against xd, plus the slope-1 baseline of the paper's Fig. 6.
  let lo = Infinity, hi = -Infinity;
  const loopSeries = [];
  runs.forEach((r, i) => {
    const tr = extra[i][0];
    if (!tr || !tr.columns || !tr.columns.xd) return;
    const xd = tr.columns.xd, x = tr.columns.x;
    for (const v of xd) { if (v < lo) lo = v; if (v > hi) hi = v; }
    loopSeries.push({ label: label(r), stroke: color.get(String(r.id)), data: [xd, x] });
  });
  if (loopSeries.length) {
    loopSeries.unshift({ label: 'x = xd', stroke: '#9aa5b1', dash: [4, 4], width: 1, data: [[lo, hi], [lo, hi]] });
    charts.push(xyChart(loopEl, { height: 320, xLabel: 'xd (µm)', yLabel: 'x (µm)', series: loopSeries }));
    loopNote.textContent = 'x against xd, metrics window';
  } else {
    loopEl.append(h('p.muted.empty', 'No trace for the loops.'));
  }

  // Spectrum of e (last power-of-two samples of the window, Hann window).
  const specTables = [];
  let nfft = 0;
  runs.forEach((r, i) => {
    const tr = extra[i][1];
    const e = tr && tr.columns && tr.columns.e;
    const dt = r.dt || (r.config && r.config.dt) || 2e-4;
    if (!e || e.length < 16) { specTables.push([[], []]); return; }
    const s = amplitudeSpectrum(e, dt, FFT_N);
    nfft = Math.max(nfft, s.n);
    const d = logPeakBins(s.f, s.a.map((v) => Math.max(v, 1e-9)), 700);
    specTables.push([d.f, d.a]);
  });
  if (nfft) {
    const joined = uPlot.join(specTables);
    charts.push(timeChart(fftEl, {
      height: 320, xLabel: 'f (Hz)', xName: 'f', xFormat: (v) => `${fmt(v, 4)} Hz`, logX: true, logY: true, y: { label: '|E(f)| µm' },
      series: runs.map((r) => ({ label: `#${r.id}`, stroke: color.get(String(r.id)), spanGaps: true })), data: joined,
    }));
    fftNote.textContent = `|E(f)| of the last ${nfft} samples of the window · Hann · peak per log bin`;
  } else {
    fftEl.append(h('p.muted.empty', 'No error trace for the spectrum.'));
  }

  const ms = performance.now() - t0;
  document.getElementById('compare-timing').textContent = `loaded in ${ms.toFixed(0)} ms`;
  root.dataset.loadMs = ms.toFixed(1);
  root.dataset.ready = 'compare';

  return () => {
    disposed = true;
    if (zoomCtl) zoomCtl.abort();
    for (const c of charts) c.destroy();
    for (const c of bodeCharts) c.destroy();
    for (const c of loopCharts) c.destroy();
  };
}

function metricsWindow(r) {
  const c = r.config || {};
  const m = c.metrics || {};
  return [m.from ?? 0, m.to ?? c.duration ?? 5];
}

/**
 * Table 2's layout: a row per metric and scenario, a column per controller. When two compared
 * runs share both controller and scenario, the columns become the runs themselves.
 */
function renderMetrics(box, runs, table, color) {
  const values = {};
  if (table && table.rows) for (const row of table.rows) values[row.metric] = row.values || {};
  const val = (r, m) => {
    const v = values[m] && values[m][String(r.id)];
    return v !== undefined ? v : r.metrics ? r.metrics[m] : null;
  };
  const scenarios = [...new Set(runs.map((r) => r.scenario || ''))].sort((a, b) => idx(SCENARIO_ORDER, a) - idx(SCENARIO_ORDER, b));
  const byCtl = new Set();
  let unique = true;
  for (const r of runs) {
    const k = `${r.controller}|${r.scenario || ''}`;
    if (byCtl.has(k)) unique = false;
    byCtl.add(k);
  }
  const cols = unique
    ? [...new Set(runs.map((r) => r.controller))].sort((a, b) => idx(CONTROLLER_ORDER, a) - idx(CONTROLLER_ORDER, b)).map((c) => ({ key: c, title: controllerLabel(c), runs: runs.filter((r) => r.controller === c) }))
    : runs.map((r) => ({ key: String(r.id), title: `#${r.id} ${controllerLabel(r.controller)}`, runs: [r] }));
  const cellRun = (col, scen) => col.runs.find((r) => (r.scenario || '') === scen);
  const tbody = h('tbody');
  const addGroup = (metrics, withPaper) => {
    for (const m of metrics) {
      let first = true;
      for (const s of scenarios) {
        const cells = cols.map((c) => cellRun(c, s));
        if (cells.every((r) => !r)) continue;
        const nums = cells.map((r) => (r ? val(r, m) : null)).filter((v) => typeof v === 'number' && Number.isFinite(v));
        // "Best" only among runs that can be ranked: same window, samples, plant, reference... (comparable.js)
        const rowRuns = cells.filter(Boolean);
        const best = LOWER_IS_BETTER.has(m) && nums.length > 1 && rankable(rowRuns) && Math.min(...nums) !== Math.max(...nums) ? Math.min(...nums) : null;
        tbody.append(h('tr', { class: first ? 'group-start' : undefined },
          h('th', { scope: 'row' }, first ? `${METRIC_LABELS[m]}${METRIC_UNITS[m] ? ` (${METRIC_UNITS[m]})` : ''}` : ''),
          h('th', { scope: 'row', style: { fontWeight: 400 } }, s ? scenarioLabel(s) : '—'),
          cells.map((r, i) => {
            if (!r) return h('td.num.muted', '');
            const v = val(r, m);
            const pv = withPaper ? paperValue(m, r.scenario, r.controller) : undefined;
            return h('td.num', { class: best !== null && v === best ? 'best' : undefined, dataset: { run: String(r.id), metric: m }, title: `run #${r.id}` },
              m === 'samples' ? fmt(v, 9) : fixedOrFmt(v),
              pv !== undefined && pv !== null ? h('div.paper', `paper ${pv.toFixed(4)}`) : null);
          })));
        first = false;
      }
    }
  };
  addGroup(TABLE2_METRICS, true);
  addGroup(OTHER_METRICS, false);
  const ranked = rankable(runs) || scenarios.every((sc) => rankable(runs.filter((r) => (r.scenario || '') === sc)) || runs.filter((r) => (r.scenario || '') === sc).length < 2);
  box.dataset.rankable = String(ranked);
  box.append(h('h2', 'Metrics ', h('span.muted.small', `Table 2 layout · ${ranked ? 'best in row highlighted' : 'no "best" highlighted: the runs differ in more than the controller (see above)'} · paper's value beneath where it has one`)),
    h('div.table-wrap', h('table.metrics#metrics-table', h('thead', h('tr', h('th', 'Errors'), h('th', ''),
      cols.map((c) => h('th.num', { scope: 'col' }, c.runs.length === 1 ? h('span.swatch', { style: { background: color.get(String(c.runs[0].id)) } }) : null, c.title)))), tbody)));
}

function fixedOrFmt(v) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '—';
  return Math.abs(v) < 1e5 ? fixed(v, 4) : fmt(v, 4);
}

function renderBars(box, runs, color, label) {
  const vals = runs.map((r) => ({ r, v: r.metrics ? r.metrics.e_rms : null }));
  const finite = vals.map((x) => x.v).filter((v) => typeof v === 'number' && v > 0);
  const max = finite.length ? Math.max(...finite) : 1;
  const min = finite.length ? Math.min(...finite) : 1;
  let log = max / min > 30;
  const body = h('div.bars');
  const toggle = h('button.btn.btn-sm', { type: 'button', 'aria-pressed': String(log), on: { click: () => { log = !log; toggle.setAttribute('aria-pressed', String(log)); draw(); } } }, 'log scale');
  const sorted = [...vals].sort((a, b) => idx(CONTROLLER_ORDER, a.r.controller) - idx(CONTROLLER_ORDER, b.r.controller) || idx(SCENARIO_ORDER, a.r.scenario) - idx(SCENARIO_ORDER, b.r.scenario));
  function draw() {
    clear(body);
    const floor = min / 4;
    const frac = (v) => {
      if (!(typeof v === 'number' && v > 0)) return 0;
      return log ? Math.max(0.01, (Math.log(v) - Math.log(floor)) / (Math.log(max) - Math.log(floor))) : v / max;
    };
    let lastCtl = null;
    for (const { r, v } of sorted) {
      if (r.controller !== lastCtl) { body.append(h('div.small', { style: { fontWeight: 600, marginTop: lastCtl ? '8px' : 0 } }, controllerLabel(r.controller))); lastCtl = r.controller; }
      body.append(h('div', { style: { display: 'grid', gridTemplateColumns: 'minmax(90px, 160px) 1fr 80px', gap: '8px', alignItems: 'center', margin: '3px 0' }, dataset: { run: String(r.id) } },
        h('span.small', `#${r.id}${r.scenario ? ` · ${scenarioLabel(r.scenario)}` : ''}`),
        h('div', { style: { background: '#eef1f4', height: '16px', borderRadius: '3px' }, role: 'img', 'aria-label': `${label(r)}: e_rms ${fmt(v, 4)} µm` },
          h('div', { style: { width: `${(frac(v) * 100).toFixed(1)}%`, height: '100%', background: color.get(String(r.id)), borderRadius: '3px' } })),
        h('span.num', fmt(v, 4))));
    }
    body.append(h('p.muted.small', { style: { marginTop: '8px' } }, log ? `log scale from ${fmt(floor, 2)} µm` : 'linear scale from 0'));
  }
  draw();
  box.append(h('h2', 'e_rms per controller ', h('span.muted.small', 'µm, over each run\'s metrics window'), h('span', { style: { flex: 1 } }), toggle), body);
}

function renderConfigs(box, runs, color) {
  const flat = runs.map((r) => flatten(r.config || {}));
  const keys = [];
  const seen = new Set();
  for (const f of flat) for (const k of Object.keys(f)) if (!seen.has(k)) { seen.add(k); keys.push(k); }
  // What a reader looks for first: the labels and the controller type, then the rest in order.
  const first = ['name', 'scenario', 'controller.type', 'duration', 'settle', 'dt', 'seed'];
  keys.sort((a, b) => { const ia = first.indexOf(a), ib = first.indexOf(b); return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib); });
  let diffOnly = true;
  const toggle = h('input', { type: 'checkbox', id: 'diff-only', checked: true, on: { change: () => { diffOnly = toggle.checked; draw(); } } });
  const wrap = h('div.table-wrap', { style: { maxHeight: '420px', overflow: 'auto' } });
  const count = h('span.muted.small');
  function draw() {
    clear(wrap);
    const rows = keys.map((k) => {
      const vs = flat.map((f) => f[k]);
      const differs = vs.some((v) => JSON.stringify(v) !== JSON.stringify(vs[0]));
      return { k, vs, differs };
    });
    const nd = rows.filter((r) => r.differs).length;
    count.textContent = `${nd} of ${rows.length} fields differ`;
    const shown = diffOnly ? rows.filter((r) => r.differs) : rows;
    wrap.append(h('table#config-table', h('thead', h('tr', h('th', 'field'), runs.map((r) => h('th', h('span.swatch', { style: { background: color.get(String(r.id)) } }), `#${r.id} ${controllerLabel(r.controller)}`)))),
      h('tbody', shown.length ? shown.map((row) => h('tr', { class: row.differs ? 'diff' : undefined, dataset: { key: row.k } }, h('td.mono', row.k), row.vs.map((v) => h('td.mono', v === undefined ? '—' : typeof v === 'number' ? fmt(v, 6) : String(v)))))
        : h('tr', h('td.empty', { colspan: String(runs.length + 1) }, 'The configs are identical.')))));
  }
  draw();
  box.append(h('h2', 'Configs ', count, h('span', { style: { flex: 1 } }), h('label.small.row', { for: 'diff-only', style: { fontWeight: 500 } }, toggle, 'differences only')), wrap);
}

/** What differs between the compared runs besides the controller (null when nothing does). */
function comparabilityPanel(runs, color) {
  const diffs = differences(runs);
  const bad = unfinished(runs);
  if (!diffs.length && !bad.length) return null;
  const box = h('section.panel.compare-warn', { id: 'compare-warnings', role: 'status' },
    h('h2', '⚠ Not like for like ', h('span.muted.small', 'these runs differ in more than the controller; read their metrics side by side with care')));
  if (bad.length) {
    box.append(h('p.small', bad.map((r) => `#${r.id} ended ${r.status}${r.metrics && r.metrics.samples !== undefined ? ` with ${r.metrics.samples} samples in its metrics window` : ''}`).join('; '), '.'));
  }
  if (diffs.length) {
    box.append(h('div.table-wrap', h('table#comparability-table', h('thead', h('tr', h('th', 'differs'), runs.map((r) => h('th', h('span.swatch', { style: { background: color.get(String(r.id)) } }), `#${r.id}`)))),
      h('tbody', diffs.map((d) => h('tr', { dataset: { aspect: d.key } }, h('th', { scope: 'row' }, d.label), d.values.map((v) => h('td.mono.small', v.text))))))));
  }
  return box;
}

function idx(order, v) {
  const i = order.indexOf(v);
  return i < 0 ? 99 : i;
}

async function picker(root, ids) {
  root.append(h('div.view-head', h('h1', 'Compare'), h('span.spacer'), h('a.btn', { href: '#/runs' }, 'Open runs table')));
  const box = h('section.panel', h('p.muted', `Select 2 or more finished runs: up to ${MAX_TRACE_RUNS} overlay their traces, more compare their metrics.`));
  root.append(box);
  // Every stored run is reachable: search by name, page through all of them (the server pages).
  const PAGE = 30;
  const st = { q: '', status: 'completed', offset: 0 };
  const chosen = new Set(ids.map(Number).filter(Boolean));
  const go = h('button.btn.btn-primary', { type: 'button', disabled: true, on: { click: () => { location.hash = `#/compare?ids=${[...chosen].join(',')}`; } } }, 'Compare');
  const upd = () => { go.disabled = chosen.size < 2; go.textContent = `Compare ${chosen.size || ''}`.trim(); };
  const tbody = h('tbody');
  const pager = h('div.pager');
  const search = h('input', { type: 'search', id: 'picker-search', placeholder: 'name contains…', 'aria-label': 'Filter runs by name', on: { input: debounce(() => { st.q = search.value; st.offset = 0; load(); }, 250) } });
  const statusSel = h('select', { 'aria-label': 'Status', on: { change: () => { st.status = statusSel.value; st.offset = 0; load(); } } },
    [['completed', 'completed'], ['', 'any finished or not']].map(([v, l]) => h('option', { value: v }, l)));
  box.append(h('div.row', { style: { gap: '12px', marginBottom: '8px' } }, search, statusSel),
    h('div.table-wrap', h('table#picker-table', h('thead', h('tr', h('th', ''), h('th.num', '#'), h('th', 'Name'), h('th', 'Controller'), h('th', 'Scenario'), h('th.num', 'e_rms (µm)'))), tbody)),
    pager, h('div.row-end', go));
  async function load() {
    try {
      const res = await get(`/api/runs${query({ status: st.status, q: st.q, limit: PAGE, offset: st.offset })}`);
      clear(tbody);
      for (const r of res.runs) {
        tbody.append(h('tr', { dataset: { id: String(r.id) } },
          h('td', h('input', { type: 'checkbox', 'aria-label': `Select run ${r.id}`, checked: chosen.has(r.id), on: { change: (ev) => { if (ev.target.checked) chosen.add(r.id); else chosen.delete(r.id); upd(); } } })),
          h('td.num', r.id), h('td', r.name), h('td', controllerLabel(r.controller)), h('td', scenarioLabel(r.scenario)), h('td.num', fmt(r.metrics && r.metrics.e_rms, 4))));
      }
      if (!res.runs.length) tbody.append(h('tr', h('td.empty', { colspan: '6' }, st.q ? 'No run matches.' : 'No completed runs yet.')));
      clear(pager);
      const total = res.total ?? res.runs.length;
      const to = Math.min(total, st.offset + PAGE);
      pager.append(
        h('button.btn.btn-sm', { type: 'button', disabled: st.offset === 0, on: { click: () => { st.offset = Math.max(0, st.offset - PAGE); load(); } } }, '‹ Newer'),
        h('span.small.muted', `${total ? st.offset + 1 : 0}–${to} of ${total}`),
        h('button.btn.btn-sm', { type: 'button', dataset: { page: 'older' }, disabled: to >= total, on: { click: () => { st.offset += PAGE; load(); } } }, 'Older ›'));
      root.dataset.ready = 'compare-picker';
    } catch (e) {
      clear(tbody);
      tbody.append(h('tr', h('td.empty', { colspan: '6' }, `Cannot list runs: ${e.message}`)));
    }
  }
  upd();
  await load();
  return null;
}
