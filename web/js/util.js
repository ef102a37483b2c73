// Small helpers shared by the views: DOM building, number and date formatting, labels.
import { setPaper } from './paper.js';

/** h('div.cls#id', {attrs, on: {click}}, ...children): a tiny hyperscript. */
export function h(spec, attrs, ...children) {
  if (attrs === null || typeof attrs !== 'object' || attrs instanceof Node || Array.isArray(attrs)) {
    if (attrs !== undefined && attrs !== null) children.unshift(attrs);
    attrs = {};
  }
  const m = /^([a-z0-9-]+)?((?:[.#][\w-]+)*)$/i.exec(spec);
  const el = document.createElement((m && m[1]) || 'div');
  if (m && m[2]) {
    for (const part of m[2].match(/[.#][\w-]+/g)) {
      if (part[0] === '.') el.classList.add(part.slice(1));
      else el.id = part.slice(1);
    }
  }
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'on') for (const [ev, fn] of Object.entries(v)) el.addEventListener(ev, fn);
    else if (k === 'class') el.className += (el.className ? ' ' : '') + v;
    else if (k === 'style' && typeof v === 'object') Object.assign(el.style, v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k in el && typeof v !== 'string') el[k] = v;
    else if (k === 'value' || k === 'checked' || k === 'disabled' || k === 'selected') el[k] = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    if (Array.isArray(c)) append(el, c);
    else el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
}

export function clear(el) { while (el.firstChild) el.firstChild.remove(); return el; }

/** A number with `digits` significant digits, or an em dash for null/NaN. */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined || typeof v !== 'number' || !Number.isFinite(v)) return '—';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e6 || a < 1e-4) return v.toExponential(Math.max(0, digits - 1));
  return Number(v.toPrecision(digits)).toString();
}

/**
 * Table 2 style: 4 decimals as the paper prints them, but 3 significant digits below 0.01 so a
 * nanometre-level e_rms does not collapse to 0.0002.
 */
export function fixed(v, decimals = 4) {
  if (v === null || v === undefined || typeof v !== 'number' || !Number.isFinite(v)) return '—';
  if (v !== 0 && Math.abs(v) < 0.01) return v.toPrecision(3);
  return v.toFixed(decimals);
}

export function fmtDate(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return iso;
  const pad = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
}

export function fmtDuration(s) {
  if (!Number.isFinite(s)) return '—';
  if (s < 1) return `${Math.round(s * 1000)} ms`;
  if (s < 120) return `${s.toFixed(1)} s`;
  return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
}

// Labels and orders come from the server (GET /api/controllers, /api/presets), filled once by
// setVocabulary() before the first view mounts; nothing here lists controllers or scenarios.
export const CONTROLLER_LABELS = {};
export const controllerLabel = (t) => CONTROLLER_LABELS[t] || t || '—';
/** The registry's order (Table 2's columns first, then any added controller). */
export const CONTROLLER_ORDER = [];
export const SCENARIO_LABELS = {};
export const scenarioLabel = (s) => SCENARIO_LABELS[s] || s || '—';
export const SCENARIO_ORDER = [];

/** Fills the labels and orders above from the schemas the server serves (api.js schemas()). */
export function setVocabulary(sch) {
  CONTROLLER_ORDER.length = 0;
  for (const c of (sch && sch.controllers) || []) { CONTROLLER_LABELS[c.type] = c.label || c.type; CONTROLLER_ORDER.push(c.type); }
  SCENARIO_ORDER.length = 0;
  for (const p of (sch && sch.presets) || []) { SCENARIO_LABELS[p.id] = p.label || p.title || p.id; SCENARIO_ORDER.push(p.id); }
  STATUSES.length = 0;
  for (const set of [FINISHED, ACTIVE, BAD]) set.clear();
  const ex = (sch && sch.experiment) || {};
  for (const st of ex.statuses || []) STATUSES.push(st);
  for (const st of ex.finished_statuses || []) FINISHED.add(st);
  for (const st of ex.active_statuses || []) ACTIVE.add(st);
  for (const st of ex.bad_statuses || []) BAD.add(st);
  setPaper(sch && sch.experiment);
}

/**
 * Every run status; those a run ends in; those of a run still queued or running; and those of a
 * run that went wrong (GET /api/schema, declared once by the server; filled by setVocabulary).
 */
export const STATUSES = [];
export const FINISHED = new Set();
export const ACTIVE = new Set();
export const BAD = new Set();

export function statusBadge(status) {
  return h(`span.badge.status-${status || 'unknown'}`, status || 'unknown');
}

/** Colours of compared runs (Okabe-Ito, distinguishable by colour-blind readers). */
export const RUN_COLORS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9'];

export function debounce(fn, ms) {
  let t = null;
  const d = (...args) => { clearTimeout(t); t = setTimeout(() => fn(...args), ms); };
  d.cancel = () => clearTimeout(t);
  return d;
}

/** A short, screen-reader-announced message at the bottom of the window. */
export function toast(message, kind = 'info', ms = 4000) {
  const box = document.getElementById('toasts');
  if (!box) return;
  const el = h(`div.toast.toast-${kind}`, { role: kind === 'error' ? 'alert' : 'status' }, message);
  box.append(el);
  setTimeout(() => el.remove(), ms);
}

/** Flattens {a: {b: 1}, c: [{d: 2}]} to {"a.b": 1, "c[0].d": 2} (the server's field-path syntax). */
export function flatten(obj, prefix = '', out = {}) {
  if (Array.isArray(obj)) {
    if (obj.length === 0) out[prefix] = '[]';
    else if (obj.length > 64 && obj.every((v) => typeof v === 'number')) out[prefix] = `[${obj.length} numbers]`;
    else obj.forEach((v, i) => flatten(v, `${prefix}[${i}]`, out));
  } else if (obj && typeof obj === 'object') {
    const keys = Object.keys(obj);
    if (keys.length === 0) out[prefix] = '{}';
    for (const k of keys) flatten(obj[k], prefix ? `${prefix}.${k}` : k, out);
  } else {
    out[prefix] = obj;
  }
  return out;
}

export function runLabel(run) {
  return `#${run.id} ${controllerLabel(run.controller)}`;
}
