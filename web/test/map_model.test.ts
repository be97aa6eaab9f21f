import { describe, expect, it } from 'vitest';

import { fillColors, heat, unpackRgb } from '../src/colors';
import { MapModel, layerIndex } from '../src/map_model';
import { sim3ToMatrix, transformPoint } from '../src/sim3';

function chunk(labels: number[], dynamic: number[] = labels.map(() => 0)) {
  const n = labels.length;
  return {
    positions: new Float32Array(3 * n).map((_, i) => i),
    rgb: new Uint8Array(3 * n).fill(7),
    label: Uint8Array.from(labels),
    confidence: new Uint8Array(n).fill(200),
    dynamic: Uint8Array.from(dynamic),
  };
}

describe('MapModel', () => {
  it('counts points per class and hides classes', () => {
    const m = new MapModel();
    m.classes = [0, 1, 2].map((i) => ({ name: `c${i}`, rgb: [i, i, i] as [number, number, number] }));
    m.addChunk(1, chunk([0, 0, 1]), sim3ToMatrix({ qw: 1 }));
    m.addChunk(2, chunk([2, 1]), sim3ToMatrix({ qw: 1 }));
    expect(m.points()).toBe(5);
    expect(m.counts(0)).toEqual([2, 2, 1]);
    m.hidden.add(1);
    expect(m.visiblePoints(0)).toBe(3);
    // Until a CRF update arrives, the CRF layer follows the fused one.
    m.applyLabels(1, 0, Uint8Array.from([1, 1, 1]), new Uint8Array(3));
    expect(m.counts(1)).toEqual([0, 4, 1]);
    m.applyLabels(1, layerIndex(2), Uint8Array.from([2, 2, 2]), new Uint8Array(3));
    m.applyLabels(1, 0, Uint8Array.from([0, 0, 0]), new Uint8Array(3));
    expect(m.counts(1)).toEqual([0, 1, 4]);
    expect(m.counts(0)).toEqual([3, 1, 1]);
    expect(m.applyLabels(3, 0, new Uint8Array(1), new Uint8Array(1))).toBeNull(); // unknown chunk
    expect(m.applyLabels(1, 0, new Uint8Array(2), new Uint8Array(2))).toBeNull(); // wrong size
    m.reset();
    expect(m.points()).toBe(0);
  });

  it('replaces a provisional chunk with its keyframe\'s next revision and ignores stale labels', () => {
    const m = new MapModel();
    m.classes = [0, 1, 2].map((i) => ({ name: `c${i}`, rgb: [i, i, i] as [number, number, number] }));
    m.addChunk(5, chunk([0, 0]), sim3ToMatrix({ qw: 1 }), 1, true);
    expect(m.chunks.get(5)?.provisional).toBe(true);
    const final = m.addChunk(5, chunk([1, 1, 1]), sim3ToMatrix({ qw: 1 }), 2);
    expect(m.points()).toBe(3);
    expect(final.provisional).toBe(false);
    expect(m.applyLabels(5, 0, Uint8Array.from([2, 2, 2]), new Uint8Array(3), 1)).toBeNull();
    expect(m.applyLabels(5, 0, Uint8Array.from([2, 2, 2]), new Uint8Array(3), 2)).toBe(final);
    expect(m.counts(0)).toEqual([0, 0, 3]);
  });

  it('hides and shows the points seen moving, with hidden classes', () => {
    const m = new MapModel();
    m.classes = [0, 1].map((i) => ({ name: `c${i}`, rgb: [i, i, i] as [number, number, number] }));
    m.addChunk(1, chunk([0, 0, 1, 1], [0, 1, 1, 0]), sim3ToMatrix({ qw: 1 }));
    m.addChunk(2, chunk([1, 0], [1, 0]), sim3ToMatrix({ qw: 1 }));
    expect(m.dynamicPoints()).toBe(3);
    expect(m.visiblePoints(0)).toBe(6);
    m.showDynamic = false;
    expect(m.visiblePoints(0)).toBe(3);
    m.hidden.add(1);
    expect(m.visiblePoints(0)).toBe(2); // class 1 static: one of its two static points
    m.showDynamic = true;
    expect(m.visiblePoints(0)).toBe(3);
    expect(() => m.addChunk(3, { ...chunk([0, 1]), dynamic: new Uint8Array(1) }, sim3ToMatrix({ qw: 1 }))).toThrow();
  });

  it('moves chunks by pose updates', () => {
    const m = new MapModel();
    m.addChunk(4, chunk([0]), sim3ToMatrix({ qw: 1 }));
    const moved = m.applyPoses([
      { keyframe: 4, pose: sim3ToMatrix({ qw: 1, tx: 3 }) },
      { keyframe: 9, pose: sim3ToMatrix({ qw: 1 }) },
    ]);
    expect(moved.map((c) => c.keyframe)).toEqual([4]);
    expect(transformPoint(m.chunks.get(4)!.pose, [1, 0, 0])).toEqual([4, 0, 0]);
  });
});

describe('sim3ToMatrix', () => {
  it('rotates, scales and translates like the server', () => {
    // 90 degrees about z, scale 2, then translation (1, 2, 3).
    const s = Math.SQRT1_2;
    const m = sim3ToMatrix({ qx: 0, qy: 0, qz: s, qw: s, tx: 1, ty: 2, tz: 3, scale: 2 });
    const p = transformPoint(m, [1, 0, 0]);
    expect(p[0]).toBeCloseTo(1);
    expect(p[1]).toBeCloseTo(4);
    expect(p[2]).toBeCloseTo(3);
  });
});

describe('colours', () => {
  it('unpacks, heats and fills by mode', () => {
    expect(unpackRgb(0x102030)).toEqual([16, 32, 48]);
    expect(heat(0)[2]).toBeGreaterThan(heat(0)[0]); // low confidence is blue
    expect(heat(255)[0]).toBeGreaterThan(heat(255)[2]); // high is red
    const c = {
      rgb: Uint8Array.from([1, 2, 3, 4, 5, 6]),
      labels: [Uint8Array.from([0, 1]), Uint8Array.from([1, 1])],
      confidences: [Uint8Array.from([0, 255]), Uint8Array.from([0, 255])],
    };
    const out = new Uint8Array(6);
    const palette: [number, number, number][] = [[9, 9, 9], [8, 8, 8]];
    fillColors(out, 'rgb', c, palette);
    expect(Array.from(out)).toEqual([1, 2, 3, 4, 5, 6]);
    fillColors(out, 'label', c, palette);
    expect(Array.from(out)).toEqual([9, 9, 9, 8, 8, 8]);
    fillColors(out, 'crf', c, palette);
    expect(Array.from(out)).toEqual([8, 8, 8, 8, 8, 8]);
  });
});
