// Browser tests of the dashboard against a real `pealab serve` (see harness.mjs). Run by ctest:
//   PEALAB_BIN=build/pealab PEALAB_E2E_OUT=build/e2e-screenshots node --test tests/e2e/
// Screenshots of every view go to PEALAB_E2E_OUT; the compare view's load time is printed.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, launchBrowser, api, repoRoot } from './harness.mjs';

const OUT = path.resolve(process.env.PEALAB_E2E_OUT || path.join(repoRoot, 'build', 'e2e-screenshots'));
fs.mkdirSync(OUT, { recursive: true });
fs.writeFileSync(path.join(OUT, 'timings.txt'), '');

let server, browser, page, A;
const problems = []; // console errors and page errors that no test expected
let expected = []; // regexes of console errors the current test provokes on purpose (e.g. a 400)

function log(...args) { console.log('   ', ...args); }

async function shot(name, opts = {}) {
  const file = path.join(OUT, `${name}.png`);
  await page.screenshot({ path: file, fullPage: opts.fullPage !== false });
  // Every view we photograph must not leak a JavaScript placeholder into the page text.
  const text = await page.evaluate(() => document.body.innerText);
  const leak = /(^|[^\w.])(null|undefined|NaN|\[object Object\])($|[^\w])/m.exec(text);
  assert.equal(leak, null, `view "${name}" shows "${leak && leak[2]}" near: ${leak && text.slice(Math.max(0, leak.index - 60), leak.index + 60)}`);
  return file;
}

async function go(hash, ready) {
  await page.goto(`${server.url}/${hash}`);
  if (ready) await page.waitForSelector(`main[data-ready="${ready}"]`, { timeout: 20000 });
}

function watch(p) {
  p.on('console', (m) => {
    if (m.type() !== 'error') return;
    const text = m.text();
    if (expected.some((re) => re.test(text))) return;
    problems.push(`console: ${text}`);
  });
  p.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
}

const SINE_1HZ = (controller, extra = {}) => ({
  name: `e2e ${controller} 1 Hz`, scenario: 'sine_1hz', duration: 10, settle: 1, dt: 0.0002,
  reference: { type: 'sine', amplitude: 2, frequency: 1, offset: 5 },
  controller: { type: controller, params: {} }, metrics: { from: 9, to: 10 }, ...extra,
});

