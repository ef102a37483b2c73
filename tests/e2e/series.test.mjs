// Unit tests of web/js/series.js (no browser): min/max decimation keeps every spike and stays
// aligned on real samples; the spectrum reads a sine's amplitude; the store bounds its memory.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { ColumnStore, decimate, amplitudeSpectrum, logPeakBins } from '../../web/js/series.js';
import * as SERIES from '../../web/js/series.js';

test('decimate keeps a one-sample spike of either sign, first and last samples, aligned rows', () => {
  const n = 100000;
  const t = new Float64Array(n), a = new Float32Array(n), b = new Float32Array(n);
  for (let i = 0; i < n; i++) { t[i] = i * 2e-4; a[i] = Math.sin(i / 1000); b[i] = 0; }
  a[31337] = 50; b[77777] = -9;
  const [tt, aa, bb] = decimate(t, [a, b], 0, n, 500);
  assert.ok(tt.length <= 500 * 5 + 2 && tt.length > 500, `points ${tt.length}`);
  assert.equal(tt[0], t[0]);
  assert.equal(tt[tt.length - 1], t[n - 1]);
  assert.ok(aa.includes(50), 'positive spike kept');
  assert.ok(bb.includes(-9), 'negative spike kept');
  for (let i = 1; i < tt.length; i++) assert.ok(tt[i] > tt[i - 1], 'time order');
  const k = aa.indexOf(50);
  assert.equal(tt[k], t[31337], 'the spike sits at its own time');
});

test('decimate passes small windows through and marks NaN gaps as null', () => {
  const t = Float64Array.from({ length: 10 }, (_, i) => i);
  const a = Float32Array.from({ length: 10 }, (_, i) => (i === 4 ? NaN : i));
  const [tt, aa] = decimate(t, [a], 2, 8, 100);
  assert.deepEqual(tt, [2, 3, 4, 5, 6, 7]);
  assert.deepEqual(aa, [2, 3, null, 5, 6, 7]);
});

test('ColumnStore grows, bounds memory and finds times', () => {
  const s = new ColumnStore(['t', 'x'], 4096);
  for (let k = 0; k < 20; k++) {
    const t = Array.from({ length: 500 }, (_, i) => (k * 500 + i) * 1e-3);
    s.push({ t, x: t.map((v) => 2 * v) });
  }
  assert.ok(s.n <= 4096 && s.n >= 2048, `kept ${s.n}`);
  assert.equal(s.discarded + s.n, 10000);
  assert.ok(Math.abs(s.tLast - 9.999) < 1e-9);
  const i = s.lowerBound(9.5);
  assert.ok(Math.abs(s.t[i] - 9.5) < 1e-9);
  assert.ok(Math.abs(s.cols.x[i] - 19) < 1e-5);
});

test('amplitude spectrum of a 3 nm tone at 50 Hz reads 3 nm at 50 Hz', () => {
  const dt = 2e-4, n = 20000;
  const x = Array.from({ length: n }, (_, i) => 0.003 * Math.sin(2 * Math.PI * 50 * i * dt) + 1);
  const { f, a, n: used } = amplitudeSpectrum(x, dt, 16384);
  assert.equal(used, 16384);
  const k = a.indexOf(Math.max(...a));
  assert.ok(Math.abs(f[k] - 50) < 0.5, `peak at ${f[k]} Hz`);
  assert.ok(Math.abs(a[k] - 0.003) < 0.0006, `amplitude ${a[k]}`);
  const bins = logPeakBins(f, a, 300);
  assert.ok(bins.f.length <= 300);
  assert.ok(Math.max(...bins.a) === a[k], 'peak-hold keeps the peak');
});

test('the latency histogram reaches the max: the last bin stretches to it when samples lie beyond the bins', () => {
  const { histogramBars } = SERIES;
  const inside = histogramBars({ bin_us: 5, counts: [0, 10, 3] }, 12);
  assert.deepEqual(inside.xs, [2.5, 5, 10, 15]);
  assert.deepEqual(inside.ys, [null, 10, 3, 3]);
  assert.equal(inside.overflow, null);
  assert.ok(inside.top >= 12);
  const beyond = histogramBars({ bin_us: 5, counts: [1, 2, 7] }, 140000);  // 140 ms max, bins to 15 us
  assert.equal(beyond.top, 140000);
  assert.equal(beyond.xs[beyond.xs.length - 1], 140000);
  assert.deepEqual(beyond.overflow, { from: 10, to: 140000, count: 7 });
  assert.deepEqual(histogramBars({ bin_us: 5, counts: [] }, 3).xs, []);
});
