// Table 2 of the paper ("Statistical tracking errors under different controllers"), as printed.
// Used beside our numbers when the server's suite JSON does not carry the paper's values itself.
export const PAPER_TABLE2 = {
  e_rl: {
    'sine_0.1hz': { open_loop: 4.5121, pid_dob: 1.1937, asmc: 1.5898, olnn_smc: 0.2563 },
    sine_1hz: { open_loop: 10.4547, pid_dob: 2.2484, asmc: 1.6171, olnn_smc: 1.0367 },
    sine_2hz: { open_loop: 13.5094, pid_dob: 4.437, asmc: 3.0169, olnn_smc: 0.9236 },
    sine_10hz: { open_loop: 47.0483, pid_dob: 21.2557, asmc: 7.4933, olnn_smc: 1.8943 },
  },
  e_rms: {
    'sine_0.1hz': { open_loop: 0.0552, pid_dob: 0.0026, asmc: 0.0035, olnn_smc: 0.0004 },
    sine_1hz: { open_loop: 0.1233, pid_dob: 0.0316, asmc: 0.0091, olnn_smc: 0.0015 },
    sine_2hz: { open_loop: 0.156, pid_dob: 0.0625, asmc: 0.0158, olnn_smc: 0.0018 },
    sine_10hz: { open_loop: 0.6021, pid_dob: 0.2842, asmc: 0.0481, olnn_smc: 0.0074 },
  },
  e_max: {
    'hybrid_2+5hz': { open_loop: null, pid_dob: 0.4277, asmc: 0.2687, olnn_smc: 0.0678 },
  },
};

/** The rows of Table 2 in the paper's order: [metric, unit, scenario]. */
export const TABLE2_ROWS = [
  ['e_rl', '%', 'sine_0.1hz'], ['e_rl', '%', 'sine_1hz'], ['e_rl', '%', 'sine_2hz'], ['e_rl', '%', 'sine_10hz'],
  ['e_rms', 'um', 'sine_0.1hz'], ['e_rms', 'um', 'sine_1hz'], ['e_rms', 'um', 'sine_2hz'], ['e_rms', 'um', 'sine_10hz'],
  ['e_max', 'um', 'hybrid_2+5hz'],
];

export const METRIC_LABELS = {
  e_rl: 'e_RL', e_rms: 'e_rms', e_max: 'e_max', u_rms: 'u_rms', du_max: 'Δu_max', stroke: 'stroke', samples: 'samples',
};
export const METRIC_UNITS = { e_rl: '%', e_rms: 'µm', e_max: 'µm', u_rms: 'V', du_max: 'V', stroke: 'µm', samples: '' };

export function paperValue(metric, scenario, controller) {
  const m = PAPER_TABLE2[metric];
  const s = m && m[scenario];
  const v = s ? s[controller] : undefined;
  return v === undefined ? undefined : v;
}
