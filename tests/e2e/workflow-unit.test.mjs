// Unit tests (no browser) of the workflow helpers: readable chart ticks (at least three, nm below
// 1 um), comparability of compared runs, slider rounding, coalescing and a run's final gains.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { niceSplits, micrometreTicks, formatTicks } from '../../web/js/ticks.js';
import { differences, rankable } from '../../web/js/comparable.js';
import { roundToResolution, coalescer, finalParams } from '../../web/js/tuning.js';

test('short charts get at least three readable ticks, not a single "0"', () => {
  for (const [lo, hi] of [[-1.5, 1.5], [-37, 37], [3, 7], [-0.02, 0.03], [0, 10]]) {
    const s = niceSplits(lo, hi, 130);  // a 160 px chart has ~130 px of plot
    assert.ok(s.length >= 3, `[${lo}, ${hi}] -> ${s}`);
    assert.ok(s.every((v) => v >= lo - 1e-12 && v <= hi + 1e-12));
    const labels = formatTicks(s);
    assert.equal(new Set(labels).size, labels.length, `distinct labels ${labels}`);
  }
  assert.deepEqual(formatTicks(niceSplits(-37, 37, 130)), ['-20', '0', '20']);
});

test('micrometre axes switch to nm below 1 um instead of -5.0e-4', () => {
  const labels = micrometreTicks(niceSplits(-5e-4, 5e-4, 130));
  assert.deepEqual(labels, ['-0.5 nm', '0.0 nm', '0.5 nm']);
  assert.deepEqual(micrometreTicks(niceSplits(-0.02, 0.02, 130)), ['-20 nm', '-10 nm', '0 nm', '10 nm', '20 nm']);
  assert.deepEqual(micrometreTicks([3, 4, 5]), ['3', '4', '5']);
});

const run = (id, over = {}) => ({
  id, status: 'completed', controller: 'pid_dob', scenario: 'sine_1hz', metrics: { samples: 5000 },
  config: { metrics: { from: 4, to: 5 }, duration: 5, dt: 2e-4, reference: { type: 'sine', amplitude: 2, frequency: 1, offset: 5 }, disturbances: [], backend: { plant: { k: 1 }, noise_std: 0, quantize: true } },
  ...over,
});

test('compare: runs that differ in window, samples, plant or scenario are not rankable', () => {
  const a = run(1), b = run(2, { controller: 'asmc' });
  assert.deepEqual(differences([a, b]), []);
  assert.equal(rankable([a, b]), true);
  const stopped = run(3, { status: 'stopped', metrics: { samples: 2221 } });
  assert.deepEqual(differences([a, stopped]).map((d) => d.key), ['samples']);
  assert.equal(rankable([a, stopped]), false);
  const c = run(4);
  c.config = { ...c.config, metrics: { from: 3, to: 5 }, backend: { plant: { k: 2 }, noise_std: 0, quantize: true } };
  c.scenario = '';
  assert.deepEqual(differences([a, c]).map((d) => d.key), ['window', 'scenario', 'plant']);
});

test('slider values are rounded to what one position resolves; bursts coalesce; final gains', async () => {
  assert.equal(roundToResolution(2.5520305406050316, 0.0046), 2.552);
  assert.equal(roundToResolution(1234.56, 12), 1230);
  const calls = [];
  const c = coalescer((k, v) => calls.push([k, v]), 30);
  for (let i = 0; i < 10; i++) c('kp', i);
  c('ki', 5);
  await new Promise((r) => setTimeout(r, 80));
  assert.deepEqual(calls, [['kp', 9], ['ki', 5]]);
  const f = finalParams({ config: { controller: { params: { kp: 1, ki: 2 } } }, events: [
    { kind: 'param', payload: { name: 'kp', value: 3 } }, { kind: 'stop', payload: {} }, { kind: 'param', payload: { name: 'kp', value: 4 } }] });
  assert.deepEqual(f, { params: { kp: 4, ki: 2 }, changed: true });
  assert.equal(finalParams({ config: { controller: { params: { kp: 1 } } }, events: [] }).changed, false);
});
