// The 3-D view: one THREE.Points per keyframe chunk, placed by its pose (a pose update moves
// the object, never the points), coloured by the chosen mode; round, sized points with hidden
// classes discarded in the shader; the keyframe trajectory as a line and the newest keyframe's
// camera as a frustum; orbit, pan, zoom, fit-to-map and follow-camera. Frames are drawn on
// demand; while the view keeps changing they draw within a point budget (point_budget.ts).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

import { type ColorMode, fillColors } from './colors';
import type { Chunk, MapModel } from './map_model';
import { PointBudget, shuffledIndices } from './point_budget';

export const BACKGROUND = 0x14181d;
// Classes the shader can hide; class sets have at most 64 classes (the CRF's limit).
const MAX_CLASSES = 64;
// A request this soon after a frame's end came from input that was waiting: one 60 Hz frame.
const FRAME_SLACK_MS = 17;

const vertexShader = /* glsl */ `
  attribute float cls;
  attribute float dynamic;
  uniform float size;
  uniform float showDynamic;
  uniform float scale;
  uniform float hidden[${MAX_CLASSES}];
  varying vec3 vColor;
  void main() {
    vColor = color;
    vec4 mv = modelViewMatrix * vec4(position, 1.0);
    gl_Position = projectionMatrix * mv;
    // Points keep their size in the world (metres), with a floor of one pixel.
    gl_PointSize = max(1.0, size * scale / max(-mv.z, 1e-3));
    int c = int(cls + 0.5);
    if ((c < ${MAX_CLASSES} && hidden[c] > 0.5) || (dynamic > 0.5 && showDynamic < 0.5))
      gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
  }`;

const fragmentShader = /* glsl */ `
  varying vec3 vColor;
  void main() {
    vec2 d = gl_PointCoord - vec2(0.5);
    if (dot(d, d) > 0.25) discard;  // round points
    gl_FragColor = vec4(vColor, 1.0);
  }`;

