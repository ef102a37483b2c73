// The loop a run's probe measured (GET /api/runs/{id}/loop: S, T and PS or KS on the probe's
// bins, margins from L = T/S): Bode magnitude of the three, unwrapped phase of S and T, and a
// Nyquist plot of L with the critical point, the circle |1 + L| = 1/Ms of the measured peak
// sensitivity and the 6 dB (Ms = 2) circle. Bins that are not valid (no excitation, too few
// averages) are left out: gaps, never drawn as known.
import { get } from './api.js';
import { h, clear, fmt, toast } from './util.js';
import { uPlot } from './chart.js';

const SVG = 'http://www.w3.org/2000/svg';
const MS_LIMIT_DB = 6;
const KEYS = ['S', 'T', 'PS', 'KS'];

/** True when the run was made with a probe (experiment field `excitation`). */
export function hasProbe(run) {
  return Boolean(run && run.config && run.config.excitation && run.config.excitation.at);
}

/** Phase unwrapped along the valid bins (degrees; null where not valid). */
export function unwrapValid(phase, valid) {
  const out = phase.map(() => null);
  let prev = null, offset = 0;
  for (let i = 0; i < phase.length; i++) {
    if (!valid[i] || phase[i] == null) continue;
    let p = phase[i] + offset;
    if (prev != null) {
      while (p - prev > 180) { p -= 360; offset -= 360; }
      while (p - prev < -180) { p += 360; offset += 360; }
    }
    out[i] = p;
    prev = p;
  }
  return out;
}

/** L = T/S per valid bin as [re, im] (null where either is not valid). */
export function loopGain(r) {
  const c = (b, i) => {
    const m = 10 ** (b.mag_db[i] / 20), a = (b.phase_deg[i] * Math.PI) / 180;
    return [m * Math.cos(a), m * Math.sin(a)];
  };
  return r.S.f.map((_, i) => {
    if (!r.S.valid[i] || !r.T.valid[i]) return null;
    const [sr, si] = c(r.S, i), [tr, ti] = c(r.T, i);
    const d = sr * sr + si * si;
    return [(tr * sr + ti * si) / d, (ti * sr - tr * si) / d];
  });
}

const valid = (b, key) => b[key].map((v, i) => (b.valid[i] ? v : null));
const dbText = (v) => (v == null ? '—' : `${fmt(v, 3)} dB`);

/** One line of margins. */
export function marginsText(m) {
  if (!m) return 'no margins';
  return `Ms ${dbText(m.ms_db)}${m.f_ms != null ? ` at ${fmt(m.f_ms, 3)} Hz` : ''} · Mt ${dbText(m.mt_db)} · ` +
    `phase margin ${m.pm_deg == null ? '—' : `${fmt(m.pm_deg, 3)}°`}${m.f_crossover != null ? ` at ${fmt(m.f_crossover, 3)} Hz` : ''} · ` +
    `gain margin ${dbText(m.gm_db)}`;
}

/**
 * Nyquist plot of one or more loops: `loops` = [{label, color, L: [[re, im] | null], ms_db}].
 * SVG, viewport [-4, 2] x [-3, 3] around the critical point; each loop's Ms circle dashed in its
 * colour, the 6 dB circle grey.
 */
export function nyquistSvg(loops, size = 360) {
  const x0 = -4, x1 = 2, y0 = -3, y1 = 3;
  const sx = (x) => ((x - x0) / (x1 - x0)) * size, sy = (y) => ((y1 - y) / (y1 - y0)) * size;
  const svg = document.createElementNS(SVG, 'svg');
  svg.setAttribute('viewBox', `0 0 ${size} ${size}`);
  svg.setAttribute('width', String(size));
  svg.setAttribute('height', String(size));
  svg.setAttribute('role', 'img');
  svg.setAttribute('aria-label', 'Nyquist plot of the loop gain L with the Ms circles');
  svg.classList.add('nyquist');
  const el = (tag, attrs) => {
    const e = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    svg.append(e);
    return e;
  };
  el('rect', { x: 0, y: 0, width: size, height: size, fill: 'none', stroke: '#ccc' });
  el('line', { x1: sx(x0), y1: sy(0), x2: sx(x1), y2: sy(0), stroke: '#ddd' });
  el('line', { x1: sx(0), y1: sy(y0), x2: sx(0), y2: sy(y1), stroke: '#ddd' });
  const scale = size / (x1 - x0);
  el('circle', { cx: sx(-1), cy: sy(0), r: scale / 10 ** (MS_LIMIT_DB / 20), fill: 'none', stroke: '#999', 'stroke-dasharray': '2 3', class: 'ms-limit' });
  for (const lp of loops) {
    if (lp.ms_db != null) {
      el('circle', { cx: sx(-1), cy: sy(0), r: scale / 10 ** (lp.ms_db / 20), fill: 'none', stroke: lp.color, 'stroke-dasharray': '6 4', class: 'ms-circle' })
        .setAttribute('data-ms-db', String(lp.ms_db));
    }
    let d = '', pen = false;
    for (const p of lp.L) {
      if (!p || !Number.isFinite(p[0]) || !Number.isFinite(p[1])) { pen = false; continue; }
      // Clip far points to the frame edge direction so the locus enters the view continuously.
      const cx = Math.min(Math.max(p[0], x0 - 1), x1 + 1), cy = Math.min(Math.max(p[1], y0 - 1), y1 + 1);
      d += `${pen ? 'L' : 'M'}${sx(cx).toFixed(1)},${sy(cy).toFixed(1)}`;
      pen = true;
    }
    const path = el('path', { d, fill: 'none', stroke: lp.color, 'stroke-width': 1.5, class: 'nyquist-locus' });
    path.setAttribute('data-label', lp.label);
  }
  el('circle', { cx: sx(-1), cy: sy(0), r: 3, fill: '#c00', class: 'critical-point' });
  const t = el('text', { x: sx(-1) + 5, y: sy(0) - 5, 'font-size': 11, fill: '#c00' });
  t.textContent = '−1';
  return svg;
}

