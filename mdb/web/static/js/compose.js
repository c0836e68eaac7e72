// The compose box: items in order (names from the clip list, with an autocomplete from
// /clips.json?q=), a preview of the composed path from /compose.json, and its playback
// rendered by /compose/video.mp4. API errors are shown in #error.
import { PathView } from "./view3d.js";
import {
  abandonOnLeave,
  clearError,
  debounce,
  el,
  getJSON,
  loadMedia,
  reportError,
  showError,
  watchRender,
} from "./api.js";

const $ = (id) => document.getElementById(id);
const input = $("compose-input");
const names = $("compose-names");
const itemsBox = $("compose-items");
const video = $("compose-video");
abandonOnLeave(video);
const summary = $("compose-summary");
const PALETTE = [
  [0.12, 0.47, 0.71],
  [1.0, 0.5, 0.05],
  [0.17, 0.63, 0.17],
  [0.84, 0.15, 0.16],
  [0.58, 0.4, 0.74],
  [0.55, 0.34, 0.29],
  [0.89, 0.47, 0.76],
  [0.5, 0.5, 0.5],
];
const items = new URLSearchParams(location.search).getAll("item");
let view = null;

function itemQuery() {
  const params = new URLSearchParams();
  for (const item of items) params.append("item", item);
  return params;
}

function drawItems() {
  itemsBox.replaceChildren();
  items.forEach((item, i) => {
    const colour = css(PALETTE[i % PALETTE.length]);
    const move = (delta) => () => {
      const j = i + delta;
      if (j < 0 || j >= items.length) return;
      [items[i], items[j]] = [items[j], items[i]];
      changed();
    };
    itemsBox.append(
      el(
        "li",
        { dataset: { item } },
        el("span", { class: "swatch", style: `background:${colour}` }),
        el("span", { class: "item-name" }, item),
        el("button", { type: "button", class: "small-button", title: "earlier", onclick: move(-1) }, "↑"),
        el("button", { type: "button", class: "small-button", title: "later", onclick: move(1) }, "↓"),
        el(
          "button",
          {
            type: "button",
            class: "small-button remove",
            title: "remove",
            onclick: () => {
              items.splice(i, 1);
              changed();
            },
          },
          "✕",
        ),
      ),
    );
  });
  $("compose-hint").hidden = items.length > 0;
}

function changed() {
  const params = itemQuery();
  history.replaceState(null, "", params.toString() ? `/compose?${params}` : "/compose");
  drawItems();
  drawDownloads();
}

/** The composition's files (the same items as the preview): CSV, C3D, JSON. */
function drawDownloads() {
  const box = $("compose-downloads");
  box.hidden = items.length < 2;
  if (box.hidden) return;
  const query = itemQuery();
  $("dl-compose-csv").href = `/compose.csv?${query}`;
  $("dl-compose-c3d").href = `/compose.c3d?${query}`;
  $("dl-compose-json").href = `/compose.json?${query}`;
}

/** Refuse an item naming no stored clip at entry, offering the close names as buttons. */
function refuse(check) {
  const box = $("compose-entry-error");
  box.replaceChildren(check.message || `cannot add ${check.item}`);
  for (const suggestion of check.suggestions || []) {
    box.append(
      el(
        "button",
        {
          type: "button",
          class: "small-button",
          title: "add this one instead",
          onclick: () => {
            input.value = suggestion;
            add().catch(reportError);
          },
        },
        suggestion,
      ),
    );
  }
  box.hidden = false;
  document.body.dataset.refused = check.item;
}

/** Add the input's item once the service knows its clip (and, for a part, its span). */
async function add() {
  const item = input.value.trim();
  if (!item) return;
  if (items.length >= 8) {
    showError("a composition has at most 8 items");
    return;
  }
  const check = await getJSON(`/compose/check.json?${new URLSearchParams({ item })}`);
  if (!check.ok) {
    refuse(check);
    return;
  }
  $("compose-entry-error").hidden = true;
  items.push(item);
  input.value = "";
  changed();
  input.focus();
}

const suggest = debounce(async () => {
  const text = input.value.trim().replace(/^like:/, "").replace(/:[^:]*$/, "");
  const params = new URLSearchParams({ q: text, limit: "20" });
  try {
    const page = await getJSON(`/clips.json?${params}`);
    names.replaceChildren(...page.clips.map((c) => el("option", { value: c.name })));
  } catch (err) {
    reportError(err);
  }
}, 200);

function css(rgb) {
  return `rgb(${rgb.map((c) => Math.round(c * 255)).join(",")})`;
}

