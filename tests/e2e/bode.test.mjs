// Unit tests of web/js/bode-math.js (no browser): the excited band of a reference, phase unwrapped
// across trusted bins only, axis ranges that a low-coherence bin cannot stretch.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { excitedBand, unwrapDeg, bodeView, unionRange, COHERENCE_MIN } from '../../web/js/bode-math.js';

test('the band of a chirp, a multisine, and none for a sine', () => {
  assert.deepEqual(excitedBand({ type: 'chirp', f0: 1, f1: 100 }), [1, 100]);
  assert.deepEqual(excitedBand({ type: 'chirp', f0: 50, f1: 2 }), [2, 50]);
  assert.deepEqual(excitedBand({ type: 'chirp', f0: 0, f1: 100 }), [1, 100]);
  assert.deepEqual(excitedBand({ type: 'multisine', tones: [{ frequency: 5 }, { frequency: 2 }, { frequency: 0 }] }), [2, 5]);
  assert.equal(excitedBand({ type: 'sine', frequency: 1 }), null);
  assert.equal(excitedBand(undefined), null);
});

test('unwrapping removes the 360 jumps of a delay and ignores untrusted bins', () => {
  const f = Array.from({ length: 200 }, (_, i) => i + 1);
  const truth = f.map((x) => -0.9 * x);                        // a pure delay: -0.9 deg/Hz, down to -180 deg... and beyond
  const wrapped = truth.map((p) => ((((p + 180) % 360) + 360) % 360) - 180);
  const un = unwrapDeg(wrapped);
  un.forEach((p, i) => assert.ok(Math.abs(p - truth[i]) < 1e-9, `bin ${i}: ${p} vs ${truth[i]}`));
  // A noisy bin in the middle (not trusted) must not add a turn to the bins after it.
  const noisy = wrapped.slice();
  noisy[100] = 179;
  const ok = f.map((_, i) => i !== 100);
  const un2 = unwrapDeg(noisy, ok);
  for (let i = 101; i < f.length; i++) assert.ok(Math.abs(un2[i] - truth[i]) < 1e-9, `bin ${i} after the noisy one`);
});

test('the view: x limited to the band, y ranges from coherent bins in it', () => {
  const f = [0, ...Array.from({ length: 400 }, (_, i) => 0.5 * (i + 1))];   // 0..200 Hz
  const coherence = f.map((x) => (x >= 1 && x <= 30 ? 0.99 : 0.2));
  coherence[20] = 0.5;                                                       // 10 Hz: one poor bin in the band
  const mag = f.map((x, i) => (i === 20 ? 100 : x > 30 ? 60 : -3 * Math.log10(1 + x)));  // junk outside the band
  const phase = f.map((x) => -2 * x);
  const v = bodeView({ f, mag_db: mag, phase_deg: phase, coherence }, [1, 30]);
  assert.ok(v.xRange[0] < 1 && v.xRange[0] > 0.5 && v.xRange[1] > 30 && v.xRange[1] < 45, `${v.xRange}`);
  assert.ok(v.magRange[1] < 10, `a 100 dB low-coherence bin does not stretch the axis: ${v.magRange}`);
  assert.ok(v.magRange[0] < -3 * Math.log10(31));
  assert.equal(v.ok[20], false);
  assert.equal(v.ok.filter(Boolean).length, coherence.filter((c, i) => c >= COHERENCE_MIN && f[i] >= 1 / 1.05 && f[i] <= 30 * 1.05).length);
  assert.ok(v.phaseRange[0] <= -60 && v.phaseRange[1] >= -2);
  assert.deepEqual(unionRange([[1, 2], null, [0.5, 1.5]]), [0.5, 2]);
  assert.equal(unionRange([null]), null);
});

test('no band: the whole positive axis, and a flat magnitude still gets a span', () => {
  const f = [0, 1, 2, 3];
  const v = bodeView({ f, mag_db: [0, 0, 0, 0], phase_deg: [0, 0, 0, 0], coherence: [1, 1, 1, 1] }, null);
  assert.deepEqual(v.xRange, [1, 3]);
  assert.ok(v.magRange[1] - v.magRange[0] >= 6);
});
