// Where a run's gains came from, as every view shows it: its gain preset (controller.preset)
// and the tuning job that wrote that preset (GET /api/runs "preset", "tune_job").
import { h } from './util.js';

// The gain set a run used: its preset (and the tuning job that wrote it), or "as given".
export function gainSet(r) {
  if (!r.preset) return h('span.muted.small', { title: 'the params as given (no preset)' }, 'as given');
  return h('span.gainset', { dataset: { preset: r.preset } }, r.preset,
    r.tune_job ? h('a.small', { href: `#/tune/${r.tune_job}`, title: 'the tuning job whose result this preset is' }, ` · tune #${r.tune_job}`) : null);
}

