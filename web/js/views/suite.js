// Paper suite: one button queues the paper's experiments (POST /api/suites/paper); the view follows
// GET /api/suites/{id} and shows the Table 2 analogue with the paper's numbers beside ours, a table
// per further stage variant (perturbed, realistic) with nominal beside, and the claims (the
// paper's, and pealab's own checks) with their verdicts and the evidence behind each; below the
// tables, how converged each tuned gain set's search was (convergence.js).
import { get, post, schemas } from '../api.js';
import { h, clear, fmt, controllerLabel, scenarioLabel, toast, CONTROLLER_ORDER } from '../util.js';
import { TABLE2_ROWS, METRIC_LABELS, METRIC_UNITS, paperValue } from '../paper.js';
import { convergencePanel } from '../convergence.js';

const SUITE_KEY = 'pealab.suite';

export async function mount(root, route) {
  let suiteId = route.args[0] || safeGet(SUITE_KEY);
  let timer = null;
  let disposed = false;

  // The gain sets come from /api/schema (core's one list); "all" = every set with presets.
  const gainsSel = h('select', { id: 'suite-gains', 'aria-label': 'Gains' }, h('option', { value: 'all' }, 'all gain sets'));
  schemas().then(({ experiment }) => {
    for (const g of experiment.gain_sets || []) { gainsSel.append(h('option', { value: g.id }, g.title || g.id)); GAIN_TITLES[g.id] = g.title; }
  }).catch(() => {});
  const runBtn = h('button.btn.btn-primary', { type: 'button', id: 'run-suite', on: { click: start } }, 'Run the paper suite');
  root.append(h('div.view-head', h('h1', 'Paper suite'), h('span.spacer'), gainsSel, runBtn));
  root.append(h('p.muted', { style: { maxWidth: '900px' } },
    'The paper\'s experiments — sines at 0.1, 1, 2 and 10 Hz and the hybrid 2 + 5 Hz reference with a 1 µm input step at 2.5 s — for open loop and the compared controllers, each stored as a run, on three stages: nominal (the paper\'s identified stage), perturbed and realistic (perturbed plus sensor noise, a sample of delay and a 1 kHz structural mode). ',
    'The hybrid e_max is shown over the whole run and after the step (the paper\'s reading). The claims are checked by the same core code as ', h('code', 'pealab suite paper'), '; each says whether it is the paper\'s or pealab\'s own.'));
  const progressBox = h('section.panel', { id: 'suite-progress' });
  const tablesBox = h('div', { id: 'suite-tables' });
  const claimsBox = h('section.panel.hidden', { id: 'suite-claims' });
  root.append(progressBox, tablesBox, claimsBox);

  if (suiteId) poll();
  else progressBox.append(h('p.muted', 'No suite run yet from this browser. The button above queues every run of the suite; it takes a few seconds.'));

  async function start() {
    runBtn.disabled = true;
    try {
      const res = await post('/api/suites/paper', { gains: gainsSel.value });
      suiteId = String(res.id);
      safeSet(SUITE_KEY, suiteId);
      toast(`Suite ${res.id} queued: ${(res.run_ids || []).length} runs`, 'ok');
      history.replaceState(null, '', `#/suite/${suiteId}`);
      clear(tablesBox);
      claimsBox.classList.add('hidden');
      poll();
    } catch (e) {
      toast(`Cannot start the suite: ${e.message}`, 'error');
      runBtn.disabled = false;
    }
  }

  async function poll() {
    clearTimeout(timer);
    let s;
    try {
      s = await get(`/api/suites/${encodeURIComponent(suiteId)}`);
    } catch (e) {
      if (disposed) return;
      clear(progressBox).append(h('p', `Suite ${suiteId}: ${e.message}`));
      runBtn.disabled = false;
      return;
    }
    if (disposed) return;
    renderProgress(s);
    if (s.status === 'completed' || s.status === 'failed') {
      runBtn.disabled = false;
      renderTables(s);
      renderClaims(s);
      root.dataset.ready = 'suite';
    } else {
      runBtn.disabled = true;
      timer = setTimeout(poll, 700);
    }
  }

  function renderProgress(s) {
    clear(progressBox);
    const done = s.done ?? 0, total = s.total ?? 0;
    const pct = total ? (100 * done) / total : 0;
    progressBox.append(h('div.row',
      h('b', `Suite ${s.id}`), h('span.badge', { class: s.status === 'completed' ? 'status-completed' : s.status === 'failed' ? 'status-failed' : 'status-running' }, s.status),
      h('div.progress', { class: s.status === 'completed' ? 'done' : undefined, role: 'progressbar', 'aria-label': 'Suite progress', 'aria-valuemin': '0', 'aria-valuemax': String(total), 'aria-valuenow': String(done) }, h('div', { style: { width: `${pct}%` } })),
      h('span.num', `${done} / ${total} runs`)));
  }

  // One collapsible block per gain set (the first open), in it one collapsible table per stage
  // (nominal open): a whole suite is a few screens, not a scroll of nine tables.
  function renderTables(s) {
    clear(tablesBox);
    const rows = s.rows || [];
    const gainsSets = [...new Set(rows.map((r) => r.gains || 'paper'))];
    if (!rows.length) { tablesBox.append(h('section.panel', h('p.muted', 'The suite returned no rows.'))); return; }
    const variant = (r) => r.variant || 'nominal';
    // One table per stage variant the rows ran on (nominal, perturbed, realistic: whatever the
    // suite has, in its order), nominal against the paper, every other stage against nominal.
    const isStage = (r) => r.variant !== 'identification' && (r.stage === undefined || r.stage === variant(r));
    gainsSets.forEach((g, gi) => {
      const mine = rows.filter((r) => (r.gains || 'paper') === g);
      const nominal = mine.filter((r) => variant(r) === 'nominal');
      const stages = [...new Set(mine.filter(isStage).map(variant))].filter((v) => v !== 'nominal');
      const other = mine.filter((r) => !isStage(r));
      const set = h('details.panel.suite-set', { dataset: { gains: g }, open: gi === 0 },
        h('summary', h('h2', gainTitle(g)), h('span.muted.small', ` ${['nominal', ...stages].join(' · ')} stage tables${other.length ? ' · identification' : ''}; values in nm (e_RL in %)`)));
      set.append(table2(s, nominal, g, { open: true }));
      for (const v of stages) set.append(table2(s, mine.filter((r) => variant(r) === v), g, { stage: v, nominal }));
      if (other.length) set.append(otherRows(other, g));
      tablesBox.append(set);
    });
    const conv = convergencePanel(s.tuning);  // how converged each tuned set's search was
    if (conv) tablesBox.append(conv);
  }

  function renderClaims(s) {
    clear(claimsBox);
    const claims = s.claims || [];
    claimsBox.classList.remove('hidden');
    const held = claims.filter((c) => c.holds).length;
    claimsBox.append(h('h2', 'The paper\'s claims and pealab\'s checks ', h('span.muted.small', `${held} of ${claims.length} hold here`)));
    if (!claims.length) { claimsBox.append(h('p.muted', 'No claims in the suite result.')); return; }
    const sets = [...new Set(claims.map((c) => c.gains || ''))];
    sets.forEach((g, gi) => {
      const mine = claims.filter((c) => (c.gains || '') === g);
      const list = h('div.claims');
      for (const c of mine) {
        list.append(h('article.claim', { dataset: { claim: String(c.id), holds: String(!!c.holds), origin: c.origin || 'paper' } },
          h('div.claim-head',
            h('span.badge', { class: c.holds ? 'verdict-holds' : 'verdict-fails' }, c.holds ? 'holds' : 'does not hold here'),
            h('span.tag', `claim ${c.id}`),
            c.variant ? h('span.tag', { dataset: { variant: c.variant } }, `on the ${c.variant} stage`) : null,
            c.origin ? h('span.tag', { class: `origin-${c.origin}`, title: c.origin === 'pealab' ? 'pealab\'s own check: not a claim of the paper' : 'a claim of the paper' }, c.origin === 'pealab' ? 'pealab\'s check' : 'the paper\'s claim') : null,
            h('span.text', c.text)),
          h('div.evidence', evidence(c.evidence)),
          pealabControllers(c)));
      }
      const holds = mine.filter((c) => c.holds).length;
      claimsBox.append(h('details.claims-set', { dataset: { gains: g }, open: gi === 0 },
        h('summary', h('b', g ? gainTitle(g) : 'claims'), h('span.muted.small', ` ${holds} of ${mine.length} hold`)), list));
    });
  }

  return () => { disposed = true; clearTimeout(timer); };
}

