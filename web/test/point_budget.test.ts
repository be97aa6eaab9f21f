import { describe, expect, it } from 'vitest';

import { PointBudget, shuffledIndices } from '../src/point_budget';

describe('shuffledIndices', () => {
  it('is a permutation, the same for the same seed', () => {
    const a = shuffledIndices(10000, 7);
    expect([...a].sort((x, y) => x - y)).toEqual([...Array(10000).keys()]);
    expect(shuffledIndices(10000, 7)).toEqual(a);
    expect(shuffledIndices(10000, 8)).not.toEqual(a);
  });

  it('spreads any prefix over the whole chunk', () => {
    const prefix = shuffledIndices(100000, 3).slice(0, 1000);
    // An even sample: each tenth of the chunk gets about a tenth of the prefix.
    const tenths = new Array(10).fill(0);
    for (const i of prefix) tenths[Math.floor(i / 10000)]++;
    for (const t of tenths) expect(t).toBeGreaterThan(60);
  });
});

describe('PointBudget', () => {
  // A renderer whose frames cost a fixed overhead plus a time per point.
  const cost = (points: number) => 4 + points * 0.002;

  it('settles where a frame takes the target time', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 1000 });
    const total = 2_000_000;
    budget.update(cost(total), total); // the whole map, drawn once while still
    let drawn = 0;
    for (let frame = 0; frame < 30; ++frame) {
      drawn = Math.ceil(total * budget.fraction(total));
      budget.update(cost(drawn), drawn);
    }
    expect(cost(drawn)).toBeGreaterThan(33 * 0.85);
    expect(cost(drawn)).toBeLessThan(33 * 1.15);
    expect(drawn).toBeLessThan(total / 50);
  });

  it('draws everything while the map is within budget', () => {
    const budget = new PointBudget();
    expect(budget.fraction(5_000_000)).toBe(20000 / 5_000_000); // nothing measured yet: the floor
    budget.update(10, 100000);
    expect(budget.fraction(100000)).toBe(1);
    expect(budget.fraction(1_000_000)).toBeLessThan(1);
  });

  it('asks for one timed frame once the map outgrows its floor, and only until it knows', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 5000 });
    expect(budget.needsTiming(5000)).toBe(false); // a small map is drawn whole anyway
    expect(budget.needsTiming(2_000_000)).toBe(true);
    budget.update(cost(2_000_000), 2_000_000);
    expect(budget.needsTiming(2_000_000)).toBe(false);
    expect(budget.fraction(2_000_000)).toBeLessThan(1);
  });

  it('keeps its floor and ignores meaningless measurements', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 5000 });
    budget.update(100000, 1000);
    expect(budget.points).toBe(5000);
    budget.update(0, 1000);
    budget.update(Number.NaN, 1000);
    budget.update(10, 0);
    expect(budget.points).toBe(5000);
  });

  it('refines a still 2 M-point map in frames of its refining budget, and ends whole', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 20000 });
    const total = 2_000_000;
    // The software renderer of the browser test: 3 s for the whole map at once.
    const cost = (points: number) => 4 + points * 0.0015;
    // The first frame knows nothing: it draws the floor and is timed.
    let drawn = budget.fraction(total);
    expect(drawn * total).toBe(20000);
    budget.update(cost(drawn * total), drawn * total);
    const frames: number[] = [];
    while (drawn < 1 && frames.length < 1000) {
      const next = budget.refined(drawn, total);
      const points = Math.round((next - drawn) * total);
      frames.push(cost(points));
      budget.update(cost(points), points);
      drawn = next;
    }
    expect(drawn).toBe(1);
    expect(Math.max(...frames)).toBeLessThan(100);
    // Whole within 5 s even with a full 60 Hz wait after each frame.
    expect(frames.reduce((a, b) => a + b + 17, 0)).toBeLessThan(5000);
  });

  it('draws a map it knows nothing about in one refining frame when it is small', () => {
    const budget = new PointBudget();
    expect(budget.fraction(15000)).toBe(1);
    expect(budget.refined(0.5, 15000)).toBe(1);
  });

  it('cuts the budget at once when points become dear', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, refineMs: 40, minPoints: 1000 });
    budget.update(10, 2_000_000); // the map out of view: cheap
    budget.update(2000, 2_000_000); // then in view
    expect(budget.points).toBe(33000);
    budget.update(10, 33000); // cheap again (estimate 108900): it grows half the way back
    expect(budget.points).toBeCloseTo((33000 + 108900) / 2);
  });
});
