// Light and dark colours of the drawings (3-D views, plots), following the system's
// prefers-color-scheme as the page's CSS does. Every line colour has a contrast of at least
// 4.5:1 against its background (WCAG AA; tests/web/test_e2e.py checks it), and the A/B pair
// also differs in line style and marker shape, so nothing relies on hue alone.

const LIGHT = {
  name: "light",
  background: "#fbfbf8", // the 3-D view
  plotBackground: "#ffffff",
  ink: "#1d232a",
  muted: "#55657a",
  gridMajor: "#b8b8b0",
  gridMinor: "#e0e0da",
  plotGrid: "#e6e6e6",
  path: "#3b4a5a", // this clip's wrist path
  target: "#b42318",
  marker: "#1d7a3a", // the transport's time on this clip
  span: "#6b3fa0", // the part queried
  bone: "#55657a",
  partner: "#9a3c00", // the other wrist of a two-wrist clip (dashed)
  query: "#1f4e8c", // A: this clip, solid line, round marker
  compare: "#9a3c00", // B: the compared clip, dashed line, square marker
};

const DARK = {
  name: "dark",
  background: "#161a1f",
  plotBackground: "#1b2027",
  ink: "#e6eaef",
  muted: "#8b98a8",
  gridMajor: "#4a525c",
  gridMinor: "#2c333b",
  plotGrid: "#303842",
  path: "#c9d3de",
  target: "#ff7b72",
  marker: "#56d364",
  span: "#c9a4ff",
  bone: "#8b98a8",
  partner: "#ffae5c",
  query: "#7fb8ff",
  compare: "#ffae5c",
};

const dark = window.matchMedia ? window.matchMedia("(prefers-color-scheme: dark)") : null;

/** The colours in force now ("#rrggbb" strings). */
export function theme() {
  return dark && dark.matches ? DARK : LIGHT;
}

/** A "#rrggbb" colour as the number three.js takes. */
export function hex(colour) {
  return Number.parseInt(colour.slice(1), 16);
}

/** Call fn(theme) whenever the system switches between light and dark. */
export function onThemeChange(fn) {
  if (dark && dark.addEventListener) dark.addEventListener("change", () => fn(theme()));
}