/**
 * Table 2 analogue: rows as the paper prints them, a (ours, paper) pair of columns per controller.
 * On another stage (opt.stage: perturbed, realistic) the pair is (that stage, nominal): the paper
 * has no numbers for it. A scenario with several metrics windows (the hybrid e_max: whole run and
 * after the step) has a row per window, labelled; the paper's number sits beside its own reading.
 */
function table2(s, rows, gains, opt = {}) {
  const other = !!opt.stage;
  // A column per controller, and per baseline with its feedforward ("PID+DOB + FF").
  const colKey = (r) => `${r.controller}${r.feedforward ? '+ff' : ''}`;
  const order = [...CONTROLLER_ORDER.flatMap((c) => [c, `${c}+ff`]), ...rows.map(colKey)];
  const ctls = [...new Set(order)].filter((k) => rows.some((r) => colKey(r) === k));
  const colLabel = (k) => { const r = rows.find((x) => colKey(x) === k); return (r && r.label) || controllerLabel(k); };
  const inWindow = (r, win) => !win || !r.window || r.window.id === win;
  const find = (list, ctl, scen, win) => list.find((r) => colKey(r) === ctl && r.scenario === scen && inWindow(r, win));
  const paperOf = (row, metric, scen, ctl) => {
    if (row && row.paper && typeof row.paper === 'object' && metric in row.paper) return row.paper[metric];
    if (row && row.window) return undefined;  // the server says where the paper's number belongs
    if (s.paper && s.paper[metric] && s.paper[metric][scen] && ctl in s.paper[metric][scen]) return s.paper[metric][scen][ctl];
    return paperValue(metric, scen, ctl);
  };
  const extraScen = [...new Set(rows.map((r) => r.scenario))].filter((sc) => !TABLE2_ROWS.some((t) => t[2] === sc));
  const windowsOf = (scen) => new Set(TABLE2_ROWS.filter((t) => t[2] === scen).map((t) => t[3]));
  const tbody = h('tbody');
  let lastMetric = null;
  for (const [metric, , scen, win, winLabel] of TABLE2_ROWS) {
    const cells = ctls.map((c) => find(rows, c, scen, win));
    if (cells.every((r) => !r)) continue;
    const ours = cells.map((r) => (r && r.metrics ? r.metrics[metric] : null));
    // Best: the lowest of the runs that completed without sitting at a DAC rail (open loop aside).
    const eligible = (r, i) => r && r.status === 'completed' && !r.saturated && !ctls[i].startsWith('open_loop');
    const finite = ours.filter((v, i) => eligible(cells[i], i) && typeof v === 'number' && Number.isFinite(v));
    const best = finite.length > 1 && Math.min(...finite) !== Math.max(...finite) ? Math.min(...finite) : null;
    if (!METRIC_LABELS[metric]) METRIC_LABELS[metric] = metric;
    const label = windowsOf(scen).size > 1 && winLabel ? `${scenarioLabel(scen)}, ${winLabel}` : scenarioLabel(scen);
    tbody.append(h('tr', { class: metric !== lastMetric ? 'group-start' : undefined, dataset: win ? { metric, window: win } : { metric } },
      h('th', { scope: 'row' }, metric !== lastMetric ? `${METRIC_LABELS[metric]} (${shownUnit(metric)})` : ''),
      h('th', { scope: 'row', style: { fontWeight: 400 } }, label),
      ctls.map((c, i) => {
        const r = cells[i];
        const v = ours[i];
        let pv;
        if (other) {
          const nr = find(opt.nominal || [], c, scen, win);
          pv = nr && nr.metrics ? nr.metrics[metric] : undefined;
        } else {
          pv = paperOf(r, metric, scen, c);
        }
        const bad = r && r.status && r.status !== 'completed';
        const data = other ? { stage: opt.stage, controller: c, scenario: scen, metric } : { controller: c, scenario: scen, metric };
        if (win) data.window = win;
        return [
          h('td.num', { class: best !== null && v === best && eligible(r, i) ? 'best' : undefined, dataset: { ...data, saturated: String(!!(r && r.saturated)) },
            title: bad ? `run ${r.status}` : r && r.saturated ? `at a DAC rail ${(100 * r.diagnostics.dac_rail_fraction).toFixed(1)} % of the window: not the loop's figure, never the best` : undefined },
            r && r.run_id ? h('a', { href: `#/live/${r.run_id}`, title: `run #${r.run_id}: ${fmt(v, 6)} ${METRIC_UNITS[metric] || ''}` }, shown(metric, v)) : shown(metric, v),
            bad ? h('span.badge.status-diverged', { style: { marginLeft: '4px' } }, r.status) : null,
            r && r.saturated ? h('span.badge.status-diverged.saturated-mark', { style: { marginLeft: '4px' } }, '⚠ rail') : null),
          h('td.num.paper', pv === null || pv === undefined ? '—' : other ? shown(metric, pv) : shownPaper(metric, pv)),
        ];
      })));
    lastMetric = metric;
  }
  const compareLinks = h('div.row.small', { style: { marginTop: '8px' } });
  const byScen = {};
  for (const r of rows) if (r.run_id) (byScen[r.scenario] = byScen[r.scenario] || new Set()).add(r.run_id);
  for (const [scen, set] of Object.entries(byScen)) {
    const ids = [...set];
    if (ids.length >= 2 && ids.length <= 6) compareLinks.append(h('a.btn.btn-sm', { href: `#/compare?ids=${ids.join(',')}` }, `Compare ${scenarioLabel(scen)}`));
  }
  const stage = other ? opt.stage : 'nominal';
  const heading = other
    ? h('h3', `${stage} stage — ${gains} gains `, h('span.muted.small', `the same gains, no retuning, on the ${stage} stage (pealab's robustness check, not the paper's); nominal beside`))
    : h('h3', `Table 2 analogue — nominal stage — ${gains} gains `, h('span.muted.small', gains === 'paper' ? 'Table 1 as printed; the paper\'s number beside ours' : 'from pealab tune: budget = B0 x tuned dimensions, best of several seeds (convergence below); the paper\'s number beside ours'));
  const box = h('details.suite-table', { dataset: { gains, variant: stage }, open: !!opt.open },
    h('summary', heading),
    h('div.table-wrap', h('table.metrics', { class: other ? `table2-stage table2-${opt.stage}` : 'table2', 'aria-label': `${other ? `${stage} stage` : 'Table 2 analogue, nominal stage'}, ${gains} gains` },
      h('thead',
        h('tr', h('th', { rowspan: '2' }, 'Errors'), h('th', { rowspan: '2' }, ''), ctls.map((c) => h('th', { colspan: '2', style: { textAlign: 'center' } }, colLabel(c)))),
        h('tr', ctls.map(() => (other ? [h('th.num', opt.stage), h('th.num', 'nominal')] : [h('th.num', 'ours'), h('th.num', 'paper')])))),
      tbody)),
    margins(rows, ctls, colKey, colLabel),
    extraScen.filter((x) => x !== 'loop_probe').length ? h('p.muted.small', `Also run: ${extraScen.filter((x) => x !== 'loop_probe').join(', ')}.`) : null,
    h('p.muted.small', '⚠ rail: more than 1 % of the window at a DAC rail (the stage did not get the command): marked, never highlighted as best. True: x_true − xd, the stage without its sensor.'),
    compareLinks);
  return box;
}

