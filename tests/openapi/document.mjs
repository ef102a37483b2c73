// Fetches the OpenAPI document a real `pealab serve` serves (PEALAB_BIN; a temporary database,
// a free loopback port), or reads PEALAB_OPENAPI_FILE when set.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

export async function servedDocument() {
  if (process.env.PEALAB_OPENAPI_FILE) return JSON.parse(fs.readFileSync(process.env.PEALAB_OPENAPI_FILE, 'utf8'));
  const bin = process.env.PEALAB_BIN;
  if (!bin || !fs.existsSync(bin)) throw new Error(`pealab binary not found at '${bin}' (set PEALAB_BIN)`);
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-openapi-'));
  const child = spawn(bin, ['serve', '--listen', '127.0.0.1:0', '--db', path.join(tmp, 'openapi.db'), '--workers', '1'],
                      { stdio: ['ignore', 'pipe', 'inherit'] });
  try {
    const url = await new Promise((resolve, reject) => {
      let seen = '';
      const timer = setTimeout(() => reject(new Error('pealab serve did not start within 20 s')), 20000);
      child.stdout.on('data', (chunk) => {
        seen += chunk.toString();
        const m = seen.match(/listening on (http:\/\/127\.0\.0\.1:\d+)/);
        if (m) { clearTimeout(timer); resolve(m[1]); }
      });
      child.on('exit', (code) => reject(new Error(`pealab serve exited (${code}) before listening`)));
    });
    const r = await fetch(`${url}/api/openapi.json`);
    if (r.status !== 200) throw new Error(`GET /api/openapi.json: ${r.status}`);
    return await r.json();
  } finally {
    child.kill('SIGTERM');
    await new Promise((resolve) => (child.exitCode !== null ? resolve() : child.on('exit', resolve)));
    fs.rmSync(tmp, { recursive: true, force: true });
  }
}
