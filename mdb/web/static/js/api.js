// Shared helpers of the mdb pages: JSON fetches that surface the API's {"error": ...} messages,
// the visible #error box, small formatters and DOM helpers. Plain ES module, no dependencies.

/** Fetch a JSON route; throw an Error carrying the API's one-line message on any failure. */
export async function getJSON(url, { signal } = {}) {
  let response;
  try {
    response = await fetch(url, { signal, headers: { Accept: "application/json" } });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new Error(`cannot reach the mdb service (${url}): ${err.message}`);
  }
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  if (!response.ok || body === null || (typeof body === "object" && "error" in body)) {
    const message = body && body.error ? body.error : `${response.status} ${response.statusText}`;
    const error = new Error(message);
    error.status = response.status;
    throw error;
  }
  return body;
}

/** Links to a result: the clip page at the matched span (t, and the part for parts). */
export function resultHref(result, { part = false } = {}) {
  const params = new URLSearchParams({ t: Number(result.start).toFixed(3) });
  if (part) {
    params.set("start", Number(result.start).toFixed(3));
    params.set("end", Number(result.end).toFixed(3));
  }
  return `/clips/${result.key}?${params}`;
}

/** Show a message in the page's #error element (and keep it until cleared). */
export function showError(message) {
  const box = document.getElementById("error");
  if (!box) return;
  box.textContent = String(message);
  box.hidden = false;
}

export function clearError() {
  const box = document.getElementById("error");
  if (!box) return;
  box.textContent = "";
  box.hidden = true;
}

/** Report a failure from a promise chain; AbortErrors (superseded requests) are not failures. */
export function reportError(err) {
  if (err && err.name === "AbortError") return;
  console.error(err);
  showError(err && err.message ? err.message : String(err));
}

/** Create an element: el("a", {href: "/x", class: "c"}, "text", child). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs)) {
    if (value === undefined || value === null || value === false) continue;
    if (name === "class") node.className = value;
    else if (name === "dataset") Object.assign(node.dataset, value);
    else if (name.startsWith("on") && typeof value === "function") {
      node.addEventListener(name.slice(2), value);
    } else node.setAttribute(name, value === true ? "" : String(value));
  }
  for (const child of children) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

/** Seconds with a fixed number of decimals and a unit. */
export function seconds(value, digits = 2) {
  return `${Number(value).toFixed(digits)} s`;
}

/** A number without trailing zeros (120.0 -> "120", 0.85 -> "0.85"). */
export function plain(value) {
  const n = Number(value);
  return Number.isInteger(n) ? String(n) : String(Number(n.toPrecision(6)));
}

/** Call fn after `ms` without a further call (search boxes). */
export function debounce(fn, ms) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
}

/**
 * The two samples around time t and the weight of the later one: {lo, hi, w}.
 * times: (n,) seconds, increasing, n >= 1. Clamped at both ends (lo === hi there).
 */
export function bracket(times, t) {
  const n = times.length;
  if (t <= times[0]) return { lo: 0, hi: 0, w: 0 };
  if (t >= times[n - 1]) return { lo: n - 1, hi: n - 1, w: 0 };
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid;
  }
  const span = times[hi] - times[lo];
  return { lo, hi, w: span > 0 ? (t - times[lo]) / span : 0 };
}

/**
 * Linear interpolation of a sampled path at time t.
 * times: (n,) seconds, increasing; points: (n, 3) metres. Clamped at both ends.
 */
export function interpolate(times, points, t) {
  if (times.length === 0) return [0, 0, 0];
  const { lo, hi, w } = bracket(times, t);
  const a = points[lo];
  const b = points[hi];
  return [0, 1, 2].map((i) => a[i] + w * (b[i] - a[i]));
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** Why a media URL failed: {status, message, retryAfter (s)} from a one-byte range request. */
export async function whyFailed(url) {
  try {
    const response = await fetch(url, { headers: { Range: "bytes=0-0" } });
    if (response.ok) return { status: response.status, message: null, retryAfter: 0 };
    const body = await response.json().catch(() => null);
    const retry = Number(response.headers.get("Retry-After"));
    return {
      status: response.status,
      message: body && body.error ? body.error : `${response.status} ${response.statusText}`,
      retryAfter: Number.isFinite(retry) && retry > 0 ? retry : 2,
    };
  } catch (err) {
    return { status: 0, message: `cannot reach the mdb service: ${err.message}`, retryAfter: 2 };
  }
}

/**
 * Load a rendered <video> or <img> from url, waiting for `ready` ("loadedmetadata", "load").
 * A 503 (the service is busy rendering) is retried after its Retry-After, a few times; any
 * other failure rejects with the route's {"error": ...} message.
 */
export async function loadMedia(element, url, ready, { retries = 8 } = {}) {
  for (let attempt = 0; ; attempt++) {
    const outcome = await new Promise((resolve) => {
      const done = (ok) => {
        element.removeEventListener(ready, onReady);
        element.removeEventListener("error", onError);
        resolve(ok);
      };
      const onReady = () => done(true);
      const onError = () => done(false);
      element.addEventListener(ready, onReady);
      element.addEventListener("error", onError);
      element.src = url;
      if (element.load) element.load();
    });
    if (outcome) return;
    const why = await whyFailed(url);
    if (why.status === 503 && attempt < retries) {
      await sleep(Math.min(why.retryAfter, 5) * 1000);
      continue;
    }
    throw new Error(why.message || "the file could not be loaded");
  }
}

/**
 * Show how far a video's render is while it loads: poll `progressUrl` (the route's
 * progress.json) every 400 ms and write "Rendering the video: 120 / 250 frames (48 %)" into
 * `note` and the fraction into `bar` (a <progress>). Returns a function that stops it.
 * The last frames seen are kept in document.body.dataset.renderProgress ("120/250").
 */
export function watchRender(progressUrl, note, bar) {
  let stopped = false;
  let timer = null;
  const tick = async () => {
    timer = null;
    try {
      const response = await fetch(progressUrl, { cache: "no-store" });
      const p = response.ok ? await response.json() : null;
      if (p && !stopped) {
        if (p.stage === "rendering" && p.frames_total > 0) {
          const pct = Math.round((100 * p.frames_done) / p.frames_total);
          note.textContent = `Rendering the video: ${p.frames_done} / ${p.frames_total} frames (${pct} %)`;
          bar.hidden = false;
          bar.max = p.frames_total;
          bar.value = p.frames_done;
          document.body.dataset.renderProgress = `${p.frames_done}/${p.frames_total}`;
        } else if (p.stage === "preparing") {
          note.textContent = "Simulating the arm's playback before rendering…";
        } else if (p.stage === "queued") {
          note.textContent = "Waiting for a free renderer…";
        }
      }
    } catch {
      // the video's own request reports a service that is gone
    }
    if (!stopped) timer = setTimeout(tick, 400);
  };
  timer = setTimeout(tick, 150);
  return () => {
    stopped = true;
    if (timer !== null) clearTimeout(timer);
    bar.hidden = true;
  };
}

/**
 * Stop loading a <video> when the page is left, so that its request closes and the service
 * cancels a render nobody waits for any more.
 */
export function abandonOnLeave(video) {
  window.addEventListener("pagehide", () => {
    if (video.readyState >= 2) return;
    video.removeAttribute("src");
    video.load();
  });
}