/** True for a metric in micrometres (the schema spells the unit µm). */
const isMicrometre = (metric) => METRIC_UNITS[metric] === 'µm' || METRIC_UNITS[metric] === 'um';

/** The unit a suite table shows a metric in: nm for the µm metrics (the errors are nanometres). */
function shownUnit(metric) { return isMicrometre(metric) ? 'nm' : METRIC_UNITS[metric]; }

/** Three significant digits in the shown unit, without exponents: 0.127, 8.37, 428, 1961. */
function shown(metric, v) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '—';
  const x = isMicrometre(metric) ? v * 1e3 : v;
  const a = Math.abs(x);
  if (a === 0) return '0';
  if (a >= 100) return x.toFixed(0);
  return Number(x.toPrecision(3)).toString();
}

/** The paper's printed number in the shown unit, to its printed precision (4 decimals of um = 0.1 nm). */
function shownPaper(metric, v) {
  if (isMicrometre(metric)) return Number((v * 1e3).toFixed(1)).toString();
  return Number(v.toFixed(4)).toString();
}

/** A gain set's title from the schema (core's one list), else its id. */
function gainTitle(g) {
  const t = GAIN_TITLES[g];
  return t ? `${t[0].toUpperCase()}${t.slice(1)}` : `${g} gains`;
}
const GAIN_TITLES = {};

