// New experiment: a preset of the paper's scenarios, or an experiment built field by field from
// the server's schemas (GET /api/controllers, /api/plant, /api/presets). Every number is checked
// against its range before sending; the server's {"error", "field"} lands next to that field.
import { get, post, schemas, ApiError } from '../api.js';
import { h, clear, toast, controllerLabel, CONTROLLER_ORDER } from '../util.js';
import { jsonPanel, liveValidator, savedPresets, isTuneOutput } from './new-workflow.js';
import { finalParams } from '../tuning.js';

// Every field, label, unit, default and range below comes from the server (GET /api/schema, the
// experiment field table parse_experiment reads); adopt() fills these once the schemas load. The
// server stays the authority (it also bounds samples x channels per run, which only it knows).
let GENERAL = [];
let REFERENCES = {};
let TONE = [];
let DIST = [];
let LIMITS = [];
let BACKEND = [];    // sim backend numbers (noise_std, delay_samples), paths backend.<name>
let RESONANCE = [];  // its structural mode, paths backend.resonance.<name>
let METRICS = [];
let MAX_TONES = 64;
let MAX_DIST = 32;
let SUGGESTED = { tones: [], disturbance: { type: 'step', time: 0, amplitude: 0 } };
let DEFAULT_EXPERIMENT = null;
let DEFAULT_CONTROLLER = '';

/** Takes the form's tables from GET /api/schema. */
export function adopt(schema) {
  GENERAL = schema.general.map((f) => ({ ...f, path: f.name }));
  REFERENCES = Object.fromEntries(schema.references.filter((r) => r.form !== false).map((r) => [r.type, r]));
  TONE = schema.tone;
  DIST = schema.disturbance;
  LIMITS = schema.limits.map((f) => ({ ...f, path: `limits.${f.name}` }));
  BACKEND = schema.backend.map((f) => ({ ...f, path: `backend.${f.name}` }));
  RESONANCE = (schema.resonance || []).map((f) => ({ ...f, path: `backend.resonance.${f.name}` }));
  METRICS = schema.metrics.map((f) => ({ ...f, path: `metrics.${f.name}` }));
  MAX_TONES = schema.max_tones;
  MAX_DIST = schema.max_disturbances;
  SUGGESTED = schema.suggested || SUGGESTED;
  DEFAULT_CONTROLLER = schema.default_controller;
  // The canonical default experiment, with plant and gains as "no overrides" (the form's view).
  const d = clone(schema.default_experiment);
  d.backend.plant = {};
  d.controller = { type: DEFAULT_CONTROLLER, params: {} };
  d.metrics = { from: d.metrics.from, to: d.duration };
  DEFAULT_EXPERIMENT = d;
}

const clone = (o) => JSON.parse(JSON.stringify(o));

/** Parses the text of a number field; returns {value} or {error}. */
export function parseNumber(text, spec) {
  const s = String(text).trim();
  if (s === '') return { error: 'required' };
  if (!/^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$/i.test(s)) return { error: 'not a number' };
  const v = Number(s);
  if (!Number.isFinite(v)) return { error: 'not a finite number' };
  if (spec.integer && !Number.isInteger(v)) return { error: 'must be an integer' };
  if (v < spec.min || v > spec.max) return { error: `out of range [${spec.min}, ${spec.max}]${spec.unit && spec.unit !== '-' ? ` ${spec.unit}` : ''}` };
  return { value: v };
}

