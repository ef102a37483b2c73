// Behaviour around the New-experiment form (new.js keeps its field tables): an editable
// Experiment JSON panel (paste, or load a file, including `pealab tune --out` output), the
// server's opinion of the config as it is edited (POST /api/validate: a dropped scenario tag,
// a reference above Nyquist or beyond the stroke), and named gain presets saved on the server.
import { get, post, del } from '../api.js';
import { h, clear, toast, debounce } from '../util.js';
import { warningList } from '../diagnostics.js';

/** True for the document `pealab tune --out` writes: {"type"?, "gains", "params", "tuning"}. */
export function isTuneOutput(doc) {
  return !!doc && typeof doc === 'object' && !Array.isArray(doc) && doc.params && typeof doc.params === 'object'
    && (doc.tuning !== undefined || doc.gains !== undefined) && doc.reference === undefined && doc.duration === undefined;
}

/**
 * The JSON panel: shows what is sent, and takes pasted or loaded JSON. `apply(doc)` gets the
 * parsed document (an experiment, or a tune output); it returns a promise of an error message
 * or null.
 */
export function jsonPanel({ apply }) {
  const area = h('textarea.json-editor', { id: 'json-editor', spellcheck: 'false', 'aria-label': 'Experiment JSON (editable)' });
  const errors = h('div.json-errors', { id: 'json-errors', role: 'alert' });
  const file = h('input', { type: 'file', accept: '.json,application/json', id: 'json-file', hidden: true });
  let dirty = false;
  area.addEventListener('input', () => { dirty = true; applyBtn.disabled = false; });
  // Enter must stay a newline here (the form does not submit from the JSON editor).
  const applyBtn = h('button.btn.btn-sm.btn-primary', { type: 'button', id: 'json-apply', disabled: true, on: { click: () => run(area.value) } }, 'Apply JSON to the form');
  const loadBtn = h('button.btn.btn-sm', { type: 'button', id: 'json-load', on: { click: () => file.click() } }, 'Load a JSON file…');
  file.addEventListener('change', async () => {
    const f = file.files && file.files[0];
    if (!f) return;
    const text = await f.text();
    area.value = text;
    file.value = '';
    run(text);
  });
  async function run(text) {
    errors.textContent = '';
    let doc;
    try {
      doc = JSON.parse(text);
    } catch (e) {
      errors.textContent = `Not valid JSON: ${e.message}`;
      return;
    }
    if (!doc || typeof doc !== 'object' || Array.isArray(doc)) { errors.textContent = 'Expected a JSON object (an experiment, or the output of pealab tune --out).'; return; }
    const msg = await apply(doc);
    if (msg) { errors.textContent = msg; return; }
    dirty = false;
    applyBtn.disabled = true;
  }
  const el = h('div', h('div.row', { style: { gap: '8px', margin: '6px 0' } }, applyBtn, loadBtn, file,
    h('span.muted.small', 'Paste or edit an experiment (or a pealab tune --out preset) and apply it; errors appear next to their fields.')), area, errors);
  return {
    el,
    /** Shows the form's JSON unless the user is editing the text. */
    show(obj) { if (!dirty) area.value = JSON.stringify(obj, null, 2); },
    setError(msg) { errors.textContent = msg || ''; },
    get dirty() { return dirty; },
  };
}

/**
 * Asks the server about the config as it is edited; shows its warnings in `box` and the
 * scenario note next to the tag. Returns a function to call with the current body.
 */
export function liveValidator({ box, scenarioNote }) {
  let seq = 0;
  const check = debounce(async (body) => {
    const mine = ++seq;
    try {
      const res = await post('/api/validate', body);
      if (mine !== seq) return;
      // ok: false is a field error: the form's own checks and the submit show those.
      render(res.ok ? res.warnings || [] : [], res.ok ? res.scenario : null);
    } catch (e) {
      if (mine !== seq) return;
      render([], null);  // field errors are the form's business (checked again at submit)
    }
  }, 400);
  function render(warnings, scenario) {
    clear(box);
    const list = warningList(warnings.filter((w) => w.code !== 'scenario_derived'), { id: 'form-warnings' });
    if (list) box.append(list);
    const drop = warnings.find((w) => w.code === 'scenario_dropped');
    const derived = warnings.find((w) => w.code === 'scenario_derived');
    if (scenarioNote) scenarioNote.textContent = drop ? drop.message : derived ? derived.message : '';
    box.dataset.scenario = scenario || '';
    box.dataset.count = String(warnings.length);
  }
  return check;
}

/**
 * Saved gain presets of the chosen controller: apply one to the fields, save the current gains
 * under a name, delete one. `current()` -> {type, params}; `applyParams(params)` sets the fields;
 * `initial` names the preset selected first (#/new?gain_preset=NAME, e.g. from a tuning job).
 */
export function savedPresets({ current, applyParams, initial }) {
  const select = h('select', { id: 'saved-preset', 'aria-label': 'Saved presets' });
  const applyBtn = h('button.btn.btn-sm', { type: 'button', id: 'saved-preset-apply', on: { click: () => use() } }, 'Apply');
  const saveBtn = h('button.btn.btn-sm', { type: 'button', id: 'saved-preset-save', on: { click: () => save() } }, 'Save these gains…');
  const delBtn = h('button.btn.btn-sm.btn-danger', { type: 'button', id: 'saved-preset-delete', on: { click: () => remove() } }, 'Delete');
  let all = [];
  const el = h('div.row', { id: 'saved-presets', style: { gap: '8px', alignItems: 'center', marginTop: '6px' } },
    h('span.small', 'Saved presets'), select, applyBtn, delBtn, saveBtn);
  async function refresh(keep) {
    try { all = await get('/api/gain-presets'); } catch { all = []; }
    draw(keep);
  }
  function draw(keep) {
    const type = current().type;
    const mine = all.filter((p) => p.controller === type);
    clear(select).append(...(mine.length ? mine.map((p) => h('option', { value: p.name, selected: p.name === keep }, p.name)) : [h('option', { value: '' }, 'none saved')]));
    select.disabled = applyBtn.disabled = delBtn.disabled = !mine.length;
  }
  function use() {
    const p = all.find((x) => x.name === select.value);
    if (p) { applyParams(p.params, p.name); toast(`Preset "${p.name}" applied`, 'ok'); }
  }
  async function save() {
    const c = current();
    const name = prompt(`Name for these ${c.type} gains (letters, digits, space, _ . + -):`);
    if (!name) return;
    try {
      await post('/api/gain-presets', { name: name.trim(), controller: c.type, params: c.params });
      toast(`Preset "${name.trim()}" saved`, 'ok');
      refresh(name.trim());
    } catch (e) { toast(`Cannot save: ${e.message}`, 'error'); }
  }
  async function remove() {
    const name = select.value;
    if (!name || !confirm(`Delete the preset "${name}"?`)) return;
    try { await del(`/api/gain-presets/${encodeURIComponent(name)}`); toast(`Preset "${name}" deleted`); refresh(); } catch (e) { toast(e.message, 'error'); }
  }
  refresh(initial);
  return { el, redraw: () => draw(select.value) };
}