function summarise(answer) {
  const rows = [
    ["duration", `${Number(answer.duration).toFixed(2)} s`],
    ["targets", answer.targets],
    ["wrists", (answer.sides || ["R"]).map((s) => (s === "L" ? "left" : "right")).join(" + ")],
    ["joins", answer.joins.length],
  ];
  // What each item resolved to (like:NAME names the neighbour the index chose).
  const pieces = (answer.pieces || []).map((p, i) =>
    el(
      "li",
      {},
      el("span", { class: "swatch", style: `background:${css(PALETTE[i % PALETTE.length])}` }),
      `${p.item}`,
      p.clips && p.clips.length > 1 ? ` → ${p.clips.join(" + ")}` : p.item !== p.clip ? ` → ${p.clip}` : "",
      el("span", { class: "muted" }, ` at ${Number(p.start).toFixed(2)}–${Number(p.end).toFixed(2)} s`),
    ),
  );
  const joins = answer.joins.map((j, i) =>
    el(
      "li",
      {},
      `join ${j.index ?? i + 1}${j.side ? ` (${j.side === "L" ? "left" : "right"} wrist)` : ""} at ${Number(j.time).toFixed(2)} s: `,
      Number(j.trim_before) || Number(j.trim_after)
        ? `cut ${Number(j.trim_before).toFixed(2)} s and ${Number(j.trim_after).toFixed(2)} s for closer postures (uncut ${(1000 * Number(j.gap_whole)).toFixed(0)} mm), `
        : "",
      answer.placement === "body"
        ? `posture gap ${(1000 * Number(j.gap_before)).toFixed(0)} mm, `
        : `next piece moved ${(1000 * Number(j.gap_before)).toFixed(0)} mm to meet, `,
      `velocity jump ${Number(j.corner).toFixed(2)} m/s smoothed over `,
      `${Number(j.window[0]).toFixed(2)}–${Number(j.window[1]).toFixed(2)} s`,
    ),
  );
  summary.replaceChildren(
    el("dl", {}, ...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", {}, v)])),
    el("ul", { class: "pieces" }, ...pieces),
    el("ul", { class: "joins" }, ...joins),
  );
}

async function preview() {
  if (items.length < 2) {
    showError(`a composition needs 2 to 8 items, not ${items.length}`);
    return;
  }
  const answer = await getJSON(`/compose.json?${itemQuery()}`);
  clearError();
  const pieces = answer.pieces || [];
  const colouring = (times) =>
    times.map((t) => {
      let index = pieces.findIndex((p) => t >= p.start - 1e-9 && t <= p.end + 1e-9);
      if (index < 0) index = 0;
      return PALETTE[index % PALETTE.length];
    });
  if (!view) view = new PathView($("compose-view"), { vertical: answer.up || "z" });
  // one path per wrist: two-wrist captures compose both (answer.paths, right first)
  const paths = answer.paths && answer.paths.length ? answer.paths : [answer.path];
  paths.forEach(({ times, points }, i) => {
    const colours = colouring(times);
    if (i === 0) view.setPath(points, { colours });
    else view.addPath(points, { colours });
    view.setTargets(points, { colours, line: false });
  });
  summarise(answer);
  document.body.dataset.preview = String(Number(document.body.dataset.preview || 0) + 1);
}

function render() {
  if (items.length < 2) {
    showError(`a composition needs 2 to 8 items, not ${items.length}`);
    return;
  }
  clearError();
  const note = $("compose-video-note");
  note.textContent = "Rendering on the simulated arm…";
  const stopWatching = watchRender(
    `/compose/video/progress.json?${itemQuery()}`,
    note,
    $("compose-video-progress"),
  );
  loadMedia(video, `/compose/video.mp4?${itemQuery()}`, "loadeddata").then(
    () => {
      stopWatching();
      note.textContent = `${video.duration.toFixed(2)} s, rendered by the SMM.`;
      video.play().catch(() => {
        // autoplay may be refused; the controls are there
      });
    },
    (err) => {
      stopWatching();
      note.textContent = `video: ${err.message}`;
      showError(`video: ${err.message}`);
    },
  );
}

$("compose-form").addEventListener("submit", (event) => {
  event.preventDefault();
  add().catch(reportError);
});
input.addEventListener("input", suggest);
$("compose-preview").addEventListener("click", () => preview().catch(reportError));
$("compose-render").addEventListener("click", render);
drawItems();
drawDownloads();
suggest();
if (items.length >= 2) preview().catch(reportError);