/** How pealab's own controllers fare against a claim of the paper (judged by the same test). */
function pealabControllers(c) {
  const others = Array.isArray(c.pealab_controllers) ? c.pealab_controllers : [];
  if (!others.length) return null;
  return h('div.claim-others', { dataset: { claim: String(c.id) } }, h('div.small.muted', 'pealab\'s own controllers, by the same test:'),
    h('ul.small', others.map((o) => h('li', { dataset: { controller: o.controller, holds: String(!!o.holds) } },
      h('span.badge', { class: o.holds ? 'verdict-holds' : 'verdict-fails' }, o.holds ? 'would hold' : 'would not hold'), ' ',
      h('b', controllerLabel(o.controller)), ': ', o.evidence || ''))));
}

/** The loop probe's margins per column (GET /api/runs/{id}/loop of each loop_probe run). */
function margins(rows, ctls, colKey, colLabel) {
  const probes = rows.filter((r) => r.scenario === 'loop_probe' && r.margins);
  if (!probes.length) return null;
  const m = (k, f) => { const r = probes.find((x) => colKey(x) === k); return r ? f(r.margins, r) : null; };
  const line = (name, f, digits) => h('tr', h('th', { scope: 'row' }, name),
    ctls.map((k) => { const v = m(k, f); return h('td.num', { dataset: { controller: k, margin: name } }, v == null ? '—' : fmt(v, digits)); }));
  return h('details.margins', { open: true }, h('summary.small', 'Measured loop (probe at u, stage held at 5 µm): margins'),
    h('table.metrics', h('thead', h('tr', h('th', ''), ctls.map((k) => h('th.num', colLabel(k))))),
      h('tbody', line('Ms (dB)', (x) => x.ms_db, 3), line('phase margin (°)', (x) => x.pm_deg, 3), line('gain margin (dB)', (x) => x.gm_db, 3),
        line('crossover (Hz)', (x) => x.f_crossover, 4))));
}

