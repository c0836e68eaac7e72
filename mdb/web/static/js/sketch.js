// Query by drawing: the user sketches a path on #sketch with a mouse, a pen or a finger
// (pointer events, timed as drawn), and POSTs it to /sketch.json; the answer lists the clips,
// or the parts of clips, that move alike, each linked to open at its matched span.
import { clearError, el, reportError, resultHref } from "./api.js";
import { theme } from "./theme.js";

const $ = (id) => document.getElementById(id);

/** POST a JSON body; throw the API's one-line message on failure. */
async function postJSON(url, body) {
  const response = await fetch(url, {
    method: "POST",
    headers: { "Content-Type": "application/json", Accept: "application/json" },
    body: JSON.stringify(body),
  });
  const answer = await response.json().catch(() => null);
  if (!response.ok || !answer || answer.error) {
    throw new Error(answer && answer.error ? answer.error : `${response.status} ${response.statusText}`);
  }
  return answer;
}

export function setupSketch() {
  const canvas = $("sketch");
  if (!canvas) return;
  const list = $("sketch-results");
  const note = $("sketch-note");
  let stroke = []; // [x, y, t] CSS pixels and seconds
  let drawing = false;

  function size() {
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.round((canvas.clientWidth || 360) * ratio);
    canvas.height = Math.round((canvas.clientHeight || 270) * ratio);
    paint();
  }

  function paint() {
    const ctx = canvas.getContext("2d");
    const ratio = window.devicePixelRatio || 1;
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (stroke.length < 2) return;
    ctx.strokeStyle = theme().query;
    ctx.lineWidth = 3;
    ctx.lineJoin = ctx.lineCap = "round";
    ctx.beginPath();
    stroke.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    ctx.fillStyle = theme().marker;
    ctx.beginPath();
    ctx.arc(stroke[0][0], stroke[0][1], 4, 0, 2 * Math.PI);
    ctx.fill();
  }

  function point(event) {
    const box = canvas.getBoundingClientRect();
    return [event.clientX - box.left, event.clientY - box.top, event.timeStamp / 1000];
  }

  canvas.addEventListener("pointerdown", (event) => {
    event.preventDefault();
    canvas.setPointerCapture(event.pointerId);
    drawing = true;
    stroke = [point(event)];
    paint();
  });
  canvas.addEventListener("pointermove", (event) => {
    if (!drawing) return;
    const events = event.getCoalescedEvents ? event.getCoalescedEvents() : [event];
    for (const e of events.length ? events : [event]) stroke.push(point(e));
    paint();
  });
  const end = () => {
    if (!drawing) return;
    drawing = false;
    document.body.dataset.sketchPoints = String(stroke.length);
    if (stroke.length > 1) search().catch(reportError);
  };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
  $("sketch-clear").addEventListener("click", () => {
    stroke = [];
    list.replaceChildren();
    paint();
  });
  $("sketch-search").addEventListener("click", () => search().catch(reportError));

  async function search() {
    if (stroke.length < 2) {
      note.textContent = "Draw a path first: press, move, release.";
      return;
    }
    const parts = document.querySelector('input[name="sketch-mode"]:checked').value === "parts";
    const t0 = stroke[0][2];
    const answer = await postJSON("/sketch.json", {
      points: stroke.map(([x, y]) => [x, y]),
      times: stroke.map((p) => p[2] - t0),
      plane: $("sketch-plane").value,
      size: Number($("sketch-size").value) || 0.5,
      parts,
      k: 10,
    });
    clearError();
    const seconds = stroke[stroke.length - 1][2] - t0;
    note.textContent = `${answer.drawn.times.length} targets from ${stroke.length} points over ${seconds.toFixed(2)} s.`;
    list.replaceChildren(
      ...answer.results.map((r) =>
        el(
          "li",
          { dataset: { key: r.key } },
          el("a", { href: resultHref(r, { part: parts }), title: r.name }, r.name),
          el("span", { class: "span muted" }, `${Number(r.start).toFixed(2)}–${Number(r.end).toFixed(2)} s`),
          el("span", { class: "distance muted" }, `d ${Number(r.distance).toFixed(3)}`),
          r.copies && r.copies.length ? el("span", { class: "muted" }, `${r.copies.length + 1} copies`) : null,
        ),
      ),
    );
    if (!answer.results.length) list.append(el("li", { class: "muted" }, "No results."));
    document.body.dataset.sketched = String(Number(document.body.dataset.sketched || 0) + 1);
  }

  new ResizeObserver(size).observe(canvas);
  $("draw-panel").addEventListener("toggle", size);
  size();
}
