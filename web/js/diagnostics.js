// Run diagnostics as badges (metrics.diagnostics of the server: DAC rails, chattering, ADC range
// ends, computed by core/experiment/run_diagnostics) and submission warnings as a list. A run
// that saturates or chatters is no longer a plain green "completed".
import { h } from './util.js';

const pct = (f) => (f >= 0.1 ? `${Math.round(f * 100)} %` : `${(f * 100).toPrecision(2)} %`);

/** What each warning code of metrics.diagnostics.warnings says, with its figure. */
const DIAGNOSTICS = {
  saturated: { label: 'saturated', title: (d) => `u sits at a DAC rail in ${pct(d.dac_rail_fraction)} of the metrics window's samples`, figure: (d) => pct(d.dac_rail_fraction) },
  chattering: { label: 'chattering', title: (d) => `${pct(d.chatter_fraction)} of the steps change u by more than ${d.chatter_threshold} V (du_max ${Number(d.du_max).toPrecision(3)} V)`, figure: (d) => `du_max ${Number(d.du_max).toPrecision(3)} V` },
  adc_range: { label: 'ADC range', title: (d) => `the measured x sits at an end of the sensor range in ${pct(d.adc_range_fraction)} of the samples`, figure: (d) => pct(d.adc_range_fraction) },
};

/** The diagnostics object of a run summary or detail (null when the run has none). */
export function diagnosticsOf(run) {
  const m = run && run.metrics;
  return m && m.diagnostics && typeof m.diagnostics === 'object' ? m.diagnostics : null;
}

/** Warning badges of a run's diagnostics (empty array when clean or absent). */
export function diagnosticBadges(run, { withFigure = false } = {}) {
  const d = diagnosticsOf(run);
  if (!d || !Array.isArray(d.warnings)) return [];
  return d.warnings.map((w) => {
    const k = DIAGNOSTICS[w] || { label: w, title: () => w, figure: () => '' };
    return h('span.badge.diag-warn', { dataset: { diag: w }, title: k.title(d) }, `⚠ ${k.label}${withFigure ? ` · ${k.figure(d)}` : ''}`);
  });
}

/** A status badge that is no longer plain green when the diagnostics warn. */
export function statusWithDiagnostics(statusBadgeEl, run) {
  const d = diagnosticsOf(run);
  if (d && Array.isArray(d.warnings) && d.warnings.length && run.status === 'completed') {
    statusBadgeEl.classList.add('status-completed-warn');
    statusBadgeEl.textContent = 'completed ⚠';
    statusBadgeEl.title = `completed, with warnings: ${d.warnings.join(', ')}`;
  }
  return statusBadgeEl;
}

/** Submission warnings [{code, field, message}] as a list (null when there are none). */
export function warningList(warnings, { id } = {}) {
  if (!Array.isArray(warnings) || !warnings.length) return null;
  return h('ul.warnings', { id, role: 'status' }, warnings.map((w) => h('li', { dataset: { code: w.code || '', field: w.field || '' } },
    h('b', w.code === 'scenario_derived' ? 'note' : 'warning'), ' ', w.message || String(w))));
}
