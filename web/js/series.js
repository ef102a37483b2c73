// Sample storage and min/max decimation for the charts. Pure functions over typed arrays, no DOM.

/**
 * Growable column store for a live stream: `t` in Float64, channels in Float32 (7 significant
 * digits: sub-picometre at a 20 um stroke). When `capacity` is reached the oldest half is dropped,
 * so memory stays bounded on very long runs. A gap (dropped frames) is stored as one NaN row so
 * every line breaks there instead of drawing a straight segment across missing data.
 */
export class ColumnStore {
  constructor(channels, capacity) {
    this.channels = channels.filter((c) => c !== 't');
    this.capacity = Math.max(1024, capacity | 0);
    this.size = Math.min(this.capacity, 8192);
    this.t = new Float64Array(this.size);
    this.cols = Object.fromEntries(this.channels.map((c) => [c, new Float32Array(this.size)]));
    this.n = 0;
    this.discarded = 0; // samples dropped from the front to respect capacity
  }

  ensure(extra) {
    const need = this.n + extra;
    if (need > this.capacity) {
      const keep = Math.max(0, Math.min(this.n, Math.floor(this.capacity / 2) - extra));
      const drop = this.n - keep;
      this.t.copyWithin(0, drop, this.n);
      for (const c of this.channels) this.cols[c].copyWithin(0, drop, this.n);
      this.n = keep;
      this.discarded += drop;
    }
    if (this.n + extra > this.size) {
      let size = this.size;
      while (size < this.n + extra) size *= 2;
      size = Math.min(Math.max(size, this.n + extra), this.capacity);
      const t = new Float64Array(size);
      t.set(this.t.subarray(0, this.n));
      this.t = t;
      for (const c of this.channels) {
        const a = new Float32Array(size);
        a.set(this.cols[c].subarray(0, this.n));
        this.cols[c] = a;
      }
      this.size = size;
    }
  }

  /** Appends a frame's columns ({"t": [...], "x": [...]}). */
  push(columns) {
    const t = columns.t;
    if (!t || t.length === 0) return 0;
    const m = t.length;
    this.ensure(m);
    this.t.set(t, this.n);
    for (const c of this.channels) {
      const src = columns[c];
      const dst = this.cols[c];
      if (src && src.length === m) {
        for (let i = 0; i < m; i++) { const v = src[i]; dst[this.n + i] = v === null ? NaN : v; }
      } else {
        dst.fill(NaN, this.n, this.n + m);
      }
    }
    this.n += m;
    return m;
  }

  /** Breaks every line at time `t` (between the last stored sample and the next). */
  pushGap(t) {
    this.ensure(1);
    this.t[this.n] = t;
    for (const c of this.channels) this.cols[c][this.n] = NaN;
    this.n += 1;
  }

  get tFirst() { return this.n ? this.t[0] : NaN; }
  get tLast() { return this.n ? this.t[this.n - 1] : NaN; }

  /** Index of the first sample with t >= x. */
  lowerBound(x) {
    let lo = 0;
    let hi = this.n;
    while (lo < hi) {
      const mid = (lo + hi) >>> 1;
      if (this.t[mid] < x) lo = mid + 1; else hi = mid;
    }
    return lo;
  }
}

/**
 * Min/max decimation of aligned columns over [i0, i1): the range is cut into `buckets` buckets and
 * each keeps, for every series, the samples holding its minimum and its maximum (the union of
 * those indices, in time order, so all series stay aligned on real samples), plus the first and
 * last samples. A NaN anywhere in a bucket is kept too (it marks a gap). Below 4 x buckets samples
 * the data pass through untouched. Returns uPlot's [t, ...series] with null for NaN.
 */
export function decimate(t, series, i0, i1, buckets) {
  const n = i1 - i0;
  if (n <= 0) return [[], ...series.map(() => [])];
  if (n <= buckets * 4) {
    const out = [Array.from(t.subarray(i0, i1))];
    for (const s of series) {
      const a = new Array(n);
      for (let i = 0; i < n; i++) { const v = s[i0 + i]; a[i] = Number.isNaN(v) ? null : v; }
      out.push(a);
    }
    return out;
  }
  const idx = [];
  const per = n / buckets;
  const pick = new Int32Array(series.length * 2 + 1);
  for (let b = 0; b < buckets; b++) {
    const a0 = i0 + Math.floor(b * per);
    const a1 = Math.min(i1, i0 + Math.floor((b + 1) * per));
    if (a1 <= a0) continue;
    let k = 0;
    let nanAt = -1;
    for (const s of series) {
      let mn = Infinity, mx = -Infinity, imn = -1, imx = -1;
      for (let i = a0; i < a1; i++) {
        const v = s[i];
        if (v < mn) { mn = v; imn = i; }
        if (v > mx) { mx = v; imx = i; }
        if (nanAt < 0 && v !== v) nanAt = i;
      }
      if (imn >= 0) pick[k++] = imn;
      if (imx >= 0) pick[k++] = imx;
    }
    if (nanAt >= 0) pick[k++] = nanAt;
    if (b === 0) pick[k++] = i0;
    if (b === buckets - 1) pick[k++] = i1 - 1;
    const sub = Array.from(pick.subarray(0, k)).sort((p, q) => p - q);
    let last = -1;
    for (const i of sub) if (i !== last) { idx.push(i); last = i; }
  }
  const out = [idx.map((i) => t[i])];
  for (const s of series) out.push(idx.map((i) => { const v = s[i]; return Number.isNaN(v) ? null : v; }));
  return out;
}

