// uPlot wrappers: responsive time charts with synced cursors, our own zoom (drag to select a time
// window; the owner re-fetches or re-decimates that window at full detail), event markers and
// shaded gaps where frames were dropped.
import uPlot from '../vendor/uPlot.esm.js';
import { niceSplits, micrometreTicks, formatTicks } from './ticks.js';

export { uPlot };

/** Tick labels that stay readable from picometres to kilovolts (uPlot's default shows 3e-5 as 0). */
export function tickValues(u, splits, axisIdx, space, incr) {
  const finite = splits.filter((v) => v != null && Number.isFinite(v));
  const maxAbs = Math.max(0, ...finite.map(Math.abs));
  if (maxAbs !== 0 && (maxAbs < 1e-3 || maxAbs >= 1e6)) {
    const digits = incr && maxAbs / incr > 50 ? 2 : 1;
    return splits.map((v) => (v == null ? '' : v === 0 ? '0' : v.toExponential(digits)));
  }
  let dec = 0;
  if (incr && Number.isFinite(incr)) {
    const s = Number(incr.toPrecision(4)).toString();
    if (s.includes('e-')) { const [m, e] = s.split('e-'); dec = Number(e) + ((m.split('.')[1] || '').length); } else dec = (s.split('.')[1] || '').length;
  }
  return splits.map((v) => (v == null ? '' : Number(v.toFixed(Math.min(dec, 12))).toLocaleString('en-US', { maximumFractionDigits: Math.min(dec, 12), useGrouping: false })));
}

/**
 * Log axes: decades (1e-4 … 1e3, and 1, 10, 100 plainly); over a range of less than about two
 * and a half decades also the 2 and 5 between them, so a 1–30 Hz band gets 1, 2, 5, 10, 20.
 * Only whole 1/2/5 mantissas are labelled: never a "1.017".
 */
function logTickValues(u, splits) {
  const finite = splits.filter((v) => v > 0);
  const decades = finite.length > 1 ? Math.log10(finite[finite.length - 1] / finite[0]) : 0;
  const mantissas = decades < 2.5 ? [1, 2, 5] : [1];
  return splits.map((v) => {
    if (v == null || v <= 0) return '';
    const l = Math.floor(Math.log10(v) + 1e-9);
    const m = v / 10 ** l;
    if (!mantissas.some((k) => Math.abs(m - k) < 1e-6 * k)) return '';
    return v >= 0.01 && v < 1e5 ? String(Number(v.toPrecision(3))) : `${Math.round(m)}e${l}`;
  });
}

// Log axes keep every split for logTickValues to label (uPlot's own filter would drop the 1 of
// a 1-100 Hz axis).
const keepSplits = (u, splits) => splits;

// Linear axes: splits from ticks.js (at least three, whatever the chart height) and labels from
// the step between them; micrometre axes switch to nm below 1 um.
function linearSplits(u, axisIdx, min, max) {
  const horizontal = axisIdx === 0;
  const px = (horizontal ? u.bbox.width : u.bbox.height) / uPlot.pxRatio;
  return niceSplits(min, max, px || 200, horizontal ? 70 : 30);
}
const linearValues = (u, splits) => formatTicks(splits);
const micrometreValues = (u, splits) => micrometreTicks(splits);

const AXIS = { stroke: '#3b4654', grid: { stroke: '#e3e7ec', width: 1 }, ticks: { stroke: '#c9d0d8', width: 1 }, font: '11px system-ui, sans-serif', labelFont: '600 11px system-ui, sans-serif' };

