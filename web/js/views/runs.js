// Runs: the stored runs, sorted and filtered by the server (GET /api/runs), with open, rerun,
// CSV download, stop and delete, and a selection of runs to compare (2-6 with traces, more by
// their metrics). Filters by tag and by conditions on metrics and params (the server's `tag` and
// `where`); each run shows its gain set and tags.
import { get, post, del, traceUrl, download } from '../api.js';
import { gainSet } from '../provenance.js';
import { diagnosticBadges, statusWithDiagnostics } from '../diagnostics.js';
import { h, clear, fmt, fmtDate, statusBadge, controllerLabel, scenarioLabel, toast, debounce, ACTIVE, CONTROLLER_ORDER, SCENARIO_ORDER, STATUSES } from '../util.js';

const PAGE = 50;
const COLUMNS = [
  { key: 'select', label: '', sortable: false },
  { key: 'id', label: '#', sort: 'created_at', num: true },
  { key: 'name', label: 'Name', sort: 'name' },
  { key: 'controller', label: 'Controller' },
  { key: 'gains', label: 'Gains' },
  { key: 'scenario', label: 'Scenario' },
  { key: 'status', label: 'Status' },
  { key: 'e_rl', label: 'e_RL (%)', sort: 'e_rl', num: true },
  { key: 'e_rms', label: 'e_rms (µm)', sort: 'e_rms', num: true },
  { key: 'e_max', label: 'e_max (µm)', sort: 'e_max', num: true },
  { key: 'created_at', label: 'Date', sort: 'created_at' },
  { key: 'actions', label: '', sortable: false },
];

// The table state survives navigation within the page.
const saved = { sort: '-created_at', controller: '', status: '', scenario: '', suite: '', q: '', tag: '', where: '', offset: 0, selected: new Set() };
const MAX_COMPARE = 100;  // metrics-only compare (GET /api/compare?traces=false); traces: 6