/** In-place radix-2 FFT of (re, im), length a power of two. */
export function fft(re, im) {
  const n = re.length;
  for (let i = 1, j = 0; i < n; i++) {
    let bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) {
      [re[i], re[j]] = [re[j], re[i]];
      [im[i], im[j]] = [im[j], im[i]];
    }
  }
  for (let len = 2; len <= n; len <<= 1) {
    const ang = (-2 * Math.PI) / len;
    const wr = Math.cos(ang), wi = Math.sin(ang);
    for (let i = 0; i < n; i += len) {
      let cr = 1, ci = 0;
      for (let j = 0; j < len / 2; j++) {
        const ar = re[i + j], ai = im[i + j];
        const br = re[i + j + len / 2] * cr - im[i + j + len / 2] * ci;
        const bi = re[i + j + len / 2] * ci + im[i + j + len / 2] * cr;
        re[i + j] = ar + br; im[i + j] = ai + bi;
        re[i + j + len / 2] = ar - br; im[i + j + len / 2] = ai - bi;
        const nr = cr * wr - ci * wi;
        ci = cr * wi + ci * wr;
        cr = nr;
      }
    }
  }
}

/**
 * Single-sided amplitude spectrum of uniformly sampled `x` (mean removed, Hann window, amplitude
 * corrected so a sine of amplitude A reads A). Uses the last power-of-two samples. Returns
 * {f, a, n} without the DC bin.
 */
export function amplitudeSpectrum(x, dt, maxN = 16384) {
  let n = 1;
  while (n * 2 <= Math.min(x.length, maxN)) n *= 2;
  if (n < 16) return { f: [], a: [], n: 0 };
  const off = x.length - n;
  let mean = 0;
  for (let i = 0; i < n; i++) mean += x[off + i] || 0;
  mean /= n;
  const re = new Float64Array(n), im = new Float64Array(n);
  let wsum = 0;
  for (let i = 0; i < n; i++) {
    const w = 0.5 - 0.5 * Math.cos((2 * Math.PI * i) / (n - 1));
    wsum += w;
    re[i] = ((x[off + i] || 0) - mean) * w;
  }
  fft(re, im);
  const f = [], a = [];
  for (let k = 1; k <= n / 2; k++) {
    f.push(k / (n * dt));
    a.push((2 * Math.hypot(re[k], im[k])) / wsum);
  }
  return { f, a, n };
}

/** Peak-hold decimation of a spectrum onto `bins` log-spaced frequency bins (peaks stay visible). */
export function logPeakBins(f, a, bins = 600) {
  if (f.length <= bins) return { f, a };
  const lo = Math.log(f[0]), hi = Math.log(f[f.length - 1]);
  const of = [], oa = [];
  let b = -1, bestA = -Infinity, bestF = 0;
  for (let i = 0; i < f.length; i++) {
    const nb = Math.min(bins - 1, Math.floor(((Math.log(f[i]) - lo) / (hi - lo)) * bins));
    if (nb !== b) {
      if (b >= 0) { of.push(bestF); oa.push(bestA); }
      b = nb; bestA = -Infinity;
    }
    if (a[i] > bestA) { bestA = a[i]; bestF = f[i]; }
  }
  of.push(bestF); oa.push(bestA);
  return { f: of, a: oa };
}

/**
 * The histogram as drawn (a stepped line, log axes): xs are the bins' edges, ys[i] the count of
 * [xs[i], xs[i+1]) (null for none: log y), the first bin from bin/2 (a log axis has no 0). The
 * server's last bin collects every sample beyond the bins: when the max lies beyond them, that
 * bin's bar reaches the max, so the chart covers it.
 */
export function histogramBars(hist, maxUs) {
  const counts = Array.isArray(hist && hist.counts) ? hist.counts : [];
  const bin = (hist && hist.bin_us) || 1;
  const n = counts.length;
  if (!n) return { xs: [], ys: [], overflow: null, top: bin };
  const overflow = Number.isFinite(maxUs) && maxUs > n * bin;
  const top = overflow ? maxUs : n * bin;
  const xs = counts.map((_, i) => (i === 0 ? bin / 2 : i * bin));
  const ys = counts.map((c) => (c > 0 ? c : null));
  xs.push(top);
  ys.push(ys[n - 1]);
  return { xs, ys, overflow: overflow ? { from: (n - 1) * bin, to: maxUs, count: counts[n - 1] } : null, top };
}