/** Vertical dashed lines at event times, labelled on charts that ask for labels. */
function markersPlugin(getMarkers, showLabels) {
  return {
    hooks: {
      draw: [(u) => {
        const markers = getMarkers ? getMarkers() : [];
        if (!markers.length) return;
        const { ctx } = u;
        const { left, top, width, height } = u.bbox;
        const xmin = u.scales.x.min, xmax = u.scales.x.max;
        ctx.save();
        ctx.beginPath();
        ctx.rect(left, top, width, height);
        ctx.clip();
        ctx.lineWidth = 1.5 * uPlot.pxRatio;
        ctx.setLineDash([5 * uPlot.pxRatio, 3 * uPlot.pxRatio]);
        ctx.font = `${11 * uPlot.pxRatio}px system-ui, sans-serif`;
        ctx.textBaseline = 'top';
        let lastLabelX = -Infinity, row = 0;
        for (const m of markers) {
          if (!(m.t >= xmin && m.t <= xmax)) continue;
          const x = Math.round(u.valToPos(m.t, 'x', true));
          ctx.strokeStyle = m.color || '#8a2be2';
          ctx.beginPath();
          ctx.moveTo(x, top);
          ctx.lineTo(x, top + height);
          ctx.stroke();
          if (showLabels && m.label) {
            row = x - lastLabelX < 90 * uPlot.pxRatio ? (row + 1) % 3 : 0;
            lastLabelX = x;
            const tw = ctx.measureText(m.label).width;
            const y = top + 3 * uPlot.pxRatio + row * 14 * uPlot.pxRatio;
            ctx.fillStyle = 'rgba(255,255,255,0.85)';
            ctx.fillRect(x + 3 * uPlot.pxRatio, y - 1, tw + 6 * uPlot.pxRatio, 13 * uPlot.pxRatio);
            ctx.fillStyle = m.color || '#8a2be2';
            ctx.fillText(m.label, x + 6 * uPlot.pxRatio, y);
          }
        }
        ctx.restore();
      }],
    },
  };
}

/** Hatched bands over [t0, t1] intervals with no data (frames dropped by the server). */
function gapsPlugin(getGaps) {
  return {
    hooks: {
      drawClear: [(u) => {
        const gaps = getGaps ? getGaps() : [];
        if (!gaps.length) return;
        const { ctx } = u;
        const { top, height } = u.bbox;
        ctx.save();
        ctx.fillStyle = 'rgba(213, 94, 0, 0.13)';
        for (const g of gaps) {
          if (g.t1 < u.scales.x.min || g.t0 > u.scales.x.max) continue;
          const x0 = u.valToPos(g.t0, 'x', true), x1 = u.valToPos(g.t1, 'x', true);
          ctx.fillRect(x0, top, Math.max(2 * uPlot.pxRatio, x1 - x0), height);
        }
        ctx.restore();
      }],
    },
  };
}

/**
 * A time chart in `el`. series: [{label, stroke, dash, width, scale}]; y: {label, unit} or, for
 * two scales, y2: {label, scale}. onZoom(t0, t1) is called with a dragged window (the chart itself
 * does not zoom: the owner supplies new data); onReset on double click.
 */
