// The Timing panel of a stage run (docs guides/real-stages.md "Timing figures", reference/api.md): wake-up latency,
// execution time and I/O round trip (p50/p99/max), overruns and lost samples, and the wake-up
// latency histogram as a uPlot step chart. Fed by the run's `timing` (stored, or live from the
// WebSocket's {"type": "timing"} messages).
import { uPlot } from './chart.js';
import { h, clear, fmt } from './util.js';

const ROWS = [
  ['wake_latency_us', 'wake-up latency'],
  ['exec_us', 'exec time'],
  ['round_trip_us', 'round trip'],
];

/** A panel element and its update(timing) function. */
export function timingPanel() {
  const panel = h('section.panel.hidden', { id: 'timing', 'aria-label': 'Timing' });
  const table = h('table.timing-table');
  const counters = h('div.row.small', { id: 'timing-counters' });
  const chartBox = h('div.timing-hist', { role: 'figure', 'aria-label': 'Wake-up latency histogram' });
  const title = h('h2', 'Timing ', h('span.muted.small', ''));
  const notes = h('ul.small.muted', { id: 'timing-notes' });
  panel.append(title, table, counters, chartBox, notes);
  let plot = null;
  let lastBins = -1;

  function update(t) {
    if (!t || typeof t !== 'object') return;
    panel.classList.remove('hidden');
    title.lastChild.textContent = t.live ? 'live' : 'stored with the run';
    clear(table);
    table.append(h('thead', h('tr', h('th', ''), h('th', 'p50'), h('th', 'p99'), h('th', 'max'), h('th', ''))));
    const body = h('tbody');
    for (const [key, label] of ROWS) {
      const p = t[key] || {};
      body.append(h('tr', { dataset: { timing: key } }, h('th', label),
        h('td', fmt(p.p50, 3)), h('td', fmt(p.p99, 3)), h('td', fmt(p.max, 3)), h('td.muted', 'µs')));
    }
    table.append(body);
    clear(counters);
    const stat = (k, label, bad) => h('span.stat', { dataset: { counter: k }, style: bad ? { color: 'var(--bad)' } : {} }, `${label} `, h('b', String(t[k] ?? 0)));
    counters.append(stat('overruns', 'overruns', t.overruns > 0), stat('lost', 'lost', t.lost > 0),
      ...(t.late !== undefined ? [stat('late', 'late', t.late > 0)] : []), stat('samples', 'samples', false),
      ...(t.period_us ? [h('span.stat', 'period ', h('b', `${fmt(t.period_us, 4)} µs`))] : []));
    clear(notes);
    for (const n of t.setup_notes || []) notes.append(h('li', n));
    const hist = t.histogram || {};
    const counts = Array.isArray(hist.counts) ? hist.counts : [];
    const bin = hist.bin_us || 1;
    const xs = counts.map((_, i) => i * bin);
    const data = [xs, counts];
    if (!plot || counts.length !== lastBins) {
      if (plot) plot.destroy();
      clear(chartBox);
      const width = Math.max(220, chartBox.clientWidth || panel.clientWidth || 300);
      plot = new uPlot({
        width, height: 140, legend: { show: false }, cursor: { drag: { x: false, y: false } },
        scales: { x: { time: false }, y: { range: (u, lo, hi) => [0, Math.max(1, hi)] } },
        axes: [{ label: 'wake-up latency (µs)', size: 36 }, { size: 50 }],
        series: [{}, { label: 'samples', stroke: '#0072B2', fill: 'rgba(0,114,178,0.25)', paths: uPlot.paths.stepped({ align: 1 }), points: { show: false } }],
      }, data, chartBox);
      lastBins = counts.length;
    } else {
      plot.setData(data);
    }
  }
  return { panel, update, destroy: () => { if (plot) plot.destroy(); plot = null; } };
}
