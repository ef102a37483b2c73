// Bode plot of a stored chirp or multisine run: GET /api/runs/{id}/frf (Welch H1 estimate with
// coherence, computed by core/signal/frf on the server), magnitude and phase against log f, with
// bins of low coherence (< 0.9) drawn faded by leaving them out of the main series.
import { get } from './api.js';
import { h, clear, toast } from './util.js';
import { uPlot } from './chart.js';

const PAIRS = [['xd', 'x', 'closed loop xd → x'], ['xd', 'e', 'sensitivity xd → e'], ['u', 'x', 'stage u → x']];

/** Adds a "Frequency response" control to `container` when the run's reference is a chirp or multisine. */
export function bodeButton(container, runId, detail) {
  const ref = (detail && detail.config && detail.config.reference) || {};
  if (ref.type !== 'chirp' && ref.type !== 'multisine') return;
  const sel = h('select', { 'aria-label': 'Transfer function' }, PAIRS.map(([i, o, l]) => h('option', { value: `${i}:${o}` }, l)));
  const box = h('div', { id: 'bode' });
  const btn = h('button.btn.btn-sm', { type: 'button', on: { click: load } }, 'Frequency response');
  container.append(h('div.row', { style: { marginTop: '8px' } }, sel, btn), box);
  let plots = [];
  async function load() {
    const [input, output] = sel.value.split(':');
    let r;
    try { r = await get(`/api/runs/${encodeURIComponent(runId)}/frf?input=${input}&output=${output}`); } catch (e) { toast(e.message, 'error'); return; }
    plots.forEach((p) => p.destroy());
    plots = [];
    clear(box);
    // Known: the bin is valid (excited, averaged) and coherent; the rest is drawn faded.
    const known = (i) => (r.valid ? r.valid[i] : true) && r.coherence[i] >= 0.9;
    const good = (arr) => arr.map((v, i) => (known(i) ? v : null));
    const width = Math.max(260, box.clientWidth || 320);
    const mk = (label, ys, yLabel) => {
      const el = h('div');
      box.append(el);
      plots.push(new uPlot({ width, height: 180, scales: { x: { time: false, distr: 3 } },
        axes: [{ label: 'f (Hz)' }, { label: yLabel, size: 56 }],
        series: [{ label: 'f' }, { label, stroke: '#0072B2', points: { show: false } }, { label: 'low coherence', stroke: '#bbb', points: { show: false } }] },
      [r.f, good(ys), ys.map((v, i) => (!known(i) ? v : null))], el));
    };
    mk('|H|', r.mag_db, 'dB');
    mk('∠H', r.phase_deg, 'deg');
    mk('coherence', r.coherence, '—');
  }
}

/** True when a run's reference excites a band (the FRF estimate needs a chirp or multisine). */
export function hasFrfReference(run) {
  const ref = (run && run.config && run.config.reference) || {};
  return ref.type === 'chirp' || ref.type === 'multisine';
}

/**
 * Compare view: one Bode plot (magnitude and phase) overlaying the FRF of every compared run
 * that has one, a series per run labelled `label(run)` in `color(run)`; the runs without an FRF
 * are listed with the reason. Bins of coherence < 0.9 are left out (gaps). Returns the charts
 * (the caller destroys them) once drawn; the pair selector redraws.
 */
export async function bodeOverlay(box, runs, { label, color }) {
  const sel = h('select', { id: 'compare-bode-pair', 'aria-label': 'Transfer function' },
    PAIRS.map(([i, o, l]) => h('option', { value: `${i}:${o}` }, l)));
  const plotsEl = h('div', { id: 'compare-bode-plots' });
  const missingEl = h('ul', { id: 'compare-bode-missing', class: 'small' });
  box.append(h('h2', 'Frequency response ', h('span.muted.small', 'H1 estimate per run; bins not valid (no excitation, < 4 averages) or with coherence < 0.9 left out'),
    h('span', { style: { flex: 1 } }), sel), plotsEl, missingEl);
  const charts = [];
  async function draw() {
    const [input, output] = sel.value.split(':');
    const got = await Promise.all(runs.map(async (r) => {
      if (!hasFrfReference(r)) return { r, why: `reference is ${(r.config && r.config.reference && r.config.reference.type) || 'unknown'}, not a chirp or multisine` };
      try { return { r, frf: await get(`/api/runs/${encodeURIComponent(r.id)}/frf?input=${input}&output=${output}`) }; } catch (e) { return { r, why: e.message }; }
    }));
    charts.splice(0).forEach((c) => c.destroy());
    clear(plotsEl);
    clear(missingEl);
    const ok = got.filter((g) => g.frf);
    for (const g of got.filter((x) => !x.frf)) missingEl.append(h('li', { dataset: { run: String(g.r.id) } }, `${label(g.r)}: no frequency response (${g.why})`));
    box.dataset.frfRuns = ok.map((g) => g.r.id).join(',');
    if (!ok.length) { plotsEl.append(h('p.muted.empty', 'None of these runs has a frequency response (it needs a chirp or multisine reference).')); return charts; }
    const known = (fr, i) => (fr.valid ? fr.valid[i] : true) && fr.coherence[i] >= 0.9;
    const keep = (fr, ys) => ys.map((v, i) => (known(fr, i) ? v : null));
    const width = Math.max(320, (box.clientWidth || 700) - 24);
    // x spans the bins drawn (the estimate reaches Nyquist, the coherent band rarely does).
    const fs = ok.flatMap((g) => g.frf.f.filter((f, i) => f > 0 && known(g.frf, i)));
    const xr = fs.length ? [Math.min(...fs) / 1.2, Math.max(...fs) * 1.2] : null;
    for (const [key, yLabel, title] of [['mag_db', 'dB', '|H|'], ['phase_deg', 'deg', '∠H']]) {
      const data = uPlot.join(ok.map((g) => [g.frf.f, keep(g.frf, g.frf[key])]));
      const el = h('div', { class: 'compare-bode-chart', dataset: { quantity: key } });
      plotsEl.append(h('div.chart-title', title), el);
      charts.push(new uPlot({ width, height: 220, scales: { x: { time: false, distr: 3, ...(xr ? { range: () => xr } : {}) } },
        axes: [{ label: 'f (Hz)' }, { label: yLabel, size: 56 }],
        series: [{ label: 'f' }, ...ok.map((g) => ({ label: label(g.r), stroke: color(g.r), spanGaps: false, points: { show: false } }))] }, data, el));
    }
    return charts;
  }
  sel.addEventListener('change', () => { draw().catch((e) => toast(e.message, 'error')); });
  await draw();
  return charts;
}
