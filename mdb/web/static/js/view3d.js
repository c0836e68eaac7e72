// A small three.js scene for a 3-D path in data coordinates (metres): the path as a line, the
// targets as points joined by their polyline, an optional marker sphere, a floor grid and orbit
// controls. The store's vertical axis ("z" or "y") is shown up. Renders on demand, not in a loop.
// Colours come from theme.js by role ("path", "target", "compare", ...) and follow the
// system's light or dark scheme.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { hex, onThemeChange, theme } from "./theme.js";

/** Tag an object with the theme role its material's colour comes from. */
function themed(object, role) {
  object.userData.role = role;
  return object;
}

/**
 * A path as a line: (n, 3) metres, optional (n, 3) sRGB colours in 0..1 per vertex, else the
 * theme's colour of `role`; dashed lines for a second path (the other wrist, the compared clip).
 */
function pathLine(points, colours, role = "path", dashed = false) {
  const geometry = lineGeometry(points);
  const colour = hex(theme()[role]);
  if (dashed) {
    geometry.computeBoundingBox();
    const dash = Math.max(geometry.boundingBox.getSize(new THREE.Vector3()).length() / 120, 1e-3);
    const material = new THREE.LineDashedMaterial({ color: colour, dashSize: dash, gapSize: dash * 0.6 });
    const line = new THREE.Line(geometry, material);
    line.computeLineDistances();
    return themed(line, role);
  }
  if (!colours) return themed(new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: colour })), role);
  geometry.setAttribute("color", new THREE.Float32BufferAttribute(linear(colours), 3));
  return new THREE.Line(geometry, new THREE.LineBasicMaterial({ vertexColors: true }));
}