export async function mount(root, route) {
  root.append(h('div.view-head', h('h1', 'New experiment'), h('span.spacer'), h('span.muted.small', 'Loading schemas…')));
  let sch;
  try {
    sch = await schemas();
  } catch (e) {
    root.append(h('div.form-banner', `Cannot load the schemas: ${e.message}`));
    return null;
  }
  adopt(sch.experiment);
  const controllers = [...sch.controllers].sort((a, b) => orderOf(a.type) - orderOf(b.type));
  const plant = sch.plant;
  if (!plant.defaults) plant.defaults = Object.fromEntries((plant.params || []).map((q) => [q.name, q.default]));
  const presets = sch.presets || [];
  // The admin's stages (GET /api/stages): offered only when the server has some.
  let stages = [];
  try { stages = ((await get('/api/stages')).stages) || []; } catch { stages = []; }

  // Presets may spell out every plant value (canonical form): the form shows only real overrides.
  const fromPreset = (e) => {
    const out = mergeDefaults(e);
    out.backend.plant = plantOverrides(out.backend.plant, plant.defaults);
    return out;
  };
  let exp = clone(DEFAULT_EXPERIMENT);
  let presetId = null;
  let gainSet = null;  // {type, name}: the gain preset the controller fields hold (controllerSection)
  let pace = 'fast';
  let stage = '';  // '' = the simulated stage
  const fromRun = route.query.get('from');
  if (fromRun) {
    try {
      const run = await get(`/api/runs/${encodeURIComponent(fromRun)}`);
      exp = clone(run.config);
      exp.backend.plant = plantOverrides(exp.backend.plant, plant.defaults);
      pace = run.pace || 'fast';
      if (exp.backend && exp.backend.type === 'stage') { stage = exp.backend.name || ''; exp.backend = { ...DEFAULT_EXPERIMENT.backend }; }
      // "Rerun with the final gains": the gains as live tuning left them, not as the run started.
      if (route.query.get('gains') === 'final') exp.controller.params = finalParams(run).params;
    } catch (e) { toast(`Run ${fromRun}: ${e.message}`, 'error'); }
  } else if (route.query.get('preset')) {
    const p = presets.find((x) => x.id === route.query.get('preset'));
    if (p) { exp = fromPreset(p.experiment); presetId = p.id; }
  } else if (presets.length) {
    exp = fromPreset(presets[0].experiment);
    presetId = presets[0].id;
  }
  // #/new?stage_variant=ID (the Tune view links here with the stage its job tuned on): that
  // variant's simulated stage, so tuned gains are tried where they were tuned.
  const variantId = route.query.get('stage_variant');
  if (variantId) {
    const v = (plant.variants || []).find((x) => x.id === variantId);
    if (v) exp.backend = { ...clone(v.backend), plant: plantOverrides(v.backend.plant, plant.defaults) };
    else toast(`No stage variant "${variantId}"`, 'error');
  }
  // #/new?gain_preset=NAME (the Tune view links here): the saved gains of NAME in the controller.
  const gainPreset = route.query.get('gain_preset');
  if (gainPreset) {
    try {
      const gp = (await get('/api/gain-presets')).find((x) => x.name === gainPreset);
      if (gp) exp.controller = { type: gp.controller, preset: gp.name, params: { ...gp.params } };
      else toast(`No saved preset "${gainPreset}"`, 'error');
    } catch (e) { toast(`Presets: ${e.message}`, 'error'); }
  }

  clear(root);
  const banner = h('div.form-banner', { role: 'alert' });
  // Enter in a text field must not start a run (only the Start buttons do).
  const form = h('form', { novalidate: true, 'aria-label': 'Experiment', on: {
    submit: (ev) => { ev.preventDefault(); if (ev.submitter && ev.submitter.type === 'submit') submit(); },
    keydown: (ev) => { if (ev.key === 'Enter' && ev.target.matches('input, select')) ev.preventDefault(); },
  } });
  const presetBox = h('div.presets', { role: 'group', 'aria-label': 'Presets' });
  const body = h('div');
  const jsonEditor = jsonPanel({ apply: applyJson });
  const warnBox = h('div', { id: 'form-warn-box' });
  const scenarioNote = h('div.scenario-note', { id: 'scenario-note', role: 'status' });
  const validate = liveValidator({ box: warnBox, scenarioNote });
  const startBtn = h('button.btn.btn-primary', { type: 'submit', id: 'start-run' }, 'Start run');
  const paceSeg = h('div.seg', { role: 'radiogroup', 'aria-label': 'Pace' },
    ['fast', 'realtime'].map((p) => h('label', h('input', { type: 'radio', name: 'pace', value: p, checked: p === pace, on: { change: () => { pace = p; } } }), p === 'fast' ? 'Fast' : 'Realtime')));

  root.append(
    h('div.view-head', h('h1', 'New experiment'), h('span.spacer'),
      h('span.muted.small', 'Fast runs as quickly as the core goes; realtime is paced to the wall clock so you can watch and tune it live.'),
      paceSeg, startBtn),
    banner,
    warnBox,
    form,
  );
  form.append(
    h('section.panel', h('h2', 'Preset', h('span.muted.small', 'the paper\'s scenarios, ready to run — or edit any field below')), presetBox),
    body,
    h('section.panel', h('details', { id: 'json-panel' }, h('summary', 'Experiment JSON ', h('span.muted.small', '(what is sent to POST /api/runs — editable: paste or load a file)')), jsonEditor.el)),
    h('div.row-end', startBtn.cloneNode(true)),
  );
  form.querySelector('.row-end button').removeAttribute('id');
  startBtn.addEventListener('click', (ev) => { ev.preventDefault(); submit(); });

  function renderPresets() {
    clear(presetBox);
    for (const p of presets) {
      const e = p.experiment || {};
      const ctl = e.controller ? controllerLabel(e.controller.type) : '';
      presetBox.append(h('button.preset', {
        type: 'button', 'aria-pressed': String(p.id === presetId), dataset: { preset: p.id },
        // A scenario card sets the scenario; the chosen controller and its gains stay.
        on: { click: () => { const keep = clone(readForm().controller); presetId = p.id; exp = fromPreset(p.experiment); exp.controller = keep; renderAll(); } },
      }, h('b', p.title || p.id), h('span', [ctl, e.duration ? `${e.duration} s` : ''].filter(Boolean).join(' · '))));
    }
    if (!presets.length) presetBox.append(h('p.muted', 'The server lists no presets.'));
  }

  // ---- fields -------------------------------------------------------------------------------
  const specs = new Map(); // path -> spec of every number field on the form

  function numberField(spec, value, extra = {}) {
    specs.set(spec.path, spec);
    const id = `f-${spec.path.replace(/[^\w]+/g, '-')}`;
    const err = h('div.error', { id: `${id}-err`, role: 'alert' });
    const input = h('input', {
      id, type: 'text', inputmode: 'decimal', autocomplete: 'off', spellcheck: 'false', value: value === undefined || value === null ? '' : String(value),
      dataset: { path: spec.path }, 'aria-describedby': `${id}-err ${id}-help`,
      on: { input: () => { validateInput(input); onChange(); }, blur: () => validateInput(input) },
    });
    const unit = spec.unit && spec.unit !== '-' ? spec.unit : '';
    const field = h('div.field', { dataset: { field: spec.path } },
      h('label', { for: id }, spec.label || spec.path, unit ? h('span.unit', unit) : null),
      input,
      h('div.range', `[${fmtBound(spec.min)}, ${fmtBound(spec.max)}]${extra.defaultValue !== undefined ? ` · default ${fmtBound(extra.defaultValue)}` : ''}`),
      spec.help ? h('div.help', { id: `${id}-help` }, spec.help) : null,
      err);
    if (extra.defaultValue !== undefined) {
      field.dataset.default = String(extra.defaultValue);
      const mark = () => field.classList.toggle('changed', input.value.trim() !== '' && Number(input.value) !== extra.defaultValue);
      input.addEventListener('input', mark);
      mark();
    }
    return field;
  }

  function textField(path, label, value, help) {
    const id = `f-${path}`;
    const input = h('input', { id, type: 'text', value: value || '', dataset: { path, kind: 'text' }, maxlength: path === 'name' ? 200 : 100, on: { input: onChange } });
    return h('div.field', { dataset: { field: path } }, h('label', { for: id }, label), input, help ? h('div.help', help) : null, h('div.error', { role: 'alert' }));
  }

  function validateInput(input) {
    const spec = specs.get(input.dataset.path);
    if (!spec) return true;
    const r = parseNumber(input.value, spec);
    setError(input.dataset.path, r.error || '');
    return !r.error;
  }

  function setError(path, message) {
    const field = form.querySelector(`[data-field="${cssEscape(path)}"]`);
    if (!field) return false;
    const input = field.querySelector('input, select');
    const err = field.querySelector('.error');
    if (err) err.textContent = message;
    if (input) input.setAttribute('aria-invalid', message ? 'true' : 'false');
    return true;
  }

  function clearErrors() {
    form.querySelectorAll('.field .error').forEach((e) => { e.textContent = ''; });
    form.querySelectorAll('[aria-invalid]').forEach((e) => e.setAttribute('aria-invalid', 'false'));
    banner.textContent = '';
  }

  // ---- sections -----------------------------------------------------------------------------
  function renderAll() {
    specs.clear();
    clear(body);
    renderPresets();
    if (stages.length) body.append(stageSection());
    body.append(generalSection(), referenceSection(), disturbanceSection(), controllerSection(), plantSection(), advancedSection());
    onChange();
  }

  // Where the run goes: the simulated stage, or one of the admin's real stages (by name only:
  // its address, device and limits live in the server's stages file).
  function stageSection() {
    const sel = h('select', { id: 'f-stage', 'aria-describedby': 'f-stage-help', on: { change: () => { readSimForm(); stage = sel.value; renderAll(); } } },
      h('option', { value: '', selected: stage === '' }, 'Simulated stage (reference stage)'),
      stages.map((s) => h('option', { value: s.name, selected: stage === s.name, disabled: !!s.run_id && stage !== s.name },
        `${s.name} — ${s.backend}${s.description ? ` · ${s.description}` : ''}${s.run_id ? ` (busy: run #${s.run_id})` : ''}`)));
    const cur = stages.find((s) => s.name === stage);
    const lim = cur && cur.safety;
    const help = cur
      ? `Real stage: always realtime; u clamped to [${lim.u_min}, ${lim.u_max}] V, slew ≤ ${lim.max_slew} V/s, x window [${lim.x_min}, ${lim.x_max}] um, safe_u ${lim.safe_u} V within ${lim.ramp_time} s. Disturbances cannot be injected.`
      : 'The simulated reference stage. Real stages come from the server\'s stages file.';
    return h('section.panel', h('h2', 'Stage'),
      h('div.form-grid', h('div.field', { dataset: { field: 'backend.name' } }, h('label', { for: 'f-stage' }, 'Stage'), sel,
        h('div.small.muted', { id: 'f-stage-help' }, help), h('div.error'))));
  }

  function generalSection() {
    // The metrics window follows the duration while it ends where the run ends.
    let lastDuration = exp.duration;
    const follow = (ev) => {
      const t = ev.target;
      if (!t.matches || !t.matches('[data-path="duration"]')) return;
      const to = form.querySelector('[data-path="metrics.to"]');
      const d = Number(t.value);
      if (to && Number(to.value) === Number(lastDuration) && Number.isFinite(d) && t.value.trim() !== '') { to.value = String(d); validateInput(to); }
      if (Number.isFinite(d) && t.value.trim() !== '') lastDuration = d;
    };
    return h('section.panel', { on: { input: follow } }, h('h2', 'Run'),
      h('div.form-grid',
        textField('name', 'Name', exp.name, 'Shown in the runs table.'),
        withNote(textField('scenario', 'Scenario tag', exp.scenario, 'e.g. sine_1hz; groups runs in Table 2. A paper tag is kept only while the config still is that scenario.'), scenarioNote),
        GENERAL.map((s) => numberField(s, exp[s.path]))));
  }

  function referenceSection() {
    const ref = exp.reference || { type: 'sine' };
    const fieldsBox = h('div');
    const select = h('select', { id: 'f-reference-type', dataset: { path: 'reference.type', kind: 'select' } },
      Object.entries(REFERENCES).map(([k, v]) => h('option', { value: k, selected: ref.type === k }, v.label)),
      ref.type === 'samples' ? h('option', { value: 'samples', selected: true }, 'Samples (from the preset)') : null);
    const help = h('div.help');
    const draw = () => {
      clear(fieldsBox);
      const type = select.value;
      if (type === 'samples') {
        help.textContent = `${(ref.values || []).length} stored positions every ${ref.dt} s, held between samples (kept as loaded).`;
        return;
      }
      const def = REFERENCES[type];
      help.textContent = def.help;
      fieldsBox.append(h('div.form-grid', def.fields.map((f) => numberField({ ...f, path: `reference.${f.name}` }, ref[f.name] ?? defaultRef(type)[f.name]))));
      if (type === 'multisine') {
        const tones = ref.tones && ref.tones.length ? ref.tones : clone(SUGGESTED.tones);
        ref.tones = tones;
        const list = h('div', { dataset: { list: 'tones' } });
        const drawTones = () => {
          clear(list);
          tones.forEach((t, i) => list.append(h('div.list-row',
            h('b.small', { style: { width: '56px' } }, `tone ${i + 1}`),
            TONE.map((f) => numberField({ ...f, path: `reference.tones[${i}].${f.name}` }, t[f.name])),
            h('button.btn.btn-sm', { type: 'button', disabled: tones.length <= 1, 'aria-label': `Remove tone ${i + 1}`, on: { click: () => { readForm(); tones.splice(i, 1); drawTones(); onChange(); } } }, 'Remove'))));
          list.append(h('div.list-row', h('button.btn.btn-sm', { type: 'button', disabled: tones.length >= MAX_TONES, on: { click: () => { readForm(); tones.push(Object.fromEntries(TONE.map((f) => [f.name, f.default]))); drawTones(); onChange(); } } }, '+ Add tone')));
        };
        drawTones();
        fieldsBox.append(h('h3', { style: { marginTop: '10px' } }, 'Tones'), list);
      }
    };
    select.addEventListener('change', () => { readForm(); exp.reference = { ...defaultRef(select.value), type: select.value }; draw(); onChange(); });
    draw();
    return h('section.panel', h('h2', 'Reference xd'),
      h('div.inline-fields', h('div.field', { dataset: { field: 'reference.type' } }, h('label', { for: 'f-reference-type' }, 'Type'), select, h('div.error'))),
      help, fieldsBox);
  }

  function disturbanceSection() {
    const list = h('div');
    const dist = exp.disturbances || (exp.disturbances = []);
    const draw = () => {
      clear(list);
      if (!dist.length) list.append(h('p.muted.small', 'None. The paper\'s disturbance test adds a 1 um input step at 2.5 s.'));
      dist.forEach((d, i) => list.append(h('div.list-row',
        h('b.small', { style: { width: '56px' } }, `step ${i + 1}`),
        DIST.map((f) => numberField({ ...f, path: `disturbances[${i}].${f.name}` }, d[f.name])),
        h('button.btn.btn-sm', { type: 'button', 'aria-label': `Remove disturbance ${i + 1}`, on: { click: () => { readForm(); dist.splice(i, 1); draw(); onChange(); } } }, 'Remove'))));
      list.append(h('div.list-row', h('button.btn.btn-sm', { type: 'button', disabled: dist.length >= MAX_DIST, on: { click: () => { readForm(); dist.push(clone(SUGGESTED.disturbance)); draw(); onChange(); } } }, '+ Add input step')));
    };
    draw();
    return h('section.panel', h('h2', 'Disturbances'), list);
  }

  function controllerSection() {
    const ctl = exp.controller || (exp.controller = { type: DEFAULT_CONTROLLER, params: {} });
    // Provenance: the gain set the fields hold (sent as controller.preset; the server stores it
    // with the run). Editing a gain by hand, or another type, leaves it.
    gainSet = ctl.preset ? { type: ctl.type, name: ctl.preset } : null;
    const info0 = controllers.find((c) => c.type === ctl.type) || controllers[0];
    const select = h('select', { id: 'f-controller-type', dataset: { path: 'controller.type', kind: 'select' } },
      controllers.map((c) => h('option', { value: c.type, selected: c.type === info0.type }, c.label || controllerLabel(c.type))));
    const desc = h('p.muted.small');
    const grid = h('div.form-grid');
    const presetBtns = h('div.row');
    const draw = (values) => {
      const info = controllers.find((c) => c.type === select.value);
      desc.textContent = info.description || '';
      clear(grid);
      clear(presetBtns);
      const defaults = info.defaults || Object.fromEntries((info.params || []).map((p) => [p.name, p.default]));
      for (const p of info.params || []) {
        grid.append(numberField({ path: `controller.params.${p.name}`, label: p.name, unit: p.unit, min: p.min, max: p.max, help: p.help },
          values[p.name] ?? defaults[p.name] ?? p.default, { defaultValue: defaults[p.name] ?? p.default }));
      }
      if (!(info.params || []).length) grid.append(h('p.muted.small', 'No parameters.'));
      const sets = { defaults, ...(info.presets || {}) };
      for (const [name, vals] of Object.entries(sets)) {
        if (!vals || !Object.keys(vals).length) continue;
        presetBtns.append(h('button.btn.btn-sm', { type: 'button', on: { click: () => { draw({ ...defaults, ...(vals.params || vals) }); gainSet = { type: select.value, name: name === 'defaults' ? 'paper' : name }; onChange(); } } },
          name === 'defaults' ? 'Defaults' : name === 'paper' ? 'Paper gains (Table 1)' : name === 'tuned' ? 'Tuned gains' : name));
      }
    };
    const saved = savedPresets({ current: () => { const e = readForm(); return { type: e.controller.type, params: e.controller.params }; }, applyParams: setControllerParams, initial: gainPreset || undefined });
    select.addEventListener('change', () => { draw({}); gainSet = null; onChange(); saved.redraw(); });
    // Capture: before the field's own listener redraws the JSON from the form.
    grid.addEventListener('input', (ev) => { if (ev.isTrusted) gainSet = null; }, true);
    draw(ctl.params || {});
    return h('section.panel', h('h2', 'Controller'),
      h('div.row', { style: { alignItems: 'flex-end', marginBottom: '6px' } },
        h('div.field', { dataset: { field: 'controller.type' }, style: { width: '220px' } }, h('label', { for: 'f-controller-type' }, 'Type'), select, h('div.error')),
        h('div', { style: { flex: 1 } }), presetBtns),
      desc, grid, saved.el);
  }

  function plantSection() {
    const over = (exp.backend && exp.backend.plant) || {};
    const n = Object.keys(over).length;
    const grid = h('div.form-grid');
    for (const p of plant.params) {
      const def = plant.defaults ? plant.defaults[p.name] : p.default;
      grid.append(numberField({ path: `backend.plant.${p.name}`, label: p.name, unit: p.unit, min: p.min, max: p.max, help: p.help, integer: /bits$|^nsub$/.test(p.name) },
        over[p.name] ?? def, { defaultValue: def }));
    }
    const quant = h('input', { type: 'checkbox', id: 'f-quantize', dataset: { path: 'backend.quantize', kind: 'bool' }, checked: !exp.backend || exp.backend.quantize !== false, on: { change: onChange } });
    const b = exp.backend || {};
    // The stage variants (GET /api/plant "variants", core/experiment/stage_variants): a button
    // sets every field the variant defines (plant, noise, delay, structural mode).
    const variant = (plant.variants || []).find((v) => sameStage(b, v.backend, plant.defaults));
    const variantBtns = h('div.row', { role: 'group', 'aria-label': 'Stage variants', id: 'stage-variants' },
      h('span.small', 'Stage variant:'),
      (plant.variants || []).map((v) => h('button.btn.btn-sm', {
        type: 'button', title: v.summary, dataset: { variant: v.id }, 'aria-pressed': String(variant === v),
        on: { click: () => { readSimForm(); exp.backend = { ...clone(v.backend), plant: plantOverrides(v.backend.plant, plant.defaults) }; renderAll(); } },
      }, v.id)));
    return h('section.panel', variantBtns, h('details', { open: n > 0 || (variant && variant.id !== 'nominal') || !variant },
      h('summary', 'Plant and sensor ', h('span.muted.small', variant ? `${variant.id} stage: ${variant.summary}` : n ? `${n} override${n > 1 ? 's' : ''} of the reference stage` : 'the reference stage (no overrides)')),
      h('div.form-grid', { style: { marginTop: '8px' } },
        BACKEND.map((f) => numberField(f, b[f.name] ?? f.default)),
        RESONANCE.map((f) => numberField(f, (b.resonance || {})[f.name] ?? f.default)),
        h('div.field', { dataset: { field: 'backend.quantize' } }, h('label', { for: 'f-quantize' }, 'Quantise'), h('div.row', quant, h('span.small', '16-bit DAC and ADC')), h('div.error'))),
      h('h3', { style: { marginTop: '12px' } }, 'Stage parameters (changed values are sent as overrides)'),
      grid));
  }

  function advancedSection() {
    const m = exp.metrics || {};
    return h('section.panel', h('details', { open: false },
      h('summary', 'Metrics window and limits ', h('span.muted.small', `metrics over [${m.from ?? 0}, ${m.to ?? exp.duration}) s`)),
      h('div.form-grid', { style: { marginTop: '8px' } },
        numberField(METRICS[0], m.from ?? METRICS[0].default),
        numberField(METRICS[1], m.to ?? exp.duration),
        LIMITS.map((s) => numberField(s, exp.limits ? exp.limits[s.path.split('.')[1]] : undefined)))));
  }

  // ---- form <-> JSON ------------------------------------------------------------------------
  function readForm() {
    const out = readSimForm();
    if (stage) {
      out.backend = { type: 'stage', name: stage };
      out.disturbances = [];
    }
    return out;
  }

  function readSimForm() {
    const out = clone(exp);
    out.backend = out.backend || { type: 'sim' };
    out.backend.plant = {};
    out.controller = { type: form.querySelector('#f-controller-type').value, params: {} };
    if (gainSet && gainSet.type === out.controller.type) out.controller = { type: out.controller.type, preset: gainSet.name, params: {} };
    const refType = form.querySelector('#f-reference-type').value;
    if (refType !== 'samples') {
      const tones = out.reference && out.reference.tones;
      out.reference = { type: refType };
      if (refType === 'multisine') out.reference.tones = (tones || []).map((t) => ({ ...t }));
    }
    out.disturbances = (out.disturbances || []).map((d) => ({ type: 'step', ...d }));
    for (const input of form.querySelectorAll('[data-path]')) {
      const path = input.dataset.path;
      if (path === 'reference.type' || path === 'controller.type') continue;
      let v;
      if (input.dataset.kind === 'text') v = input.value;
      else if (input.dataset.kind === 'bool') v = input.checked;
      else {
        const s = input.value.trim();
        v = s === '' ? null : (Number.isFinite(Number(s)) ? Number(s) : s);
        const field = input.closest('.field');
        if (path.startsWith('backend.plant.') && field && field.dataset.default !== undefined && v === Number(field.dataset.default)) continue;
      }
      setPath(out, path, v);
    }
    exp = clone(out);
    return out;
  }

  function onChange() {
    const e = readForm();
    const shown = stage ? e : { ...e, pace };  // a stage run is always realtime: no pace field
    jsonEditor.show(shown);
    validate(shown);
  }

  // Sets the controller's parameter fields (saved presets); the fields stay the form's own.
  function setControllerParams(params, name) {
    gainSet = name ? { type: form.querySelector('#f-controller-type').value, name } : null;
    for (const [name, v] of Object.entries(params || {})) {
      const input = form.querySelector(`[data-path="controller.params.${cssEscape(name)}"]`);
      if (!input) continue;
      input.value = String(v);
      input.dispatchEvent(new Event('input', { bubbles: true }));
    }
    onChange();
  }

  // The JSON panel's document: an experiment (its fields fill the form), or a pealab tune --out
  // preset (its params fill the controller). Then the server's field errors, as for a submit.
  async function applyJson(doc) {
    clearErrors();
    if (isTuneOutput(doc)) {
      const type = doc.type || readForm().controller.type;
      if (!controllers.some((c) => c.type === type)) return `Unknown controller "${type}" in the tune output.`;
      readForm();
      exp.controller = { type, params: { ...doc.params } };
      renderAll();
      toast(`Tuned gains of ${controllerLabel(type)} applied`, 'ok');
    } else {
      const { pace: p, ...e } = doc;
      if (p === 'fast' || p === 'realtime') {
        pace = p;
        root.querySelectorAll('input[name="pace"]').forEach((r) => { r.checked = r.value === p; });
      }
      exp = fromPreset(e);
      presetId = null;
      renderAll();
    }
    let err;
    try {
      const res = await post('/api/validate', { ...readForm(), pace });
      if (res.ok) return null;
      err = { field: res.field || null, message: res.error || 'invalid' };
    } catch (e) { err = e; }
    {
      const msg = err.field && err.message.startsWith(`${err.field}: `) ? err.message.slice(err.field.length + 2) : err.message;
      if (err.field && setError(err.field, msg)) {
        const el = form.querySelector(`[data-path="${cssEscape(err.field)}"]`);
        if (el) { const d = el.closest('details'); if (d) d.open = true; }
      }
      banner.textContent = `The server refuses this experiment: ${err.field ? `${err.field}: ` : ''}${msg}`;
      return `${err.field ? `${err.field}: ` : ''}${msg}`;
    }
  }

  function validateAll() {
    let first = null;
    for (const input of form.querySelectorAll('input[data-path]:not([data-kind])')) {
      if (!validateInput(input) && !first) first = input;
    }
    // Cross-field checks the form can make on its own.
    const e = readForm();
    const cross = [];
    if (typeof e.duration === 'number' && typeof e.dt === 'number' && e.duration < e.dt) cross.push(['duration', 'shorter than one sample (dt)']);
    if (e.metrics && typeof e.metrics.from === 'number') {
      if (Number.isFinite(e.duration) && e.metrics.from > e.duration) cross.push(['metrics.from', `after the end of the run (${e.duration} s)`]);
      if (e.metrics.from < -(e.settle || 0)) cross.push(['metrics.from', `before the settle phase starts (−${e.settle} s)`]);
      if (typeof e.metrics.to === 'number' && e.metrics.to < e.metrics.from) cross.push(['metrics.to', 'before metrics.from']);
    }
    for (const [path, msg] of cross) {
      setError(path, msg);
      const el = form.querySelector(`[data-path="${cssEscape(path)}"]`);
      if (!first && el) first = el;
    }
    return first;
  }

  async function submit() {
    clearErrors();
    const bad = validateAll();
    if (bad) {
      const d = bad.closest('details');
      if (d) d.open = true;
      bad.focus();
      banner.textContent = 'Some values are not valid; they are marked below. Nothing was sent.';
      return;
    }
    const body = stage ? readForm() : { ...readForm(), pace };  // a stage run is always realtime
    const buttons = root.querySelectorAll('button[type="submit"]');
    buttons.forEach((b) => { b.disabled = true; });
    try {
      const res = await post('/api/runs', body);
      toast(`Run #${res.id} ${res.status || 'queued'}`, 'ok');
      for (const w of res.warnings || []) if (w.code !== 'scenario_derived') toast(w.message, 'error', 8000);
      location.hash = `#/live/${res.id}`;
    } catch (err) {
      // The server's sentence may repeat the path ("duration: ... "): next to the field, drop it.
      const msg = err.field && err.message.startsWith(`${err.field}: `) ? err.message.slice(err.field.length + 2) : err.message;
      if (err instanceof ApiError && err.field && setError(err.field, msg)) {
        const el = form.querySelector(`[data-path="${cssEscape(err.field)}"]`);
        if (el) { const d = el.closest('details'); if (d) d.open = true; el.focus(); }
        banner.textContent = `The server refused the experiment: ${err.field}: ${msg}`;
      } else {
        banner.textContent = `The server refused the experiment${err.field ? ` (${err.field})` : ''}: ${err.message}`;
      }
    } finally {
      buttons.forEach((b) => { b.disabled = false; });
    }
  }

  renderAll();
  root.dataset.ready = 'new';
  return null;
}

function withNote(field, note) {
  field.insertBefore(note, field.querySelector('.error'));
  return field;
}

function orderOf(type) {
  const i = CONTROLLER_ORDER.indexOf(type);
  return i < 0 ? 99 : i;
}

function mergeDefaults(e) {
  const out = { ...clone(DEFAULT_EXPERIMENT), ...clone(e || {}) };
  out.backend = { ...DEFAULT_EXPERIMENT.backend, ...(e && e.backend) };
  out.backend.plant = { ...(out.backend.plant || {}) };
  out.metrics = { from: DEFAULT_EXPERIMENT.metrics.from, to: out.duration, ...(e && e.metrics) };
  out.limits = { ...DEFAULT_EXPERIMENT.limits, ...(e && e.limits) };
  out.controller = { type: DEFAULT_CONTROLLER, params: {}, ...(e && e.controller) };
  return out;
}

// Whether the form's backend is the variant's (plant overrides against the defaults, and every
// other number the variant sets).
function sameStage(b, v, defaults) {
  const a = plantOverrides(b.plant, defaults), o = plantOverrides(v.plant, defaults);
  if (Object.keys(a).length !== Object.keys(o).length || Object.entries(o).some(([k, x]) => a[k] !== x)) return false;
  for (const f of BACKEND) if ((b[f.name] ?? f.default) !== v[f.name]) return false;
  const r = b.resonance || {};
  for (const f of RESONANCE) if ((r[f.name] ?? f.default) !== (v.resonance || {})[f.name]) return false;
  return true;
}

function plantOverrides(plant, defaults) {
  const out = {};
  for (const [k, v] of Object.entries(plant || {})) if (!defaults || defaults[k] !== v) out[k] = v;
  return out;
}

/** The served defaults of a reference type (multisine: the paper's hybrid tones). */
function defaultRef(type) {
  const def = REFERENCES[type];
  const out = Object.fromEntries(((def && def.fields) || []).map((f) => [f.name, f.default]));
  if (type === 'multisine') out.tones = clone(SUGGESTED.tones);
  return out;
}

/** setPath(o, "a.b[2].c", v) */
function setPath(obj, path, value) {
  const keys = path.replace(/\[(\d+)\]/g, '.$1').split('.');
  let o = obj;
  for (let i = 0; i < keys.length - 1; i++) {
    const k = keys[i];
    if (o[k] === undefined || o[k] === null) o[k] = /^\d+$/.test(keys[i + 1]) ? [] : {};
    o = o[k];
  }
  o[keys[keys.length - 1]] = value;
}

function fmtBound(v) {
  if (!Number.isFinite(v)) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(0).replace('e+', 'e');
  return String(v);
}

function cssEscape(s) { return window.CSS && CSS.escape ? CSS.escape(s) : s.replace(/["\\\]\[.]/g, '\\$&'); }