export class MapView {
  readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(60, 1, 0.01, 1000);
  private readonly controls: OrbitControls;
  private readonly objects = new Map<number, THREE.Points>();
  private readonly material: THREE.ShaderMaterial;
  private readonly trajectory = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xffd54f }));
  private readonly frustum: THREE.LineSegments;
  private palette: [number, number, number][] = [];
  mode: ColorMode = 'rgb';
  follow = false;
  private fitted = false;
  readonly budget = new PointBudget();
  /** Points the last frame drew. */
  drawnPoints = 0;
  private frameRequested = false;
  private requestedAt = 0;
  private lastFrameTime = -Infinity;
  private lastFrameEnd = -Infinity;
  private settleTimer: ReturnType<typeof setTimeout> | undefined;

  constructor(private readonly canvas: HTMLCanvasElement, private readonly model: MapModel) {
    // preserveDrawingBuffer: screenshots and the tests' pixel checks read the canvas.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.setClearColor(BACKGROUND);
    // SLAM's camera frame: x right, y down, z forward. Look along +z with y down.
    this.camera.up.set(0, -1, 0);
    this.camera.position.set(0, -1, -3);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 2);
    this.controls.addEventListener('change', () => this.render());
    this.material = new THREE.ShaderMaterial({
      vertexShader,
      fragmentShader,
      vertexColors: true,
      uniforms: {
        size: { value: 0.01 },
        scale: { value: 500 },
        hidden: { value: new Array<number>(MAX_CLASSES).fill(0) },
        showDynamic: { value: 1 },
      },
    });
    this.scene.add(this.trajectory);
    this.frustum = makeFrustum();
    this.frustum.visible = false;
    this.scene.add(this.frustum);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  setPalette(palette: [number, number, number][]): void {
    this.palette = palette;
    this.recolorAll();
  }

  setMode(mode: ColorMode): void {
    this.mode = mode;
    this.recolorAll();
  }

  /** The label layer that colours, counts and hides points in this mode. */
  layer(): 0 | 1 {
    return this.mode === 'crf' ? 1 : 0;
  }

  setPointSize(metres: number): void {
    this.material.uniforms.size.value = metres;
    this.render();
  }

  updateHidden(): void {
    const hidden = this.material.uniforms.hidden.value as number[];
    for (let c = 0; c < MAX_CLASSES; ++c) hidden[c] = this.model.hidden.has(c) ? 1 : 0;
    this.material.uniforms.showDynamic.value = this.model.showDynamic ? 1 : 0;
    this.render();
  }

  /** A new or changed chunk (points or labels); `draw` false leaves the drawing for later. */
  updateChunk(chunk: Chunk, draw = true): void {
    let points = this.objects.get(chunk.keyframe);
    if (!points || points.geometry.getAttribute('position').count !== chunk.size) {
      if (points) {
        this.scene.remove(points);
        points.geometry.dispose();
      }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(chunk.positions, 3));
      geometry.setAttribute('color', new THREE.BufferAttribute(new Uint8Array(3 * chunk.size), 3, true));
      geometry.setAttribute('cls', new THREE.BufferAttribute(new Float32Array(chunk.size), 1));
      geometry.setAttribute('dynamic', new THREE.BufferAttribute(Float32Array.from(chunk.dynamic), 1));
      // Drawn through a shuffled index so that any prefix (the point budget) is an even sample.
      geometry.setIndex(new THREE.BufferAttribute(shuffledIndices(chunk.size, chunk.keyframe), 1));
      geometry.computeBoundingSphere();
      points = new THREE.Points(geometry, this.material);
      points.matrixAutoUpdate = false;
      this.objects.set(chunk.keyframe, points);
      this.scene.add(points);
    }
    this.place(chunk);
    this.recolor(chunk);
    this.updateTrajectory();
    if (!this.fitted && draw) {
      this.fit();
      this.fitted = true;
    }
    if (draw) this.render();
  }

  moveChunks(chunks: Chunk[]): void {
    for (const c of chunks) this.place(c);
    this.updateTrajectory();
    this.render();
  }

  clear(): void {
    for (const p of this.objects.values()) {
      this.scene.remove(p);
      p.geometry.dispose();
    }
    this.objects.clear();
    this.fitted = false;
    this.updateTrajectory();
    this.render();
  }

  fit(): void {
    const box = new THREE.Box3();
    for (const p of this.objects.values()) {
      if (!p.geometry.boundingSphere) continue;
      const sphere = p.geometry.boundingSphere.clone().applyMatrix4(p.matrix);
      box.expandByPoint(sphere.center.clone().addScalar(sphere.radius));
      box.expandByPoint(sphere.center.clone().subScalar(sphere.radius));
    }
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const radius = box.getSize(new THREE.Vector3()).length() / 2;
    this.controls.target.copy(center);
    const direction = new THREE.Vector3(0, -0.6, -1).normalize();
    this.camera.position.copy(center).addScaledVector(direction, radius * 1.8 + 0.1);
    this.camera.near = Math.max(radius / 1000, 0.001);
    this.camera.far = radius * 50 + 10;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.render();
  }

  /** Asks for a frame: within the point budget while the view keeps changing, whole once still. */
  render(): void {
    clearTimeout(this.settleTimer);
    this.settleTimer = setTimeout(() => this.settle(), this.budget.options.settleMs);
    if (this.frameRequested) return;
    this.frameRequested = true;
    this.requestedAt = performance.now();
    requestAnimationFrame((time) => this.frame(time));
  }

  /** Points in the map's chunks. */
  totalPoints(): number {
    let total = 0;
    for (const p of this.objects.values()) total += p.geometry.getAttribute('position').count;
    return total;
  }

  /** Milliseconds per frame over `frames` whole-map frames, waiting for each (benchmarks). */
  timeFrames(frames: number): number {
    const start = performance.now();
    for (let i = 0; i < frames; ++i) {
      this.controls.object.position.applyAxisAngle(this.camera.up, 0.01);
      this.controls.update();
      this.drawFinished(1);
    }
    return (performance.now() - start) / frames;
  }

  private frame(time: number): void {
    this.frameRequested = false;
    // A frame asked for right after the last one (a drag, a zoom) waited for it: the spacing
    // of the two is what the last one cost. Requests after a pause say nothing about cost.
    if (this.requestedAt - this.lastFrameEnd < FRAME_SLACK_MS) this.budget.update(time - this.lastFrameTime, this.drawnPoints);
    this.lastFrameTime = time;
    const total = this.totalPoints();
    if (this.budget.needsTiming(total)) this.drawTimed(total);
    else this.draw(this.budget.fraction(total));
    this.lastFrameEnd = performance.now();
  }

  // The view has been still: draw the whole map if the last frame did not, and learn the
  // cost of a point from that frame.
  private settle(): void {
    const total = this.totalPoints();
    if (this.drawnPoints < total) this.drawTimed(total);
  }

  // Draws the whole map, waits for it and teaches the budget what it cost.
  private drawTimed(total: number): void {
    const start = performance.now();
    this.drawFinished(1);
    this.budget.update(performance.now() - start, total);
  }

  private draw(fraction: number): void {
    let drawn = 0;
    for (const p of this.objects.values()) {
      const size = p.geometry.getAttribute('position').count;
      const count = fraction >= 1 ? size : Math.ceil(size * fraction);
      p.geometry.setDrawRange(0, count);
      drawn += count;
    }
    this.drawnPoints = drawn;
    this.renderer.render(this.scene, this.camera);
  }

  // Draws and waits until the frame is done (reading one pixel waits for it).
  private drawFinished(fraction: number): void {
    this.draw(fraction);
    const gl = this.renderer.getContext();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
  }

  private place(chunk: Chunk): void {
    const p = this.objects.get(chunk.keyframe);
    if (!p) return;
    p.matrix.fromArray(chunk.pose);
    p.matrixWorldNeedsUpdate = true;
  }

  private recolor(chunk: Chunk): void {
    const p = this.objects.get(chunk.keyframe);
    if (!p) return;
    const color = p.geometry.getAttribute('color') as THREE.BufferAttribute;
    fillColors(color.array as Uint8Array, this.mode, chunk, this.palette);
    color.needsUpdate = true;
    const cls = p.geometry.getAttribute('cls') as THREE.BufferAttribute;
    const labels = chunk.labels[this.layer()];
    const out = cls.array as Float32Array;
    for (let i = 0; i < chunk.size; ++i) out[i] = labels[i];
    cls.needsUpdate = true;
  }

  private recolorAll(): void {
    for (const chunk of this.model.chunks.values()) this.recolor(chunk);
    this.render();
  }

  private updateTrajectory(): void {
    const ids = [...this.model.chunks.keys()].sort((a, b) => a - b);
    const points = ids.map((id) => {
      const m = this.model.chunks.get(id)!.pose;
      return new THREE.Vector3(m[12], m[13], m[14]);
    });
    this.trajectory.geometry.dispose();
    this.trajectory.geometry = new THREE.BufferGeometry().setFromPoints(points);
    const newest = ids.length ? this.model.chunks.get(ids[ids.length - 1])! : null;
    this.frustum.visible = newest !== null;
    if (newest) {
      this.frustum.matrix.fromArray(newest.pose);
      this.frustum.matrixAutoUpdate = false;
      this.frustum.matrixWorldNeedsUpdate = true;
      if (this.follow) {
        this.controls.target.set(newest.pose[12], newest.pose[13], newest.pose[14]);
        this.controls.update();
      }
    }
  }

  private resize(): void {
    const w = this.canvas.clientWidth || 1, h = this.canvas.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.material.uniforms.scale.value = h / (2 * Math.tan((this.camera.fov * Math.PI) / 360));
    this.render();
  }
}

// A camera pyramid in the camera's frame (z forward), 0.15 units deep.
function makeFrustum(): THREE.LineSegments {
  const d = 0.15, w = 0.1, h = 0.075;
  const o = [0, 0, 0];
  const c = [[-w, -h, d], [w, -h, d], [w, h, d], [-w, h, d]];
  const v: number[] = [];
  for (const k of c) v.push(...o, ...k);
  for (let i = 0; i < 4; ++i) v.push(...c[i], ...c[(i + 1) % 4]);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
  return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x4fc3f7 }));
}
