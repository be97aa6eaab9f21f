// Level of detail for big maps, after Potree's point budget. While the view changes (orbit,
// zoom, chunks streaming in) each chunk draws a prefix of a fixed random permutation of its
// points, so any prefix is an even sample of the chunk; the prefix is sized so that a frame
// takes about `targetMs`. Once the view has been still for `settleMs`, the whole map is drawn.

export interface BudgetOptions {
  targetMs: number; // frame time aimed at while moving: 30 frames/s feels interactive
  settleMs: number; // stillness after which the full map is drawn
  minPoints: number; // never thinner than this while moving (a map must stay recognisable)
}

export const DEFAULT_BUDGET: BudgetOptions = { targetMs: 33, settleMs: 250, minPoints: 20000 };

// Measured frame times are noisy (a garbage collection, a busy compositor): each one moves the
// budget only part of the way towards its own estimate.
const SMOOTHING = 0.5;

export class PointBudget {
  /** Points a moving frame may draw; Infinity until a frame time has been measured. */
  points = Infinity;

  constructor(readonly options: BudgetOptions = DEFAULT_BUDGET) {}

  /**
   * Learns from a frame that drew `drawn` points in `frameMs`, assuming the cost grows in
   * proportion to the points (true of a fill-bound or vertex-bound point renderer).
   */
  update(frameMs: number, drawn: number): void {
    if (!(frameMs > 0) || drawn <= 0) return;
    const estimate = (drawn * this.options.targetMs) / frameMs;
    const next = Number.isFinite(this.points) ? this.points + SMOOTHING * (estimate - this.points) : estimate;
    this.points = Math.max(this.options.minPoints, Math.round(next));
  }

  /**
   * Whether a frame of `total` points must be timed before moving frames can be budgeted: no
   * cost is known yet and the map is past the floor. Frame spacing alone cannot teach a budget
   * that has never been below the map (where input arrives aligned to frames, a busy frame and
   * an idle pause look alike), so the first such frame is drawn and waited for.
   */
  needsTiming(total: number): boolean {
    return !Number.isFinite(this.points) && total > this.options.minPoints;
  }

  /** The share of each chunk a moving frame draws when the map holds `total` points. */
  fraction(total: number): number {
    return total <= this.points ? 1 : this.points / total;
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
