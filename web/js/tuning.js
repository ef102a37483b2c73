// Live tuning helpers, pure (tests/e2e/tuning.test.mjs): slider values rounded to what a slider
// position can resolve, bursts of changes coalesced into one, and a run's final gains (its
// config's params with every applied `param` event on top, in order).

/** Rounds v to the decimal digit of `resolution` (the value step of one slider position). */
export function roundToResolution(v, resolution) {
  if (!Number.isFinite(v) || !(resolution > 0) || !Number.isFinite(resolution)) return v;
  const dec = Math.ceil(-Math.log10(resolution) - 1e-9);
  if (dec <= 0) {
    const p = 10 ** (-dec);
    return Math.round(v / p) * p;
  }
  return Number(v.toFixed(Math.min(dec, 15)));
}

/**
 * Calls fn(key, value) once per key after `ms` without a newer value for that key: a held arrow
 * key or a dragged slider is one change (the last value), not one event per step.
 */
export function coalescer(fn, ms = 350) {
  const timers = new Map();
  const latest = new Map();
  const push = (key, value) => {
    latest.set(key, value);
    clearTimeout(timers.get(key));
    timers.set(key, setTimeout(() => { timers.delete(key); const v = latest.get(key); latest.delete(key); fn(key, v); }, ms));
  };
  push.flush = () => { for (const [key, t] of timers) { clearTimeout(t); fn(key, latest.get(key)); } timers.clear(); latest.clear(); };
  push.cancel = () => { for (const t of timers.values()) clearTimeout(t); timers.clear(); latest.clear(); };
  push.pending = (key) => latest.has(key);
  return push;
}

/** The params a run ended with: config params, then each `param` event's value in order. */
export function finalParams(detail) {
  const start = (detail && detail.config && detail.config.controller && detail.config.controller.params) || {};
  const out = { ...start };
  const events = ((detail && detail.events) || []).filter((e) => e.kind === 'param' && e.payload && e.payload.name !== undefined);
  for (const e of events) out[e.payload.name] = e.payload.value;
  return { params: out, changed: events.length > 0 && Object.keys(out).some((k) => out[k] !== start[k]) };
}