before(async () => {
  server = await startServer({ outDir: OUT });
  A = api(server.url);
  browser = await launchBrowser();
  page = await browser.ctx.newPage();
  page.setDefaultTimeout(15000);
  watch(page);
  log(`server ${server.url}, screenshots in ${OUT}`);
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('new experiment: a bad value is flagged before sending; a server field error shows next to its field', async () => {
  await go('#/new', 'new');
  const controllers = await A.get('/api/controllers');
  const ctl = controllers.find((c) => c.type === 'pid_dob') || controllers.find((c) => (c.params || []).length);
  await page.selectOption('#f-controller-type', ctl.type);
  const p = ctl.params.find((x) => Number.isFinite(x.max) && x.max < 1e300) || ctl.params[0];
  const path1 = `controller.params.${p.name}`;
  const input = page.locator(`[data-path="${path1}"]`);
  let posted = 0;
  const onReq = (r) => { if (r.method() === 'POST' && r.url().endsWith('/api/runs')) posted += 1; };
  page.on('request', onReq);
  await input.fill(String(p.max * 10 + 1));
  await page.click('#start-run');
  const clientErr = page.locator(`[data-field="${path1}"] .error`);
  await clientErr.waitFor({ state: 'visible' });
  assert.match(await clientErr.textContent(), /out of range/);
  assert.equal(await input.getAttribute('aria-invalid'), 'true');
  assert.equal(posted, 0, 'an invalid form must not be sent');
  await shot('new-client-error', { fullPage: false });

  // Valid for the form, refused by the server: samples x channels beyond the server's limit.
  await input.fill(String(p.default));
  await page.fill('[data-path="duration"]', '90000'); // the metrics window follows the duration
  expected = [/status of 400/];
  const resP = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.click('#start-run');
  const res = await resP;
  assert.equal(res.status(), 400);
  const body = await res.json();
  assert.ok(body.field, `the server names the field: ${JSON.stringify(body)}`);
  const serverErr = page.locator(`[data-field="${body.field}"] .error`);
  await serverErr.waitFor({ state: 'visible' });
  const shown = (await serverErr.textContent()).trim();
  assert.ok(shown.length > 10 && body.error.endsWith(shown), `"${shown}" is the server's "${body.error}"`);
  log(`server field error: ${body.field}: ${body.error}`);
  await page.locator(`[data-field="${body.field}"]`).scrollIntoViewIfNeeded();
  await shot('new-server-error', { fullPage: false });
  page.off('request', onReq);
  await page.waitForTimeout(100);
  expected = [];
});

test('new experiment: the stage-variant buttons set every field of the variant', async () => {
  await go('#/new', 'new');
  const plant = await A.get('/api/plant');
  const real = plant.variants.find((v) => v.id === 'realistic');
  assert.ok(real, 'GET /api/plant lists the realistic stage');
  await page.click('#stage-variants [data-variant="realistic"]');
  assert.equal(await page.locator('#stage-variants [data-variant="realistic"]').getAttribute('aria-pressed'), 'true');
  assert.equal(Number(await page.inputValue('[data-path="backend.delay_samples"]')), real.backend.delay_samples);
  assert.equal(Number(await page.inputValue('[data-path="backend.noise_std"]')), real.backend.noise_std);
  assert.equal(Number(await page.inputValue('[data-path="backend.resonance.freq_hz"]')), real.backend.resonance.freq_hz);
  assert.equal(Number(await page.inputValue('[data-path="backend.plant.b"]')), real.backend.plant.b);
  await page.click('#stage-variants [data-variant="nominal"]');
  assert.equal(Number(await page.inputValue('[data-path="backend.delay_samples"]')), 0);
  assert.equal(Number(await page.inputValue('[data-path="backend.resonance.freq_hz"]')), 0);
  assert.equal(Number(await page.inputValue('[data-path="backend.plant.b"]')), plant.defaults.b);
});

let liveId = null;
test('start a preset run (realtime) and see the live chart receive points', async () => {
  await go('#/new', 'new');
  const presets = await A.get('/api/presets');
  const preset = presets.find((x) => x.id === 'sine_1hz') || presets[0];
  await page.click(`button.preset[data-preset="${preset.id}"]`);
  await page.selectOption('#f-controller-type', 'pid_dob');
  await page.check('input[name="pace"][value="realtime"]');
  await page.click('#start-run');
  await page.waitForURL(/#\/live\/\d+/);
  liveId = Number(/#\/live\/(\d+)/.exec(page.url())[1]);
  await page.waitForFunction(() => Number(document.querySelector('#live-charts')?.dataset.points || 0) > 2000, null, { timeout: 15000 });
  const pts = await page.locator('#live-charts').getAttribute('data-points');
  log(`run ${liveId}: ${pts} samples in the browser`);
  // The uPlot canvases are drawn (a non-blank pixel count is a cheap proof).
  const painted = await page.evaluate(() => {
    const c = document.querySelector('[data-chart="pos"] canvas');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && (d[i] < 200 || d[i + 2] < 200)) n++;
    return n;
  });
  assert.ok(painted > 500, `the position chart has lines (${painted} dark pixels)`);
});

test('tune a gain during the realtime run: marker on the chart and the event stored', async () => {
  assert.ok(liveId, 'needs the realtime run of the previous test');
  await page.waitForSelector('#tune:not(.hidden) input.num-input:not([disabled])', { timeout: 10000 });
  const ctl = (await A.get('/api/controllers')).find((c) => c.type === 'pid_dob');
  const p = ctl.params.find((x) => x.name === 'kp') || ctl.params[0];
  const cur = Number(await page.locator(`#tune input.num-input[data-param="${p.name}"]`).inputValue());
  const next = Math.min(p.max, Math.max(p.min, Number((cur * 1.25 || 0.1).toPrecision(4))));
  const field = page.locator(`#tune input.num-input[data-param="${p.name}"]`);
  await field.fill(String(next));
  await field.press('Enter');
  await page.waitForSelector('#events tr[data-kind="param"]', { timeout: 5000 });
  await page.waitForFunction(() => Number(document.querySelector('#live-charts').dataset.markers) >= 1);
  await page.waitForTimeout(300);
  await shot('live', { fullPage: true });
  const detail = await A.get(`/api/runs/${liveId}`);
  const ev = (detail.events || []).find((e) => e.kind === 'param' && e.payload && e.payload.name === p.name);
  assert.ok(ev, `GET /api/runs/${liveId} lists the param event: ${JSON.stringify(detail.events)}`);
  assert.equal(Number(ev.payload.value), next);
  assert.ok(Number.isFinite(ev.t), 'the event carries the run time');
  log(`${p.name}: ${cur} -> ${next} at t = ${ev.t} s`);
  await page.waitForSelector('main[data-final]', { timeout: 20000 });
  await shot('live-final', { fullPage: true });
});

test('live view with 10 s of 5 kHz data in view: frame timing (printed, not asserted)', async () => {
  const { id } = await A.post('/api/runs', { ...SINE_1HZ('pid_dob'), duration: 10.5, settle: 0.2, metrics: { from: 9.5, to: 10.5 }, pace: 'realtime', name: 'e2e smoothness' });
  await go(`#/live/${id}`);
  await page.waitForFunction(() => Number(document.querySelector('#live-charts')?.dataset.points || 0) >= 50000, null, { timeout: 25000 });
  await page.waitForTimeout(1500); // ~45 frames with the full 10 s window in view
  const d = await page.locator('#live-charts').evaluate((el) => ({ ...el.dataset }));
  const series = await page.locator('#live-charts .uplot').count();
  const line = `live view, 10 s window of 5 kHz (${d.points} samples stored, ${series} charts): render p50 ${d.renderP50} ms, p95 ${d.renderP95} ms per update; ${d.fps} frames/s received; animation-frame interval p95 ${d.rafP95} ms; dropped ${d.dropped}, gaps ${d.gaps}`;
  log(line);
  console.log(`# ${line}`);
  fs.appendFileSync(path.join(OUT, 'timings.txt'), `${line}\n`);
  await shot('live-10s', { fullPage: false });
  await A.post(`/api/runs/${id}/stop`).catch(() => {}); // it may have finished already
  await A.waitFinished(id);
});

test('dropped frames are shown, not bridged: a gap in from_step becomes a shaded gap and a count', async () => {
  // Stand in for a slow client: between the server and the page, swallow frames 10..19 and
  // report them in `dropped`, as the server does for a viewer that cannot keep up.
  const p3 = await browser.ctx.newPage();
  const own = [];
  p3.on('pageerror', (e) => own.push(e.message));
  let swallowed = 0;
  await p3.routeWebSocket(/\/api\/runs\/\d+\/stream/, (ws) => {
    const srv = ws.connectToServer();
    srv.onMessage((m) => {
      const msg = JSON.parse(m);
      if (msg.type === 'frame') {
        if (msg.seq >= 10 && msg.seq < 20) { swallowed += 1; return; }
        msg.dropped = (msg.dropped || 0) + swallowed;
        ws.send(JSON.stringify(msg));
        return;
      }
      ws.send(m);
    });
    ws.onMessage((m) => srv.send(m));
  });
  try {
    const { id } = await A.post('/api/runs', { ...SINE_1HZ('pid_dob'), duration: 2, settle: 0.2, metrics: { from: 1, to: 2 }, pace: 'realtime', name: 'e2e slow viewer' });
    await p3.goto(`${server.url}/#/live/${id}`);
    await p3.waitForSelector('main[data-final]', { timeout: 20000 });
    await p3.waitForTimeout(400);
    const d = await p3.locator('#live-charts').evaluate((el) => ({ ...el.dataset }));
    assert.equal(swallowed, 10);
    assert.equal(Number(d.dropped), 10, 'the count the server reports is shown');
    assert.equal(Number(d.gaps), 1, 'one gap where the frames are missing');
    assert.match(await p3.locator('.live-toolbar .stat.warn').textContent(), /dropped 10 \(1 gap\)/);
    await p3.screenshot({ path: path.join(OUT, 'live-dropped.png') });
    assert.deepEqual(own, []);
  } finally {
    await p3.close();
  }
});

let fastIds = [];
test('runs table: sorted, filtered, and the selection goes to compare', async () => {
  const ctls = ['open_loop', 'pid_dob', 'olnn_smc'];
  const created = await Promise.all(ctls.map((c) => A.post('/api/runs', { ...SINE_1HZ(c), pace: 'fast' })));
  fastIds = created.map((c) => c.id);
  const done = await Promise.all(fastIds.map((id) => A.waitFinished(id)));
  for (const d of done) assert.equal(d.status, 'completed', `run ${d.id}: ${d.status} ${d.error || ''}`);
  await go('#/runs', 'runs');
  await page.waitForSelector(`#runs-table tr[data-id="${fastIds[2]}"]`);
  const n = await page.locator('#runs-table tbody tr[data-id]').count();
  assert.ok(n >= 4, `at least the 4 runs of these tests (${n})`);
  // Sort by e_rms, smallest first.
  await page.click('#runs-table button.sort[data-sort="e_rms"]');
  await page.waitForFunction(() => document.querySelector('#runs-table th[aria-sort="ascending"] button[data-sort="e_rms"]'));
  await page.waitForTimeout(200);
  const vals = await page.$$eval('#runs-table tbody tr[data-id] td[data-metric="e_rms"]', (tds) => tds.map((t) => Number(t.textContent)).filter(Number.isFinite));
  assert.deepEqual(vals, [...vals].sort((a, b) => a - b), `ascending e_rms: ${vals}`);
  // Filter by controller.
  await page.selectOption('select[aria-label="Controller"]', 'olnn_smc');
  await page.waitForFunction(() => [...document.querySelectorAll('#runs-table tbody tr[data-id] td:nth-child(4)')].every((td) => td.textContent === 'OLNN-SMC'));
  await page.selectOption('select[aria-label="Controller"]', '');
  await page.waitForFunction((id) => document.querySelector(`#runs-table tr[data-id="${id}"]`), fastIds[0]);
  await shot('runs', { fullPage: false });
});

test('download a trace as CSV from the runs table', async () => {
  const id = fastIds[1];
  const [dl] = await Promise.all([
    page.waitForEvent('download'),
    page.click(`#runs-table tr[data-id="${id}"] button[data-action="csv"]`),
  ]);
  const file = path.join(OUT, `run-${id}.csv`);
  await dl.saveAs(file);
  const text = fs.readFileSync(file, 'utf8');
  const lines = text.trim().split(/\r?\n/).filter((l) => !l.startsWith('#'));  // comment header: run, units, config
  const header = lines[0].split(',').map((s) => s.trim().replace(/"/g, ''));
  assert.ok(header.includes('t') && header.includes('x') && header.includes('xd'), `CSV header: ${lines[0]}`);
  assert.ok(lines.length > 50000, `the full 11 s at 5 kHz (${lines.length - 1} rows)`);
  log(`CSV of run ${id}: ${lines.length - 1} rows, columns ${header.join(' ')}`);
});

test('rerun a stored run with the same config, then delete the copy', async () => {
  const src = fastIds[0];
  await go('#/runs', 'runs');
  const before = (await A.get('/api/runs?limit=500')).total;
  const resP = page.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
  await page.click(`#runs-table tr[data-id="${src}"] button:has-text("Rerun")`);
  const created = await (await resP).json();
  const copy = await A.waitFinished(created.id);
  const orig = await A.get(`/api/runs/${src}`);
  assert.deepEqual(copy.config, orig.config, 'the rerun has the same canonical config');
  assert.equal(copy.metrics.e_rms, orig.metrics.e_rms, 'same config and seed, same result');
  await page.waitForSelector(`#runs-table tr[data-id="${created.id}"]`);
  page.once('dialog', (d) => d.accept());
  await page.click(`#runs-table tr[data-id="${created.id}"] button:has-text("Delete")`);
  await page.waitForSelector(`#runs-table tr[data-id="${created.id}"]`, { state: 'detached' });
  assert.equal((await A.get('/api/runs?limit=500')).total, before);
});

test('compare two runs and read their metrics from the table', async () => {
  const [a, b] = [fastIds[1], fastIds[2]];
  await go('#/runs', 'runs');
  await page.check(`#runs-table tr[data-id="${a}"] input[type="checkbox"]`);
  await page.check(`#runs-table tr[data-id="${b}"] input[type="checkbox"]`);
  await page.click('#compare-selected');
  await page.waitForSelector('main[data-ready="compare"]', { timeout: 20000 });
  for (const id of [a, b]) {
    const d = await A.get(`/api/runs/${id}`);
    for (const m of ['e_rl', 'e_rms', 'e_max']) {
      const cell = page.locator(`#metrics-table td[data-run="${id}"][data-metric="${m}"]`);
      const shown = (await cell.evaluate((td) => td.firstChild.textContent)).trim();
      // 4 decimals as Table 2 prints them, 3 significant digits below 0.01.
      const v = d.metrics[m];
      const want = Math.abs(v) < 0.01 ? Number(v.toPrecision(3)) : Number(v.toFixed(4));
      assert.equal(Number(shown), want, `run ${id} ${m}: table ${shown}, server ${v}`);
    }
    log(`run ${id} (${d.controller}): e_RL ${d.metrics.e_rl.toFixed(4)} %, e_rms ${d.metrics.e_rms.toFixed(4)} um`);
  }
  // Zooming re-fetches that window from the server.
  const box = await page.locator('#view .chart').first().locator('.u-over').boundingBox();
  const req = page.waitForRequest((r) => r.url().includes('/api/compare') && r.url().includes('from='));
  await page.mouse.move(box.x + box.width * 0.55, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.6, box.y + box.height / 2, { steps: 5 });
  await page.mouse.up();
  await req;
  await page.waitForFunction(() => document.querySelector('main').dataset.traceWindow !== 'all');
  await page.dblclick('#view .chart .u-over');
  await page.waitForFunction(() => document.querySelector('main').dataset.traceWindow === 'all');
  // Reset the selection of the runs table for later tests.
  await page.evaluate(() => { location.hash = '#/runs'; });
  await page.waitForSelector('main[data-ready="runs"]');
  await page.click('text=Clear selection');
});

test('compare view of three 10 s runs: page load (printed, not asserted)', async () => {
  const url = `#/compare?ids=${fastIds.join(',')}`;
  const times = [];
  for (let i = 0; i < 3; i++) {
    await page.goto('about:blank');
    const t0 = Date.now();
    await page.goto(`${server.url}/${url}`);
    await page.waitForSelector('main[data-ready="compare"]', { timeout: 20000 });
    const wall = Date.now() - t0;
    const inPage = await page.evaluate(() => performance.now());
    times.push({ wall, inPage: Math.round(inPage), view: Number(await page.locator('main').getAttribute('data-load-ms')) });
  }
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `no horizontal scroll at 1280x800 (${overflow} px)`);
  for (const t of times) log(`compare view of three 10 s runs: ${t.wall} ms from navigation to ready (page clock ${t.inPage} ms; view's own fetch+render ${t.view.toFixed(0)} ms)`);
  const line = `compare page load (3 x 10 s runs, 1280x800): first ${times[0].wall} ms, median ${[...times].map((t) => t.wall).sort((x, y) => x - y)[1]} ms (navigation to all charts and tables drawn)`;
  console.log(`# ${line}`);
  fs.appendFileSync(path.join(OUT, 'timings.txt'), `${line}\n${times.map((t) => JSON.stringify(t)).join('\n')}\n`);
  await page.waitForTimeout(200);
  await shot('compare');
});

test('paper suite: one button, progress, Table 2 with the paper beside ours, claims with verdicts', async (t) => {
  await go('#/suite');
  await page.waitForSelector('#run-suite');
  await page.selectOption('#suite-gains', 'paper');
  const t0 = Date.now();
  const resP = page.waitForResponse((r) => r.url().endsWith('/api/suites/paper') && r.request().method() === 'POST');
  await page.click('#run-suite');
  const res = await resP;
  assert.equal(res.status(), 201, `POST /api/suites/paper: ${res.status()} ${await res.text()}`);
  await page.waitForSelector('main[data-ready="suite"]', { timeout: 90000 });
  log(`suite finished in the browser after ${Date.now() - t0} ms`);
  const cells = await page.locator('table.table2 td[data-metric]').count();
  assert.ok(cells >= 9, `Table 2 cells (${cells})`);
  const paperCells = await page.locator('table.table2 td.paper').allTextContents();
  assert.ok(paperCells.includes('7.4'), 'the paper\'s OLNN-SMC 10 Hz e_rms (0.0074 um) is shown in nm');
  // Values in nm, the stage in every table's heading, one collapsible block per gain set and
  // per stage table: the page opens short, nominal open, the other stages folded.
  assert.ok((await page.locator('table.table2 th').allTextContents()).some((t) => /e_rms \(nm\)|\(nm\)/.test(t)), 'um metrics shown in nm');
  for (const v of ['nominal', 'perturbed', 'realistic']) {
    const head = await page.locator(`details.suite-table[data-variant="${v}"] > summary`).first().textContent();
    assert.match(head, new RegExp(`${v} stage`), `heading names the stage: ${head}`);
  }
  assert.equal(await page.locator('details.suite-table[data-variant="nominal"]').first().getAttribute('open'), '');
  assert.equal(await page.locator('details.suite-table[data-variant="perturbed"]').first().getAttribute('open'), null);
  const folded = await page.evaluate(() => document.documentElement.scrollHeight);
  await page.locator('details.suite-table[data-variant="perturbed"] > summary').first().click();
  assert.ok(await page.locator('table.table2-perturbed').first().isVisible(), 'a folded stage opens on a click');
  const ourCell = await page.locator('table.table2 td[data-metric="e_rms"][data-controller="pid_dob"][data-scenario="sine_1hz"]').textContent();
  const row = (await A.get(`/api/suites/${(await page.evaluate(() => location.hash)).split('/').pop()}`)).rows
    .find((r) => r.controller === 'pid_dob' && r.scenario === 'sine_1hz' && r.variant === 'nominal');
  assert.equal(Number(ourCell), Number((row.metrics.e_rms * 1e3).toPrecision(3)), `cell ${ourCell} nm for ${row.metrics.e_rms} um`);
  log(`suite page height ${folded} px folded`);
  const claims = await page.locator('#suite-claims .claim').count();
  assert.ok(claims >= 1, `claims listed (${claims})`);
  // Three stages: nominal against the paper, perturbed and realistic against nominal.
  for (const v of ['perturbed', 'realistic']) {
    const n = await page.locator(`table.table2-${v} td[data-stage="${v}"]`).count();
    assert.ok(n >= 9, `${v} stage cells (${n})`);
  }
  // The hybrid e_max in two windows; the paper's number beside the after-the-step reading only.
  // (each window has its measured e_max row and its true e_max row; the paper's number is measured)
  for (const w of ['whole', 'after_step']) {
    assert.equal(await page.locator(`table.table2 tr[data-window="${w}"][data-metric="e_max"]`).count(), 1, `hybrid row ${w}`);
    assert.equal(await page.locator(`table.table2 tr[data-window="${w}"][data-metric="e_max_true"]`).count(), 1, `hybrid true row ${w}`);
  }
  const pidPaper = (w) => page.locator(`table.table2 tr[data-window="${w}"][data-metric="e_max"] td[data-controller="pid_dob"] + td.paper`).textContent();
  assert.equal(await pidPaper('after_step'), '427.7');
  assert.equal(await pidPaper('whole'), '—');
  // Claims say whose they are: the robustness checks are pealab's.
  assert.equal(await page.locator('#suite-claims .claim[data-claim="ranking_robust"]').getAttribute('data-origin'), 'pealab');
  assert.equal(await page.locator('#suite-claims .claim[data-claim="ranking_realistic"]').getAttribute('data-origin'), 'pealab');
  assert.equal(await page.locator('#suite-claims .claim[data-claim="erl_below_5pct"]').getAttribute('data-origin'), 'paper');
  await shot('suite');
});

test('narrow window and keyboard: views fit, navigation is reachable by Tab', async () => {
  await page.setViewportSize({ width: 420, height: 800 });
  await go('#/runs', 'runs');
  await shot('runs-narrow', { fullPage: false });
  await go(`#/live/${fastIds[2]}`);
  await page.waitForSelector('main[data-final]', { timeout: 20000 });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `no horizontal scroll on the live view at 420 px (${overflow} px)`);
  await shot('live-narrow');
  await page.setViewportSize({ width: 1280, height: 800 });
  await go('#/runs', 'runs');
  await page.reload();
  await page.waitForSelector('main[data-ready="runs"]');
  await page.keyboard.press('Tab'); // skip link
  await page.keyboard.press('Tab'); // brand
  await page.keyboard.press('Tab'); // first nav link
  assert.equal(await page.evaluate(() => document.activeElement.textContent), 'New experiment');
  await page.keyboard.press('Enter');
  await page.waitForSelector('main[data-ready="new"]');
  await shot('new');
});

test('with --token-file: the UI asks for the token, stores it, and sends it (REST and WebSocket)', async () => {
  const tokenDir = fs.mkdtempSync(path.join(OUT, 'token-'));
  const tokenFile = path.join(tokenDir, 'token');
  const token = 'e2e-secret-token-0123456789';
  fs.writeFileSync(tokenFile, `${token}\n`, { mode: 0o600 });  // pealab serve refuses a token file others can read
  const secured = await startServer({ outDir: OUT, extraArgs: ['--token-file', tokenFile], name: 'server-token', external: false });
  const p2 = await browser.ctx.newPage();
  const own = [];
  p2.on('console', (m) => { if (m.type() === 'error' && !/status of 401/.test(m.text())) own.push(m.text()); });
  p2.on('pageerror', (e) => own.push(e.message));
  try {
    await p2.goto(`${secured.url}/#/new`);
    await p2.waitForSelector('main[data-ready="new"]');
    await p2.evaluate(() => localStorage.removeItem('pealab.token'));
    const presets = await api(secured.url).get('/api/presets');
    await p2.click(`button.preset[data-preset="${(presets.find((x) => x.id === 'sine_1hz') || presets[0]).id}"]`);
    const first = p2.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
    await p2.click('#start-run');
    assert.equal((await first).status(), 401, 'without the token the server refuses');
    await p2.waitForSelector('#token-dialog[open]');
    await p2.fill('#token-input', token);
    await p2.click('#token-save');
    assert.equal(await p2.evaluate(() => localStorage.getItem('pealab.token')), token);
    const second = p2.waitForResponse((r) => r.url().endsWith('/api/runs') && r.request().method() === 'POST');
    await p2.click('#start-run');
    const res = await second;
    assert.equal(res.status(), 201);
    assert.equal(res.request().headers().authorization, `Bearer ${token}`);
    await p2.waitForURL(/#\/live\/\d+/);
    // The stream carries ?token= and delivers samples.
    await p2.waitForFunction(() => Number(document.querySelector('#live-charts')?.dataset.points || 0) > 1000, null, { timeout: 15000 });
    await p2.waitForSelector('main[data-final]', { timeout: 20000 });
    assert.deepEqual(own, []);
  } finally {
    await p2.close();
    await secured.stop();
    fs.rmSync(tokenDir, { recursive: true, force: true });
  }
});

test('no console errors or page errors during the tests', () => {
  assert.deepEqual(problems, []);
});
