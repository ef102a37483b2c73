// Axis ticks that stay readable on short charts and at the nanometre level: at least three
// "nice" splits (1, 2, 5 x 10^k) whatever the chart height, decimals from the step between them,
// and micrometre axes switch their labels to nm when the whole range is below 1 um. Pure (no DOM),
// so tests/e2e/ticks.test.mjs checks it in node.

/** A nice step (1, 2 or 5 x 10^k) that cuts [min, max] into about `target` intervals. */
export function niceStep(min, max, target) {
  const span = max - min;
  if (!(span > 0) || !Number.isFinite(span)) return 0;
  const raw = span / Math.max(1, target);
  const p = 10 ** Math.floor(Math.log10(raw));
  const m = raw / p;
  return (m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10) * p;
}

/**
 * Split positions in [min, max]: at least 3 when the range allows it (a chart of 160 px used to
 * get a single "0"), about one per `spacePx` pixels otherwise.
 */
export function niceSplits(min, max, lengthPx, spacePx = 30) {
  if (!(max > min)) return Number.isFinite(min) ? [min] : [];
  const target = Math.max(3, Math.min(10, Math.floor(lengthPx / spacePx)));
  let step = niceStep(min, max, target);
  let out = ticksFor(min, max, step);
  // A nice step can overshoot and leave only two splits inside the range: halve it.
  for (let i = 0; i < 3 && out.length < 3; i++) { step /= 2; out = ticksFor(min, max, step); }
  return out;
}

function ticksFor(min, max, step) {
  const out = [];
  const first = Math.ceil(min / step - 1e-9) * step;
  for (let v = first, i = 0; v <= max + step * 1e-9 && i < 1000; i++, v = first + i * step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

/** Decimals that show `step` exactly (0.05 -> 2, 20 -> 0). */
export function decimalsFor(step) {
  if (!(step > 0) || !Number.isFinite(step)) return 0;
  return Math.max(0, Math.min(12, -Math.floor(Math.log10(step) + 1e-9)));
}

/** Labels of evenly spaced ticks: plain decimals in a readable range, exponents beyond it. */
export function formatTicks(splits, unitSuffix = '') {
  const finite = splits.filter((v) => v != null && Number.isFinite(v));
  const maxAbs = Math.max(0, ...finite.map(Math.abs));
  const step = finite.length > 1 ? Math.abs(finite[1] - finite[0]) : maxAbs;
  if (maxAbs !== 0 && (maxAbs < 1e-3 || maxAbs >= 1e6)) {
    const digits = step && maxAbs / step > 50 ? 2 : 1;
    return splits.map((v) => (v == null ? '' : v === 0 ? '0' : `${v.toExponential(digits)}${unitSuffix}`));
  }
  const dec = decimalsFor(step);
  return splits.map((v) => (v == null ? '' : `${(Math.abs(v) < step * 1e-6 ? 0 : v).toFixed(dec).replace(/^-(0\.?0*)$/, '$1')}${unitSuffix}`));
}

/**
 * Labels of a micrometre axis: um while the range reaches 1 um, else nm (x 1000, " nm" on each
 * label so the axis title "µm" cannot mislead).
 */
export function micrometreTicks(splits) {
  const finite = splits.filter((v) => v != null && Number.isFinite(v));
  const maxAbs = Math.max(0, ...finite.map(Math.abs));
  if (maxAbs > 0 && maxAbs < 1) return formatTicks(splits.map((v) => (v == null ? v : v * 1000)), ' nm');
  return formatTicks(splits);
}