/** Rows that are neither nominal nor perturbed (the identification experiment): as they come. */
function otherRows(rows, gains) {
  const keys = [...new Set(rows.flatMap((r) => Object.keys(r.metrics || {})))];
  const fin = [...new Set(rows.flatMap((r) => Object.keys(r.finals || {})))];
  return h('details.suite-table', { dataset: { gains, variant: 'other' } },
    h('summary', h('h3', `Identification — nominal stage — ${gains} gains`)),
    h('div.table-wrap', h('table.metrics', h('thead', h('tr', h('th', 'experiment'), h('th', 'controller'), h('th', 'status'),
      keys.map((k) => h('th.num', METRIC_LABELS[k] || k)), fin.map((k) => h('th.num', k)))),
    h('tbody', rows.map((r) => h('tr', h('td', `${r.variant || ''} ${r.scenario}`.trim()), h('td', controllerLabel(r.controller)), h('td', r.status || '—'),
      keys.map((k) => h('td.num', val((r.metrics || {})[k]))), fin.map((k) => h('td.num', val((r.finals || {})[k])))))))));
}

function evidence(ev) {
  if (ev === null || ev === undefined) return h('span.muted', 'no evidence given');
  if (typeof ev === 'string' || typeof ev === 'number' || typeof ev === 'boolean') return String(ev);
  if (Array.isArray(ev)) {
    if (ev.every((x) => x && typeof x === 'object' && !Array.isArray(x))) {
      const keys = [...new Set(ev.flatMap((x) => Object.keys(x)))];
      return h('table', h('thead', h('tr', keys.map((k) => h('th', k)))), h('tbody', ev.map((x) => h('tr', keys.map((k) => h('td.num', val(x[k])))))));
    }
    return h('ul', ev.map((x) => h('li', evidence(x))));
  }
  return h('table', h('tbody', Object.entries(ev).map(([k, v]) => h('tr', h('th', { scope: 'row', style: { fontWeight: 500 } }, k), h('td', v && typeof v === 'object' ? evidence(v) : h('span.num', val(v)))))));
}

function val(v) {
  if (typeof v === 'number') return fmt(v, 5);
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (v === null || v === undefined) return '—';
  return typeof v === 'object' ? JSON.stringify(v) : String(v);
}

function safeGet(k) { try { return localStorage.getItem(k); } catch { return null; } }
function safeSet(k, v) { try { localStorage.setItem(k, v); } catch { /* ignore */ } }
