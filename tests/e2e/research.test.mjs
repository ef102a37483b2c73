// Browser tests of the researcher's organisation of runs against a real `pealab serve`: the gain
// set a run used (a saved preset chosen in the form reaches the run, shown in Runs, the run view
// and Compare), tags and a note edited in the run view, the Runs list filtered by tag and by a
// metric (a bad condition shown at its field), and Compare of more runs than traces overlay
// (metrics only).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, launchBrowser, api, repoRoot } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
let server, browser, page, A;
async function go(hash, ready) {
  await page.goto(`${server.url}/${hash}`);
  if (ready) await page.waitForSelector(`main[data-ready="${ready}"]`, { timeout: 20000 });
}
const shot = (name) => page.screenshot({ path: path.join(OUT, `research-${name}.png`), fullPage: true });
const small = (over = {}) => ({
  name: 'rs small', duration: 0.2, settle: 0.05, dt: 0.0002,
  reference: { type: 'sine', amplitude: 2, frequency: 5, offset: 5 }, controller: { type: 'pid_dob' }, ...over,
});
async function waitEnded(id) {
  for (;;) {
    const r = await A.get(`/api/runs/${id}`);
    if (!['queued', 'running'].includes(r.status)) return r;
    await new Promise((res) => setTimeout(res, 50));
  }
}

