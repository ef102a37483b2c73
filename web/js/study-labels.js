// Labels and units of study axes, from the server's field tables (GET /api/schema, /api/plant,
// /api/controllers: one vocabulary), and the quantiles of a Monte-Carlo group. Pure once built,
// so tests/e2e/bode.test.mjs-style node tests can check it.

/**
 * A function path -> {label, unit} for experiment paths: general fields (duration, dt, seed...),
 * reference fields (any reference type), backend fields, metrics, structural mode, plant
 * parameters (backend.plant.k) and controller parameters (controller.params.kp).
 */
export function pathLabeller({ experiment, plant, controllers }) {
  const table = new Map();
  const put = (path, f) => { if (!table.has(path)) table.set(path, { label: f.label || f.name, unit: f.unit && f.unit !== '-' ? f.unit : '' }); };
  for (const f of (experiment && experiment.general) || []) put(f.name, f);
  for (const r of (experiment && experiment.references) || []) for (const f of r.fields || []) put(`reference.${f.name}`, f);
  for (const f of (experiment && experiment.backend) || []) put(`backend.${f.name}`, f);
  for (const f of (experiment && experiment.resonance) || []) put(`backend.resonance.${f.name}`, f);
  for (const f of (experiment && experiment.metrics) || []) put(`metrics.${f.name}`, f);
  for (const f of (plant && plant.params) || []) put(`backend.plant.${f.name}`, { ...f, label: `${f.name}: ${f.help || f.name}` });
  for (const c of controllers || []) for (const p of c.params || []) put(`controller.params.${p.name}`, { ...p, label: p.name });
  table.set('controller.type', { label: 'controller', unit: '' });
  table.set('controller.preset', { label: 'gain preset', unit: '' });
  return (path) => {
    const hit = table.get(path);
    return hit ? { ...hit, text: hit.unit ? `${hit.label} (${hit.unit})` : hit.label } : { label: path, unit: '', text: path };
  };
}

/** The q-quantile (0..1) of numbers, linear between order statistics (q = 0.5: the median). */
export function quantile(values, q) {
  const v = values.filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
  if (!v.length) return NaN;
  const i = q * (v.length - 1);
  const lo = Math.floor(i), hi = Math.ceil(i);
  return v[lo] + (v[hi] - v[lo]) * (i - lo);
}

/** Runs grouped by every grid axis (a Monte-Carlo cloud per grid point), in first-seen order. */
export function groupByGridPoint(runs, gridAxes) {
  const groups = new Map();
  for (const r of runs) {
    const key = JSON.stringify(gridAxes.map((a) => r.point[a]));
    if (!groups.has(key)) groups.set(key, { values: gridAxes.map((a) => r.point[a]), runs: [] });
    groups.get(key).runs.push(r);
  }
  return [...groups.values()];
}