export function timeChart(el, opts) {
  const { series, height = 200, syncKey, onZoom, onReset, markers, gaps, labelMarkers = false, xLabel = 't (s)' } = opts;
  const scales = { x: { time: false } };
  const axes = [
    { ...AXIS, label: xLabel, size: 36, labelSize: 14, values: opts.logX ? logTickValues : tickValues, ...(opts.logX ? { filter: keepSplits } : {}) },
    opts.logY ? { ...AXIS, label: opts.y.label, size: 70, labelSize: 16, scale: opts.y.scale || 'y', values: logTickValues, filter: keepSplits }
      : { ...AXIS, label: opts.y.label, size: 70, labelSize: 16, scale: opts.y.scale || 'y', splits: linearSplits, values: opts.y.label === 'µm' ? micrometreValues : linearValues },
  ];
  if (opts.y2) {
    scales[opts.y2.scale] = { auto: true };
    axes.push({ ...AXIS, label: opts.y2.label, scale: opts.y2.scale, side: 1, size: 70, labelSize: 16, grid: { show: false }, splits: linearSplits, values: linearValues });
  } else if (opts.rightPad) {
    // An empty right axis so stacked charts share one plot width (cursor lines line up).
    axes.push({ scale: opts.y.scale || 'y', side: 1, size: 70, labelSize: 16, label: '', grid: { show: false }, ticks: { show: false }, values: (u, sp) => sp.map(() => '') });
  }
  if (opts.yRange) scales[opts.y.scale || 'y'] = { range: opts.yRange };
  if (opts.logX) scales.x = { time: false, distr: 3 };
  if (opts.xRange) scales.x.range = () => opts.xRange;
  if (opts.logY) scales[opts.y.scale || 'y'] = { distr: 3 };
  const plugins = [markersPlugin(markers, labelMarkers), gapsPlugin(gaps)];
  const u = new uPlot({
    width: Math.max(300, el.clientWidth || 600),
    height,
    scales,
    axes,
    legend: { live: true },
    cursor: {
      sync: syncKey ? { key: syncKey, setSeries: false } : undefined,
      drag: { x: true, y: false, setScale: false },
      focus: { prox: 16 },
    },
    focus: { alpha: 0.35 },
    series: [
      { label: opts.xName || 't', value: (u, v) => (v == null ? '—' : (opts.xFormat ? opts.xFormat(v) : v.toFixed(4))) },
      ...series.map((s) => ({
        label: s.label,
        stroke: s.stroke,
        width: s.width || 1.25,
        dash: s.dash,
        scale: s.scale || opts.y.scale || 'y',
        spanGaps: s.spanGaps || false,
        ...(s.fill ? { fill: s.fill } : {}),
        ...(s.stepped ? { paths: uPlot.paths.stepped({ align: 1 }) } : {}),
        points: { show: false },
        show: s.show !== false,
        value: (u, v) => (v == null ? '—' : fmtVal(v)),
      })),
    ],
    hooks: {
      setSelect: [(u) => {
        if (u.select.width < 3) return;
        const t0 = u.posToVal(u.select.left, 'x');
        const t1 = u.posToVal(u.select.left + u.select.width, 'x');
        u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
        if (onZoom) onZoom(t0, t1);
      }],
    },
    plugins,
  }, opts.data || [[], ...series.map(() => [])], el);
  if (onReset) u.over.addEventListener('dblclick', () => onReset());
  const ro = new ResizeObserver(() => {
    const w = Math.max(300, el.clientWidth);
    if (Math.abs(w - u.width) > 1) u.setSize({ width: w, height: u.height });
  });
  ro.observe(el);
  const destroy = u.destroy.bind(u);
  u.destroy = () => { ro.disconnect(); destroy(); };
  return u;
}

/** An x-y chart (uPlot mode 2), one [xs, ys] per series: hysteresis loops. */
export function xyChart(el, opts) {
  const { series, height = 320 } = opts;
  const u = new uPlot({
    mode: 2,
    width: Math.max(260, el.clientWidth || 400),
    height,
    scales: { x: { time: false, auto: true }, y: { auto: true } },
    axes: [
      { ...AXIS, label: opts.xLabel, size: 36, labelSize: 14, splits: linearSplits, values: opts.xLabel === 'xd (µm)' ? micrometreValues : linearValues },
      { ...AXIS, label: opts.yLabel, size: 56, labelSize: 16, splits: linearSplits, values: opts.yLabel === 'x (µm)' ? micrometreValues : linearValues },
    ],
    legend: { live: false },
    cursor: { drag: { x: true, y: true, uni: 20, setScale: true }, points: { show: false } },
    series: [
      {},
      ...series.map((s) => ({
        label: s.label,
        stroke: s.stroke,
        width: s.width || 1.25,
        dash: s.dash,
        facets: [{ scale: 'x', auto: true }, { scale: 'y', auto: true }],
        paths: uPlot.paths.linear(),
        points: { show: false },
      })),
    ],
  }, [null, ...series.map((s) => s.data)], el);
  u.over.addEventListener('dblclick', () => {
    u.setScale('x', { min: null, max: null });
  });
  const ro = new ResizeObserver(() => {
    const w = Math.max(260, el.clientWidth);
    if (Math.abs(w - u.width) > 1) u.setSize({ width: w, height: u.height });
  });
  ro.observe(el);
  const destroy = u.destroy.bind(u);
  u.destroy = () => { ro.disconnect(); destroy(); };
  return u;
}

export function fmtVal(v) {
  if (!Number.isFinite(v)) return '—';
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 1e5 || a < 1e-3) return v.toExponential(3);
  return v.toPrecision(5);
}
