// Browser tests of issue 11's views against a real `pealab serve`: the Study view (a study started
// from the browser with progress, ETA and cancel; then the metric against an axis per controller,
// a heatmap over two axes and a Monte-Carlo distribution, each point a link to its run), the Tune
// view (a tiny tuning job whose convergence plot grows, a cancelled one, and the saved preset in
// the New-experiment form) and the Bode overlay of the Compare view. Tiny budgets and durations.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, launchBrowser, api, repoRoot } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
let server, browser, page, A;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function go(hash, ready) {
  await page.goto(`${server.url}/${hash}`);
  if (ready) await page.waitForSelector(`main[data-ready="${ready}"]`, { timeout: 30000 });
}
const shot = (name) => page.screenshot({ path: path.join(OUT, `analysis-${name}.png`), fullPage: true });
const base = (over = {}) => ({ duration: 0.3, settle: 0.05, dt: 0.0002,
  reference: { type: 'sine', amplitude: 2, frequency: 1, offset: 5 }, controller: { type: 'pid_dob', params: {} }, ...over });
async function studyDone(id, timeoutMs = 30000) {
  const t0 = Date.now();
  for (;;) {
    const s = await A.get(`/api/studies/${id}`);
    if (!['running', 'stopping'].includes(s.status)) return s;
    if (Date.now() - t0 > timeoutMs) throw new Error(`study ${id} still ${s.status}`);
    await sleep(100);
  }
}

