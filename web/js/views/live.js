// Live view of one run over the WebSocket (GET /api/runs/{id}/stream): xd and x, e, u and its
// parts, the adaptive internals, progress, live tuning with markers. All samples are kept in a
// column store; each animation frame re-decimates (min/max, so no spike is lost) only the window
// in view to about two points per pixel column. The time axis is the samples' own t.
import { get, post, patch, schemas, streamUrl, traceUrl, download, query, ApiError } from '../api.js';
import { h, clear, fmt, fmtDate, statusBadge, controllerLabel, scenarioLabel, toast, FINISHED, ACTIVE, BAD } from '../util.js';
import { timeChart } from '../chart.js';
import { ColumnStore, decimate } from '../series.js';
import { METRIC_LABELS, METRIC_UNITS } from '../paper.js';
import { timingPanel } from '../timing.js';
import { diagnosticBadges, statusWithDiagnostics, warningList } from '../diagnostics.js';
import { roundToResolution, coalescer, finalParams } from '../tuning.js';
import { gainSet } from '../provenance.js';
import { runMetaEditor } from '../run-meta.js';
import { frfPanel } from '../bode.js';
import { loopPanel } from '../loop.js';

const COLORS = { xd: '#3b4654', x: '#0072B2', e: '#D55E00', u: '#009E73', u_nn: '#CC79A7', u_smc: '#E69F00', k_s_hat: '#0072B2', c_hat: '#7f3c8d', x_true: '#56B4E9', d: '#8a2be2', sigma: '#D55E00' };
const EXTRA_COLORS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#7f3c8d', '#3b4654', '#b8860b', '#2f4f4f'];
const MAX_SAMPLES = 1_500_000; // per channel kept in the browser (300 s at 5 kHz)

