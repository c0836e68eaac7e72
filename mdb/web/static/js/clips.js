// The clip list: search (debounced, q=), facets (format, rate, folder) that filter when clicked,
// sortable columns (sort=, order=), keyset paging with #more (the `next` cursor of
// /clips.json), and the query by drawing (sketch.js). State lives in the URL.
import { clearError, debounce, el, getJSON, plain, reportError } from "./api.js";
import { setupSketch } from "./sketch.js";

const FACETS = [
  ["format", "Format", (v) => v],
  ["rate", "Rate", (v) => `${plain(v)} Hz`],
  ["folder", "Folder", (v) => v],
];
// The page size: 50, or the URL's limit= (kept when the filters change).
const LIMIT = new URLSearchParams(location.search).get("limit");
const PAGE = Number(LIMIT) > 0 ? Number(LIMIT) : 50;

const search = document.getElementById("search");
const list = document.getElementById("clip-list");
const facetsBox = document.getElementById("facets");
const more = document.getElementById("more");
const total = document.getElementById("total");
const empty = document.getElementById("empty");
const filtersBox = document.getElementById("filters");
const head = document.querySelector(".clip-head");

const state = readState();
let next = null;
let controller = null;

function readState() {
  const params = new URLSearchParams(location.search);
  const s = { q: params.get("q") || "", sort: params.get("sort"), order: params.get("order") };
  for (const [name] of FACETS) s[name] = params.get(name);
  return s;
}

function query(extra = {}) {
  const params = new URLSearchParams();
  if (state.q) params.set("q", state.q);
  for (const [name] of FACETS) if (state[name] !== null) params.set(name, state[name]);
  if (state.sort && state.sort !== "name") params.set("sort", state.sort);
  if (state.order === "desc") params.set("order", "desc");
  if (LIMIT !== null) params.set("limit", PAGE);
  for (const [name, value] of Object.entries(extra)) params.set(name, value);
  return params;
}

function row(clip) {
  return el(
    "li",
    { dataset: { key: clip.key } },
    el("a", { href: `/clips/${clip.key}`, title: clip.name }, clip.name),
    el("span", {}, clip.format),
    el("span", {}, `${plain(clip.rate)} Hz`),
    el("span", {}, `${Number(clip.duration).toFixed(2)} s`),
    el("span", {}, clip.targets),
    el("span", {}, `${Number(clip.rms_mm).toFixed(2)} mm`),
    el("span", { class: "muted", title: clip.folder }, clip.folder),
  );
}

/** The column headers: the sorted one says its direction (aria-sort), the others none. */
function drawSort() {
  const sort = state.sort || "name";
  for (const button of head.querySelectorAll("[data-sort]")) {
    const on = button.dataset.sort === sort;
    button.setAttribute("aria-sort", on ? (state.order === "desc" ? "descending" : "ascending") : "none");
    button.title = on ? "sorted by this column: click to reverse" : `sort by ${button.dataset.sort}`;
  }
}

/** A click on a header sorts by its column; on the sorted one, reverses the order. */
function sortBy(event) {
  const button = event.target.closest("[data-sort]");
  if (!button) return;
  const column = button.dataset.sort;
  if ((state.sort || "name") === column) state.order = state.order === "desc" ? null : "desc";
  else {
    state.sort = column;
    state.order = null;
  }
  drawSort();
  update();
}

function drawFacets(facets) {
  facetsBox.replaceChildren();
  for (const [name, title, show] of FACETS) {
    const values = facets[name] || [];
    const items = values.map((f) => {
      const value = String(f.value);
      const active = state[name] !== null && String(state[name]) === value;
      return el(
        "li",
        {},
        el(
          "button",
          {
            type: "button",
            class: active ? "facet active" : "facet",
            "aria-pressed": active ? "true" : "false",
            dataset: { facet: name, value },
          },
          el("span", {}, show(f.value)),
          el("span", { class: "count" }, f.count),
        ),
      );
    });
    facetsBox.append(el("h2", {}, title), el("ul", {}, ...items));
  }
  filtersBox.replaceChildren();
  for (const [name, , show] of FACETS) {
    if (state[name] === null) continue;
    filtersBox.append(
      el(
        "button",
        { type: "button", class: "chip", dataset: { facet: name, value: state[name] } },
        `${name}: ${show(state[name])} ×`,
      ),
    );
  }
}

async function load({ append = false } = {}) {
  controller?.abort();
  controller = new AbortController();
  const params = query({ limit: PAGE });
  if (append && next) params.set("after", next);
  const page = await getJSON(`/clips.json?${params}`, { signal: controller.signal });
  clearError();
  if (!append) list.replaceChildren();
  list.append(...page.clips.map(row));
  next = page.next;
  more.hidden = !next;
  total.textContent = `(${page.total})`;
  empty.hidden = page.total !== 0;
  drawFacets(page.facets);
  document.body.dataset.loaded = String(Number(document.body.dataset.loaded || 0) + 1);
}

function update() {
  const params = query();
  const url = params.toString() ? `/clips?${params}` : "/clips";
  history.replaceState(null, "", url);
  load().catch(reportError);
}

function toggle(event) {
  const button = event.target.closest("[data-facet]");
  if (!button) return;
  const { facet, value } = button.dataset;
  state[facet] = state[facet] !== null && String(state[facet]) === value ? null : value;
  update();
}

search.value = state.q;
drawSort();
head.addEventListener("click", sortBy);
setupSketch();
search.addEventListener(
  "input",
  debounce(() => {
    state.q = search.value.trim();
    update();
  }, 250),
);
facetsBox.addEventListener("click", toggle);
filtersBox.addEventListener("click", toggle);
more.addEventListener("click", () => load({ append: true }).catch(reportError));
load().catch(reportError);
