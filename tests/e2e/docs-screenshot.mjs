// Makes the docs' screenshot web/docs/compare.png: the four controllers on the paper's 1 Hz
// sine (tuned gains where the server has them), compared at 1280 px wide.
//   PEALAB_BIN=build/pealab node tests/e2e/docs-screenshot.mjs [out.png]
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, launchBrowser, api, repoRoot } from './harness.mjs';

const out = path.resolve(process.argv[2] || path.join(repoRoot, 'web', 'docs', 'compare.png'));
const logDir = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-docs-'));
const server = await startServer({ outDir: logDir, external: false });
const browser = await launchBrowser();
try {
  const A = api(server.url);
  const ctls = await A.get('/api/controllers');
  const sine = (await A.get('/api/presets')).find((p) => p.id === 'sine_1hz').experiment;
  const ids = [];
  for (const type of ['open_loop', 'pid_dob', 'asmc', 'olnn_smc']) {
    const c = ctls.find((x) => x.type === type);
    const which = c.presets && c.presets.tuned ? 'tuned' : 'paper';
    const set = (c.presets && c.presets[which]) || {};
    const { id } = await A.post('/api/runs', { ...sine, name: `${c.label} 1 Hz (${which} gains)`, controller: { type, params: set.params || set } });
    ids.push(id);
  }
  for (const id of ids) await A.waitFinished(id);
  const page = await browser.ctx.newPage();
  await page.goto(`${server.url}/#/compare?ids=${ids.join(',')}`);
  await page.waitForSelector('main[data-ready="compare"]');
  await page.waitForTimeout(300);
  await page.screenshot({ path: out, fullPage: true });
  console.log(`wrote ${out} (runs ${ids.join(', ')})`);
} finally {
  await browser.close();
  await server.stop();
  fs.rmSync(logDir, { recursive: true, force: true });
}