export async function mount(root, route) {
  const id = route.args[0];
  if (!id) return pickRun(root);

  const state = {
    run: null, detail: null, channels: [], dt: null, totalSteps: 0, params: {}, schema: null,
    store: null, lastStep: null, frames: 0, samples: 0, dropped: 0, gaps: [], markers: [], events: [],
    paused: false, zoom: null, windowS: 10, dirty: true, final: null, closed: false,
    frameTimes: [], renderMs: 0, charts: [], extra: new Set(['d']), status: null, progress: 0, tNow: null,
  };

  // ---- layout -------------------------------------------------------------------------------
  const title = h('h1', `Run #${id}`);
  const badges = h('span.row');
  const actions = h('span.row');
  const progressBar = h('div.progress', { role: 'progressbar', 'aria-label': 'Run progress', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0' }, h('div'));
  const progressText = h('span.stat', '—');
  const pauseBtn = h('button.btn.btn-sm', { type: 'button', 'aria-pressed': 'false', title: 'Pause the display (data keep arriving) — key P', on: { click: () => setPaused(!state.paused) } }, 'Pause');
  const windowSel = h('select', { 'aria-label': 'Time window', on: { change: () => { state.windowS = Number(windowSel.value); state.zoom = null; state.force = true; } } },
    [[1, 'last 1 s'], [2, 'last 2 s'], [10, 'last 10 s'], [30, 'last 30 s'], [Infinity, 'whole run']].map(([v, l]) => h('option', { value: String(v), selected: v === 10 }, l)));
  const resetBtn = h('button.btn.btn-sm', { type: 'button', disabled: true, title: 'Back to the live window (or double-click a chart)', on: { click: () => resetZoom() } }, 'Reset zoom');
  const stats = {
    frames: h('b', '0'), rate: h('b', '—'), samples: h('b', '0'), dropped: h('b', '0'), render: h('b', '—'),
  };
  const droppedStat = h('span.stat', { title: 'Frames the server dropped for this browser (slow client); gaps are shaded on the charts' }, 'dropped ', stats.dropped);
  const toolbar = h('div.panel.live-toolbar',
    pauseBtn, windowSel, resetBtn,
    h('span.muted.small.hide-narrow', 'drag on a chart to zoom · double-click to reset'),
    h('span', { style: { flex: 1 } }),
    h('span.stat', 'frames ', stats.frames), h('span.stat', stats.rate, ' frames/s'), h('span.stat', 'samples ', stats.samples),
    droppedStat, h('span.stat.hide-narrow', 'render ', stats.render));
  const chartsBox = h('div', { id: 'live-charts' });
  const frfBox = h('div', { id: 'frf-box' });  // a chirp or multisine run's Bode plot, once stored
  let frf = null;
  const side = h('div');
  const tunePanel = h('section.panel.tune.hidden', { id: 'tune', 'aria-label': 'Live tuning' });
  const metricsPanel = h('section.panel.hidden', { id: 'final-metrics' });
  const eventsPanel = h('section.panel', h('h2', 'Events'), h('div.events', { id: 'events' }, h('p.muted.small', 'No events yet.')));
  const infoPanel = h('section.panel', { id: 'run-info' });
  const statusLine = h('div.small.muted', { 'aria-live': 'polite' });
  const timing = timingPanel();
  const notesBox = h('div', { id: 'run-notes' });  // submission warnings stored with the run
  const metaBox = h('div', { id: 'run-meta-box' });  // tags and note (PATCH /api/runs/{id})
  side.append(tunePanel, timing.panel, metricsPanel, eventsPanel, infoPanel, metaBox);

  root.append(
    h('div.view-head', title, badges, h('span.spacer'), actions),
    h('div.row', { style: { marginBottom: '8px' } }, progressBar, progressText),
    statusLine,
    notesBox,
    toolbar,
    h('div.split', h('div', { style: { minWidth: 0 } }, chartsBox, frfBox), side),
  );

  const onKey = (ev) => {
    if (ev.target.closest('input, select, textarea, button')) return;
    if (ev.key === 'p' || ev.key === 'P') { setPaused(!state.paused); ev.preventDefault(); }
    if (ev.key === 'Escape') resetZoom();
  };
  document.addEventListener('keydown', onKey);

  // ---- data ---------------------------------------------------------------------------------
  let ws = null;
  let reconnectTimer = 0;
  let raf = 0;
  let disposed = false;
  const pending = new Map(); // param -> value waiting for an ack
  const sendLater = coalescer((name, { p, v, row }) => { if (v !== state.params[name] && pending.get(name) !== v) send(p, v, row); }, 350);

  let detailError = null;
  const [detail, sch] = await Promise.all([
    get(`/api/runs/${encodeURIComponent(id)}`).catch((e) => { detailError = e; statusLine.textContent = `Run ${id}: ${e.message}`; return null; }),
    schemas().catch(() => null),
  ]);
  if (disposed) return null;
  if (!detail && detailError && detailError.status === 404) {
    // Not a WebSocket close code: the run does not exist.
    title.textContent = `No run ${id}`;
    statusLine.textContent = `There is no run ${id} on this server (it may have been deleted).`;
    statusLine.append(' ', h('a', { href: '#/runs' }, 'All runs'));
    root.dataset.ready = 'live-missing';
    return null;
  }
  if (!detail && detailError && detailError.status === 0) {
    // The server is down: retry until it answers, then start over.
    statusLine.textContent = `The server does not answer; retrying every 3 s…`;
    const retry = setInterval(() => { get('/api/health').then(() => { clearInterval(retry); if (!disposed) location.reload(); }).catch(() => {}); }, 3000);
    return () => { disposed = true; clearInterval(retry); document.removeEventListener('keydown', onKey); };
  }
  if (detail) {
    state.detail = detail;
    state.run = detail;
    for (const ev of detail.events || []) addEvent(ev, false);
    renderHeader();
    renderInfo();
    if (detail.stage && detail.timing) timing.update(detail.timing);
  }
  if (sch && detail) state.schema = (sch.controllers || []).find((c) => c.type === detail.controller) || null;
  if (sch) state.vocab = sch.experiment;
  if (detail && FINISHED.has(detail.status)) {
    // A finished run opens as stored, at once: one trace request, no stream, no Stop.
    state.windowS = Infinity;
    windowSel.value = 'Infinity';
    await loadStored(detail);
    if (disposed) return null;
  } else {
    connect();
  }
  raf = requestAnimationFrame(loop);

  async function loadStored(d) {
    state.stored = true;
    state.status = d.status;
    state.channels = (d.channels || []).filter((c) => c !== 't');
    state.dt = d.dt;
    state.totalSteps = d.total_steps || 0;
    state.params = { ...finalParams(d).params };
    state.final = { status: d.status, metrics: d.metrics, error: d.error };
    renderHeader();
    renderTune();
    if (d.metrics || d.error) renderMetrics(d.metrics, d.error);
    root.dataset.final = d.status;
    const rows = d.samples || 0;
    // Full resolution while it stays small; beyond, min/max decimation keeps every extreme.
    const full = rows * (state.channels.length + 1) <= 1.5e6;
    statusLine.textContent = 'Loading the stored trace…';
    try {
      const tr = await get(traceUrl(id, full ? {} : { max_points: 20000 }));
      if (disposed) return;
      state.store = new ColumnStore(state.channels, Math.max(1024, (tr.n || 0) + 64));
      state.store.push(tr.columns || {});
      state.samples = tr.n || 0;
      toolbar.querySelectorAll('.stat').forEach((el) => { if (!el.contains(stats.samples) && !el.contains(stats.render)) el.style.display = 'none'; });  // no stream: no frame figures
      buildCharts();
      setProgress(d.total_steps ? Math.min(1, (d.samples || 0) / d.total_steps) : 1);
      statusLine.textContent = tr.decimated ? `Stored trace, min/max decimated to ${tr.n.toLocaleString('en-US')} rows of ${rows.toLocaleString('en-US')} (CSV and .mat hold every sample).` : '';
      chartsBox.dataset.stored = tr.decimated ? 'decimated' : 'full';
    } catch (e) {
      if (disposed) return;
      statusLine.textContent = e.status === 409 ? `No stored trace: ${e.message}` : `Cannot load the stored trace: ${e.message}`;
    }
    state.force = true;
    root.dataset.ready = 'live-stored';
  }

  function connect() {
    state.closed = false;
    try {
      ws = new WebSocket(streamUrl(id));
    } catch (e) {
      statusLine.textContent = `Cannot open the stream: ${e.message}`;
      return;
    }
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      handle(msg);
    };
    ws.onclose = (ev) => {
      state.closed = true;
      if (disposed) return;
      if (!state.final) {
        statusLine.textContent = `Stream closed${ev.code ? ` (code ${ev.code}${ev.reason ? `: ${ev.reason}` : ''})` : ''}; reconnecting when the server answers…`;
        statusLine.append(' ', h('button.btn.btn-sm', { type: 'button', on: { click: () => { statusLine.textContent = 'Reconnecting…'; reloadView(); } } }, 'Reconnect now'));
        // After a server restart the run is stored (interrupted or finished): start over by itself.
        const retry = () => {
          if (disposed) return;
          get(`/api/runs/${encodeURIComponent(id)}`).then(() => { if (!disposed) reloadView(); }).catch(() => { reconnectTimer = setTimeout(retry, 2000); });
        };
        reconnectTimer = setTimeout(retry, 1000);
      }
      renderTune();
    };
    ws.onerror = () => { if (!disposed && !state.final) statusLine.textContent = 'The stream reported an error.'; };
  }

  function reloadView() {
    // A fresh page: a new store and a new stream, which the server starts from the first sample.
    location.reload();
  }

  function handle(msg) {
    switch (msg.type) {
      case 'hello': onHello(msg); break;
      case 'frame': onFrame(msg); break;
      case 'status': onStatus(msg); break;
      case 'event': addEvent(msg.event, true); break;
      case 'ack': onAck(msg); break;
      case 'error': onError(msg); break;
      case 'final': onFinal(msg); break;
      case 'timing': timing.update(msg.timing); break;
      default: break;
    }
  }

  function onHello(msg) {
    state.run = { ...(state.run || {}), ...(msg.run || {}) };
    state.channels = (msg.channels || []).filter((c) => c !== 't');
    state.dt = msg.dt;
    state.totalSteps = msg.total_steps || 0;
    state.params = { ...(msg.params || {}) };
    state.store = new ColumnStore(state.channels, Math.min(MAX_SAMPLES, (state.totalSteps || 100000) + 64));
    state.lastStep = null;
    state.status = state.run.status;
    if (!state.schema && msg.run) schemas().then((s) => { state.vocab = s.experiment; state.schema = s.controllers.find((c) => c.type === state.run.controller) || null; renderTune(); buildCharts(); }).catch(() => {});
    renderHeader();
    buildCharts();
    renderTune();
    statusLine.textContent = '';
  }

  function onFrame(msg) {
    const store = state.store;
    if (!store || !msg.columns || !msg.columns.t) return;
    const t = msg.columns.t;
    if (state.lastStep !== null && msg.from_step > state.lastStep && store.n > 0 && t.length) {
      const t0 = store.tLast, t1 = t[0];
      state.gaps.push({ t0, t1, steps: msg.from_step - state.lastStep });
      store.pushGap((t0 + t1) / 2);
    }
    store.push(msg.columns);
    state.lastStep = (msg.from_step ?? 0) + (msg.n ?? t.length);
    state.frames += 1;
    state.samples += t.length;
    if (typeof msg.dropped === 'number') state.dropped = msg.dropped;
    const now = performance.now();
    state.frameTimes.push(now);
    while (state.frameTimes.length && now - state.frameTimes[0] > 2000) state.frameTimes.shift();
    if (state.totalSteps) setProgress(Math.min(1, state.lastStep / state.totalSteps));
    state.tNow = store.tLast;
    state.dirty = true;
  }

  function onStatus(msg) {
    if (msg.status) state.status = msg.status;
    // Status and final messages carry the counts too: a viewer whose frames were all dropped
    // (server memory budget) still learns what it lost.
    if (typeof msg.dropped === 'number') state.dropped = Math.max(state.dropped, msg.dropped);
    if (typeof msg.progress === 'number') setProgress(msg.progress);
    if (typeof msg.t === 'number') state.tNow = msg.t;
    if (state.run) state.run.status = state.status;
    renderHeader();
    renderTune();
  }

  function onAck(msg) {
    for (const [name, value] of Object.entries(msg.applied || {})) {
      state.params[name] = value;
      pending.delete(name);
      addEvent({ t: msg.t, kind: 'param', payload: { name, value } }, true);
      setTuneError(name, '');
      const row = tunePanel.querySelector(`[data-param="${name}"]`);
      if (row) row.querySelector('.cur').textContent = fmt(value, 6);
    }
    renderTuneValues();
  }

  function onError(msg) {
    // The field is the parameter's name ("kp"), possibly as a path ("controller.params.kp").
    const name = msg.field ? String(msg.field).split('.').pop() : null;
    if (name && setTuneError(name, msg.error)) { pending.delete(name); return; }
    toast(msg.error || 'error from the stream', 'error');
  }

  function onFinal(msg) {
    state.final = msg;
    if (typeof msg.dropped === 'number') state.dropped = Math.max(state.dropped, msg.dropped);
    state.status = msg.status;
    if (state.run) { state.run.status = msg.status; state.run.metrics = msg.metrics; state.run.error = msg.error; }
    if (msg.status === 'completed') setProgress(1);
    renderHeader();
    renderTune();
    renderMetrics(msg.metrics, msg.error);
    if (state.run && state.run.stage && msg.timing) timing.update(msg.timing);
    state.force = true;
    root.dataset.final = msg.status;
    get(`/api/runs/${encodeURIComponent(id)}`).then((d) => {
      state.detail = d;
      for (const ev of d.events || []) addEvent(ev, false);
      renderInfo();
      showFrf();
    }).catch(() => {});
  }

  // ---- events and markers -------------------------------------------------------------------
  function addEvent(ev, live) {
    if (!ev) return;
    const p = ev.payload || {};
    const tKey = Number.isFinite(ev.t) ? ev.t.toFixed(6) : '';
    const key = ev.kind === 'param' ? `param|${p.name}|${p.value}|${tKey}` : `${ev.kind}|${tKey}|${JSON.stringify(p)}`;
    const seen = state.events.findIndex((e) => e.key === key);
    if (seen >= 0) {
      // The server's event may say more than our ack did (the old value): keep the richer one.
      if (p.old !== undefined && (state.events[seen].payload || {}).old === undefined) { state.events[seen] = { ...ev, key }; renderEvents(); }
      return;
    }
    state.events.push({ ...ev, key });
    if (ev.kind === 'param' && Number.isFinite(ev.t)) {
      state.markers.push({ t: ev.t, label: `${p.name} = ${fmt(p.value, 4)}`, color: '#8a2be2' });
    } else if (ev.kind === 'stop' && Number.isFinite(ev.t)) {
      state.markers.push({ t: ev.t, label: 'stop', color: '#c62828' });
    }
    state.markers.sort((a, b) => a.t - b.t);
    chartsBox.dataset.markers = String(state.markers.length);
    renderEvents();
    state.dirty = true;
    if (live) for (const c of state.charts) c.u.redraw(false);
  }

  function renderEvents() {
    renderNotes();
    const box = eventsPanel.querySelector('#events');
    clear(box);
    if (!state.events.length) { box.append(h('p.muted.small', 'No events yet.')); return; }
    box.append(h('table', h('thead', h('tr', h('th.num', 't (s)'), h('th', 'kind'), h('th', 'what'))),
      h('tbody', state.events.map((e) => h('tr', { dataset: { kind: e.kind } },
        h('td.num', Number.isFinite(e.t) ? e.t.toFixed(4) : '—'), h('td', e.kind), h('td.mono', describePayload(e)))))));
  }

  // ---- charts -------------------------------------------------------------------------------
  function buildCharts() {
    for (const c of state.charts) c.u.destroy();
    state.charts = [];
    clear(chartsBox);
    const groups = chartGroups(state.channels, state.vocab, state.schema);
    state.rightPad = groups.some((g) => g.y2);
    const shown = new Set(groups.flatMap((g) => g.series));
    const rest = state.channels.filter((c) => !shown.has(c));
    for (const g of groups) addChart(g);
    if (rest.length) {
      const pick = h('div.channels-pick', { role: 'group', 'aria-label': 'More channels' },
        rest.map((c) => h('label', h('input', { type: 'checkbox', checked: state.extra.has(c), on: { change: (ev) => { if (ev.target.checked) state.extra.add(c); else state.extra.delete(c); rebuildExtra(); } } }), ` ${c}`)));
      const holder = h('div');
      chartsBox.append(h('div.chart-box', h('div.chart-title', 'More channels', h('span.muted', 'pick any recorded signal')), pick, holder));
      const rebuildExtra = () => {
        const i = state.charts.findIndex((c) => c.key === 'extra');
        if (i >= 0) { state.charts[i].u.destroy(); state.charts.splice(i, 1); }
        clear(holder);
        const series = rest.filter((c) => state.extra.has(c));
        if (series.length) addChart({ key: 'extra', title: null, y: { label: '' }, series, height: 150 }, holder);
        state.force = true;
      };
      rebuildExtra();
    }
    chartsBox.dataset.markers = String(state.markers.length);
  }

  function addChart(g, into) {
    let el = into;
    let box = null;
    if (!into) {
      box = h('div.chart-box', { dataset: { chart: g.key }, role: 'figure', 'aria-label': `${g.title}: ${g.series.join(', ')} against t` },
        h('div.chart-title', g.title, g.sub ? h('span.muted', g.sub) : null));
      el = h('div.chart');
      box.append(el);
      chartsBox.append(box);
    } else {
      el = h('div.chart', { dataset: { chart: g.key } });
      into.append(el);
    }
    const u = timeChart(el, {
      height: g.height,
      rightPad: state.rightPad,
      y: g.y,
      y2: g.y2,
      syncKey: `live-${id}`,
      labelMarkers: g.labelMarkers,
      series: g.series.map((c, i) => ({
        label: c, stroke: COLORS[c] || EXTRA_COLORS[i % EXTRA_COLORS.length], width: c === 'xd' ? 1 : 1.25,
        dash: c === 'xd' ? [6, 3] : undefined, scale: g.scaleOf ? g.scaleOf[c] : undefined,
      })),
      markers: () => state.markers,
      gaps: () => state.gaps,
      onZoom: (t0, t1) => { state.zoom = [Math.min(t0, t1), Math.max(t0, t1)]; setPaused(true); resetBtn.disabled = false; state.force = true; },
      onReset: () => resetZoom(),
    });
    state.charts.push({ key: g.key, u, series: g.series, el: box || el });
  }

  function setPaused(p) {
    state.paused = p;
    pauseBtn.setAttribute('aria-pressed', String(p));
    pauseBtn.textContent = p ? 'Resume' : 'Pause';
    if (!p) { state.zoom = null; resetBtn.disabled = true; }
    state.force = true;
  }

  function resetZoom() {
    state.zoom = null;
    resetBtn.disabled = true;
    setPaused(false);
  }

  const perf = { render: [], gaps: [], lastRaf: 0 }; // for the e2e figures: render ms, rAF intervals
  function loop(ts) {
    if (disposed) return;
    raf = requestAnimationFrame(loop);
    if (perf.lastRaf && ts) { perf.gaps.push(ts - perf.lastRaf); if (perf.gaps.length > 600) perf.gaps.shift(); }
    perf.lastRaf = ts;
    updateStats();
    const store = state.store;
    const need = state.force || (state.dirty && !state.paused);
    if (!need || !store || !state.charts.length || store.n === 0) return;
    state.force = false;
    state.dirty = false;
    const t0 = performance.now();
    let a, b;
    if (state.zoom) [a, b] = state.zoom;
    else if (state.paused && state.view) [a, b] = state.view;
    else { b = store.tLast; a = Number.isFinite(state.windowS) ? b - state.windowS : store.tFirst; }
    state.view = [a, b];
    const lo = Math.max(a, store.tFirst);
    const hi = b > lo ? b : lo + (state.dt || 1e-3);
    const i0 = Math.max(0, store.lowerBound(a) - 1);
    const i1 = Math.min(store.n, store.lowerBound(b) + 1);
    for (const c of state.charts) {
      const buckets = Math.max(100, Math.round(c.u.bbox.width / devicePixelRatio) || 800);
      const data = decimate(store.t, c.series.map((s) => store.cols[s]), i0, i1, buckets);
      c.u.batch(() => {
        c.u.setData(data, false);
        c.u.setScale('x', { min: lo, max: hi });
      });
    }
    const took = performance.now() - t0;
    state.renderMs = 0.8 * state.renderMs + 0.2 * took;
    perf.render.push(took);
    if (perf.render.length > 300) perf.render.shift();
    chartsBox.dataset.points = String(store.n);
  }

  let lastStats = 0;
  function updateStats() {
    const now = performance.now();
    if (now - lastStats < 250) return;
    lastStats = now;
    stats.frames.textContent = String(state.frames);
    const ft = state.frameTimes;
    stats.rate.textContent = ft.length > 1 ? (((ft.length - 1) * 1000) / (ft[ft.length - 1] - ft[0])).toFixed(0) : '—';
    stats.samples.textContent = state.samples.toLocaleString('en-US');
    stats.dropped.textContent = state.gaps.length ? `${state.dropped} (${state.gaps.length} gap${state.gaps.length > 1 ? 's' : ''})` : String(state.dropped);
    droppedStat.classList.toggle('warn', state.dropped > 0 || state.gaps.length > 0);
    stats.render.textContent = `${state.renderMs.toFixed(1)} ms`;
    const q = (a, p) => { if (!a.length) return 0; const b = [...a].sort((x, y) => x - y); return b[Math.min(b.length - 1, Math.floor(p * b.length))]; };
    Object.assign(chartsBox.dataset, {
      renderP50: q(perf.render, 0.5).toFixed(2), renderP95: q(perf.render, 0.95).toFixed(2),
      rafP95: q(perf.gaps, 0.95).toFixed(1), fps: stats.rate.textContent, dropped: String(state.dropped), gaps: String(state.gaps.length),
    });
  }

  function setProgress(p) {
    state.progress = p;
    const pct = Math.round(p * 1000) / 10;
    progressBar.firstChild.style.width = `${pct}%`;
    progressBar.setAttribute('aria-valuenow', String(pct));
    progressBar.classList.toggle('done', p >= 1 && state.status === 'completed');
    progressBar.classList.toggle('bad', BAD.has(state.status));
    const cfg = state.detail && state.detail.config;
    const tStr = Number.isFinite(state.tNow) && cfg ? `t = ${state.tNow.toFixed(2)} / ${Number(cfg.duration).toFixed(2)} s · ` : '';
    progressText.textContent = `${tStr}${pct.toFixed(1)} %`;
  }

  // ---- header, info, metrics ----------------------------------------------------------------
  function renderHeader() {
    const r = state.run;
    if (!r) return;
    title.textContent = `Run #${r.id ?? id}${r.name ? ` · ${r.name}` : ''}`;
    clear(badges);
    const shown = { ...r, status: state.status || r.status, metrics: (state.final && state.final.metrics) || r.metrics };
    badges.append(...[statusWithDiagnostics(statusBadge(shown.status), shown), ...diagnosticBadges(shown, { withFigure: true }), h('span.tag', controllerLabel(r.controller)),
      r.scenario ? h('span.tag', scenarioLabel(r.scenario)) : null, r.pace ? h('span.tag', r.pace) : null].filter(Boolean));
    renderNotes();
    root.dataset.status = state.status || r.status || '';
    clear(actions);
    const active = ACTIVE.has(state.status || r.status);
    if (active) {
      actions.append(h('button.btn.btn-danger', { type: 'button', on: { click: async () => {
        try { await post(`/api/runs/${encodeURIComponent(id)}/stop`); toast('Stop requested'); } catch (e) { toast(e.message, 'error'); }
      } } }, 'Stop'));
    }
    const fin = finalParams({ ...(state.detail || {}), events: state.events });
    actions.append(...[  // (Element.append prints a null child as "null": filtered below)
      h('a.btn', { href: `#/new?from=${encodeURIComponent(id)}`, title: 'The config as the run started' }, 'Edit & rerun'),
      fin.changed ? h('a.btn', { id: 'rerun-final', href: `#/new?from=${encodeURIComponent(id)}&gains=final`, title: 'The config with the gains as they were when the run ended (live-tuned)' }, 'Rerun with the final gains') : null,
      state.detail ? h('button.btn', { type: 'button', id: 'save-preset', title: 'Save the gains this run ended with as a named preset', on: { click: () => savePreset(fin.params) } }, 'Save gains…') : null,
      h('button.btn', { type: 'button', disabled: active, on: { click: () => download(traceUrl(id, { format: 'csv' }), `pealab-run-${id}.csv`).catch((e) => toast(e.message, 'error')) } }, 'CSV'),
      h('button.btn', { type: 'button', disabled: active, on: { click: () => download(traceUrl(id, { format: 'mat' }), `pealab-run-${id}.mat`).catch((e) => toast(e.message, 'error')) } }, '.mat'),
    ].filter(Boolean));
    if (r.error) statusLine.textContent = r.error;
  }

  async function savePreset(params) {
    const r = state.run || {};
    const name = prompt(`Name for these ${controllerLabel(r.controller)} gains (letters, digits, space, _ . + -):`, `${r.controller || 'gains'} from run ${id}`.replace(/[^\w .+-]/g, ' '));
    if (!name) return;
    try {
      await post('/api/gain-presets', { name: name.trim(), controller: r.controller, params });
      toast(`Preset "${name.trim()}" saved; it is offered in New experiment`, 'ok');
    } catch (e) { toast(`Cannot save the preset: ${e.message}`, 'error'); }
  }

  // Warnings stored at submission (kind "warning", no run time): a dropped scenario tag, a
  // reference above Nyquist or beyond the stroke.
  function renderNotes() {
    clear(notesBox);
    const notes = state.events.filter((e) => e.kind === 'warning' && !Number.isFinite(e.t) && e.payload && e.payload.code).map((e) => e.payload);
    const list = warningList(notes, { id: 'run-warnings' });
    if (list) notesBox.append(list);
  }

  function renderInfo() {
    const d = state.detail;
    clear(infoPanel);
    if (!d) return;
    const c = d.config || {};
    const ref = c.reference || {};
    const refText = ref.type === 'multisine'
      ? `multisine ${(ref.tones || []).map((t) => `${t.amplitude} µm @ ${t.frequency} Hz`).join(' + ')} about ${ref.offset} µm`
      : ref.type === 'sine' || ref.type === 'triangle' ? `${ref.type} ${ref.amplitude} µm @ ${ref.frequency} Hz about ${ref.offset} µm` : ref.type;
    // (Element.append would print a null child as the text "null": skip the absent ones.)
    if (!metaBox.firstChild) metaBox.append(runMetaEditor(d, (u) => { d.tags = u.tags; d.note = u.note; }));
    infoPanel.append(...[h('h2', 'Run'), h('dl.kv',
      h('dt', 'gains'), h('dd', { id: 'run-gains' }, gainSet(d)),
      h('dt', 'reference'), h('dd', refText || '—'),
      h('dt', 'duration'), h('dd', `${c.duration} s (+${c.settle} s settle), dt ${c.dt} s`),
      h('dt', 'disturbances'), h('dd', (c.disturbances || []).length ? c.disturbances.map((x) => `${x.amplitude} µm step @ ${x.time} s`).join(', ') : 'none'),
      h('dt', 'metrics window'), h('dd', c.metrics ? `[${c.metrics.from}, ${c.metrics.to}) s` : '—'),
      h('dt', 'created'), h('dd', fmtDate(d.created_at)),
      h('dt', 'finished'), h('dd', fmtDate(d.finished_at)),
      h('dt', 'version'), h('dd', d.version || '—')),
      d.finals && typeof d.finals === 'object' && Object.keys(d.finals).length
        ? h('details', { style: { marginTop: '8px' }, open: true }, h('summary.small', 'Final values'),
          h('dl.kv', Object.entries(d.finals).map(([k, v]) => [h('dt', k), h('dd', typeof v === 'number' ? fmt(v, 6) : JSON.stringify(v))])))
        : null,
      h('details', { style: { marginTop: '8px' } }, h('summary.small', 'Controller parameters'),
        h('dl.kv', Object.entries((c.controller && c.controller.params) || {}).map(([k, v]) => [h('dt', k), h('dd', fmt(v, 6))])))].filter(Boolean));
    if (d.metrics && !state.final) renderMetrics(d.metrics, d.error);
  }

  function renderMetrics(m, error) {
    clear(metricsPanel);
    metricsPanel.classList.remove('hidden');
    metricsPanel.append(h('h2', 'Metrics ', h('span.muted.small', 'over the metrics window')));
    if (error) metricsPanel.append(h('p.small', { style: { color: 'var(--bad)' } }, error));
    if (!m) { metricsPanel.append(h('p.muted.small', 'No metrics.')); return; }
    metricsPanel.append(h('div.metric-cards', ['e_rl', 'e_rms', 'e_max', 'u_rms', 'du_max', 'stroke'].filter((k) => k in m).map((k) =>
      h('div.metric-card', { dataset: { metric: k } }, h('div.k', `${METRIC_LABELS[k]} (${METRIC_UNITS[k]})`), h('div.v', fmt(m[k], 4))))));
    const dg = m.diagnostics;
    if (dg && typeof dg === 'object') {
      const pc = (f) => `${(100 * (f || 0)).toPrecision(2)} %`;
      metricsPanel.append(h('p.small', { id: 'run-diagnostics', dataset: { warnings: (dg.warnings || []).join(',') } },
        `Diagnostics: u at a DAC rail ${pc(dg.dac_rail_fraction)} of samples · |du| > ${fmt(dg.chatter_threshold, 3)} V in ${pc(dg.chatter_fraction)} of steps (du_max ${fmt(dg.du_max, 3)} V) · x at an ADC end ${pc(dg.adc_range_fraction)}`));
    }
    metricsPanel.append(h('div.row', { style: { marginTop: '8px' } }, h('a.btn.btn-sm', { href: '#/runs' }, 'All runs'),
      h('a.btn.btn-sm', { href: `#/compare?ids=${encodeURIComponent(id)}` }, 'Compare…')));
    loopPanel(metricsPanel, id, state.detail);
    showFrf();
  }

  // The Bode plot of a stored chirp or multisine run, in the main column beside nothing else.
  function showFrf() {
    const d = state.detail;
    if (frf || !d || !FINISHED.has(state.status || d.status) || !(d.samples > 0)) return;
    frf = frfPanel(d);
    if (frf) frfBox.append(frf.panel);
  }

  // ---- tuning -------------------------------------------------------------------------------
  function tunable() {
    const r = state.run;
    return r && r.pace === 'realtime' && !state.stored && ACTIVE.has(state.status || r.status) && !state.final && !state.closed;
  }

  function renderTune() {
    const r = state.run;
    if (!r || r.pace !== 'realtime' || !state.schema) { tunePanel.classList.add('hidden'); return; }
    tunePanel.classList.remove('hidden');
    const live = tunable();
    if (tunePanel.dataset.built === '1') {
      tunePanel.querySelectorAll('input').forEach((i) => { i.disabled = !live; });
      tunePanel.querySelector('.tune-note').textContent = live ? 'Changes apply at once and are logged with the run time.' : 'The run is not running: gains are shown as they ended.';
      return;
    }
    tunePanel.dataset.built = '1';
    clear(tunePanel);
    tunePanel.append(h('h2', 'Tune gains'), h('p.muted.small.tune-note', live ? 'Changes apply at once and are logged with the run time.' : 'The run is not running: gains are shown as they ended.'));
    for (const p of state.schema.params || []) {
      const cur = state.params[p.name] ?? (state.detail && state.detail.config.controller.params[p.name]) ?? p.default;
      const unit = p.unit && p.unit !== '-' ? p.unit : '';
      const slider = h('input', { type: 'range', min: '0', max: '1000', step: '1', 'aria-label': `${p.name} slider`, disabled: !live });
      const input = h('input.num-input', { type: 'text', inputmode: 'decimal', value: String(cur), 'aria-label': `${p.name}${unit ? ` (${unit})` : ''}`, dataset: { param: p.name }, disabled: !live });
      const err = h('div.error', { role: 'alert' });
      const row = h('div.param', { dataset: { param: p.name }, title: p.help || '' },
        h('div.param-head', h('label', p.name, unit ? h('span.unit.mono', ` ${unit}`) : null), h('span.mono', 'now ', h('span.cur', fmt(cur, 6)))),
        h('div.param-ctl', slider, input), err);
      const map = sliderMap(p, cur);
      slider.value = String(map.toPos(cur));
      row._map = map;
      // Rounded to what one slider position resolves (not kp 2.5520305406050316), and a burst of
      // changes (drag, held arrow key) sent once, 350 ms after the last.
      const sliderValue = () => {
        const pos = Number(slider.value);
        const v = row._map.toVal(pos);
        const step = Math.abs(row._map.toVal(Math.min(1000, pos + 1)) - row._map.toVal(Math.max(0, pos - 1))) / 2;
        return Math.min(p.max, Math.max(p.min, roundToResolution(v, step)));
      };
      slider.addEventListener('input', () => { const v = sliderValue(); input.value = String(v); sendLater(p.name, { p, v, row }); });
      slider.addEventListener('change', () => { const v = sliderValue(); input.value = String(v); sendLater(p.name, { p, v, row }); });
      input.addEventListener('keydown', (ev) => { if (ev.key === 'Enter') { ev.preventDefault(); sendText(p, input, row); } });
      input.addEventListener('change', () => sendText(p, input, row));
      tunePanel.append(row);
    }
  }

  function renderTuneValues() {
    for (const row of tunePanel.querySelectorAll('.param')) {
      const name = row.dataset.param;
      const p = (state.schema.params || []).find((x) => x.name === name);
      const v = state.params[name];
      if (!p || v === undefined) continue;
      row._map = sliderMap(p, v);
      row.querySelector('input[type=range]').value = String(row._map.toPos(v));
      const input = row.querySelector('input.num-input');
      if (document.activeElement !== input) input.value = String(v);
    }
  }

  function sendText(p, input, row) {
    const s = input.value.trim();
    const v = Number(s);
    if (s === '' || !Number.isFinite(v)) { setTuneError(p.name, 'not a number'); return; }
    if (v === state.params[p.name] || pending.get(p.name) === v) return;
    send(p, v, row);
  }

  async function send(p, v, row) {
    if (!tunable()) return;
    if (!(v >= p.min && v <= p.max)) { setTuneError(p.name, `out of range [${p.min}, ${p.max}]`); return; }
    setTuneError(p.name, '');
    pending.set(p.name, v);
    if (ws && ws.readyState === WebSocket.OPEN) {
      ws.send(JSON.stringify({ set: { [p.name]: v } }));
    } else {
      try {
        const res = await patch(`/api/runs/${encodeURIComponent(id)}/params`, { [p.name]: v });
        onAck({ applied: res.applied, t: res.t });
      } catch (e) {
        pending.delete(p.name);
        setTuneError(p.name, e instanceof ApiError ? e.message : String(e));
        return;
      }
    }
    if (row) row.querySelector('input.num-input').value = String(v);
  }

  function setTuneError(name, message) {
    const row = tunePanel.querySelector(`.param[data-param="${name}"]`);
    if (!row) return false;
    row.querySelector('.error').textContent = message;
    row.querySelector('input.num-input').setAttribute('aria-invalid', message ? 'true' : 'false');
    return true;
  }

  return () => {
    disposed = true;
    clearTimeout(reconnectTimer);
    sendLater.cancel();
    cancelAnimationFrame(raf);
    document.removeEventListener('keydown', onKey);
    if (ws) { ws.onclose = null; ws.onmessage = null; ws.onerror = null; try { ws.close(); } catch { /* closed */ } }
    for (const c of state.charts) c.u.destroy();
    if (frf) frf.destroy();
    timing.destroy();
  };
}

/** Slider position 0..1000 <-> value: log around the current value for positive parameters. */
function sliderMap(p, v) {
  const lo0 = Number.isFinite(p.min) ? p.min : -1e9, hi0 = Number.isFinite(p.max) ? p.max : 1e9;
  if (v > 0 && lo0 >= 0) {
    const lo = Math.max(lo0 > 0 ? lo0 : v / 1e3, v / 10), hi = Math.min(hi0, v * 10);
    if (hi > lo) {
      const r = Math.log(hi / lo);
      return { toVal: (pos) => lo * Math.exp((r * pos) / 1000), toPos: (x) => Math.round((1000 * Math.log(Math.max(lo, Math.min(hi, x)) / lo)) / r) };
    }
  }
  const span = Math.max(Math.abs(v), 1);
  const lo = Math.max(lo0, v - span), hi = Math.min(hi0, v + span);
  const w = hi - lo || 1;
  return { toVal: (pos) => lo + (w * pos) / 1000, toPos: (x) => Math.round((1000 * (Math.max(lo, Math.min(hi, x)) - lo)) / w) };
}

function describePayload(e) {
  const p = e.payload || {};
  if (e.kind === 'param') return `${p.name} ${p.old !== undefined ? `${fmt(p.old, 5)} → ` : '= '}${fmt(p.value, 5)}`;
  if (typeof p === 'string') return p;
  if (e.kind === 'status' && p.status) return `→ ${p.status}${p.reason ? ` (${p.reason})` : ''}${p.error ? ` (${p.error})` : ''}`;
  if (p.message) return p.message;
  if (p.reason) return p.reason;
  const s = JSON.stringify(p);
  return s === '{}' ? '' : s;
}

async function pickRun(root) {
  root.append(h('div.view-head', h('h1', 'Live'), h('span.spacer'), h('a.btn.btn-primary', { href: '#/new' }, 'New experiment')));
  const box = h('section.panel', h('p.muted', 'Loading…'));
  root.append(box);
  try {
    const [active, recent] = await Promise.all([
      get('/api/runs?status=running&limit=20'), get('/api/runs?limit=10'),
    ]);
    clear(box);
    const list = (runs) => h('ul', runs.map((r) => h('li', h('a', { href: `#/live/${r.id}` }, `#${r.id} ${r.name}`), ' ', statusBadge(r.status), ' ', h('span.muted.small', `${controllerLabel(r.controller)} · ${fmtDate(r.created_at)}`))));
    box.append(h('h2', 'Running now'), active.runs.length ? list(active.runs) : h('p.muted', 'Nothing is running. Start a run from New experiment, or open a stored one below.'));
    box.append(h('h2', { style: { marginTop: '12px' } }, 'Recent runs'), recent.runs.length ? list(recent.runs) : h('p.muted', 'No runs yet.'));
    if (active.runs.length === 1) location.replace(`#/live/${active.runs[0].id}`);
  } catch (e) {
    clear(box);
    box.append(h('p', `Cannot list runs: ${e.message}`));
  }
  return null;
}

const HEIGHTS = { pos: 220, u: 170 };
/**
 * The live charts, from what the server serves: its chart groups (GET /api/schema), the unit and
 * group of every fixed channel and of the run's controller signals (GET /api/controllers). A
 * signal with axis "right" goes on the second y axis when its chart has left-axis signals too.
 */
export function chartGroups(channels, vocab, controller) {
  const specs = new Map([...((vocab && vocab.channels) || []), ...((controller && controller.signals) || [])].map((s) => [s.name, s]));
  const groups = [];
  for (const g of (vocab && vocab.chart_groups) || []) {
    const members = channels.filter((c) => specs.has(c) && specs.get(c).group === g.key);
    if (!members.length) continue;
    const right = members.filter((c) => specs.get(c).axis === 'right');
    const left = members.filter((c) => specs.get(c).axis !== 'right');
    const twoAxes = right.length > 0 && left.length > 0;
    const unitOf = (c) => (specs.get(c).unit && specs.get(c).unit !== '-' ? specs.get(c).unit.replace('um', 'µm') : '');
    const name = (list) => list.map((c) => `${c}${unitOf(c) ? ` (${unitOf(c)})` : ''}`).join(', ');
    groups.push({
      key: g.key, title: g.title,
      sub: members.length > 1 ? (twoAxes ? `${name(left)} left, ${name(right)} right` : g.subtitle) : (specs.get(members[0]).help || members[0]),
      y: { label: g.unit || unitOf(left[0] || right[0]), scale: twoAxes ? 'l' : undefined },
      y2: twoAxes ? { label: unitOf(right[0]) || right[0], scale: 'r' } : null,
      series: [...left, ...right],
      scaleOf: twoAxes ? Object.fromEntries(members.map((c) => [c, right.includes(c) ? 'r' : 'l'])) : undefined,
      height: HEIGHTS[g.key] || 160, labelMarkers: g.key === 'pos',
    });
  }
  return groups;
}
