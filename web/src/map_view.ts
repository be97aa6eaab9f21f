// The 3-D view: one THREE.Points per keyframe chunk, placed by its pose (a pose update moves
// the object, never the points), coloured by the chosen mode; round, sized points with hidden
// classes discarded in the shader; the keyframe trajectory as a line and the newest keyframe's
// camera as a frustum; orbit, pan, zoom, fit-to-map and follow-camera. The view frames the map
// (framing.ts) as it arrives until the user moves it. Frames are drawn on demand, each within
// a point budget, and a still view refines its image (progressive_draw.ts).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

import { type ColorMode, fillColors } from './colors';
import { DEFAULT_FRAMING, frameMap, type TrajectoryKeyframe } from './framing';
import type { Chunk, MapModel } from './map_model';
import { type PointBudget, shuffledIndices } from './point_budget';
import { ProgressiveDraw } from './progressive_draw';
import { lineMaterial, makeFrustum, MAX_CLASSES, pointMaterial } from './view_parts';

export const BACKGROUND = 0x14181d;
// Points of the map that framing looks at: a sample spread over the chunks.
const FRAMING_SAMPLE = 5000;
// SLAM's world is the first keyframe's frame: y points down.
const WORLD_UP = new THREE.Vector3(0, -1, 0);

export class MapView {
  readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(60, 1, 0.01, 1000);
  private readonly controls: OrbitControls;
  private readonly objects = new Map<number, THREE.Points>();
  private readonly material: THREE.ShaderMaterial;
  private readonly trajectory = new THREE.Line(new THREE.BufferGeometry(), lineMaterial(0xffd54f));
  private readonly frustum = makeFrustum();
  private palette: [number, number, number][] = [];
  mode: ColorMode = 'rgb';
  private following = false;
  // The view frames the map as it arrives until the user moves it or follows the camera.
  private autoFrame = true;
  private framePending = false;
  private moving = false; // the camera is being moved by the view itself, not the user
  private readonly draw: ProgressiveDraw;

  constructor(private readonly canvas: HTMLCanvasElement, private readonly model: MapModel) {
    // preserveDrawingBuffer: screenshots and the tests' pixel checks read the canvas. No
    // multisampling: points are round discs already, and it doubles a software renderer's cost.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    // Colours are written as given (view_parts.ts), the background too; one colour space for
    // the canvas and the offscreen image also gives both the same shader programs.
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    this.renderer.setClearColor(new THREE.Color().setRGB(
      ((BACKGROUND >> 16) & 255) / 255, ((BACKGROUND >> 8) & 255) / 255, (BACKGROUND & 255) / 255, THREE.LinearSRGBColorSpace));
    // SLAM's camera frame: x right, y down, z forward. Look along +z with y down.
    this.camera.up.set(0, -1, 0);
    this.camera.position.set(0, -1, -3);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 2);
    this.controls.addEventListener('start', () => (this.autoFrame = false));
    this.controls.addEventListener('change', () => this.moving || this.render());
    this.material = pointMaterial();
    this.scene.add(this.trajectory);
    this.frustum.visible = false;
    this.scene.add(this.frustum);
    this.draw = new ProgressiveDraw(this.renderer, {
      scene: this.scene,
      camera: this.camera,
      points: () => this.objects.values(),
      overlays: [this.trajectory, this.frustum],
      beforeFrame: () => this.framePending && this.frameMap(),
    });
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

  /** Follow the camera: the newest keyframe stays where the view looks, the view's offset kept. */
  setFollow(on: boolean): void {
    this.following = on;
    if (on) this.autoFrame = false;
    this.updateTrajectory();
    this.render();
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
    if (this.autoFrame) this.framePending = true;
    if (draw) this.render();
  }

  moveChunks(chunks: Chunk[]): void {
    for (const c of chunks) this.place(c);
    this.updateTrajectory();
    if (this.autoFrame) this.framePending = true;
    this.render();
  }

  clear(): void {
    for (const p of this.objects.values()) {
      this.scene.remove(p);
      p.geometry.dispose();
    }
    this.objects.clear();
    this.autoFrame = !this.following;
    this.updateTrajectory();
    this.render();
  }

  /** Frames the map (at the next frame, so that a burst of chunks frames it once). */
  fit(): void {
    this.framePending = true;
    this.render();
  }

  /** The view or the map changed: the image starts again at the next frame. */
  render(): void {
    this.draw.invalidate();
  }

  get budget(): PointBudget {
    return this.draw.budget;
  }

  /** Points in the image on the canvas. */
  get drawnPoints(): number {
    return this.draw.drawnPoints;
  }

  /** Points in the map's chunks. */
  totalPoints(): number {
    return this.draw.totalPoints();
  }

  /** Draws the whole map on the canvas at once and waits for it (benchmarks and tests). */
  drawWhole(): void {
    this.draw.drawWhole();
  }

  /** Milliseconds per frame over `frames` whole-map frames, waiting for each (benchmarks). */
  timeFrames(frames: number): number {
    const start = performance.now();
    for (let i = 0; i < frames; ++i) {
      this.moveView(() => this.camera.position.applyAxisAngle(this.camera.up, 0.01));
      this.drawWhole();
    }
    return (performance.now() - start) / frames;
  }

  // Moves the camera from here, not from the user's input: no new frame of its own.
  private moveView(move: () => void): void {
    move();
    this.moving = true;
    this.controls.update();
    this.moving = false;
  }

  // Places the camera where framing.ts says, from an even sample of the map's points.
  private frameMap(): void {
    this.framePending = false;
    const total = this.totalPoints();
    if (total === 0) return;
    const share = Math.min(1, FRAMING_SAMPLE / total);
    const sample: number[] = [];
    const p = new THREE.Vector3();
    for (const points of this.objects.values()) {
      const position = points.geometry.getAttribute('position');
      const order = points.geometry.index!.array;
      const n = Math.ceil(position.count * share);
      for (let i = 0; i < n; ++i) {
        p.fromBufferAttribute(position, order[i]).applyMatrix4(points.matrix);
        sample.push(p.x, p.y, p.z);
      }
    }
    const framing = frameMap(Float32Array.from(sample), this.keyframes(), WORLD_UP, {
      ...DEFAULT_FRAMING,
      verticalFovDeg: this.camera.fov,
      aspect: this.camera.aspect,
    });
    if (!framing) return;
    this.camera.near = framing.near;
    this.camera.far = framing.far;
    this.camera.updateProjectionMatrix();
    this.moveView(() => {
      this.camera.position.copy(framing.position);
      this.controls.target.copy(framing.target);
    });
  }

  // The keyframes in order: where each camera was and where it looked.
  private keyframes(): TrajectoryKeyframe[] {
    return [...this.model.chunks.values()]
      .sort((a, b) => a.keyframe - b.keyframe)
      .map(({ pose: m }) => ({
        position: new THREE.Vector3(m[12], m[13], m[14]),
        forward: new THREE.Vector3(m[8], m[9], m[10]).normalize(),
      }));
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
      if (this.following) {
        const at = new THREE.Vector3(newest.pose[12], newest.pose[13], newest.pose[14]);
        this.moveView(() => {
          this.camera.position.add(at.clone().sub(this.controls.target));
          this.controls.target.copy(at);
        });
      }
    }
  }

  private resize(): void {
    const w = this.canvas.clientWidth || 1, h = this.canvas.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.material.uniforms.scale.value = h / (2 * Math.tan((this.camera.fov * Math.PI) / 360));
    this.draw.resize();
  }
}