export async function mount(root) {
  const st = saved;
  let timer = null;
  let disposed = false;
  let lastRuns = [];
  let refreshSuites = () => {};

  const compareBtn = h('button.btn.btn-primary', { type: 'button', id: 'compare-selected', on: { click: () => { location.hash = `#/compare?ids=${[...st.selected].join(',')}`; } } }, 'Compare');
  const clearSel = h('button.btn', { type: 'button', on: { click: () => { st.selected.clear(); renderRows(lastRuns); updateSel(); } } }, 'Clear selection');
  const selInfo = h('span.muted.small', { 'aria-live': 'polite' });
  root.append(h('div.view-head', h('h1', 'Runs'), h('span.spacer'), selInfo, clearSel, compareBtn, h('a.btn', { href: '#/new' }, 'New experiment')));

  const sel = (key, label, options) => h('label.field', { style: { width: '170px' } }, h('span.small', label),
    h('select', { 'aria-label': label, on: { change: (ev) => { st[key] = ev.target.value; st.offset = 0; load(); } } },
      h('option', { value: '' }, 'all'), options.map(([v, l]) => h('option', { value: v, selected: st[key] === v }, l))));
  const search = h('input', { type: 'search', placeholder: 'name contains…', value: st.q, 'aria-label': 'Filter by name', on: { input: debounce((ev) => { st.q = ev.target.value; st.offset = 0; load(); }, 250) } });
  const tagInput = h('input', { type: 'search', id: 'tag-filter', placeholder: 'tag', value: st.tag, 'aria-label': 'Filter by tag', on: { input: debounce((ev) => { st.tag = ev.target.value.trim(); st.offset = 0; load(); }, 300) } });
  const whereInput = h('input', { type: 'search', id: 'where-filter', placeholder: 'metrics.e_rms<0.01, params.kp>=1', value: st.where, 'aria-label': 'Filter by metric or parameter', on: { input: debounce((ev) => { st.where = ev.target.value.trim(); st.offset = 0; load(); }, 500) } });
  const whereError = h('div.error', { id: 'where-error', role: 'alert' });
  const whereBox = h('label.field', { style: { width: '300px' }, dataset: { field: 'where' } }, h('span.small', 'Where', h('span.muted', ' metrics., params. or config. path, < <= > >= = !=')), whereInput, whereError);
  root.append(h('div.panel.row', { style: { alignItems: 'flex-end', gap: '12px', flexWrap: 'wrap' } },
    h('label.field', { style: { width: '240px' } }, h('span.small', 'Name'), search),
    h('label.field', { style: { width: '150px' }, dataset: { field: 'tag' } }, h('span.small', 'Tag'), tagInput),
    whereBox,
    sel('controller', 'Controller', CONTROLLER_ORDER.map((c) => [c, controllerLabel(c)])),
    sel('status', 'Status', STATUSES.map((s) => [s, s])),
    sel('scenario', 'Scenario', SCENARIO_ORDER.map((s) => [s, s])),
    suiteFilter()));

  // Suites: filter the table by one, delete one with all its runs (GET/DELETE /api/suites).
  function suiteFilter() {
    const select = h('select', { id: 'suite-filter', 'aria-label': 'Suite', on: { change: () => { st.suite = select.value; st.offset = 0; load(); drawDelete(); } } }, h('option', { value: '' }, 'all'));
    const delBtn = h('button.btn.btn-sm.btn-danger', { type: 'button', id: 'delete-suite', hidden: true, on: { click: () => removeSuite() } }, 'Delete suite');
    const box = h('label.field', { style: { width: '260px' } }, h('span.small', 'Suite'), h('div.row', select, delBtn));
    const drawDelete = () => { delBtn.hidden = !st.suite; delBtn.textContent = st.suite ? `Delete suite ${st.suite}` : 'Delete suite'; };
    const fill = async () => {
      try {
        const suites = await get('/api/suites');
        clear(select).append(h('option', { value: '' }, 'all'), ...suites.map((x) => h('option', { value: String(x.id), selected: String(x.id) === st.suite },
          `#${x.id} ${x.kind} (${x.gains}) · ${x.runs} runs${x.active ? `, ${x.active} active` : ''}`)));
        if (st.suite && !suites.some((x) => String(x.id) === st.suite)) { st.suite = ''; }
        drawDelete();
      } catch { /* the list is a convenience; the table still works */ }
    };
    async function removeSuite() {
      const id = st.suite;
      if (!id || !confirm(`Delete suite #${id} and all its runs with their traces? This cannot be undone.`)) return;
      try {
        await del(`/api/suites/${encodeURIComponent(id)}`);
        toast(`Suite #${id} and its runs deleted`, 'ok');
        st.suite = '';
        st.offset = 0;
        await fill();
        load();
      } catch (e) { toast(`Delete failed: ${e.message}`, 'error'); }
    }
    refreshSuites = fill;
    fill();
    return box;
  }

  const thead = h('thead');
  const tbody = h('tbody');
  const table = h('table#runs-table', { 'aria-label': 'Stored runs' }, thead, tbody);
  const pager = h('div.pager');
  root.append(h('div.table-wrap', table), pager);

  function renderHead() {
    clear(thead);
    const desc = st.sort.startsWith('-');
    const key = st.sort.replace(/^-/, '');
    thead.append(h('tr', COLUMNS.map((c) => {
      const cls = c.num ? 'th.num' : 'th';
      if (!c.sort) return h(cls, { scope: 'col' }, c.label ? c.label : h('span.hidden', c.key));
      const active = key === c.sort;
      // First click: newest first for dates, smallest first for errors, A-Z for names; then flip.
      const next = active ? (desc ? c.sort : `-${c.sort}`) : (c.sort === 'created_at' ? '-created_at' : c.sort);
      return h(cls, { scope: 'col', 'aria-sort': active ? (desc ? 'descending' : 'ascending') : 'none' },
        h('button.sort', { type: 'button', dataset: { sort: c.sort }, title: `Sort by ${c.label}`, on: { click: () => { st.sort = next; st.offset = 0; load(); } } },
          c.label, h('span.arrow', { 'aria-hidden': 'true' }, active ? (desc ? '▼' : '▲') : '')));
    })));
  }

  function renderRows(runs) {
    clear(tbody);
    if (!runs.length) {
      tbody.append(h('tr', h('td.empty', { colspan: String(COLUMNS.length) }, st.q || st.controller || st.status || st.scenario || st.suite || st.tag || st.where ? 'No run matches these filters.' : 'No runs yet. Start one from New experiment or run the paper suite.')));
      return;
    }
    for (const r of runs) {
      const m = r.metrics || {};
      const active = ACTIVE.has(r.status);
      const cb = h('input', { type: 'checkbox', 'aria-label': `Select run ${r.id} for comparison`, checked: st.selected.has(r.id), on: { change: (ev) => { if (ev.target.checked) st.selected.add(r.id); else st.selected.delete(r.id); tr.classList.toggle('selected', ev.target.checked); updateSel(); } } });
      const tr = h('tr', { dataset: { id: String(r.id), status: r.status }, class: st.selected.has(r.id) ? 'selected' : undefined },
        h('td', cb),
        h('td.num', r.id),
        h('td', h('a', { href: `#/live/${r.id}` }, r.name || '(unnamed)'), ...(r.tags || []).map((t) =>
          h('button.tag', { type: 'button', title: `Show the runs tagged "${t}"`, on: { click: () => { st.tag = t; tagInput.value = t; st.offset = 0; load(); } } }, t)),
          r.note ? h('span.note-mark', { title: r.note, 'aria-label': `note: ${r.note}` }, ' ✎') : null),
        h('td', controllerLabel(r.controller)),
        h('td', gainSet(r)),
        h('td', r.scenario ? scenarioLabel(r.scenario) : h('span.muted', '—')),
        h('td', statusWithDiagnostics(statusBadge(r.status), r), ...diagnosticBadges(r), active && typeof r.progress === 'number' ? h('span.muted.small', ` ${Math.round(r.progress * 100)} %`) : null),
        h('td.num', { dataset: { metric: 'e_rl' } }, fmt(m.e_rl, 4)),
        h('td.num', { dataset: { metric: 'e_rms' } }, fmt(m.e_rms, 4)),
        h('td.num', { dataset: { metric: 'e_max' } }, fmt(m.e_max, 4)),
        h('td.small', fmtDate(r.created_at)),
        h('td.actions',
          active ? h('button.btn.btn-sm.btn-danger', { type: 'button', on: { click: () => stop(r) } }, 'Stop') : null,
          h('button.btn.btn-sm', { type: 'button', title: 'Run the same config again', on: { click: () => rerun(r) } }, 'Rerun'),
          h('button.btn.btn-sm', { type: 'button', disabled: active, title: 'Download the full trace as CSV', dataset: { action: 'csv' }, on: { click: () => download(traceUrl(r.id, { format: 'csv' }), `pealab-run-${r.id}.csv`).catch((e) => toast(e.message, 'error')) } }, 'CSV'),
          h('button.btn.btn-sm.btn-danger', { type: 'button', disabled: active, title: active ? 'Stop the run first' : 'Delete this run and its trace', on: { click: () => remove(r) } }, 'Delete')));
      tbody.append(tr);
    }
  }

  function updateSel() {
    const n = st.selected.size;
    compareBtn.disabled = n < 2 || n > MAX_COMPARE;
    compareBtn.textContent = n ? `Compare ${n}` : 'Compare';
    clearSel.disabled = n === 0;
    selInfo.textContent = n === 0 ? 'select runs to compare' : n > MAX_COMPARE ? `at most ${MAX_COMPARE} runs` : n < 2 ? 'select one more' : n > 6 ? 'metrics only (traces: at most 6)' : '';
  }

  function renderPager(total) {
    clear(pager);
    const from = total ? st.offset + 1 : 0;
    const to = Math.min(total, st.offset + PAGE);
    pager.append(
      h('button.btn.btn-sm', { type: 'button', disabled: st.offset === 0, on: { click: () => { st.offset = Math.max(0, st.offset - PAGE); load(); } } }, '‹ Newer'),
      h('span.small.muted', `${from}–${to} of ${total}`),
      h('button.btn.btn-sm', { type: 'button', disabled: to >= total, on: { click: () => { st.offset += PAGE; load(); } } }, 'Older ›'));
  }

  async function load() {
    clearTimeout(timer);
    renderHead();
    try {
      const res = await get(`/api/runs?${new URLSearchParams(Object.fromEntries(Object.entries({ sort: st.sort, controller: st.controller, status: st.status, scenario: st.scenario, suite: st.suite, q: st.q, tag: st.tag, where: st.where, limit: PAGE, offset: st.offset }).filter(([, v]) => v !== '' && v !== undefined)))}`);
      if (disposed) return;
      whereError.textContent = '';
      whereBox.classList.remove('invalid');
      lastRuns = res.runs || [];
      renderRows(lastRuns);
      renderPager(res.total ?? lastRuns.length);
      root.dataset.ready = 'runs';
      // Refresh while something is still queued or running.
      if (lastRuns.some((r) => ACTIVE.has(r.status))) timer = setTimeout(load, 1500);
    } catch (e) {
      if (disposed) return;
      // A bad filter is shown at its field, not as a toast that fades.
      if (e.status === 400 && (e.field === 'where' || e.field === 'tag')) {
        whereError.textContent = e.field === 'where' ? e.message.replace(/^where: /, '') : `tag: ${e.message}`;
        whereBox.classList.add('invalid');
      }
      clear(tbody);
      tbody.append(h('tr', h('td.empty', { colspan: String(COLUMNS.length) }, `Cannot list runs: ${e.message}${e.status === 0 ? ' Retrying every 3 s…' : ''}`)));
      if (e.status === 0) timer = setTimeout(() => { load(); refreshSuites(); }, 3000);  // server down: come back by itself
    }
  }

  async function rerun(r) {
    try {
      const d = await get(`/api/runs/${r.id}`);
      // The same params, and the same gain set named (a preset deleted since: the params alone).
      const body = { ...d.config, pace: d.pace || 'fast' };
      const named = d.preset ? { ...body, controller: { ...d.config.controller, preset: d.preset } } : body;
      const res = await post('/api/runs', named).catch((e) => { if (d.preset && e.field === 'controller.preset') return post('/api/runs', body); throw e; });
      toast(`Rerun of #${r.id} started as #${res.id}`, 'ok');
      if ((d.pace || 'fast') === 'realtime') location.hash = `#/live/${res.id}`;
      else load();
    } catch (e) { toast(`Rerun failed: ${e.message}`, 'error'); }
  }

  async function stop(r) {
    try { await post(`/api/runs/${r.id}/stop`); toast(`Stop requested for #${r.id}`); load(); } catch (e) { toast(e.message, 'error'); }
  }

  async function remove(r) {
    if (!confirm(`Delete run #${r.id} "${r.name}" and its trace? This cannot be undone.`)) return;
    try {
      await del(`/api/runs/${r.id}`);
      st.selected.delete(r.id);
      updateSel();
      toast(`Run #${r.id} deleted`);
      load();
    } catch (e) { toast(`Delete failed: ${e.message}`, 'error'); }
  }

  updateSel();
  await load();
  return () => { disposed = true; clearTimeout(timer); };
}