before(async () => {
  server = await startServer({ outDir: OUT, name: 'server-research' });
  A = api(server.url);
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(15000);
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('a saved gain preset chosen in the form is the run\'s gain set, shown in Runs and the run view', async () => {
  await A.post('/api/gain-presets', { name: 'rs lab 1', controller: 'pid_dob', params: { kp: 0.7 } });
  await go('#/new', 'new');
  await page.selectOption('#f-controller-type', 'pid_dob');
  await page.waitForFunction(() => [...document.querySelectorAll('#saved-preset option')].some((o) => o.value === 'rs lab 1'));
  await page.selectOption('#saved-preset', 'rs lab 1');
  await page.click('#saved-preset-apply');
  // The Experiment JSON (what the form sends) names the preset it applied.
  const body = JSON.parse(await page.inputValue('#json-editor'));
  assert.equal(body.controller.preset, 'rs lab 1');
  // Started from the form: the stored run names the preset and holds its gains.
  // The form's default length (its metrics window is the paper's, near the end): a short run
  // would need the window moved too.
  await page.click('#start-run');
  await page.waitForFunction(() => /^#\/live\/\d+/.test(location.hash));
  const id = Number(await page.evaluate(() => location.hash.match(/\d+/)[0]));
  const run = await waitEnded(id);
  assert.equal(run.preset, 'rs lab 1');
  assert.equal(run.config.controller.params.kp, 0.7);
  // A gain edited by hand afterwards is no longer the preset's: the form sends no preset then.
  await go('#/new', 'new');
  await page.selectOption('#f-controller-type', 'pid_dob');
  await page.waitForFunction(() => [...document.querySelectorAll('#saved-preset option')].some((o) => o.value === 'rs lab 1'));
  await page.selectOption('#saved-preset', 'rs lab 1');
  await page.click('#saved-preset-apply');
  await page.fill('[data-path="controller.params.kp"]', '0.75');
  // (the JSON panel follows the form after a short debounce)
  await page.waitForFunction(() => {
    const c = JSON.parse(document.querySelector('#json-editor').value).controller;
    return c.params && c.params.kp === 0.75;
  });
  assert.equal(JSON.parse(await page.inputValue('#json-editor')).controller.preset, undefined);
  const r = { id };
  await go('#/runs', 'runs');
  const cell = await page.textContent(`#runs-table tr[data-id="${r.id}"] .gainset`);
  assert.match(cell, /rs lab 1/);
  await go(`#/live/${r.id}`);
  await page.waitForSelector('#run-gains .gainset');
  assert.match(await page.textContent('#run-gains'), /rs lab 1/);
});

test('tags and a note edited in the run view; the Runs list filters by tag and by a metric', async () => {
  const ids = [];
  // Different amplitudes: a simulation is deterministic, so equal configs would tie on e_rms.
  for (let i = 0; i < 3; i += 1) {
    const reference = { type: 'sine', amplitude: 1 + i, frequency: 5, offset: 5 };
    ids.push((await A.post('/api/runs', small({ name: `rs tagged ${i}`, reference }))).id);
  }
  const runs = await Promise.all(ids.map(waitEnded));
  await go(`#/live/${ids[0]}`);
  await page.waitForSelector('#run-tags');
  await page.fill('#run-tags', 'rs-batch, baseline');
  await page.fill('#run-note', 'kp from the lab notebook');
  await page.click('#run-meta-save');
  await page.waitForFunction(() => /saved/.test(document.querySelector('#run-meta')?.textContent || ''));
  const stored = await A.get(`/api/runs/${ids[0]}`);
  assert.deepEqual(stored.tags, ['baseline', 'rs-batch']);
  assert.equal(stored.note, 'kp from the lab notebook');
  // A tag too long is refused at the field, nothing changes.
  await page.fill('#run-tags', 'x'.repeat(65));
  await page.click('#run-meta-save');
  await page.waitForFunction(() => document.querySelector('#run-meta [data-field="tags"]')?.classList.contains('invalid'));
  assert.deepEqual((await A.get(`/api/runs/${ids[0]}`)).tags, ['baseline', 'rs-batch']);
  await A.patch(`/api/runs/${ids[1]}`, { tags: ['rs-batch'] });

  await go('#/runs', 'runs');
  await page.fill('#tag-filter', 'rs-batch');
  await page.waitForFunction(() => document.querySelectorAll('#runs-table tbody tr[data-id]').length === 2);
  const shown = await page.$$eval('#runs-table tbody tr[data-id]', (trs) => trs.map((t) => Number(t.dataset.id)).sort());
  assert.deepEqual(shown, [ids[0], ids[1]].sort());
  assert.ok(await page.$(`#runs-table tr[data-id="${ids[0]}"] button.tag`), 'tags are shown as chips');
  // A metric condition narrows it to the better of the two.
  const best = runs.slice(0, 2).reduce((a, b) => (a.metrics.e_rms <= b.metrics.e_rms ? a : b));
  await page.fill('#where-filter', `metrics.e_rms<=${best.metrics.e_rms}`);
  await page.waitForFunction((id) => {
    const trs = document.querySelectorAll('#runs-table tbody tr[data-id]');
    return trs.length === 1 && Number(trs[0].dataset.id) === id;
  }, best.id);
  // A bad condition is shown at its field, not in a toast.
  await page.fill('#where-filter', 'metrics.e_rms~1');
  await page.waitForFunction(() => (document.querySelector('#where-error')?.textContent || '').length > 0);
  assert.match(await page.textContent('#where-error'), /<|>|=/);
  await shot('runs-filtered');
  await page.fill('#where-filter', '');
  await page.fill('#tag-filter', '');
});

test('Compare of more runs than traces overlay shows their metrics only', async () => {
  const ids = [];
  for (let i = 0; i < 8; i += 1) ids.push((await A.post('/api/runs', small({ name: `rs many ${i}` }))).id);
  await Promise.all(ids.map(waitEnded));
  await go(`#/compare?ids=${ids.join(',')}`, 'compare');
  const rows = await page.$$eval('#compare-metrics-table tbody tr', (trs) => trs.map((t) => Number(t.dataset.id)));
  assert.deepEqual([...rows].sort((a, b) => a - b), ids);
  assert.equal(await page.$('#compare-legend'), null, 'no trace overlay for 8 runs');
  assert.ok(await page.$('#compare-metrics-table td.best'), 'the best value is marked');
  await shot('compare-many');
});