before(async () => {
  server = await startServer({ outDir: OUT, name: 'server-analysis', extraArgs: ['--workers', '2'] });
  A = api(server.url);
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(15000);
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('study from the browser: progress with an ETA, cancel', async () => {
  await go('#/study');
  // Enough points that it is still running when the ETA shows (each a 10 s run, metrics only).
  const spec = { name: 'e2e cancel', base: base({ duration: 10 }), grid: { 'reference.frequency': { linspace: [0.5, 20, 400] } } };
  await page.fill('#study-spec', JSON.stringify(spec));
  await page.click('#run-study');
  await page.waitForFunction(() => /ETA /.test(document.querySelector('#study-eta')?.textContent || ''));
  assert.match(await page.getAttribute('#study-progress [role=progressbar]', 'aria-valuemax'), /^400$/);
  await shot('study-running');
  await page.click('#stop-study');
  await page.waitForSelector('main[data-ready="study"]', { timeout: 30000 });
  const id = Number(/#\/study\/(\d+)/.exec(page.url())[1]);
  const s = await A.get(`/api/studies/${id}`);
  assert.equal(s.status, 'stopped');
  assert.ok(s.runs.length < 400, `cancel skipped points (${s.runs.length} stored)`);
  assert.match(await page.textContent('#study-progress'), /stopped/);
});

test('study plots: metric against an axis, heatmap, Monte-Carlo distribution; points link to runs', async () => {
  const axis = await A.post('/api/studies', { name: 'e2e axis', base: base(),
    grid: { 'reference.frequency': { logspace: [0, 1, 3] }, 'controller.type': ['pid_dob', 'asmc'] } });
  const heat = await A.post('/api/studies', { name: 'e2e heat', base: base(),
    grid: { 'controller.params.kp': [0.4, 0.8], 'controller.params.ki': [10, 100, 1000] } });
  const mc = await A.post('/api/studies', { name: 'e2e mc', base: base(), samples: 8, seed: 3, vary: { 'backend.plant.k': { relative: 0.2 } } });
  for (const x of [axis, heat, mc]) await studyDone(x.id);

  await go(`#/study/${axis.id}`, 'study');
  const labels = await page.locator('#study-plot .u-legend .u-label').allTextContents();
  assert.ok(labels.some((l) => /PID/i.test(l)) && labels.some((l) => /SMC/i.test(l)), `one line per controller: ${labels}`);
  assert.match(await page.textContent('#study-plot'), /Frequency \(Hz\)/, 'the axis is labelled from the schema, with its unit');
  const over = page.locator('#study-plot .u-over');
  const box = await over.boundingBox();
  await page.mouse.move(box.x + 4, box.y + box.height / 2);
  await page.mouse.click(box.x + 4, box.y + box.height / 2);
  await page.waitForURL(/#\/live\/\d+/);
  const runId = Number(/#\/live\/(\d+)/.exec(page.url())[1]);
  assert.ok((await A.get(`/api/studies/${axis.id}`)).runs.some((r) => r.run_id === runId), 'the point opens a run of the study');
  await shot('study-axis');

  await go(`#/study/${heat.id}`, 'study');
  assert.equal(await page.locator('#study-plot table.heatmap td a').count(), 6);
  const href = await page.locator('#study-plot table.heatmap td a').first().getAttribute('href');
  assert.match(href, /^#\/live\/\d+$/);
  await shot('study-heatmap');

  await go(`#/study/${mc.id}`, 'study');
  await page.waitForSelector('#study-plot .uplot');
  // A distribution: the metric is the x series (an axis plot has the swept path there).
  const mcLabels = await page.locator('#study-plot .u-legend .u-label').allTextContents();
  assert.equal(mcLabels[0], 'e_rms', `${mcLabels}`);
  assert.equal(await page.locator('#study-runs tbody tr').count(), 8);
  assert.match(await page.locator('#study-runs tbody tr a').first().getAttribute('href'), /^#\/live\/\d+$/);
});

test('study: Monte-Carlo per grid point with median and p95, diagnostics badges, units, errors at the field', async () => {
  // Two controllers x two frequencies x 5 stages: four clouds, never pooled. OLNN-SMC at the
  // paper's gains sits at the DAC rails (a saturated warning) on every point.
  const spec = { name: 'e2e mc groups', base: base(), samples: 5, seed: 2,
    grid: { 'reference.frequency': [1, 5], 'controller.type': ['pid_dob', 'olnn_smc'] }, vary: { 'backend.plant.k': { relative: 0.2 } } };
  const st = await A.post('/api/studies', spec);
  const s = await studyDone(st.id);
  assert.equal(s.status, 'completed');
  await go(`#/study/${st.id}`, 'study');
  assert.equal(await page.locator('#study-quantiles tbody tr').count(), 4, 'one distribution per (frequency, controller)');
  const legend = await page.locator('#study-plot .u-legend .u-label').allTextContents();
  assert.ok(legend.some((l) => /PID\+DOB · 1 Hz/.test(l)) && legend.some((l) => /OLNN-SMC · 5 Hz/.test(l)), `${legend}`);
  // The table's median and p95 are those of the group's points.
  const { quantile } = await import('../../web/js/study-labels.js');
  const group = s.runs.filter((r) => r.point['reference.frequency'] === 5 && r.point['controller.type'] === 'pid_dob').map((r) => r.metrics.e_rms);
  const row = page.locator('#study-quantiles tbody tr', { hasText: 'PID+DOB · 5 Hz' });
  const cells = await row.locator('td.num').allTextContents();
  assert.equal(Number(cells[0]), 5);
  assert.ok(Math.abs(Number(cells[1]) - quantile(group, 0.5)) <= 1e-3 * quantile(group, 0.5), `median ${cells[1]}`);
  assert.ok(Math.abs(Number(cells[2]) - quantile(group, 0.95)) <= 1e-3 * quantile(group, 0.95), `p95 ${cells[2]}`);
  // Column heads with labels and units; a warned point carries its badge.
  const heads = await page.locator('#study-runs thead th').allTextContents();
  assert.ok(heads.includes('Frequency (Hz)') && heads.some((t) => /^k.*1\/s\^2/.test(t)), `${heads}`);
  const now = await A.get(`/api/studies/${st.id}`);  // as the page read it
  const warned = now.runs.filter((r) => r.metrics && r.metrics.diagnostics && r.metrics.diagnostics.warnings.length).length;
  assert.ok(warned > 0, 'OLNN-SMC at the paper gains warns');
  assert.equal(await page.locator('#study-runs .study-diag .diag-warn').count() > 0, true);
  assert.match(await page.textContent('#study-diag-summary'), new RegExp(`${warned} of ${now.runs.length} points`));
  await shot('study-mc-groups');
  // A bad spec: the server's error stays next to the spec, naming the field; no toast.
  await go('#/study');
  await page.fill('#study-spec', JSON.stringify({ name: 'bad', base: base(), grid: { 'reference.frequency': { linspace: [1, 2] } } }));
  await page.click('#run-study');
  await page.waitForFunction(() => document.querySelector('#study-spec-error')?.textContent.length > 0);
  assert.equal(await page.getAttribute('#study-spec-error b', 'data-field'), 'grid["reference.frequency"].linspace');
  assert.match(await page.textContent('#study-spec-error'), /expected \[a, b, n\]/);
  assert.equal(await page.getAttribute('#study-spec', 'aria-invalid'), 'true');
  // Not in a toast (an earlier test's toast may still be fading out, so look for this error's).
  assert.equal(await page.locator('.toast', { hasText: 'linspace' }).count(), 0);
  assert.equal(await page.locator('.toast', { hasText: 'expected [a, b, n]' }).count(), 0);
});

test('tune view: a tiny job converges live, a long one is cancelled, the preset is in the New-experiment form', async () => {
  await go('#/tune');
  await page.waitForSelector('#tune-controller option[value="pid_dob"]', { state: 'attached' });
  await page.selectOption('#tune-controller', 'pid_dob');
  await page.fill('#tune-budget', '80');
  for (const cb of await page.locator('#tune-scenarios input').all()) await cb.setChecked((await cb.getAttribute('value')) === 'sine_10hz');
  await page.fill('#tune-name', 'e2e tuned');
  await page.click('#start-tune');
  // The convergence plot grows while it runs, then the job completes and saves its preset.
  const seen = new Set();
  const t0 = Date.now();
  while (Date.now() - t0 < 60000) {
    const n = await page.getAttribute('#tune-plot', 'data-points').catch(() => null);
    if (n) seen.add(Number(n));
    if (await page.locator('main[data-ready="tune"]').count()) break;
    await sleep(100);
  }
  await page.waitForSelector('main[data-ready="tune"]');
  const id = Number(/#\/tune\/(\d+)/.exec(page.url())[1]);
  const job = await A.get(`/api/tune/${id}`);
  assert.equal(job.status, 'completed');
  assert.ok(seen.size >= 2, `the plot updated while the job ran (point counts seen: ${[...seen]})`);
  assert.equal(Number(await page.getAttribute('#tune-plot', 'data-points')), 80);
  assert.match(await page.textContent('#tune-evaluations'), /80 \/ 80/);
  assert.match(await page.textContent('#tune-saved'), /Saved as gain preset "e2e tuned"/);
  await shot('tune-completed');

  // A long job, cancelled: the best so far is saved.
  await page.fill('#tune-budget', '5000');
  await page.fill('#tune-name', 'e2e cancelled');
  await page.click('#start-tune');
  await page.waitForFunction(() => Number(document.querySelector('#tune-plot')?.dataset.points || 0) > 0 && /#\/tune\/\d+/.test(location.hash)
    && !document.querySelector('#stop-tune').classList.contains('hidden'));
  await page.click('#stop-tune');
  await page.waitForSelector('main[data-ready="tune"]', { timeout: 30000 });
  assert.match(await page.textContent('#tune-progress'), /cancelled/);
  assert.match(await page.textContent('#tune-saved'), /Saved as gain preset "e2e cancelled"/);

  // The link opens the New-experiment form with the tuned gains selected.
  await page.goto(`${server.url}/#/tune/${id}`);
  await page.waitForSelector('main[data-ready="tune"]');
  await page.click('#tune-new-experiment');
  await page.waitForSelector('main[data-ready="new"]');
  await page.waitForSelector('#saved-preset option[value="e2e tuned"]', { state: 'attached' });
  assert.equal(await page.inputValue('#saved-preset'), 'e2e tuned');
  assert.equal(await page.inputValue('#f-controller-type'), 'pid_dob');
  const [name0, v0] = Object.entries(job.params)[0];
  assert.equal(Number(await page.inputValue(`[data-path="controller.params.${name0}"]`)), v0);
  assert.equal(await page.getAttribute('#stage-variants [data-variant="nominal"]', 'aria-pressed'), 'true');
  await shot('tune-new-experiment');

  // Gains tuned on the perturbed stage open on the perturbed stage, not the nominal one.
  const pj = await A.post('/api/tune', { controller: 'pid_dob', budget: 2, seed: 1, scenarios: ['sine_10hz'], stage: 'perturbed', name: 'e2e perturbed' });
  for (let i = 0; i < 300 && !['completed', 'failed', 'cancelled'].includes((await A.get(`/api/tune/${pj.id}`)).status); i++) await sleep(100);
  await go(`#/tune/${pj.id}`, 'tune');
  await page.click('#tune-new-experiment');
  await page.waitForSelector('main[data-ready="new"]');
  assert.equal(await page.getAttribute('#stage-variants [data-variant="perturbed"]', 'aria-pressed'), 'true', 'the job\'s stage variant is selected');
  assert.equal(await page.getAttribute('#stage-variants [data-variant="nominal"]', 'aria-pressed'), 'false');
  const sent = JSON.parse(await page.inputValue('#json-editor'));
  const perturbed = (await A.get('/api/plant')).variants.find((v) => v.id === 'perturbed');
  assert.equal(sent.backend.plant.k, perturbed.backend.plant.k, 'the experiment carries the perturbed stiffness');
});

test('compare: one Bode overlay of the runs with a frequency response; the others listed', async () => {
  const tones = Array.from({ length: 12 }, (_, k) => ({ amplitude: 0.05, frequency: (5000 * (2 * k + 1)) / 4096 }));
  const multi = await A.post('/api/runs', { name: 'e2e multisine', duration: 3, settle: 0.3, dt: 0.0002,
    reference: { type: 'multisine', offset: 5, tones }, controller: { type: 'pid_dob', params: {} } });
  const chirp = await A.post('/api/runs', { name: 'e2e chirp', duration: 3, settle: 0.3, dt: 0.0002,
    reference: { type: 'chirp', amplitude: 0.5, offset: 5, f0: 1, f1: 200, sweep_time: 3 }, controller: { type: 'asmc', params: {} } });
  const sine = await A.post('/api/runs', base({ name: 'e2e sine' }));
  for (const r of [multi, chirp, sine]) await A.waitFinished(r.id);
  await go(`#/compare?ids=${multi.id},${chirp.id},${sine.id}`, 'compare');
  assert.equal(await page.getAttribute('#compare-bode', 'data-frf-runs'), `${multi.id},${chirp.id}`);
  assert.equal(await page.locator('#compare-bode .compare-bode-chart').count(), 3, 'magnitude, phase and coherence');
  const labels = await page.locator('#compare-bode .compare-bode-chart[data-quantity="mag_db"] .u-legend .u-label').allTextContents();
  assert.ok(labels.some((l) => l.startsWith(`#${multi.id} `) && /PID/i.test(l)), `labelled by run and controller: ${labels}`);
  assert.ok(labels.some((l) => l.startsWith(`#${chirp.id} `)), `${labels}`);
  assert.match(await page.textContent(`#compare-bode-missing li[data-run="${sine.id}"]`), /no frequency response \(reference is sine/);
  await page.selectOption('#compare-bode-pair', 'xd:e');
  await page.waitForFunction(() => document.querySelectorAll('#compare-bode .compare-bode-chart').length === 3);
  await page.locator('#compare-bode').screenshot({ path: path.join(OUT, 'analysis-compare-bode.png') });
});

test('run view: a chirp run shows its Bode plot in the main column, over the excited band, phase unwrapped', async () => {
  // 10-110 Hz in 10 s (10 Hz/s): the automatic segment is 1024 samples (4.9 Hz bins, each averaged
  // over several segments, so valid); the band's lower end sits above the first bin.
  const chirp = await A.post('/api/runs', { name: 'e2e bode', duration: 10, settle: 0.5, dt: 0.0002,
    reference: { type: 'chirp', amplitude: 1, offset: 5, f0: 10, f1: 110, sweep_time: 10 }, controller: { type: 'pid_dob', params: {} } });
  await A.waitFinished(chirp.id);
  await go(`#/live/${chirp.id}`, 'live-stored');
  await page.waitForSelector('#frf .bode-chart[data-quantity="coherence"] canvas');
  assert.equal(await page.locator('#frf .bode-chart').count(), 3, 'magnitude, phase and coherence');
  // As wide as the time charts (the main column), not a sidebar.
  const frfBox = await page.locator('#frf').boundingBox();
  const chartsBox = await page.locator('#live-charts').boundingBox();
  assert.ok(frfBox.width >= chartsBox.width - 2, `Bode ${frfBox.width} px wide, charts ${chartsBox.width} px`);
  // The axis spans the excited 10-110 Hz band (widened by a third), not the estimate's 4.9 Hz..2.5 kHz.
  const xMin = Number(await page.getAttribute('#frf-plots', 'data-x-min'));
  const xMax = Number(await page.getAttribute('#frf-plots', 'data-x-max'));
  assert.ok(xMin > 7 && xMin < 10 && xMax > 110 && xMax < 150, `x range ${xMin}..${xMax}`);
  assert.match(await page.textContent('#frf-note'), /band 10–110 Hz/);
  // Tick labels are whole 1-2-5 values (no "1.017").
  const ticks = (await page.locator('#frf .bode-chart[data-quantity="mag_db"] .u-axis').first().allInnerTexts()).join(' ');
  assert.doesNotMatch(ticks, /\d\.\d{3}/, `ticks: ${ticks}`);
  // The unwrapped phase the charts draw: no jump of 180 deg or more between trusted neighbours.
  const frf = await A.get(`/api/runs/${chirp.id}/frf`);
  const { bodeView, excitedBand } = await import('../../web/js/bode-math.js');
  const view = bodeView(frf, excitedBand({ type: 'chirp', f0: 10, f1: 110 }));
  const trusted = view.phase.filter((p, i) => view.ok[i]);
  assert.ok(trusted.length > 10, `${trusted.length} trusted bins`);
  for (let i = 1; i < trusted.length; i++) assert.ok(Math.abs(trusted[i] - trusted[i - 1]) < 180, `phase step at ${i}`);
  assert.equal(Number(await page.getAttribute('#frf', 'data-trusted')), view.trustedBins);
  await page.locator('#frf').screenshot({ path: path.join(OUT, 'analysis-run-bode.png') });
  // A sine run has no such panel.
  const sine = await A.post('/api/runs', base({ name: 'e2e no bode' }));
  await A.waitFinished(sine.id);
  await go(`#/live/${sine.id}`, 'live-stored');
  assert.equal(await page.locator('#frf').count(), 0);
});

