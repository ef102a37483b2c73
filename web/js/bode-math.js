// The arithmetic of a readable Bode plot, without the DOM (tests/e2e/bode.test.mjs checks it in
// node): the band a reference excites, phase unwrapped across the bins worth trusting, and axis
// ranges taken from those bins only, so a low-coherence bin cannot stretch the magnitude axis.

/** Coherence at or above which a bin is drawn as a measurement (below: faded, not on the axes). */
export const COHERENCE_MIN = 0.9;

/**
 * [f_lo, f_hi] (Hz) a reference excites: a chirp's f0..f1, a multisine's lowest..highest tone;
 * null for a reference without a band (sine, step...).
 */
export function excitedBand(reference) {
  const r = reference || {};
  if (r.type === 'chirp') {
    const lo = Math.min(r.f0, r.f1), hi = Math.max(r.f0, r.f1);
    if (!(hi > 0)) return null;
    return [lo > 0 ? lo : hi / 100, hi];
  }
  if (r.type === 'multisine') {
    const fs = (r.tones || []).map((t) => t.frequency).filter((f) => f > 0);
    return fs.length ? [Math.min(...fs), Math.max(...fs)] : null;
  }
  return null;
}

/**
 * Phase (deg) unwrapped: each trusted bin (`ok[i]`) is moved by a multiple of 360 deg to within
 * 180 deg of the previous trusted one; an untrusted bin is moved to within 180 deg of the last
 * trusted value, so noise between the tones cannot add a turn to the bins after it.
 */
export function unwrapDeg(phase, ok = null) {
  const out = new Array(phase.length).fill(null);
  let ref = null;
  for (let i = 0; i < phase.length; i++) {
    const p = phase[i];
    if (p == null || !Number.isFinite(p)) continue;
    const v = ref == null ? p : p + 360 * Math.round((ref - p) / 360);
    out[i] = v;
    if (!ok || ok[i]) ref = v;
  }
  return out;
}

/** [min, max] of the finite values picked by `keep`, padded by `pad` of the span (at least `minSpan`). */
export function paddedRange(values, keep, pad = 0.08, minSpan = 1) {
  let lo = Infinity, hi = -Infinity;
  values.forEach((v, i) => { if (v != null && Number.isFinite(v) && keep(i)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
  if (!Number.isFinite(lo)) return null;
  const span = Math.max(hi - lo, minSpan);
  const mid = (lo + hi) / 2;
  return [mid - span / 2 - pad * span, mid + span / 2 + pad * span];
}

/**
 * What one FRF answer shows: the trusted bins (coherent and, with a band, inside it), the x range
 * (the band widened by a third on a log axis, within the estimate's bins), the unwrapped phase and
 * the y ranges of magnitude and phase from the trusted bins.
 */
export function bodeView(frf, band) {
  const f = frf.f;
  const inBand = (i) => f[i] > 0 && (!band || (f[i] >= band[0] / 1.05 && f[i] <= band[1] * 1.05));
  // A bin the server marks not valid (no excitation there, too few averages) is never trusted,
  // whatever its coherence says.
  const valid = (i) => !Array.isArray(frf.valid) || frf.valid[i] !== false;
  const ok = f.map((_, i) => inBand(i) && valid(i) && frf.coherence[i] >= COHERENCE_MIN);
  const phase = unwrapDeg(frf.phase_deg, ok);
  const fPos = f.filter((x) => x > 0);
  let xRange = null;
  if (fPos.length) {
    const lo = band ? Math.max(band[0] / 1.33, fPos[0]) : fPos[0];
    const hi = band ? Math.min(band[1] * 1.33, fPos[fPos.length - 1]) : fPos[fPos.length - 1];
    if (hi > lo) xRange = [lo, hi];
  }
  const trusted = (i) => ok[i];
  const shown = (i) => inBand(i);
  return {
    ok, phase, xRange,
    magRange: paddedRange(frf.mag_db, trusted, 0.08, 6) || paddedRange(frf.mag_db, shown, 0.08, 6),
    phaseRange: paddedRange(phase, trusted, 0.08, 30) || paddedRange(phase, shown, 0.08, 30),
    trustedBins: ok.filter(Boolean).length,
  };
}

/** Union of [lo, hi] ranges (nulls skipped); null when none. */
export function unionRange(ranges) {
  const rs = ranges.filter(Boolean);
  if (!rs.length) return null;
  return [Math.min(...rs.map((r) => r[0])), Math.max(...rs.map((r) => r[1]))];
}
