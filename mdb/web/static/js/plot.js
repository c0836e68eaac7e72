// A 2-D line plot on a <canvas>: labelled axes with units, ticks, and several series on one
// time axis. Used for the A/B overlay of a clip and a similar clip. Colours from theme.js.
import { theme } from "./theme.js";

/** Wrist speed (m/s) of a sampled path: times (n,) s, points (n, 3) m -> {times, values}. */
export function speed(times, points, { smooth = 5 } = {}) {
  const n = times.length;
  const raw = [];
  const mid = [];
  for (let i = 1; i < n; i++) {
    const dt = times[i] - times[i - 1];
    if (dt <= 0) continue;
    const d = Math.hypot(
      points[i][0] - points[i - 1][0],
      points[i][1] - points[i - 1][1],
      points[i][2] - points[i - 1][2],
    );
    raw.push(d / dt);
    mid.push((times[i] + times[i - 1]) / 2);
  }
  // A centred moving average: finite differences of marker positions are noisy.
  const half = Math.max(0, Math.floor(smooth / 2));
  const values = raw.map((_, i) => {
    let sum = 0;
    let count = 0;
    for (let j = Math.max(0, i - half); j <= Math.min(raw.length - 1, i + half); j++) {
      sum += raw[j];
      count++;
    }
    return sum / count;
  });
  return { times: mid, values };
}

/** The part of a series with start <= t <= end, shifted so that `start` is time 0. */
export function between(series, start, end) {
  const times = [];
  const values = [];
  series.times.forEach((t, i) => {
    if (t >= start - 1e-9 && t <= end + 1e-9) {
      times.push(t - start);
      values.push(series.values[i]);
    }
  });
  return { times, values };
}

function niceStep(range, count) {
  const raw = range / Math.max(count, 1);
  const power = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * power >= raw) return m * power;
  return 10 * power;
}

function ticks(lo, hi, count) {
  const step = niceStep(hi - lo || 1, count);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-6; v += step) {
    out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  }
  return { step, values: out };
}

function label(v) {
  return String(Number(v.toPrecision(6)));
}

/**
 * Draw series on the canvas. series: [{times, values, role, dashed}] (role: a theme.js colour
 * name, e.g. "query", "compare"); xLabel/yLabel include units.
 * The canvas keeps its CSS size and is drawn at the device pixel ratio. cursor: an x value
 * (s) drawn as a vertical line (the transport's time), or null; its pixel column is kept in
 * canvas.dataset.cursor.
 */
export function drawPlot(canvas, series, { xLabel, yLabel, cursor = null }) {
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 760;
  const height = canvas.clientHeight || 260;
  canvas.width = Math.round(width * ratio);
  canvas.height = Math.round(height * ratio);
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, width, height);
  const colours = theme();
  ctx.fillStyle = colours.plotBackground;
  ctx.fillRect(0, 0, width, height);

  const margin = { left: 62, right: 16, top: 14, bottom: 44 };
  const plotW = width - margin.left - margin.right;
  const plotH = height - margin.top - margin.bottom;
  const all = series.filter((s) => s.times.length > 1);
  let xMax = 0;
  let yMax = 0;
  for (const s of all) {
    xMax = Math.max(xMax, ...s.times);
    yMax = Math.max(yMax, ...s.values);
  }
  xMax = xMax || 1;
  yMax = (yMax || 1) * 1.05;
  const x = (t) => margin.left + (t / xMax) * plotW;
  const y = (v) => margin.top + plotH - (v / yMax) * plotH;

  ctx.font = "12px system-ui, sans-serif";
  ctx.strokeStyle = colours.plotGrid;
  ctx.fillStyle = colours.muted;
  ctx.lineWidth = 1;
  const xt = ticks(0, xMax, 8);
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  for (const v of xt.values) {
    ctx.beginPath();
    ctx.moveTo(x(v), margin.top);
    ctx.lineTo(x(v), margin.top + plotH);
    ctx.stroke();
    ctx.fillText(label(v), x(v), margin.top + plotH + 5);
  }
  const yt = ticks(0, yMax, 5);
  ctx.textAlign = "right";
  ctx.textBaseline = "middle";
  for (const v of yt.values) {
    ctx.beginPath();
    ctx.moveTo(margin.left, y(v));
    ctx.lineTo(margin.left + plotW, y(v));
    ctx.stroke();
    ctx.fillText(label(v), margin.left - 6, y(v));
  }
  ctx.strokeStyle = colours.muted;
  ctx.strokeRect(margin.left, margin.top, plotW, plotH);

  ctx.fillStyle = colours.ink;
  ctx.textAlign = "center";
  ctx.textBaseline = "bottom";
  ctx.fillText(xLabel, margin.left + plotW / 2, height - 4);
  ctx.save();
  ctx.translate(14, margin.top + plotH / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textBaseline = "middle";
  ctx.fillText(yLabel, 0, 0);
  ctx.restore();

  ctx.save();
  ctx.beginPath();
  ctx.rect(margin.left, margin.top, plotW, plotH);
  ctx.clip();
  ctx.lineWidth = 2.5;
  ctx.lineJoin = "round";
  for (const s of all) {
    ctx.strokeStyle = colours[s.role] || colours.ink;
    ctx.setLineDash(s.dashed ? [7, 4] : []);
    ctx.beginPath();
    s.times.forEach((t, i) => {
      if (i === 0) ctx.moveTo(x(t), y(s.values[i]));
      else ctx.lineTo(x(t), y(s.values[i]));
    });
    ctx.stroke();
  }
  delete canvas.dataset.cursor;
  if (cursor !== null && all.length && cursor >= 0 && cursor <= xMax) {
    ctx.strokeStyle = colours.ink;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    ctx.moveTo(x(cursor), margin.top);
    ctx.lineTo(x(cursor), margin.top + plotH);
    ctx.stroke();
    canvas.dataset.cursor = String(Math.round(x(cursor)));
  }
  ctx.restore();
}
