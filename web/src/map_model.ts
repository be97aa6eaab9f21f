// The map as the stream builds it, free of WebGL so that it can be tested: per-keyframe chunks
// (points in the keyframe's frame, colours, fused and CRF labels and confidences, dynamic flags,
// all in the chunk's decoded order) with their current pose, the classes, and what is hidden:
// classes, and the points seen moving.

export interface DecodedChunk {
  positions: Float32Array; // x y z per point, keyframe frame
  rgb: Uint8Array; // r g b per point
  label: Uint8Array;
  confidence: Uint8Array; // x 255
  dynamic: Uint8Array; // 1 = seen moving (its position holds for its keyframe's moment only)
}

export interface Chunk {
  keyframe: number;
  positions: Float32Array;
  rgb: Uint8Array;
  labels: [Uint8Array, Uint8Array]; // fused, CRF
  confidences: [Uint8Array, Uint8Array];
  dynamic: Uint8Array;
  pose: number[]; // world_from_keyframe, column-major 4x4
  size: number;
  revision: number; // a newer chunk of the same keyframe replaces this one
  provisional: boolean; // the keyframe SLAM still refines: its own labels, none to follow
}

export interface ClassEntry {
  name: string;
  rgb: [number, number, number];
}

/** Layer index of a LabelUpdate's layer enum (FUSED = 1, CRF = 2). */
export function layerIndex(protoLayer: number): 0 | 1 {
  return protoLayer === 2 ? 1 : 0;
}

export class MapModel {
  readonly chunks = new Map<number, Chunk>();
  classes: ClassEntry[] = [];
  readonly hidden = new Set<number>();
  showDynamic = true;
  // The CRF layer of a chunk holds the fused labels until a CRF update arrives.
  private readonly crfSeen = new Set<number>();

  addChunk(keyframe: number, decoded: DecodedChunk, pose: number[], revision = 0, provisional = false): Chunk {
    const size = decoded.label.length;
    if (decoded.positions.length !== 3 * size || decoded.rgb.length !== 3 * size || decoded.dynamic.length !== size)
      throw new Error(`chunk ${keyframe}: attributes of different lengths`);
    const chunk: Chunk = {
      keyframe,
      positions: decoded.positions,
      rgb: decoded.rgb,
      labels: [decoded.label, decoded.label.slice()],
      confidences: [decoded.confidence, decoded.confidence.slice()],
      dynamic: decoded.dynamic,
      pose,
      size,
      revision,
      provisional,
    };
    this.chunks.set(keyframe, chunk);
    this.crfSeen.delete(keyframe);
    return chunk;
  }

  /**
   * Returns the chunk whose labels changed, or null for an unknown chunk, one of another
   * revision (when `revision` is given) or a wrong size.
   */
  applyLabels(keyframe: number, layer: 0 | 1, labels: Uint8Array, confidences: Uint8Array, revision?: number): Chunk | null {
    const chunk = this.chunks.get(keyframe);
    if (!chunk || labels.length !== chunk.size || confidences.length !== chunk.size) return null;
    if (revision !== undefined && revision !== chunk.revision) return null;
    chunk.labels[layer] = labels;
    chunk.confidences[layer] = confidences;
    if (layer === 1) this.crfSeen.add(keyframe);
    else if (!this.crfSeen.has(keyframe)) {
      chunk.labels[1] = labels.slice();
      chunk.confidences[1] = confidences.slice();
    }
    return chunk;
  }

  /** Moves chunks; returns those that moved. */
  applyPoses(poses: { keyframe: number; pose: number[] }[]): Chunk[] {
    const moved: Chunk[] = [];
    for (const { keyframe, pose } of poses) {
      const chunk = this.chunks.get(keyframe);
      if (!chunk) continue;
      chunk.pose = pose;
      moved.push(chunk);
    }
    return moved;
  }

  reset(): void {
    this.chunks.clear();
    this.crfSeen.clear();
  }

  points(): number {
    let n = 0;
    for (const c of this.chunks.values()) n += c.size;
    return n;
  }

  /** Points per class in `layer` (0 fused, 1 CRF); labels past the class list are not counted. */
  counts(layer: 0 | 1): number[] {
    const counts = new Array<number>(Math.max(this.classes.length, 1)).fill(0);
    for (const c of this.chunks.values())
      for (let i = 0; i < c.size; ++i) {
        const l = c.labels[layer][i];
        if (l < counts.length) counts[l] += 1;
      }
    return counts;
  }

  /** Points seen moving. */
  dynamicPoints(): number {
    let n = 0;
    for (const c of this.chunks.values()) for (let i = 0; i < c.size; ++i) n += c.dynamic[i];
    return n;
  }

  /** Whether point `i` of `chunk` is drawn: its class in `layer` shown, and dynamic ones shown. */
  isVisible(chunk: Chunk, i: number, layer: 0 | 1): boolean {
    return !this.hidden.has(chunk.labels[layer][i]) && (this.showDynamic || chunk.dynamic[i] === 0);
  }

  /** Points shown: all but those whose class in `layer` is hidden, and dynamic ones if hidden. */
  visiblePoints(layer: 0 | 1): number {
    if (this.hidden.size === 0 && this.showDynamic) return this.points();
    let n = 0;
    for (const c of this.chunks.values()) for (let i = 0; i < c.size; ++i) n += this.isVisible(c, i, layer) ? 1 : 0;
    return n;
  }
}
