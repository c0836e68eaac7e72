// One clip: the 3-D wrist path with its targets, a time slider that moves a marker along the
// path and drives the playback video (and follows it while it plays), the Similar panel with
// an A/B comparison (the other clip's path, skeleton and marker in the 3-D view, and an
// overlay of wrist speed), a part-query (segments.json), downloads, and the paper's figures.
// The time (t=), the part (start=, end=) and the compared clip (compare=, cstart=, cend=) are
// in the URL, so a link restores them.
import { SPEEDS, Transport } from "./transport.js";
import { PathView, formatLength } from "./view3d.js";
import { between, drawPlot, speed } from "./plot.js";
import { theme } from "./theme.js";
import {
  abandonOnLeave,
  bracket,
  clearError,
  debounce,
  el,
  getJSON,
  interpolate,
  loadMedia,
  plain,
  reportError,
  resultHref,
  showError,
  watchRender,
} from "./api.js";

const $ = (id) => document.getElementById(id);
const slider = $("time-slider");
const readout = $("time-readout");
const video = $("video");
const list = $("similar-list");
const overlay = $("overlay");
const legend = $("overlay-legend");
const segStart = $("seg-start");
const segEnd = $("seg-end");

// The key exactly as the server percent-encoded it: never decoded or re-encoded here.
const key = location.pathname.replace(/^\/clips\//, "").replace(/\/$/, "");
const clipCache = new Map();
let clip = null;
let view = null;
let mode = { kind: "similar", start: null, end: null };
let selected = null;
let skeleton = null;
let transport = null;
let partnerMarker = null;
let partnerPoints = null; // the other wrist at the samples' times, gaps filled from before
let overlayDrawn = null; // {series, qStart}: the overlay's curves, redrawn with the cursor
// B of the A/B comparison: {key, name, start, end (s, its span), qStart (s, A's span start),
// times, points (its samples moved onto A's span), skeleton: {times, frames, handle} | null}
let compared = null;
const initial = new URLSearchParams(location.search);

/** A finite number from the URL the page was opened with, or null. */
function urlNumber(name) {
  const text = initial.get(name);
  if (text === null || text.trim() === "") return null;
  const n = Number(text);
  return Number.isFinite(n) ? n : null;
}

/** This page's link: the clip, the transport's time, the part queried and the comparison. */
function shareURL() {
  const params = new URLSearchParams();
  if (transport && Math.abs(transport.t - clip.start_time) > 1e-6) params.set("t", transport.t.toFixed(3));
  if (mode.kind === "segments") {
    params.set("start", mode.start.toFixed(3));
    params.set("end", mode.end.toFixed(3));
  }
  if (compared) {
    params.set("compare", compared.key);
    params.set("cstart", compared.start.toFixed(3));
    params.set("cend", compared.end.toFixed(3));
  }
  const query = params.toString();
  return `${location.pathname}${query ? `?${query}` : ""}`;
}

// written when the time rests (not on every frame while playing) and on every other change
const syncURL = debounce(() => {
  if (!document.body.dataset.restored) return; // the URL's own state is still being restored
  history.replaceState(null, "", shareURL());
  document.body.dataset.url = shareURL();
}, 250);

function fetchClip(k) {
  if (!clipCache.has(k)) {
    const pending = getJSON(`/clips/${k}.json?max_samples=2000`);
    pending.catch(() => clipCache.delete(k));
    clipCache.set(k, pending);
  }
  return clipCache.get(k);
}

function endTime(c) {
  const times = c.samples.times;
  return times.length ? times[times.length - 1] : c.start_time + c.duration;
}

/** A skeleton's pose at time t: each point linearly between the two nearest frames. */
function poseAt(t, { times, frames } = skeleton) {
  const { lo, hi, w } = bracket(times, t);
  if (lo === hi) return frames[lo];
  return frames[lo].map((a, i) => {
    const b = frames[hi][i];
    if (!a || !b) return a || b;
    return [0, 1, 2].map((k) => a[k] + w * (b[k] - a[k]));
  });
}

/** Both wrists of a two-wrist clip: the other one dashed, in its own colour, labelled. */
function drawPartner() {
  const legend = $("wrist-legend");
  const side = (s) => (s === "L" ? "left" : "right");
  const own = el("span", { class: "wrist-own" }, `${side(clip.side)} wrist (this clip)`);
  if (!clip.partner) {
    legend.replaceChildren(own);
    return;
  }
  let last = null;
  partnerPoints = clip.partner.points.map((p) => (p ? (last = p) : last));
  const first = partnerPoints.find((p) => p);
  partnerPoints = partnerPoints.map((p) => p || first);
  view.addPath(
    clip.partner.points.filter((p) => p),
    { role: "partner", dashed: true },
  );
  partnerMarker = view.addMarker({ role: "partner", shape: "cube" });
  legend.replaceChildren(
    own,
    el(
      "a",
      { class: "wrist-other", href: `/clips/${clip.partner.key}` },
      `${side(clip.partner.side)} wrist (${clip.partner.name}, dashed)`,
    ),
  );
  document.body.dataset.partner = clip.partner.key;
}

/** The scale bar (a round length at the orbit centre's distance) and the grid's size. */
function showScale() {
  if (!view || !view.info) return;
  const { metres, pixels } = view.scaleBar();
  $("scale-bar").style.width = `${pixels.toFixed(1)}px`;
  $("scale-label").textContent = formatLength(metres);
  $("grid-label").textContent =
    `grid: ${formatLength(view.info.cell)} squares, ${formatLength(view.info.size)} across`;
}

/** Fetch and draw the clip's skeleton or markers (skeleton.json), and say where it is from. */
async function loadSkeleton() {
  const note = $("skeleton-note");
  skeleton = await getJSON(`/clips/${clip.key}/skeleton.json?max_frames=300`);
  view.setSkeleton(skeleton.edges, skeleton.frames);
  view.setSkeletonPose(poseAt(transport.t));
  const from = skeleton.source === "capture" ? "from the capture file" : "from the store";
  note.textContent = `Skeleton ${from}: ${skeleton.note}.`;
  document.body.dataset.skeleton = skeleton.source;
}

/** Show time t (s, the clip's time line): the marker, the skeleton, the slider, the readout
 * and the overlay's cursor. The transport calls it; the video follows the transport. */
function showTime(t) {
  const p = interpolate(clip.samples.times, clip.samples.points, t);
  view.setMarker(p);
  if (partnerMarker) view.moveMarker(partnerMarker, interpolate(clip.samples.times, partnerPoints, t));
  if (skeleton) view.setSkeletonPose(poseAt(t));
  if (compared) {
    const u = comparedTime(t);
    view.moveComparison(interpolate(compared.times, compared.points, u));
    if (compared.skeleton) view.setSkeletonPose(poseAt(u, compared.skeleton), compared.skeleton.handle);
  }
  slider.value = String(t);
  readout.textContent = `${t.toFixed(2)} s`;
  if (overlayDrawn) drawOverlay();
  syncURL();
}

/** B's time at A's time t: the two spans start together, B held at its span's ends. */
function comparedTime(t) {
  return Math.min(compared.end, Math.max(compared.start, compared.start + (t - compared.qStart)));
}

function drawOverlay() {
  const { series, qStart } = overlayDrawn;
  const t = transport ? transport.t : clip.start_time;
  drawPlot(overlay, series, {
    xLabel: "time from the start of each span (s)",
    yLabel: "wrist speed (m/s)",
    cursor: t - qStart,
  });
}

function transportState() {
  $("play").textContent = transport.playing ? "Pause" : "Play";
  $("play").setAttribute("aria-pressed", String(transport.playing));
  $("speed").value = String(transport.speed);
  $("loop").checked = transport.loop;
  document.body.dataset.playing = transport.playing ? (transport.direction > 0 ? "forward" : "backward") : "";
}

function setupTransport() {
  slider.min = String(clip.start_time);
  slider.max = String(endTime(clip));
  slider.step = "any";
  slider.value = String(clip.start_time);
  transport = new Transport({
    start: clip.start_time,
    end: endTime(clip),
    frame: 1 / clip.rate,
    onTime: showTime,
    onState: transportState,
  });
  transport.attachVideo(video, clip.start_time);
  transport.bindKeys(document);
  slider.addEventListener("input", () => transport.seek(Number(slider.value)));
  $("speed").replaceChildren(...SPEEDS.map((v) => el("option", { value: String(v) }, `${v}×`)));
  $("speed").addEventListener("change", () => transport.setSpeed(Number($("speed").value)));
  $("loop").addEventListener("change", () => transport.setLoop($("loop").checked));
  $("play").addEventListener("click", () => transport.toggle());
  $("step-back").addEventListener("click", () => transport.step(-1));
  $("step-forward").addEventListener("click", () => transport.step(1));
  transportState();
  showTime(clip.start_time);
}

/** The video and the figures are rendered on first request: at most two at once from here. */
function loadMediaFiles() {
  const note = $("video-note");
  const stopWatching = watchRender(`/clips/${clip.key}/video/progress.json`, note, $("video-progress"));
  abandonOnLeave(video);
  const shown = loadMedia(video, `/clips/${clip.key}/video.mp4`, "loadedmetadata").then(
    // A retried load starts the video at 0 again: put it back at the slider's time.
    () => {
      stopWatching();
      note.textContent = "Rendered by the SMM, then cached; video time 0 is the clip's first sample.";
      // the video follows the transport from now on: put it at the transport's time
      transport.seek(transport.t);
      transport.followWithVideo();
    },
    (err) => {
      stopWatching();
      note.textContent = `video: ${err.message}`;
      showError(`video: ${err.message}`);
    },
  );
  const figure = (id) =>
    loadMedia($(id), `/clips/${clip.key}/${id}.png`, "load").catch((err) => {
      showError(`${id}: ${err.message}`);
    });
  figure("fig2").then(() => shown.then(() => figure("fig4")));
}

function drawClip() {
  document.title = `${clip.name} · mdb`;
  $("clip-name").textContent = clip.name;
  for (const [id, file] of [
    ["dl-capture", "capture"],
    ["dl-samples-csv", "samples.csv"],
    ["dl-samples-json", "samples.json"],
    ["dl-targets-csv", "targets.csv"],
    ["dl-targets-json", "targets.json"],
  ]) {
    $(id).href = `/clips/${clip.key}/${file}`;
  }
  $("clip-meta").replaceChildren(
    ...[
      clip.format,
      `${plain(clip.rate)} Hz`,
      `${clip.frames} frames`,
      `${Number(clip.duration).toFixed(2)} s`,
      `${clip.targets} targets`,
      `RMS ${Number(clip.rms_mm).toFixed(2)} mm`,
      `folder ${clip.folder}`,
      `points ${clip.points.join(", ")}`,
    ].map((text) => el("span", {}, text)),
  );
  view = new PathView($("view3d"), { vertical: clip.vertical, side: clip.side });
  view.onRender = showScale;
  view.setPath(clip.samples.points);
  view.setTargets(clip.targets_data.points);
  view.addMarker();
  drawPartner();
  setupTransport();
  loadSkeleton().catch((err) => {
    $("skeleton-note").textContent = `skeleton: ${err.message}`;
  });
  segStart.min = segEnd.min = String(clip.start_time);
  segStart.max = segEnd.max = String(endTime(clip));
  const span = endTime(clip) - clip.start_time;
  segStart.value = (clip.start_time + span * 0.25).toFixed(2);
  segEnd.value = (clip.start_time + span * 0.5).toFixed(2);
  const t = urlNumber("t");
  if (t !== null) transport.seek(t);
  loadMediaFiles();
}

function drawResults(answer) {
  list.replaceChildren();
  selected = null;
  $("similar-empty").hidden = answer.results.length > 0;
  for (const r of answer.results) {
    // a result opens at its matched span (and, for a part, with that span as its part)
    const href = resultHref(r, { part: mode.kind === "segments" });
    const item = el(
      "li",
      { dataset: { key: r.key } },
      el("a", { href, class: "name", title: r.name }, r.name),
      el("span", { class: "distance", title: "descriptor distance" }, `d ${Number(r.distance).toFixed(3)}`),
      el("span", { class: "span muted" }, `${Number(r.start).toFixed(2)}–${Number(r.end).toFixed(2)} s`),
      el("button", { type: "button", class: "compare" }, "compare"),
    );
    if (r.copies && r.copies.length) {
      // the same capture stored more than once: shown once, its copies named
      const copies = el("span", { class: "copies muted" }, `${r.copies.length + 1} copies: `);
      r.copies.forEach((c, i) => {
        if (i) copies.append(", ");
        copies.append(el("a", { href: `/clips/${c.key}`, title: c.name }, c.name));
      });
      item.append(copies);
    }
    item.querySelector("button.compare").addEventListener("click", () => {
      compare(r, item).catch(reportError);
    });
    list.append(item);
  }
  document.body.dataset.similar = String(Number(document.body.dataset.similar || 0) + 1);
}

async function loadSimilar() {
  mode = { kind: "similar", start: null, end: null };
  $("similar-title").textContent = "Similar clips";
  $("find-similar").hidden = true;
  view.setSpan(null);
  drawResults(await getJSON(`/clips/${clip.key}/similar.json?k=10`));
  clearOverlay();
  syncURL();
}

async function loadSegments() {
  const start = Number(segStart.value);
  const end = Number(segEnd.value);
  if (!(Number.isFinite(start) && Number.isFinite(end) && start < end)) {
    showError(`the part's start (${segStart.value} s) must be before its end (${segEnd.value} s)`);
    return;
  }
  const params = new URLSearchParams({ start: String(start), end: String(end), k: "10" });
  const answer = await getJSON(`/clips/${clip.key}/segments.json?${params}`);
  clearError();
  mode = { kind: "segments", start, end };
  $("similar-title").textContent = `Segments like ${start.toFixed(2)}–${end.toFixed(2)} s of this clip`;
  $("find-similar").hidden = false;
  const { times, points } = clip.samples;
  const part = [];
  times.forEach((t, i) => {
    if (t >= start && t <= end) part.push(points[i]);
  });
  view.setSpan([interpolate(times, points, start), ...part, interpolate(times, points, end)]);
  drawResults(answer);
  clearOverlay();
  syncURL();
}

function clearOverlay() {
  overlayDrawn = null;
  drawPlot(overlay, [], { xLabel: "time from the start of each span (s)", yLabel: "wrist speed (m/s)" });
  legend.replaceChildren(el("span", { class: "muted" }, "Press “compare” on a result to overlay it on this clip."));
  if (compared) {
    if (compared.skeleton) view.removeSkeleton(compared.skeleton.handle);
    view.setComparison(null);
    compared = null;
  }
  $("ab-legend").hidden = true;
  delete document.body.dataset.overlay;
  selected?.classList.remove("selected");
}

/** Points of a sampled path inside [start, end] s, with the ends interpolated. */
function pointsBetween(times, points, start, end) {
  const inside = [];
  times.forEach((t, i) => {
    if (t > start && t < end) inside.push(points[i]);
  });
  return [interpolate(times, points, start), ...inside, interpolate(times, points, end)];
}

/** A point of a clip whose vertical is `from` in the axes of one whose vertical is `to`
 * (a proper rotation about x: y-up (x, y, z) is z-up (x, -z, y)). */
function reorient(p, from, to) {
  if (!p || from === to) return p;
  if (from === "y" && to === "z") return [p[0], -p[2], p[1]];
  if (from === "z" && to === "y") return [p[0], p[2], -p[1]];
  return p;
}

function centroid(points) {
  const c = [0, 0, 0];
  for (const p of points) for (let k = 0; k < 3; k++) c[k] += p[k] / points.length;
  return c;
}

/** A/B: result (B) over this clip (A) on one time line, both spans starting together. B's
 * path, skeleton and marker are drawn in the 3-D view, turned to A's vertical and moved so
 * that the centres of the two spans meet (the legend says by how much); the overlay plots
 * both wrist speeds. */
async function compare(result, item) {
  const other = await fetchClip(result.key);
  const qStart = mode.kind === "segments" ? mode.start : clip.start_time;
  const qEnd = mode.kind === "segments" ? mode.end : endTime(clip);
  const start = Number(result.start);
  const end = Number(result.end);
  clearOverlay();
  const query = between(speed(clip.samples.times, clip.samples.points), qStart, qEnd);
  const match = between(speed(other.samples.times, other.samples.points), start, end);
  overlayDrawn = {
    series: [
      { ...query, role: "query" },
      { ...match, role: "compare", dashed: true },
    ],
    qStart,
  };
  drawOverlay();
  const turned = other.samples.points.map((p) => reorient(p, other.vertical, clip.vertical));
  const aSpan = pointsBetween(clip.samples.times, clip.samples.points, qStart, qEnd);
  const bSpan = pointsBetween(other.samples.times, turned, start, end);
  const a = centroid(aSpan);
  const b = centroid(bSpan);
  const shift = [0, 1, 2].map((k) => a[k] - b[k]);
  const moved = (p) => (p ? [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]] : p);
  compared = {
    key: result.key,
    name: other.name,
    start,
    end,
    qStart,
    times: other.samples.times,
    points: turned.map(moved),
    shift, // B moved onto A's span (m), its skeleton too
    skeleton: null,
  };
  view.setComparison(bSpan.map(moved));
  const swatch = (cls) => el("span", { class: cls });
  legend.replaceChildren(
    swatch("line-a"),
    `A: ${clip.name} ${qStart.toFixed(2)}–${qEnd.toFixed(2)} s`,
    swatch("line-b"),
    `B: ${other.name} ${start.toFixed(2)}–${end.toFixed(2)} s`,
  );
  const distance = Math.hypot(...shift);
  $("ab-legend").replaceChildren(
    el("span", {}, swatch("line-a"), swatch("mark-a"), `A: this clip, ${qStart.toFixed(2)}–${qEnd.toFixed(2)} s`),
    el(
      "span",
      {},
      swatch("line-b"),
      swatch("mark-b"),
      el("a", { href: resultHref(result, { part: mode.kind === "segments" }) }, `B: ${other.name}`),
      ` ${start.toFixed(2)}–${end.toFixed(2)} s, moved ${formatLength(distance)} onto A`,
      other.vertical !== clip.vertical ? ` and turned ${other.vertical}-up to ${clip.vertical}-up` : "",
    ),
  );
  $("ab-legend").hidden = false;
  selected = item || null;
  item?.classList.add("selected");
  document.body.dataset.overlay = result.key;
  showTime(transport.t);
  loadComparedSkeleton(compared, other).catch(() => {
    // B without its skeleton: the path and marker are there
  });
}

