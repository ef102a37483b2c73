// The dashboard shell: hash routing between the views, the token dialog and the health badge.
import { get, post, getToken, setToken, onApiError, schemas } from './api.js';
import { toast, setVocabulary } from './util.js';

const views = {
  new: () => import('./views/new.js'),
  live: () => import('./views/live.js'),
  runs: () => import('./views/runs.js'),
  compare: () => import('./views/compare.js'),
  suite: () => import('./views/suite.js'),
  study: () => import('./views/study.js'),
  tune: () => import('./views/tune.js'),
};

const main = document.getElementById('view');
let cleanup = null;
let generation = 0;

export function parseHash(hash = location.hash) {
  const raw = hash.replace(/^#\/?/, '');
  const [path, qs = ''] = raw.split('?');
  const parts = path.split('/').filter(Boolean).map(decodeURIComponent);
  return { name: parts[0] || 'runs', args: parts.slice(1), query: new URLSearchParams(qs) };
}

async function route() {
  const r = parseHash();
  const load = views[r.name];
  const gen = ++generation;
  if (cleanup) { try { cleanup(); } catch (e) { console.warn(e); } cleanup = null; }
  document.querySelectorAll('nav a[data-route]').forEach((a) => {
    if (a.dataset.route === r.name) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  });
  main.replaceChildren();
  delete main.dataset.ready;
  if (!load) {
    main.textContent = `No view called "${r.name}".`;
    return;
  }
  try {
    const mod = await load();
    if (gen !== generation) return;
    main.dataset.view = r.name;
    cleanup = (await mod.mount(main, r)) || null;
  } catch (e) {
    if (gen !== generation) return;
    serverDown(e, gen);
    return;
  }
  if (gen !== generation && cleanup) { cleanup(); cleanup = null; }
}

// The server is down (or restarting): say so instead of a blank page, and come back by itself.
function serverDown(err, gen) {
  main.replaceChildren();
  const box = document.createElement('section');
  box.className = 'panel server-down';
  box.id = 'server-down';
  box.setAttribute('role', 'alert');
  const h1 = document.createElement('h1');
  h1.textContent = 'The pealab server does not answer';
  const p = document.createElement('p');
  p.textContent = `${location.host} did not answer (${err && err.message ? err.message : err}). It may be stopped or restarting; this page retries every 3 s and reloads the view when the server is back.`;
  box.append(h1, p);
  main.append(box);
  main.dataset.ready = 'server-down';
  const retry = async () => {
    if (gen !== generation) return;
    try {
      const res = await fetch('/api/health', { cache: 'no-store' });
      if (res.ok) { location.reload(); return; }  // a fresh page: a failed module import is not retried
    } catch { /* still down */ }
    setTimeout(retry, 3000);
  };
  setTimeout(retry, 3000);
}

function fmtBytes(n) {
  if (!Number.isFinite(n)) return '';
  if (n < 1024 * 1024) return `${Math.max(1, Math.round(n / 1024))} kB`;
  if (n < 1024 ** 3) return `${(n / 1024 ** 2).toFixed(n < 10 * 1024 ** 2 ? 1 : 0)} MB`;
  return `${(n / 1024 ** 3).toFixed(2)} GB`;
}

// Token dialog
const dialog = document.getElementById('token-dialog');
const input = document.getElementById('token-input');
const tokenBtn = document.getElementById('token-btn');
function refreshTokenButton() {
  tokenBtn.textContent = getToken() ? 'Token ✓' : 'Token';
  tokenBtn.title = getToken() ? 'An access token is stored in this browser' : 'Enter the server\'s access token';
}
export function openTokenDialog() {
  input.value = getToken();
  if (!dialog.open) dialog.showModal();
  input.focus();
}
tokenBtn.addEventListener('click', openTokenDialog);
document.getElementById('token-cancel').addEventListener('click', () => dialog.close());
document.getElementById('token-clear').addEventListener('click', () => { setToken(''); refreshTokenButton(); dialog.close(); toast('Token forgotten'); });
document.getElementById('token-form').addEventListener('submit', () => { setToken(input.value.trim()); refreshTokenButton(); toast('Token saved'); });
refreshTokenButton();

let lastAuthPrompt = 0;
onApiError((err) => {
  if (err.status === 401 && Date.now() - lastAuthPrompt > 3000) {
    lastAuthPrompt = Date.now();
    toast('The server wants an access token for this.', 'error');
    openTokenDialog();
  }
});

// Health badge
const health = document.getElementById('health');
let version = '';
async function pollHealth() {
  if (document.hidden) return;
  try {
    if (!version) version = (await get('/api/version')).version || '';
    const hs = await get('/api/health');
    health.className = 'health ok';
    // Database size (health.storage, with the WAL): a full disk should not come as a surprise.
    const dbBytes = hs.storage ? (hs.storage.db_bytes || 0) + (hs.storage.wal_bytes || 0) : undefined;
    health.textContent = `v${version} · ${hs.running ?? 0} running · ${hs.queued ?? 0} queued${Number.isFinite(dbBytes) ? ` · db ${fmtBytes(dbBytes)}` : ''}`;
    health.dataset.dbBytes = Number.isFinite(dbBytes) ? String(dbBytes) : '';
    health.title = Number.isFinite(dbBytes) ? `server status; the database file holds ${dbBytes.toLocaleString('en-US')} bytes (Runs → Suite to delete a whole suite)` : 'server status';
  } catch {
    health.className = 'health down';
    health.textContent = 'server unreachable';
  }
}
pollHealth();
setInterval(pollHealth, 5000);

// Emergency stop: a large button in the header, shown whenever any stage is driven (a stage in
// GET /api/stages has a run_id). It takes every stage to its safe state at once and latches them:
// a banner says which stages are e-stopped until its Reset releases them (POST /api/estop/reset).
const estopBtn = document.getElementById('estop-btn');
const estopBanner = document.getElementById('estop-banner');
const estopText = document.getElementById('estop-text');
let stagesConfigured = true;
async function pollStages() {
  if (!stagesConfigured || document.hidden) return;
  try {
    const s = await get('/api/stages');
    const list = s.stages || [];
    if (!list.length) { stagesConfigured = false; estopBtn.hidden = true; estopBanner.hidden = true; return; }
    const driven = list.filter((x) => x.run_id);
    estopBtn.hidden = driven.length === 0;
    estopBtn.title = driven.length ? `Emergency stop: ${driven.map((x) => `${x.name} (run #${x.run_id})`).join(', ')} ramp to safe_u now` : estopBtn.title;
    const latched = list.filter((x) => x.estop && x.estop.latched);
    estopBanner.hidden = latched.length === 0;
    estopText.textContent = latched.length
      ? `E-stopped: ${latched.map((x) => `${x.name} (${x.estop.reason}, ${x.estop.at})`).join('; ')}. New runs on ${latched.length > 1 ? 'them' : 'it'} are refused until reset.`
      : '';
  } catch { /* health shows an unreachable server */ }
}
document.getElementById('estop-reset').addEventListener('click', async (ev) => {
  ev.target.disabled = true;
  try {
    const r = await post('/api/estop/reset', {});
    toast(`E-stop released: ${(r.stages || []).map((x) => x.stage).join(', ') || 'no stage was latched'}`, 'ok');
  } catch (e) {
    toast(`Reset refused: ${e.message}`, 'error');
  } finally {
    ev.target.disabled = false;
    pollStages();
  }
});
estopBtn.addEventListener('click', async () => {
  estopBtn.disabled = true;
  try {
    const r = await post('/api/estop', {});  // a JSON body: POSTs must say Content-Type: application/json
    toast(`Emergency stop: ${(r.stages || []).map((x) => `${x.stage}: ${x.action}`).join('; ') || 'no stage'}`, 'error');
  } catch (e) {
    toast(`Emergency stop failed: ${e.message}`, 'error');
  } finally {
    estopBtn.disabled = false;
    pollStages();
  }
});
/** Views call this after starting a stage run, so the button shows at once. */
export function refreshStages() { stagesConfigured = true; pollStages(); }
pollStages();
setInterval(pollStages, 1000);

window.addEventListener('hashchange', route);
if (!location.hash) history.replaceState(null, '', '#/runs');
// Labels, orders and units come from the server: load them before the first view.
schemas().then(setVocabulary).catch(() => {}).finally(route);