function bode(el, width, f, series, yLabel) {
  return new uPlot({ width, height: 200, scales: { x: { time: false, distr: 3 } },
    axes: [{ label: 'f (Hz)' }, { label: yLabel, size: 56 }],
    series: [{ label: 'f' }, ...series.map((s) => ({ label: s.label, stroke: s.color, spanGaps: false, points: { show: false } }))] },
  [f, ...series.map((s) => s.data)], el);
}

const COLORS = { S: '#0072B2', T: '#D55E00', PS: '#009E73', KS: '#009E73' };

/** The run view's loop panel: margins, Bode of S, T and PS/KS, phase, Nyquist. */
export function loopPanel(container, runId, detail) {
  if (!hasProbe(detail)) return;
  const box = h('section.panel', { id: 'loop-panel' });
  container.append(box);
  const charts = [];
  (async () => {
    let r;
    try { r = await get(`/api/runs/${encodeURIComponent(runId)}/loop`); } catch (e) { box.append(h('p.muted.small', `Loop: ${e.message}`)); return; }
    const third = KEYS.find((k) => k !== 'S' && k !== 'T' && r[k]);
    box.append(h('h2', 'Measured loop ', h('span.muted.small', `probe at ${r.at}, ${r.method === 'periodic' ? `${r.window.periods} whole periods, no window` : 'Welch'}, ${fmt(r.window.from, 3)}–${fmt(r.window.to, 3)} s`)),
      h('p.small', { id: 'loop-margins', dataset: { msDb: r.margins.ms_db == null ? '' : String(r.margins.ms_db) } }, marginsText(r.margins)));
    for (const w of r.warnings || []) box.append(h('p.small.warn', { dataset: { code: w.code } }, `⚠ ${w.message}`));
    const width = Math.max(300, (box.clientWidth || 640) - 24);
    const magEl = h('div', { dataset: { quantity: 'mag' } }), phEl = h('div', { dataset: { quantity: 'phase' } });
    box.append(h('div.chart-title', `|S|, |T|, |${third}| (valid bins)`), magEl, h('div.chart-title', 'phase, unwrapped'), phEl);
    charts.push(bode(magEl, width, r.S.f, ['S', 'T', third].map((k) => ({ label: k, color: COLORS[k], data: valid(r[k], 'mag_db') })), 'dB'));
    charts.push(bode(phEl, width, r.S.f, ['S', 'T'].map((k) => ({ label: k, color: COLORS[k], data: unwrapValid(r[k].phase_deg, r[k].valid) })), 'deg'));
    box.append(h('div.chart-title', 'Nyquist of L = T/S; dashed: |1 + L| = 1/Ms (measured), dotted: Ms = 6 dB'),
      nyquistSvg([{ label: `run ${runId}`, color: '#0072B2', L: loopGain(r), ms_db: r.margins.ms_db }]));
  })().catch((e) => toast(e.message, 'error'));
  return charts;
}

/**
 * Compare view: |S| of every compared run with a probe, and their Nyquist plots with each run's
 * Ms circle, with a margins line per run; runs without a probe are listed. Returns the charts.
 */
export async function loopOverlay(box, runs, { label, color }) {
  const probed = runs.filter(hasProbe);
  box.append(h('h2', 'Measured loops ', h('span.muted.small', 'runs with a probe (experiment field excitation): |S| and Nyquist of L with each run\'s Ms circle')));
  const charts = [];
  if (!probed.length) {
    box.append(h('p.muted.empty', 'None of these runs has a probe: add "excitation": {"at": "u", "signal": {...}} to measure its loop.'));
    return charts;
  }
  const got = await Promise.all(probed.map(async (r) => {
    try { return { r, loop: await get(`/api/runs/${encodeURIComponent(r.id)}/loop`) }; } catch (e) { return { r, why: e.message }; }
  }));
  const ok = got.filter((g) => g.loop);
  const list = h('ul.small', { id: 'compare-loop-margins' });
  for (const g of got) {
    list.append(h('li', { dataset: { run: String(g.r.id), msDb: g.loop && g.loop.margins.ms_db != null ? String(g.loop.margins.ms_db) : '' } },
      `${label(g.r)}: ${g.loop ? marginsText(g.loop.margins) : `no loop (${g.why})`}${g.loop && g.loop.warnings.length ? ' ⚠ saturated' : ''}`));
  }
  for (const r of runs.filter((x) => !hasProbe(x))) list.append(h('li', { dataset: { run: String(r.id) } }, `${label(r)}: no probe`));
  box.append(list);
  if (!ok.length) return charts;
  const width = Math.max(320, (box.clientWidth || 700) - 24);
  const el = h('div', { dataset: { quantity: 'S' } });
  box.append(h('div.chart-title', '|S| (valid bins)'), el);
  const data = uPlot.join(ok.map((g) => [g.loop.S.f, valid(g.loop.S, 'mag_db')]));
  charts.push(new uPlot({ width, height: 220, scales: { x: { time: false, distr: 3 } },
    axes: [{ label: 'f (Hz)' }, { label: 'dB', size: 56 }],
    series: [{ label: 'f' }, ...ok.map((g) => ({ label: label(g.r), stroke: color(g.r), spanGaps: false, points: { show: false } }))] }, data, el));
  box.append(nyquistSvg(ok.map((g) => ({ label: label(g.r), color: color(g.r), L: loopGain(g.loop), ms_db: g.loop.margins.ms_db }))));
  return charts;
}
