// The dashboard shell: hash routing between the views, the token dialog and the health badge.
import { get, getToken, setToken, onApiError } from './api.js';
import { toast } from './util.js';

const views = {
  new: () => import('./views/new.js'),
  live: () => import('./views/live.js'),
  runs: () => import('./views/runs.js'),
  compare: () => import('./views/compare.js'),
  suite: () => import('./views/suite.js'),
  study: () => import('./views/study.js'),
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
  const mod = await load();
  if (gen !== generation) return;
  main.dataset.view = r.name;
  cleanup = (await mod.mount(main, r)) || null;
  if (gen !== generation && cleanup) { cleanup(); cleanup = null; }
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
    health.textContent = `v${version} · ${hs.running ?? 0} running · ${hs.queued ?? 0} queued`;
  } catch {
    health.className = 'health down';
    health.textContent = 'server unreachable';
  }
}
pollHealth();
setInterval(pollHealth, 5000);

window.addEventListener('hashchange', route);
if (!location.hash) history.replaceState(null, '', '#/runs');
route();
