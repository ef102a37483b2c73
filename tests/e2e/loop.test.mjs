// Browser tests of the measured loop: a run with a probe (experiment field excitation) shows its
// margins, the Bode of S, T and PS and a Nyquist plot with the Ms circle in the run view; Compare
// overlays two probed runs (|S| and Nyquist, each with its own Ms circle) and lists a run without
// a probe. The numbers on the page are the API's (GET /api/runs/{id}/loop).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, launchBrowser, api, repoRoot } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
let server, browser, page, A;

// A 0.2 s bin-synchronous multisine at u over 5 Hz..1 kHz, Schroeder phases, ~20 mV rms.
function probe() {
  const n = 200, tones = [];
  for (let k = 1; k <= n; k++) tones.push({ amplitude: 0.02 * Math.sqrt(2 / n), frequency: k * 5, phase: -Math.PI * k * (k - 1) / n % (2 * Math.PI) });
  return { at: 'u', signal: { type: 'multisine', period: 0.2, tones } };
}
const held = (params, over = {}) => ({ name: 'e2e probe', duration: 1.4, settle: 0.3, dt: 0.0002,
  reference: { type: 'step', initial: 5, final: 5, time: 0 }, controller: { type: 'pid_dob', params },
  metrics: { from: 0.2, to: 1.4 }, excitation: probe(), ...over });

before(async () => {
  server = await startServer({ outDir: OUT, name: 'server-loop', extraArgs: ['--workers', '2'] });
  A = api(server.url);
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(20000);
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('run view: margins, Bode of S/T/PS and the Nyquist plot with the Ms circle', async () => {
  const run = await A.post('/api/runs', held({ kp: 19.5, ki: 1.46e5, kd: 0.1, q_bandwidth_hz: 10.5, v_bandwidth_hz: 961 }));
  await A.waitFinished(run.id);
  const loop = await A.get(`/api/runs/${run.id}/loop`);
  assert.equal(loop.at, 'u');
  assert.ok(loop.margins.ms_db > 6, `an aggressive loop: Ms ${loop.margins.ms_db}`);
  await page.goto(`${server.url}/#/live/${run.id}`);
  await page.waitForSelector('#loop-margins');
  assert.equal(Number(await page.getAttribute('#loop-margins', 'data-ms-db')), loop.margins.ms_db);
  assert.match(await page.textContent('#loop-margins'), /Ms .* dB .*phase margin/);
  await page.waitForSelector('#loop-panel svg.nyquist');
  assert.equal(Number(await page.getAttribute('#loop-panel .ms-circle', 'data-ms-db')), loop.margins.ms_db);
  assert.equal(await page.locator('#loop-panel .ms-limit').count(), 1, 'the 6 dB circle');
  assert.ok((await page.getAttribute('#loop-panel .nyquist-locus', 'd')).length > 100, 'the locus of L is drawn');
  const series = await page.locator('#loop-panel [data-quantity="mag"] .u-legend .u-label').allTextContents();
  assert.deepEqual(series.slice(1), ['S', 'T', 'PS']);
  await page.locator('#loop-panel').screenshot({ path: path.join(OUT, 'loop-run-view.png') });
});

test('compare: two probed loops overlaid with their Ms circles; a run without a probe listed', async () => {
  const a = await A.post('/api/runs', held({ kp: 19.5, ki: 1.46e5, kd: 0.1, q_bandwidth_hz: 10.5, v_bandwidth_hz: 961 }, { name: 'aggressive' }));
  // The mild loop is Table 1's gains (the schema's defaults). kp 2, ki 2000 with the default 100 Hz Q
  // looked milder but is not: it limit-cycles near 55 Hz (1.2 um rms holding 5 um, 10 % at a rail).
  const b = await A.post('/api/runs', held({}, { name: 'mild' }));
  const c = await A.post('/api/runs', { name: 'no probe', duration: 0.3, settle: 0.05, controller: { type: 'pid_dob', params: {} } });
  for (const r of [a, b, c]) await A.waitFinished(r.id);
  const la = await A.get(`/api/runs/${a.id}/loop`), lb = await A.get(`/api/runs/${b.id}/loop`);
  assert.ok(lb.margins.ms_db < 6 && lb.warnings.length === 0, `a mild, unsaturated loop: Ms ${lb.margins.ms_db}, ${JSON.stringify(lb.warnings)}`);
  assert.ok(la.margins.ms_db > lb.margins.ms_db + 3, `Ms ${la.margins.ms_db} (aggressive) against ${lb.margins.ms_db} (mild)`);
  await page.goto(`${server.url}/#/compare?ids=${a.id},${b.id},${c.id}`);
  await page.waitForSelector('main[data-ready="compare"]', { timeout: 30000 });
  await page.waitForSelector('#compare-loop svg.nyquist');
  const circles = await page.locator('#compare-loop .ms-circle').evaluateAll((els) => els.map((e) => Number(e.dataset.msDb)));
  assert.deepEqual(circles.sort(), [la.margins.ms_db, lb.margins.ms_db].sort());
  assert.equal(await page.locator('#compare-loop .nyquist-locus').count(), 2);
  assert.equal(Number(await page.getAttribute(`#compare-loop-margins li[data-run="${a.id}"]`, 'data-ms-db')), la.margins.ms_db);
  assert.match(await page.textContent(`#compare-loop-margins li[data-run="${c.id}"]`), /no probe/);
  await page.locator('#compare-loop').screenshot({ path: path.join(OUT, 'loop-compare.png') });
});
