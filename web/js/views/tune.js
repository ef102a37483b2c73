// Tuning jobs: `pealab tune`'s search (random search then Nelder-Mead on the common objective)
// started from the browser with POST /api/tune. The form's choices (tunable controllers, paper
// scenarios, stage variants, the budget range) come from GET /api/tune; the view follows GET
// /api/tune/{id} (polling, as the Study view does) with progress, ETA, a cancel button and a live
// convergence plot (best objective against evaluations), then links to the saved gain preset and
// to a New experiment with it.
import { get, post } from '../api.js';
import { h, clear, fmt, fmtDuration, controllerLabel, toast, statusBadge, ACTIVE } from '../util.js';
import { uPlot } from '../chart.js';

const KEY = 'pealab.tune';

export async function mount(root, route) {
  let jobId = route.args[0] || safeGet(KEY);
  let timer = null;
  let disposed = false;
  let plot = null;
  let plotLen = -1;

  let info;
  try { info = await get('/api/tune'); } catch (e) {
    root.append(h('div.view-head', h('h1', 'Tune')), h('section.panel', h('p', `Tuning jobs are not available here: ${e.message}`)));
    return null;
  }
  const ch = info.choices;
  const [bmin, bmax] = info.limits.budget;

  const ctlSel = h('select', { id: 'tune-controller', 'aria-label': 'Controller' },
    ch.controllers.map((c) => h('option', { value: c }, controllerLabel(c))));
  const budget = h('input', { id: 'tune-budget', type: 'number', min: bmin, max: bmax, step: 1, value: 60, 'aria-label': 'Budget' });
  const seed = h('input', { id: 'tune-seed', type: 'number', min: 0, step: 1, value: 1, 'aria-label': 'Seed' });
  const stageSel = h('select', { id: 'tune-stage', 'aria-label': 'Stage' },
    ch.stages.map((s) => h('option', { value: s.id, selected: s.id === ch.default_stage, title: s.summary }, s.id)));
  const scenBox = h('div.row', { id: 'tune-scenarios', role: 'group', 'aria-label': 'Scenarios' },
    ch.scenarios.map((s) => h('label.small', { title: s.title },
      h('input', { type: 'checkbox', value: s.id, checked: ch.default_scenarios.includes(s.id) }), ` ${s.label || s.id}`)));
  const name = h('input', { id: 'tune-name', type: 'text', maxlength: 80, 'aria-label': 'Preset name' });
  const syncName = () => { if (!name.dataset.touched) name.value = `${ctlSel.value} tuned`; };
  name.addEventListener('input', () => { name.dataset.touched = '1'; });
  ctlSel.addEventListener('change', syncName);
  syncName();
  const startBtn = h('button.btn.btn-primary', { type: 'button', id: 'start-tune', on: { click: start } }, 'Start tuning');
  const stopBtn = h('button.btn.hidden', { type: 'button', id: 'stop-tune', on: { click: stop } }, 'Cancel');
  const field = (label, el, hint) => h('div.field', h('label', label), el, hint ? h('div.muted.small', hint) : null);

  root.append(h('div.view-head', h('h1', 'Tune'), h('span.spacer'), startBtn));
  root.append(h('p.muted', { style: { maxWidth: '900px' } },
    'The search of ', h('code', 'pealab tune'), ' as a job on the server: random search (the Table 1 gains first) for half the budget, ',
    'then Nelder-Mead, on the common objective (mean log10 e_rms over the chosen scenarios, saturation, chattering and divergence penalised). ',
    `The result is saved as a named gain preset. One job searches at a time; up to ${info.limits.max_jobs} may be queued or running.`));
  root.append(h('section.panel', h('div.form-grid',
    field('Controller', ctlSel), field('Budget (evaluations)', budget, `${bmin}–${bmax}; each runs every chosen scenario`),
    field('Seed', seed), field('Stage', stageSel), field('Preset name', name)),
  h('div', { style: { marginTop: '8px' } }, h('span.small', 'Scenarios '), scenBox)));
  const progressBox = h('section.panel', { id: 'tune-progress' });
  const plotBox = h('section.panel', { id: 'tune-plot' });
  const resultBox = h('section.panel', { id: 'tune-result' });
  const jobsBox = h('section.panel', { id: 'tune-jobs' });
  root.append(progressBox, plotBox, resultBox, jobsBox);

  renderJobs(info.jobs);
  if (jobId) poll();
  else progressBox.append(h('p.muted', 'No tuning job yet from this browser.'));

  async function start() {
    const body = { controller: ctlSel.value, budget: Number(budget.value), seed: Number(seed.value), stage: stageSel.value,
      scenarios: [...scenBox.querySelectorAll('input:checked')].map((x) => x.value), name: name.value.trim() };
    startBtn.disabled = true;
    delete root.dataset.ready;  // tests and the result box follow the new job, not the last one
    delete plotBox.dataset.points;
    clear(resultBox);
    try {
      const job = await post('/api/tune', body);
      jobId = String(job.id);
      safeSet(KEY, jobId);
      history.replaceState(null, '', `#/tune/${jobId}`);
      toast(`Tuning job ${job.id} ${job.status}`, 'ok');
      plotLen = -1;
      poll();
    } catch (e) {
      toast(`Cannot start tuning: ${e.message}`, 'error');
      startBtn.disabled = false;
    }
  }

  async function stop() {
    try {
      const r = await post(`/api/tune/${encodeURIComponent(jobId)}/stop`, {});
      toast(r.message || `Job ${jobId}: ${r.status}`);
    } catch (e) { toast(e.message, 'error'); }
  }

  async function poll() {
    clearTimeout(timer);
    let j;
    try { j = await get(`/api/tune/${encodeURIComponent(jobId)}`); } catch (e) {
      if (disposed) return;
      clear(progressBox).append(h('p', `Tuning job ${jobId}: ${e.message}`));
      startBtn.disabled = false;
      return;
    }
    if (disposed) return;
    renderProgress(j);
    renderPlot(j);
    const active = ACTIVE.has(j.status);
    startBtn.disabled = active;
    stopBtn.classList.toggle('hidden', !active);
    stopBtn.disabled = !!j.stop_requested;
    if (active) timer = setTimeout(poll, 500);
    else {
      renderResult(j);
      try { renderJobs((await get('/api/tune')).jobs); } catch { /* the list is a convenience */ }
      root.dataset.ready = 'tune';
    }
  }

  function renderProgress(j) {
    const { evaluations, budget: total, best_cost: best } = j.progress;
    const pct = total ? (100 * evaluations) / total : 0;
    const eta = j.status === 'running' && j.eta_s != null ? `ETA ${fmtDuration(j.eta_s)}` : '';
    clear(progressBox).append(h('div.row',
      h('b', `Job ${j.id}: ${controllerLabel(j.controller)} → "${j.preset}"`), statusBadge(j.status),
      j.stop_requested ? h('span.muted', 'stopping after this batch…') : null,
      h('div.progress', { class: j.status === 'completed' ? 'done' : undefined, role: 'progressbar', 'aria-label': 'Tuning progress',
        'aria-valuemin': '0', 'aria-valuemax': String(total), 'aria-valuenow': String(evaluations) }, h('div', { style: { width: `${pct}%` } })),
      h('span.num', { id: 'tune-evaluations' }, `${evaluations} / ${total} evaluations`),
      h('span.num', { id: 'tune-best' }, `best ${best == null ? '—' : fmt(best)}`),
      h('span.muted', { id: 'tune-eta' }, eta), stopBtn),
    h('p.muted.small', `scenarios ${j.scenarios.join(', ')} · stage ${j.stage} · seed ${j.seed}`));
  }

  // Best objective after each evaluation; the Table 1 point (evaluation 1) as a reference line.
  function renderPlot(j) {
    const ys = j.history || [];
    if (ys.length === plotLen) return;
    plotLen = ys.length;
    const xs = ys.map((_, i) => i + 1);
    const paper = ys.map(() => j.paper_cost);
    const data = [xs, ys, paper];
    plotBox.dataset.points = String(ys.length);
    if (plot && plot._job === j.id) { plot.setData(data); return; }
    if (plot) plot.destroy();
    clear(plotBox).append(h('h2', 'Convergence'));
    const el = h('div', { id: 'tune-convergence' });
    plotBox.append(el);
    plot = new uPlot({
      width: Math.max(320, plotBox.clientWidth - 24 || 600), height: 280,
      scales: { x: { time: false } },
      axes: [{ label: 'evaluations' }, { label: 'best objective', size: 60 }],
      series: [{ label: 'evaluation' }, { label: 'best so far', stroke: '#0072B2', width: 2, points: { show: false } },
        { label: 'Table 1 gains', stroke: '#999', dash: [4, 4], points: { show: false } }],
    }, data, el);
    plot._job = j.id;
  }

  function renderResult(j) {
    clear(resultBox);
    if (j.error) resultBox.append(h('p', { class: j.status === 'failed' ? 'error' : 'muted' }, j.error));
    if (j.preset_saved) {
      resultBox.append(h('p', { id: 'tune-saved' }, `Saved as gain preset "${j.preset}"`,
        j.status === 'cancelled' ? ' (the best after the evaluations done before the cancel)' : '',
        ` — objective ${fmt(j.progress.best_cost)} against ${fmt(j.paper_cost)} for the Table 1 gains. `,
        h('a', { id: 'tune-new-experiment', href: `#/new?gain_preset=${encodeURIComponent(j.preset)}${j.stage ? `&stage_variant=${encodeURIComponent(j.stage)}` : ''}`, title: `on the ${j.stage || 'nominal'} stage the gains were tuned on` }, 'New experiment with these gains')));
    } else if (!ACTIVE.has(j.status)) {
      resultBox.append(h('p.muted', { id: 'tune-saved' }, 'No preset was saved.'));
    }
    if (j.params) {
      resultBox.append(h('table.table', h('thead', h('tr', h('th', 'parameter'), h('th', 'value'))),
        h('tbody', Object.entries(j.params).map(([k, v]) => h('tr', h('td', k), h('td.num', fmt(v)))))));
    }
  }

  function renderJobs(jobs) {
    clear(jobsBox).append(h('h2', 'Jobs'));
    if (!jobs.length) { jobsBox.append(h('p.muted', 'None yet.')); return; }
    jobsBox.append(h('table.table', h('thead', h('tr', ...['#', 'controller', 'preset', 'status', 'evaluations', 'best', 'created'].map((x) => h('th', x)))),
      h('tbody', jobs.map((j) => h('tr',
        h('td', h('a', { href: `#/tune/${j.id}` }, String(j.id))),
        h('td', controllerLabel(j.controller)), h('td', j.preset), h('td', statusBadge(j.status)),
        h('td.num', `${j.progress.evaluations} / ${j.budget}`), h('td.num', j.progress.best_cost == null ? '—' : fmt(j.progress.best_cost)),
        h('td.small', j.created_at))))));
  }

  return () => { disposed = true; clearTimeout(timer); if (plot) plot.destroy(); };
}

function safeGet(k) { try { return localStorage.getItem(k); } catch { return null; } }
function safeSet(k, v) { try { localStorage.setItem(k, v); } catch { /* private mode */ } }
