// A small three.js scene for a 3-D path in data coordinates (metres): the path as a line, the
// targets as points joined by their polyline, an optional marker sphere, a floor grid and orbit
// controls. The store's vertical axis ("z" or "y") is shown up. Renders on demand, not in a loop.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const PATH_COLOUR = 0x3b4a5a;
const TARGET_COLOUR = 0xd62728;
const MARKER_COLOUR = 0x2ca02c;
const SPAN_COLOUR = 0x9467bd;
const BONE_COLOUR = 0x7a8ca3;
const JOINT_COLOUR = 0x55657a;

/** A path as a line: (n, 3) metres, optional (n, 3) sRGB colours in 0..1 per vertex. */
function pathLine(points, colours) {
  const geometry = lineGeometry(points);
  if (!colours) return new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: PATH_COLOUR }));
  geometry.setAttribute("color", new THREE.Float32BufferAttribute(linear(colours), 3));
  return new THREE.Line(geometry, new THREE.LineBasicMaterial({ vertexColors: true }));
}

export class PathView {
  /**
   * canvas: the <canvas> to draw into (its CSS size is kept).
   * vertical: "z" or "y", the data axis shown up.
   */
  constructor(canvas, { vertical = "z" } = {}) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xfbfbf8);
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
    this.radius = 1;
    this.resize();
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  resize() {
    const width = this.canvas.clientWidth || 640;
    const height = this.canvas.clientHeight || 400;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.render();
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
  }

  /**
   * A skeleton or marker set under the path: n points joined by edges ([i, j] index pairs).
   * frames: every pose the skeleton will take ((n) of [x, y, z] metres or null each), used to
   * frame the view on everything it reaches. Pose it with setSkeletonPose.
   */
  setSkeleton(edges, frames) {
    const n = frames.length ? frames[0].length : 0;
    const bones = new THREE.BufferGeometry();
    bones.setAttribute("position", new THREE.BufferAttribute(new Float32Array(edges.length * 6), 3));
    const joints = new THREE.BufferGeometry();
    joints.setAttribute("position", new THREE.BufferAttribute(new Float32Array(n * 3), 3));
    const boneLines = new THREE.LineSegments(
      bones,
      new THREE.LineBasicMaterial({ color: BONE_COLOUR, transparent: true, opacity: 0.85 }),
    );
    const jointPoints = new THREE.Points(
      joints,
      new THREE.PointsMaterial({ color: JOINT_COLOUR, size: 4, sizeAttenuation: false }),
    );
    this.inner.add(boneLines, jointPoints);
    this.skeleton = { edges, boneLines, jointPoints, n };
    const box = new THREE.Box3();
    for (const child of this.inner.children) {
      if ((child.isLine || child.isPoints) && child !== boneLines && child !== jointPoints) {
        child.geometry.computeBoundingBox();
        box.union(child.geometry.boundingBox);
      }
    }
    const v = new THREE.Vector3();
    for (const pose of frames) {
      for (const p of pose) if (p) box.expandByPoint(v.set(p[0], p[1], p[2]));
    }
    if (!box.isEmpty()) {
      this.inner.position.copy(box.getCenter(new THREE.Vector3())).negate();
      this.radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.05);
      this.frame();
    }
    if (frames.length) this.setSkeletonPose(frames[0]);
  }

  /** Move the skeleton to a pose: (n) of [x, y, z] metres or null (a missing point). */
  setSkeletonPose(pose) {
    if (!this.skeleton) return;
    const { edges, boneLines, jointPoints } = this.skeleton;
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
    const box = new THREE.Box3();
    for (const p of points) box.expandByPoint(new THREE.Vector3(p[0], p[1], p[2]));
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    this.radius = Math.max(size.length() / 2, 0.05);
    this.inner.position.copy(centre).negate();

    this.inner.add(pathLine(points, colours));

    // A floor grid under the path, in the data's horizontal plane.
    const grid = new THREE.GridHelper(this.radius * 4, 20, 0xcccccc, 0xe4e4e0);
    const floor = new THREE.Group();
    floor.add(grid);
    // GridHelper lies in three.js's XZ plane; in data coordinates that is the plane normal to
    // the vertical axis once outer's rotation is undone.
    if (this.outer.rotation.x !== 0) grid.rotation.x = Math.PI / 2;
    const vertical = this.outer.rotation.x !== 0 ? 2 : 1;
    floor.position.copy(centre);
    floor.position.setComponent(vertical, box.min.getComponent(vertical));
    this.inner.add(floor);

    this.frame();
  }

  /**
   * Another path over the first (e.g. the other wrist), same colouring rules as setPath; the
   * view is framed again on everything drawn.
   */
  addPath(points, { colours = null } = {}) {
    if (!points.length) return;
    this.inner.add(pathLine(points, colours));
    const box = new THREE.Box3();
    for (const child of this.inner.children) {
      // the paths and targets, in data coordinates (not the floor grid, a group)
      if (child.isLine || child.isPoints) {
        child.geometry.computeBoundingBox();
        box.union(child.geometry.boundingBox);
      }
    }
    const centre = box.getCenter(new THREE.Vector3());
    this.radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.05);
    this.inner.position.copy(centre).negate();
    this.frame();
  }

  /**
   * Targets (k, 3) metres as points joined by their polyline (the DPPLA approximation);
   * colours: optional (k, 3) sRGB in 0..1 per target (else red).
   */
  setTargets(points, { colours = null, line = true } = {}) {
    if (!points.length) return;
    if (line) {
      this.inner.add(
        new THREE.Line(
          lineGeometry(points),
          new THREE.LineBasicMaterial({ color: TARGET_COLOUR, transparent: true, opacity: 0.45 }),
        ),
      );
    }
    const geometry = lineGeometry(points);
    const material = new THREE.PointsMaterial({ size: 6, sizeAttenuation: false });
    if (colours) {
      geometry.setAttribute("color", new THREE.Float32BufferAttribute(linear(colours), 3));
      material.vertexColors = true;
    } else {
      material.color = new THREE.Color(TARGET_COLOUR);
    }
    this.inner.add(new THREE.Points(geometry, material));
    this.render();
  }

  /** A marker sphere; returns it. Its position is in data coordinates. */
  addMarker() {
    const geometry = new THREE.SphereGeometry(this.radius * 0.035, 20, 14);
    this.marker = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ color: MARKER_COLOUR }));
    this.inner.add(this.marker);
    this.render();
    return this.marker;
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
      const material = new THREE.MeshBasicMaterial({ color: SPAN_COLOUR, transparent: true, opacity: 0.8 });
      this.span = new THREE.Mesh(geometry, material);
      this.inner.add(this.span);
    }
    this.render();
  }

  /** Put the camera at a three-quarter view that shows the whole path. */
  frame() {
    const distance = this.radius / Math.sin((this.camera.fov * Math.PI) / 360);
    this.camera.position.set(distance * 0.45, distance * 0.38, distance * 0.5);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }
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
