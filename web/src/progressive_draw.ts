// How the map view's frames are drawn: on demand, each within the point budget
// (point_budget.ts), and a still view refined slice by slice until the whole map is in the
// image. A change (camera, colours, chunks) starts a new image at the next display frame with
// the budget's share of every chunk. After `settleMs` of stillness the following slices are
// drawn offscreen, each a task of its own, and the image is shown every PRESENT_MS and when
// whole; between slices the page handles input and draws its frames.
import * as THREE from 'three';

import { PointBudget } from './point_budget';
import { OffscreenImage } from './view_parts';

// A request this soon after a frame's end came from input that was waiting: one 60 Hz frame.
const FRAME_SLACK_MS = 17;
// How often a refining image is shown: often enough to watch it fill in.
const PRESENT_MS = 250;

export interface DrawnScene {
  scene: THREE.Scene;
  camera: THREE.Camera;
  points: () => Iterable<THREE.Points>; // the chunks, drawn through their index's prefix
  overlays: THREE.Object3D[]; // drawn with each new image, not with its slices
  beforeFrame: () => void; // last changes before a new image (the view framing the map)
}

export class ProgressiveDraw {
  readonly budget = new PointBudget();
  /** Points in the image on the canvas. */
  drawnPoints = 0;
  // The share of every chunk's permutation in the image being drawn. A still image is refined
  // offscreen, which holds it once `offscreenHolds`.
  private imageShare = 0;
  private stale = true;
  private readonly offscreen = new OffscreenImage();
  private offscreenHolds = false;
  private lastPresent = 0;
  private frameRequested = false;
  private requestedAt = 0;
  private lastFrameTime = -Infinity;
  private lastFrameEnd = -Infinity;
  private lastMovingPoints = 0; // points of the last frame if it was not timed, else 0
  private settleTimer: ReturnType<typeof setTimeout> | undefined;
  // Slices run as tasks of their own, one after another, not one per display frame: a slice
  // ends just after a frame boundary as often as not, and waiting for the next would waste up
  // to a frame per slice.
  private readonly slices = new MessageChannel();
  private generation = 0; // grows with every change; a slice of an older image is dropped

  constructor(private readonly renderer: THREE.WebGLRenderer, private readonly drawn: DrawnScene) {
    this.offscreen.compile(renderer);
    this.slices.port1.onmessage = (e: MessageEvent<number>) => this.refine(e.data);
  }

  /** Something changed: a new image at the next frame. */
  invalidate(): void {
    this.stale = true;
    this.generation += 1;
    clearTimeout(this.settleTimer);
    this.requestFrame();
  }

  /** Matches the offscreen image to the canvas and draws anew. */
  resize(): void {
    this.offscreen.resize(this.renderer);
    this.invalidate();
  }

  /** Points in the map's chunks. */
  totalPoints(): number {
    let total = 0;
    for (const p of this.drawn.points()) total += p.geometry.getAttribute('position').count;
    return total;
  }

  /** Draws the whole map on the canvas at once and waits for it (benchmarks and tests). */
  drawWhole(): void {
    this.drawn.beforeFrame();
    this.drawShare(0, 1, true);
  }

  private requestFrame(): void {
    if (this.frameRequested) return;
    this.frameRequested = true;
    this.requestedAt = performance.now();
    requestAnimationFrame((time) => this.frame(time));
  }

  private frame(time: number): void {
    this.frameRequested = false;
    this.drawn.beforeFrame();
    if (this.stale) {
      // A frame asked for right after the last one (a drag, a zoom) waited for it: the spacing
      // of the two is what the last one cost. Requests after a pause say nothing about cost.
      if (this.requestedAt - this.lastFrameEnd < FRAME_SLACK_MS) this.budget.update(time - this.lastFrameTime, this.lastMovingPoints);
      this.stale = false;
      const total = this.totalPoints();
      this.drawShare(0, this.budget.fraction(total), this.budget.needsTiming(total));
      const generation = this.generation;
      if (this.imageShare < 1) this.settleTimer = setTimeout(() => this.refine(generation), this.budget.options.settleMs);
    }
    this.lastFrameTime = time;
    this.lastFrameEnd = performance.now();
  }

  // Draws the next slice of a still image offscreen (the first time, what the canvas shows),
  // shows it now and then, and asks for the next slice.
  private refine(generation: number): void {
    if (generation !== this.generation || this.imageShare >= 1) return;
    this.renderer.setRenderTarget(this.offscreen.target);
    if (!this.offscreenHolds) this.drawShare(0, this.imageShare, true);
    else this.drawShare(this.imageShare, this.budget.refined(this.imageShare, this.totalPoints()), true);
    this.offscreenHolds = true;
    const now = performance.now();
    const present = this.imageShare >= 1 || now - this.lastPresent >= PRESENT_MS;
    if (present) {
      this.offscreen.present(this.renderer);
      this.drawnPoints = this.pointsIn(this.imageShare);
      this.lastPresent = now;
    }
    this.renderer.setRenderTarget(null);
    if (this.imageShare >= 1) return;
    // A shown image goes to the screen before the next slice keeps the page busy again.
    if (present) requestAnimationFrame(() => this.slices.port2.postMessage(generation));
    else this.slices.port2.postMessage(generation);
  }

  /**
   * Draws the slice [from, to) of every chunk's permutation into the render target set (the
   * canvas or the offscreen image): from 0 a new image, else over the image there, depth
   * included. A timed slice waits for the drawing to finish (reading one pixel does) and
   * teaches the budget what it cost.
   */
  private drawShare(from: number, to: number, timed: boolean): void {
    const start = performance.now();
    let slice = 0;
    for (const p of this.drawn.points()) {
      const first = sliceEnd(p, from), end = sliceEnd(p, to);
      p.geometry.setDrawRange(first, end - first);
      slice += end - first;
    }
    const fresh = from <= 0;
    this.renderer.autoClear = fresh;
    const overlays = this.drawn.overlays.map((o) => o.visible);
    if (!fresh) for (const o of this.drawn.overlays) o.visible = false;
    this.renderer.render(this.drawn.scene, this.drawn.camera);
    this.drawn.overlays.forEach((o, i) => (o.visible = overlays[i]));
    this.imageShare = to;
    if (!this.renderer.getRenderTarget()) {
      this.drawnPoints = this.pointsIn(to);
      this.offscreenHolds = false;
    }
    this.lastMovingPoints = timed ? 0 : slice;
    if (!timed) return;
    const gl = this.renderer.getContext();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
    this.budget.update(performance.now() - start, slice);
  }

  // Points in the first `share` of every chunk's permutation.
  private pointsIn(share: number): number {
    let n = 0;
    for (const p of this.drawn.points()) n += sliceEnd(p, share);
    return n;
  }
}

// Where the first `share` of a chunk's permutation ends.
function sliceEnd(points: THREE.Points, share: number): number {
  const size = points.geometry.getAttribute('position').count;
  return share >= 1 ? size : share <= 0 ? 0 : Math.ceil(size * share);
}
