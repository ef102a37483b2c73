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
    const good = (arr) => arr.map((v, i) => (r.coherence[i] >= 0.9 ? v : null));
    const width = Math.max(260, box.clientWidth || 320);
    const mk = (label, ys, yLabel) => {
      const el = h('div');
      box.append(el);
      plots.push(new uPlot({ width, height: 180, scales: { x: { time: false, distr: 3 } },
        axes: [{ label: 'f (Hz)' }, { label: yLabel, size: 56 }],
        series: [{ label: 'f' }, { label, stroke: '#0072B2', points: { show: false } }, { label: 'low coherence', stroke: '#bbb', points: { show: false } }] },
      [r.f, good(ys), ys.map((v, i) => (r.coherence[i] < 0.9 ? v : null))], el));
    };
    mk('|H|', r.mag_db, 'dB');
    mk('∠H', r.phase_deg, 'deg');
    mk('coherence', r.coherence, '—');
  }
}
