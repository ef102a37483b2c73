// Browser tests of issue 10 ("the daily workflow") against a real `pealab serve`: honest scenario
// tags, comparability in Compare, diagnostics badges and submission warnings, rerun with the final
// gains, saved gain presets, the editable Experiment JSON, preset cards that keep the controller,
// the database size, suites filtered and deleted, finished runs shown as stored at once, missing
// runs, the server going away and coming back, coalesced slider changes, Enter not starting a
// run, and the Compare picker reaching every run.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { spawn } from 'node:child_process';
import { startServer, launchBrowser, api, repoRoot, freePort } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
let server, browser, page, A;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
function log(...args) { console.log('   ', ...args); }
async function go(hash, ready) {
  await page.goto(`${server.url}/${hash}`);
  if (ready) await page.waitForSelector(`main[data-ready="${ready}"]`, { timeout: 20000 });
}
const shot = (name) => page.screenshot({ path: path.join(OUT, `workflow-${name}.png`), fullPage: true });
const small = (over = {}) => ({
  name: 'wf small', duration: 0.3, settle: 0.05, dt: 0.0002,
  reference: { type: 'sine', amplitude: 2, frequency: 1, offset: 5 }, controller: { type: 'open_loop', params: {} }, ...over,
});

before(async () => {
  server = await startServer({ outDir: OUT, name: 'server-workflow' });
  A = api(server.url);
  A.del = async (p) => { const r = await fetch(server.url + p, { method: 'DELETE' }); return r.status; };
  A.patch = async (p, b) => (await fetch(server.url + p, { method: 'PATCH', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(b) })).json();
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(15000);
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('an edited paper scenario: note in the form, tag dropped, note in the run view', async () => {
  await go('#/new?preset=sine_10hz', 'new');
  await page.fill('[data-path="reference.frequency"]', '5');
  await page.waitForFunction(() => /no longer the paper's sine_10hz/.test(document.querySelector('#scenario-note')?.textContent || ''));
  await page.click('#start-run');
  await page.waitForURL(/#\/live\/\d+/);
  const id = Number(/#\/live\/(\d+)/.exec(page.url())[1]);
  const run = await A.waitFinished(id);
  assert.equal(run.scenario, '', 'the stale tag is dropped');
  await page.reload();
  await page.waitForSelector('#run-warnings li[data-code="scenario_dropped"]');
  assert.match(await page.textContent('#run-warnings'), /no longer the paper's sine_10hz/);
  assert.equal(await page.locator('.view-head .tag', { hasText: '10 Hz' }).count(), 0, 'the header does not call it 10 Hz');
  await shot('scenario-note');
});

test('compare: differing windows and samples are shown, and no "best" is highlighted', async () => {
  const a = await A.post('/api/runs', small({ name: 'wf full', metrics: { from: 0, to: 0.3 } }));
  const b = await A.post('/api/runs', small({ name: 'wf short window', controller: { type: 'pid_dob', params: {} }, metrics: { from: 0.2, to: 0.3 } }));
  await A.waitFinished(a.id); await A.waitFinished(b.id);
  await go(`#/compare?ids=${a.id},${b.id}`, 'compare');
  await page.waitForSelector('#compare-warnings');
  const aspects = await page.$$eval('#comparability-table tr[data-aspect]', (rows) => rows.map((r) => r.dataset.aspect));
  assert.ok(aspects.includes('window') && aspects.includes('samples'), aspects.join(','));
  assert.equal(await page.locator('#metrics-table td.best').count(), 0, 'no best across incomparable runs');
  await shot('compare-incomparable');
  const c = await A.post('/api/runs', small({ name: 'wf full asmc', controller: { type: 'asmc', params: {} }, metrics: { from: 0, to: 0.3 } }));
  await A.waitFinished(c.id);
  await go(`#/compare?ids=${a.id},${c.id}`, 'compare');
  assert.equal(await page.locator('#compare-warnings').count(), 0);
  assert.ok(await page.locator('#metrics-table td.best').count() > 0, 'comparable runs still get a best');
});

test('a saturated run: warning at the form, badges in the runs list, run header and compare', async () => {
  await go('#/new', 'new');
  await page.selectOption('#f-reference-type', 'sine');
  await page.fill('[data-path="reference.offset"]', '19.5');
  await page.waitForSelector('#form-warnings li[data-code="sensor_range"]');
  assert.ok(await page.locator('#form-warnings li[data-code="stroke"]').count() === 1);
  const r = await A.post('/api/runs', small({ name: 'wf saturated', reference: { type: 'sine', amplitude: 2, frequency: 1, offset: 19.5 } }));
  assert.ok(r.warnings.some((w) => w.code === 'stroke'), JSON.stringify(r.warnings));
  await A.waitFinished(r.id);
  await go('#/runs', 'runs');
  const row = page.locator(`#runs-table tr[data-id="${r.id}"]`);
  await row.locator('.diag-warn[data-diag="saturated"]').waitFor();
  assert.match(await row.locator('.badge.status-completed').textContent(), /completed ⚠/);
  await go(`#/live/${r.id}`, 'live-stored');
  await page.waitForSelector('.view-head .diag-warn[data-diag="saturated"]');
  const clean = await A.post('/api/runs', small({ name: 'wf clean' }));
  await A.waitFinished(clean.id);
  await go(`#/compare?ids=${clean.id},${r.id}`, 'compare');
  assert.equal(await page.locator('#compare-legend .diag-warn[data-diag="saturated"]').count(), 1);
});

test('finished runs open as stored at once; #/live/99999 says there is no such run', async () => {
  const r = await A.post('/api/runs', small({ name: 'wf stored', duration: 2 }));
  await A.waitFinished(r.id);
  const t0 = Date.now();
  await go(`#/live/${r.id}`, 'live-stored');
  const ms = Date.now() - t0;
  assert.ok(Number(await page.getAttribute('#live-charts', 'data-points')) > 10000, 'the stored samples are drawn');
  assert.equal(await page.getAttribute('main', 'data-status'), 'completed');
  assert.equal(await page.locator('.view-head button', { hasText: 'Stop' }).count(), 0, 'no Stop for a finished run');
  log(`stored 2 s run (${await page.getAttribute('#live-charts', 'data-points')} samples) shown in ${ms} ms`);
  // The case: a 20 s olnn_smc run, 22 channels (it took about 7 s over the stream).
  const big = await A.post('/api/runs', small({ name: 'wf stored 20 s', duration: 20, settle: 1, controller: { type: 'olnn_smc', params: {} } }));
  await A.waitFinished(big.id, 60000);
  const t1 = Date.now();
  await go(`#/live/${big.id}`, 'live-stored');
  const ms20 = Date.now() - t1;
  const detail20 = await A.get(`/api/runs/${big.id}`);
  log(`stored 20 s olnn_smc run (${detail20.channels.length} channels, ${detail20.samples} samples; ${await page.getAttribute('#live-charts', 'data-stored')}) shown in ${ms20} ms`);
  assert.equal(await page.locator('.view-head button', { hasText: 'Stop' }).count(), 0);
  await go('#/live/99999', 'live-missing');
  assert.match(await page.textContent('.view-head h1'), /No run 99999/);
});

test('live tuning: a burst of slider changes is one rounded event; rerun with the final gains', async () => {
  const r = await A.post('/api/runs', small({ name: 'wf tuned', duration: 6, controller: { type: 'pid_dob', params: {} }, pace: 'realtime' }));
  await go(`#/live/${r.id}`);
  await page.waitForSelector('#tune:not(.hidden) input[type=range]:not([disabled])');
  const slider = page.locator('#tune .param input[type=range]').first();
  const name = await page.locator('#tune .param').first().getAttribute('data-param');
  await slider.focus();
  for (let i = 0; i < 8; i++) await page.keyboard.press('ArrowRight');
  await sleep(1200);
  const d = await A.get(`/api/runs/${r.id}`);
  const evs = d.events.filter((e) => e.kind === 'param');
  assert.equal(evs.length, 1, `one event for the burst: ${JSON.stringify(evs)}`);
  const v = evs[0].payload.value;
  assert.ok(String(v).replace(/^-?0\.0*/, '').replace('.', '').length <= 6, `rounded: ${v}`);
  log(`${name}: burst of 8 key presses -> one event, value ${v}`);
  await A.post(`/api/runs/${r.id}/stop`);
  await A.waitFinished(r.id);
  await page.waitForSelector('#rerun-final');
  await page.click('#rerun-final');
  await page.waitForSelector('main[data-ready="new"]');
  assert.equal(Number(await page.inputValue(`[data-path="controller.params.${name}"]`)), v, 'the form has the final gain');
});

test('saved gain presets: save from the form, offered again, accepted as controller.preset', async () => {
  await go('#/new', 'new');
  await page.selectOption('#f-controller-type', 'pid_dob');
  const ctl = (await A.get('/api/controllers')).find((c) => c.type === 'pid_dob');
  const p = ctl.params[0];
  await page.fill(`[data-path="controller.params.${p.name}"]`, String(p.default * 2));
  page.once('dialog', (dlg) => dlg.accept('wf lab gains'));
  await page.click('#saved-preset-save');
  await page.waitForFunction(() => [...document.querySelectorAll('#saved-preset option')].some((o) => o.value === 'wf lab gains'));
  const saved = (await A.get('/api/gain-presets')).find((x) => x.name === 'wf lab gains');
  assert.equal(saved.params[p.name], p.default * 2);
  await page.fill(`[data-path="controller.params.${p.name}"]`, String(p.default));
  await page.click('#saved-preset-apply');
  assert.equal(Number(await page.inputValue(`[data-path="controller.params.${p.name}"]`)), p.default * 2);
  const r = await A.post('/api/runs', small({ controller: { type: 'pid_dob', preset: 'wf lab gains' } }));
  assert.equal((await A.get(`/api/runs/${r.id}`)).config.controller.params[p.name], p.default * 2);
});

test('the Experiment JSON panel takes pasted JSON, shows field errors, and takes pealab tune output', async () => {
  await go('#/new', 'new');
  await page.click('#json-panel summary');
  const doc = { ...small({ name: 'pasted', dt: 5 }) };
  await page.fill('#json-editor', JSON.stringify(doc));
  await page.click('#json-apply');
  await page.waitForSelector('[data-field="dt"] .error:not(:empty)');
  assert.match(await page.textContent('#json-errors'), /^dt: /);
  assert.equal(await page.inputValue('[data-path="name"]'), 'pasted');
  await page.fill('#json-editor', '{ not json');
  await page.click('#json-apply');
  assert.match(await page.textContent('#json-errors'), /Not valid JSON/);
  const tuned = JSON.parse(fs.readFileSync(path.join(repoRoot, 'server/presets/tuned/asmc.json'), 'utf8'));
  await page.fill('#json-editor', JSON.stringify(tuned));
  await page.click('#json-apply');
  await page.waitForFunction(() => document.querySelector('#f-controller-type').value === 'asmc');
  const [k, v] = Object.entries(tuned.params)[0];
  assert.equal(Number(await page.inputValue(`[data-path="controller.params.${k}"]`)), v);
  await shot('json-panel');
});

test('a preset card keeps the chosen controller and its gains; Enter does not start a run', async () => {
  await go('#/new', 'new');
  await page.selectOption('#f-controller-type', 'asmc');
  const ctl = (await A.get('/api/controllers')).find((c) => c.type === 'asmc');
  const p = ctl.params[0];
  await page.fill(`[data-path="controller.params.${p.name}"]`, String(p.default * 3));
  await page.click('button.preset[data-preset="sine_2hz"]');
  assert.equal(await page.inputValue('#f-controller-type'), 'asmc');
  assert.equal(Number(await page.inputValue(`[data-path="controller.params.${p.name}"]`)), p.default * 3);
  assert.equal(Number(await page.inputValue('[data-path="reference.frequency"]')), 2);
  let posted = 0;
  const onReq = (r) => { if (r.method() === 'POST' && r.url().endsWith('/api/runs')) posted += 1; };
  page.on('request', onReq);
  await page.focus('[data-path="name"]');
  await page.keyboard.press('Enter');
  await page.focus('[data-path="duration"]');
  await page.keyboard.press('Enter');
  await sleep(500);
  page.off('request', onReq);
  assert.equal(posted, 0, 'Enter in a field sends nothing');
  assert.match(page.url(), /#\/new/);
});

test('database size in the header; the Runs list filters by suite and deletes one whole', async () => {
  await go('#/runs', 'runs');
  await page.waitForFunction(() => /db \d/.test(document.querySelector('#health').textContent));
  const suite = await A.post('/api/suites/paper', { gains: 'paper' });
  for (const id of suite.run_ids) await A.post(`/api/runs/${id}/stop`).catch(() => {});
  for (const id of suite.run_ids) await A.waitFinished(id, 60000);
  await page.reload();
  await page.waitForSelector(`#suite-filter option[value="${suite.id}"]`, { state: 'attached' });
  await page.selectOption('#suite-filter', String(suite.id));
  await page.waitForFunction((n) => document.querySelector('.pager span')?.textContent.endsWith(`of ${n}`), suite.total);
  page.once('dialog', (dlg) => dlg.accept());
  await page.click('#delete-suite');
  await page.waitForFunction((id) => ![...document.querySelectorAll('#suite-filter option')].some((o) => o.value === String(id)), suite.id);
  assert.equal((await fetch(`${server.url}/api/runs/${suite.run_ids[0]}`)).status, 404);
});

test('the Compare picker reaches every run: paging and search', async () => {
  for (let i = 0; i < 32; i++) await A.post('/api/runs', small({ name: `wf many ${i}`, duration: 0.05 }));
  const last = await A.post('/api/runs', small({ name: 'wf needle', duration: 0.05 }));
  await A.waitFinished(last.id);
  await sleep(300);
  await go('#/compare', 'compare-picker');
  await page.click('.pager button[data-page="older"]');
  await page.waitForFunction(() => /^31–/.test(document.querySelector('.pager span').textContent));
  await page.fill('#picker-search', 'needle');
  await page.waitForFunction((id) => document.querySelectorAll('#picker-table tbody tr').length === 1 && document.querySelector(`#picker-table tr[data-id="${id}"]`), last.id);
});

test('server down: a clear message instead of a blank page, and back by itself after a restart', async () => {
  const bin = process.env.PEALAB_BIN || path.join(repoRoot, 'build', 'pealab');
  const webRoot = process.env.PEALAB_WEB_ROOT || path.join(repoRoot, 'web');
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-e2e-down-'));
  const port = await freePort();
  const start = async () => {
    const child = spawn(bin, ['serve', '--listen', `127.0.0.1:${port}`, '--db', path.join(tmp, 'down.db'), '--web-root', webRoot], { stdio: 'ignore' });
    for (let i = 0; i < 200; i++) { try { if ((await fetch(`http://127.0.0.1:${port}/api/health`)).ok) return child; } catch { /* not yet */ } await sleep(50); }
    throw new Error('server did not start');
  };
  let child = await start();
  const p2 = await browser.ctx.newPage();
  try {
    await p2.goto(`http://127.0.0.1:${port}/#/runs`);
    await p2.waitForSelector('main[data-ready="runs"]');
    child.kill('SIGTERM');
    await new Promise((r) => child.on('exit', r));
    await p2.evaluate(() => { location.hash = '#/compare'; });
    await p2.waitForSelector('#server-down, td.empty:has-text("Retrying")', { timeout: 10000 });
    log(`while down: ${(await p2.textContent('main')).slice(0, 120)}`);
    child = await start();
    await p2.waitForSelector('main[data-ready="compare-picker"]', { timeout: 15000 });
  } finally {
    await p2.close();
    child.kill('SIGTERM');
    fs.rmSync(tmp, { recursive: true, force: true });
  }
});