/** B's skeleton, moved as its path was, posed at B's time. */
async function loadComparedSkeleton(b, other) {
  const answer = await getJSON(`/clips/${b.key}/skeleton.json?max_frames=300`);
  if (compared !== b) return; // another comparison since
  const frames = answer.frames.map((pose) =>
    pose.map((p) => {
      const q = reorient(p, other.vertical, clip.vertical);
      return q ? [q[0] + b.shift[0], q[1] + b.shift[1], q[2] + b.shift[2]] : q;
    }),
  );
  const inSpan = frames.filter((_, i) => answer.times[i] >= b.start - 1e-9 && answer.times[i] <= b.end + 1e-9);
  const handle = view.setSkeleton(answer.edges, inSpan.length ? inSpan : frames, { role: "compare" });
  b.skeleton = { times: answer.times, frames, handle };
  showTime(transport.t);
  document.body.dataset.comparedSkeleton = b.key;
}

/** Open the comparison the URL names (compare=, cstart=, cend=). */
async function compareFromURL() {
  const key = initial.get("compare");
  if (!key) return;
  const other = await fetchClip(key);
  const start = urlNumber("cstart") ?? other.start_time;
  const end = urlNumber("cend") ?? endTime(other);
  const item = [...list.children].find(
    (li) => li.dataset.key === key,
  );
  await compare({ key, name: other.name, start, end }, item);
}

