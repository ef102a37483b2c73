// Bode plots of stored chirp or multisine runs: GET /api/runs/{id}/frf (Welch H1 estimate with
// coherence, computed by core/signal/frf on the server). Magnitude, unwrapped phase and coherence
// against log f, the axis limited to the band the reference excites; bins of low coherence are
// drawn faded and kept off the axis ranges (bode-math.js).
import { get } from './api.js';
import { h, clear, fmt, toast } from './util.js';
import { timeChart, uPlot } from './chart.js';
import { COHERENCE_MIN, bodeView, excitedBand, unionRange } from './bode-math.js';

const PAIRS = [['xd', 'x', 'closed loop xd → x'], ['xd', 'e', 'sensitivity xd → e'], ['u', 'x', 'stage u → x']];
const FADED = '#b9c0c8';

/** True when a run's reference excites a band (the FRF estimate needs a chirp or multisine). */
export function hasFrfReference(run) {
  return excitedBand(run && run.config && run.config.reference) != null;
}

function pairSelect(id) {
  return h('select', { id, 'aria-label': 'Transfer function' }, PAIRS.map(([i, o, l]) => h('option', { value: `${i}:${o}` }, l)));
}

function bandText(band) {
  return band ? `${fmt(band[0], 3)}–${fmt(band[1], 3)} Hz` : 'the whole estimate';
}

/**
 * Three stacked charts in `box` (|H| dB, unwrapped phase deg, coherence) for `traces`
 * [{label, color, frf, band}]: one series per trace of its trusted bins; with a single trace also
 * its untrusted bins, faded. x spans the traces' bands. Returns the charts (the caller destroys them).
 */
export function bodeCharts(box, traces, { height = 220, syncKey, className = 'bode-chart' } = {}) {
  const views = traces.map((t) => ({ ...t, view: bodeView(t.frf, t.band) }));
  const single = views.length === 1;
  const xRange = unionRange(views.map((v) => v.view.xRange));
  const specs = [
    { key: 'mag_db', title: '|H|', unit: 'dB', y: (v) => v.frf.mag_db, range: unionRange(views.map((v) => v.view.magRange)) },
    { key: 'phase_deg', title: '∠H (unwrapped)', unit: 'deg', y: (v) => v.view.phase, range: unionRange(views.map((v) => v.view.phaseRange)) },
    { key: 'coherence', title: `coherence (trusted ≥ ${COHERENCE_MIN})`, unit: 'γ²', y: (v) => v.frf.coherence, range: [0, 1.05] },
  ];
  const charts = [];
  for (const spec of specs) {
    const series = [];
    const columns = [];
    for (const v of views) {
      const ys = spec.y(v);
      const trusted = spec.key === 'coherence' ? ys : ys.map((y, i) => (v.view.ok[i] ? y : null));
      series.push({ label: traces.length > 1 ? v.label : spec.title, stroke: v.color || '#0072B2', width: 1.6 });
      columns.push([v.frf.f, trusted]);
      if (single && spec.key !== 'coherence') {
        series.push({ label: 'low coherence / outside the band', stroke: FADED, width: 1 });
        columns.push([v.frf.f, ys.map((y, i) => (v.view.ok[i] ? null : y))]);
      }
    }
    if (spec.key === 'coherence') {
      const f = views[0].frf.f;
      series.push({ label: `threshold ${COHERENCE_MIN}`, stroke: '#D55E00', dash: [4, 4], width: 1 });
      columns.push([f, f.map(() => COHERENCE_MIN)]);
    }
    const data = columns.length === 1 ? columns[0] : uPlot.join(columns);
    const el = h('div', { class: className, dataset: { quantity: spec.key } });
    box.append(h('div.chart-title', spec.title), el);
    charts.push(timeChart(el, {
      series, data, height: spec.key === 'coherence' ? Math.round(height * 0.6) : height, logX: true, xRange,
      xLabel: 'f (Hz)', xName: 'f', xFormat: (f) => `${fmt(f, 4)} Hz`, y: { label: spec.unit }, yRange: spec.range, syncKey,
    }));
  }
  box.dataset.xMin = xRange ? String(xRange[0]) : '';
  box.dataset.xMax = xRange ? String(xRange[1]) : '';
  return charts;
}

/**
 * The run view's main-column panel for a stored chirp or multisine run: the pair selector and
 * the three charts at full width, drawn at once. Returns {panel, destroy} or null for a run
 * without an excited band.
 */
export function frfPanel(run) {
  const ref = run && run.config && run.config.reference;
  const band = excitedBand(ref);
  if (!band) return null;
  const sel = pairSelect('frf-pair');
  const note = h('p.muted.small', { id: 'frf-note' });
  const plots = h('div', { id: 'frf-plots' });
  const panel = h('section.panel', { id: 'frf' },
    h('div.row', h('h2', 'Frequency response'), h('span', { style: { flex: 1 } }), sel), note, plots);
  let charts = [];
  const destroy = () => { charts.splice(0).forEach((c) => c.destroy()); };
  async function draw() {
    const [input, output] = sel.value.split(':');
    let frf;
    try {
      frf = await get(`/api/runs/${encodeURIComponent(run.id)}/frf?input=${input}&output=${output}`);
    } catch (e) {
      destroy();
      clear(plots);
      plots.append(h('p.muted', `No frequency response: ${e.message}`));
      return;
    }
    destroy();
    clear(plots);
    charts = bodeCharts(plots, [{ label: `run ${run.id}`, frf, band }], { syncKey: `frf-${run.id}` });
    const view = bodeView(frf, band);
    note.textContent = `Welch H1 estimate of ${input} → ${output}, ${frf.f.length} bins to ${fmt(frf.fs / 2, 4)} Hz. Shown: the ${ref.type}'s band ${bandText(band)} `
      + `(${view.trustedBins} valid bins with coherence ≥ ${COHERENCE_MIN}); grey bins are not valid (no excitation, fewer than 4 averages), have low coherence or lie outside the band, and do not set the axes.`
      + (Array.isArray(frf.warnings) && frf.warnings.length ? ` ⚠ ${frf.warnings.map((w) => w.message || w).join(' ')}` : '');
    panel.dataset.trusted = String(view.trustedBins);
  }
  sel.addEventListener('change', () => { draw().catch((e) => toast(e.message, 'error')); });
  const ready = draw();
  return { panel, destroy, ready };
}

/**
 * Compare view: one Bode plot (magnitude, phase, coherence) overlaying the FRF of every compared
 * run that has one, a series per run labelled `label(run)` in `color(run)`; the runs without an
 * FRF are listed with the reason. Returns the charts (the caller destroys them) once drawn; the
 * pair selector redraws.
 */
export async function bodeOverlay(box, runs, { label, color }) {
  const sel = pairSelect('compare-bode-pair');
  const plotsEl = h('div', { id: 'compare-bode-plots' });
  const missingEl = h('ul', { id: 'compare-bode-missing', class: 'small' });
  box.append(h('h2', 'Frequency response ', h('span.muted.small', `Welch H1 estimate per run over each reference's band; bins not valid (no excitation, < 4 averages) or with coherence < ${COHERENCE_MIN} left out`),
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
    charts.push(...bodeCharts(plotsEl, ok.map((g) => ({ label: label(g.r), color: color(g.r), frf: g.frf, band: excitedBand(g.r.config.reference) })),
      { syncKey: 'compare-bode', className: 'compare-bode-chart' }));
    return charts;
  }
  sel.addEventListener('change', () => { draw().catch((e) => toast(e.message, 'error')); });
  await draw();
  return charts;
}