export class PathView {
  /**
   * canvas: the <canvas> to draw into (its CSS size is kept).
   * vertical: "z" or "y", the data axis shown up.
   */
  constructor(canvas, { vertical = "z", side = "R" } = {}) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(theme().background);
    // outer turns data coordinates into three.js's y-up frame; inner centres the data.
    this.outer = new THREE.Group();
    if (vertical === "z") this.outer.rotation.x = -Math.PI / 2;
    this.inner = new THREE.Group();
    this.outer.add(this.inner);
    this.scene.add(this.outer);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.render());
    this.marker = null;
    this.span = null;
    this.skeleton = null;
    this.floor = null;
    this.radius = 1;
    this.userMoved = false;
    this.controls.addEventListener("start", () => {
      this.userMoved = true;
    });
    this.vertical = vertical;
    this.side = side;
    this.info = null; // {cell, size}: the grid's cell and extent (m), for the page's caption
    this.comparison = null; // {line, marker}: the compared clip's path and time
    this.skeletons = []; // skeletons besides this clip's (the compared clip's)
    this.pending = null; // the animation frame a render waits for
    this.resize();
    new ResizeObserver(() => this.resize()).observe(canvas);
    onThemeChange(() => this.applyTheme());
  }

  /** Recolour everything drawn from the theme now in force (light or dark). */
  applyTheme() {
    const t = theme();
    this.scene.background = new THREE.Color(t.background);
    this.inner.traverse((o) => {
      const role = o.userData.role;
      if (role && o.material && o.material.color) o.material.color.set(t[role]);
    });
    this.refit();
  }

  resize() {
    const width = this.canvas.clientWidth || 640;
    const height = this.canvas.clientHeight || 400;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    if (!this.userMoved) this.frame();
    else this.render();
  }

  clear() {
    for (const child of [...this.inner.children]) {
      this.inner.remove(child);
      child.geometry?.dispose();
      child.material?.dispose();
    }
    this.marker = null;
    this.span = null;
    this.skeleton = null;
    this.floor = null;
    this.comparison = null;
    this.skeletons = [];
  }

  /** The box of what is drawn (paths, targets, skeleton poses), data coordinates. */
  contentBox() {
    const box = new THREE.Box3();
    for (const child of this.inner.children) {
      if ((child.isLine || child.isPoints) && !child.userData.pose) {
        child.geometry.computeBoundingBox();
        box.union(child.geometry.boundingBox);
      }
    }
    for (const skeleton of [this.skeleton, ...this.skeletons]) if (skeleton) box.union(skeleton.box);
    return box;
  }

  /**
   * Centre the view on everything drawn, lay the floor grid under its lowest point (square
   * cells of a round size: 1, 2 or 5 x 10^k m, at least the content's width across), put the
   * axes at the grid's corner, and frame the camera.
   */
  refit() {
    const box = this.contentBox();
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    this.radius = Math.max(size.length() / 2, 0.05);
    this.inner.position.copy(centre).negate();
    if (this.floor) {
      this.inner.remove(this.floor);
      this.floor.traverse((o) => {
        o.geometry?.dispose();
        o.material?.map?.dispose();
        o.material?.dispose();
      });
    }
    const up = this.vertical === "z" ? 2 : 1;
    const across = [0, 1, 2].filter((i) => i !== up).map((i) => size.getComponent(i));
    const span = Math.max(...across, 0.05) * 1.4;
    const cell = niceStep(span / 10);
    const cells = Math.max(2, Math.ceil(span / cell / 2) * 2);
    const extent = cells * cell;
    const floor = new THREE.Group();
    const grid = new THREE.GridHelper(extent, cells, hex(theme().gridMajor), hex(theme().gridMinor));
    // GridHelper lies in three.js's XZ plane: in data coordinates (outer's rotation undone)
    // that is the plane normal to the vertical axis.
    if (up === 2) grid.rotation.x = Math.PI / 2;
    floor.add(grid);
    // axes from the grid's corner: x red-ish, y green-ish, z blue-ish, each one cell long
    // times two, labelled
    const corner = new THREE.Vector3(-extent / 2, -extent / 2, -extent / 2);
    corner.setComponent(up, 0);
    const axes = new THREE.Group();
    const colours = [0xc0392b, 0x2e8b57, 0x2a6fdb];
    for (let i = 0; i < 3; i++) {
      const end = corner.clone();
      end.setComponent(i, corner.getComponent(i) + 2 * cell);
      const g = new THREE.BufferGeometry().setFromPoints([corner, end]);
      axes.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: colours[i] })));
      const labelAt = corner.clone();
      labelAt.setComponent(i, corner.getComponent(i) + 2.35 * cell);
      axes.add(textSprite("xyz"[i], colours[i], labelAt, cell * 0.6));
    }
    floor.add(axes);
    floor.position.copy(centre);
    floor.position.setComponent(up, box.min.getComponent(up));
    floor.userData.helper = true;
    this.floor = floor;
    this.inner.add(floor);
    this.info = { cell, size: extent };
    this.canvas.dataset.gridCell = String(cell);
    this.canvas.dataset.gridSize = String(extent);
    this.frame();
  }

  /**
   * A scale bar for the view: a round length (m) and its length in CSS pixels at the
   * distance of the orbit's centre (where the content is).
   */
  scaleBar(maxPixels = 120) {
    const height = this.canvas.clientHeight || 400;
    const distance = this.camera.position.distanceTo(this.controls.target);
    const perMetre = height / (2 * distance * Math.tan((this.camera.fov * Math.PI) / 360));
    let metres = niceStep(maxPixels / perMetre);
    if (metres * perMetre > maxPixels) metres = niceStep(metres / 2.1);
    return { metres, pixels: metres * perMetre };
  }

  /**
   * A skeleton or marker set under the path: n points joined by edges ([i, j] index pairs).
   * frames: every pose the skeleton will take ((n) of [x, y, z] metres or null each), used to
   * frame the view on everything it reaches. role: its theme colour ("bone"; "compare" for the
   * compared clip's). Returns it; pose it with setSkeletonPose. The first one made is this
   * clip's (this.skeleton).
   */
  setSkeleton(edges, frames, { role = "bone" } = {}) {
    const n = frames.length ? frames[0].length : 0;
    const bones = new THREE.BufferGeometry();
    bones.setAttribute("position", new THREE.BufferAttribute(new Float32Array(edges.length * 6), 3));
    const joints = new THREE.BufferGeometry();
    joints.setAttribute("position", new THREE.BufferAttribute(new Float32Array(n * 3), 3));
    const colour = hex(theme()[role]);
    const boneLines = themed(
      new THREE.LineSegments(bones, new THREE.LineBasicMaterial({ color: colour, transparent: true, opacity: 0.85 })),
      role,
    );
    const jointPoints = themed(
      new THREE.Points(joints, new THREE.PointsMaterial({ color: colour, size: 4, sizeAttenuation: false })),
      role,
    );
    boneLines.userData.pose = jointPoints.userData.pose = true;
    this.inner.add(boneLines, jointPoints);
    const box = new THREE.Box3();
    const v = new THREE.Vector3();
    for (const pose of frames) {
      for (const p of pose) if (p) box.expandByPoint(v.set(p[0], p[1], p[2]));
    }
    const skeleton = { edges, boneLines, jointPoints, n, box };
    if (!this.skeleton) this.skeleton = skeleton;
    else this.skeletons.push(skeleton);
    this.refit();
    if (frames.length) this.setSkeletonPose(frames[0], skeleton);
    return skeleton;
  }

  /** Remove a skeleton made by setSkeleton (not this clip's own). */
  removeSkeleton(skeleton) {
    if (!skeleton) return;
    for (const o of [skeleton.boneLines, skeleton.jointPoints]) {
      this.inner.remove(o);
      o.geometry.dispose();
      o.material.dispose();
    }
    this.skeletons = this.skeletons.filter((s) => s !== skeleton);
    this.refit();
  }

  /** Move a skeleton (default: this clip's) to a pose: (n) of [x, y, z] metres or null. */
  setSkeletonPose(pose, skeleton = this.skeleton) {
    if (!skeleton) return;
    const { edges, boneLines, jointPoints } = skeleton;
    // A missing point is put on a present one: its segments shrink to nothing, unseen.
    const anchor = pose.find((p) => p) || [0, 0, 0];
    const at = (p) => p || anchor;
    const bones = boneLines.geometry.attributes.position;
    edges.forEach(([i, j], k) => {
      const a = pose[i] && pose[j] ? pose[i] : anchor;
      const b = pose[i] && pose[j] ? pose[j] : anchor;
      bones.setXYZ(2 * k, a[0], a[1], a[2]);
      bones.setXYZ(2 * k + 1, b[0], b[1], b[2]);
    });
    bones.needsUpdate = true;
    const joints = jointPoints.geometry.attributes.position;
    pose.forEach((p, i) => {
      const q = at(p);
      joints.setXYZ(i, q[0], q[1], q[2]);
    });
    joints.needsUpdate = true;
    boneLines.geometry.computeBoundingSphere();
    jointPoints.geometry.computeBoundingSphere();
    this.render();
  }

  /**
   * Draw a path. points: (n, 3) metres. colours: optional (n, 3) sRGB in 0..1 per vertex.
   * Centres the view on the path's bounding box and frames the camera on it.
   */
  setPath(points, { colours = null } = {}) {
    this.clear();
    this.inner.add(pathLine(points, colours));
    this.refit();
  }

  /**
   * Another path over the first (e.g. the other wrist), same colouring rules as setPath; the
   * view is framed again on everything drawn.
   */
  addPath(points, { colours = null, role = "path", dashed = false } = {}) {
    if (!points.length) return null;
    const line = pathLine(points, colours, role, dashed);
    this.inner.add(line);
    this.refit();
    return line;
  }

  /**
   * Targets (k, 3) metres as points joined by their polyline (the DPPLA approximation);
   * colours: optional (k, 3) sRGB in 0..1 per target (else red).
   */
  setTargets(points, { colours = null, line = true } = {}) {
    if (!points.length) return;
    if (line) {
      const material = new THREE.LineBasicMaterial({ color: hex(theme().target), transparent: true, opacity: 0.45 });
      this.inner.add(themed(new THREE.Line(lineGeometry(points), material), "target"));
    }
    const geometry = lineGeometry(points);
    const material = new THREE.PointsMaterial({ size: 6, sizeAttenuation: false });
    if (colours) {
      geometry.setAttribute("color", new THREE.Float32BufferAttribute(linear(colours), 3));
      material.vertexColors = true;
      this.inner.add(new THREE.Points(geometry, material));
    } else {
      material.color = new THREE.Color(theme().target);
      this.inner.add(themed(new THREE.Points(geometry, material), "target"));
    }
    this.render();
  }

  /** A marker sphere; returns it. Its position is in data coordinates. The first one made is
   * the one setMarker moves; pass others to moveMarker. */
  addMarker({ role = "marker", shape = "sphere" } = {}) {
    const r = this.radius * 0.035;
    const geometry = shape === "cube" ? new THREE.BoxGeometry(1.6 * r, 1.6 * r, 1.6 * r) : new THREE.SphereGeometry(r, 20, 14);
    const marker = themed(new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ color: hex(theme()[role]) })), role);
    if (!this.marker) this.marker = marker;
    this.inner.add(marker);
    this.render();
    return marker;
  }

  moveMarker(marker, p) {
    marker.position.set(p[0], p[1], p[2]);
    this.render();
  }

  setMarker(p) {
    if (!this.marker) this.addMarker();
    this.marker.position.set(p[0], p[1], p[2]);
    this.render();
  }

  markerPosition() {
    return this.marker ? this.marker.position.toArray() : null;
  }

  /** Highlight a part of the path (m, 3) metres, or remove the highlight with null. */
  setSpan(points) {
    if (this.span) {
      this.inner.remove(this.span);
      this.span.geometry.dispose();
      this.span.material.dispose();
      this.span = null;
    }
    if (points && points.length > 1) {
      // A tube, not a line: WebGL draws lines 1 px wide, lost among the targets.
      const curve = new THREE.CatmullRomCurve3(points.map((p) => new THREE.Vector3(p[0], p[1], p[2])));
      const geometry = new THREE.TubeGeometry(curve, Math.min(4 * points.length, 1000), this.radius * 0.012, 8);
      const material = new THREE.MeshBasicMaterial({ color: hex(theme().span), transparent: true, opacity: 0.8 });
      this.span = themed(new THREE.Mesh(geometry, material), "span");
      this.inner.add(this.span);
    }
    this.render();
  }

  /**
   * B of an A/B comparison: another clip's path (m, 3) metres, dashed in the theme's
   * "compare" colour, with a square marker (moveComparison); null removes it.
   */
  setComparison(points) {
    if (this.comparison) {
      for (const o of [this.comparison.line, this.comparison.marker]) {
        this.inner.remove(o);
        o.geometry.dispose();
        o.material.dispose();
      }
      this.comparison = null;
    }
    if (points && points.length > 1) {
      const line = pathLine(points, null, "compare", true);
      this.inner.add(line);
      this.refit();
      const marker = this.addMarker({ role: "compare", shape: "cube" });
      marker.position.set(points[0][0], points[0][1], points[0][2]);
      this.comparison = { line, marker };
    } else {
      this.refit();
    }
    this.render();
  }

  moveComparison(p) {
    if (this.comparison) this.moveMarker(this.comparison.marker, p);
  }

  comparisonPosition() {
    return this.comparison ? this.comparison.marker.position.toArray() : null;
  }

  /** Put the camera at the three-quarter view (cameraDirection) that shows the whole path. */
  frame() {
    // the whole bounding sphere inside both the vertical and the horizontal field of view
    const half = (this.camera.fov * Math.PI) / 360;
    const halfWide = Math.atan(Math.tan(half) * this.camera.aspect);
    const distance = (this.radius * 1.05) / Math.sin(Math.min(half, halfWide));
    const [x, y, z] = cameraDirection(this.side);
    this.camera.position.set(x, y, z).multiplyScalar(distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    this.render();
  }

  /** Draw on the next animation frame: the marker, the skeletons and the comparison move
   * together on each time step, so one step is one drawing, not one per moved object. */
  render() {
    if (this.pending) return;
    this.pending = requestAnimationFrame(() => {
      this.pending = null;
      this.renderNow();
    });
  }

  renderNow() {
    this.renderer.render(this.scene, this.camera);
    if (this.onRender) this.onRender();
    this.canvas.dataset.renders = String(Number(this.canvas.dataset.renders || 0) + 1);
  }
}

