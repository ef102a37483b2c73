// The Timing panel of a stage run (docs guides/real-stages.md "Timing figures", reference/api.md):
// wake-up latency, execution time and I/O round trip (p50/p99/max), the counters with what each
// means, and the wake-up latency histogram on log axes from the first bin to the max. Fed by the
// run's `timing` (stored, or live from the WebSocket's {"type": "timing"} messages).
import { timeChart } from './chart.js';
import { h, clear, fmt } from './util.js';
import { histogramBars } from './series.js';

const ROWS = [
  ['wake_latency_us', 'wake-up latency', 'from the sample\'s scheduled instant to the loop waking for it'],
  ['exec_us', 'exec time', 'the sample\'s work: read the measurement, run the controller, write the command'],
  ['round_trip_us', 'round trip', 'command sent to measurement received, over the link'],
];

// What each counter means, shown under the counters (and as the counter's tooltip).
export const COUNTER_HELP = {
  overruns: 'samples whose work ended after the next sample\'s deadline: the loop fell behind its period and that command went out late (load, no SCHED_FIFO or CPU isolation; see the notes)',
  late: 'measurements that arrived after their sample\'s deadline: the far side or the link was slow; the sample went on without them',
  lost: 'samples that got no measurement at all (dropped or late): the controller held the previous one; more than max_lost in a row faults the run',
};

/** A panel element and its update(timing) function. */
export function timingPanel() {
  const panel = h('section.panel.hidden', { id: 'timing', 'aria-label': 'Timing' });
  const table = h('table.timing-table');
  const counters = h('div.row.small', { id: 'timing-counters' });
  const explain = h('dl.small.timing-help', { id: 'timing-help' });
  const chartBox = h('div.timing-hist', { role: 'figure', 'aria-label': 'Wake-up latency histogram' });
  const histNote = h('p.small.muted', { id: 'timing-hist-note' });
  const title = h('h2', 'Timing ', h('span.muted.small', ''));
  const notes = h('ul.small.muted', { id: 'timing-notes' });
  panel.append(title, table, counters, explain, h('div.chart-title', 'wake-up latency: samples per bin'), chartBox, histNote, notes);
  let plot = null;
  let lastKey = '';

  function update(t) {
    if (!t || typeof t !== 'object') return;
    panel.classList.remove('hidden');
    title.lastChild.textContent = t.live ? 'live' : 'stored with the run';
    clear(table);
    table.append(h('thead', h('tr', h('th', ''), h('th', 'p50'), h('th', 'p99'), h('th', 'max'), h('th', ''))));
    const body = h('tbody');
    for (const [key, label, help] of ROWS) {
      const p = t[key] || {};
      body.append(h('tr', { dataset: { timing: key }, title: help }, h('th', label),
        h('td', fmt(p.p50, 3)), h('td', fmt(p.p99, 3)), h('td', fmt(p.max, 3)), h('td.muted', 'µs')));
    }
    table.append(body);
    clear(counters);
    const of = t.samples ? ` of ${t.samples}` : '';
    const stat = (k, label, bad) => h('span.stat', { dataset: { counter: k }, title: COUNTER_HELP[k] || '', style: bad ? { color: 'var(--bad)' } : {} },
      `${label} `, h('b', String(t[k] ?? 0)), bad && t.samples ? h('span.muted', ` (${fmt((100 * t[k]) / t.samples, 2)} %)`) : null);
    counters.append(stat('overruns', 'overruns', t.overruns > 0), stat('lost', 'lost', t.lost > 0),
      ...(t.late !== undefined ? [stat('late', 'late', t.late > 0)] : []), stat('samples', 'samples', false),
      ...(t.period_us ? [h('span.stat', 'period ', h('b', `${fmt(t.period_us, 4)} µs`))] : []));
    // The counters explained where they are not zero (all three once, in the order shown).
    clear(explain);
    for (const k of ['overruns', 'late', 'lost']) {
      if (!(t[k] > 0)) continue;
      explain.append(h('dt', { dataset: { help: k } }, `${k} ${t[k]}${of}`), h('dd', COUNTER_HELP[k]));
    }
    clear(notes);
    for (const n of t.setup_notes || []) notes.append(h('li', n));
    drawHistogram(t);
  }

  function drawHistogram(t) {
    const maxUs = t.wake_latency_us && t.wake_latency_us.max;
    const bars = histogramBars(t.histogram, maxUs);
    histNote.textContent = bars.overflow
      ? `${bars.overflow.count} samples woke ${fmt(bars.overflow.from, 4)} µs or more late, up to the max ${fmt(bars.overflow.to, 4)} µs (the last bar). Log axes: a rare outlier shows as a bar of 1.`
      : 'Log axes: a rare outlier shows as a bar of 1.';
    chartBox.dataset.xMax = String(bars.top);
    const key = `${bars.xs.length}:${bars.top}`;
    if (plot && key === lastKey) { plot.setData([bars.xs, bars.ys]); return; }
    if (plot) plot.destroy();
    clear(chartBox);
    lastKey = key;
    if (!bars.xs.length) { chartBox.append(h('p.muted.small', 'No samples yet.')); plot = null; return; }
    plot = timeChart(chartBox, {
      height: 150, logX: true, logY: true, xLabel: 'wake-up latency (µs)', xName: 'µs', xFormat: (v) => `${fmt(v, 4)} µs`,
      xRange: [bars.xs[0], bars.top * 1.2], y: { label: 'samples' },
      series: [{ label: 'samples', stroke: '#0072B2', fill: 'rgba(0,114,178,0.25)', width: 1.5, stepped: true }],
      data: [bars.xs, bars.ys],
    });
  }
  return { panel, update, destroy: () => { if (plot) plot.destroy(); plot = null; } };
}
