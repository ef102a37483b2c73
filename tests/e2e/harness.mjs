// Test harness of the browser tests: a real `pealab serve` on a free loopback port with a
// temporary database, and Debian's Chromium driven by playwright-core (no browser download).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repoRoot = path.resolve(here, '..', '..');

export const CHROMIUM_ARGS = [
  '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync',
];

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * Starts the server. PEALAB_BIN is the built binary (ctest passes $<TARGET_FILE:pealab>);
 * PEALAB_E2E_URL instead points the tests at a server that is already running.
 */
export async function startServer({ outDir, extraArgs = [], name = 'server', external = true }) {
  if (external && process.env.PEALAB_E2E_URL) return { url: process.env.PEALAB_E2E_URL.replace(/\/$/, ''), stop: async () => {} };
  const bin = process.env.PEALAB_BIN || path.join(repoRoot, 'build', 'pealab');
  if (!fs.existsSync(bin)) throw new Error(`pealab binary not found at ${bin} (set PEALAB_BIN)`);
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-e2e-db-'));
  const webRoot = process.env.PEALAB_WEB_ROOT || path.join(repoRoot, 'web');
  if (!fs.existsSync(path.join(webRoot, 'vendor', 'uPlot.esm.js'))) {
    throw new Error(`${webRoot}/vendor/uPlot.esm.js is missing: build first (make build vendors uPlot)`);
  }
  const port = await freePort();
  const args = ['serve', '--listen', `127.0.0.1:${port}`, '--db', path.join(tmp, 'e2e.db'), '--web-root', webRoot, ...extraArgs];
  const log = fs.openSync(path.join(outDir, `${name}.log`), 'w');
  const child = spawn(bin, args, { stdio: ['ignore', log, log] });
  let exited = null;
  child.on('exit', (code, sig) => { exited = { code, sig }; });
  const url = `http://127.0.0.1:${port}`;
  const t0 = Date.now();
  for (;;) {
    if (exited) throw new Error(`pealab serve exited early (${JSON.stringify(exited)}); see ${outDir}/${name}.log`);
    try {
      const r = await fetch(`${url}/api/health`);
      if (r.ok) break;
    } catch { /* not up yet */ }
    if (Date.now() - t0 > 15000) throw new Error('pealab serve did not answer /api/health within 15 s');
    await sleep(50);
  }
  return {
    url,
    args,
    tmp,
    async stop() {
      if (exited) return;
      child.kill('SIGTERM');
      for (let i = 0; i < 100 && !exited; i++) await sleep(50);
      if (!exited) child.kill('SIGKILL');
      fs.rmSync(tmp, { recursive: true, force: true });
    },
  };
}

export async function launchBrowser() {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-e2e-chromium-'));
  const ctx = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_ARGS,
    viewport: { width: 1280, height: 800 },
    acceptDownloads: true,
  });
  return {
    ctx,
    async close() {
      await ctx.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

/** JSON over HTTP from the test itself (to set up runs and check what the server stored). */
export function api(base) {
  const call = async (method, p, body) => {
    const r = await fetch(base + p, {
      method,
      headers: body ? { 'Content-Type': 'application/json' } : {},
      body: body ? JSON.stringify(body) : undefined,
    });
    const text = await r.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch { data = text; }
    if (!r.ok) {
      const e = new Error(`${method} ${p}: ${r.status} ${text}`);
      e.status = r.status;
      e.data = data;
      throw e;
    }
    return data;
  };
  return {
    get: (p) => call('GET', p),
    post: (p, b) => call('POST', p, b),
    patch: (p, b) => call('PATCH', p, b),
    async waitFinished(id, timeoutMs = 30000) {
      const t0 = Date.now();
      for (;;) {
        const r = await call('GET', `/api/runs/${id}`);
        if (!['queued', 'running'].includes(r.status)) return r;
        if (Date.now() - t0 > timeoutMs) throw new Error(`run ${id} still ${r.status} after ${timeoutMs} ms`);
        await sleep(50);
      }
    },
  };
}