/**
 * The camera's view, shared with the videos the service renders (mdb/smm/render.py,
 * CAMERA_AZIMUTH and CAMERA_ELEVATION): from the front (+x, the body frame's forward), turned
 * CAMERA_AZIMUTH degrees toward the side that plays (a right wrist: toward -y), and
 * CAMERA_ELEVATION degrees above. Returns the unit vector from the view's centre to the
 * camera in three.js's frame (y up). With z up, data (x, y, z) is three.js's (x, z, -y) (the
 * view's outer rotation); with y up (a room-frame BVH) the data are three.js's own axes, and
 * the same vector puts the camera as it would be for the z-up data turned y-up.
 */
export const CAMERA_AZIMUTH = 35;
export const CAMERA_ELEVATION = 20;
export function cameraDirection(side = "R") {
  const az = ((side === "L" ? 1 : -1) * CAMERA_AZIMUTH * Math.PI) / 180;
  const el = (CAMERA_ELEVATION * Math.PI) / 180;
  const d = [Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el)]; // z up
  return [d[0], d[2], -d[1]];
}

/** A length for people: "5 mm", "20 cm", "1.5 m". */
export function formatLength(metres) {
  if (metres < 0.01) return `${Number((metres * 1000).toPrecision(3))} mm`;
  if (metres < 1) return `${Number((metres * 100).toPrecision(3))} cm`;
  return `${Number(metres.toPrecision(3))} m`;
}

