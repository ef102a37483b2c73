// The paper's Table 2 ("Statistical tracking errors under different controllers") and the metric
// names and units, as the server serves them (GET /api/schema: paper_table2, table2_rows,
// metric_names; core/experiment/paper_suite.cpp holds the printed values). setPaper() fills these
// once before the first view mounts; nothing here is a second copy.
export const PAPER_TABLE2 = {};
/** The rows of Table 2 in the paper's order: [metric, unit, scenario]. */
export const TABLE2_ROWS = [];
export const METRIC_LABELS = {};
export const METRIC_UNITS = {};

/** Fills the tables above from GET /api/schema. */
export function setPaper(schema) {
  if (!schema) return;
  Object.assign(PAPER_TABLE2, schema.paper_table2 || {});
  TABLE2_ROWS.splice(0, TABLE2_ROWS.length, ...(schema.table2_rows || []));
  for (const m of schema.metric_names || []) { METRIC_LABELS[m.name] = m.label; METRIC_UNITS[m.name] = m.unit; }
}

export function paperValue(metric, scenario, controller) {
  const m = PAPER_TABLE2[metric];
  const s = m && m[scenario];
  const v = s ? s[controller] : undefined;
  return v === undefined ? undefined : v;
}