function nowInto(input) {
  input.value = Number(slider.value).toFixed(2);
}

async function main() {
  clip = await getJSON(`/clips/${key}.json?max_samples=2000`);
  clipCache.set(clip.key, Promise.resolve(clip));
  drawClip();
  window.mdbView = {
    markerPosition: () => view.markerPosition(),
    comparisonPosition: () => view.comparisonPosition(),
    compared: () => (compared ? { key: compared.key, start: compared.start, end: compared.end } : null),
    colours: () => theme(),
    shareURL: () => shareURL(),
    skeleton: () => skeleton,
    skeletonPose: (t) => (skeleton ? poseAt(t) : null),
    setTime: (t) => transport.seek(t),
    transport: () => ({
      t: transport.t,
      playing: transport.playing,
      speed: transport.speed,
      direction: transport.direction,
      loop: transport.loop,
    }),
    clip,
    view,
  };
  document.body.dataset.ready = "1";
  $("seg-start-now").addEventListener("click", () => nowInto(segStart));
  $("seg-end-now").addEventListener("click", () => nowInto(segEnd));
  $("find-segments").addEventListener("click", () => loadSegments().catch(reportError));
  $("find-similar").addEventListener("click", () => loadSimilar().catch(reportError));
  $("copy-link").addEventListener("click", async () => {
    const url = new URL(shareURL(), location.href).href;
    try {
      await navigator.clipboard.writeText(url);
      $("copy-note").textContent = "link copied";
    } catch {
      $("copy-note").textContent = url; // no clipboard here (not a secure context): show it
    }
  });
  const start = urlNumber("start");
  const end = urlNumber("end");
  if (start !== null && end !== null && start < end) {
    segStart.value = String(start);
    segEnd.value = String(end);
    await loadSegments();
  } else {
    await loadSimilar();
  }
  await compareFromURL().catch(reportError);
  document.body.dataset.restored = "1";
  syncURL();
}

main().catch(reportError);