/** A round step near x: 1, 2 or 5 x 10^k. */
export function niceStep(x) {
  const k = Math.floor(Math.log10(x));
  const base = 10 ** k;
  const m = x / base;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * base;
}

/** A text label always facing the camera, `height` metres tall, at `position`. */
function textSprite(text, colour, position, height) {
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = 64;
  const ctx = canvas.getContext("2d");
  ctx.font = "bold 48px system-ui, sans-serif";
  ctx.textAlign = "center";
  ctx.textBaseline = "middle";
  ctx.fillStyle = `#${colour.toString(16).padStart(6, "0")}`;
  ctx.fillText(text, 32, 34);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false }));
  sprite.position.copy(position);
  sprite.scale.set(height, height, 1);
  return sprite;
}

/** sRGB colours (n, 3) in 0..1 -> the linear values three.js expects in vertex colours. */
function linear(colours) {
  const c = new THREE.Color();
  return colours.flatMap(([r, g, b]) => {
    c.setRGB(r, g, b, THREE.SRGBColorSpace);
    return [c.r, c.g, c.b];
  });
}

function lineGeometry(points) {
  const flat = new Float32Array(points.length * 3);
  points.forEach((p, i) => flat.set([p[0], p[1], p[2]], i * 3));
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(flat, 3));
  return geometry;
}
