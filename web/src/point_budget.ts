// Level of detail for big maps, after Potree's point budget. Each chunk draws a prefix of a
// fixed random permutation of its points, so any prefix (and any slice after it) is an even
// sample of the chunk. While the view changes (orbit, zoom, chunks streaming in) a frame draws
// the prefix sized to take about `targetMs`; once the view has been still for `settleMs`, the
// following slices are drawn over the image already there, `refineMs` of drawing each, until
// the whole map is in it. Nothing draws more than its budget, so input is never kept waiting.

export interface BudgetOptions {
  targetMs: number; // frame time aimed at while moving: 30 frames/s feels interactive
  settleMs: number; // stillness after which the full map is drawn
  refineMs: number; // frame time of the refining frames: fewer of them, input still prompt
  minPoints: number; // never thinner than this while moving (a map must stay recognisable)
}

export const DEFAULT_BUDGET: BudgetOptions = { targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 20000 };

// Measured frame times are noisy (a garbage collection, a busy compositor): a fast frame moves
// the budget only part of the way up towards its own estimate. A slow one cuts it at once: the
// cost of a point can jump (the map turning into view, bigger points up close), and a budget
// that came down by halves would leave the page stuck in long frames for seconds.
const SMOOTHING = 0.5;

export class PointBudget {
  // Points a frame of `targetMs` draws, as measured: no floor; Infinity until measured.
  private perTarget = Infinity;

  constructor(readonly options: BudgetOptions = DEFAULT_BUDGET) {}

  /** Points a moving frame may draw; Infinity until a frame time has been measured. */
  get points(): number {
    return Number.isFinite(this.perTarget) ? Math.max(this.options.minPoints, this.perTarget) : Infinity;
  }

  /**
   * Learns from a frame that drew `drawn` points in `frameMs`, assuming the cost grows in
   * proportion to the points (true of a fill-bound or vertex-bound point renderer).
   */
  update(frameMs: number, drawn: number): void {
    if (!(frameMs > 0) || drawn <= 0) return;
    const estimate = (drawn * this.options.targetMs) / frameMs;
    const known = Number.isFinite(this.perTarget) && estimate > this.perTarget;
    this.perTarget = known ? this.perTarget + SMOOTHING * (estimate - this.perTarget) : estimate;
  }

  /**
   * Whether a frame of `total` points must be timed before moving frames can be budgeted: no
   * cost is known yet and the map is past the floor. Frame spacing alone cannot teach a budget
   * that has never been below the map (where input arrives aligned to frames, a busy frame and
   * an idle pause look alike), so such a frame draws the floor's share and waits for it.
   */
  needsTiming(total: number): boolean {
    return !Number.isFinite(this.points) && total > this.options.minPoints;
  }

  /** The share of each chunk a moving frame draws when the map holds `total` points. */
  fraction(total: number): number {
    if (this.needsTiming(total)) return this.options.minPoints / total;
    return total <= this.points ? 1 : this.points / total;
  }

  /**
   * The share of the map in the image after the refining frame that follows an image holding
   * `drawn` of it. Refining frames have no floor: they are what a still view can afford.
   */
  refined(drawn: number, total: number): number {
    const points = Number.isFinite(this.perTarget) ? Math.max(1, (this.perTarget * this.options.refineMs) / this.options.targetMs) : total;
    return Math.min(1, drawn + points / total);
  }
}

/**
 * A permutation of 0..n-1, the same for the same seed (Fisher-Yates over a xorshift32
 * generator), so a chunk redrawn after a reload samples the same points.
 */
export function shuffledIndices(n: number, seed: number): Uint32Array {
  const order = new Uint32Array(n);
  for (let i = 0; i < n; ++i) order[i] = i;
  let state = (seed ^ 0x9e3779b9) >>> 0 || 1;
  for (let i = n - 1; i > 0; --i) {
    state ^= state << 13;
    state >>>= 0;
    state ^= state >>> 17;
    state ^= state << 5;
    state >>>= 0;
    const j = state % (i + 1);
    const t = order[i];
    order[i] = order[j];
    order[j] = t;
  }
  return order;
}
