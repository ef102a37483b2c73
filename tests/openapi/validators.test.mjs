// The served OpenAPI document passes three independent validators with no error:
// @apidevtools/swagger-parser (structure and $refs), @seriousme/openapi-schema-validator (the
// OpenAPI JSON Schema), and Redocly's lint (the engine of `@redocly/cli lint`, recommended rules).
import assert from 'node:assert/strict';
import test from 'node:test';

import SwaggerParser from '@apidevtools/swagger-parser';
import { Validator } from '@seriousme/openapi-schema-validator';
import { createConfig, lintFromString } from '@redocly/openapi-core';

import { servedDocument } from './document.mjs';

const doc = await servedDocument();

test('swagger-parser validates the document', async () => {
  // validate() dereferences in place: give it a copy.
  await SwaggerParser.validate(structuredClone(doc));
});

test('openapi-schema-validator finds no error', async () => {
  const v = new Validator();
  const res = await v.validate(structuredClone(doc));
  assert.equal(res.valid, true, JSON.stringify(res.errors, null, 1));
});

// Warnings the document keeps on purpose: the project names no licence, and a WebSocket
// endpoint's success is 101 Switching Protocols, not a 2XX.
const EXPLAINED = [
  (p) => p.ruleId === 'info-license',
  (p) => p.ruleId === 'operation-2xx-response' && /stream\/get\/responses$/.test(p.location?.[0]?.pointer ?? ''),
];

test('redocly lint (recommended rules) finds no error, and no warning but the explained ones', async () => {
  const config = await createConfig({ extends: ['recommended'] });
  const problems = await lintFromString({ source: JSON.stringify(doc), absoluteRef: 'openapi.json', config });
  const shown = (ps) => ps.map((p) => `${p.severity} ${p.ruleId}: ${p.message} at ${p.location?.[0]?.pointer}`);
  assert.deepEqual(shown(problems.filter((p) => p.severity === 'error')), []);
  assert.deepEqual(shown(problems.filter((p) => !EXPLAINED.some((e) => e(p)))), []);
});

test('every operation has an operationId, and they are unique', () => {
  const ids = [];
  for (const [p, item] of Object.entries(doc.paths))
    for (const [m, op] of Object.entries(item)) {
      if (['parameters', 'summary', 'description'].includes(m)) continue;
      assert.ok(op.operationId, `${m} ${p} has no operationId`);
      ids.push(op.operationId);
    }
  assert.equal(new Set(ids).size, ids.length);
});
