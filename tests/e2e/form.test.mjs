// Unit tests of the form's number checks (web/js/views/new.js): what is flagged before sending.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { parseNumber } from '../../web/js/views/new.js';

const spec = { min: 0, max: 100, unit: 'Hz' };

test('numbers in range pass, in any notation', () => {
  for (const [s, v] of [['1', 1], ['0', 0], ['100', 100], ['2.5', 2.5], ['.5', 0.5], ['1e-3', 0.001], [' 7 ', 7], ['+3', 3]]) {
    assert.deepEqual(parseNumber(s, spec), { value: v }, s);
  }
});

test('empty, text, NaN, infinities and out-of-range values are flagged with a reason', () => {
  assert.match(parseNumber('', spec).error, /required/);
  for (const s of ['abc', '1,5', 'NaN', 'Infinity', '0x10', '1e', '--1']) assert.match(parseNumber(s, spec).error, /number/, s);
  assert.match(parseNumber('1e400', spec).error, /finite/);
  assert.match(parseNumber('-1', spec).error, /out of range \[0, 100\] Hz/);
  assert.match(parseNumber('100.0001', spec).error, /out of range/);
});

test('integers where the schema wants them', () => {
  assert.match(parseNumber('2.5', { ...spec, integer: true }).error, /integer/);
  assert.deepEqual(parseNumber('16', { ...spec, integer: true }), { value: 16 });
});
