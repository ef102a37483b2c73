// The suite view's convergence panel: for every tuned gain set, how each controller's gains were
// searched (fair budget = B0 x tuned dimensions, several seeds) and how far from converged each
// search was: best objective against evaluations per seed (uPlot, stepped), and per controller
// the spread of the seeds' final costs and what the last quarter of the budget still gained.
// The objective is in decades of e_rms (docs guides/studies.md "Tuning"), so 0.1 is about 26 % of e_rms.
import { h, fmt, controllerLabel, CONTROLLER_ORDER, RUN_COLORS } from './util.js';
import { uPlot } from './chart.js';
import { stepSeries, convergenceRows } from './convergence-data.js';

/** A panel for `tuning` ({gain set id: {controller: {..., convergence}}}), or null when empty. */
export function convergencePanel(tuning) {
  const sets = Object.entries(tuning || {}).filter(([, per]) => per && Object.keys(per).length);
  if (!sets.length) return null;
  const box = h('section.panel', { id: 'suite-convergence' },
    h('h2', 'How converged each tuning was ',
      h('span.muted.small', 'best objective (mean log10 e_rms + penalties) against evaluations, per seed; the preset is the best seed\'s')));
  for (const [gains, per] of sets) {
    const rows = convergenceRows(per, CONTROLLER_ORDER);
    box.append(h('h3', `${gains} gains`),
      h('div.table-wrap', h('table.metrics', { 'aria-label': `Tuning convergence, ${gains} gains`, dataset: { gains } },
        h('thead', h('tr', ['controller', 'dims', 'B0', 'budget', 'seeds', 'best seed', 'cost', 'Table 1 cost', 'spread', 'last-quarter gain']
          .map((t, i) => h(i ? 'th.num' : 'th', t)))),
        h('tbody', rows.map((r) => h('tr', { dataset: { controller: r.controller } },
          h('td', controllerLabel(r.controller)),
          r.report
            ? [r.dims, r.budgetPerDim, r.budget, r.seeds, r.bestSeed].map((v) => h('td.num', String(v)))
              .concat([r.cost, r.paperCost, r.spread, r.lateGain].map((v) => h('td.num', fmt(v, 3))))
            : [h('td.muted', { colspan: '9' }, `${r.budget} evaluations, one seed: no convergence report`)]))))));
    const plots = h('div.row', { style: { flexWrap: 'wrap', gap: '12px' } });
    box.append(plots);
    for (const r of rows) {
      const cv = per[r.controller].convergence;
      if (!cv || !cv.seeds || !cv.seeds.length) continue;
      const el = h('div', { dataset: { convergence: r.controller } }, h('div.small', `${controllerLabel(r.controller)}: ${cv.dims} dims x ${cv.budget_per_dim}`));
      plots.append(el);
      const data = stepSeries(cv.seeds);
      new uPlot({
        width: 300, height: 170, scales: { x: { time: false } }, legend: { show: true },
        axes: [{ label: 'evaluations' }, { label: 'best objective', size: 50 }],
        series: [{ label: 'n' }, ...cv.seeds.map((s, i) => ({
          label: `seed ${s.seed}${s.seed === cv.best_seed ? ' (best)' : ''}`, stroke: RUN_COLORS[i % RUN_COLORS.length],
          width: s.seed === cv.best_seed ? 2 : 1, paths: uPlot.paths.stepped({ align: 1 }), points: { show: false },
        }))],
      }, data, el);
    }
  }
  return box;
}
