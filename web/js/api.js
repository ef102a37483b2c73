// The REST and WebSocket client of the dashboard: one place that knows URLs, the token and the
// error format of web/docs/reference/api.md ({"error", "field"} with a 4xx status).

const TOKEN_KEY = 'pealab.token';

export function getToken() {
  try { return localStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
}

export function setToken(token) {
  try {
    if (token) localStorage.setItem(TOKEN_KEY, token);
    else localStorage.removeItem(TOKEN_KEY);
  } catch { /* storage disabled: the token lives for this page only */ }
  memoryToken = token || '';
}
let memoryToken = '';
function token() { return getToken() || memoryToken; }

/** An answer of the server that was not 2xx. `field` is the JSON path at fault, when one is. */
export class ApiError extends Error {
  constructor(status, message, field) {
    super(message);
    this.status = status;
    this.field = field || null;
  }
}

const listeners = new Set();
/** Called with every ApiError (the shell shows 401s as a token prompt). */
export function onApiError(fn) { listeners.add(fn); }

function headers(extra) {
  const h = { Accept: 'application/json', ...extra };
  const t = token();
  if (t) h.Authorization = `Bearer ${t}`;
  return h;
}

export async function request(method, path, body, { signal } = {}) {
  const init = { method, headers: headers(body !== undefined ? { 'Content-Type': 'application/json' } : {}), signal };
  if (body !== undefined) init.body = JSON.stringify(body);
  let res;
  try {
    res = await fetch(path, init);
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    const err = new ApiError(0, `The server does not answer (${e.message}).`);
    listeners.forEach((fn) => fn(err));
    throw err;
  }
  if (res.status === 204) return null;
  const text = await res.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = { error: text }; }
  }
  if (!res.ok) {
    const err = new ApiError(res.status, (data && data.error) || `${res.status} ${res.statusText}`, data && data.field);
    listeners.forEach((fn) => fn(err));
    throw err;
  }
  return data;
}

export const get = (path, opts) => request('GET', path, undefined, opts);
export const post = (path, body, opts) => request('POST', path, body, opts);
export const patch = (path, body, opts) => request('PATCH', path, body, opts);
export const del = (path, opts) => request('DELETE', path, undefined, opts);

/** `?a=1&b=2` from an object, skipping empty values. */
export function query(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) {
    if (v === undefined || v === null || v === '') continue;
    q.set(k, Array.isArray(v) ? v.join(',') : String(v));
  }
  const s = q.toString();
  return s ? `?${s}` : '';
}

/** ws(s)://host/api/runs/{id}/stream with the token as a query parameter (browsers cannot set headers). */
export function streamUrl(id, params = {}) {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const t = token();
  return `${proto}//${location.host}/api/runs/${encodeURIComponent(id)}/stream${query({ ...params, token: t || undefined })}`;
}

/** Trace download URL (GETs of data are open on loopback; with a token we fetch it as a blob instead). */
export function traceUrl(id, params) {
  return `/api/runs/${encodeURIComponent(id)}/trace${query(params)}`;
}

/** Starts a download of `url` as `filename`, sending the token when one is set. */
export async function download(url, filename) {
  const a = document.createElement('a');
  a.download = filename;
  let objectUrl = null;
  if (token()) {
    const res = await fetch(url, { headers: headers() });
    if (!res.ok) {
      let msg = `${res.status} ${res.statusText}`;
      try { msg = (await res.json()).error || msg; } catch { /* not JSON */ }
      throw new ApiError(res.status, msg);
    }
    objectUrl = URL.createObjectURL(await res.blob());
    a.href = objectUrl;
  } else {
    a.href = url;
  }
  document.body.append(a);
  a.click();
  a.remove();
  if (objectUrl) setTimeout(() => URL.revokeObjectURL(objectUrl), 10000);
}

// Schemas change only with the server binary: fetch them once per page.
let schemaCache = null;
export function schemas() {
  if (!schemaCache) {
    schemaCache = Promise.all([get('/api/controllers'), get('/api/plant'), get('/api/presets'), get('/api/schema')])
      .then(([controllers, plant, presets, experiment]) => ({ controllers, plant, presets, experiment }))
      .catch((e) => { schemaCache = null; throw e; });
  }
  return schemaCache;
}
