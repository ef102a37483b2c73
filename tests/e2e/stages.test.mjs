// Browser test of the real-stage parts of the dashboard against `pealab serve --stages` driving a
// stage served by `pealab plantd --mode lockstep` (no hardware): the stage choice in the New
// experiment form, the Timing panel of the live view (latency table and histogram chart), the
// EMERGENCY STOP button in the header, which faults the run ("emergency stop") and latches the
// stage, and the e-stop banner whose Reset button releases it.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, launchBrowser, api, freePort, repoRoot } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let plantd, server, browser, page, A;
const problems = [];

before(async () => {
  const bin = process.env.PEALAB_BIN || path.join(repoRoot, 'build', 'pealab');
  const port = await freePort();  // a free TCP port number; the UDP one is free too on loopback here
  plantd = spawn(bin, ['plantd', '--listen', `127.0.0.1:${port}`, '--mode', 'lockstep', '--watchdog-ms', '200'],
    { stdio: ['ignore', fs.openSync(path.join(OUT, 'plantd.log'), 'w'), 'inherit'] });
  await sleep(300);
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-e2e-stages-'));
  const file = path.join(dir, 'stages.json');
  fs.writeFileSync(file, JSON.stringify({ stages: [{
    name: 'bench-1', backend: 'udp', address: `127.0.0.1:${port}`, description: 'plantd lockstep', reply_timeout: 0.2,  // overruns, not lost samples, on a loaded machine
    safety: { u_min: 0, u_max: 10, max_slew: 1e6, x_min: -1, x_max: 16, safe_u: 0, ramp_time: 0.05 },
  }] }));
  server = await startServer({ outDir: OUT, name: 'server-stages', external: false, extraArgs: ['--stages', file, '--no-mlock'] });
  A = api(server.url);
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(15000);
  page.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
  if (plantd) plantd.kill('SIGTERM');
});

test('a stage run from the form shows its Timing panel, and EMERGENCY STOP faults it', async () => {
  await page.goto(`${server.url}/#/new`);
  await page.waitForSelector('main[data-ready="new"]');
  assert.equal(await page.locator('#estop-btn').isVisible(), false, 'no stage driven: no e-stop button');
  const options = await page.locator('#f-stage option').allTextContents();
  assert.ok(options.some((o) => o.startsWith('bench-1')), `stage choices: ${options}`);
  await page.selectOption('#f-stage', 'bench-1');
  await page.fill('[data-path="dt"]', '0.001');
  let json = await page.inputValue('#json-editor');  // the editable Experiment JSON panel
  assert.match(json, /"type": "stage"/);
  assert.doesNotMatch(json, /"pace"/);
  // Overruns counted, not faulted (the default faults after 10 in a row, and a loaded test
  // machine stalls a loop without SCHED_FIFO): set through the JSON panel, as a user would.
  await page.click('#json-panel summary');
  await page.fill('#json-editor', JSON.stringify({ ...JSON.parse(json), realtime: { max_consecutive_overruns: 0 } }, null, 2));
  await page.click('#json-apply');
  json = await page.inputValue('#json-editor');
  assert.match(json, /"max_consecutive_overruns": 0/);
  await page.click('#start-run');
  await page.waitForFunction(() => /^#\/live\/\d+$/.test(location.hash) || document.querySelector('.form-banner').textContent)
    .catch(() => {});
  const hash = await page.evaluate(() => location.hash);
  if (!/^#\/live\/\d+$/.test(hash)) assert.fail(`the form did not start the run: ${await page.locator('.form-banner').textContent()}`);
  const id = Number((await page.evaluate(() => location.hash)).split('/').pop());
  const run = await A.get(`/api/runs/${id}`);
  assert.equal(run.stage, 'bench-1');
  assert.equal(run.pace, 'realtime');

  // The header button appears while the stage is driven; the Timing panel fills live.
  await page.locator('#estop-btn').waitFor({ state: 'visible', timeout: 5000 });
  await page.locator('#timing').waitFor({ state: 'visible', timeout: 5000 });
  for (const k of ['wake_latency_us', 'exec_us', 'round_trip_us'])
    assert.equal(await page.locator(`#timing tr[data-timing="${k}"] td`).count(), 4);
  await page.locator('#timing [data-counter="overruns"]').waitFor();
  await page.locator('#timing [data-counter="lost"]').waitFor();
  await page.locator('#timing .timing-hist canvas').waitFor();
  const box = await page.locator('#estop-btn').boundingBox();
  assert.ok(box.width >= 120 && box.height >= 30, `the e-stop button is large: ${JSON.stringify(box)}`);
  await page.screenshot({ path: path.join(OUT, 'stage-live-timing.png') });

  await page.click('#estop-btn');
  const done = await A.waitFinished(id, 10000);
  assert.equal(done.status, 'faulted');
  assert.equal(done.reason, 'emergency stop');
  assert.ok(done.events.some((e) => e.kind === 'estop'));
  assert.ok(done.timing && done.timing.wake_latency_us && typeof done.timing.overruns === 'number');
  await page.waitForFunction(() => document.querySelector('main').dataset.final === 'faulted');
  await page.locator('#estop-btn').waitFor({ state: 'hidden', timeout: 5000 });
  await page.locator('#timing').waitFor({ state: 'visible' });
  assert.match(await page.locator('#timing h2').textContent(), /stored with the run/);
  // The stored histogram reaches the max wake-up latency (its last bin collects the rest), and
  // every counter says what it counts; a counter that is not zero is explained under them.
  await page.waitForFunction((max) => Number(document.querySelector('#timing .timing-hist').dataset.xMax) >= max, done.timing.wake_latency_us.max);
  for (const k of ['overruns', 'lost', 'late']) assert.match(await page.getAttribute(`#timing-counters [data-counter="${k}"]`, 'title'), /sample|measurement/);
  for (const k of ['overruns', 'lost', 'late']) {
    assert.equal(await page.locator(`#timing-help dt[data-help="${k}"]`).count(), done.timing[k] > 0 ? 1 : 0, `${k} = ${done.timing[k]}`);
  }
  assert.match(await page.textContent('#timing-hist-note'), /Log axes/);
  await page.screenshot({ path: path.join(OUT, 'stage-faulted.png') });

  // Latched: a banner names the stage, and the server refuses new runs on it until the reset.
  await page.locator('#estop-banner').waitFor({ state: 'visible', timeout: 5000 });
  assert.match(await page.locator('#estop-text').textContent(), /bench-1 \(emergency stop,/);
  const exp = JSON.parse(json);
  await assert.rejects(A.post('/api/runs', exp), (e) => e.status === 409 && /is e-stopped; POST \/api\/estop\/reset/.test(e.data.error));
  await page.screenshot({ path: path.join(OUT, 'stage-estop-banner.png') });
  await page.click('#estop-reset');
  await page.locator('#estop-banner').waitFor({ state: 'hidden', timeout: 5000 });
  const stages = await A.get('/api/stages');
  assert.equal(stages.stages[0].estop.latched, false);
  const { metrics, ...rest } = exp;  // a short run: its own metrics window
  const again = await A.post('/api/runs', { ...rest, duration: 0.5, settle: 0.1 });
  assert.equal((await A.waitFinished(again.id, 10000)).status, 'completed');
  assert.deepEqual(problems, []);
});
